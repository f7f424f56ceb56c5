// SPDX-License-Identifier: BSD-3-Clause
// Univariate polynomials on [0, 1] in Bernstein-Bezier form: the field along one
// ray segment. No VTK includes (see cqTypes.h); header-only, no heap allocation.
//
//   p(t) = sum_i C[i] B_i^n(t),  B_i^n(t) = binom(n, i) (1 - t)^(n - i) t^i.
//
// Bernstein form is used because (a) the coefficients bound the polynomial
// (convex hull), which drives root isolation and transfer-function culling, and
// (b) evaluation (Horner on the weighted terms) and de Casteljau subdivision
// are backward stable and exact at the end points (p(0) = C[0], p(1) = C[n] bit for bit), so
// neighbouring segments of a ray stay C0 at their shared points.
#ifndef cqPolynomial_h
#define cqPolynomial_h

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace cq
{

constexpr int kMaxPolyDegree = 16;

/// p(t) = sum_{i=0}^{Degree} C[i] B_i^Degree(t), t in [0, 1]. Plain aggregate:
/// coefficients beyond Degree are unused and may be uninitialised.
struct BernsteinPoly
{
  int Degree;
  double C[kMaxPolyDegree + 1];
};

/// Root isolation limits (RootsInUnitInterval): subdivision stops at this depth
/// (interval width 2^-52) and after this many visited intervals, so pathological
/// input costs bounded time.
constexpr int kRootMaxDepth = 52;
constexpr int kRootMaxIntervals = 4096;

//------------------------------------------------------------------------------
// Construction
//------------------------------------------------------------------------------

/// Constant polynomial of degree 0.
inline BernsteinPoly Constant(double c)
{
  BernsteinPoly p;
  p.Degree = 0;
  p.C[0] = c;
  return p;
}

/// Quadratic from its three Bezier coefficients (the paper's C^c(t) =
/// sum c_i B_i^2(t), eq. 5).
inline BernsteinPoly FromQuadratic(double c0, double c1, double c2)
{
  BernsteinPoly p;
  p.Degree = 2;
  p.C[0] = c0;
  p.C[1] = c1;
  p.C[2] = c2;
  return p;
}

/// The paper's fit (eq. 7): the quadratic interpolating the samples f(0),
/// f(1/2), f(1); c1 = 2 f(1/2) - (f(0) + f(1)) / 2. Exact for quadratic fields.
inline BernsteinPoly FromQuadraticSamples(double f0, double fHalf, double f1)
{
  return FromQuadratic(f0, 2.0 * fHalf - 0.5 * (f0 + f1), f1);
}

/// From monomial coefficients a[0..degree] (p = sum a_j t^j). Conversion:
/// C_i = sum_{j <= i} binom(i, j) / binom(n, j) a_j. Fine for tests and
/// low degrees; the monomial basis itself is the ill-conditioned side.
inline BernsteinPoly FromMonomial(const double a[], int degree)
{
  BernsteinPoly p;
  p.Degree = degree;
  for (int i = 0; i <= degree; ++i)
  {
    double s = 0;
    double bij = 1; // binom(i, j)
    double bnj = 1; // binom(n, j)
    for (int j = 0; j <= i; ++j)
    {
      s += bij / bnj * a[j];
      bij = bij * (i - j) / (j + 1);
      bnj = bnj * (degree - j) / (j + 1);
    }
    p.C[i] = s;
  }
  return p;
}

//------------------------------------------------------------------------------
// Evaluation, derivative, subdivision, bounds, degree elevation
//------------------------------------------------------------------------------

namespace detail
{
/// binom(n, i) for n <= kMaxPolyDegree, exact in double.
struct BinomialTable
{
  double B[kMaxPolyDegree + 1][kMaxPolyDegree + 1] = {};
  constexpr BinomialTable()
  {
    for (int n = 0; n <= kMaxPolyDegree; ++n)
    {
      B[n][0] = 1;
      for (int i = 1; i <= n; ++i)
      {
        B[n][i] = B[n - 1][i - 1] + (i < n ? B[n - 1][i] : 0.0);
      }
    }
  }
};
inline constexpr BinomialTable kBinomial{};

/// b^n (n >= 0) by squaring: ~log2(n) dependent products instead of n - 1
/// (that loop was 6 % of Figure 7's instructions, and its chain delayed every
/// quadrature node). Exact for b = 0 and b = 1.
inline double PowN(double b, int n)
{
  double r = 1;
  for (int e = n; e > 0; e >>= 1)
  {
    if (e & 1)
    {
      r *= b;
    }
    b *= b;
  }
  return r;
}
} // namespace detail

/// Evaluation in O(n): Horner's scheme on the binomially weighted terms in
/// q = t / (1 - t) for t <= 1/2 (times (1 - t)^n), in q = (1 - t) / t above
/// (times t^n), so |q| <= 1 on [0, 1] and every weight is positive: the same
/// backward error class as de Casteljau (Schumaker and Volk 1986) at a
/// fraction of its n^2 / 2 operations, which matters in the integrators
/// (degree 8 to 16 at every quadrature node). Exact at t = 0 and t = 1.
inline double Eval(const BernsteinPoly& p, double t)
{
  const int n = p.Degree;
  if (n == 0)
  {
    return p.C[0];
  }
  const double s = 1.0 - t;
  if (n == 2)
  {
    // The hot case (linear-edge elements), unrolled.
    const double b0 = s * p.C[0] + t * p.C[1];
    const double b1 = s * p.C[1] + t * p.C[2];
    return s * b0 + t * b1;
  }
  const double* w = detail::kBinomial.B[n];
  double acc, pw, q;
  if (t <= 0.5)
  {
    q = t / s;
    pw = s;
    acc = p.C[n];
    for (int i = n - 1; i >= 0; --i)
    {
      acc = acc * q + w[i] * p.C[i];
    }
  }
  else
  {
    q = s / t;
    pw = t;
    acc = p.C[0];
    for (int i = 1; i <= n; ++i)
    {
      acc = acc * q + w[i] * p.C[i];
    }
  }
  return acc * detail::PowN(pw, n);
}

/// Eval at M points at once, bit for bit Eval's results (the same operations
/// per point), with the M Horner chains interleaved: each chain is n dependent
/// products, so one point at a time the quadrature nodes waited on each other.
template <int M>
inline void EvalMany(const BernsteinPoly& p, const double* t, double* out)
{
  const int n = p.Degree;
  if (n <= 2)
  {
    for (int m = 0; m < M; ++m)
    {
      out[m] = Eval(p, t[m]);
    }
    return;
  }
  const double* w = detail::kBinomial.B[n];
  double q[M], pw[M], acc[M];
  bool up[M]; // t > 1/2: Eval's second branch, coefficients in ascending order
  for (int m = 0; m < M; ++m)
  {
    const double s = 1.0 - t[m];
    up[m] = !(t[m] <= 0.5);
    q[m] = up[m] ? s / t[m] : t[m] / s;
    pw[m] = up[m] ? t[m] : s;
    acc[m] = up[m] ? p.C[0] : p.C[n];
  }
  for (int k = 1; k <= n; ++k)
  {
    for (int m = 0; m < M; ++m)
    {
      const int i = up[m] ? k : n - k;
      acc[m] = acc[m] * q[m] + w[i] * p.C[i];
    }
  }
  for (int m = 0; m < M; ++m)
  {
    out[m] = acc[m] * detail::PowN(pw[m], n);
  }
}

/// Value and first derivative, each by Eval (O(n)).
inline double EvalWithDerivative(const BernsteinPoly& p, double t, double& dpdt)
{
  const int n = p.Degree;
  if (n == 0)
  {
    dpdt = 0;
    return p.C[0];
  }
  BernsteinPoly d;
  d.Degree = n - 1;
  for (int i = 0; i < n; ++i)
  {
    d.C[i] = n * (p.C[i + 1] - p.C[i]);
  }
  dpdt = Eval(d, t);
  return Eval(p, t);
}

/// p' as a polynomial of degree n - 1 (degree 0 stays degree 0, value 0).
inline BernsteinPoly Derivative(const BernsteinPoly& p)
{
  BernsteinPoly d;
  if (p.Degree == 0)
  {
    d.Degree = 0;
    d.C[0] = 0;
    return d;
  }
  d.Degree = p.Degree - 1;
  for (int i = 0; i < p.Degree; ++i)
  {
    d.C[i] = p.Degree * (p.C[i + 1] - p.C[i]);
  }
  return d;
}

/// Subdivide at t: left(u) = p(t u), right(u) = p(t + (1 - t) u). The shared
/// coefficient left.C[n] == right.C[0] is the same double.
inline void Split(const BernsteinPoly& p, double t, BernsteinPoly& left, BernsteinPoly& right)
{
  const int n = p.Degree;
  const double s = 1.0 - t;
  double b[kMaxPolyDegree + 1] = {};
  for (int i = 0; i <= n; ++i)
  {
    b[i] = p.C[i];
  }
  left.Degree = n;
  right.Degree = n;
  left.C[0] = b[0];
  right.C[n] = b[n];
  for (int r = 1; r <= n; ++r)
  {
    for (int i = 0; i <= n - r; ++i)
    {
      b[i] = s * b[i] + t * b[i + 1];
    }
    left.C[r] = b[0];
    right.C[n - r] = b[n - r];
  }
}

/// The restriction of p to [a, b] (0 <= a < b <= 1), reparametrised to [0, 1].
inline BernsteinPoly Restrict(const BernsteinPoly& p, double a, double b)
{
  BernsteinPoly l, r, out;
  if (b >= 1.0)
  {
    if (a <= 0.0)
    {
      return p;
    }
    Split(p, a, l, r);
    return r;
  }
  Split(p, b, l, r); // l covers [0, b]
  if (a <= 0.0)
  {
    return l;
  }
  Split(l, a / b, r, out);
  return out;
}

/// Convex-hull bounds: lo <= p(t) <= hi for all t in [0, 1].
inline void CoefficientBounds(const BernsteinPoly& p, double& lo, double& hi)
{
  lo = hi = p.C[0];
  for (int i = 1; i <= p.Degree; ++i)
  {
    lo = std::min(lo, p.C[i]);
    hi = std::max(hi, p.C[i]);
  }
}

/// Degree elevation to newDegree (p.Degree <= newDegree <= kMaxPolyDegree; values
/// outside are clamped to that range). The polynomial is unchanged.
inline BernsteinPoly Elevate(const BernsteinPoly& p, int newDegree)
{
  BernsteinPoly q = p;
  newDegree = std::min(newDegree, kMaxPolyDegree);
  while (q.Degree < newDegree)
  {
    const int n1 = q.Degree + 1;
    double c[kMaxPolyDegree + 1];
    c[0] = q.C[0];
    c[n1] = q.C[q.Degree];
    for (int i = 1; i < n1; ++i)
    {
      const double w = static_cast<double>(i) / n1;
      c[i] = w * q.C[i - 1] + (1.0 - w) * q.C[i];
    }
    q.Degree = n1;
    for (int i = 0; i <= n1; ++i)
    {
      q.C[i] = c[i];
    }
  }
  return q;
}

//------------------------------------------------------------------------------
// Roots
//------------------------------------------------------------------------------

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

//------------------------------------------------------------------------------
// Fitting a smooth function by interpolation at Chebyshev-Lobatto points
//------------------------------------------------------------------------------

namespace detail
{
/// Nodes t_j = sin^2(j pi / (2n)) = (1 - cos(j pi / n)) / 2, j = 0..n, and the
/// two matrices of the values-to-Bernstein map: D_n (values -> Chebyshev
/// coefficients, the DCT-I, perfectly conditioned) and M_n (Chebyshev ->
/// Bernstein, M[i][k] = coefficient i of T_k(2t - 1) elevated to degree n:
/// sum_j (-1)^(k-j) binom(2k, 2j) binom(n-k, i-j) / binom(n, i)). Going through
/// Chebyshev coefficients keeps the round-off small for smooth f: the large
/// entries of M (up to ~5e4 at n = 16) only multiply the tiny high-order
/// coefficients, whereas the direct inverse of the Bernstein-Vandermonde matrix
/// cancels large terms for every input (~2e-13 error at n = 15 for a constant).
/// The Lobatto (extrema) points contain t = 0 and t = 1, so the fit interpolates
/// the caller's exact end values, and the degree-2n grid contains the degree-n
/// grid (FitAdaptive reuses samples). Tables are built once in long double.
struct ChebyshevTables
{
  double Nodes[kMaxPolyDegree + 1][kMaxPolyDegree + 1];
  double D[kMaxPolyDegree + 1][kMaxPolyDegree + 1][kMaxPolyDegree + 1];
  double M[kMaxPolyDegree + 1][kMaxPolyDegree + 1][kMaxPolyDegree + 1];

  ChebyshevTables()
  {
    const long double pi = 3.141592653589793238462643383279502884L;
    long double binom[2 * kMaxPolyDegree + 1][2 * kMaxPolyDegree + 1] = {};
    for (int a = 0; a <= 2 * kMaxPolyDegree; ++a)
    {
      binom[a][0] = 1;
      for (int b = 1; b <= a; ++b)
      {
        binom[a][b] = binom[a - 1][b - 1] + (b <= a - 1 ? binom[a - 1][b] : 0.0L);
      }
    }
    Nodes[0][0] = 0.5;
    D[0][0][0] = 1;
    M[0][0][0] = 1;
    for (int n = 1; n <= kMaxPolyDegree; ++n)
    {
      for (int j = 0; 2 * j <= n; ++j)
      {
        const long double sj = std::sin(j * pi / (2 * n));
        Nodes[n][j] = static_cast<double>(sj * sj);
        Nodes[n][n - j] = static_cast<double>(1.0L - sj * sj);
      }
      if (n % 2 == 0)
      {
        Nodes[n][n / 2] = 0.5;
      }
      // x_j = 2 t_j - 1 = -cos(j pi / n): T_k(x_j) = (-1)^k cos(k j pi / n).
      for (int k = 0; k <= n; ++k)
      {
        for (int j = 0; j <= n; ++j)
        {
          long double d = (2.0L / n) * std::cos(pi * ((k * j) % (2 * n)) / n);
          d *= (k % 2) ? -1.0L : 1.0L;
          if (j == 0 || j == n)
          {
            d *= 0.5L;
          }
          if (k == 0 || k == n)
          {
            d *= 0.5L;
          }
          D[n][k][j] = static_cast<double>(d);
        }
      }
      for (int i = 0; i <= n; ++i)
      {
        for (int k = 0; k <= n; ++k)
        {
          long double s = 0;
          for (int j = std::max(0, i + k - n); j <= std::min(i, k); ++j)
          {
            const long double term = binom[2 * k][2 * j] * binom[n - k][i - j];
            s += ((k - j) % 2) ? -term : term;
          }
          M[n][i][k] = static_cast<double>(s / binom[n][i]);
        }
      }
    }
  }
};

inline const ChebyshevTables& GetChebyshevTables()
{
  static const ChebyshevTables tables; // thread-safe one-time initialisation
  return tables;
}

/// Bernstein coefficients of the interpolant of values v[0..n] at the degree-n
/// Lobatto nodes; the end coefficients are set to the samples exactly.
inline BernsteinPoly InterpolateLobatto(const double* v, int n)
{
  const ChebyshevTables& tab = GetChebyshevTables();
  double a[kMaxPolyDegree + 1];
  for (int k = 0; k <= n; ++k)
  {
    double s = 0;
    for (int j = 0; j <= n; ++j)
    {
      s += tab.D[n][k][j] * v[j];
    }
    a[k] = s;
  }
  BernsteinPoly p;
  p.Degree = n;
  for (int i = 0; i <= n; ++i)
  {
    double s = 0;
    for (int k = n; k >= 0; --k) // small high-order terms first
    {
      s += tab.M[n][i][k] * a[k];
    }
    p.C[i] = s;
  }
  p.C[0] = v[0];
  p.C[n] = v[n];
  return p;
}
} // namespace detail

/// Chebyshev-Lobatto node j of degree n (0 <= j <= n <= kMaxPolyDegree).
inline double LobattoNode(int n, int j)
{
  return detail::GetChebyshevTables().Nodes[n][j];
}

/// Interpolate f (a callable double(double t)) at the degree + 1 Chebyshev-
/// Lobatto points of [0, 1] (t = 0 and t = 1 included) and return the
/// interpolant in Bernstein form. degree is clamped to [0, kMaxPolyDegree];
/// degree 0 uses the single node t = 1/2. Exact (to ~1e-14 relative) for
/// polynomials of degree <= degree; f is called degree + 1 times.
template <class F>
BernsteinPoly FitChebyshev(F f, int degree)
{
  degree = std::max(0, std::min(degree, kMaxPolyDegree));
  double v[kMaxPolyDegree + 1];
  for (int j = 0; j <= degree; ++j)
  {
    v[j] = f(LobattoNode(degree, j));
  }
  return detail::InterpolateLobatto(v, degree);
}

struct FitResult
{
  BernsteinPoly P;
  double ErrorEstimate; ///< max |P - f| at fresh samples not used by the fit
  int Evaluations;      ///< calls of f
  bool Converged;       ///< ErrorEstimate <= absTol
};

/// Adaptive fit: degrees 2, 4, 8, 16 (capped at maxDegree, rounded down to a
/// power of two; maxDegree 1 gives a linear fit). The degree-n interpolant is
/// checked against f at the n new nodes of the degree-2n Lobatto grid, which
/// are fresh samples for P_n and are reused by P_2n, so a level costs only n new
/// evaluations. The first P_n whose deviation there is <= absTol is returned
/// (the lowest degree that verifiably meets the tolerance: cheaper downstream).
/// At the top degree the check uses n extra samples at the midpoints (in
/// angle) of the grid, so at most 2 maxDegree + 1 evaluations (33).
/// Converged == false means the top degree still deviates by more than absTol;
/// the caller then subdivides the segment. The returned P always interpolates
/// f(0) and f(1) exactly. ErrorEstimate is a sample maximum, typically within a
/// factor ~2 of the true max error for smooth f.
template <class F>
FitResult FitAdaptive(F f, double absTol, int maxDegree = kMaxPolyDegree)
{
  maxDegree = std::max(1, std::min(maxDegree, kMaxPolyDegree));
  int top = 1;
  while (2 * top <= maxDegree)
  {
    top *= 2;
  }
  double v[kMaxPolyDegree + 1]; // samples on the degree-'top' Lobatto grid
  bool have[kMaxPolyDegree + 1] = {};
  FitResult res;
  res.Evaluations = 0;
  auto sample = [&](int j)
  {
    if (!have[j])
    {
      v[j] = f(LobattoNode(top, j));
      have[j] = true;
      ++res.Evaluations;
    }
    return v[j];
  };
  const double pi = 3.141592653589793238462643383279502884;
  for (int n = std::min(2, top); n <= top; n *= 2)
  {
    const int stride = top / n;
    double vn[kMaxPolyDegree + 1] = {};
    for (int j = 0; j <= n; ++j)
    {
      vn[j] = sample(j * stride);
    }
    res.P = detail::InterpolateLobatto(vn, n);
    double err = 0;
    for (int j = 0; j < n; ++j)
    {
      double fj, tj;
      if (n < top)
      {
        const int idx = j * stride + stride / 2; // odd node of the 2n grid
        fj = sample(idx);
        tj = LobattoNode(top, idx);
      }
      else
      {
        const double sj = std::sin((2 * j + 1) * pi / (4 * n));
        tj = sj * sj;
        fj = f(tj);
        ++res.Evaluations;
      }
      const double d = std::fabs(Eval(res.P, tj) - fj);
      err = std::isnan(d) ? HUGE_VAL : std::max(err, d); // NaN samples never converge
    }
    res.ErrorEstimate = err;
    res.Converged = err <= absTol;
    if (res.Converged)
    {
      break;
    }
  }
  return res;
}

} // namespace cq

#endif
