// SPDX-License-Identifier: BSD-3-Clause
// Fitting a smooth function on [0, 1] by a polynomial in Bernstein form:
// interpolation at Chebyshev-Lobatto points (InterpolateLobatto) and the
// adaptive fit of a segment's field (FitAdaptive).
#ifndef cqChebyshevFit_h
#define cqChebyshevFit_h

#include "cqBernstein.h"

#include <algorithm>
#include <cmath>

namespace cq
{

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
/// grid (FitAdaptive reuses samples). Tables are built once in long double
/// (cqChebyshevFit.cxx).
struct ChebyshevTables
{
  double Nodes[kMaxPolyDegree + 1][kMaxPolyDegree + 1];
  double D[kMaxPolyDegree + 1][kMaxPolyDegree + 1][kMaxPolyDegree + 1];
  double M[kMaxPolyDegree + 1][kMaxPolyDegree + 1][kMaxPolyDegree + 1];

  ChebyshevTables();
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
