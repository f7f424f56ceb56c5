// SPDX-License-Identifier: BSD-3-Clause
// Tests of cqPatch.h: ray against a quadratic Bezier triangle, exact and tessellated.
#include "cqElement.h"
#include "cqFlatTriangle.h"
#include "cqIntersectPatch.h"
#include "cqPatch.h"
#include "cqTessellation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

using namespace cq;

namespace
{
using Rng = std::mt19937_64;

double Uni(Rng& r, double a, double b)
{
  return std::uniform_real_distribution<double>(a, b)(r);
}

Vec3 RandVec(Rng& r, double a, double b)
{
  return { Uni(r, a, b), Uni(r, a, b), Uni(r, a, b) };
}

Vec3 RandUnit(Rng& r)
{
  std::normal_distribution<double> n;
  for (;;)
  {
    const Vec3 v(n(r), n(r), n(r));
    if (Norm(v) > 1e-3)
    {
      return Normalized(v);
    }
  }
}

double PatchSize(const BezierTri& b)
{
  const Box3 bx = PatchBounds(b);
  return Norm(bx.Max - bx.Min);
}

/// Distance between the patch point and the ray point of a hit, computed relative to the ray
/// origin so that a far-away mesh does not swamp it with the round-off of its coordinates.
double Residual(const BezierTri& b, const Ray& r, const PatchHit& h)
{
  BezierTri loc;
  for (int i = 0; i < 6; ++i)
  {
    loc.P[i] = b.P[i] - r.Origin;
  }
  return Norm(PatchPoint(loc, h.U, h.V) - h.S * r.Direction);
}

/// Flat triangle as a quadratic patch (edge control points at the midpoints).
BezierTri FlatPatch(const Vec3& a, const Vec3& b, const Vec3& c)
{
  BezierTri t;
  t.P[0] = a;
  t.P[1] = b;
  t.P[2] = c;
  t.P[3] = 0.5 * (a + b);
  t.P[4] = 0.5 * (b + c);
  t.P[5] = 0.5 * (c + a);
  return t;
}

/// Random curved patch: a well-shaped random triangle whose edge control points are moved by
/// up to `curv` x edge length out of the plane and in the plane.
BezierTri RandomPatch(Rng& rng, double curv)
{
  for (;;)
  {
    const Vec3 a = RandVec(rng, -1, 1), b = RandVec(rng, -1, 1), c = RandVec(rng, -1, 1);
    const Vec3 nn = Cross(b - a, c - a);
    const double lmax = std::max(Norm(b - a), std::max(Norm(c - b), Norm(a - c)));
    if (Norm(nn) < 0.3 * lmax * lmax || lmax < 0.5)
    {
      continue;
    }
    BezierTri t = FlatPatch(a, b, c);
    const Vec3 n = Normalized(nn);
    for (int e = 0; e < 3; ++e)
    {
      const Vec3& p = t.P[e];
      const Vec3& q = t.P[(e + 1) % 3];
      const double len = Norm(q - p);
      const Vec3 along = Normalized(q - p);
      const Vec3 side = Cross(n, along);
      t.P[3 + e] += (Uni(rng, -curv, curv) * len) * n;
      t.P[3 + e] += (Uni(rng, -curv, curv) * len / std::sqrt(2.0)) * along;
      t.P[3 + e] += (Uni(rng, -curv, curv) * len / std::sqrt(2.0)) * side;
    }
    return t;
  }
}

/// Patch of the graph z = h(x, y) over the triangle (a, b, c) of the xy plane (h quadratic, so
/// the patch is exact: Lagrange to Bezier b_ij = 2 h(mid) - (h_i + h_j) / 2).
template <class H>
BezierTri GraphPatch(double ax, double ay, double bx, double by, double cx, double cy, H h)
{
  const double xs[3] = { ax, bx, cx }, ys[3] = { ay, by, cy };
  BezierTri t;
  for (int k = 0; k < 3; ++k)
  {
    t.P[k] = Vec3(xs[k], ys[k], h(xs[k], ys[k]));
  }
  for (int e = 0; e < 3; ++e)
  {
    const int i = e, j = (e + 1) % 3;
    const double mx = 0.5 * (xs[i] + xs[j]), my = 0.5 * (ys[i] + ys[j]);
    t.P[3 + e] = Vec3(mx, my, 2 * h(mx, my) - 0.5 * (h(xs[i], ys[i]) + h(xs[j], ys[j])));
  }
  return t;
}

/// Control points of the restriction of a patch to the parameter sub-triangle (A, B, C), by
/// blossoming. Computed once per slot so neighbours can share them bit for bit.
Vec3 Blossom3(const BezierTri& b, double s1, double t1, double s2, double t2)
{
  const double x0 = 1 - s1 - t1, y0 = 1 - s2 - t2;
  return (x0 * y0) * b.P[0] + (s1 * s2) * b.P[1] + (t1 * t2) * b.P[2] +
    (x0 * s2 + s1 * y0) * b.P[3] + (s1 * t2 + t1 * s2) * b.P[4] + (t1 * y0 + x0 * t2) * b.P[5];
}

/// Index of the hit closest to (s0, t0) in parameter space, -1 if none.
int Closest(const PatchHit* h, int n, double s0, double t0)
{
  int best = -1;
  double bd = 1e300;
  for (int i = 0; i < n; ++i)
  {
    const double dd = std::fabs(h[i].U - s0) + std::fabs(h[i].V - t0);
    if (dd < bd)
    {
      bd = dd;
      best = i;
    }
  }
  return best;
}

/// |cos| between a ray direction and the patch normal at (s, t).
double AbsCos(const BezierTri& b, const Vec3& d, double s, double t)
{
  const Vec3 n = PatchNormal(b, s, t);
  return std::fabs(Dot(Normalized(n), Normalized(d)));
}

void ExpectWellFormed(
  const BezierTri& b, const Ray& r, const PatchHit* h, int n, double sMin, double sMax)
{
  const double size = PatchSize(b);
  for (int i = 0; i < n; ++i)
  {
    EXPECT_TRUE(std::isfinite(h[i].S) && std::isfinite(h[i].U) && std::isfinite(h[i].V));
    EXPECT_GE(h[i].S, sMin);
    EXPECT_LE(h[i].S, sMax);
    // Closed triangle up to kPatchEdgeTol, widened (up to kPatchMaxEdgeWidening) only for
    // ill-conditioned roots, which are then OnEdge.
    const double lMin = std::min(1 - h[i].U - h[i].V, std::min(h[i].U, h[i].V));
    EXPECT_GE(lMin, -kPatchMaxEdgeWidening);
    if (lMin < kPatchEdgeTol)
    {
      EXPECT_TRUE(h[i].OnEdge);
    }
    if (!h[i].Tangent)
    {
      EXPECT_LE(Residual(b, r, h[i]), 1e-13 * size) << "hit " << i;
    }
    if (i > 0)
    {
      EXPECT_LE(h[i - 1].S, h[i].S);
    }
  }
}

constexpr double kInf = std::numeric_limits<double>::infinity();
} // namespace

// ---------------------------------------------------------------------------------------------

TEST(PatchEval, DerivativesBoundsAndFlatness)
{
  Rng rng(11);
  for (int trial = 0; trial < 200; ++trial)
  {
    const BezierTri b = RandomPatch(rng, 0.3);
    const Box3 box = PatchBounds(b);
    const double flat = PatchFlatnessBound(b);
    double flatSeen = 0;
    for (int k = 0; k < 50; ++k)
    {
      double s = Uni(rng, 0, 1), t = Uni(rng, 0, 1);
      if (s + t > 1)
      {
        s = 1 - s;
        t = 1 - t;
      }
      Vec3 dS, dT;
      PatchDerivs(b, s, t, dS, dT);
      const double h = 1e-6;
      const Vec3 fs = (1 / (2 * h)) * (PatchPoint(b, s + h, t) - PatchPoint(b, s - h, t));
      const Vec3 ft = (1 / (2 * h)) * (PatchPoint(b, s, t + h) - PatchPoint(b, s, t - h));
      EXPECT_LE(Norm(fs - dS), 1e-8);
      EXPECT_LE(Norm(ft - dT), 1e-8);
      const Vec3 p = PatchPoint(b, s, t);
      for (int c = 0; c < 3; ++c)
      {
        EXPECT_GE(p[c], box.Min[c] - 1e-12);
        EXPECT_LE(p[c], box.Max[c] + 1e-12);
      }
      const Vec3 lin = (1 - s - t) * b.P[0] + s * b.P[1] + t * b.P[2];
      flatSeen = std::max(flatSeen, Norm(p - lin));
    }
    EXPECT_LE(flatSeen, flat * (1 + 1e-12));
  }
  // Pinned: the unit right triangle has normal +z, interpolates its corners.
  const BezierTri t = FlatPatch({ 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 });
  const Vec3 n = PatchNormal(t, 0.2, 0.3);
  EXPECT_DOUBLE_EQ(n.x, 0);
  EXPECT_DOUBLE_EQ(n.y, 0);
  EXPECT_DOUBLE_EQ(n.z, 1);
  EXPECT_DOUBLE_EQ(PatchPoint(t, 1, 0).x, 1);
  EXPECT_DOUBLE_EQ(PatchPoint(t, 0, 1).y, 1);
  EXPECT_DOUBLE_EQ(PatchFlatnessBound(t), 0);
}

TEST(ExactPatch, RandomRaysThroughAPoint)
{
  Rng rng(1234);
  int tested = 0, multi = 0, fast = 0;
  double worstParam = 0, worstRes = 0;
  for (int trial = 0; trial < 4000; ++trial)
  {
    const BezierTri b = RandomPatch(rng, trial % 4 == 0 ? 0.05 : 0.3);
    const double size = PatchSize(b);
    double s0 = Uni(rng, 0, 1), t0 = Uni(rng, 0, 1);
    if (s0 + t0 > 1)
    {
      s0 = 1 - s0;
      t0 = 1 - t0;
    }
    Vec3 dS, dT;
    PatchDerivs(b, s0, t0, dS, dT);
    if (Norm(Cross(dS, dT)) < 0.05 * size * size)
    {
      continue; // nearly singular parametrisation: parameters ill-conditioned
    }
    Vec3 d = RandUnit(rng);
    if (AbsCos(b, d, s0, t0) < 0.2)
    {
      continue; // grazing: covered by the grazing tests
    }
    const Vec3 p0 = PatchPoint(b, s0, t0);
    const double L = Uni(rng, 0.5, 2) * size;
    const Ray r{ p0 - L * d, (trial % 3 == 0 ? 3.0 : 1.0) * d };
    PatchHit h[kMaxPatchHits];
    PatchQueryStats stats;
    const int n = IntersectPatch(b, r, 0, kInf, h, &stats);
    ++tested;
    fast += stats.SubTris == 1;
    ASSERT_GE(n, 1) << "trial " << trial;
    const int k = Closest(h, n, s0, t0);
    EXPECT_LE(std::fabs(h[k].U - s0), 1e-12) << "trial " << trial;
    EXPECT_LE(std::fabs(h[k].V - t0), 1e-12) << "trial " << trial;
    const double sExpect = L / Norm(r.Direction);
    EXPECT_NEAR(h[k].S, sExpect, 1e-12 * sExpect);
    EXPECT_FALSE(h[k].Tangent);
    EXPECT_GT(h[k].DDotN * Dot(r.Direction, PatchNormal(b, s0, t0)), 0);
    ExpectWellFormed(b, r, h, n, 0, kInf);
    worstParam = std::max(worstParam, std::fabs(h[k].U - s0) + std::fabs(h[k].V - t0));
    for (int i = 0; i < n; ++i)
    {
      worstRes = std::max(worstRes, Residual(b, r, h[i]) / size);
    }
    multi += n > 1;
  }
  EXPECT_GT(tested, 2000);
  EXPECT_GT(multi, 0);
  std::cout << "[ info ] " << tested << " rays, " << multi << " with several hits, " << fast
            << " on the fast path; worst param error " << worstParam << ", worst residual / size "
            << worstRes << "\n";
}

TEST(ExactPatch, NoLostRootsAgainstFineTessellation)
{
  Rng rng(77);
  const int N = 200;
  int compared = 0, multi = 0, maxHits = 0;
  for (int p = 0; p < 60; ++p)
  {
    BezierTri b = RandomPatch(rng, p % 2 ? 0.3 : 0.6);
    if (p % 3 == 0)
    {
      // Bowl: all edges lifted to one side, so rays along the plane cross it twice.
      const Vec3 n = Normalized(Cross(b.P[1] - b.P[0], b.P[2] - b.P[0]));
      for (int e = 0; e < 3; ++e)
      {
        b.P[3 + e] += (0.6 * Norm(b.P[(e + 1) % 3] - b.P[e])) * n;
      }
    }
    const TessellatedPatch tp = Tessellate(b, N);
    const Box3 box = PatchBounds(b);
    const Vec3 c = 0.5 * (box.Min + box.Max);
    const double size = PatchSize(b);
    const Vec3 n0 = Normalized(Cross(b.P[1] - b.P[0], b.P[2] - b.P[0]));
    for (int k = 0; k < 60; ++k)
    {
      const Vec3 target = c + 0.5 * size * RandVec(rng, -1, 1);
      Vec3 d = RandUnit(rng);
      if (p % 3 == 0)
      {
        d = Normalized(d - (0.8 * Dot(d, n0)) * n0); // mostly along the plane
      }
      const Ray r{ target - 2 * size * d, d };
      PatchHit he[kMaxPatchHits], ht[64];
      const int ne = IntersectPatch(b, r, 0, kInf, he, nullptr);
      const int nt = IntersectTessellated(tp, r, 0, kInf, ht, 64);
      // Skip configurations that a tessellation cannot decide: hits near the boundary (the
      // flat triangles miss or add them) or grazing hits (pairs appear or vanish).
      bool ambiguous = false;
      for (int i = 0; i < ne; ++i)
      {
        const double l = std::min(1 - he[i].U - he[i].V, std::min(he[i].U, he[i].V));
        ambiguous = ambiguous || l < 2e-3 || AbsCos(b, d, he[i].U, he[i].V) < 0.05;
      }
      for (int i = 0; i < nt; ++i)
      {
        const double l = std::min(1 - ht[i].U - ht[i].V, std::min(ht[i].U, ht[i].V));
        ambiguous = ambiguous || l < 2e-3 || AbsCos(b, d, ht[i].U, ht[i].V) < 0.05;
      }
      if (ambiguous)
      {
        continue;
      }
      ++compared;
      ASSERT_EQ(ne, nt) << "patch " << p << " ray " << k;
      for (int i = 0; i < ne; ++i)
      {
        EXPECT_NEAR(he[i].U, ht[i].U, 1e-3);
        EXPECT_NEAR(he[i].V, ht[i].V, 1e-3);
        EXPECT_GT(he[i].DDotN * ht[i].DDotN, 0);
      }
      ExpectWellFormed(b, r, he, ne, 0, kInf);
      multi += ne > 1;
      maxHits = std::max(maxHits, ne);
    }
  }
  EXPECT_GT(compared, 1500);
  EXPECT_GT(multi, 10);
  std::cout << "[ info ] " << compared << " rays compared, " << multi
            << " with several hits, at most " << maxHits << "\n";
}

TEST(ExactPatch, TwoHitsOnUShapeAndSaddle)
{
  // U-shaped: z = 4 (x - 0.4)^2 over the unit right triangle; the ray y = 0.2, z = 0.25
  // along +x crosses at x = 0.15 and x = 0.65.
  const BezierTri u =
    GraphPatch(0, 0, 1, 0, 0, 1, [](double x, double) { return 4 * (x - 0.4) * (x - 0.4); });
  const Ray r{ { -1, 0.2, 0.25 }, { 1, 0, 0 } };
  PatchHit h[kMaxPatchHits];
  int n = IntersectPatch(u, r, 0, kInf, h);
  ASSERT_EQ(n, 2);
  EXPECT_NEAR(h[0].S, 1.15, 1e-14);
  EXPECT_NEAR(h[1].S, 1.65, 1e-14);
  EXPECT_NEAR(h[0].U, 0.15, 1e-14);
  EXPECT_NEAR(h[0].V, 0.2, 1e-14);
  EXPECT_NEAR(h[1].U, 0.65, 1e-14);
  EXPECT_LT(h[0].DDotN * h[1].DDotN, 0); // in through one side, out through the other
  EXPECT_FALSE(h[0].Tangent || h[1].Tangent);
  // Restricting the segment keeps only the second.
  n = IntersectPatch(u, r, 1.2, 10, h);
  ASSERT_EQ(n, 1);
  EXPECT_NEAR(h[0].S, 1.65, 1e-14);

  // Saddle z = 3 (x - 0.3) (y - 0.3) - 0.05: along the diagonal x = y = 0.3 + a the height is
  // 3 a^2 - 0.05; the ray z = 0 over it crosses at a = +-sqrt(1/60).
  const BezierTri sd = GraphPatch(
    0, 0, 1, 0, 0, 1, [](double x, double y) { return 3 * (x - 0.3) * (y - 0.3) - 0.05; });
  const Vec3 dir = Normalized(Vec3(1, 1, 0));
  const Ray rs{ { 0, 0, 0 }, dir };
  n = IntersectPatch(sd, rs, -kInf, kInf, h);
  ASSERT_EQ(n, 2);
  const double a = std::sqrt(1.0 / 60);
  EXPECT_NEAR(h[0].U, 0.3 - a, 1e-14);
  EXPECT_NEAR(h[1].U, 0.3 + a, 1e-14);
  EXPECT_NEAR(h[0].S, std::sqrt(2.0) * (0.3 - a), 1e-14);
  EXPECT_LT(h[0].DDotN * h[1].DDotN, 0);
  ExpectWellFormed(sd, rs, h, n, -kInf, kInf);
}

TEST(ExactPatch, SharedEdgeOfSplitPatch)
{
  // A curved patch split along the curve from corner 0 to the midpoint of edge (1,2) into two
  // patches with bit-identical shared control points. A ray through any point of the shared
  // curve must be found by at least one half, and flagged OnEdge there.
  Rng rng(99);
  int both = 0, total = 0;
  for (int p = 0; p < 200; ++p)
  {
    const BezierTri b = RandomPatch(rng, 0.3);
    const Vec3 c0 = b.P[0], c1 = b.P[1], c2 = b.P[2];
    const Vec3 m = Blossom3(b, 0.5, 0.5, 0.5, 0.5); // P at the midpoint of edge (1,2)
    const Vec3 e0m = Blossom3(b, 0, 0, 0.5, 0.5);   // shared edge control point
    const Vec3 e1m = Blossom3(b, 1, 0, 0.5, 0.5);
    const Vec3 em2 = Blossom3(b, 0.5, 0.5, 0, 1);
    BezierTri A, Bt;
    // A = (c0, c1, m): edges (c0,c1), (c1,m), (m,c0).
    A.P[0] = c0, A.P[1] = c1, A.P[2] = m, A.P[3] = b.P[3], A.P[4] = e1m, A.P[5] = e0m;
    // B = (c0, m, c2): edges (c0,m), (m,c2), (c2,c0).
    Bt.P[0] = c0, Bt.P[1] = m, Bt.P[2] = c2, Bt.P[3] = e0m, Bt.P[4] = em2, Bt.P[5] = b.P[5];
    for (int k = 0; k < 50; ++k)
    {
      const double tau = Uni(rng, 0.02, 0.98);
      // Point of the shared curve, evaluated on A at (s, t) = (0, tau)... i.e. on its edge
      // (2,0) at m2 = tau.
      const Vec3 p0 = PatchPoint(A, 0, tau);
      const Vec3 d = RandUnit(rng);
      if (AbsCos(A, d, 0, tau) < 0.1)
      {
        continue;
      }
      const Ray r{ p0 - 1.5 * d, d };
      PatchHit ha[kMaxPatchHits], hb[kMaxPatchHits];
      const int na = IntersectPatch(A, r, 0, kInf, ha);
      const int nb = IntersectPatch(Bt, r, 0, kInf, hb);
      auto onEdgeHit = [&](const PatchHit* h, int n)
      {
        for (int i = 0; i < n; ++i)
        {
          if (std::fabs(h[i].S - 1.5) < 1e-9)
          {
            EXPECT_TRUE(h[i].OnEdge);
            return true;
          }
        }
        return false;
      };
      const bool fa = onEdgeHit(ha, na), fb = onEdgeHit(hb, nb);
      EXPECT_TRUE(fa || fb) << "patch " << p << " ray " << k;
      both += fa && fb;
      ++total;
    }
  }
  EXPECT_GT(total, 5000);
  std::cout << "[ info ] shared-edge rays " << total << ", found by both halves " << both << "\n";
}

TEST(ExactPatch, ClosedCurvedTetParity)
{
  // The four faces of a curved tetrahedron (shared control points, kTetFace orientation) form
  // a closed surface: every ray from outside crosses it an even number of times. Rays aimed at
  // random interior points, at points of the straight corner lines and at points of the curved
  // edges (found by both faces, or once with the other face grazing). A lost root breaks parity.
  Rng rng(7);
  int rays = 0, odd = 0, withTangent = 0;
  for (int it = 0; it < 400; ++it)
  {
    Vec3 c[4];
    do
    {
      for (Vec3& p : c)
      {
        p = RandVec(rng, -1, 1);
      }
    } while (Det3(c[1] - c[0], c[2] - c[0], c[3] - c[0]) < 0.3);
    BezierTet T;
    for (int k = 0; k < 4; ++k)
    {
      T.P[k] = c[k];
    }
    for (int e = 0; e < 6; ++e)
    {
      const Vec3 a = c[kTetEdge[e][0]], b = c[kTetEdge[e][1]];
      T.P[4 + e] = 0.5 * (a + b) + (0.2 * Norm(b - a)) * RandUnit(rng);
    }
    BezierTri F[4];
    for (int f = 0; f < 4; ++f)
    {
      const int a = kTetFace[f][0], b = kTetFace[f][1], cc = kTetFace[f][2];
      F[f].P[0] = T.P[a];
      F[f].P[1] = T.P[b];
      F[f].P[2] = T.P[cc];
      F[f].P[3] = T.P[kTetPairSlot[a][b]];
      F[f].P[4] = T.P[kTetPairSlot[b][cc]];
      F[f].P[5] = T.P[kTetPairSlot[cc][a]];
    }
    for (int r = 0; r < 100; ++r)
    {
      Vec3 target = 0.25 * (c[0] + c[1] + c[2] + c[3]) + RandVec(rng, -0.7, 0.7);
      if (r % 4 == 1)
      {
        const int e = r % 6;
        const double tau = Uni(rng, 0, 1);
        target = (1 - tau) * c[kTetEdge[e][0]] + tau * c[kTetEdge[e][1]];
      }
      else if (r % 4 == 2)
      {
        target = PatchPoint(F[r % 4], Uni(rng, 0, 1), 0); // a point of a curved edge
      }
      const Vec3 d = RandUnit(rng);
      const Ray ray{ target - 5 * d, d };
      PatchHit all[4 * kMaxPatchHits];
      int n = 0;
      bool tangent = false;
      for (const BezierTri& f : F)
      {
        PatchHit h[kMaxPatchHits];
        const int k = IntersectPatch(f, ray, 0, kInf, h);
        ExpectWellFormed(f, ray, h, k, 0, kInf);
        for (int i = 0; i < k; ++i)
        {
          tangent = tangent || h[i].Tangent;
          all[n++] = h[i];
        }
      }
      ++rays;
      if (tangent)
      {
        ++withTangent;
        continue;
      }
      // A crossing through a shared edge is reported by both faces with the same orientation:
      // count it once. Opposite orientations there (the ray touches the edge from outside)
      // count as two.
      std::sort(all, all + n, [](const PatchHit& a, const PatchHit& b) { return a.S < b.S; });
      int m = 0;
      for (int i = 0; i < n; ++i)
      {
        const bool dup = i > 0 && std::fabs(all[i].S - all[i - 1].S) < 1e-9 &&
          (all[i].OnEdge || all[i - 1].OnEdge) && all[i].DDotN * all[i - 1].DDotN > 0;
        m += dup ? 0 : 1;
      }
      odd += m % 2;
      EXPECT_EQ(m % 2, 0) << "tet " << it << " ray " << r;
    }
  }
  EXPECT_EQ(odd, 0);
  std::cout << "[ info ] closed curved tets: " << rays << " rays, " << withTangent
            << " with a tangent hit, " << odd << " of odd parity\n";
}

TEST(FlatTriangle, PinnedValuesAndWatertightSharedEdge)
{
  PatchHit h;
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  const Ray r{ { 0.25, 0.5, 2 }, { 0, 0, -2 } };
  ASSERT_EQ(IntersectFlatTriangle(a, b, c, r, 0, kInf, h), 1);
  EXPECT_DOUBLE_EQ(h.S, 1.0);
  EXPECT_DOUBLE_EQ(h.U, 0.25);
  EXPECT_DOUBLE_EQ(h.V, 0.5);
  EXPECT_LT(h.DDotN, 0);
  EXPECT_FALSE(h.OnEdge);
  EXPECT_EQ(IntersectFlatTriangle(a, b, c, r, 0, 0.5, h), 0);  // segment ends before the plane
  EXPECT_EQ(IntersectFlatTriangle(a, c, b, r, 0, kInf, h), 1); // either winding
  EXPECT_GT(h.DDotN, 0);
  // Ray in the triangle's plane: no hit, no NaN.
  EXPECT_EQ(IntersectFlatTriangle(a, b, c, Ray{ { -1, 0.2, 0 }, { 1, 0, 0 } }, 0, kInf, h), 0);
  // Zero direction.
  EXPECT_EQ(IntersectFlatTriangle(a, b, c, Ray{ { 0.2, 0.2, 1 }, { 0, 0, 0 } }, 0, kInf, h), 0);

  // Two triangles sharing the edge (p, q) with awkward coordinates: a ray through a point of the
  // edge (rounded, so slightly to one side) is never missed by both.
  Rng rng(5);
  int both = 0;
  const int kRays = 200000;
  for (int k = 0; k < kRays; ++k)
  {
    const Vec3 off = RandVec(rng, -1e3, 1e3);
    const Vec3 p = off + RandVec(rng, -1, 1), q = off + RandVec(rng, -1, 1);
    const Vec3 x = off + RandVec(rng, -1, 1);
    Vec3 y = off + RandVec(rng, -1, 1);
    const double tau = Uni(rng, 0, 1);
    const Vec3 e = p + tau * (q - p);
    const Vec3 d = RandUnit(rng);
    // As seen along the ray, x and y must lie on opposite sides of the edge (an unfolded
    // surface); on the same side the ray may legitimately pass outside both.
    const Vec3 sep = Cross(q - p, d);
    if (Dot(sep, x - p) * Dot(sep, y - p) > 0)
    {
      y = y - (2 * Dot(sep, y - p) / Dot(sep, sep)) * sep;
    }
    const Ray ray{ e - Uni(rng, 0.5, 5) * d, d };
    PatchHit h1, h2;
    const int n1 = IntersectFlatTriangle(p, q, x, ray, 0, kInf, h1);
    const int n2 = IntersectFlatTriangle(q, p, y, ray, 0, kInf, h2);
    ASSERT_GE(n1 + n2, 1) << "ray " << k;
    both += n1 + n2 == 2;
  }
  std::cout << "[ info ] watertight: " << kRays << " rays through shared edges, " << both
            << " found by both\n";
}

TEST(ExactPatch, GrazingParabola)
{
  // z = x^2 over the triangle (-0.5,-0.5), (0.5,-0.5), (0,0.5); every coordinate is a dyadic
  // rational, so the ray z = 0, y = 0 along +x touches the surface exactly at x = 0.
  const BezierTri b =
    GraphPatch(-0.5, -0.5, 0.5, -0.5, 0, 0.5, [](double x, double) { return x * x; });
  PatchHit h[kMaxPatchHits];
  PatchQueryStats st;
  int n = IntersectPatch(b, Ray{ { -2, 0, 0 }, { 1, 0, 0 } }, 0, kInf, h, &st);
  // A touch, not a crossing: reported as one Tangent hit or not at all.
  EXPECT_LE(n, 1);
  if (n == 1)
  {
    EXPECT_TRUE(h[0].Tangent);
    EXPECT_NEAR(h[0].S, 2.0, 1e-6);
    EXPECT_NEAR(std::fabs(h[0].DDotN), 0, 1e-6);
  }
  EXPECT_FALSE(st.BudgetExceeded);
  EXPECT_LE(st.SubTris, kPatchMaxSubTris + 1); // bounded work
  std::cout << "[ info ] tangent ray: " << n << " hit(s), " << st.SubTris << " sub-triangles\n";

  // Slightly into the convex side: two hits at x = -+1e-3.
  n = IntersectPatch(b, Ray{ { -2, 0, 1e-6 }, { 1, 0, 0 } }, 0, kInf, h, &st);
  ASSERT_EQ(n, 2);
  EXPECT_NEAR(h[0].S, 2 - 1e-3, 1e-12);
  EXPECT_NEAR(h[1].S, 2 + 1e-3, 1e-12);
  EXPECT_FALSE(h[0].Tangent || h[1].Tangent);
  EXPECT_LT(h[0].DDotN * h[1].DDotN, 0);
  // Slightly off the surface: none.
  n = IntersectPatch(b, Ray{ { -2, 0, -1e-6 }, { 1, 0, 0 } }, 0, kInf, h, &st);
  EXPECT_EQ(n, 0);
  // Closer still on both sides (gap 1e-11: roots 3e-6 apart, inside one maximum-depth cell).
  n = IntersectPatch(b, Ray{ { -2, 0, 1e-11 }, { 1, 0, 0 } }, 0, kInf, h, &st);
  EXPECT_GE(n, 1);
  EXPECT_LE(n, 2);
  if (n == 1)
  {
    EXPECT_TRUE(h[0].Tangent);
  }
  n = IntersectPatch(b, Ray{ { -2, 0, -1e-11 }, { 1, 0, 0 } }, 0, kInf, h, &st);
  EXPECT_EQ(n, 0);
  // The ray lying in the surface along the line x = 0 (a ruled direction): it never
  // crosses, so no crossing is reported (a Tangent contact at most), bounded work.
  n = IntersectPatch(b, Ray{ { 0, -2, 0 }, { 0, 1, 0 } }, 0, kInf, h, &st);
  for (int k = 0; k < n; ++k)
  {
    EXPECT_TRUE(h[k].Tangent) << "hit " << k << " at s = " << h[k].S;
  }
  EXPECT_LE(st.SubTris, kPatchMaxSubTris + 1);
  std::cout << "[ info ] ray inside the surface: " << n << " hit(s), " << st.SubTris
            << " sub-triangles\n";
}

TEST(ExactPatch, GrazingRandomParaboloids)
{
  // z = a x^2 + b y^2 (a, b > 0) over a random triangle, moved by a random rotation and offset.
  // A ray tangent at a point inside: at most one hit there, flagged Tangent; moved by 1e-6 x
  // size into the convex side: two transversal hits; moved out: none.
  Rng rng(2024);
  int tangentHits = 0;
  for (int trial = 0; trial < 300; ++trial)
  {
    const double ca = Uni(rng, 0.5, 2), cb = Uni(rng, 0.5, 2);
    auto h = [&](double x, double y) { return ca * x * x + cb * y * y; };
    BezierTri g = GraphPatch(-1, -1, 1, -1, 0, 1, h);
    // Random rotation (Gram-Schmidt) and offset.
    const Vec3 ex = RandUnit(rng);
    const Vec3 ey = Normalized(Cross(RandUnit(rng), ex));
    const Vec3 ez = Cross(ex, ey);
    const Vec3 off = RandVec(rng, -3, 3);
    auto xf = [&](const Vec3& p) { return off + p.x * ex + p.y * ey + p.z * ez; };
    BezierTri b;
    for (int i = 0; i < 6; ++i)
    {
      b.P[i] = xf(g.P[i]);
    }
    const double size = PatchSize(b);
    // Touch point (x0, y0) well inside; tangent direction random in the tangent plane.
    const double x0 = Uni(rng, -0.3, 0.3), y0 = Uni(rng, -0.6, 0.2);
    const Vec3 pl(x0, y0, h(x0, y0));
    const Vec3 tx(1, 0, 2 * ca * x0), ty(0, 1, 2 * cb * y0);
    const double ang = Uni(rng, 0, 2 * M_PI);
    const Vec3 tl = Normalized(std::cos(ang) * tx + std::sin(ang) * ty);
    const Vec3 nl = Normalized(Cross(tx, ty)); // points to the convex (upper) side
    const Vec3 dir = tl.x * ex + tl.y * ey + tl.z * ez;
    const Vec3 nrm = nl.x * ex + nl.y * ey + nl.z * ez;
    const Vec3 p0 = xf(pl);
    // Parameters of the touch point: the graph is affine in (s, t) over the xy triangle.
    const double tt = (y0 + 1) / 2, ss = (x0 + 1 - tt) / 2;
    PatchHit hits[kMaxPatchHits];
    PatchQueryStats st;
    auto nearCount = [&](int n, bool requireTangent)
    {
      int c = 0;
      for (int i = 0; i < n; ++i)
      {
        if (std::fabs(hits[i].U - ss) + std::fabs(hits[i].V - tt) < 0.05)
        {
          ++c;
          if (requireTangent)
          {
            EXPECT_TRUE(hits[i].Tangent) << "trial " << trial;
          }
        }
      }
      return c;
    };
    int n = IntersectPatch(b, Ray{ p0 - 2 * dir, dir }, 0, kInf, hits, &st);
    const int c0 = nearCount(n, true);
    EXPECT_LE(c0, 1) << "trial " << trial;
    EXPECT_FALSE(st.BudgetExceeded);
    tangentHits += c0;
    n = IntersectPatch(b, Ray{ p0 + 1e-6 * size * nrm - 2 * dir, dir }, 0, kInf, hits, &st);
    EXPECT_EQ(nearCount(n, false), 2) << "trial " << trial;
    ExpectWellFormed(b, Ray{ p0 + 1e-6 * size * nrm - 2 * dir, dir }, hits, n, 0, kInf);
    n = IntersectPatch(b, Ray{ p0 - 1e-6 * size * nrm - 2 * dir, dir }, 0, kInf, hits, &st);
    EXPECT_EQ(nearCount(n, false), 0) << "trial " << trial;
  }
  std::cout << "[ info ] exactly tangent rays reported as one Tangent hit: " << tangentHits
            << " of 300\n";
}

TEST(Tessellated, ConvergesQuadraticallyAndIsExactWhenFlat)
{
  Rng rng(31);
  const int Ns[5] = { 4, 8, 16, 32, 64 };
  double err[5] = { 0, 0, 0, 0, 0 };
  int rays = 0;
  for (int p = 0; p < 20; ++p)
  {
    const BezierTri b = RandomPatch(rng, 0.2);
    TessellatedPatch tps[5];
    for (int k = 0; k < 5; ++k)
    {
      tps[k] = Tessellate(b, Ns[k]);
    }
    for (int q = 0; q < 20; ++q)
    {
      const double s0 = Uni(rng, 0.1, 0.45), t0 = Uni(rng, 0.1, 0.45);
      const Vec3 d = RandUnit(rng);
      if (AbsCos(b, d, s0, t0) < 0.3)
      {
        continue;
      }
      const Ray r{ PatchPoint(b, s0, t0) - 2 * d, d };
      PatchHit he[kMaxPatchHits];
      const int ne = IntersectPatch(b, r, 0, kInf, he);
      ASSERT_GE(ne, 1);
      const PatchHit& ex = he[Closest(he, ne, s0, t0)];
      ++rays;
      for (int k = 0; k < 5; ++k)
      {
        PatchHit ht[16];
        const int nt = IntersectTessellated(tps[k], r, 0, kInf, ht, 16);
        ASSERT_GE(nt, 1);
        const PatchHit& h = ht[Closest(ht, nt, s0, t0)];
        err[k] = std::max(err[k],
          std::fabs(h.U - ex.U) + std::fabs(h.V - ex.V) + std::fabs(h.S - ex.S) / PatchSize(b));
      }
    }
  }
  EXPECT_GT(rays, 100);
  std::cout << "[ info ] tessellated max error (param + S/size) over " << rays << " rays:";
  for (int k = 0; k < 5; ++k)
  {
    std::cout << " N=" << Ns[k] << ": " << err[k];
  }
  std::cout << "\n";
  // Second order: quadrupling N divides the error by ~16 (single doublings fluctuate more,
  // with where the probe points fall inside the sub-triangles).
  for (int k = 0; k + 2 < 5; ++k)
  {
    const double ratio = err[k] / err[k + 2];
    EXPECT_GT(ratio, 8.0) << "N=" << Ns[k];
    EXPECT_LT(ratio, 32.0) << "N=" << Ns[k];
  }
  EXPECT_LT(err[4], 1e-3);

  // N = 1 on a flat patch is the exact hit.
  for (int k = 0; k < 200; ++k)
  {
    const Vec3 a = RandVec(rng, -1, 1), b = RandVec(rng, -1, 1), c = RandVec(rng, -1, 1);
    const BezierTri f = FlatPatch(a, b, c);
    const double w1 = Uni(rng, 0.05, 0.45), w2 = Uni(rng, 0.05, 0.45);
    const Vec3 d = RandUnit(rng);
    if (AbsCos(f, d, w1, w2) < 0.2)
    {
      continue;
    }
    const Ray r{ PatchPoint(f, w1, w2) - 3 * d, d };
    PatchHit he[kMaxPatchHits], ht[4];
    ASSERT_EQ(IntersectPatch(f, r, 0, kInf, he), 1);
    ASSERT_EQ(IntersectPatchTessellated(f, r, 1, 0, kInf, ht, 4), 1);
    EXPECT_NEAR(ht[0].U, he[0].U, 1e-13);
    EXPECT_NEAR(ht[0].V, he[0].V, 1e-13);
    EXPECT_NEAR(ht[0].S, he[0].S, 1e-13);
    EXPECT_NEAR(ht[0].DDotN, he[0].DDotN, 1e-12 * std::fabs(he[0].DDotN));
  }
}

TEST(Tessellated, HitOnSharedSubTriangleVertexReportedOnce)
{
  // Ray through the grid vertex (1/4, 1/4) of an N = 4 tessellation (six sub-triangles meet).
  const BezierTri b =
    GraphPatch(0, 0, 1, 0, 0, 1, [](double x, double y) { return 0.3 * x * x - 0.2 * x * y; });
  const Vec3 v = PatchPoint(b, 0.25, 0.25);
  const Ray r{ v + Vec3(0.1, 0.05, 2), Vec3(-0.1, -0.05, -2) };
  PatchHit h[16];
  const int n = IntersectPatchTessellated(b, r, 4, 0, kInf, h, 16);
  ASSERT_EQ(n, 1);
  EXPECT_NEAR(h[0].U, 0.25, 1e-14);
  EXPECT_NEAR(h[0].V, 0.25, 1e-14);
  EXPECT_NEAR(h[0].S, 1.0, 1e-14);
  // And through a point of a shared sub-triangle edge.
  const Vec3 e = PatchPoint(b, 0.5, 0.125);
  const Ray re{ e + Vec3(0.1, 0.05, 2), Vec3(-0.1, -0.05, -2) };
  EXPECT_EQ(IntersectPatchTessellated(b, re, 4, 0, kInf, h, 16), 1);
}

TEST(Tessellated, FacesSharingAnEdgeMeetExactly)
{
  // Two faces of one curved tetrahedron share the edge (1, 2) but see it from different
  // corners and directions (literal, non-dyadic coordinates so rounding differs by
  // path). Their tessellations must agree bit for bit along it: the fuzzer found a ray
  // aimed at such an edge passing between two faces (Fuzz/corpus/regress-paper-edge-crack).
  const Vec3 c0(0.013, -0.021, 0.007), c1(1.031, 0.017, -0.013), c2(-0.019, 0.977, 0.029),
    c3(0.023, 0.011, 1.043);
  const Vec3 m12 = 0.5 * (c1 + c2) + Vec3(0.071, 0.093, -0.037);
  BezierTri a, b;
  // Face (0, 1, 2) walks the edge 1 -> 2; face (3, 2, 1) walks it 2 -> 1.
  a.P[0] = c0, a.P[1] = c1, a.P[2] = c2;
  a.P[3] = 0.5 * (c0 + c1), a.P[4] = m12, a.P[5] = 0.5 * (c2 + c0);
  b.P[0] = c3, b.P[1] = c2, b.P[2] = c1;
  b.P[3] = 0.5 * (c3 + c2), b.P[4] = m12, b.P[5] = 0.5 * (c1 + c3);
  for (int N : { 3, 7, 20 })
  {
    const TessellatedPatch ta = Tessellate(a, N), tb = Tessellate(b, N);
    for (int k = 0; k <= N; ++k)
    {
      // Edge (1, 2) is i + j = N: in a at j = k from corner 1, in b at j = N - k from corner 2.
      const Vec3& va = ta.Verts[ta.Index(N - k, k)];
      const Vec3& vb = tb.Verts[tb.Index(k, N - k)];
      EXPECT_TRUE(va.x == vb.x && va.y == vb.y && va.z == vb.z) << "N " << N << ", k " << k;
      EXPECT_LE(Norm(va - PatchPoint(a, double(N - k) / N, double(k) / N)), 1e-15) << N;
    }
  }
}

TEST(ExactPatch, MissesAndDegenerateRays)
{
  Rng rng(3);
  PatchHit h[kMaxPatchHits];
  PatchQueryStats st;
  int boxRejects = 0;
  for (int k = 0; k < 1000; ++k)
  {
    const BezierTri b = RandomPatch(rng, 0.3);
    // Ray passing well outside the control-point box.
    const Vec3 d = RandUnit(rng);
    const Vec3 side = Normalized(Cross(d, RandUnit(rng)));
    const Ray r{ 5.0 * side - 3.0 * d, d };
    EXPECT_EQ(IntersectPatch(b, r, 0, kInf, h, &st), 0);
    boxRejects += st.SubTris == 0;
    // Segment that ends before the patch.
    const Ray r2{ b.P[0] - 10 * d, d };
    EXPECT_EQ(IntersectPatch(b, r2, 0, 5, h, &st), 0);
  }
  EXPECT_EQ(boxRejects, 1000); // rejected by the bounds, before any subdivision

  // Ray lying in the plane of a flat patch, through its interior: reported as no hit.
  const BezierTri f = FlatPatch({ 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 });
  EXPECT_EQ(IntersectPatch(f, Ray{ { -1, 0.25, 0 }, { 1, 0.1, 0 } }, 0, kInf, h, &st), 0);
  EXPECT_TRUE(st.Degenerate);
  // In a tilted plane with awkward coordinates.
  const Vec3 a(0.1, 0.7, -0.3), bb(1.3, 0.2, 0.9), c(-0.4, 1.1, 0.6);
  const BezierTri f2 = FlatPatch(a, bb, c);
  const Vec3 centre = PatchPoint(f2, 0.3, 0.3);
  EXPECT_EQ(IntersectPatch(f2, Ray{ centre - 2 * (bb - a), bb - a }, 0, kInf, h, &st), 0);
  EXPECT_TRUE(st.Degenerate);
  // Parallel to the plane but off it: nothing, quickly.
  EXPECT_EQ(IntersectPatch(f, Ray{ { -1, 0.25, 1e-3 }, { 1, 0, 0 } }, 0, kInf, h, &st), 0);
  // Zero and NaN directions, empty segment.
  EXPECT_EQ(IntersectPatch(f, Ray{ { 0.2, 0.2, 1 }, { 0, 0, 0 } }, 0, kInf, h), 0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(IntersectPatch(f, Ray{ { 0.2, 0.2, 1 }, { 0, nan, -1 } }, 0, kInf, h), 0);
  EXPECT_EQ(IntersectPatch(f, Ray{ { 0.2, 0.2, 1 }, { 0, 0, -1 } }, 2, 1, h), 0);
  // Sanity: the same flat patch hit head-on.
  ASSERT_EQ(IntersectPatch(f, Ray{ { 0.2, 0.3, 1 }, { 0, 0, -1 } }, 0, kInf, h, &st), 1);
  EXPECT_DOUBLE_EQ(h[0].U, 0.2);
  EXPECT_DOUBLE_EQ(h[0].V, 0.3);
  EXPECT_DOUBLE_EQ(h[0].S, 1.0);
  EXPECT_EQ(st.SubTris, 1);
  // Through a corner and an edge: OnEdge.
  ASSERT_EQ(IntersectPatch(f, Ray{ { 0, 0, 1 }, { 0, 0, -1 } }, 0, kInf, h), 1);
  EXPECT_TRUE(h[0].OnEdge);
  ASSERT_EQ(IntersectPatch(f, Ray{ { 0.5, 0.5, 1 }, { 0, 0, -1 } }, 0, kInf, h), 1);
  EXPECT_TRUE(h[0].OnEdge);
  EXPECT_EQ(IntersectPatch(f, Ray{ { 0.5, 0.5 + 1e-9, 1 }, { 0, 0, -1 } }, 0, kInf, h), 0);
}

TEST(ExactPatch, OffsetsAndScales)
{
  // Geometry on a dyadic grid (multiples of 2^-30, |x| < 4) so that the scalings by 2^+-20
  // (~1e6, ~1e-6) and integer offsets ~1e6 x scale are exact: the moved problem is the same
  // problem, and the kernel, whose tolerances are relative and which subtracts the ray origin
  // first, must give the local answer. Tolerance 1e-10 on parameters as in the contract;
  // measured errors are ~1e-15. A generic offset (rounding the input) is checked separately.
  Rng rng(8);
  auto dy = [](double x) { return std::ldexp(std::round(std::ldexp(x, 30)), -30); };
  auto dyv = [&](const Vec3& v) { return Vec3(dy(v.x), dy(v.y), dy(v.z)); };
  const double scales[3] = { 1.0, std::ldexp(1.0, -20), std::ldexp(1.0, 20) };
  const Vec3 offsets[3] = { { 0, 0, 0 }, { 1e6, -7e5, 3e5 }, { -999999, 123456, 654321 } };
  double worst = 0;
  for (int trial = 0; trial < 500; ++trial)
  {
    BezierTri b0 = RandomPatch(rng, 0.3);
    for (Vec3& p : b0.P)
    {
      p = dyv(p);
    }
    double s0 = Uni(rng, 0, 1), t0 = Uni(rng, 0, 1);
    if (s0 + t0 > 1)
    {
      s0 = 1 - s0;
      t0 = 1 - t0;
    }
    s0 = 0.02 + 0.96 * s0;
    t0 = 0.02 + 0.96 * t0;
    const Vec3 u = RandUnit(rng);
    if (AbsCos(b0, u, s0, t0) < 0.2 || Norm(PatchNormal(b0, s0, t0)) < 0.2)
    {
      continue;
    }
    // Dyadic origin; the direction (not moved by offsets, scaled exactly) reaches P(s0, t0).
    const Vec3 o0 = dyv(PatchPoint(b0, s0, t0) - 2.0 * u);
    const Vec3 d0 = PatchPoint(b0, s0, t0) - o0;
    // Local reference answer.
    PatchHit ref[kMaxPatchHits];
    const int nRef = IntersectPatch(b0, Ray{ o0, d0 }, 0, kInf, ref);
    ASSERT_GE(nRef, 1);
    const int kRef = Closest(ref, nRef, s0, t0);
    EXPECT_NEAR(ref[kRef].U, s0, 1e-12);
    EXPECT_NEAR(ref[kRef].V, t0, 1e-12);
    for (double sc : scales)
    {
      for (const Vec3& off : offsets)
      {
        BezierTri b;
        for (int i = 0; i < 6; ++i)
        {
          b.P[i] = sc * (b0.P[i] + off);
        }
        const Ray r{ sc * (o0 + off), sc * d0 };
        PatchHit h[kMaxPatchHits];
        const int n = IntersectPatch(b, r, 0, kInf, h);
        ASSERT_EQ(n, nRef) << "scale " << sc << " offset " << off.x;
        const int k = Closest(h, n, s0, t0);
        EXPECT_LE(std::fabs(h[k].U - s0), 1e-10);
        EXPECT_LE(std::fabs(h[k].V - t0), 1e-10);
        EXPECT_NEAR(h[k].S, ref[kRef].S, 1e-12 * ref[kRef].S);
        EXPECT_LE(Residual(b, r, h[k]), 1e-13 * PatchSize(b));
        worst = std::max(worst, std::fabs(h[k].U - ref[kRef].U) + std::fabs(h[k].V - ref[kRef].V));
      }
    }
  }
  std::cout << "[ info ] exact moves: worst parameter difference from the local answer " << worst
            << "\n";
  EXPECT_LE(worst, 1e-12);

  // Generic offset 1e6 of a unit-size patch (coordinates rounded to ~1e-10): the answer moves
  // by the input rounding, |dx| <= ~2 ulp(1e6) / (|P_s x P_t| / |P_s + P_t| ... ); bounded here
  // by 16 ulp(1e6) / (sigma |cos|) with sigma the smaller singular value of [P_s P_t].
  double worstGeneric = 0;
  for (int trial = 0; trial < 500; ++trial)
  {
    const BezierTri b0 = RandomPatch(rng, 0.3);
    const double s0 = Uni(rng, 0.1, 0.4), t0 = Uni(rng, 0.1, 0.4);
    const Vec3 d = RandUnit(rng);
    const double cs = AbsCos(b0, d, s0, t0);
    if (cs < 0.3)
    {
      continue;
    }
    Vec3 dS, dT;
    PatchDerivs(b0, s0, t0, dS, dT);
    const double a = Dot(dS, dS), c = Dot(dT, dT), bb = Dot(dS, dT);
    const double sigma = std::sqrt(0.5 * (a + c - std::hypot(a - c, 2 * bb)));
    const Vec3 off(1e6, -1e6, 1e6);
    BezierTri b;
    for (int i = 0; i < 6; ++i)
    {
      b.P[i] = b0.P[i] + off;
    }
    const Ray r{ (PatchPoint(b0, s0, t0) - 2.0 * d) + off, d };
    PatchHit h[kMaxPatchHits];
    const int n = IntersectPatch(b, r, 0, kInf, h);
    ASSERT_GE(n, 1);
    const int k = Closest(h, n, s0, t0);
    const double e = std::fabs(h[k].U - s0) + std::fabs(h[k].V - t0);
    const double ulp = std::ldexp(1.0, -33); // ulp(1e6) = 2^-33 ~ 1.2e-10
    EXPECT_LE(e, 16 * ulp / (sigma * cs));
    EXPECT_LE(Residual(b, r, h[k]), 1e-13 * PatchSize(b));
    worstGeneric = std::max(worstGeneric, e);
  }
  std::cout << "[ info ] generic offset 1e6: worst parameter error " << worstGeneric << "\n";
}

TEST(ExactPatch, FastPathAndTiming)
{
  // Not a benchmark: prints the cost per call for information and checks the fast path is
  // taken on nearly flat patches. Scenes: faces of mildly curved elements (5 %), strongly
  // curved (30 %), and rays that miss the bounds.
  Rng rng(42);
  struct Case
  {
    BezierTri B;
    Ray R;
  };
  auto makeCases = [&](double curv, bool hitBox)
  {
    std::vector<Case> cs;
    while (cs.size() < 20000)
    {
      const BezierTri b = RandomPatch(rng, curv);
      const Box3 box = PatchBounds(b);
      const double size = PatchSize(b);
      const Vec3 target = hitBox ? box.Min +
          Vec3(Uni(rng, 0, 1) * (box.Max.x - box.Min.x), Uni(rng, 0, 1) * (box.Max.y - box.Min.y),
            Uni(rng, 0, 1) * (box.Max.z - box.Min.z))
                                 : 0.5 * (box.Min + box.Max) + 3 * size * RandUnit(rng);
      const Vec3 d = RandUnit(rng);
      cs.push_back({ b, Ray{ target - 3 * size * d, d } });
    }
    return cs;
  };
  const char* names[3] = { "mild 5% (rays through the box)", "strong 30% (rays through the box)",
    "misses" };
  const std::vector<Case> sets[3] = { makeCases(0.05, true), makeCases(0.3, true),
    makeCases(0.05, false) };
  double nsPer[3];
  for (int c = 0; c < 3; ++c)
  {
    long long total = 0, subTris = 0;
    int fast = 0;
    PatchHit h[kMaxPatchHits];
    // Stats pass (untimed): the fast path covers almost all nearly flat patches.
    for (const Case& k : sets[c])
    {
      PatchQueryStats st;
      IntersectPatch(k.B, k.R, 0, kInf, h, &st);
      subTris += st.SubTris;
      fast += st.SubTris <= 1;
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (int rep = 0; rep < 5; ++rep)
    {
      for (const Case& k : sets[c])
      {
        total += IntersectPatch(k.B, k.R, 0, kInf, h);
      }
    }
    const double ns =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    nsPer[c] = ns / (5.0 * sets[c].size());
    std::cout << "[ info ] IntersectPatch " << names[c] << ": " << nsPer[c] << " ns/call, "
              << double(total) / (5.0 * sets[c].size()) << " hits/call, fast path "
              << 100.0 * fast / sets[c].size() << " %, mean sub-triangles "
              << double(subTris) / sets[c].size() << "\n";
    EXPECT_GT(subTris, 0);
    // Work per call, pinned loosely (here: 0.80, 2.14 and 0.005 sub-triangles;
    // fast path 98.9, 76 and 99.99 %).
    const double meanSub = double(subTris) / sets[c].size();
    const double fastShare = double(fast) / sets[c].size();
    EXPECT_LE(meanSub, c == 0 ? 1.2 : (c == 1 ? 3.5 : 0.05)) << names[c];
    EXPECT_GE(fastShare, c == 0 ? 0.95 : (c == 1 ? 0.6 : 0.99)) << names[c];
  }
  // Nearly flat patch, transversal ray through it: certified on the whole triangle.
  {
    int fast = 0, n = 0;
    for (int k = 0; k < 5000; ++k)
    {
      const BezierTri b = RandomPatch(rng, 0.05);
      double s0 = Uni(rng, 0, 1), t0 = Uni(rng, 0, 1);
      if (s0 + t0 > 1)
      {
        s0 = 1 - s0;
        t0 = 1 - t0;
      }
      const Vec3 d = RandUnit(rng);
      if (AbsCos(b, d, s0, t0) < 0.3)
      {
        continue;
      }
      PatchHit h[kMaxPatchHits];
      PatchQueryStats st;
      EXPECT_GE(IntersectPatch(b, Ray{ PatchPoint(b, s0, t0) - 2 * d, d }, 0, kInf, h, &st), 1);
      fast += st.SubTris == 1;
      ++n;
    }
    std::cout << "[ info ] fast path on nearly flat patches, transversal rays: " << fast << " / "
              << n << "\n";
    EXPECT_GT(fast, int(0.99 * n));
  }
  // Time per call is printed only: speed is the benchmark's to measure
  // (Testing/Benchmark); the fast-path count above is what this test pins.

  // Tessellated N = 20 for comparison.
  {
    const std::vector<Case>& cs = sets[0];
    std::vector<TessellatedPatch> tps;
    for (size_t i = 0; i < 2000; ++i)
    {
      tps.push_back(Tessellate(cs[i].B, 20));
    }
    PatchHit h[16];
    long long total = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < 2000; ++i)
    {
      total += IntersectTessellated(tps[i], cs[i].R, 0, kInf, h, 16);
    }
    const double ns =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "[ info ] IntersectTessellated N=20 (cached), mild: " << ns / 2000 << " ns/call, "
              << double(total) / 2000 << " hits/call\n";
    EXPECT_GT(total, 0);
  }
}
