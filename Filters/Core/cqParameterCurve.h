// SPDX-License-Identifier: BSD-3-Clause
// A segment's curve in the element's parameter space: the ray tangents
// carried into it, the paper's quadratic C(t) and the cubic Hermite predictor
// of the exact field's inversions.
#ifndef cqParameterCurve_h
#define cqParameterCurve_h

#include "cqElement.h"
#include "cqTypes.h"

namespace cq
{

/// Ray tangents carried into parameter space at both ends of a segment:
/// w = J^{-1} d (parameter units per unit of the ray parameter s). False if a
/// Jacobian is singular.
inline bool ParameterTangents(
  const BezierTet& tet, const Vec3& dir, const Vec3& u0, const Vec3& u1, Vec3& w0, Vec3& w1)
{
  const bool ok0 = SolveJacobianCramer(EvalJacobian(tet, u0), dir, w0);
  const bool ok1 = SolveJacobianCramer(EvalJacobian(tet, u1), dir, w1);
  return ok0 && ok1;
}

/// The paper's parameter curve C(t) (section 5.2, step 3): control points
/// u0, b, u1 with b the midpoint of the closest points of the tangent lines
/// u0 + a w0 and u1 + c w1 (w0, w1 from ParameterTangents).
inline Vec3 ParameterCurveControl(const Vec3& u0, const Vec3& u1, const Vec3& w0, const Vec3& w1)
{
  // Closest points of two lines p + a w0, q + c w1.
  const Vec3 r = u0 - u1;
  const double A = Dot(w0, w0), B = Dot(w0, w1), C = Dot(w1, w1);
  const double D = Dot(w0, r), E = Dot(w1, r);
  const double den = A * C - B * B;
  if (!(den > 1e-14 * A * C))
  {
    return 0.5 * (u0 + u1); // parallel tangents: the segment is straight in parameter space
  }
  const double a = (B * E - C * D) / den;
  const double c = (A * E - B * D) / den;
  const Vec3 g0 = u0 + a * w0;
  const Vec3 g1 = u1 + c * w1;
  return 0.5 * (g0 + g1);
}

/// ParameterCurveControl from the element (b = the straight midpoint if a
/// Jacobian is singular).
inline void ParameterCurve(
  const BezierTet& tet, const Vec3& dir, const Vec3& u0, const Vec3& u1, Vec3& b)
{
  Vec3 w0, w1;
  b = ParameterTangents(tet, dir, u0, u1, w0, w1) ? ParameterCurveControl(u0, u1, w0, w1)
                                                  : 0.5 * (u0 + u1);
}

/// The cubic Hermite curve in parameter space with end points u0, u1 and end
/// derivatives d0, d1 (per unit t): the predictor of the exact field's
/// inversions. It matches the parameter curve to fourth order where the
/// paper's quadratic matches to second, so Newton starts about 40x closer and
/// needs ~2 steps instead of ~3 (Figure 8: mean first step 7e-6 against 2.6e-4).
inline Vec3 HermiteCurve(const Vec3& u0, const Vec3& d0, const Vec3& u1, const Vec3& d1, double t)
{
  const double s = 1 - t;
  return ((1 + 2 * t) * s * s) * u0 + (t * s * s) * d0 + (t * t * (3 - 2 * t)) * u1 -
    (t * t * s) * d1;
}

/// Point of the quadratic Bezier curve with control points a, b, c.
inline Vec3 QuadraticCurve(const Vec3& a, const Vec3& b, const Vec3& c, double t)
{
  const double s = 1 - t;
  return (s * s) * a + (2 * s * t) * b + (t * t) * c;
}

} // namespace cq

#endif
