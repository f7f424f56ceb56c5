// SPDX-License-Identifier: BSD-3-Clause
// Flat bounding volume hierarchy over primitives known only by their
// axis-aligned boxes (unique faces or elements of a tetrahedral mesh). The
// caller does the exact primitive tests; the BVH only promises never to miss a
// primitive whose box is touched.
//
// Build: binned SAH over box centroids (16 bins, or one per primitive in
// smaller nodes; all three axes), O(n log n), single-threaded and free of
// library-unspecified ordering, so the same input gives the same arrays bit
// for bit (~3 s for 2.6M face boxes on one core). Degenerate sets (identical centroids, no
// usable bin split) and nodes deeper than kSahDepthLimit fall back to an
// object-median split, which halves the count: depth <= kSahDepthLimit + 32.
//
// Storage (all flat arrays, float boxes rounded OUTWARD with nextafter, so a
// stored box always contains the double box it came from):
//   BVHNode   32 B per node (box 24 B, Index 4 B, Count 4 B)
//   BVHBox    24 B per primitive (its rounded box, in tree order)
//   uint32_t   4 B per primitive (tree slot -> primitive id)
// With maxLeafSize >= 3 every leaf holds >= 2 primitives (splits never cut off
// a single primitive), so nodes <= n - 1 and the whole structure is at most
// 60 B per primitive (kMaxBytesPerPrimitive), plus sizeof(BVH); ~55 B measured
// for random face-like boxes. A mesh with ~2 unique faces per element thus
// needs <= 120 B per element. (maxLeafSize 1 or 2: up to 92 B per primitive.)
//
// Primitives with an empty or NaN box (Min > Max on some axis) are left out:
// they are never visited and do not appear in PrimitiveOrder().
//
// Box test (BVHRay::Hit): slab method in double on the float boxes, with the
// precomputed inverse direction. A zero direction component gets an infinite
// inverse (of its sign): with the origin outside that slab one product is
// +inf (a miss), inside both are -inf / +inf (no constraint), and on its
// boundary 0 * inf = NaN, which, like any NaN (denormal directions), only
// ever drops a constraint (the closed slab holds the origin): no branch per
// axis. The entry/exit parameters are padded by the relative amount
// kSlabRelPad (64 ulp; the three roundings of (lo - o) * (1 / d) cost <= 3
// ulp), so a box that the real-number ray segment touches is always reported,
// down to the closed face/edge/corner (barring underflow of s to denormals).
// Tolerances the caller's exact primitive test needs in space (not in s)
// belong in the boxes the caller passes to Build().
#ifndef cqBVH_h
#define cqBVH_h

#include "cqTypes.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

namespace cq
{

/// Float box; Min/Max may be -inf/+inf for coordinates beyond float range.
struct BVHBox
{
  float Min[3];
  float Max[3];
};

/// Count == 0: inner node, children at Index and Index + 1.
/// Count  > 0: leaf, primitives at tree slots [Index, Index + Count).
struct BVHNode
{
  BVHBox Box;
  uint32_t Index;
  uint32_t Count;
};
static_assert(sizeof(BVHBox) == 24, "BVHBox must stay 24 bytes");
static_assert(sizeof(BVHNode) == 32, "BVHNode must stay 32 bytes");

/// Largest float <= d (FLT_MAX above float range, -inf below it).
inline float RoundDownToFloat(double d)
{
  if (d >= static_cast<double>(FLT_MAX))
  {
    return FLT_MAX;
  }
  if (d < -static_cast<double>(FLT_MAX))
  {
    return -std::numeric_limits<float>::infinity();
  }
  float f = static_cast<float>(d);
  if (static_cast<double>(f) > d)
  {
    f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  }
  return f;
}

/// Smallest float >= d (-FLT_MAX below float range, +inf above it).
inline float RoundUpToFloat(double d)
{
  if (d <= -static_cast<double>(FLT_MAX))
  {
    return -FLT_MAX;
  }
  if (d > static_cast<double>(FLT_MAX))
  {
    return std::numeric_limits<float>::infinity();
  }
  float f = static_cast<float>(d);
  if (static_cast<double>(f) < d)
  {
    f = std::nextafter(f, std::numeric_limits<float>::infinity());
  }
  return f;
}

/// The float box containing b (b must be non-empty and NaN-free).
inline BVHBox ToFloatBox(const Box3& b)
{
  BVHBox f;
  for (int a = 0; a < 3; ++a)
  {
    f.Min[a] = RoundDownToFloat(b.Min[a]);
    f.Max[a] = RoundUpToFloat(b.Max[a]);
  }
  return f;
}

/// Does the closed box b meet the closed box q? (exact: floats widen exactly)
inline bool BoxesOverlap(const BVHBox& b, const Box3& q)
{
  for (int a = 0; a < 3; ++a)
  {
    if (q.Max[a] < b.Min[a] || q.Min[a] > b.Max[a])
    {
      return false;
    }
  }
  return true;
}

/// Does the plane Dot(normal, x) == offset meet the closed box b? Conservative:
/// the corner extremes of Dot(normal, x) are widened by 8 ulp of the magnitude
/// of their terms (their rounding error is <= 3 ulp of it); NaN counts as a hit.
inline bool BoxMeetsPlane(const BVHBox& b, const Vec3& normal, double offset)
{
  double lo = 0, hi = 0, mag = std::fabs(offset);
  for (int a = 0; a < 3; ++a)
  {
    const double n = normal[a];
    const double p = n * static_cast<double>(b.Min[a]);
    const double q = n * static_cast<double>(b.Max[a]);
    lo += p < q ? p : q;
    hi += p < q ? q : p;
    mag += std::fabs(p) > std::fabs(q) ? std::fabs(p) : std::fabs(q);
  }
  const double pad = 8 * DBL_EPSILON * mag;
  return !(lo - pad > offset || hi + pad < offset);
}

/// A ray prepared for repeated slab tests.
class BVHRay
{
public:
  /// Relative padding of the slab entry/exit parameters (see file comment).
  static constexpr double kSlabRelPad = 64 * DBL_EPSILON;

  explicit BVHRay(const Ray& ray)
  {
    this->IsValid = true;
    this->IsPoint = ray.Direction.x == 0 && ray.Direction.y == 0 && ray.Direction.z == 0;
    for (int a = 0; a < 3; ++a)
    {
      const double o = ray.Origin[a];
      const double d = ray.Direction[a];
      this->IsValid = this->IsValid && std::isfinite(o) && std::isfinite(d);
      this->O[a] = o;
      this->Inv[a] = d == 0 ? std::copysign(std::numeric_limits<double>::infinity(), d) : 1.0 / d;
      this->Neg[a] = std::signbit(this->Inv[a]);
    }
  }

  /// False for a ray with a non-finite origin or direction (visits nothing).
  bool Valid() const { return this->IsValid; }

  /// Conservative test of the segment [sMin, sMax] against b. On success sNear
  /// and sFar are the PADDED slab parameters of b, not clamped to [sMin, sMax]
  /// (sNear may be -inf and sFar +inf for parallel axes).
  CQ_ALWAYS_INLINE bool Hit(
    const BVHBox& b, double sMin, double sMax, double& sNear, double& sFar) const
  {
    double tn = -std::numeric_limits<double>::infinity();
    double tf = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a)
    {
      const double lo = b.Min[a];
      const double hi = b.Max[a];
      const double t0 = ((this->Neg[a] ? hi : lo) - this->O[a]) * this->Inv[a];
      const double t1 = ((this->Neg[a] ? lo : hi) - this->O[a]) * this->Inv[a];
      // Written so that a NaN t drops its constraint (widens, never narrows).
      tn = t0 > tn ? t0 : tn;
      tf = t1 < tf ? t1 : tf;
    }
    // Multiplicative padding keeps +-inf intact (no inf - inf).
    tn = tn > 0 ? tn * (1 - kSlabRelPad) : tn * (1 + kSlabRelPad);
    tf = tf > 0 ? tf * (1 + kSlabRelPad) : tf * (1 - kSlabRelPad);
    sNear = tn;
    sFar = tf;
    // A zero direction (a point query) has no finite axis to make tf finite:
    // there tn = +inf means the origin is below a slab. (Elsewhere tn = +inf
    // can be a true entry beyond double range, 1 / d overflowing.)
    return !(tn > tf || tn > sMax || tf < sMin ||
      (this->IsPoint && tn == std::numeric_limits<double>::infinity()));
  }

private:
  double O[3];
  double Inv[3];
  bool Neg[3];
  bool IsValid;
  bool IsPoint; // zero direction
};

class BVH
{
public:
  static constexpr int kBins = 16;
  /// Below this depth nodes are split by SAH; deeper ones by the median.
  static constexpr int kSahDepthLimit = 64;
  /// Hard bound on the depth (edges from the root) for < 2^32 primitives.
  static constexpr int kMaxDepth = kSahDepthLimit + 32;
  /// Traversal stack: at most one entry per level is pending.
  static constexpr int kStackSize = kMaxDepth + 1;
  /// Upper bound of MemoryBytes() / NumPrimitives() (minus sizeof(BVH)) for
  /// maxLeafSize >= 3: 32 B * (n - 1) nodes + 24 B box + 4 B index per primitive.
  static constexpr size_t kMaxBytesPerPrimitive = 60;

  /// Builds over primBoxes (primitive i has box primBoxes[i]). maxLeafSize is
  /// clamped to [1, 255]; a leaf holds at most maxLeafSize primitives and, if
  /// maxLeafSize >= 3, at least 2 (unless there is a single primitive).
  /// ctx (optional): checked (Check, fractions lo..hi of its build) before
  /// each node of >= kCheckPrimitives primitives; cancelled: the tree is left
  /// empty. The tree does not depend on ctx.
  void Build(const std::vector<Box3>& primBoxes, int maxLeafSize = 4, BuildContext* ctx = nullptr,
    double lo = 0, double hi = 1)
  {
    this->Clear();
    if (primBoxes.size() >= 0xFFFFFFFFu)
    {
      throw std::length_error("cq::BVH: too many primitives");
    }
    this->MaxLeaf = static_cast<uint32_t>(std::min(255, std::max(1, maxLeafSize)));
    this->MinLeaf = this->MaxLeaf >= 3 ? 2 : 1;

    std::vector<PrimRef> refs;
    refs.reserve(primBoxes.size());
    for (size_t i = 0; i < primBoxes.size(); ++i)
    {
      const Box3& b = primBoxes[i];
      bool valid = true;
      for (int a = 0; a < 3; ++a)
      {
        valid = valid && b.Min[a] <= b.Max[a]; // false for NaN too
      }
      if (valid)
      {
        refs.push_back({ ToFloatBox(b), static_cast<uint32_t>(i) });
      }
    }
    const size_t n = refs.size();
    const uint32_t n32 = static_cast<uint32_t>(n);
    if (n == 0)
    {
      return;
    }
    // Exact node bound (leaves hold >= MinLeaf primitives): no reallocation.
    const size_t maxLeaves = std::max<size_t>(1, n / this->MinLeaf);
    this->Nodes.reserve(2 * maxLeaves - 1);
    this->Nodes.push_back(BVHNode{});
    this->Monitor = { ctx, lo, hi, 0, n32 };
    this->BuildNode(refs, 0, 0, n32, 0, ComputeBounds(refs, 0, n32));
    this->Monitor = BuildMonitor();
    if (ctx && ctx->Cancelled)
    {
      this->Clear();
      return;
    }
    this->Nodes.shrink_to_fit();

    this->Boxes.resize(n);
    this->Order.resize(n);
    for (size_t i = 0; i < n; ++i)
    {
      this->Boxes[i] = refs[i].Box;
      this->Order[i] = refs[i].Id;
    }
  }

  void Clear()
  {
    this->Nodes = std::vector<BVHNode>();
    this->Boxes = std::vector<BVHBox>();
    this->Order = std::vector<uint32_t>();
    this->Depth = 0;
  }

  size_t NumNodes() const { return this->Nodes.size(); }
  /// Primitives in the tree (those with a non-empty box).
  size_t NumPrimitives() const { return this->Order.size(); }
  /// Depth of the deepest leaf (root = 0); <= kMaxDepth.
  int MaxDepth() const { return this->Depth; }
  const std::vector<BVHNode>& NodeArray() const { return this->Nodes; }
  /// Tree slot -> primitive id; leaves refer to ranges of slots.
  const std::vector<uint32_t>& PrimitiveOrder() const { return this->Order; }
  /// Tree slot -> stored (outward-rounded) primitive box.
  const std::vector<BVHBox>& PrimitiveBoxes() const { return this->Boxes; }

  size_t MemoryBytes() const
  {
    return sizeof(*this) + this->Nodes.capacity() * sizeof(BVHNode) +
      this->Boxes.capacity() * sizeof(BVHBox) + this->Order.capacity() * sizeof(uint32_t);
  }

  /// Calls visit(primId, sEnter, sExit) for every primitive whose box passes
  /// BVHRay::Hit for the segment [sMin, sMax]; sEnter/sExit are the padded
  /// slab parameters clamped to [sMin, current sMax]. Nearer child first.
  /// The visitor's return type selects the protocol:
  /// - void:   visit all hit primitives.
  /// - bool:   false stops the traversal at once.
  /// - double (any non-bool arithmetic type): the new sMax. sMax only shrinks
  ///   (sMax = min(sMax, r); NaN is ignored); nodes and primitives whose padded
  ///   entry lies beyond it are pruned, so every primitive whose box passes
  ///   Hit for [sMin, final sMax] has been visited. r < sMin stops.
  /// Optional masks for culling without a rebuild: primitives with
  /// primMask[id] == 0 and subtrees with nodeMask[node] == 0 (MarkNodes of the
  /// same primMask) are skipped without a box test.
  template <class Visitor>
  void Traverse(const Ray& ray, double sMin, double sMax, Visitor&& visit,
    const uint8_t* primMask = nullptr, const uint8_t* nodeMask = nullptr) const
  {
    using R = decltype(visit(uint32_t{}, 0.0, 0.0));
    const BVHRay r(ray);
    if (this->Nodes.empty() || !r.Valid() || !(sMin <= sMax) || (nodeMask && !nodeMask[0]))
    {
      return;
    }
    double tn, tf;
    if (!r.Hit(this->Nodes[0].Box, sMin, sMax, tn, tf))
    {
      return;
    }
    struct Entry
    {
      uint32_t Node;
      double Near;
    };
    Entry stack[kStackSize];
    int sp = 0;
    uint32_t node = 0;
    for (;;)
    {
      const BVHNode& nd = this->Nodes[node];
      if (nd.Count == 0)
      {
        double tnL = 0, tfL = 0, tnR = 0, tfR = 0;
        const bool hitL = (!nodeMask || nodeMask[nd.Index]) &&
          r.Hit(this->Nodes[nd.Index].Box, sMin, sMax, tnL, tfL);
        const bool hitR = (!nodeMask || nodeMask[nd.Index + 1]) &&
          r.Hit(this->Nodes[nd.Index + 1].Box, sMin, sMax, tnR, tfR);
        if (hitL && hitR)
        {
          const bool rightFirst = tnR < tnL;
          if (sp >= kStackSize) // cannot happen: depth <= kMaxDepth < kStackSize
          {
            throw std::logic_error("cq::BVH: traversal stack overflow");
          }
          stack[sp++] = rightFirst ? Entry{ nd.Index, tnL } : Entry{ nd.Index + 1, tnR };
          node = rightFirst ? nd.Index + 1 : nd.Index;
          continue;
        }
        if (hitL || hitR)
        {
          node = hitL ? nd.Index : nd.Index + 1;
          continue;
        }
      }
      else
      {
        for (uint32_t s = nd.Index; s < nd.Index + nd.Count; ++s)
        {
          if ((primMask && !primMask[this->Order[s]]) || !r.Hit(this->Boxes[s], sMin, sMax, tn, tf))
          {
            continue;
          }
          const double sEnter = tn > sMin ? tn : sMin;
          const double sExit = tf < sMax ? tf : sMax;
          if constexpr (std::is_void_v<R>)
          {
            visit(this->Order[s], sEnter, sExit);
          }
          else if constexpr (std::is_same_v<std::decay_t<R>, bool>)
          {
            if (!visit(this->Order[s], sEnter, sExit))
            {
              return;
            }
          }
          else
          {
            const double newMax = static_cast<double>(visit(this->Order[s], sEnter, sExit));
            sMax = newMax < sMax ? newMax : sMax;
            if (sMax < sMin)
            {
              return;
            }
          }
        }
      }
      // Pop the next pending node that still starts before sMax.
      for (;;)
      {
        if (sp == 0)
        {
          return;
        }
        --sp;
        if (!(stack[sp].Near > sMax))
        {
          node = stack[sp].Node;
          break;
        }
      }
    }
  }

  /// nodeMask[k] = 1 if node k holds a primitive with primFlag[id] != 0, else 0
  /// (for Traverse: per-render culling without a rebuild). O(nodes +
  /// primitives), bottom-up: children are stored after their parent.
  void MarkNodes(const uint8_t* primFlag, std::vector<uint8_t>& nodeMask) const
  {
    nodeMask.assign(this->Nodes.size(), 0);
    for (size_t k = this->Nodes.size(); k-- > 0;)
    {
      const BVHNode& nd = this->Nodes[k];
      uint8_t any = 0;
      if (nd.Count == 0)
      {
        any = nodeMask[nd.Index] | nodeMask[nd.Index + 1];
      }
      else
      {
        for (uint32_t s = nd.Index; s < nd.Index + nd.Count && !any; ++s)
        {
          any = primFlag[this->Order[s]] != 0;
        }
      }
      nodeMask[k] = any;
    }
  }

  /// Calls visit(primId) for every primitive whose stored box meets the closed
  /// box q. visit may return bool (false stops) or void.
  template <class Visitor>
  void QueryBox(const Box3& q, Visitor&& visit) const
  {
    for (int a = 0; a < 3; ++a)
    {
      if (!(q.Min[a] <= q.Max[a]))
      {
        return; // empty or NaN query
      }
    }
    this->Query([&q](const BVHBox& b) { return BoxesOverlap(b, q); }, visit);
  }

  /// Calls visit(primId) for every primitive whose stored box meets the plane
  /// Dot(normal, x) == offset (BoxMeetsPlane). visit may return bool or void.
  template <class Visitor>
  void QueryPlane(const Vec3& normal, double offset, Visitor&& visit) const
  {
    this->Query(
      [&normal, offset](const BVHBox& b) { return BoxMeetsPlane(b, normal, offset); }, visit);
  }

private:
  struct PrimRef
  {
    BVHBox Box;
    uint32_t Id;
  };

  struct Bin
  {
    BVHBox Box;
    uint32_t Count;
  };

  struct Split
  {
    int Axis = -1;
    int Bin = 0; // left side: bins < Bin
    int NumBins = 0;
    double Scale = 0;
    double Cost = std::numeric_limits<double>::infinity();
  };

  template <class Test, class Visitor>
  void Query(const Test& test, Visitor& visit) const
  {
    using R = decltype(visit(uint32_t{}));
    if (this->Nodes.empty() || !test(this->Nodes[0].Box))
    {
      return;
    }
    uint32_t stack[kStackSize];
    int sp = 0;
    stack[sp++] = 0;
    while (sp > 0)
    {
      const BVHNode& nd = this->Nodes[stack[--sp]];
      if (nd.Count == 0)
      {
        // Right first on the stack so the left subtree is visited first.
        for (uint32_t c = nd.Index + 2; c-- > nd.Index;)
        {
          if (test(this->Nodes[c].Box))
          {
            if (sp >= kStackSize) // cannot happen, see Traverse
            {
              throw std::logic_error("cq::BVH: query stack overflow");
            }
            stack[sp++] = c;
          }
        }
        continue;
      }
      for (uint32_t s = nd.Index; s < nd.Index + nd.Count; ++s)
      {
        if (!test(this->Boxes[s]))
        {
          continue;
        }
        if constexpr (std::is_same_v<std::decay_t<R>, bool>)
        {
          if (!visit(this->Order[s]))
          {
            return;
          }
        }
        else
        {
          visit(this->Order[s]);
        }
      }
    }
  }

  static BVHBox EmptyBox()
  {
    const float inf = std::numeric_limits<float>::infinity();
    return BVHBox{ { inf, inf, inf }, { -inf, -inf, -inf } };
  }

  static void Grow(BVHBox& b, const BVHBox& c)
  {
    for (int a = 0; a < 3; ++a)
    {
      b.Min[a] = c.Min[a] < b.Min[a] ? c.Min[a] : b.Min[a];
      b.Max[a] = c.Max[a] > b.Max[a] ? c.Max[a] : b.Max[a];
    }
  }

  /// Twice the centroid along axis a, finite (infinite boxes are clamped) so
  /// that binning and sorting see an ordinary total order.
  static double Centroid2(const BVHBox& b, int a)
  {
    const double c = static_cast<double>(b.Min[a]) + static_cast<double>(b.Max[a]);
    if (c != c)
    {
      return 0; // (-inf, +inf)
    }
    return c < -1e39 ? -1e39 : (c > 1e39 ? 1e39 : c);
  }

  /// SAH surface metric: half area, or half perimeter when the node itself is
  /// flat in two axes (collinear boxes would otherwise all cost 0).
  static double Metric(const BVHBox& b, bool perimeter)
  {
    const double dx = static_cast<double>(b.Max[0]) - b.Min[0];
    const double dy = static_cast<double>(b.Max[1]) - b.Min[1];
    const double dz = static_cast<double>(b.Max[2]) - b.Min[2];
    return perimeter ? dx + dy + dz : dx * dy + dy * dz + dz * dx;
  }

  /// Box and centroid bounds of a range of PrimRefs.
  struct Bounds
  {
    BVHBox Box = EmptyBox();
    double CMin[3] = { std::numeric_limits<double>::infinity(),
      std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity() };
    double CMax[3] = { -std::numeric_limits<double>::infinity(),
      -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity() };

    void Add(const BVHBox& b, const double c[3])
    {
      Grow(this->Box, b);
      for (int a = 0; a < 3; ++a)
      {
        this->CMin[a] = c[a] < this->CMin[a] ? c[a] : this->CMin[a];
        this->CMax[a] = c[a] > this->CMax[a] ? c[a] : this->CMax[a];
      }
    }
  };

  static Bounds ComputeBounds(const std::vector<PrimRef>& refs, uint32_t begin, uint32_t end)
  {
    Bounds bd;
    for (uint32_t i = begin; i < end; ++i)
    {
      const double c[3] = { Centroid2(refs[i].Box, 0), Centroid2(refs[i].Box, 1),
        Centroid2(refs[i].Box, 2) };
      bd.Add(refs[i].Box, c);
    }
    return bd;
  }

  static int BinOf(double c2, double cMin, double scale, int nBins)
  {
    const double t = (c2 - cMin) * scale;
    return t > 0 ? (t < nBins ? static_cast<int>(t) : nBins - 1) : 0;
  }

  void BuildNode(std::vector<PrimRef>& refs, uint32_t nodeIdx, uint32_t begin, uint32_t end,
    int depth, const Bounds& bd)
  {
    this->Nodes[nodeIdx].Box = bd.Box;
    this->Depth = std::max(this->Depth, depth);
    const uint32_t count = end - begin;
    BuildMonitor& mon = this->Monitor;
    if (mon.Ctx &&
      (mon.Ctx->Cancelled ||
        (count >= kCheckPrimitives &&
          !mon.Ctx->Check(mon.Lo + (mon.Hi - mon.Lo) * mon.Placed / mon.Total))))
    {
      return; // cancelled: Build clears the tree
    }

    uint32_t mid = 0;
    Bounds left, right;
    bool leaf = count <= this->MaxLeaf && count < 2 * this->MinLeaf;
    if (!leaf)
    {
      Split split;
      if (depth < kSahDepthLimit)
      {
        split = this->FindSahSplit(refs, begin, end, bd);
      }
      if (split.Axis >= 0)
      {
        // Leaf cost count * 1 against traversal 1 + SAH (both times the metric).
        const bool perimeter = Metric(bd.Box, false) <= 0;
        const double m = Metric(bd.Box, perimeter);
        leaf = count <= this->MaxLeaf && count * m <= m + split.Cost;
        if (!leaf)
        {
          mid = Partition(refs, begin, end, split, bd.CMin[split.Axis], left, right);
        }
      }
      else
      {
        leaf = count <= this->MaxLeaf;
        if (!leaf)
        {
          mid = MedianSplit(refs, begin, end, bd);
          left = ComputeBounds(refs, begin, mid);
          right = ComputeBounds(refs, mid, end);
        }
      }
    }
    if (leaf)
    {
      this->Nodes[nodeIdx].Index = begin;
      this->Nodes[nodeIdx].Count = count;
      mon.Placed += count;
      return;
    }
    const uint32_t child = static_cast<uint32_t>(this->Nodes.size());
    this->Nodes.push_back(BVHNode{});
    this->Nodes.push_back(BVHNode{});
    this->Nodes[nodeIdx].Index = child;
    this->Nodes[nodeIdx].Count = 0;
    this->BuildNode(refs, child, begin, mid, depth + 1, left);
    this->BuildNode(refs, child + 1, mid, end, depth + 1, right);
  }

  /// Best binned SAH split with >= MinLeaf primitives on each side; Axis < 0
  /// when there is none (all centroids in one bin on every axis). Small nodes
  /// use fewer bins (one per primitive) to keep their fixed cost down.
  Split FindSahSplit(
    const std::vector<PrimRef>& refs, uint32_t begin, uint32_t end, const Bounds& bd) const
  {
    const int nBins = static_cast<int>(std::min<uint32_t>(kBins, end - begin));
    Bin bins[3][kBins];
    bool usable[3];
    double scale[3];
    for (int a = 0; a < 3; ++a)
    {
      const double ext = bd.CMax[a] - bd.CMin[a];
      scale[a] = ext > 0 ? nBins / ext : 0;
      usable[a] = ext > 0 && std::isfinite(scale[a]);
      for (int k = 0; k < nBins; ++k)
      {
        bins[a][k] = Bin{ EmptyBox(), 0 };
      }
    }
    if (!usable[0] && !usable[1] && !usable[2])
    {
      return Split{};
    }
    for (uint32_t i = begin; i < end; ++i)
    {
      const BVHBox& b = refs[i].Box;
      for (int a = 0; a < 3; ++a)
      {
        if (usable[a])
        {
          Bin& bin = bins[a][BinOf(Centroid2(b, a), bd.CMin[a], scale[a], nBins)];
          Grow(bin.Box, b);
          ++bin.Count;
        }
      }
    }
    const bool perimeter = Metric(bd.Box, false) <= 0;
    Split best;
    for (int a = 0; a < 3; ++a)
    {
      if (!usable[a])
      {
        continue;
      }
      // rightCost[k]: metric * count of bins >= k.
      double rightCost[kBins];
      uint32_t rightCount[kBins];
      BVHBox acc = EmptyBox();
      uint32_t n = 0;
      for (int k = nBins - 1; k > 0; --k)
      {
        Grow(acc, bins[a][k].Box);
        n += bins[a][k].Count;
        rightCount[k] = n;
        rightCost[k] = n > 0 ? Metric(acc, perimeter) * n : 0;
      }
      acc = EmptyBox();
      n = 0;
      for (int k = 1; k < nBins; ++k)
      {
        Grow(acc, bins[a][k - 1].Box);
        n += bins[a][k - 1].Count;
        if (n < this->MinLeaf || rightCount[k] < this->MinLeaf)
        {
          continue;
        }
        const double cost = Metric(acc, perimeter) * n + rightCost[k];
        if (cost < best.Cost) // strict: ties keep the first (deterministic)
        {
          best.Axis = a;
          best.Bin = k;
          best.NumBins = nBins;
          best.Scale = scale[a];
          best.Cost = cost;
        }
      }
    }
    return best;
  }

  /// In-place two-pointer partition (bins < split.Bin go left) that also
  /// gathers the children's bounds; an element classified twice is harmless
  /// since min/max is idempotent.
  static uint32_t Partition(std::vector<PrimRef>& refs, uint32_t begin, uint32_t end,
    const Split& split, double cMin, Bounds& left, Bounds& right)
  {
    auto isLeft = [&](const PrimRef& r)
    {
      const double c[3] = { Centroid2(r.Box, 0), Centroid2(r.Box, 1), Centroid2(r.Box, 2) };
      const bool l = BinOf(c[split.Axis], cMin, split.Scale, split.NumBins) < split.Bin;
      (l ? left : right).Add(r.Box, c);
      return l;
    };
    uint32_t i = begin, j = end;
    for (;;)
    {
      while (i < j && isLeft(refs[i]))
      {
        ++i;
      }
      while (i < j && !isLeft(refs[j - 1]))
      {
        --j;
      }
      if (i >= j)
      {
        break;
      }
      std::swap(refs[i], refs[j - 1]);
      ++i;
      --j;
    }
    return i;
  }

  /// Halves the range along the widest centroid axis. The sort key (centroid,
  /// id) is a total order, so the result does not depend on std::sort's
  /// algorithm; with all centroids equal the current order is simply cut.
  static uint32_t MedianSplit(
    std::vector<PrimRef>& refs, uint32_t begin, uint32_t end, const Bounds& bd)
  {
    int axis = 0;
    for (int a = 1; a < 3; ++a)
    {
      if (bd.CMax[a] - bd.CMin[a] > bd.CMax[axis] - bd.CMin[axis])
      {
        axis = a;
      }
    }
    if (bd.CMax[axis] - bd.CMin[axis] > 0)
    {
      std::sort(refs.begin() + begin, refs.begin() + end,
        [axis](const PrimRef& p, const PrimRef& q)
        {
          const double cp = Centroid2(p.Box, axis);
          const double cq = Centroid2(q.Box, axis);
          return cp < cq || (cp == cq && p.Id < q.Id);
        });
    }
    return begin + (end - begin) / 2;
  }

  std::vector<BVHNode> Nodes;
  std::vector<BVHBox> Boxes;
  std::vector<uint32_t> Order;
  uint32_t MaxLeaf = 4;
  uint32_t MinLeaf = 2;
  int Depth = 0;
  /// Build's progress and cancellation (only during Build).
  struct BuildMonitor
  {
    BuildContext* Ctx = nullptr;
    double Lo = 0, Hi = 1;
    uint32_t Placed = 0; ///< primitives in finished leaves
    uint32_t Total = 1;
  };
  BuildMonitor Monitor;
  /// Nodes at least this large check the BuildContext: a subtree below it
  /// builds in a few ms.
  static constexpr uint32_t kCheckPrimitives = 16384;
};

} // namespace cq

#endif
