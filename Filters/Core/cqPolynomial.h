// SPDX-License-Identifier: BSD-3-Clause
// Univariate polynomials on [0, 1] in Bernstein-Bezier form (the field along one
// ray segment), one idea per header:
//   cqBernstein.h      BernsteinPoly: construction, evaluation, derivative, subdivision,
//                      bounds, degree elevation (why Bernstein form: see there)
//   cqRoots.h          RootsInUnitInterval and LevelCrossings
//   cqChebyshevFit.h   interpolation at Chebyshev-Lobatto points and FitAdaptive
// All inline; only the Chebyshev tables are built in cqChebyshevFit.cxx.
#ifndef cqPolynomial_h
#define cqPolynomial_h

#include "cqBernstein.h"
#include "cqChebyshevFit.h"
#include "cqRoots.h"

#endif
