// SPDX-License-Identifier: BSD-3-Clause
// The field along a ray segment from the Taylor series of the segment's curve
// in parameter space: one Jacobian factorisation per segment instead of a
// Newton inversion per sample.
//
// The element map is quadratic, x(xi0 + eta) = x(xi0) + J eta + H(eta, eta) / 2
// with J = J(xi0) and H the map's constant second derivatives. Along the
// segment x(xi(t)) = x0 + t D (t in [0, 1], D the segment's chord), so with
// eta(t) = sum_k c_k t^k every order solves with the same J:
//   J c_1 = D,   J c_k = -(1/2) sum_{i+j=k, i,j>=1} H(c_i, c_j)   (k >= 2).
// The field is quadratic too, f(xi0 + eta) = f0 + g.eta + Hf(eta, eta) / 2, so
// its series follows by the same Cauchy products:
//   a_0 = f0,   a_k = g.c_k + (1/2) sum_{i+j=k} Hf(c_i, c_j).
// The paper's quadratic parameter curve is the series' second-order
// truncation. No VTK includes; inline (per segment).
#ifndef cqFieldSeries_h
#define cqFieldSeries_h

#include "cqBasis.h"
#include "cqBernstein.h"
#include "cqInvert.h"
#include "cqTransferFunction.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>

namespace cq
{

/// Accepting a series needs the ratio of its last terms below this: the tail
/// is then at most r / (1 - r) = 3 times the last term for a geometric
/// sequence; above it the sequence says too little about its radius.
constexpr double kSeriesMaxRatio = 0.75;
/// From this order on the ratio of the terms is trusted to predict whether
/// the degree cap will do (before it, a term can still be small by accident).
constexpr int kSeriesSettleOrder = 5;

/// The segment's curve in parameter space when it is already known (the face
/// walk's exit series, cqExitSeries.h): exact end parameters, J(Uvw0)'s
/// adjugate rows R and 1 / det, and the series' first Order coefficients
/// for t in [0, 1] over the segment's chord. FieldSeries then starts from
/// them instead of polishing the ends and solving those orders again.
struct SegmentCurve
{
  // C is left unset on construction: one curve per segment, 0.4 KB to zero.
  SegmentCurve() {} // NOLINT(modernize-use-equals-default)
  int Order = 0;    ///< 0: none
  Vec3 Uvw0, Uvw1;
  Vec3 R[3];
  double Inv = 0;
  double C[kMaxPolyDegree + 1][3]; ///< C[k] for k in [1, Order]
  Vec3 Coefficient(int k) const { return Vec3(this->C[k][0], this->C[k][1], this->C[k][2]); }
  void SetCoefficient(int k, const Vec3& v)
  {
    this->C[k][0] = v.x;
    this->C[k][1] = v.y;
    this->C[k][2] = v.z;
  }
};

/// What FieldSeries found.
struct FieldSeriesResult
{
  bool Converged = false;   ///< poly holds the field to the tolerance
  bool Transparent = false; ///< the field stays where the opacity is 0 (poly untouched)
  int Order = 0;            ///< degree of the accepted series
  double Tail = 0;          ///< estimated truncation error (field units)
  double EndError = 0;      ///< |series(1) - f(xi1)|, before the end correction
  double Ratio = 0;         ///< the last ratio of successive terms (segment / radius)
  /// Not converged, but the series reaches t = 1/2 (Ratio < 2): its
  /// parameters there, a close start for locating the midpoint.
  bool HaveMidpoint = false;
  Vec3 Midpoint;
  double F0 = 0, F1 = 0; ///< the field at the polished end points
};

namespace detail
{
/// One Newton step of x(uvw) = x towards the ray point (local coordinates,
/// as InvertNear): the segment's end parameters come from face hits stored
/// in float, 1e-7 off; one step brings them to ~1e-14.
inline bool PolishParam(const LocalTet& t, const Vec3& x, Vec3& uvw)
{
  Vec3 step;
  if (!LocalNewtonStep(t, x - t.P0, uvw, step))
  {
    return false;
  }
  if (!(std::fabs(step.x) + std::fabs(step.y) + std::fabs(step.z) < 1e-3))
  {
    return false; // not a float-rounded point of this element: no series
  }
  uvw -= step;
  return true;
}

/// J(uvw)^-1 as the adjugate's rows R (J's column cross products) and
/// Inv = 1 / det J: J^-1 b = Inv (R_0 . b, R_1 . b, R_2 . b). Ok is false
/// where J is singular (|det| <= kSingularRel |J_0| |J_1| |J_2|).
struct InverseJacobian
{
  bool Ok = false;
  Vec3 R[3];
  double Inv = 0;
  Vec3 Solve(const Vec3& b) const
  {
    return Vec3(Dot(this->R[0], b) * this->Inv, Dot(this->R[1], b) * this->Inv,
      Dot(this->R[2], b) * this->Inv);
  }
};

inline InverseJacobian InvertJacobian(const LocalTet& t, const Vec3& uvw)
{
  InverseJacobian ij;
  const LocalJet jet = EvalLocalJet(t, uvw);
  const Vec3 &j0 = jet.Col[0], &j1 = jet.Col[1], &j2 = jet.Col[2];
  ij.R[0] = Cross(j1, j2);
  ij.R[1] = Cross(j2, j0);
  ij.R[2] = Cross(j0, j1);
  const double det = Dot(j0, ij.R[0]);
  const double n2 = Dot(j0, j0) * Dot(j1, j1) * Dot(j2, j2);
  ij.Ok = det * det > kSingularRel * kSingularRel * n2;
  ij.Inv = ij.Ok ? 1.0 / det : 0.0;
  return ij;
}

/// The symmetric bilinear form of a quadratic's constant second derivatives,
/// stored as the six entries (00, 11, 22, 01, 02, 12).
template <typename T>
inline T Bilinear(const T h[6], const Vec3& u, const Vec3& v)
{
  return (u.x * v.x) * h[0] + (u.y * v.y) * h[1] + (u.z * v.z) * h[2] +
    (u.x * v.y + u.y * v.x) * h[3] + (u.x * v.z + u.z * v.x) * h[4] +
    (u.y * v.z + u.z * v.y) * h[5];
}

/// Second derivatives d2/dxi_a dxi_b of the quadratic with Bezier
/// coefficients p (10 slots): 2 (p_{a+1,b+1} - p_{a+1,0} - p_{0,b+1} + p_00).
template <typename T>
inline void SecondDerivatives(const T p[10], T h[6])
{
  h[0] = 2.0 * ((p[1] - p[4]) - (p[4] - p[0]));
  h[1] = 2.0 * ((p[2] - p[6]) - (p[6] - p[0]));
  h[2] = 2.0 * ((p[3] - p[7]) - (p[7] - p[0]));
  h[3] = 2.0 * ((p[5] - p[4]) - (p[6] - p[0]));
  h[4] = 2.0 * ((p[8] - p[4]) - (p[7] - p[0]));
  h[5] = 2.0 * ((p[9] - p[6]) - (p[7] - p[0]));
}
} // namespace detail

/// The field of one element (Bezier coefficients c) along the segment from
/// x0 to x0 + D, entering at parameters uvw0 and leaving at uvw1 (both
/// polished here by one Newton step), as a Bernstein polynomial in t in
/// [0, 1] of the lowest degree whose estimated error is below absTol.
/// Accepted when, from degree 3 on, both the geometric tail estimate of the
/// term sizes m_k = |a_k| + |g|_1 |c_k|_inf (the second part keeps a term
/// that cancels in g.c_k from hiding its order) and the series' miss of the
/// exact field at the exit are at most absTol / 2; the last Bernstein
/// coefficient then takes the exit's value, so both ends are exact. Not
/// converged (poly untouched) when the terms do not fall fast enough by
/// kMaxPolyDegree (a radius of convergence near or below the segment: strong
/// curvature along it) or an end point is singular: callers fit through
/// inversions instead. With a transfer function, the series stops early as
/// Transparent when, at the first order whose tail can be estimated, the
/// field widened by twice the tail and the exit's miss stays where the
/// opacity is 0. curve (optional, Order > 0): the segment's known curve
/// (its ends and first orders, for this uvw0 and D), used instead of the
/// polish and those orders' solves; the result is the same to round-off.
inline FieldSeriesResult FieldSeries(const LocalTet& t, const double c[10], Vec3 uvw0, Vec3 uvw1,
  const Vec3& x0, const Vec3& D, double absTol, BernsteinPoly& poly,
  const TransferFunction* tf = nullptr, const SegmentCurve* curve = nullptr)
{
  FieldSeriesResult res;
  if (curve && curve->Order > 0)
  {
    uvw0 = curve->Uvw0;
    uvw1 = curve->Uvw1;
  }
  else if (!detail::PolishParam(t, x0, uvw0) || !detail::PolishParam(t, x0 + D, uvw1))
  {
    return res;
  }
  res.F0 = EvalScalar(c, uvw0);
  res.F1 = EvalScalar(c, uvw1);
  Vec3 hx[6];
  {
    Vec3 p[10];
    for (int i = 1; i < 10; ++i)
    {
      p[i] = t.D[i]; // local: p[0] = 0
    }
    detail::SecondDerivatives(p, hx);
  }
  double hf[6];
  detail::SecondDerivatives(c, hf);
  // J(uvw0) and its inverse's rows, scaled by 1 / det.
  Vec3 r0, r1, r2;
  double inv;
  const int known = curve ? curve->Order : 0;
  if (known > 0)
  {
    r0 = curve->R[0];
    r1 = curve->R[1];
    r2 = curve->R[2];
    inv = curve->Inv;
  }
  else
  {
    const detail::InverseJacobian ij = detail::InvertJacobian(t, uvw0);
    if (!ij.Ok)
    {
      return res;
    }
    r0 = ij.R[0];
    r1 = ij.R[1];
    r2 = ij.R[2];
    inv = ij.Inv;
  }
  auto solve = [&](const Vec3& b)
  { return Vec3(Dot(r0, b) * inv, Dot(r1, b) * inv, Dot(r2, b) * inv); };
  const Vec3 grad = EvalScalarGradientParam(c, uvw0);
  const double gNorm = std::fabs(grad.x) + std::fabs(grad.y) + std::fabs(grad.z);

  constexpr int kMax = kMaxPolyDegree;
  Vec3 ck[kMax + 1];
  double a[kMax + 1];
  double m[kMax + 1];
  bool transparencyChecked = !tf || tf->NowhereTransparent;
  auto size = [gNorm](double ak, const Vec3& v) {
    return std::fabs(ak) + gNorm * std::max({ std::fabs(v.x), std::fabs(v.y), std::fabs(v.z) });
  };
  // Not converged after order k: where the series puts t = 1/2, if it can.
  auto giveUp = [&](int k)
  {
    if (res.Ratio < 2)
    {
      Vec3 mid = uvw0;
      double w = 1;
      for (int j = 1; j <= k; ++j)
      {
        w *= 0.5;
        mid += w * ck[j];
      }
      res.HaveMidpoint = true;
      res.Midpoint = mid;
    }
    return res;
  };
  a[0] = res.F0;
  ck[1] = known > 0 ? curve->Coefficient(1) : solve(D);
  a[1] = Dot(grad, ck[1]);
  m[1] = size(a[1], ck[1]);
  double sum = a[0] + a[1]; // the series at t = 1
  for (int k = 2; k <= kMax; ++k)
  {
    Vec3 bx;
    double bf = 0;
    for (int i = 1; 2 * i <= k; ++i)
    {
      const double w = (2 * i == k) ? 0.5 : 1.0; // the pair (i, k - i) and its mirror
      if (k > known)
      {
        bx += w * detail::Bilinear(hx, ck[i], ck[k - i]);
      }
      bf += w * detail::Bilinear(hf, ck[i], ck[k - i]);
    }
    ck[k] = k > known ? solve(-bx) : curve->Coefficient(k);
    a[k] = Dot(grad, ck[k]) + bf;
    m[k] = size(a[k], ck[k]);
    sum += a[k];
    if (!std::isfinite(sum))
    {
      return res;
    }
    if (k < 3)
    {
      continue;
    }
    double tail = 0;
    if (m[k] > 0)
    {
      const double r = std::max(m[k - 1] > 0 ? m[k] / m[k - 1] : HUGE_VAL,
        m[k - 2] > 0 ? std::sqrt(m[k] / m[k - 2]) : HUGE_VAL);
      tail = r <= kSeriesMaxRatio ? m[k] * r / (1 - r) : HUGE_VAL;
      res.Ratio = r;
      // Give up as soon as the terms say the degree cap cannot be enough:
      // a ratio near or above 1 (the segment reaches the series' radius), or
      // more orders to go, at this ratio, than the cap leaves.
      // The tail after the cap is m_k r^(kMax - k + 1) / (1 - r): more than
      // half the tolerance means the cap is too low (no logarithms).
      if (k >= kSeriesSettleOrder &&
        (!(r < 1) || m[k] * r * detail::PowN(r, kMax - k) > 0.5 * absTol * (1 - r)))
      {
        return giveUp(k);
      }
    }
    const double endError = std::fabs(sum - res.F1);
    if (!transparencyChecked && tail < HUGE_VAL)
    {
      // Once, at the first order with a tail estimate: most segments of a
      // peaked transfer function end here, after a few terms.
      transparencyChecked = true;
      BernsteinPoly low;
      detail::MonomialToBernstein(a, k, low);
      double lo, hi;
      CoefficientBounds(low, lo, hi);
      const double margin = 2 * (tail + endError) + absTol;
      if (tf->IsTransparentOver(lo - margin, hi + margin))
      {
        res.Transparent = true;
        res.Order = k;
        return res;
      }
    }
    if (tail <= 0.5 * absTol && endError <= 0.5 * absTol)
    {
      detail::MonomialToBernstein(a, k, poly);
      poly.C[0] = res.F0;
      poly.C[k] = res.F1;
      res.Converged = true;
      res.Order = k;
      res.Tail = tail;
      res.EndError = endError;
      return res;
    }
  }
  return giveUp(kMax);
}

} // namespace cq

#endif
