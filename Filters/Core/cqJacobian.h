// SPDX-License-Identifier: BSD-3-Clause
// The Jacobian dX/d(u, v, w) of a quadratic tetrahedron: evaluation, determinant,
// the 3x3 solves of the inversion and of gradients, the physical gradient of a
// scalar field, and ElementSize, the length every tolerance is relative to.
#ifndef cqJacobian_h
#define cqJacobian_h

#include "cqBasis.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>

namespace cq
{

/// Columns dX/du, dX/dv, dX/dw.
struct Jacobian
{
  Vec3 Col[3];
};

inline Jacobian EvalJacobian(const BezierTet& b, const Vec3& uvw)
{
  double dB[3][10];
  BernsteinDerivatives(uvw, dB);
  Jacobian J;
  for (int i = 1; i < 10; ++i)
  {
    const Vec3 d = b.P[i] - b.P[0]; // sum_i dB_i = 0, so P0 drops out exactly
    for (int a = 0; a < 3; ++a)
    {
      J.Col[a] += dB[a][i] * d;
    }
  }
  return J;
}

inline double Det(const Jacobian& J)
{
  return Det3(J.Col[0], J.Col[1], J.Col[2]);
}

/// Relative singularity threshold of SolveJacobian: |det| <= kSingularRel * |c0||c1||c2|
/// (Hadamard ratio, 1 for orthogonal columns). Below 1e-14 the relative error of the
/// solution, about eps / ratio, exceeds a few percent: no usable digits are left.
constexpr double kSingularRel = 1e-14;

/// Solve J x = rhs by Cramer's rule: for predictors (ray tangents carried into
/// parameter space, warm starts), where a few ulp more than SolveJacobian's
/// pivoted elimination do not matter and its normalisations (three square
/// roots, four divisions) would dominate. Same singularity test as SolveJacobian,
/// on squares: false (x untouched) when |det| <= kSingularRel |c0| |c1| |c2|
/// or the result is not finite.
inline bool SolveJacobianCramer(const Jacobian& J, const Vec3& rhs, Vec3& x)
{
  const Vec3& c0 = J.Col[0];
  const Vec3& c1 = J.Col[1];
  const Vec3& c2 = J.Col[2];
  const Vec3 r0 = Cross(c1, c2);
  const double det = Dot(c0, r0);
  const double n2 = Dot(c0, c0) * Dot(c1, c1) * Dot(c2, c2);
  if (!(det * det > kSingularRel * kSingularRel * n2))
  {
    return false;
  }
  const double inv = 1.0 / det;
  const Vec3 y(Dot(rhs, r0) * inv, Dot(c0, Cross(rhs, c2)) * inv, Dot(c0, Cross(c1, rhs)) * inv);
  if (!(std::isfinite(y.x) && std::isfinite(y.y) && std::isfinite(y.z)))
  {
    return false;
  }
  x = y;
  return true;
}

/// Solve J x = rhs by Gaussian elimination with partial pivoting. Returns false (x
/// untouched) when J is singular relative to the size of its columns (kSingularRel)
/// or contains non-finite values.
inline bool SolveJacobian(const Jacobian& J, const Vec3& rhs, Vec3& x)
{
  // Scale by the largest entry first (the solution is unchanged) so that column norms
  // neither under- nor overflow for tiny or huge elements.
  double big = 0.0;
  for (int c = 0; c < 3; ++c)
  {
    for (int r = 0; r < 3; ++r)
    {
      big = std::max(big, std::fabs(J.Col[c][r]));
    }
  }
  if (!(big > 0.0) || !std::isfinite(big))
  {
    return false;
  }
  const double inv = 1.0 / big;
  Vec3 col[3];
  double n[3];
  for (int c = 0; c < 3; ++c)
  {
    col[c] = inv * J.Col[c];
    n[c] = Norm(col[c]);
    if (!(n[c] > 0.0))
    {
      return false;
    }
  }
  // Hadamard ratio |det| / (|c0| |c1| |c2|) from unit columns.
  const double ratio = Det3((1.0 / n[0]) * col[0], (1.0 / n[1]) * col[1], (1.0 / n[2]) * col[2]);
  if (!(std::fabs(ratio) > kSingularRel))
  {
    return false;
  }
  double A[3][4];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      A[r][c] = col[c][r];
    }
    A[r][3] = inv * rhs[r];
  }
  for (int c = 0; c < 3; ++c)
  {
    int p = c;
    for (int r = c + 1; r < 3; ++r)
    {
      if (std::fabs(A[r][c]) > std::fabs(A[p][c]))
      {
        p = r;
      }
    }
    if (p != c)
    {
      for (int k = 0; k < 4; ++k)
      {
        std::swap(A[p][k], A[c][k]);
      }
    }
    if (A[c][c] == 0.0)
    {
      return false;
    }
    for (int r = c + 1; r < 3; ++r)
    {
      const double m = A[r][c] / A[c][c];
      for (int k = c; k < 4; ++k)
      {
        A[r][k] -= m * A[c][k];
      }
    }
  }
  Vec3 y;
  for (int r = 2; r >= 0; --r)
  {
    double s = A[r][3];
    for (int k = r + 1; k < 3; ++k)
    {
      s -= A[r][k] * y[k];
    }
    y[r] = s / A[r][r];
  }
  if (!std::isfinite(y.x) || !std::isfinite(y.y) || !std::isfinite(y.z))
  {
    return false;
  }
  x = y;
  return true;
}

/// (df/du, df/dv, df/dw) of a scalar Bezier field.
inline Vec3 EvalScalarGradientParam(const double bezier[10], const Vec3& uvw)
{
  double dB[3][10];
  BernsteinDerivatives(uvw, dB);
  Vec3 g;
  for (int i = 1; i < 10; ++i)
  {
    const double d = bezier[i] - bezier[0];
    for (int a = 0; a < 3; ++a)
    {
      g[a] += dB[a][i] * d;
    }
  }
  return g;
}

/// Physical gradient grad_x f = J^{-T} (df/du, df/dv, df/dw). Returns (0, 0, 0)
/// where J is singular (SolveJacobian fails): a benign value for shading.
inline Vec3 EvalScalarGradient(const BezierTet& b, const double bezier[10], const Vec3& uvw)
{
  const Jacobian J = EvalJacobian(b, uvw);
  Jacobian JT;
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      JT.Col[c][r] = J.Col[r][c];
    }
  }
  Vec3 grad;
  if (!SolveJacobian(JT, EvalScalarGradientParam(bezier, uvw), grad))
  {
    return Vec3();
  }
  return grad;
}

/// Size of an element: the longest corner-to-corner distance (the diameter of
/// its corner tetrahedron). Falls back to the largest |P_i - P0| over all control
/// points when the corners coincide. 0 only for a fully collapsed element.
inline double ElementSize(const BezierTet& b)
{
  double L = 0.0;
  for (int e = 0; e < 6; ++e)
  {
    L = std::max(L, Norm(b.P[kTetEdge[e][1]] - b.P[kTetEdge[e][0]]));
  }
  if (!(L > 0.0))
  {
    for (int i = 1; i < 10; ++i)
    {
      L = std::max(L, Norm(b.P[i] - b.P[0]));
    }
  }
  return L;
}

} // namespace cq

#endif
