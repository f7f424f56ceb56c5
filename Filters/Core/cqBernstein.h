// SPDX-License-Identifier: BSD-3-Clause
// Univariate polynomials on [0, 1] in Bernstein-Bezier form: the field along one
// ray segment. No VTK includes (see cqTypes.h); inline, no heap allocation.
//
//   p(t) = sum_i C[i] B_i^n(t),  B_i^n(t) = binom(n, i) (1 - t)^(n - i) t^i.
//
// Bernstein form is used because (a) the coefficients bound the polynomial
// (convex hull), which drives root isolation and transfer-function culling, and
// (b) evaluation (Horner on the weighted terms) and de Casteljau subdivision
// are backward stable and exact at the end points (p(0) = C[0], p(1) = C[n] bit for bit), so
// neighbouring segments of a ray stay C0 at their shared points.
#ifndef cqBernstein_h
#define cqBernstein_h

#include <algorithm>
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
  double Inv[kMaxPolyDegree + 1][kMaxPolyDegree + 1] = {}; ///< 1 / B (rounded once)
  constexpr BinomialTable()
  {
    for (int n = 0; n <= kMaxPolyDegree; ++n)
    {
      B[n][0] = 1;
      for (int i = 1; i <= n; ++i)
      {
        B[n][i] = B[n - 1][i - 1] + (i < n ? B[n - 1][i] : 0.0);
      }
      for (int i = 0; i <= n; ++i)
      {
        Inv[n][i] = 1.0 / B[n][i];
      }
    }
  }
};
inline constexpr BinomialTable kBinomial{};

/// Power coefficients a[0..k] to Bernstein on [0, 1]:
/// C_i = sum_{j <= i} binom(i, j) / binom(k, j) a_j, the division taken once
/// per term from the table (no divide in the loop; the series' hot path).
inline void MonomialToBernstein(const double* a, int k, BernsteinPoly& p)
{
  const BinomialTable& bin = kBinomial;
  double s[kMaxPolyDegree + 1];
  for (int j = 0; j <= k; ++j)
  {
    s[j] = a[j] * bin.Inv[k][j];
  }
  p.Degree = k;
  for (int i = 0; i <= k; ++i)
  {
    double b = 0;
    for (int j = 0; j <= i; ++j)
    {
      b += bin.B[i][j] * s[j];
    }
    p.C[i] = b;
  }
}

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

} // namespace cq

#endif
