// SPDX-License-Identifier: BSD-3-Clause
// Flat bounding volume hierarchy over primitives known only by their
// axis-aligned boxes (unique faces or elements of a tetrahedral mesh). The
// caller does the exact primitive tests; the BVH only promises never to miss a
// primitive whose box is touched.
//
// Build (cqBVH.cxx, once per mesh): binned SAH over box centroids (16 bins, or
// one per primitive in smaller nodes; all three axes), O(n log n), single-threaded
// and free of library-unspecified ordering, so the same input gives the same arrays bit
// for bit (~1.3 s for 2.6M face boxes on one core; SSE min/max where available). Degenerate sets
// (identical centroids, no usable bin split) and nodes deeper than kSahDepthLimit fall back to an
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

#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <type_traits>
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
  /// each node of >= 16384 primitives (a subtree below that builds in a few
  /// ms); cancelled: the tree is left empty. The tree does not depend on ctx.
  void Build(const std::vector<Box3>& primBoxes, int maxLeafSize = 4, BuildContext* ctx = nullptr,
    double lo = 0, double hi = 1);
  /// The same from boxes already rounded outward to float (ToFloatBox of the
  /// double boxes gives the same tree); a box with Min > Max or NaN on some
  /// axis is left out.
  void BuildFromFloatBoxes(const std::vector<BVHBox>& primBoxes, int maxLeafSize = 4,
    BuildContext* ctx = nullptr, double lo = 0, double hi = 1);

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
  void MarkNodes(const uint8_t* primFlag, std::vector<uint8_t>& nodeMask) const;

  struct PrimRef; // the build's reference to a primitive (cqBVH.cxx)

private:
  // The build's working types and steps (cqBVH.cxx).
  struct Split;
  struct Bounds;
  struct BuildMonitor;

  void BuildRefs(
    std::vector<PrimRef>& refs, int maxLeafSize, BuildContext* ctx, double lo, double hi);
  static Bounds ComputeBounds(const std::vector<PrimRef>& refs, uint32_t begin, uint32_t end);
  void BuildNode(std::vector<PrimRef>& refs, BuildMonitor& mon, uint32_t nodeIdx, uint32_t begin,
    uint32_t end, int depth, const Bounds& bd);
  /// Best binned SAH split with >= MinLeaf primitives on each side; Axis < 0
  /// when there is none (all centroids in one bin on every axis). Small nodes
  /// use fewer bins (one per primitive) to keep their fixed cost down.
  Split FindSahSplit(
    const std::vector<PrimRef>& refs, uint32_t begin, uint32_t end, const Bounds& bd) const;
  /// In-place two-pointer partition (bins < split.Bin go left) that also
  /// gathers the children's bounds; an element classified twice is harmless
  /// since min/max is idempotent.
  static uint32_t Partition(std::vector<PrimRef>& refs, uint32_t begin, uint32_t end,
    const Split& split, double cMin, Bounds& left, Bounds& right);
  /// Halves the range along the widest centroid axis. The sort key (centroid,
  /// id) is a total order, so the result does not depend on std::sort's
  /// algorithm; with all centroids equal the current order is simply cut.
  static uint32_t MedianSplit(
    std::vector<PrimRef>& refs, uint32_t begin, uint32_t end, const Bounds& bd);

  std::vector<BVHNode> Nodes;
  std::vector<BVHBox> Boxes;
  std::vector<uint32_t> Order;
  uint32_t MaxLeaf = 4;
  uint32_t MinLeaf = 2;
  int Depth = 0;
};

} // namespace cq

#endif
