// SPDX-License-Identifier: BSD-3-Clause
#include "cqValidity.h"

#include "cqBasis.h"
#include "cqJacobian.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace cq
{

namespace detail
{
constexpr DetJTables MakeDetJTables()
{
  DetJTables t{};
  for (int g = 0; g < 20; ++g)
  {
    int n = 0;
    int fact = 1;
    for (int k = 0; k < 4; ++k)
    {
      for (int r = 0; r < kDetJMultiIndex[g][k]; ++r)
      {
        t.Args[g][n++] = k;
        fact *= (r + 1);
      }
    }
    t.Weight[g] = 6.0 / fact;
  }
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      for (int k = 0; k < 4; ++k)
      {
        int cnt[4] = { 0, 0, 0, 0 };
        ++cnt[i];
        ++cnt[j];
        ++cnt[k];
        for (int g = 0; g < 20; ++g)
        {
          if (cnt[0] == kDetJMultiIndex[g][0] && cnt[1] == kDetJMultiIndex[g][1] &&
            cnt[2] == kDetJMultiIndex[g][2] && cnt[3] == kDetJMultiIndex[g][3])
          {
            t.Triple[i][j][k] = g;
          }
        }
      }
    }
  }
  return t;
}

constexpr DetJTables kDetJ = MakeDetJTables();
} // namespace detail

DetJBezier DetJacobianBezier(const BezierTet& b)
{
  // dX/dl_m = sum_i l_i D[m][i], D[m][i] = 2 (P_slot(m,i) - P0); col_u = dX/dl1 - dX/dl0...
  Vec3 D[4][4];
  for (int m = 0; m < 4; ++m)
  {
    for (int i = 0; i < 4; ++i)
    {
      D[m][i] = 2.0 * (b.P[kTetPairSlot[m][i]] - b.P[0]);
    }
  }
  Vec3 col[3][4];
  for (int a = 0; a < 3; ++a)
  {
    for (int i = 0; i < 4; ++i)
    {
      col[a][i] = D[a + 1][i] - D[0][i];
    }
  }
  DetJBezier r;
  for (double& c : r.C)
  {
    c = 0.0;
  }
  for (int j = 0; j < 4; ++j)
  {
    for (int k = 0; k < 4; ++k)
    {
      const Vec3 bc = Cross(col[1][j], col[2][k]);
      for (int i = 0; i < 4; ++i)
      {
        r.C[detail::kDetJ.Triple[i][j][k]] += Dot(col[0][i], bc);
      }
    }
  }
  for (int g = 0; g < 20; ++g)
  {
    r.C[g] /= detail::kDetJ.Weight[g]; // times gamma!/3!
  }
  return r;
}

double EvalDetJBezierBary(const DetJBezier& c, const double l[4])
{
  double s = 0.0;
  for (int g = 0; g < 20; ++g)
  {
    const int* a = detail::kDetJ.Args[g];
    s += c.C[g] * detail::kDetJ.Weight[g] * l[a[0]] * l[a[1]] * l[a[2]];
  }
  return s;
}

double EvalDetJBezier(const DetJBezier& c, const Vec3& uvw)
{
  double l[4];
  BarycentricWeights(uvw, l);
  return EvalDetJBezierBary(c, l);
}

double BlossomDetJ(const DetJBezier& c, const double x[4], const double y[4], const double z[4])
{
  double c2[10];
  for (int i = 0; i < 4; ++i)
  {
    for (int j = i; j < 4; ++j)
    {
      const int* t = detail::kDetJ.Triple[i][j];
      c2[kTetPairSlot[i][j]] =
        x[0] * c.C[t[0]] + x[1] * c.C[t[1]] + x[2] * c.C[t[2]] + x[3] * c.C[t[3]];
    }
  }
  double r = 0.0;
  for (int m = 0; m < 4; ++m)
  {
    const int* s = kTetPairSlot[m];
    r += z[m] * (y[0] * c2[s[0]] + y[1] * c2[s[1]] + y[2] * c2[s[2]] + y[3] * c2[s[3]]);
  }
  return r;
}

namespace detail
{
void SplitParamTet(const double Q[4][4], double kids[8][4][4])
{
  // Corners 0..3 and edge midpoints 4..9 (kTetEdge order).
  double V[10][4];
  for (int k = 0; k < 4; ++k)
  {
    for (int c = 0; c < 4; ++c)
    {
      V[k][c] = Q[k][c];
    }
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < 4; ++c)
    {
      V[4 + e][c] = 0.5 * (Q[kTetEdge[e][0]][c] + Q[kTetEdge[e][1]][c]);
    }
  }
  // Octahedron diagonals as slot pairs (m01, m23), (m20, m13), (m03, m12), each with its
  // equator cycle (consecutive equator vertices share a corner of the parent).
  static constexpr int kDiag[3][2] = { { 4, 9 }, { 6, 8 }, { 7, 5 } };
  static constexpr int kEquator[3][4] = { { 6, 7, 8, 5 }, { 4, 5, 9, 7 }, { 4, 6, 9, 8 } };
  int best = 0;
  double bestLen = std::numeric_limits<double>::infinity();
  for (int d = 0; d < 3; ++d)
  {
    double len = 0.0;
    for (int c = 1; c < 4; ++c)
    {
      const double t = V[kDiag[d][0]][c] - V[kDiag[d][1]][c];
      len += t * t;
    }
    if (len < bestLen)
    {
      bestLen = len;
      best = d;
    }
  }
  int child[8][4] = { { 0, 4, 6, 7 }, { 4, 1, 5, 8 }, { 6, 5, 2, 9 }, { 7, 8, 9, 3 } };
  for (int k = 0; k < 4; ++k)
  {
    child[4 + k][0] = kDiag[best][0];
    child[4 + k][1] = kDiag[best][1];
    child[4 + k][2] = kEquator[best][k];
    child[4 + k][3] = kEquator[best][(k + 1) % 4];
  }
  for (int ch = 0; ch < 8; ++ch)
  {
    for (int k = 0; k < 4; ++k)
    {
      for (int c = 0; c < 4; ++c)
      {
        kids[ch][k][c] = V[child[ch][k]][c];
      }
    }
  }
}
} // namespace detail

ValidityResult CheckValidity(const BezierTet& b, int maxDepth, int maxSubdivisions)
{
  ValidityResult res{ false, 0.0, 0.0, 0, false };
  const double L = ElementSize(b);
  for (const Vec3& p : b.P)
  {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    {
      return res;
    }
  }
  if (!(L > 0.0) || !std::isfinite(L))
  {
    return res;
  }
  BezierTet local;
  for (int i = 0; i < 10; ++i)
  {
    local.P[i] = (1.0 / L) * (b.P[i] - b.P[0]);
  }
  const DetJBezier root = DetJacobianBezier(local);
  const double scale = L * L * L;
  double maxAbs = 1.0;
  for (double c : root.C)
  {
    maxAbs = std::max(maxAbs, std::fabs(c));
  }
  const double thr = kDetRoundoff * maxAbs;

  struct Piece
  {
    double Q[4][4]; // barycentric corners (root weights l0..l3)
    double MinCoef;
  };
  double provenMin = std::numeric_limits<double>::infinity();
  double valueMin = std::numeric_limits<double>::infinity();

  // Classify a piece: -1 invalid (stop), 0 inconclusive, 1 proven.
  auto classify = [&](const double C[20], double& minCoef) -> int
  {
    double cornerMin = C[0];
    for (int k = 1; k < 4; ++k)
    {
      cornerMin = std::min(cornerMin, C[k]);
    }
    valueMin = std::min(valueMin, cornerMin);
    minCoef = cornerMin;
    for (int g = 4; g < 20; ++g)
    {
      minCoef = std::min(minCoef, C[g]);
    }
    if (!(cornerMin > thr))
    {
      res.Inconclusive = cornerMin > 0.0;
      return -1;
    }
    if (minCoef > thr)
    {
      provenMin = std::min(provenMin, minCoef);
      return 1;
    }
    return 0;
  };

  std::vector<Piece> cur, next;
  Piece p0{};
  for (int k = 0; k < 4; ++k)
  {
    p0.Q[k][k] = 1.0;
  }
  const int rootState = classify(root.C, p0.MinCoef);
  auto finish = [&](bool valid, double lower)
  {
    res.Valid = valid;
    res.MinDetLowerBound = lower * scale;
    res.MinDetUpperBound = valueMin * scale;
    return res;
  };
  if (rootState != 0)
  {
    return finish(rootState == 1, p0.MinCoef);
  }
  cur.push_back(p0);

  // Lower bound over everything not yet proven: pieces cur[from..] and next.
  auto pendingMin = [&](size_t from)
  {
    double m = provenMin;
    for (size_t i = from; i < cur.size(); ++i)
    {
      m = std::min(m, cur[i].MinCoef);
    }
    for (const Piece& q : next)
    {
      m = std::min(m, q.MinCoef);
    }
    return m;
  };

  for (int depth = 1; depth <= maxDepth && !cur.empty(); ++depth)
  {
    next.clear();
    for (size_t pi = 0; pi < cur.size(); ++pi)
    {
      if (res.Subdivisions >= maxSubdivisions)
      {
        res.Inconclusive = true;
        return finish(false, pendingMin(pi));
      }
      ++res.Subdivisions;
      const Piece& par = cur[pi];
      double kids[8][4][4];
      detail::SplitParamTet(par.Q, kids);
      for (int ch = 0; ch < 8; ++ch)
      {
        Piece q;
        std::copy(&kids[ch][0][0], &kids[ch][0][0] + 16, &q.Q[0][0]);
        double C[20];
        for (int g = 0; g < 20; ++g)
        {
          const int* a = detail::kDetJ.Args[g];
          C[g] = BlossomDetJ(root, q.Q[a[0]], q.Q[a[1]], q.Q[a[2]]);
        }
        const int state = classify(C, q.MinCoef);
        if (state < 0)
        {
          return finish(false, std::min(pendingMin(pi), q.MinCoef));
        }
        if (state == 0)
        {
          next.push_back(q);
        }
      }
    }
    cur.swap(next);
  }
  if (!cur.empty())
  {
    res.Inconclusive = true;
    next.clear();
    return finish(false, pendingMin(0));
  }
  return finish(true, provenMin);
}

} // namespace cq
