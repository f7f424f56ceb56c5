// SPDX-License-Identifier: BSD-3-Clause
// cqRayTrace.h's segment building (CollectHits + BuildSegments) on two
// straight-sided quadratic tetrahedra sharing a face, where each element's
// chord along a ray is known exactly from its barycentric coordinates
// (linear along the ray). Seeded rays aimed at vertices, edge midpoints, the
// shared face and random points, plus pinned regressions found by the kernel
// fuzzer (Testing/Fuzz), with literal coordinates.
#include "cqMesh.h"
#include "cqRayTrace.h"
#include "cqTestTransferFunction.h"
#include "cqTwoTets.h"
#include "cqTypes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

namespace
{
using namespace cq;

using cqtest::kTwoTetCorner;
using cqtest::kTwoTetCorners;

/// cqTwoTets.h's mesh, straight-sided, scaled by `scale` and moved by `shift`.
struct TwoTets
{
  std::vector<Vec3> World; // corners, scaled and moved
  Mesh M;
  MeshReport Report;
  TraceScene Scene;

  explicit TwoTets(double scale = 1.0, const Vec3& shift = Vec3())
  {
    const auto place = [&](const Vec3& p) { return scale * p + shift; };
    const cqtest::TwoTetArrays arrays = cqtest::MakeTwoTets(place);
    for (const Vec3& c : kTwoTetCorner)
    {
      this->World.push_back(place(c));
    }
    this->Report = BuildMesh(arrays.Input(), MeshOptions(), this->M);
    BuildTraceScene(this->M, this->Scene);
  }

  /// Exact chord [s0, s1] of element e along the world ray within [0, sEnd]; false if empty.
  bool Chord(int e, const Vec3& o, const Vec3& d, double sEnd, double& s0, double& s1) const
  {
    const Vec3& p0 = this->World[kTwoTetCorners[e][0]];
    const Vec3 a = this->World[kTwoTetCorners[e][1]] - p0,
               b = this->World[kTwoTetCorners[e][2]] - p0,
               c = this->World[kTwoTetCorners[e][3]] - p0;
    const double det = Det3(a, b, c);
    // uvw(s) = M^-1 (o - p0 + s d) by Cramer's rule; lambda = (1 - u - v - w, u, v, w).
    const Vec3 r = o - p0;
    const double u0 = Det3(r, b, c) / det, v0 = Det3(a, r, c) / det, w0 = Det3(a, b, r) / det;
    const double u1 = Det3(d, b, c) / det, v1 = Det3(a, d, c) / det, w1 = Det3(a, b, d) / det;
    const double A[4] = { 1 - u0 - v0 - w0, u0, v0, w0 };
    const double B[4] = { -u1 - v1 - w1, u1, v1, w1 };
    s0 = 0;
    s1 = sEnd;
    for (int k = 0; k < 4; ++k)
    {
      if (B[k] == 0)
      {
        if (A[k] < 0)
        {
          return false;
        }
        continue;
      }
      const double t = -A[k] / B[k];
      if (B[k] > 0)
      {
        s0 = std::max(s0, t);
      }
      else
      {
        s1 = std::min(s1, t);
      }
    }
    return s1 >= s0;
  }

  std::vector<RaySegment> Segments(const Vec3& o, const Vec3& d, double sEnd) const
  {
    Ray ray;
    ray.Origin = o - this->M.Origin;
    ray.Direction = d;
    std::vector<RayHit> hits;
    CollectHits(this->Scene, ray, 1e300, false, hits); // the whole ray (BuildSegments clips)
    std::vector<RaySegment> segs;
    // The grouping tolerance TraceRay uses.
    BuildSegments(this->M, ray, hits, 1e-10 * this->Scene.Size / Norm(d), segs, sEnd);
    return segs;
  }
};

/// Segments against the exact chords: per element, the covered length must
/// match, and every segment's end parameters must map to its end points.
void CheckAgainstChords(
  const TwoTets& t, const Vec3& o, const Vec3& d, double sEnd, const char* what)
{
  char ray[256];
  std::snprintf(ray, sizeof(ray),
    "o = (%.17g, %.17g, %.17g), d = (%.17g, %.17g, %.17g), sEnd %.17g", o.x, o.y, o.z, d.x, d.y,
    d.z, sEnd);
  SCOPED_TRACE(ray);
  const std::vector<RaySegment> segs = t.Segments(o, d, sEnd);
  const double tol = 1e-9 * t.Scene.Size / Norm(d); // the 1e-10 grouping, with margin
  double covered[2] = { 0, 0 };
  for (size_t k = 0; k < segs.size(); ++k)
  {
    const RaySegment& s = segs[k];
    ASSERT_TRUE(s.Element == 0 || s.Element == 1) << what;
    ASSERT_LE(s.S0, s.S1) << what;
    if (k > 0)
    {
      EXPECT_LE(segs[k - 1].S1, s.S0 + tol) << what << ": segments overlap";
    }
    EXPECT_GE(s.S0, -tol) << what;
    EXPECT_LE(s.S1, sEnd + tol) << what;
    covered[s.Element] += s.S1 - s.S0;
    // End parameters come from the hits' float (U, V) (seeds that the field code refines
    // by inversion), so they sit on the ray to float precision: 1e-6 of the mesh size.
    const BezierTet tet = t.M.Element(s.Element);
    const Vec3 local = o - t.M.Origin;
    EXPECT_LE(Norm(EvalPosition(tet, s.Uvw0) - (local + s.S0 * d)), 1e-6 * t.Scene.Size)
      << what << ": entry parameters off the ray";
    EXPECT_LE(Norm(EvalPosition(tet, s.Uvw1) - (local + s.S1 * d)), 1e-6 * t.Scene.Size)
      << what << ": exit parameters off the ray";
  }
  for (int e = 0; e < 2; ++e)
  {
    double s0, s1;
    const double exact = t.Chord(e, o, d, sEnd, s0, s1) ? s1 - s0 : 0.0;
    EXPECT_NEAR(covered[e], exact, 2 * tol) << what << ": element " << e << " chord";
  }
}

TEST(RayTrace, SegmentsMatchExactChordsOnSeededRays)
{
  const TwoTets t;
  ASSERT_TRUE(t.Report.Ok) << t.Report.Error;
  ASSERT_EQ(t.Report.NumFaces, 7);
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  // Targets: the 5 vertices, the 9 edge midpoints, the shared face's centroid, random points.
  std::vector<Vec3> targets(kTwoTetCorner, kTwoTetCorner + 5);
  for (const auto& c : kTwoTetCorners)
  {
    for (int i = 0; i < 4; ++i)
    {
      for (int j = i + 1; j < 4; ++j)
      {
        targets.push_back(0.5 * (kTwoTetCorner[c[i]] + kTwoTetCorner[c[j]]));
      }
    }
  }
  targets.push_back((1.0 / 3.0) * (kTwoTetCorner[1] + kTwoTetCorner[2] + kTwoTetCorner[3]));
  int rays = 0;
  for (int k = 0; k < 3000; ++k)
  {
    const Vec3 target = k % 3 == 0
      ? Vec3(0.5 * uni(rng) + 0.3, 0.5 * uni(rng) + 0.3, 0.5 * uni(rng) + 0.3)
      : targets[static_cast<size_t>(k) % targets.size()];
    const Vec3 o = target + 3.0 * Vec3(uni(rng), uni(rng), uni(rng));
    const Vec3 d = target - o;
    if (!(Norm(d) > 1e-3))
    {
      continue;
    }
    // Unlimited, and ending at a depth inside the mesh half the time.
    const double sEnd = k % 2 ? 4.0 : 0.5 + uni(rng) * 0.6;
    CheckAgainstChords(t, o, d, sEnd, "seeded ray");
    ++rays;
  }
  EXPECT_GT(rays, 2900);
}

TEST(RayTrace, RayThroughASharedVertexFromOutsideEndsThere)
{
  // Fuzzer regression (scaled 1e-6, curved nodes): a ray from outside through the
  // vertex shared by both elements counted one net entry there and, with a depth
  // limit, got a segment from the vertex to the depth limit entirely outside the
  // mesh. Literal straight version at both scales.
  for (double scale : { 1.0, 1e-6 })
  {
    const TwoTets t(scale);
    ASSERT_TRUE(t.Report.Ok);
    const Vec3 o = scale * Vec3(-0.4790921836975031, -1.4651823895401324, -1.4617924979538656);
    const Vec3 d = t.World[1] - o; // through vertex 1 at s = 1
    CheckAgainstChords(t, o, d, 4.0, "through vertex 1");
    for (const RaySegment& s : t.Segments(o, d, 4.0))
    {
      EXPECT_LE(s.S1 - s.S0, 1e-9) << "a segment beyond the vertex, scale " << scale;
    }
  }
}

TEST(RayTrace, DepthLimitInsideAnElement)
{
  const TwoTets t;
  const Vec3 o(0.1, 0.1, -1.0);
  const Vec3 d(0, 0, 1);
  // Enters element 0 at s = 1 (z = 0), would leave at z = 0.8: stopped at s = 1.5 (z = 0.5).
  const std::vector<RaySegment> segs = t.Segments(o, d, 1.5);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_EQ(segs[0].Element, 0);
  EXPECT_NEAR(segs[0].S0, 1.0, 1e-14);
  EXPECT_EQ(segs[0].S1, 1.5);
  EXPECT_NEAR(segs[0].Uvw1.z, 0.5, 1e-14); // located by inversion at the depth limit
  CheckAgainstChords(t, o, d, 1.5, "depth limit");
}

TEST(RayTrace, OtherElementsHitsMoveNoSegmentEnd)
{
  // Fuzzer regression (regress-culling-group-start): an exterior face of element 0,
  // crossed by round-off 3e-16 before the ray left element 1 at an edge, began that
  // group of hits, and element 1's segment ended there -- but at its own exit once
  // culling left the face out, so culling changed the image's last bit. A ray through
  // element 1 only (x + y + z = 1.35 > 1 throughout), with such a hit put in by hand:
  // inside the exit's group, in a group of its own and in the middle of the segment.
  const TwoTets t;
  ASSERT_TRUE(t.Report.Ok);
  Ray ray;
  ray.Origin = Vec3(2.45, -1.55, 0.45) - t.M.Origin;
  ray.Direction = Vec3(-1, 1, 0);
  std::vector<RayHit> hits;
  CollectHits(t.Scene, ray, 1e300, false, hits);
  ASSERT_EQ(hits.size(), 2u);
  const double tol = 1e-10 * t.Scene.Size / Norm(ray.Direction);
  std::vector<RaySegment> ref;
  BuildSegments(t.M, ray, hits, tol, ref);
  ASSERT_EQ(ref.size(), 1u);
  ASSERT_EQ(ref[0].Element, 1);
  int32_t outer0 = -1; // a face of element 0 on the mesh boundary
  for (int32_t f = 0; f < static_cast<int32_t>(t.M.FaceOwner.size()); ++f)
  {
    if (t.M.FaceOwner[f].Element == 0 && t.M.FaceOther[f].Element < 0)
    {
      outer0 = f;
    }
  }
  ASSERT_GE(outer0, 0);
  for (double s : { hits[1].S - 0.5 * tol, hits[1].S - 3 * tol, 0.5 * (hits[0].S + hits[1].S) })
  {
    std::vector<RayHit> extra = hits;
    extra.insert(extra.begin() + 1, RayHit{ s, outer0, 0.25f, 0.25f, 1.0, false }); // leaves 0
    std::vector<RaySegment> segs;
    BuildSegments(t.M, ray, extra, tol, segs);
    ASSERT_EQ(segs.size(), 1u) << "extra hit at " << s;
    EXPECT_EQ(segs[0].Element, 1);
    EXPECT_EQ(segs[0].S0, ref[0].S0);
    EXPECT_EQ(segs[0].S1, ref[0].S1) << "extra hit at " << s;
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_EQ(segs[0].Uvw0[c], ref[0].Uvw0[c]);
      EXPECT_EQ(segs[0].Uvw1[c], ref[0].Uvw1[c]);
    }
  }
}

TEST(RayTrace, FarFromTheOriginAndTiny)
{
  // The same seeded features with the mesh at 1e6 and scaled to 1e-6 (local frame).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (const auto& placement :
    { std::make_pair(1.0, Vec3(1e6, -1e6, 1e6)), std::make_pair(1e-6, Vec3()) })
  {
    const TwoTets t(placement.first, placement.second);
    ASSERT_TRUE(t.Report.Ok);
    for (int k = 0; k < 300; ++k)
    {
      const Vec3 target = t.World[static_cast<size_t>(k) % 5];
      const Vec3 o = target + placement.first * 3.0 * Vec3(uni(rng), uni(rng), uni(rng));
      CheckAgainstChords(t, o, target - o, 4.0, "placed");
    }
  }
}
} // namespace

// The derivative-bound skip (FieldTables::Derivatives): on two curved
// tetrahedra (edge nodes moved by up to 4 % of the mesh) with a smooth field
// and a narrow opacity peak, seeded rays give the same RGBA with and without
// the bounds (to 1e-9: a skipped segment's fit could at most put round-off
// into the peak), and the bounds do skip segments the one-inversion pre-check
// would otherwise see (FieldEvaluations drop).
TEST(RayTrace, DerivativeBoundSkipChangesNothing)
{
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uni(-1, 1);
  const cqtest::TwoTetArrays arrays = cqtest::MakeTwoTets(
    [](const Vec3& p) { return p; }, [&] { return 0.04 * Vec3(uni(rng), uni(rng), uni(rng)); });
  Mesh mesh;
  ASSERT_TRUE(BuildMesh(arrays.Input(), MeshOptions(), mesh).Ok);
  std::vector<double> values;
  for (const Vec3& p : arrays.Nodes)
  {
    values.push_back(0.75 * Dot(p, p) + 0.1 * p.z); // smooth, quadratic in x
  }
  std::vector<double> coeffs;
  std::string why;
  ASSERT_TRUE(BuildBezierField(mesh, values.data(), false, coeffs, why)) << why;
  TraceScene scene;
  BuildTraceScene(mesh, scene);
  FieldTables plain, skipping;
  ElementFieldBounds(coeffs, plain.Bounds);
  ASSERT_TRUE(BuildFieldTables(mesh, coeffs, skipping));
  ASSERT_EQ(plain.Bounds, skipping.Bounds);
  for (const FieldDerivativeBounds& b : skipping.Derivatives)
  {
    ASSERT_TRUE(std::isfinite(b.Curvature)); // mildly curved: bounded
  }
  const TransferFunction tf = cqtest::SimpleTF({ -1.0, 0.39, 0.40, 0.41, 2.0 },
    { 0.0, 0.0, 0.9, 0.0, 0.0 }, 0.05, { 0.0, 1.0 }, { 1.0, 0.0 }, { 0.5, 0.5 }, { 0.0, 1.0 });
  ASSERT_TRUE(tf.IsFinalized());
  TraceInputs in;
  in.Scene = &scene;
  in.Field = coeffs.data();
  in.Transfer = &tf;
  TraceScratch scratch;
  TraceStats plainStats, skipStats;
  int lit = 0;
  for (int k = 0; k < 400; ++k)
  {
    Ray ray;
    const Vec3 target = 0.5 * Vec3(uni(rng) + 1, uni(rng) + 1, uni(rng) + 1) - mesh.Origin;
    ray.Origin = target + 3.0 * Normalized(Vec3(uni(rng), uni(rng), uni(rng)));
    ray.Direction = target - ray.Origin;
    in.Tables = &plain;
    const RayResult ra = TraceRay(in, ray, scratch, plainStats);
    in.Tables = &skipping;
    const RayResult rb = TraceRay(in, ray, scratch, skipStats);
    const double* a = ra.RGBA;
    const double* b = rb.RGBA;
    for (int c = 0; c < 4; ++c)
    {
      ASSERT_NEAR(a[c], b[c], 1e-9) << "ray " << k << " channel " << c;
    }
    lit += a[3] > 1e-3 ? 1 : 0;
  }
  std::printf("[ derivative skip ] %d of 400 rays lit; field evaluations %lld -> %lld\n", lit,
    static_cast<long long>(plainStats.FieldEvaluations),
    static_cast<long long>(skipStats.FieldEvaluations));
  EXPECT_GT(lit, 40) << "the peak should be seen";
  EXPECT_LT(skipStats.FieldEvaluations, plainStats.FieldEvaluations) << "nothing was skipped";
}
