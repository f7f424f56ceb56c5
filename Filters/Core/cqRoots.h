// SPDX-License-Identifier: BSD-3-Clause
// Roots of a Bernstein polynomial on [0, 1]: all t with p(t) = value
// (RootsInUnitInterval) and the crossings of a sorted list of levels
// (LevelCrossings), by convex-hull exclusion, Descartes' rule, subdivision and
// safeguarded Newton on p itself.
#ifndef cqRoots_h
#define cqRoots_h

#include "cqBernstein.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace cq
{

/// Root isolation limits (RootsInUnitInterval): subdivision stops at this depth
/// (interval width 2^-52) and after this many visited intervals, so pathological
/// input costs bounded time.
constexpr int kRootMaxDepth = 52;
constexpr int kRootMaxIntervals = 4096;

namespace detail
{
struct RootSearch
{
  const BernsteinPoly* P;
  double Value;
  double Noise; // coefficient magnitude below which q = p - value is round-off
  double* Roots;
  int MaxRoots;
  int Count;
  int Budget;
};

inline void PushRoot(RootSearch& rs, double t)
{
  if (rs.Count < rs.MaxRoots)
  {
    rs.Roots[rs.Count++] = std::min(1.0, std::max(0.0, t));
  }
}

/// Safeguarded Newton (Newton inside a shrinking bisection bracket) on the
/// original polynomial, so the root is accurate to the round-off of p itself,
/// not of the subdivided pieces. [a, b] brackets a sign change of q; qaSign is
/// the sign of q at a as seen by the subdivision. Stops when a step is below
/// 2 ulp of x, the bracket is 2 ulp wide, or |q| <= 4 eps (|value| +
/// sum |C_i| B_i(x)): q is then at the round-off of its own evaluation, and
/// further steps only chased that noise, by bisections until the bracket
/// closed (Figure 7's crossings took 10.8 iterations each on average, the
/// last ones on a bracket a few ulp wide). At most 100 iterations (bisection
/// alone needs <= 60 on [0, 1]).
inline double PolishRoot(
  const RootSearch& rs, double a, double b, double qaSign, double guess, double* slope = nullptr)
{
  double lo = a, hi = b;
  double x = std::min(hi, std::max(lo, guess));
  const BernsteinPoly& p = *rs.P;
  const BernsteinPoly d = Derivative(p); // once, not per iteration
  BernsteinPoly absP = p;
  double scale = std::fabs(rs.Value);
  for (int i = 0; i <= p.Degree; ++i)
  {
    absP.C[i] = std::fabs(p.C[i]);
    scale = std::max(scale, absP.C[i]);
  }
  for (int it = 0; it < 100; ++it)
  {
    const double q = Eval(p, x) - rs.Value;
    const double dq = Eval(d, x);
    if (slope)
    {
      *slope = dq; // p' at the last iterate: within round-off of p'(root)
    }
    // The local bound only when the global one (max |C_i|) says it may hold.
    if (std::fabs(q) <= 4 * DBL_EPSILON * scale &&
      std::fabs(q) <= 4 * DBL_EPSILON * (std::fabs(rs.Value) + Eval(absP, x)))
    {
      return x; // at the round-off of p (q == 0 included)
    }
    if ((q > 0) == (qaSign > 0))
    {
      lo = x;
    }
    else
    {
      hi = x;
    }
    double xn = (dq != 0) ? x - q / dq : 0.5 * (lo + hi);
    if (!(xn > lo && xn < hi))
    {
      xn = 0.5 * (lo + hi);
    }
    if (std::fabs(xn - x) <= 2 * DBL_EPSILON * std::fabs(x) || hi - lo <= 2 * DBL_EPSILON * hi)
    {
      return xn;
    }
    x = xn;
  }
  return x;
}

inline void RootsRec(RootSearch& rs, const double* q, int n, double a, double b, int depth)
{
  if (rs.Count >= rs.MaxRoots || --rs.Budget < 0)
  {
    return;
  }
  double lo = q[0], hi = q[0], amax = std::fabs(q[0]);
  for (int i = 1; i <= n; ++i)
  {
    lo = std::min(lo, q[i]);
    hi = std::max(hi, q[i]);
    amax = std::max(amax, std::fabs(q[i]));
  }
  if (lo > 0 || hi < 0)
  {
    return; // convex hull misses the value
  }
  const bool bracket = (q[0] < 0 && q[n] > 0) || (q[0] > 0 && q[n] < 0);
  const double secant = (bracket) ? a + (b - a) * q[0] / (q[0] - q[n]) : 0.5 * (a + b);
  if (amax <= rs.Noise || depth >= kRootMaxDepth)
  {
    // p equals the value to round-off over [a, b] (a tangent/multiple root or a
    // cluster): one root for the interval.
    PushRoot(rs, bracket ? PolishRoot(rs, a, b, q[0], secant) : 0.5 * (a + b));
    return;
  }
  // Variation diminishing: #roots in (a, b) <= sign changes of the coefficients.
  int changes = 0;
  double last = 0;
  for (int i = 0; i <= n; ++i)
  {
    if (q[i] != 0)
    {
      if (last != 0 && (q[i] > 0) != (last > 0))
      {
        ++changes;
      }
      last = q[i];
    }
  }
  if (changes == 0)
  {
    return; // nonzero coefficients share a sign: no root in the open interval
  }
  if (changes == 1 && bracket)
  {
    PushRoot(rs, PolishRoot(rs, a, b, q[0], secant)); // exactly one, simple
    return;
  }
  // Subdivide at the middle.
  double l[kMaxPolyDegree + 1], r[kMaxPolyDegree + 1], w[kMaxPolyDegree + 1];
  for (int i = 0; i <= n; ++i)
  {
    w[i] = q[i];
  }
  l[0] = w[0];
  r[n] = w[n];
  for (int k = 1; k <= n; ++k)
  {
    for (int i = 0; i <= n - k; ++i)
    {
      w[i] = 0.5 * (w[i] + w[i + 1]);
    }
    l[k] = w[0];
    r[n - k] = w[n - k];
  }
  const double m = 0.5 * (a + b);
  RootsRec(rs, l, n, a, m, depth + 1);
  if (l[n] == 0)
  {
    PushRoot(rs, m);
  }
  RootsRec(rs, r, n, m, b, depth + 1);
}

/// Newton polish of a root of q (degree <= 2, Bernstein coefficients q[]) kept
/// inside its bracket [a, b]; a few steps from the closed form suffice.
inline double PolishLowDegree(const double* q, int n, double x, double a, double b)
{
  for (int it = 0; it < 4; ++it)
  {
    const double s = 1.0 - x;
    double v, d;
    if (n == 1)
    {
      v = s * q[0] + x * q[1];
      d = q[1] - q[0];
    }
    else
    {
      const double b0 = s * q[0] + x * q[1], b1 = s * q[1] + x * q[2];
      v = s * b0 + x * b1;
      d = 2 * (b1 - b0);
    }
    if (v == 0 || d == 0)
    {
      break;
    }
    const double xn = x - v / d;
    if (!(xn >= a && xn <= b))
    {
      break;
    }
    const double step = std::fabs(xn - x);
    x = xn;
    if (step <= 4 * DBL_EPSILON * std::fabs(x))
    {
      break;
    }
  }
  return x;
}

/// Closed form for degree 1 and 2 (the hot path of linear-edge elements): the
/// quadratic is cut at its extremum into monotone parts; a part with a strict
/// sign change gets the matching root of the stable quadratic formula, clamped
/// into the part and Newton-polished, so a transversal crossing is never lost.
/// An extremum within round-off of the value is reported once (tangent).
inline void RootsLowDegree(RootSearch& rs, const double* q, int n)
{
  if (n == 1)
  {
    if ((q[0] < 0 && q[1] > 0) || (q[0] > 0 && q[1] < 0))
    {
      PushRoot(rs, PolishLowDegree(q, 1, q[0] / (q[0] - q[1]), 0.0, 1.0));
    }
    return;
  }
  const double A = q[0] - 2 * q[1] + q[2], B = 2 * (q[1] - q[0]), C = q[0];
  double cuts[3] = { 0.0, 1.0, 1.0 };
  double vals[3] = { q[0], q[2], q[2] };
  int ncut = 2;
  if (A != 0)
  {
    const double tm = (q[0] - q[1]) / A;
    if (tm > 0 && tm < 1)
    {
      const double s = 1.0 - tm;
      const double qm = s * (s * q[0] + tm * q[1]) + tm * (s * q[1] + tm * q[2]);
      if (std::fabs(qm) <= rs.Noise)
      {
        PushRoot(rs, tm); // tangent: double root within round-off
        return;
      }
      cuts[1] = tm;
      vals[1] = qm;
      ncut = 3;
    }
  }
  double r1 = 0.5, r2 = 0.5;
  if (A == 0)
  {
    r1 = r2 = (B != 0) ? -C / B : 0.5;
  }
  else
  {
    const double disc = std::max(0.0, B * B - 4 * A * C);
    const double qq = -0.5 * (B + std::copysign(std::sqrt(disc), B));
    r1 = qq / A;
    r2 = (qq != 0) ? C / qq : r1;
  }
  for (int k = 0; k + 1 < ncut; ++k)
  {
    const double a = cuts[k], b = cuts[k + 1], qa = vals[k], qb = vals[k + 1];
    if ((qa < 0 && qb > 0) || (qa > 0 && qb < 0))
    {
      // The closed-form root nearest the bracket, clamped into it.
      auto dist = [&](double r) { return r < a ? a - r : (r > b ? r - b : 0.0); };
      double x = dist(r1) <= dist(r2) ? r1 : r2;
      x = std::min(b, std::max(a, x));
      PushRoot(rs, PolishLowDegree(q, 2, x, a, b));
    }
  }
}
} // namespace detail

/// All t in [0, 1] with p(t) = value, sorted ascending; returns the count
/// (at most maxRoots; the first maxRoots in order are kept).
///
/// Method: convex-hull exclusion + Descartes' rule on the Bernstein coefficients
/// of q = p - value, midpoint subdivision until an interval holds exactly one
/// sign change with opposite end values, then safeguarded Newton on p itself to
/// round-off. Guarantees and limits:
/// - A transversal crossing (q changes sign) is never lost: the end coefficients
///   of a subinterval are q's values there, so a sign change always survives in
///   some child and is finally bracketed and polished.
/// - End points where p == value exactly are reported exactly (0 or 1).
/// - Tangent / multiple roots: where q stays within round-off of 0 (coefficients
///   below ~64 eps * scale) the interval is reported by one point; a double root
///   may therefore appear once or twice (two points within ~sqrt(eps) of it), or
///   not at all if round-off puts p just on one side. Either is harmless for
///   splitting a segment at transfer-function breakpoints.
/// - p == value identically (to round-off) returns 0: there is no isolated root.
/// - Limits: depth kRootMaxDepth (52) and kRootMaxIntervals (4096) visited
///   intervals; reported roots closer than 1e-14 are merged.
inline int RootsInUnitInterval(const BernsteinPoly& p, double value, double roots[], int maxRoots)
{
  if (maxRoots <= 0)
  {
    return 0;
  }
  const int n = p.Degree;
  double q[kMaxPolyDegree + 1] = {};
  double scale = std::fabs(value);
  for (int i = 0; i <= n; ++i)
  {
    q[i] = p.C[i] - value;
    scale = std::max(scale, std::fabs(p.C[i]));
  }
  detail::RootSearch rs{ &p, value, 64 * DBL_EPSILON * scale, roots, maxRoots, 0,
    kRootMaxIntervals };
  double amax = 0;
  for (int i = 0; i <= n; ++i)
  {
    amax = std::max(amax, std::fabs(q[i]));
  }
  if (amax <= rs.Noise)
  {
    return 0;
  }
  // The search on q scaled to a largest coefficient near 1: the quadratic's
  // closed form squares coefficients, which under- or overflows beyond about
  // 1e+-154. A power of two scales every step exactly, so nothing else moves.
  if (std::isfinite(amax))
  {
    const double k = std::ldexp(1.0, -std::ilogb(amax));
    for (int i = 0; i <= n; ++i)
    {
      q[i] *= k;
    }
    rs.Noise *= k;
  }
  if (q[0] == 0)
  {
    detail::PushRoot(rs, 0.0);
  }
  if (n > 0 && n <= 2)
  {
    detail::RootsLowDegree(rs, q, n);
  }
  else if (n > 2)
  {
    detail::RootsRec(rs, q, n, 0.0, 1.0, 0);
  }
  if (q[n] == 0 && n > 0)
  {
    detail::PushRoot(rs, 1.0);
  }
  // Polishing may move a root slightly past a neighbour: sort (tiny n), merge.
  for (int i = 1; i < rs.Count; ++i)
  {
    const double x = roots[i];
    int j = i - 1;
    while (j >= 0 && roots[j] > x)
    {
      roots[j + 1] = roots[j];
      --j;
    }
    roots[j + 1] = x;
  }
  int m = 0;
  for (int i = 0; i < rs.Count; ++i)
  {
    if (m == 0 || roots[i] - roots[m - 1] > 1e-14)
    {
      roots[m++] = roots[i];
    }
  }
  return m;
}

/// A t in (0, 1) where p crosses Level.
struct LevelCrossing
{
  double T;
  double Level;
};

/// Every t in (0, 1) where p crosses one of the levels (ascending, any count),
/// in no particular order; returns the count (at most maxOut are written, the
/// return value says how many there are). This is the splitting step of the
/// transfer-function integral, one root search for all levels instead of one
/// per level: the extrema of p (roots of p', RootsInUnitInterval) cut [0, 1]
/// into monotone pieces, and each level strictly between a piece's end values
/// is crossed there exactly once, found by safeguarded Newton (PolishRoot) to
/// the round-off of p. Guarantee as RootsInUnitInterval's: a sign change of
/// p' is never lost, so the pieces are monotone and no transversal crossing
/// is lost; a level touched at an extremum (no crossing) is not reported, nor
/// one met exactly at a piece end inside (0, 1) unless it is crossed there (it
/// is then reported once, at that end).
inline int LevelCrossings(
  const BernsteinPoly& p, const double* levels, int nLevels, LevelCrossing out[], int maxOut)
{
  const int n = p.Degree;
  if (n == 0 || nLevels <= 0)
  {
    return 0;
  }
  double cuts[kMaxPolyDegree + 2];
  int nc = 0;
  cuts[nc++] = 0.0;
  if (n >= 2)
  {
    const BernsteinPoly d = Derivative(p);
    double crit[kMaxPolyDegree + 1];
    const int nr = RootsInUnitInterval(d, 0.0, crit, kMaxPolyDegree);
    for (int i = 0; i < nr; ++i)
    {
      if (crit[i] > cuts[nc - 1] && crit[i] < 1.0)
      {
        cuts[nc++] = crit[i];
      }
    }
  }
  cuts[nc++] = 1.0;
  int count = 0;
  double va = p.C[0];
  for (int k = 0; k + 1 < nc; ++k)
  {
    const double a = cuts[k], b = cuts[k + 1];
    const double vb = (b >= 1.0) ? p.C[n] : Eval(p, b);
    const double lo = std::min(va, vb), hi = std::max(va, vb);
    // Levels strictly inside (lo, hi); one met exactly at an inner cut b is
    // taken at b when the next piece carries p on past it.
    const double* first = std::upper_bound(levels, levels + nLevels, lo);
    const double* last = std::lower_bound(levels, levels + nLevels, hi);
    // Levels ascend, so on a rising piece their crossings move right, on a
    // falling one left: each crossing narrows the bracket of the next, and a
    // Newton step from it (its slope is known) starts the next search. Levels
    // of one narrow peak lie close together, where that guess is near exact:
    // Figure 7 took 10.8 iterations per crossing from the secant guess alone.
    const bool rising = vb > va;
    double ca = a, cb = b; // bracket of the remaining crossings
    double tPrev = 0, lPrev = 0, dPrev = 0;
    bool havePrev = false;
    for (const double* l = first; l < last; ++l)
    {
      if (count < maxOut)
      {
        detail::RootSearch rs{ &p, *l, 0, nullptr, 0, 0, 0 };
        const double qa = (ca == a) ? va : lPrev; // p(ca), p(cb) (in exact arithmetic)
        const double qb = (cb == b) ? vb : lPrev;
        double guess = ca + (cb - ca) * (*l - qa) / (qb - qa);
        if (havePrev && dPrev != 0)
        {
          const double g = tPrev + (*l - lPrev) / dPrev;
          if (g > ca && g < cb)
          {
            guess = g;
          }
        }
        double slope = 0;
        const double t = detail::PolishRoot(rs, ca, cb, va - *l, guess, &slope);
        out[count] = { t, *l };
        tPrev = t;
        lPrev = *l;
        dPrev = slope;
        havePrev = true;
        (rising ? ca : cb) = t;
      }
      ++count;
    }
    if (b < 1.0 && std::binary_search(levels, levels + nLevels, vb))
    {
      const double vn = (k + 2 < nc && cuts[k + 2] < 1.0) ? Eval(p, cuts[k + 2]) : p.C[n];
      if ((va < vb && vn > vb) || (va > vb && vn < vb))
      {
        if (count < maxOut)
        {
          out[count] = { b, vb };
        }
        ++count;
      }
    }
    va = vb;
  }
  return count;
}

} // namespace cq

#endif
