// SPDX-License-Identifier: BSD-3-Clause
// Tests of cq::BVH: traversal and queries against brute force, early
// termination, structure invariants, determinism, memory, edge cases.
#include "cqBVH.h"
#include "cqBVHOracles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <vector>

namespace
{
using cq::Box3;
using cq::BVH;
using cq::BVHBox;
using cq::BVHRay;
using cq::Ray;
using cq::Vec3;

const double kInf = std::numeric_limits<double>::infinity();

// mt19937_64's output is fixed by the standard; std::uniform_real_distribution
// is not, so convert by hand to keep the test inputs portable.
struct Rng
{
  std::mt19937_64 Gen;
  explicit Rng(uint64_t seed)
    : Gen(seed)
  {
  }
  double U() { return static_cast<double>(this->Gen() >> 11) * 0x1p-53; }
  double U(double a, double b) { return a + (b - a) * this->U(); }
  int I(int n) { return static_cast<int>(this->Gen() % static_cast<uint64_t>(n)); }
};

Box3 MakeBox(const Vec3& lo, const Vec3& hi)
{
  Box3 b;
  b.Min = lo;
  b.Max = hi;
  return b;
}

enum class Kind
{
  Uniform,
  Clustered,
  Slivers,
  Flat,
  Mixed
};

// Boxes in (roughly) the unit cube, then mapped by x -> offset + scale * x.
std::vector<Box3> RandomBoxes(Rng& rng, Kind kind, int n, double scale = 1, double offset = 0)
{
  std::vector<Box3> boxes;
  boxes.reserve(n);
  Vec3 centers[5];
  for (auto& c : centers)
  {
    c = Vec3(rng.U(), rng.U(), rng.U());
  }
  for (int i = 0; i < n; ++i)
  {
    Kind k = kind == Kind::Mixed ? static_cast<Kind>(rng.I(4)) : kind;
    Vec3 lo, hi;
    if (k == Kind::Uniform)
    {
      for (int a = 0; a < 3; ++a)
      {
        lo[a] = rng.U();
        hi[a] = lo[a] + rng.U(0, 0.05);
      }
    }
    else if (k == Kind::Clustered)
    {
      const Vec3& c = centers[rng.I(5)];
      const bool duplicate = rng.I(4) == 0; // exact copies of a cluster box
      for (int a = 0; a < 3; ++a)
      {
        lo[a] = duplicate ? c[a] : c[a] + 0.01 * (rng.U() + rng.U() + rng.U() - 1.5);
        hi[a] = lo[a] + (duplicate ? 0.001 : rng.U(0, 0.002));
      }
    }
    else if (k == Kind::Slivers)
    {
      const int longAxis = rng.I(3);
      for (int a = 0; a < 3; ++a)
      {
        lo[a] = rng.U();
        hi[a] = lo[a] + (a == longAxis ? rng.U(0.2, 0.8) : rng.U(0, 1e-4));
      }
    }
    else
    {
      // Axis-aligned faces of a lattice: zero thickness, many coplanar.
      const int flatAxis = rng.I(3);
      for (int a = 0; a < 3; ++a)
      {
        lo[a] = rng.I(20) / 20.0;
        hi[a] = a == flatAxis ? lo[a] : lo[a] + 0.05;
      }
    }
    for (int a = 0; a < 3; ++a)
    {
      lo[a] = offset + scale * lo[a];
      hi[a] = offset + scale * hi[a];
    }
    boxes.push_back(MakeBox(lo, hi));
  }
  return boxes;
}

struct Segment
{
  Ray R;
  double SMin, SMax;
};

// Random rays with the hard cases mixed in: zero and negative-zero direction
// components, axis-parallel rays, origins inside boxes, rays along box faces.
Segment RandomSegment(Rng& rng, const std::vector<Box3>& boxes, double scale, double offset)
{
  Segment s;
  Vec3 o(rng.U(-0.5, 1.5), rng.U(-0.5, 1.5), rng.U(-0.5, 1.5));
  Vec3 d(rng.U(-1, 1), rng.U(-1, 1), rng.U(-1, 1));
  for (int a = 0; a < 3; ++a)
  {
    o[a] = offset + scale * o[a];
  }
  const int mode = rng.I(6);
  if (mode == 1 && !boxes.empty())
  {
    // Origin inside a box.
    const Box3& b = boxes[rng.I(static_cast<int>(boxes.size()))];
    for (int a = 0; a < 3; ++a)
    {
      o[a] = b.Min[a] + rng.U() * (b.Max[a] - b.Min[a]);
    }
  }
  else if (mode == 2 && !boxes.empty())
  {
    // Along a box face: origin on the face plane, zero direction across it.
    const Box3& b = boxes[rng.I(static_cast<int>(boxes.size()))];
    const int a = rng.I(3);
    o[a] = rng.I(2) ? b.Min[a] : b.Max[a];
    d[a] = rng.I(2) ? 0.0 : -0.0;
  }
  else if (mode == 3)
  {
    // Axis-parallel.
    const int a = rng.I(3);
    for (int c = 0; c < 3; ++c)
    {
      d[c] = c == a ? (rng.I(2) ? 1.0 : -1.0) : (rng.I(2) ? 0.0 : -0.0);
    }
  }
  else if (mode == 4)
  {
    d[rng.I(3)] = 0.0;
  }
  s.R.Origin = o;
  s.R.Direction = scale * d;
  s.SMin = rng.I(3) == 0 ? rng.U(0, 0.5) : 0.0;
  s.SMax = rng.I(2) == 0 ? kInf : s.SMin + rng.U(0, 2);
  return s;
}

struct Hit
{
  uint32_t Id;
  double Enter, Exit;
};

std::vector<Hit> Visit(const BVH& bvh, const Segment& s)
{
  std::vector<Hit> hits;
  bvh.Traverse(s.R, s.SMin, s.SMax,
    [&hits](uint32_t id, double e, double x) {
      hits.push_back({ id, e, x });
    });
  return hits;
}

std::vector<uint32_t> Ids(const std::vector<Hit>& hits)
{
  std::vector<uint32_t> ids;
  for (const Hit& h : hits)
  {
    ids.push_back(h.Id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

// The same conservative test, primitive by primitive on the stored boxes.
std::vector<uint32_t> BruteStored(const BVH& bvh, const Segment& s)
{
  std::vector<uint32_t> ids;
  const BVHRay r(s.R);
  if (!r.Valid() || !(s.SMin <= s.SMax))
  {
    return ids;
  }
  for (size_t k = 0; k < bvh.NumPrimitives(); ++k)
  {
    double tn, tf;
    if (r.Hit(bvh.PrimitiveBoxes()[k], s.SMin, s.SMax, tn, tf))
    {
      ids.push_back(bvh.PrimitiveOrder()[k]);
    }
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

// Independent reference: unpadded slab test in long double on the original
// double boxes. Anything it reports must be visited.
bool StrictHit(const Box3& b, const Segment& s)
{
  long double tn = s.SMin, tf = s.SMax;
  for (int a = 0; a < 3; ++a)
  {
    const long double o = s.R.Origin[a], d = s.R.Direction[a];
    const long double lo = b.Min[a], hi = b.Max[a];
    if (d == 0)
    {
      if (o < lo || o > hi)
      {
        return false;
      }
      continue;
    }
    long double t0 = (lo - o) / d, t1 = (hi - o) / d;
    if (t0 > t1)
    {
      std::swap(t0, t1);
    }
    tn = std::max(tn, t0);
    tf = std::min(tf, t1);
  }
  return tn <= tf;
}

bool Contains(const BVHBox& outer, const BVHBox& inner)
{
  for (int a = 0; a < 3; ++a)
  {
    if (inner.Min[a] < outer.Min[a] || inner.Max[a] > outer.Max[a])
    {
      return false;
    }
  }
  return true;
}

bool ContainsDouble(const BVHBox& outer, const Box3& inner)
{
  for (int a = 0; a < 3; ++a)
  {
    if (inner.Min[a] < outer.Min[a] || inner.Max[a] > outer.Max[a])
    {
      return false;
    }
  }
  return true;
}

// Structure invariants; returns the number of violations (0 expected).
int CheckStructure(const BVH& bvh, const std::vector<Box3>& boxes, int maxLeaf)
{
  int bad = 0;
  const auto& nodes = bvh.NodeArray();
  std::vector<int> seen(bvh.NumPrimitives(), 0);
  std::vector<std::pair<uint32_t, int>> stack;
  if (!nodes.empty())
  {
    stack.push_back({ 0u, 0 });
  }
  size_t reached = 0;
  while (!stack.empty())
  {
    const auto [idx, depth] = stack.back();
    stack.pop_back();
    ++reached;
    bad += depth > bvh.MaxDepth();
    const cq::BVHNode& n = nodes[idx];
    if (n.Count == 0)
    {
      bad += n.Index + 1 >= nodes.size();
      for (uint32_t c = n.Index; c < n.Index + 2 && c < nodes.size(); ++c)
      {
        bad += !Contains(n.Box, nodes[c].Box);
        stack.push_back({ c, depth + 1 });
      }
      continue;
    }
    bad += static_cast<int>(n.Count) > maxLeaf;
    bad += maxLeaf >= 3 && bvh.NumPrimitives() > 1 && n.Count < 2;
    for (uint32_t s = n.Index; s < n.Index + n.Count && s < seen.size(); ++s)
    {
      ++seen[s];
      bad += !Contains(n.Box, bvh.PrimitiveBoxes()[s]);
      bad += !ContainsDouble(bvh.PrimitiveBoxes()[s], boxes[bvh.PrimitiveOrder()[s]]);
    }
  }
  bad += reached != nodes.size();
  for (int c : seen)
  {
    bad += c != 1;
  }
  bad += bvh.MaxDepth() > BVH::kMaxDepth;
  return bad;
}

void CheckRays(const std::vector<Box3>& boxes, uint64_t seed, int numRays, double scale,
  double offset, int maxLeaf = 4)
{
  BVH bvh;
  bvh.Build(boxes, maxLeaf);
  ASSERT_EQ(CheckStructure(bvh, boxes, maxLeaf), 0);
  Rng rng(seed);
  size_t totalHits = 0;
  for (int i = 0; i < numRays; ++i)
  {
    const Segment s = RandomSegment(rng, boxes, scale, offset);
    const std::vector<Hit> hits = Visit(bvh, s);
    const std::vector<uint32_t> ids = Ids(hits);
    ASSERT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end()) << "visited twice";
    ASSERT_EQ(ids, BruteStored(bvh, s)) << "ray " << i;
    for (size_t k = 0; k < boxes.size(); ++k)
    {
      if (StrictHit(boxes[k], s))
      {
        ASSERT_TRUE(std::binary_search(ids.begin(), ids.end(), static_cast<uint32_t>(k)))
          << "ray " << i << " misses box " << k;
      }
    }
    for (const Hit& h : hits)
    {
      ASSERT_LE(s.SMin, h.Enter);
      ASSERT_LE(h.Enter, h.Exit);
      ASSERT_LE(h.Exit, s.SMax);
    }
    totalHits += hits.size();
  }
  EXPECT_GT(totalHits, 0u); // the rays must actually exercise the tree
}

} // namespace

TEST(BVH, RaysUniform)
{
  Rng rng(1);
  CheckRays(RandomBoxes(rng, Kind::Uniform, 3000), 101, 300, 1, 0);
}

TEST(BVH, RaysClustered)
{
  Rng rng(2);
  CheckRays(RandomBoxes(rng, Kind::Clustered, 3000), 102, 300, 1, 0);
}

TEST(BVH, RaysSlivers)
{
  Rng rng(3);
  CheckRays(RandomBoxes(rng, Kind::Slivers, 3000), 103, 300, 1, 0);
}

TEST(BVH, RaysFlat)
{
  Rng rng(4);
  CheckRays(RandomBoxes(rng, Kind::Flat, 3000), 104, 300, 1, 0);
}

TEST(BVH, RaysMixedLeafSizes)
{
  for (int leaf : { 1, 2, 3, 8 })
  {
    Rng rng(5 + leaf);
    CheckRays(RandomBoxes(rng, Kind::Mixed, 2000), 105 + leaf, 150, 1, 0, leaf);
  }
}

TEST(BVH, RaysHugeAndTinyCoordinates)
{
  Rng rng(6);
  CheckRays(RandomBoxes(rng, Kind::Mixed, 2000, 1e3, 1e9), 106, 200, 1e3, 1e9);
  CheckRays(RandomBoxes(rng, Kind::Mixed, 2000, 1e-6, 0), 107, 200, 1e-6, 0);
  CheckRays(RandomBoxes(rng, Kind::Mixed, 2000, 1e-6, 1), 108, 200, 1e-6, 1);
  CheckRays(RandomBoxes(rng, Kind::Mixed, 2000, 1e9, -5e8), 109, 200, 1e9, -5e8);
}

// Rays that touch boxes only at a corner/edge, with integer data so that the
// contact is exact in real numbers while 1/d is not exact in floating point.
// Culling masks (MarkNodes + Traverse's masks): the masked traversal visits
// exactly the unmasked traversal's primitives whose flag is set, for sparse,
// dense, empty and full masks, and a node is marked exactly when its subtree
// holds a flagged primitive.
TEST(BVH, MaskedTraversalKeepsExactlyTheFlagged)
{
  Rng rng(41);
  const std::vector<Box3> boxes = RandomBoxes(rng, Kind::Uniform, 2000);
  BVH bvh;
  bvh.Build(boxes, 4);
  for (double density : { 0.0, 0.02, 0.3, 1.0 })
  {
    std::vector<uint8_t> flag(boxes.size());
    for (uint8_t& f : flag)
    {
      f = rng.U(0, 1) < density ? 1 : 0;
    }
    std::vector<uint8_t> nodeMask;
    bvh.MarkNodes(flag.data(), nodeMask);
    ASSERT_EQ(nodeMask.size(), bvh.NumNodes());
    // Marks against a recursive count of flagged primitives per subtree.
    const std::vector<cq::BVHNode>& nodes = bvh.NodeArray();
    std::function<int(uint32_t)> count = [&](uint32_t k) -> int
    {
      const cq::BVHNode& n = nodes[k];
      if (n.Count > 0)
      {
        int c = 0;
        for (uint32_t s = n.Index; s < n.Index + n.Count; ++s)
        {
          c += flag[bvh.PrimitiveOrder()[s]];
        }
        return c;
      }
      return count(n.Index) + count(n.Index + 1);
    };
    for (uint32_t k = 0; k < nodes.size(); ++k)
    {
      ASSERT_EQ(nodeMask[k] != 0, count(k) > 0) << "node " << k << " density " << density;
    }
    size_t kept = 0;
    for (int i = 0; i < 200; ++i)
    {
      const Segment s = RandomSegment(rng, boxes, 1, 0);
      std::vector<uint32_t> want;
      for (uint32_t id : Ids(Visit(bvh, s)))
      {
        if (flag[id])
        {
          want.push_back(id);
        }
      }
      std::vector<uint32_t> got;
      bvh.Traverse(
        s.R, s.SMin, s.SMax, [&got](uint32_t id, double, double) { got.push_back(id); },
        flag.data(), nodeMask.data());
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, want) << "ray " << i << " density " << density;
      kept += got.size();
    }
    if (density > 0)
    {
      EXPECT_GT(kept, 0u) << "density " << density << ": the masked rays visited nothing";
    }
  }
}

TEST(BVH, GrazingContactsAreVisited)
{
  Rng rng(7);
  std::vector<Box3> boxes;
  std::vector<Segment> segs;
  for (int i = 0; i < 2000; ++i)
  {
    Segment s;
    Vec3 o, d, p;
    const double t = 1 + rng.I(50);
    for (int a = 0; a < 3; ++a)
    {
      o[a] = rng.I(201) - 100;
      d[a] = (2 * rng.I(49) + 3) * (rng.I(2) ? 1 : -1); // odd: 1 / d inexact
      p[a] = o[a] + t * d[a];                           // exact
    }
    // Entry through the x slab at s = t, exit through the y slab at s = t:
    // the segment meets the box only at the edge through p.
    Vec3 lo, hi;
    lo.x = d.x > 0 ? p.x : p.x - 5;
    hi.x = d.x > 0 ? p.x + 5 : p.x;
    lo.y = d.y > 0 ? p.y - 5 : p.y;
    hi.y = d.y > 0 ? p.y : p.y + 5;
    lo.z = p.z - 5;
    hi.z = p.z + 5;
    boxes.push_back(MakeBox(lo, hi));
    s.R.Origin = o;
    s.R.Direction = d;
    s.SMin = 0;
    s.SMax = rng.I(2) ? kInf : t; // also touching the segment's end
    segs.push_back(s);
  }
  BVH bvh;
  bvh.Build(boxes);
  int unpaddedMisses = 0;
  for (size_t i = 0; i < segs.size(); ++i)
  {
    const std::vector<uint32_t> ids = Ids(Visit(bvh, segs[i]));
    ASSERT_TRUE(std::binary_search(ids.begin(), ids.end(), static_cast<uint32_t>(i))) << i;
    // How many a plain (unpadded) slab test would have lost: shows the
    // padding is doing work here.
    double tn = 0, tf = segs[i].SMax;
    for (int a = 0; a < 3; ++a)
    {
      const double inv = 1 / segs[i].R.Direction[a];
      double t0 = (boxes[i].Min[a] - segs[i].R.Origin[a]) * inv;
      double t1 = (boxes[i].Max[a] - segs[i].R.Origin[a]) * inv;
      tn = std::max(tn, std::min(t0, t1));
      tf = std::min(tf, std::max(t0, t1));
    }
    unpaddedMisses += tn > tf;
  }
  std::printf("[ info ] grazing contacts an unpadded slab test loses: %d of %zu\n", unpaddedMisses,
    segs.size());
  EXPECT_GT(unpaddedMisses, 0);
}

// Pinned: 49 * fl(1/49) < 1, so the plain slab test puts the y exit at
// 0.99999999999999989 < x entry 1 and loses this edge contact at (-1, 44, 0).
TEST(BVH, PinnedGrazingRegression)
{
  const std::vector<Box3> boxes = { MakeBox({ -1, 39, -5 }, { 4, 44, 5 }) };
  Ray r;
  r.Origin = Vec3(-4, -5, 0);
  r.Direction = Vec3(3, 49, 0);
  BVH bvh;
  bvh.Build(boxes);
  int n = 0;
  double enter = -1, exit = -1;
  bvh.Traverse(r, 0, kInf,
    [&](uint32_t, double e, double x)
    {
      ++n;
      enter = e;
      exit = x;
    });
  EXPECT_EQ(n, 1);
  EXPECT_NEAR(enter, 1, 1e-13);
  EXPECT_NEAR(exit, 1, 1e-13);
}

TEST(BVH, EarlyTerminationShrinkingSMax)
{
  Rng rng(8);
  size_t visitedShrunk = 0, visitedAll = 0;
  for (Kind kind : { Kind::Uniform, Kind::Clustered, Kind::Slivers, Kind::Flat })
  {
    const std::vector<Box3> boxes = RandomBoxes(rng, kind, 3000);
    BVH bvh;
    bvh.Build(boxes);
    for (int i = 0; i < 300; ++i)
    {
      Segment s = RandomSegment(rng, boxes, 1, 0);
      std::vector<uint32_t> ids;
      double finalMax = s.SMax;
      const int policy = i % 3;
      bvh.Traverse(s.R, s.SMin, s.SMax,
        [&](uint32_t id, double e, double x) -> double
        {
          ids.push_back(id);
          EXPECT_LE(e, finalMax);
          // Closest-hit style (entry), a random point inside, or NaN (ignored).
          const double r = policy == 0 ? e : (policy == 1 ? e + rng.U() * (x - e) : NAN);
          finalMax = std::min(finalMax, std::isnan(r) ? finalMax : r);
          return r;
        });
      std::sort(ids.begin(), ids.end());
      Segment f = s;
      f.SMax = finalMax;
      for (uint32_t id : BruteStored(bvh, f))
      {
        ASSERT_TRUE(std::binary_search(ids.begin(), ids.end(), id))
          << "early termination skipped " << id;
      }
      visitedShrunk += ids.size();
      visitedAll += BruteStored(bvh, s).size();
    }
  }
  std::printf("[ info ] shrinking sMax: %zu visits instead of %zu\n", visitedShrunk, visitedAll);
  EXPECT_LT(visitedShrunk, visitedAll);
}

// Closest-hit style with ties: every box entered at the final sMax itself
// must still be visited (pruning is strictly "entry > sMax").
TEST(BVH, TiesAtFinalSMaxAreVisited)
{
  Rng rng(15);
  std::vector<Box3> boxes;
  for (int i = 0; i < 200; ++i)
  {
    const double y = rng.U(-1, 0), z = rng.U(-1, 0);
    boxes.push_back(MakeBox({ 1, y, z }, { 1 + rng.U(0, 3), y + 2, z + 2 }));
  }
  for (int i = 0; i < 200; ++i) // farther ones, to be pruned
  {
    const double x = rng.U(1.5, 5);
    boxes.push_back(MakeBox({ x, -1, -1 }, { x + 0.1, 1, 1 }));
  }
  BVH bvh;
  bvh.Build(boxes);
  Ray r;
  r.Origin = Vec3(0, 0.25, 0.125);
  r.Direction = Vec3(1, 0, 0);
  std::vector<uint32_t> ids;
  double finalMax = kInf;
  bvh.Traverse(r, 0, kInf,
    [&](uint32_t id, double e, double) -> double
    {
      ids.push_back(id);
      finalMax = std::min(finalMax, e);
      return e;
    });
  std::sort(ids.begin(), ids.end());
  ASSERT_GE(ids.size(), 200u);
  for (uint32_t i = 0; i < 200; ++i)
  {
    ASSERT_TRUE(std::binary_search(ids.begin(), ids.end(), i)) << i;
  }
  EXPECT_LT(ids.size(), 300u); // and most far boxes were pruned
  EXPECT_NEAR(finalMax, 1, 1e-13);
}

TEST(BVH, StopProtocols)
{
  Rng rng(9);
  std::vector<Box3> boxes = RandomBoxes(rng, Kind::Uniform, 2000);
  for (int i = 0; i < 100; ++i) // boxes on the ray's line, in random order
  {
    const double x = rng.U(0, 10);
    boxes.push_back(MakeBox({ x, rng.U(0.4, 0.5), 0.5 }, { x + rng.U(0, 0.2), 0.5, 0.6 }));
  }
  BVH bvh;
  bvh.Build(boxes);
  Ray r;
  r.Origin = Vec3(-1, 0.5, 0.5);
  r.Direction = Vec3(1, 0, 0);
  int all = 0;
  bvh.Traverse(r, 0, kInf, [&](uint32_t, double, double) { ++all; });
  ASSERT_GT(all, 5);
  int n = 0;
  bvh.Traverse(r, 0, kInf, [&](uint32_t, double, double) { return ++n < 3; });
  EXPECT_EQ(n, 3);
  n = 0;
  bvh.Traverse(r, 0, kInf, [&](uint32_t, double, double) { return ++n, -kInf; });
  EXPECT_EQ(n, 1);
  // Nearer child first: entries come roughly in order, far better than random.
  std::vector<double> enters;
  bvh.Traverse(r, 0, kInf, [&](uint32_t, double e, double) { enters.push_back(e); });
  size_t inversions = 0;
  for (size_t i = 1; i < enters.size(); ++i)
  {
    inversions += enters[i] < enters[i - 1];
  }
  EXPECT_LT(inversions, enters.size() / 2);
}

TEST(BVH, QueryBoxMatchesBruteForce)
{
  Rng rng(10);
  for (Kind kind : { Kind::Uniform, Kind::Clustered, Kind::Slivers, Kind::Flat })
  {
    const std::vector<Box3> boxes = RandomBoxes(rng, kind, 3000);
    BVH bvh;
    bvh.Build(boxes);
    size_t total = 0;
    for (int i = 0; i < 200; ++i)
    {
      Box3 q;
      const double size = i % 4 == 0 ? 0.0 : rng.U(0, 0.3); // points and flat queries too
      for (int a = 0; a < 3; ++a)
      {
        q.Min[a] = rng.U(-0.2, 1.1);
        q.Max[a] = q.Min[a] + (a == i % 3 ? 0.0 : size);
      }
      if (i % 5 == 0)
      {
        q = boxes[rng.I(3000)]; // touching its own faces exactly
        q.Min.x = q.Max.x;
      }
      std::vector<uint32_t> ids, brute;
      cq::QueryBox(bvh, q, [&ids](uint32_t id) { ids.push_back(id); });
      std::sort(ids.begin(), ids.end());
      for (size_t k = 0; k < bvh.NumPrimitives(); ++k)
      {
        if (cq::BoxesOverlap(bvh.PrimitiveBoxes()[k], q))
        {
          brute.push_back(bvh.PrimitiveOrder()[k]);
        }
      }
      std::sort(brute.begin(), brute.end());
      ASSERT_EQ(ids, brute);
      for (size_t k = 0; k < boxes.size(); ++k)
      {
        bool exact = true;
        for (int a = 0; a < 3; ++a)
        {
          exact = exact && !(q.Max[a] < boxes[k].Min[a] || q.Min[a] > boxes[k].Max[a]);
        }
        if (exact)
        {
          ASSERT_TRUE(std::binary_search(ids.begin(), ids.end(), static_cast<uint32_t>(k)));
        }
      }
      total += ids.size();
    }
    EXPECT_GT(total, 0u);
  }
  BVH bvh;
  bvh.Build({ MakeBox({ 0, 0, 0 }, { 1, 1, 1 }) });
  int n = 0;
  cq::QueryBox(bvh, Box3(), [&n](uint32_t) { ++n; }); // default Box3 is empty
  EXPECT_EQ(n, 0);
  cq::QueryBox(bvh, MakeBox({ 1, 1, 1 }, { 2, 2, 2 }), [&n](uint32_t) { return ++n, false; });
  EXPECT_EQ(n, 1); // corner contact counts
}

TEST(BVH, OutwardRounding)
{
  EXPECT_EQ(cq::RoundDownToFloat(0.1), 0.099999994f);
  EXPECT_EQ(cq::RoundUpToFloat(0.1), 0.1f);
  EXPECT_EQ(cq::RoundDownToFloat(-0.1), -0.1f);
  EXPECT_EQ(cq::RoundUpToFloat(-0.1), -0.099999994f);
  EXPECT_EQ(cq::RoundDownToFloat(0.5), 0.5f); // exact values stay
  EXPECT_EQ(cq::RoundUpToFloat(0.5), 0.5f);
  EXPECT_EQ(cq::RoundDownToFloat(1e39), FLT_MAX);
  EXPECT_EQ(cq::RoundUpToFloat(1e39), std::numeric_limits<float>::infinity());
  EXPECT_EQ(cq::RoundDownToFloat(-1e39), -std::numeric_limits<float>::infinity());
  EXPECT_EQ(cq::RoundUpToFloat(-1e39), -FLT_MAX);
  EXPECT_EQ(cq::RoundUpToFloat(1e-50), std::numeric_limits<float>::denorm_min());
  EXPECT_EQ(cq::RoundDownToFloat(1e-50), 0.0f);
  Rng rng(12);
  for (int i = 0; i < 100000; ++i)
  {
    const double d = std::ldexp(rng.U(-1, 1), rng.I(200) - 100);
    ASSERT_LE(static_cast<double>(cq::RoundDownToFloat(d)), d);
    ASSERT_GE(static_cast<double>(cq::RoundUpToFloat(d)), d);
    ASSERT_LE(cq::RoundUpToFloat(d), std::nextafter(cq::RoundDownToFloat(d), 1e30f));
  }
}

TEST(BVH, EmptyAndSingle)
{
  BVH bvh;
  bvh.Build({});
  EXPECT_EQ(bvh.NumNodes(), 0u);
  EXPECT_EQ(bvh.MemoryBytes(), sizeof(BVH));
  Ray r;
  r.Direction = Vec3(1, 0, 0);
  int n = 0;
  bvh.Traverse(r, -kInf, kInf, [&n](uint32_t, double, double) { ++n; });
  cq::QueryBox(
    bvh, MakeBox({ -1e300, -1e300, -1e300 }, { 1e300, 1e300, 1e300 }), [&n](uint32_t) { ++n; });
  EXPECT_EQ(n, 0);

  // Empty and NaN boxes are left out.
  bvh.Build({ Box3(), MakeBox({ 0, NAN, 0 }, { 1, 1, 1 }) });
  EXPECT_EQ(bvh.NumNodes(), 0u);
  EXPECT_EQ(bvh.NumPrimitives(), 0u);

  bvh.Build({ Box3(), MakeBox({ 0, 0, 0 }, { 1, 1, 1 }), Box3() });
  ASSERT_EQ(bvh.NumNodes(), 1u);
  ASSERT_EQ(bvh.PrimitiveOrder(), std::vector<uint32_t>{ 1u });
  r.Origin = Vec3(-1, 0.5, 0.5);
  std::vector<Hit> hits;
  bvh.Traverse(r, 0, kInf, [&](uint32_t id, double e, double x) { hits.push_back({ id, e, x }); });
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].Id, 1u);
  EXPECT_NEAR(hits[0].Enter, 1, 1e-12);
  EXPECT_NEAR(hits[0].Exit, 2, 1e-12);
  hits.clear();
  bvh.Traverse(r, 0, 0.5, [&](uint32_t id, double e, double x) { hits.push_back({ id, e, x }); });
  EXPECT_TRUE(hits.empty()); // segment ends before the box
  r.Origin = Vec3(-1, 1.5, 0.5);
  bvh.Traverse(r, 0, kInf, [&](uint32_t id, double e, double x) { hits.push_back({ id, e, x }); });
  EXPECT_TRUE(hits.empty()); // passes above
}

TEST(BVH, DegenerateRays)
{
  BVH bvh;
  bvh.Build({ MakeBox({ 0, 0, 0 }, { 1, 1, 1 }), MakeBox({ 2, 0, 0 }, { 3, 1, 1 }) });
  auto count = [&bvh](const Ray& r, double s0, double s1)
  {
    int n = 0;
    bvh.Traverse(r, s0, s1, [&n](uint32_t, double, double) { ++n; });
    return n;
  };
  Ray r;
  r.Origin = Vec3(0.5, 0.5, 0.5);
  r.Direction = Vec3(0, 0, 0); // a point: visits the boxes containing it
  EXPECT_EQ(count(r, 0, kInf), 1);
  r.Origin = Vec3(1, 1, 1); // corner of box 0
  EXPECT_EQ(count(r, 0, kInf), 1);
  r.Origin = Vec3(NAN, 0.5, 0.5);
  r.Direction = Vec3(1, 0, 0);
  EXPECT_EQ(count(r, 0, kInf), 0);
  r.Origin = Vec3(-1, 0.5, 0.5);
  r.Direction = Vec3(kInf, 0, 0);
  EXPECT_EQ(count(r, 0, kInf), 0);
  r.Direction = Vec3(1, 0, 0);
  EXPECT_EQ(count(r, 0, kInf), 2);
  EXPECT_EQ(count(r, 2, 1), 0);      // sMin > sMax
  EXPECT_EQ(count(r, NAN, 1), 0);    // NaN segment
  EXPECT_EQ(count(r, 2, 2), 1);      // a single point on box 0's face x = 1
  EXPECT_EQ(count(r, -kInf, -1), 0); // behind the origin
  r.Direction = Vec3(-1, -0.0, 0.0);
  EXPECT_EQ(count(r, -kInf, kInf), 2); // whole line, backwards
  r.Origin = Vec3(-1, 1, 1);           // along the common edge line y = z = 1
  r.Direction = Vec3(1, 0, 0);
  EXPECT_EQ(count(r, 0, kInf), 2);
  r.Direction = Vec3(1e-310, 0, 0); // denormal: 1 / d overflows
  EXPECT_EQ(count(r, 0, kInf), 2);
}

TEST(BVH, IdenticalBoxes)
{
  const std::vector<Box3> boxes(20000, MakeBox({ 0.25, 0.25, 0.25 }, { 0.5, 0.5, 0.5 }));
  BVH bvh;
  bvh.Build(boxes);
  EXPECT_EQ(CheckStructure(bvh, boxes, 4), 0);
  EXPECT_LE(bvh.MaxDepth(), 16); // median halving
  Ray r;
  r.Origin = Vec3(0, 0, 0);
  r.Direction = Vec3(1, 1, 1);
  int n = 0;
  bvh.Traverse(r, 0, kInf, [&n](uint32_t, double, double) { ++n; });
  EXPECT_EQ(n, 20000);
  // Identical zero-volume points as well.
  const std::vector<Box3> points(1000, MakeBox({ 1, 2, 3 }, { 1, 2, 3 }));
  bvh.Build(points);
  EXPECT_EQ(CheckStructure(bvh, points, 4), 0);
  n = 0;
  r.Direction = Vec3(1, 2, 3);
  bvh.Traverse(r, 0, kInf, [&n](uint32_t, double, double) { ++n; });
  EXPECT_EQ(n, 1000);
}

// Boxes at 2^k: SAH keeps splitting off the largest few, a deep chain; the
// depth limit must switch to median splits and keep the stack bound.
TEST(BVH, PathologicalDepthIsBounded)
{
  std::vector<Box3> boxes;
  for (int k = -120; k <= 120; ++k)
  {
    const double x = std::ldexp(1.0, k);
    for (int rep = 0; rep < 3; ++rep)
    {
      boxes.push_back(MakeBox({ x, x, x }, { x * 1.001, x * 1.001, x * 1.001 }));
    }
  }
  BVH bvh;
  bvh.Build(boxes);
  std::printf("[ info ] pathological depth %d (limit %d)\n", bvh.MaxDepth(), BVH::kMaxDepth);
  EXPECT_EQ(CheckStructure(bvh, boxes, 4), 0);
  EXPECT_LE(bvh.MaxDepth(), BVH::kMaxDepth);
  Ray r;
  r.Origin = Vec3(0, 0, 0);
  r.Direction = Vec3(1, 1, 1);
  int n = 0;
  bvh.Traverse(r, 0, kInf, [&n](uint32_t, double, double) { ++n; });
  EXPECT_EQ(n, static_cast<int>(boxes.size()));
}

TEST(BVH, BeyondFloatRange)
{
  BVH bvh;
  const std::vector<Box3> boxes = { MakeBox({ 1e39, 0, 0 }, { 2e39, 1, 1 }),
    MakeBox({ -kInf, 0, 0 }, { kInf, 1, 1 }), MakeBox({ 0, 0, 0 }, { 1, 1, 1 }) };
  bvh.Build(boxes);
  EXPECT_EQ(CheckStructure(bvh, boxes, 4), 0);
  Ray r;
  r.Origin = Vec3(0, 0.5, 0.5);
  r.Direction = Vec3(1, 0, 0);
  std::vector<Hit> hits;
  bvh.Traverse(r, 0, kInf, [&](uint32_t id, double e, double x) { hits.push_back({ id, e, x }); });
  EXPECT_EQ(Ids(hits), (std::vector<uint32_t>{ 0, 1, 2 }));
  r.Direction = Vec3(-1, 0, 0);
  hits.clear();
  bvh.Traverse(r, 0, kInf, [&](uint32_t id, double e, double x) { hits.push_back({ id, e, x }); });
  EXPECT_EQ(Ids(hits), (std::vector<uint32_t>{ 1, 2 }));
}

TEST(BVH, Determinism)
{
  Rng rng(13);
  const std::vector<Box3> boxes = RandomBoxes(rng, Kind::Mixed, 50000);
  BVH a, b;
  a.Build(boxes);
  std::vector<Box3> copy = boxes;
  b.Build(copy);
  ASSERT_EQ(a.NumNodes(), b.NumNodes());
  EXPECT_EQ(
    std::memcmp(a.NodeArray().data(), b.NodeArray().data(), a.NumNodes() * sizeof(cq::BVHNode)), 0);
  EXPECT_EQ(a.PrimitiveOrder(), b.PrimitiveOrder());
  EXPECT_EQ(std::memcmp(a.PrimitiveBoxes().data(), b.PrimitiveBoxes().data(),
              a.NumPrimitives() * sizeof(BVHBox)),
    0);
  b.Build(boxes, 8); // rebuilding over an old tree leaves nothing behind
  b.Build(boxes);
  EXPECT_EQ(
    std::memcmp(a.NodeArray().data(), b.NodeArray().data(), a.NumNodes() * sizeof(cq::BVHNode)), 0);
}

// Float boxes (ToFloatBox of the double ones; NaN for the left-out ones) build
// the very tree the double boxes do, for every kind of box set and leaf size.
TEST(BVH, FloatBoxesBuildTheSameTree)
{
  Rng rng(17);
  for (Kind kind : { Kind::Uniform, Kind::Clustered, Kind::Slivers, Kind::Flat, Kind::Mixed })
  {
    std::vector<Box3> boxes = RandomBoxes(rng, kind, 20000);
    boxes[7].Min.x = std::nan("");
    std::swap(boxes[11].Min.y, boxes[11].Max.y);
    boxes[11].Min.y += 1; // empty
    std::vector<BVHBox> fboxes(boxes.size());
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i = 0; i < boxes.size(); ++i)
    {
      const Box3& b = boxes[i];
      const bool valid = b.Min.x <= b.Max.x && b.Min.y <= b.Max.y && b.Min.z <= b.Max.z;
      fboxes[i] = valid ? cq::ToFloatBox(b) : BVHBox{ { nan, nan, nan }, { nan, nan, nan } };
    }
    for (int leaf : { 1, 4, 8 })
    {
      BVH a, b;
      a.Build(boxes, leaf);
      b.BuildFromFloatBoxes(fboxes, leaf);
      ASSERT_EQ(a.NumNodes(), b.NumNodes());
      EXPECT_EQ(
        std::memcmp(a.NodeArray().data(), b.NodeArray().data(), a.NumNodes() * sizeof(cq::BVHNode)),
        0);
      EXPECT_EQ(a.PrimitiveOrder(), b.PrimitiveOrder());
      EXPECT_EQ(a.NumPrimitives(), boxes.size() - 2);
      EXPECT_EQ(std::memcmp(a.PrimitiveBoxes().data(), b.PrimitiveBoxes().data(),
                  a.NumPrimitives() * sizeof(BVHBox)),
        0);
      EXPECT_EQ(a.MemoryBytes(), b.MemoryBytes());
    }
  }
}

// Build with a BuildContext: the same tree as without one; progress reported
// in [lo, hi], non-decreasing; cancelled at the k-th check: an empty tree.
TEST(BVH, BuildContextProgressAndCancel)
{
  Rng rng(15);
  const std::vector<Box3> boxes = RandomBoxes(rng, Kind::Mixed, 200000);
  BVH plain, watched;
  plain.Build(boxes);
  std::vector<double> reports;
  cq::BuildContext ctx;
  ctx.Report = [&](double done)
  {
    reports.push_back(done);
    return true;
  };
  watched.Build(boxes, 4, &ctx, 0.25, 0.75);
  ASSERT_EQ(plain.NumNodes(), watched.NumNodes());
  EXPECT_EQ(std::memcmp(plain.NodeArray().data(), watched.NodeArray().data(),
              plain.NumNodes() * sizeof(cq::BVHNode)),
    0);
  EXPECT_EQ(plain.PrimitiveOrder(), watched.PrimitiveOrder());
  // Nodes of >= 16384 primitives check: at least the root and its children.
  ASSERT_GE(reports.size(), 3u);
  EXPECT_TRUE(std::is_sorted(reports.begin(), reports.end()));
  EXPECT_EQ(reports.front(), 0.25);
  EXPECT_LE(reports.back(), 0.75);
  std::printf(
    "[ info ] 200000 boxes: %zu progress checks, last at %.3f\n", reports.size(), reports.back());

  for (size_t k : { size_t(1), size_t(3), reports.size() })
  {
    size_t calls = 0;
    cq::BuildContext stop;
    stop.Report = [&](double) { return ++calls < k; };
    BVH cancelled;
    cancelled.Build(boxes, 4, &stop);
    EXPECT_TRUE(stop.Cancelled) << k;
    EXPECT_EQ(calls, k);
    EXPECT_EQ(cancelled.NumNodes(), 0u) << k;
    EXPECT_EQ(cancelled.NumPrimitives(), 0u) << k;
    // A cancelled tree is empty, not broken: traversal finds nothing.
    size_t visits = 0;
    cancelled.Traverse(Ray{ Vec3(0.5, 0.5, -1), Vec3(0, 0, 1) }, 0, kInf,
      [&visits](uint32_t, double, double) { ++visits; });
    EXPECT_EQ(visits, 0u);
  }
}

// Pinned tree for six literal boxes on a line (change detector for the build).
TEST(BVH, PinnedSmallTree)
{
  std::vector<Box3> boxes;
  for (double x : { 5.0, 0.0, 4.0, 1.0, 10.0, 11.0 })
  {
    boxes.push_back(MakeBox({ x, 0, 0 }, { x + 0.5, 1, 1 }));
  }
  BVH bvh;
  bvh.Build(boxes, 4);
  // SAH: {0, 1, 4, 5} | {10, 11} (cost 56 against 72 for {0, 1} | rest), and
  // {0, 1, 4, 5} is split once more since 2 * 8 + 12 < 4 * 12.
  const auto& nodes = bvh.NodeArray();
  ASSERT_EQ(nodes.size(), 5u);
  EXPECT_EQ(nodes[0].Count, 0u);
  EXPECT_EQ(nodes[0].Index, 1u);
  EXPECT_EQ(nodes[0].Box.Min[0], 0.0f);
  EXPECT_EQ(nodes[0].Box.Max[0], 11.5f);
  EXPECT_EQ(nodes[1].Count, 0u);
  EXPECT_EQ(nodes[1].Index, 3u);
  EXPECT_EQ(nodes[1].Box.Max[0], 5.5f);
  EXPECT_EQ(nodes[2].Count, 2u);
  EXPECT_EQ(nodes[2].Index, 4u);
  EXPECT_EQ(nodes[2].Box.Min[0], 10.0f);
  EXPECT_EQ(nodes[3].Count, 2u);
  EXPECT_EQ(nodes[3].Index, 0u);
  EXPECT_EQ(nodes[3].Box.Max[0], 1.5f);
  EXPECT_EQ(nodes[4].Count, 2u);
  EXPECT_EQ(nodes[4].Index, 2u);
  EXPECT_EQ(nodes[4].Box.Min[0], 4.0f);
  std::vector<uint32_t> order = bvh.PrimitiveOrder();
  std::sort(order.begin(), order.begin() + 2);
  std::sort(order.begin() + 2, order.begin() + 4);
  std::sort(order.begin() + 4, order.end());
  EXPECT_EQ(order, (std::vector<uint32_t>{ 1, 3, 0, 2, 4, 5 }));
}

TEST(BVH, MemoryAndBuildTime)
{
  // Face-sized boxes: ~1e6 faces of a mesh of ~5e5 elements in the unit cube.
  Rng rng(14);
  const int n = 1000000;
  std::vector<Box3> boxes;
  boxes.reserve(n);
  for (int i = 0; i < n; ++i)
  {
    Vec3 lo(rng.U(), rng.U(), rng.U());
    const double h = rng.U(0.002, 0.02);
    boxes.push_back(MakeBox(lo, lo + Vec3(h * rng.U(), h * rng.U(), h * rng.U())));
  }
  BVH bvh;
  const auto t0 = std::chrono::steady_clock::now();
  bvh.Build(boxes);
  const double seconds =
    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double perPrim = static_cast<double>(bvh.MemoryBytes()) / n;
  std::printf("[ info ] 1e6 boxes: build %.3f s, %zu nodes, depth %d, %.2f B/primitive\n", seconds,
    bvh.NumNodes(), bvh.MaxDepth(), perPrim);
  EXPECT_LE(bvh.MemoryBytes(), sizeof(BVH) + BVH::kMaxBytesPerPrimitive * n);
  EXPECT_LT(seconds, 10.0 * CQ_TIME_GUARD_SCALE); // a guard against quadratic behaviour

  // Throughput, for information; a hit count keeps the loop honest.
  const auto t1 = std::chrono::steady_clock::now();
  size_t visits = 0;
  const int rays = 20000;
  for (int i = 0; i < rays; ++i)
  {
    Ray r;
    r.Origin = Vec3(rng.U(), rng.U(), -1);
    r.Direction = Vec3(rng.U(-0.1, 0.1), rng.U(-0.1, 0.1), 1);
    bvh.Traverse(r, 0, kInf, [&visits](uint32_t, double, double) { ++visits; });
  }
  const double rs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  std::printf("[ info ] %d rays through all: %.1f us/ray, %.1f primitives/ray\n", rays,
    1e6 * rs / rays, static_cast<double>(visits) / rays);
  EXPECT_GT(visits, static_cast<size_t>(rays));
}
