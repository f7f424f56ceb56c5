// SPDX-License-Identifier: BSD-3-Clause
// The quadratic tetrahedron in Bernstein-Bezier form, one idea per header:
//   cqBasis.h          conversions from nodal form, barycentric weights, the Bernstein basis,
//                      evaluation of positions and scalar fields (precision notes there)
//   cqTetFace.h        boundary faces as Bezier triangles (FaceOf, EvalTri, FaceParamToTet)
//   cqJacobian.h       Jacobian, its determinant and solves, field gradients, ElementSize
//   cqValidity.h       det J in Bezier form and the proof det J > 0 (CheckValidity)
//   cqClassify.h       straight edges and flat or planar faces (Classify)
//   cqInvert.h         the inverse map x -> (u, v, w) and point location (LocateInElement)
//   cqElementBounds.h  box and field derivative bounds of a whole element
// Per-ray code is inline in the headers; once-per-element code is compiled in the .cxx files.
#ifndef cqElement_h
#define cqElement_h

#include "cqBasis.h"
#include "cqClassify.h"
#include "cqElementBounds.h"
#include "cqInvert.h"
#include "cqJacobian.h"
#include "cqTetFace.h"
#include "cqValidity.h"

#endif
