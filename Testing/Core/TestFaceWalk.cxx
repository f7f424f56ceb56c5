// SPDX-License-Identifier: BSD-3-Clause
// cqFaceWalk.h's segments by face adjacency and cqExitSeries.h's exits,
// against what shares none of their code:
// - on a twisted grid of curved tetrahedra, the segments of CollectHits +
//   BuildSegments (every face hit from the BVH and IntersectPatch, grouped by
//   counting): seeded rays from outside, with an end (sEnd), and the field
//   series from the walk's parameter curves against the series from scratch;
// - on straight-sided elements (the series and the affine exit), the
//   closed-form chord from the barycentric coordinates (linear along the ray);
// - on a curved element, a dense scan of the inside test (cq::Invert at
//   every sample) refined by bisection;
// - the walk gives up (returns false) where it cannot vouch: a camera inside
//   the mesh, rays through an inner vertex and a corner of the mesh.
// Pinned literals for the single-sign-change root and a curved exit; a
// constant element's field along a segment.
#include "cqBasis.h"
#include "cqBernstein.h"
#include "cqExitSeries.h"
#include "cqFaceWalk.h"
#include "cqFieldAlongSegment.h"
#include "cqFieldSeries.h"
#include "cqInvert.h"
#include "cqMesh.h"
#include "cqRoots.h"
#include "cqSegments.h"
#include "cqTraceScene.h"
#include "cqTwoTets.h"
#include "cqTypes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace
{
using namespace cq;

/// An n x n x n grid of unit cubes over [0, 1]^3, six tetrahedra per cube
/// (Kuhn's split along the main diagonal: conforming), quadratic nodes at
/// the edge midpoints, every node moved by a twist about the z axis (angle
/// `twist` z) and a bulge in x: curved faces inside and on the boundary.
struct TwistedGrid
{
  std::vector<double> Xyz;
  std::vector<int64_t> Conn;
  std::vector<CellKind> Kinds;
  std::vector<int64_t> Offsets;
  Mesh M;
  MeshReport Report;
  TraceScene Scene;

  static Vec3 Place(const Vec3& p, double twist)
  {
    const double a = twist * p.z;
    const double x = p.x - 0.5, y = p.y - 0.5;
    const double bulge = 0.08 * std::sin(3.0 * p.y) * p.z;
    return Vec3(0.5 + std::cos(a) * x - std::sin(a) * y + bulge,
      0.5 + std::sin(a) * x + std::cos(a) * y, p.z + 0.05 * std::sin(2.0 * p.x));
  }

  TwistedGrid(int n, double twist)
  {
    std::map<std::pair<int64_t, int64_t>, int64_t> mid;
    std::vector<Vec3> ref;
    auto corner = [&](int i, int j, int k)
    { return static_cast<int64_t>((k * (n + 1) + j) * (n + 1) + i); };
    for (int k = 0; k <= n; ++k)
    {
      for (int j = 0; j <= n; ++j)
      {
        for (int i = 0; i <= n; ++i)
        {
          ref.emplace_back(double(i) / n, double(j) / n, double(k) / n);
        }
      }
    }
    // Kuhn's six tetrahedra of the cube: paths from corner 0 to corner 7
    // through the axis permutations.
    static const int kPerm[6][3] = { { 0, 1, 2 }, { 0, 2, 1 }, { 1, 0, 2 }, { 1, 2, 0 },
      { 2, 0, 1 }, { 2, 1, 0 } };
    static const int kEdge[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };
    for (int k = 0; k < n; ++k)
    {
      for (int j = 0; j < n; ++j)
      {
        for (int i = 0; i < n; ++i)
        {
          for (const auto& perm : kPerm)
          {
            int c[3] = { i, j, k };
            int64_t v[4];
            v[0] = corner(c[0], c[1], c[2]);
            for (int s = 0; s < 3; ++s)
            {
              ++c[perm[s]];
              v[s + 1] = corner(c[0], c[1], c[2]);
            }
            // Positive orientation in the reference grid.
            const Vec3 a = ref[v[1]] - ref[v[0]], b = ref[v[2]] - ref[v[0]],
                       d = ref[v[3]] - ref[v[0]];
            if (Det3(a, b, d) < 0)
            {
              std::swap(v[1], v[2]);
            }
            this->Offsets.push_back(static_cast<int64_t>(this->Conn.size()));
            this->Conn.insert(this->Conn.end(), v, v + 4);
            for (const auto& e : kEdge)
            {
              const std::pair<int64_t, int64_t> key(
                std::min(v[e[0]], v[e[1]]), std::max(v[e[0]], v[e[1]]));
              auto it = mid.find(key);
              if (it == mid.end())
              {
                it = mid.emplace(key, static_cast<int64_t>(ref.size())).first;
                ref.push_back(0.5 * (ref[key.first] + ref[key.second]));
              }
              this->Conn.push_back(it->second);
            }
            this->Kinds.push_back(CellKind::QuadraticTet);
          }
        }
      }
    }
    this->Offsets.push_back(static_cast<int64_t>(this->Conn.size()));
    for (const Vec3& p : ref)
    {
      const Vec3 q = Place(p, twist);
      this->Xyz.insert(this->Xyz.end(), { q.x, q.y, q.z });
    }
    MeshInput in;
    in.Points = this->Xyz.data();
    in.NumPoints = static_cast<int64_t>(ref.size());
    in.CellKinds = this->Kinds.data();
    in.NumCells = static_cast<int64_t>(this->Kinds.size());
    in.Offsets = this->Offsets.data();
    in.Connectivity = this->Conn.data();
    this->Report = BuildMesh(in, MeshOptions(), this->M);
    if (this->Report.Ok)
    {
      BuildTraceScene(this->M, this->Scene);
    }
  }

  double GroupTol(const Ray& r) const { return 1e-10 * this->Scene.Size / Norm(r.Direction); }

  /// The reference: every face hit, grouped by counting.
  std::vector<RaySegment> ByHits(const Ray& r, double sEnd) const
  {
    std::vector<RayHit> hits;
    CollectHits(this->Scene, r, 1e300, false, hits);
    std::vector<RaySegment> segs;
    BuildSegments(this->M, r, hits, this->GroupTol(r), segs, sEnd);
    return segs;
  }

  /// A world ray as the kernel sees it (local frame).
  Ray Local(const Vec3& o, const Vec3& d) const
  {
    Ray r;
    r.Origin = o - this->M.Origin;
    r.Direction = d;
    return r;
  }
};

/// Walked segments equal the reference: the same elements in order, the ends
/// to 1e-10 of the ray's length scale (both are Newton roots on the same
/// patches, to round-off), the parameters to 1e-7 (the reference's hit
/// parameters are stored in float and refined only later, by inversion).
void ExpectSameSegments(
  const std::vector<RaySegment>& walk, const std::vector<RaySegment>& ref, const char* what)
{
  ASSERT_EQ(walk.size(), ref.size()) << what;
  for (size_t i = 0; i < walk.size(); ++i)
  {
    EXPECT_EQ(walk[i].Element, ref[i].Element) << what << " segment " << i;
    EXPECT_NEAR(walk[i].S0, ref[i].S0, 1e-10) << what << " segment " << i;
    EXPECT_NEAR(walk[i].S1, ref[i].S1, 1e-10) << what << " segment " << i;
    EXPECT_LE(Norm(walk[i].Uvw0 - ref[i].Uvw0), 1e-6) << what << " segment " << i;
    EXPECT_LE(Norm(walk[i].Uvw1 - ref[i].Uvw1), 1e-6) << what << " segment " << i;
  }
}

/// Seeded rays from a sphere around the grid through random points of it.
template <class F>
void ForRandomRays(uint32_t seed, int count, F&& f)
{
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < count; ++i)
  {
    const double th = 2 * M_PI * u(gen), z = 2 * u(gen) - 1, rr = std::sqrt(1 - z * z);
    const Vec3 o = Vec3(0.5, 0.5, 0.5) + 3.0 * Vec3(rr * std::cos(th), rr * std::sin(th), z);
    const Vec3 target(0.1 + 0.8 * u(gen), 0.1 + 0.8 * u(gen), 0.1 + 0.8 * u(gen));
    f(o, (0.5 + u(gen)) * (target - o), i);
  }
}

TEST(FaceWalk, MatchesEveryFaceHitOnATwistedGrid)
{
  const TwistedGrid g(4, 0.9);
  ASSERT_TRUE(g.Report.Ok) << g.Report.Error;
  ASSERT_EQ(g.Scene.ElementFaces.size(), 4 * static_cast<size_t>(g.M.NumElements()));
  int walked = 0, n = 0;
  int64_t segments = 0;
  ForRandomRays(20261221u, 3000,
    [&](const Vec3& o, const Vec3& d, int i)
    {
      const Ray r = g.Local(o, d);
      std::vector<RaySegment> segs;
      WalkStats st;
      ++n;
      if (!WalkSegments(g.Scene, r, g.GroupTol(r), segs, 1e300, st))
      {
        return;
      }
      ++walked;
      segments += static_cast<int64_t>(segs.size());
      char what[64];
      std::snprintf(what, sizeof(what), "ray %d", i);
      ExpectSameSegments(segs, g.ByHits(r, 1e300), what);
    });
  // Random rays come within 1e-6 (in weights) of an edge rarely: the
  // walk leaves at most 2 % of them to the hits.
  EXPECT_GE(walked, n * 98 / 100) << walked << " of " << n;
  EXPECT_GT(segments, 10 * walked); // the rays cross the grid, not a corner
}

TEST(FaceWalk, CurvesGiveTheFieldSeriesFromScratch)
{
  const TwistedGrid g(4, 0.9);
  ASSERT_TRUE(g.Report.Ok);
  // A smooth field, nodal: f = sin(3 x) + y z.
  std::vector<double> nodal;
  for (size_t i = 0; i < g.Xyz.size(); i += 3)
  {
    nodal.push_back(std::sin(3 * g.Xyz[i]) + g.Xyz[i + 1] * g.Xyz[i + 2]);
  }
  std::vector<double> coeffs;
  std::string err;
  ASSERT_TRUE(BuildBezierField(g.M, nodal.data(), false, coeffs, err)) << err;
  int compared = 0;
  ForRandomRays(4242u, 400,
    [&](const Vec3& o, const Vec3& d, int i)
    {
      const Ray r = g.Local(o, d);
      std::vector<RaySegment> segs;
      std::vector<SegmentCurve> curves;
      WalkStats st;
      if (!WalkSegments(g.Scene, r, g.GroupTol(r), segs, 1e300, st, &curves))
      {
        return;
      }
      ASSERT_EQ(curves.size(), segs.size());
      for (size_t k = 0; k < segs.size(); ++k)
      {
        if (curves[k].Order == 0)
        {
          continue;
        }
        const RaySegment& sg = segs[k];
        const LocalTet t = MakeLocalTet(g.M.Element(sg.Element));
        const double* c = coeffs.data() + 10 * static_cast<int64_t>(sg.Element);
        const Vec3 x0 = r.Origin + sg.S0 * r.Direction;
        const Vec3 D = (sg.S1 - sg.S0) * r.Direction;
        for (const double tol : { 1e-3, 1e-8 })
        {
          BernsteinPoly a, b;
          const FieldSeriesResult ra = FieldSeries(t, c, sg.Uvw0, sg.Uvw1, x0, D, tol, a);
          const FieldSeriesResult rb =
            FieldSeries(t, c, sg.Uvw0, sg.Uvw1, x0, D, tol, b, nullptr, &curves[k]);
          ASSERT_EQ(ra.Converged, rb.Converged) << "ray " << i << " segment " << k;
          if (!ra.Converged)
          {
            continue;
          }
          // The same orders: the curve is the series of the same chord from
          // the same start, so the coefficients agree to round-off.
          ASSERT_EQ(ra.Order, rb.Order) << "ray " << i << " segment " << k;
          for (int j = 0; j <= a.Degree; ++j)
          {
            EXPECT_NEAR(a.C[j], b.C[j], 1e-9) << "ray " << i << " segment " << k << " tol " << tol;
          }
          ++compared;
        }
      }
    });
  EXPECT_GT(compared, 2000);
}

TEST(FieldAlongSegment, AConstantElementIsItsValue)
{
  // Cell data (10 equal coefficients): the constant itself, with no field
  // evaluation, on a curved element; the paper's method keeps its own fit
  // (its inside test can still drop the segment).
  const TwistedGrid g(2, 0.9);
  ASSERT_TRUE(g.Report.Ok);
  std::vector<double> cells(static_cast<size_t>(g.M.NumElements()), 0.0);
  for (size_t e = 0; e < cells.size(); ++e)
  {
    cells[e] = 0.25 + 0.01 * static_cast<double>(e);
  }
  std::vector<double> coeffs;
  std::string err;
  ASSERT_TRUE(BuildBezierField(g.M, cells.data(), true, coeffs, err)) << err;
  const Ray r = g.Local(Vec3(0.43, 0.37, -2.0), Vec3(0.01, 0.02, 1.0));
  std::vector<RaySegment> segs;
  WalkStats st;
  ASSERT_TRUE(WalkSegments(g.Scene, r, g.GroupTol(r), segs, 1e300, st));
  ASSERT_FALSE(segs.empty());
  for (const RaySegment& sg : segs)
  {
    BernsteinPoly poly;
    TraceStats ts;
    ASSERT_EQ(
      FieldAlongSegment(g.M, coeffs.data(), r, sg, TraceMethod::Exact, 1e-9, nullptr, poly, ts),
      FieldFit::Fitted);
    EXPECT_EQ(poly.Degree, 0);
    EXPECT_EQ(poly.C[0], cells[sg.Element]);
    EXPECT_EQ(ts.FieldEvaluations, 0);
    BernsteinPoly paper;
    paper.Degree = -1;
    if (FieldAlongSegment(g.M, coeffs.data(), r, sg, TraceMethod::Paper, 1e-9, nullptr, paper,
          ts) == FieldFit::Fitted)
    {
      EXPECT_EQ(paper.Degree, 2);
    }
  }
}

TEST(FaceWalk, EndsAtSEndAsTheHitsDo)
{
  const TwistedGrid g(3, 0.7);
  ASSERT_TRUE(g.Report.Ok);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(0.3, 0.9);
  int walked = 0;
  ForRandomRays(99u, 500,
    [&](const Vec3& o, const Vec3& d, int i)
    {
      const Ray r = g.Local(o, d);
      const double sEnd = u(gen); // the ray reaches the grid near s = 0.5 .. 1
      std::vector<RaySegment> segs;
      WalkStats st;
      if (!WalkSegments(g.Scene, r, g.GroupTol(r), segs, sEnd, st))
      {
        return;
      }
      ++walked;
      char what[64];
      std::snprintf(what, sizeof(what), "ray %d, sEnd %.17g", i, sEnd);
      ExpectSameSegments(segs, g.ByHits(r, sEnd), what);
      for (const RaySegment& s : segs)
      {
        EXPECT_LE(s.S1, sEnd) << what;
      }
    });
  EXPECT_GE(walked, 490);
}

TEST(FaceWalk, GivesUpWhereItCannotVouch)
{
  const TwistedGrid g(2, 0.5);
  ASSERT_TRUE(g.Report.Ok);
  std::vector<RaySegment> segs;
  WalkStats st;
  auto walk = [&](const Vec3& o, const Vec3& d)
  {
    const Ray r = g.Local(o, d);
    return WalkSegments(g.Scene, r, g.GroupTol(r), segs, 1e300, st);
  };
  // A clean ray first, so the cases below fail for their own reason.
  EXPECT_TRUE(walk(Vec3(0.43, 0.37, -2.0), Vec3(0.01, 0.02, 1.0)));
  // The camera inside the mesh: the first boundary crossing leaves it, also
  // when the ray ends before it.
  EXPECT_FALSE(walk(Vec3(0.43, 0.37, 0.41), Vec3(0.01, 0.02, 1.0)));
  {
    const Ray r = g.Local(Vec3(0.43, 0.37, 0.41), Vec3(0.01, 0.02, 1.0));
    EXPECT_FALSE(WalkSegments(g.Scene, r, g.GroupTol(r), segs, 0.1, st));
  }
  // Through a mesh vertex: the grid's centre node (reference (0.5, 0.5, 0.5)).
  const Vec3 centre = TwistedGrid::Place(Vec3(0.5, 0.5, 0.5), 0.5);
  EXPECT_FALSE(walk(Vec3(3.0, 0.3, -2.0), centre - Vec3(3.0, 0.3, -2.0)));
  // Through a corner of the mesh (a boundary vertex), along the chord to the
  // node half way up its curved edge.
  const Vec3 a = TwistedGrid::Place(Vec3(0, 0, 0), 0.5);
  const Vec3 b = TwistedGrid::Place(Vec3(0, 0, 0.5), 0.5);
  EXPECT_FALSE(walk(a - 2.0 * (b - a), b - a));
}

//------------------------------------------------------------------------------
// The exit series on one element
//------------------------------------------------------------------------------

TEST(ExitSeries, StraightTetExitIsTheClosedFormChord)
{
  // The unit tetrahedron with straight edges: weights linear along the ray,
  // the exit where the first of them reaches 0; the series (its terms end at
  // the first order) and FindExitAffine both.
  BezierTet b;
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  b = LinearTetToBezier(c);
  const LocalTet t = MakeLocalTet(b);
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(0.05, 0.3);
  for (int i = 0; i < 200; ++i)
  {
    // From a point of face 3 (w = 0: the face (0, 2, 1)) upwards.
    const Vec3 p0(u(gen), u(gen), 0.0);
    const Vec3 d(u(gen) - 0.175, u(gen) - 0.175, u(gen) + 0.1);
    Ray ray;
    ray.Origin = p0;
    ray.Direction = d;
    const SeriesExit ex = FindExitBySeries(t, ray, 0.0, p0, 3);
    ASSERT_EQ(ex.Status, ExitStatus::Exit) << i;
    const SeriesExit ea = FindExitAffine(t, ray, 0.0, p0, 3);
    ASSERT_EQ(ea.Status, ExitStatus::Exit) << i;
    // Closed form: the first s > 0 where u, v or 1 - u - v - w reaches 0.
    const double l[3] = { p0.x, p0.y, 1 - p0.x - p0.y };
    const double dl[3] = { d.x, d.y, -(d.x + d.y + d.z) };
    const int face[3] = { 2, 0, 1 }; // u = 0 on face 2, v = 0 on face 0, l0 = 0 on face 1
    double best = HUGE_VAL;
    int bestFace = -1;
    for (int k = 0; k < 3; ++k)
    {
      if (dl[k] < 0 && -l[k] / dl[k] < best)
      {
        best = -l[k] / dl[k];
        bestFace = face[k];
      }
    }
    EXPECT_EQ(ex.LocalFace, bestFace) << i;
    EXPECT_NEAR(ex.S, best, 1e-9 * best) << i;
    EXPECT_EQ(ea.LocalFace, bestFace) << i;
    EXPECT_NEAR(ea.S, best, 1e-12 * best) << i;
  }
}

/// The reference exit of a curved element: the inside test (Invert) at dense
/// samples, the first sample outside refined by bisection.
double ScannedExit(const BezierTet& b, const Ray& r, double s0, double sMax)
{
  const int n = 4000;
  double prev = s0;
  for (int i = 1; i <= n; ++i)
  {
    const double s = s0 + (sMax - s0) * i / n;
    const InverseResult inv = Invert(b, r.Origin + s * r.Direction);
    if (inv.Status != InverseStatus::Inside)
    {
      double lo = prev, hi = s;
      for (int it = 0; it < 60; ++it)
      {
        const double m = 0.5 * (lo + hi);
        (Invert(b, r.Origin + m * r.Direction).Status == InverseStatus::Inside ? lo : hi) = m;
      }
      return 0.5 * (lo + hi);
    }
    prev = s;
  }
  return sMax;
}

TEST(ExitSeries, CurvedExitMatchesTheScannedInsideTest)
{
  // A curved element: the unit tetrahedron with its edge nodes pushed out
  // (literal control points), entered at the centre of face 3 (w = 0).
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  BezierTet b = LinearTetToBezier(c);
  b.P[4] += Vec3(0.0, -0.08, 0.02);
  b.P[5] += Vec3(0.07, 0.07, 0.03);
  b.P[6] += Vec3(-0.06, 0.0, 0.02);
  b.P[7] += Vec3(-0.05, -0.05, 0.0);
  b.P[8] += Vec3(0.09, 0.0, 0.06);
  b.P[9] += Vec3(0.0, 0.09, 0.06);
  const LocalTet t = MakeLocalTet(b);
  const Vec3 uvw0(1.0 / 3, 1.0 / 3, 0.0);
  Ray r;
  r.Origin = EvalPosition(b, uvw0);
  const Vec3 dirs[4] = { Vec3(0.2, 0.1, 1.0), Vec3(0.6, 0.5, 0.3), Vec3(-0.4, 0.1, 0.5),
    Vec3(0.05, -0.5, 0.4) };
  for (const Vec3& d : dirs)
  {
    r.Direction = d;
    const SeriesExit ex = FindExitBySeries(t, r, 0.0, uvw0, 3);
    ASSERT_EQ(ex.Status, ExitStatus::Exit);
    const double ref = ScannedExit(b, r, 1e-9, 4.0);
    // The series' estimate, before the face polish: within its tail (1e-6
    // in weights) over the weight's slope, here < 1e-5 in s.
    EXPECT_NEAR(ex.S, ref, 1e-5) << d.x << " " << d.y << " " << d.z;
    EXPECT_LE(std::fabs(MinWeight(ex.Uvw)), 1e-5);
  }
}

TEST(ExitSeries, FirstRootMatchesTheRootIsolation)
{
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int withRoot = 0;
  for (int i = 0; i < 20000; ++i)
  {
    BernsteinPoly p;
    p.Degree = 1 + i % 9;
    for (int k = 0; k <= p.Degree; ++k)
    {
      p.C[k] = u(gen);
    }
    p.C[0] = std::fabs(p.C[0]) + 1e-3;
    double a = -1, r[2];
    const bool fa = detail::FirstRoot(p, a);
    const int n = RootsInUnitInterval(p, 0.0, r, 1);
    ASSERT_EQ(fa, n == 1 && r[0] > 0) << i;
    if (fa)
    {
      ++withRoot;
      EXPECT_NEAR(a, r[0], 1e-9) << i;
    }
  }
  EXPECT_GT(withRoot, 5000);
  // Pinned: one sign change, where Newton's last step lands on the
  // bracket's end: the root is that step, not the bracket's midpoint (0.2605).
  BernsteinPoly p;
  p.Degree = 5;
  const double c[6] = { 0.19613103362654649, 0.34330818356066373, -0.17642424164438175,
    -0.60489821269495159, -0.42074071211187303, -0.71575973401054949 };
  std::copy(c, c + 6, p.C);
  double a = 0;
  ASSERT_TRUE(detail::FirstRoot(p, a));
  EXPECT_NEAR(a, 0.30600434178595559, 1e-12);
}

} // namespace
