// SPDX-License-Identifier: BSD-3-Clause
// Where a ray leaves a curved element, from the Taylor series of its curve in
// parameter space (the series of cqFieldSeries.h, without the field): the four
// barycentric weights along the ray are polynomials in the ray parameter, and
// the exit is the first root of one of them. The series only finds the face
// and a close start; the face walk (cqFaceWalk.h) polishes the exit on the
// true face patch, so the accuracy of the hit is the patch's, not the
// series'. No VTK includes; inline (per segment).
//
// What the answer vouches for: with the series' tail e (|true - series| <= e
// for every weight on the expansion interval, estimated from the geometric
// decay of the terms as in FieldSeries), every other weight stays above
// e + kExitMargin up to the exit, and the exit weight w has w(tau) >=
// (1 - tau / tau*) Q - e with Q >= kExitSeparation (e + its residual at
// tau*): it does not come back to 0 before tau* except within a 1 /
// kExitSeparation sliver next to it, where the polish finds the one crossing.
// The weight of the entry face is divided by tau first (it is 0 at tau = 0)
// and must stay above e + kExitMargin, so the ray does not leave again
// through the face it came in by. Anything else is Unsure, and the caller
// falls back to intersecting every face. Elements with straight edges take
// FindExitAffine instead: their weights are linear in the ray parameter.
#ifndef cqExitSeries_h
#define cqExitSeries_h

#include "cqBasis.h"
#include "cqBernstein.h"
#include "cqFieldSeries.h"
#include "cqInvert.h"
#include "cqRoots.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>

namespace cq
{

/// The accepted tail of the weights' series (weight units): loose, since the
/// series only picks the face and seeds the polish.
constexpr double kExitSeriesTol = 1e-5;
/// How far (weight units) every other weight must stay from 0 up to the exit,
/// beyond the tail: rays closer to an edge or a vertex are left to the hits.
constexpr double kExitMargin = 1e-8;
/// The exit weight's deflated lower bound over its tail and residual. The
/// remainder of a geometrically decaying series varies slowly, so it cannot
/// put two more crossings into the last tenth before tau*.
constexpr double kExitSeparation = 10;
/// The first expansion reaches this many times the affine exit distance, so
/// that a mildly curved element's exit falls inside it.
constexpr double kExitOvershoot = 1.25;
/// Limits: halvings of one expansion interval (the series' radius below the
/// exit distance), and expansions per element (re-expanded where the last
/// one ended).
constexpr int kExitMaxHalvings = 6;
constexpr int kExitMaxExpansions = 8;

/// Barycentric weight k is 0 on this local face (kTetFace order), and back.
constexpr int kFaceOfWeight[4] = { 1, 2, 0, 3 };
constexpr int kWeightOfFace[4] = { 2, 0, 1, 3 };

enum class ExitStatus : unsigned char
{
  Exit,   ///< LocalFace, S and Uvw hold the exit
  Unsure, ///< the series cannot vouch for an exit (edges, grazing, no convergence)
};

struct SeriesExit
{
  ExitStatus Status = ExitStatus::Unsure;
  int LocalFace = -1;
  double S = 0; ///< ray parameter of the exit (the series' estimate)
  Vec3 Uvw;     ///< element parameters there (the series' estimate)
  int Expansions = 0;
  double H = 0; ///< the last expansion's length in s (tau = 1)
};

namespace detail
{
inline double MinCoefficient(const BernsteinPoly& p)
{
  double lo = p.C[0];
  for (int i = 1; i <= p.Degree; ++i)
  {
    lo = std::min(lo, p.C[i]);
  }
  return lo;
}

/// The weights' series on one expansion interval: Converged, or the terms
/// fall too slowly for the degree cap (the interval reaches the radius).
struct WeightSeries
{
  bool Converged = false;
  int Order = 0;
  double Tail = 0;
  Vec3 C[kMaxPolyDegree + 1]; ///< eta(tau) = sum C_k tau^k, C_0 = 0
};

/// The series of eta(tau) = xi(tau) - xi(0) for x(xi(tau)) = x(xi(0)) + tau D
/// (J, its adjugate rows r and 1 / det at xi(0); hx the map's second
/// derivatives), accepted at the first order whose geometric tail estimate
/// of |eta_k|_1 is below kExitSeriesTol (the tail bounds every weight: the
/// fourth weight's term is minus the sum of the others').
inline void ExpandWeights(
  const Vec3 r[3], double inv, const Vec3 hx[6], const Vec3& D, WeightSeries& ws)
{
  ws.Converged = false;
  ws.Order = 0;
  ws.Tail = 0;
  auto solve = [&](const Vec3& b)
  { return Vec3(Dot(r[0], b) * inv, Dot(r[1], b) * inv, Dot(r[2], b) * inv); };
  auto size = [](const Vec3& v) { return std::fabs(v.x) + std::fabs(v.y) + std::fabs(v.z); };
  constexpr int kMax = kMaxPolyDegree;
  double m[kMax + 1];
  ws.C[0] = Vec3();
  ws.C[1] = solve(D);
  m[1] = size(ws.C[1]);
  for (int k = 2; k <= kMax; ++k)
  {
    Vec3 bx;
    for (int i = 1; 2 * i < k; ++i)
    {
      bx += Bilinear(hx, ws.C[i], ws.C[k - i]);
    }
    if (k % 2 == 0)
    {
      bx += 0.5 * Bilinear(hx, ws.C[k / 2], ws.C[k / 2]);
    }
    ws.C[k] = solve(-bx);
    m[k] = size(ws.C[k]);
    if (!std::isfinite(m[k]))
    {
      return;
    }
    if (m[k] == 0 && (k == 2 || m[k - 1] == 0))
    {
      ws.Converged = true; // an affine map along the ray: the series ends
      ws.Order = k - 1;
      return;
    }
    if (k < 3)
    {
      continue;
    }
    const double r = std::max(m[k - 1] > 0 ? m[k] / m[k - 1] : HUGE_VAL,
      m[k - 2] > 0 ? std::sqrt(m[k] / m[k - 2]) : HUGE_VAL);
    const double tail = r <= kSeriesMaxRatio ? m[k] * r / (1 - r) : HUGE_VAL;
    if (tail <= kExitSeriesTol)
    {
      ws.Converged = true;
      ws.Order = k;
      ws.Tail = tail;
      return;
    }
    if (k >= kSeriesSettleOrder &&
      (!(r < 1) || m[k] * r * PowN(r, kMax - k) > 0.5 * kExitSeriesTol * (1 - r)))
    {
      return;
    }
  }
  return;
}

/// Weight k of the series as power coefficients a[0..degree] in tau (the
/// entry weight, 0 at tau = 0, divided by tau); returns the degree.
inline int WeightPower(const double l0[4], const WeightSeries& ws, int k, bool divide, double* a)
{
  for (int j = 1; j <= ws.Order; ++j)
  {
    const Vec3& c = ws.C[j];
    a[j] = k == 0 ? -(c.x + c.y + c.z) : (k == 1 ? c.x : (k == 2 ? c.y : c.z));
  }
  a[0] = l0[k];
  if (!divide)
  {
    return ws.Order;
  }
  for (int j = 0; j < ws.Order; ++j)
  {
    a[j] = a[j + 1];
  }
  return std::max(ws.Order - 1, 0);
}

/// a[0] - sum |a_j|: a lower bound of the power series on [0, 1].
inline double PowerLowerBound(const double* a, int degree)
{
  double lo = a[0];
  for (int j = 1; j <= degree; ++j)
  {
    lo -= std::fabs(a[j]);
  }
  return lo;
}

/// The first root in (0, 1] of a weight positive at 0 (C_0 > 0): false when
/// there is none. One sign change of the Bernstein coefficients (the usual
/// exit) means exactly one root, found by Newton kept in a bisection bracket
/// to 1e-12 (the face polish refines it); more go to RootsInUnitInterval.
/// a (optional): the same polynomial's power coefficients, for Newton's
/// values by Horner's rule (cheaper than the Bernstein evaluation).
inline bool FirstRoot(const BernsteinPoly& p, double& tau, const double* a = nullptr)
{
  const int n = p.Degree;
  int changes = 0;
  for (int i = 1; i <= n; ++i)
  {
    changes += (p.C[i] < 0) != (p.C[i - 1] < 0) ? 1 : 0;
  }
  if (changes == 0)
  {
    return false;
  }
  if (changes > 1 || !(p.C[n] < 0))
  {
    double root[2]; // one used; two keep the sort loop in bounds for the compiler
    if (RootsInUnitInterval(p, 0.0, root, 1) == 1 && root[0] > 0)
    {
      tau = root[0];
      return true;
    }
    return false;
  }
  double lo = 0, hi = 1;
  double x = p.C[0] / (p.C[0] - p.C[n]); // the chord's root
  for (int it = 0; it < 60 && hi - lo > 1e-12; ++it)
  {
    double slope = 0, f = 0;
    if (a)
    {
      for (int j = n; j >= 1; --j)
      {
        slope = slope * x + j * a[j];
        f = f * x + a[j];
      }
      f = f * x + a[0];
    }
    else
    {
      f = EvalWithDerivative(p, x, slope);
    }
    if (f == 0)
    {
      tau = x;
      return true;
    }
    (f > 0 ? lo : hi) = x;
    const double next = slope != 0 ? x - f / slope : 0.5 * (lo + hi);
    if (std::fabs(next - x) <= 1e-13)
    {
      x = std::min(hi, std::max(lo, next));
      break;
    }
    x = next > lo && next < hi ? next : 0.5 * (lo + hi);
  }
  tau = x;
  return true;
}

/// Whether the series' first root of weight k at tau* is a clean crossing:
/// on [0, tau*] the weight, divided by (1 - tau / tau*), stays above
/// kExitSeparation times the tail and the residual at tau*.
inline bool CleanCrossing(const BernsteinPoly& p, double tauStar, double tail)
{
  BernsteinPoly left, right;
  Split(p, tauStar, left, right);
  const int n = left.Degree;
  if (n < 1)
  {
    return false;
  }
  // left = (1 - sigma) Q + left.C[n] B_n, Q_i = left.C[i] n / (n - i).
  double qMin = HUGE_VAL;
  for (int i = 0; i < n; ++i)
  {
    qMin = std::min(qMin, left.C[i] * n / (n - i));
  }
  return qMin > kExitSeparation * (tail + std::fabs(left.C[n]));
}

/// Whether weight poly p stays above tail + kExitMargin on [0, tauEnd].
inline bool StaysClear(const BernsteinPoly& p, double tauEnd, double tail)
{
  const double need = tail + kExitMargin;
  if (MinCoefficient(p) > need)
  {
    return true;
  }
  if (tauEnd >= 1)
  {
    return false;
  }
  BernsteinPoly left, right;
  Split(p, tauEnd, left, right);
  return MinCoefficient(left) > need;
}
} // namespace detail

/// The exit of an element with straight edges (an affine map: the weights are
/// linear in s, the faces flat), as FindExitBySeries vouches for it: the
/// first weight to reach 0, with every other above kExitMargin there.
inline SeriesExit FindExitAffine(
  const LocalTet& t, const Ray& ray, double s0, const Vec3& uvw0, int entryFace)
{
  SeriesExit out;
  out.Expansions = 1;
  const detail::InverseJacobian ij = detail::InvertJacobian(t, uvw0);
  if (!ij.Ok)
  {
    return out;
  }
  const Vec3 c1 = ij.Solve(ray.Direction);
  double l[4];
  BarycentricWeights(uvw0, l);
  const int entry = entryFace >= 0 ? kWeightOfFace[entryFace] : -1;
  if (entry >= 0)
  {
    l[entry] = 0;
  }
  const double dl[4] = { -(c1.x + c1.y + c1.z), c1.x, c1.y, c1.z };
  if (entry >= 0 && !(dl[entry] > 0))
  {
    return out;
  }
  double sExit = HUGE_VAL;
  int first = -1;
  for (int k = 0; k < 4; ++k)
  {
    if (k != entry && dl[k] < 0 && std::max(l[k], 0.0) / -dl[k] < sExit)
    {
      sExit = std::max(l[k], 0.0) / -dl[k];
      first = k;
    }
  }
  if (first < 0 || !(sExit > 0))
  {
    return out;
  }
  for (int k = 0; k < 4; ++k)
  {
    // Linear: the least value on [0, sExit] is at an end.
    if (k != first && k != entry && !(std::min(l[k], l[k] + sExit * dl[k]) > kExitMargin))
    {
      return out;
    }
  }
  out.Status = ExitStatus::Exit;
  out.LocalFace = kFaceOfWeight[first];
  out.S = s0 + sExit;
  out.Uvw = uvw0 + sExit * c1;
  out.H = sExit;
  return out;
}

/// Rescales a curve from FindExitBySeries (tau over h) to t in [0, 1] over
/// the chord from its start to s1 - s0 further, ending at uvw1: eta is the
/// same function of s, so C_k scales by ((s1 - s0) / h)^k.
inline void ScaleCurve(SegmentCurve& curve, double h, double ds, const Vec3& uvw1)
{
  const double q = ds / h;
  double f = 1;
  for (int k = 1; k <= curve.Order; ++k)
  {
    f *= q;
    curve.SetCoefficient(k, f * curve.Coefficient(k));
  }
  curve.Uvw1 = uvw1;
}

/// The exit of the ray point x(s) = ray.Origin + s ray.Direction (the
/// element's local frame) from element t, entered at s0 with parameters
/// uvw0 through local face entryFace (-1: s0 is inside, every weight above
/// kExitMargin). See the file comment for what an Exit vouches for.
/// curve (optional): set (Order > 0) when the exit came from the first
/// expansion, the series from uvw0 for FieldSeries (after ScaleCurve);
/// Order is left as it was otherwise.
inline SeriesExit FindExitBySeries(const LocalTet& t, const Ray& ray, double s0, Vec3 uvw0,
  int entryFace, SegmentCurve* curve = nullptr)
{
  SeriesExit out;
  Vec3 hx[6];
  {
    Vec3 p[10];
    for (int i = 1; i < 10; ++i)
    {
      p[i] = t.D[i];
    }
    detail::SecondDerivatives(p, hx);
  }
  double base = s0;
  int entry = entryFace >= 0 ? kWeightOfFace[entryFace] : -1;
  Vec3 uvw = uvw0;
  for (int expansion = 0; expansion < kExitMaxExpansions; ++expansion)
  {
    out.Expansions = expansion + 1;
    const detail::InverseJacobian ij = detail::InvertJacobian(t, uvw);
    if (!ij.Ok)
    {
      return out;
    }
    const Vec3* r = ij.R;
    const double inv = ij.Inv;
    double l[4];
    BarycentricWeights(uvw, l);
    if (entry >= 0)
    {
      l[entry] = 0; // on the entry face (the face parameters put it there)
    }
    // The affine exit distance: the first weight its slope takes to 0.
    const Vec3 c1 = ij.Solve(ray.Direction);
    const double dl[4] = { -(c1.x + c1.y + c1.z), c1.x, c1.y, c1.z };
    double h = HUGE_VAL;
    for (int k = 0; k < 4; ++k)
    {
      if (k != entry && dl[k] < 0)
      {
        h = std::min(h, std::max(l[k], 0.0) / -dl[k]);
      }
    }
    if (!(h < HUGE_VAL) || !(h > 0) || (entry >= 0 && !(dl[entry] > 0)))
    {
      return out;
    }
    h *= kExitOvershoot;
    bool advanced = false;
    detail::WeightSeries ws;
    for (int halving = 0; halving < kExitMaxHalvings && !advanced; ++halving, h *= 0.5)
    {
      detail::ExpandWeights(r, inv, hx, h * ray.Direction, ws);
      if (!ws.Converged)
      {
        continue;
      }
      // Weights whose power series stays clear on all of [0, 1] need no
      // Bernstein form (usually all but the exit's).
      const double need = ws.Tail + kExitMargin;
      BernsteinPoly p[4];
      bool clear[4];
      double tauStar = HUGE_VAL;
      int first = -1;
      for (int k = 0; k < 4; ++k)
      {
        double a[kMaxPolyDegree + 1];
        const int degree = detail::WeightPower(l, ws, k, k == entry, a);
        clear[k] = detail::PowerLowerBound(a, degree) > need;
        if (clear[k])
        {
          continue;
        }
        detail::MonomialToBernstein(a, degree, p[k]);
        if (k == entry || detail::MinCoefficient(p[k]) > need)
        {
          continue;
        }
        double root;
        if (detail::FirstRoot(p[k], root, a) && root < tauStar)
        {
          tauStar = root;
          first = k;
        }
      }
      const double tauEnd = first >= 0 ? tauStar : 1.0;
      for (int k = 0; k < 4; ++k)
      {
        if (k != first && !clear[k] && !detail::StaysClear(p[k], tauEnd, ws.Tail))
        {
          return out; // near an edge or a vertex, grazing, or just beyond the interval
        }
      }
      if (first >= 0 && !detail::CleanCrossing(p[first], tauStar, ws.Tail))
      {
        return out;
      }
      // The parameters at tauEnd (Horner in tau).
      Vec3 eta = ws.C[ws.Order];
      for (int j = ws.Order - 1; j >= 1; --j)
      {
        eta = tauEnd * eta + ws.C[j];
      }
      eta = tauEnd * eta;
      if (first >= 0)
      {
        out.Status = ExitStatus::Exit;
        out.LocalFace = kFaceOfWeight[first];
        out.S = base + tauStar * h;
        out.Uvw = uvw + eta;
        out.H = h;
        if (curve && expansion == 0)
        {
          // The series from the entry, in tau over h (ScaleCurve fits it to the chord).
          curve->Order = ws.Order;
          curve->Uvw0 = uvw0;
          curve->R[0] = r[0];
          curve->R[1] = r[1];
          curve->R[2] = r[2];
          curve->Inv = inv;
          for (int k = 1; k <= ws.Order; ++k)
          {
            curve->SetCoefficient(k, ws.C[k]);
          }
        }
        return out;
      }
      // No exit on this interval: expand again where it ends.
      const double sNext = base + h;
      Vec3 next;
      if (!InvertNear(t, ray.Origin + sNext * ray.Direction, uvw + eta, next) ||
        MinWeight(next) <= kExitMargin)
      {
        return out;
      }
      base = sNext;
      uvw = next;
      entry = -1;
      advanced = true;
    }
    if (!advanced)
    {
      return out;
    }
  }
  return out;
}

} // namespace cq

#endif
