// SPDX-License-Identifier: BSD-3-Clause
// A reference for the segment integrators: the closed-form integral over a
// constant field, which the tests compare IntegrateSegmentExact and whole
// rendered images of constant cells against.
#ifndef cqIntegrateOracles_h
#define cqIntegrateOracles_h

#include "cqIntegrate.h"

#include <algorithm>
#include <cmath>

namespace cq
{

/// Closed form for a constant field f over length L (constant cells):
/// T = exp(-sigma L), C = c (1 - T), computed as -expm1 for small sigma L;
/// a >= 1 gives T = 0, C = c. Uses OpacityAt / ColorAt directly (no Finalize).
inline SegmentResult IntegrateConstantField(double f, double length, const TransferFunction& tf)
{
  SegmentResult r{ { 0, 0, 0 }, 1.0, 0, 0 };
  if (!(length > 0) || !(tf.UnitDistance > 0))
  {
    return r;
  }
  const double a = detail::ClampUnit(tf.OpacityAt(f));
  if (a <= 0)
  {
    return r;
  }
  double c[3];
  tf.ColorAt(f, c);
  r.Pieces = 1;
  if (a >= 1)
  {
    r.Transmittance = 0;
    std::copy(c, c + 3, r.RGB);
    return r;
  }
  const double tau = -detail::LogOneMinus(a) * length / tf.UnitDistance;
  const double alpha = -std::expm1(-tau);
  for (int k = 0; k < 3; ++k)
  {
    r.RGB[k] = c[k] * alpha;
  }
  r.Transmittance = std::exp(-tau);
  return r;
}

} // namespace cq

#endif
