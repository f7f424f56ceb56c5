// SPDX-License-Identifier: BSD-3-Clause
#include "cqElementBounds.h"

#include "cqValidity.h"

#include <algorithm>
#include <cmath>

namespace cq
{

Box3 ElementBounds(const BezierTet& b)
{
  Box3 box;
  for (const Vec3& p : b.P)
  {
    box.Add(p);
  }
  return box;
}

namespace detail
{
/// An upper bound on the spectral norm of the 3x3 matrix with columns (or
/// rows) a[0..2]: the smaller of |A|_F and the square root of the Gershgorin
/// bound on lambda_max(A^T A) (exact for orthogonal columns, where |A|_F is up
/// to sqrt(3) loose). Rounding: 1e-13 relative.
double SpectralNormBound(const Vec3 a[3])
{
  double rowMax = 0, frob2 = 0;
  for (int i = 0; i < 3; ++i)
  {
    double row = 0;
    for (int j = 0; j < 3; ++j)
    {
      row += std::fabs(Dot(a[i], a[j]));
    }
    rowMax = std::max(rowMax, row);
    frob2 += Dot(a[i], a[i]);
  }
  return std::sqrt(std::min(rowMax, frob2)) * (1 + 1e-13);
}

/// What ElementDerivativeBounds works from: the Jacobian J (columns dx/du_a)
/// and grad_u f at the element's corners (both affine in the weights, so any
/// point's values are the weighted corner values), and the constant second
/// derivatives in u of the field, H_ab, and of the map, X_ab, with
/// XNorm >= the norm of the bilinear map (v, w) -> sum_ab X_ab v_a w_b.
struct DerivativeData
{
  Vec3 J[4][3];
  Vec3 G[4];
  double H[3][3];
  Vec3 X[3][3];
  double XNorm;
};

/// Refinement depth of ElementDerivativeBounds: at most 1 + 8 simplices
/// (~1.5 us an element), only where the Jacobian varies by more than an eighth
/// of its smallest singular value. Depth 2 (73 simplices) saves another 2 % of
/// Figure 8's instructions but costs 15-20 us per curved element: 20 s of
/// set-up for a million of them.
constexpr int kDerivativeBoundDepth = 1;

/// ElementDerivativeBounds over the sub-simplex with corner weights Q (rows),
/// raising slope and curvature to its bounds. Weyl: over the simplex
/// sigma_min(J) >= sigma = sigma_min(Jm) - max_k |J_k - Jm|_2 with Jm the mean
/// of its corner values, sigma_min(Jm) >= 1 / |Jm^-1|_2. Along a unit line
/// u' = J^-1 d and f'' = u'^T (H - g . X) u' with g = grad_x f = J^-T grad_u f.
/// At the simplex's gc = Jm^-T (mean grad_u f) the two terms are combined,
/// Mc = H - gc . X and P = Jm^-T Mc Jm^-1 (where they cancel: a field
/// quadratic in x has a constant physical Hessian), and what the simplex adds
/// is bounded apart: u' = Jm^-1 d + delta, |Jm^-1 d| <= 1 / sm,
/// |delta| = |J^-1 (Jm - J) Jm^-1 d| <= dev / (sigma sm) = e, and
/// |g - gc| <= (max_k |G_k - Gm| + dev |gc|) / sigma = dg, so
/// |f''| <= |P| + |Mc| (2 e / sm + e^2) + dg |X| / sigma^2.
void BoundSubTet(
  const DerivativeData& dd, const double Q[4][4], int depth, double& slope, double& curvature)
{
  Vec3 jk[4][3], gk[4], jm[3], gm;
  double g = 0;
  for (int k = 0; k < 4; ++k)
  {
    for (int i = 0; i < 4; ++i)
    {
      for (int a = 0; a < 3; ++a)
      {
        jk[k][a] += Q[k][i] * dd.J[i][a];
      }
      gk[k] += Q[k][i] * dd.G[i];
    }
    for (int a = 0; a < 3; ++a)
    {
      jm[a] += 0.25 * jk[k][a];
    }
    gm += 0.25 * gk[k];
    g = std::max(g, Norm(gk[k]));
  }
  double dev = 0, devG = 0;
  for (int k = 0; k < 4; ++k)
  {
    const Vec3 d[3] = { jk[k][0] - jm[0], jk[k][1] - jm[1], jk[k][2] - jm[2] };
    dev = std::max(dev, SpectralNormBound(d));
    devG = std::max(devG, Norm(gk[k] - gm));
  }
  // The corner values carry a few ulp of |J| and |G| from the weighting.
  dev += 1e-14 * SpectralNormBound(jm);
  devG += 1e-14 * g;
  // Jm^-1 has the rows r_a / det.
  const Vec3 r[3] = { Cross(jm[1], jm[2]), Cross(jm[2], jm[0]), Cross(jm[0], jm[1]) };
  const double det = Dot(jm[0], r[0]);
  const double sm = std::fabs(det) / SpectralNormBound(r) * (1 - 1e-13);
  if (depth < kDerivativeBoundDepth && dev > 0.125 * sm)
  {
    double kids[8][4][4];
    SplitParamTet(Q, kids);
    for (const auto& kid : kids)
    {
      BoundSubTet(dd, kid, depth + 1, slope, curvature);
    }
    return;
  }
  const double sigma = sm - dev * (1 + 1e-13);
  if (!(sigma > 0) || !std::isfinite(sigma))
  {
    slope = curvature = HUGE_VAL;
    return;
  }
  const Vec3 gc = (1.0 / det) * (gm.x * r[0] + gm.y * r[1] + gm.z * r[2]);
  Vec3 mc[3], mr[3], pc[3];
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      mc[a][b] = dd.H[a][b] - Dot(gc, dd.X[a][b]);
    }
  }
  for (int a = 0; a < 3; ++a)
  {
    // Row a of Mc Jm^-1, then row a of P ((Jm^-1)_ai = r_a[i] / det).
    mr[a] = (1.0 / det) * (mc[a][0] * r[0] + mc[a][1] * r[1] + mc[a][2] * r[2]);
  }
  for (int i = 0; i < 3; ++i)
  {
    pc[i] = (1.0 / det) * (r[0][i] * mr[0] + r[1][i] * mr[1] + r[2][i] * mr[2]);
  }
  // gc and P carry the round-off of 3x3 solves: the 1e-12 terms cover it.
  const double mn = SpectralNormBound(mc);
  const double e = dev / (sigma * sm);
  const double dg = (devG + dev * Norm(gc)) / sigma + 1e-12 * Norm(gc);
  const double pn = SpectralNormBound(pc) + 1e-12 * mn / (sm * sm);
  const double sl = g / sigma * (1 + 1e-13);
  const double cu =
    (pn + mn * (2 * e / sm + e * e) + dg * dd.XNorm / (sigma * sigma)) * (1 + 1e-12);
  slope = std::max(slope, sl);
  curvature = std::max(curvature, cu);
}
} // namespace detail

FieldDerivativeBounds ElementDerivativeBounds(const BezierTet& b, const double c[10])
{
  detail::DerivativeData dd;
  for (int i = 0; i < 4; ++i)
  {
    for (int a = 0; a < 3; ++a)
    {
      // d/du_a = d/dl_{a+1} - d/dl_0 at corner i.
      const int ia = kTetNode[i][a + 1], i0 = kTetNode[i][0];
      dd.J[i][a] = 2.0 * (b.P[ia] - b.P[i0]);
      dd.G[i][a] = 2.0 * (c[ia] - c[i0]);
    }
  }
  for (int a = 1; a <= 3; ++a)
  {
    for (int k = 1; k <= 3; ++k)
    {
      const int ak = kTetNode[a][k], a0 = kTetNode[a][0], k0 = kTetNode[0][k];
      dd.H[a - 1][k - 1] = 2.0 * (c[ak] - c[a0] - c[k0] + c[0]);
      dd.X[a - 1][k - 1] = 2.0 * (b.P[ak] - b.P[a0] - b.P[k0] + b.P[0]);
    }
  }
  // |X(v, w)|^2 = sum_m (v^T X_m w)^2 <= sum_m |X_m|_2^2 |v|^2 |w|^2.
  double x2 = 0;
  for (int m = 0; m < 3; ++m)
  {
    const Vec3 xm[3] = { { dd.X[0][0][m], dd.X[0][1][m], dd.X[0][2][m] },
      { dd.X[1][0][m], dd.X[1][1][m], dd.X[1][2][m] },
      { dd.X[2][0][m], dd.X[2][1][m], dd.X[2][2][m] } };
    const double n = detail::SpectralNormBound(xm);
    x2 += n * n;
  }
  dd.XNorm = std::sqrt(x2) * (1 + 1e-13);
  const double whole[4][4] = { { 1, 0, 0, 0 }, { 0, 1, 0, 0 }, { 0, 0, 1, 0 }, { 0, 0, 0, 1 } };
  double slope = 0, curvature = 0;
  detail::BoundSubTet(dd, whole, 0, slope, curvature);
  FieldDerivativeBounds fb;
  if (std::isfinite(slope) && std::isfinite(curvature))
  {
    fb.Slope = slope;
    fb.Curvature = curvature;
  }
  return fb;
}

} // namespace cq
