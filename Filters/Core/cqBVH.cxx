// SPDX-License-Identifier: BSD-3-Clause
// The BVH's build (binned SAH, see cqBVH.h) and node marking: once per mesh or per render.
#include "cqBVH.h"

#include "cqMesh.h" // ReserveTable

#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <limits>
#include <stdexcept>
#include <utility>

namespace cq
{

// ---------------------------------------------------------------------------------------------
// Box helpers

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

static int BinOf(double c2, double cMin, double scale, int nBins)
{
  const double t = (c2 - cMin) * scale;
  return t > 0 ? (t < nBins ? static_cast<int>(t) : nBins - 1) : 0;
}

/// Running union of float boxes. With SSE, min/max of four lanes at once:
/// _mm_min_ps(c, b) is (c < b ? c : b) lane by lane, Grow's very expression,
/// so the result is the same bits (NaN and signed zeros included).
struct BoxAcc
{
#if defined(__SSE2__)
  __m128 Min, Max; // set by Reset
  CQ_ALWAYS_INLINE void Reset()
  {
    this->Min = _mm_set1_ps(std::numeric_limits<float>::infinity());
    this->Max = _mm_set1_ps(-std::numeric_limits<float>::infinity());
  }
  CQ_ALWAYS_INLINE void Add(const BVHBox& b)
  {
    // Min[0..2], and Max[0..2] from the 4 floats at Min[2] (all inside b).
    const __m128 lo = _mm_loadu_ps(b.Min);
    const __m128 hi4 = _mm_loadu_ps(b.Min + 2);
    const __m128 hi = _mm_shuffle_ps(hi4, hi4, _MM_SHUFFLE(3, 3, 2, 1));
    this->Min = _mm_min_ps(lo, this->Min);
    this->Max = _mm_max_ps(hi, this->Max);
  }
  CQ_ALWAYS_INLINE void Add(const BoxAcc& o)
  {
    this->Min = _mm_min_ps(o.Min, this->Min);
    this->Max = _mm_max_ps(o.Max, this->Max);
  }
  BVHBox Get() const
  {
    float lo[4], hi[4];
    _mm_storeu_ps(lo, this->Min);
    _mm_storeu_ps(hi, this->Max);
    return BVHBox{ { lo[0], lo[1], lo[2] }, { hi[0], hi[1], hi[2] } };
  }
#else
  BVHBox B;
  void Reset()
  {
    this->B = EmptyBox();
  }
  void Add(const BVHBox& b)
  {
    Grow(this->B, b);
  }
  void Add(const BoxAcc& o)
  {
    Grow(this->B, o.B);
  }
  BVHBox Get() const
  {
    return this->B;
  }
#endif
};

/// Running min and max of centroids (Bounds::Add's expressions, two lanes at a time with SSE).
struct CentroidAcc
{
#if defined(__SSE2__)
  __m128d MinXY = _mm_set1_pd(std::numeric_limits<double>::infinity());
  __m128d MinZ = MinXY;
  __m128d MaxXY = _mm_set1_pd(-std::numeric_limits<double>::infinity());
  __m128d MaxZ = MaxXY;
  CQ_ALWAYS_INLINE void Add(const double c[3])
  {
    const __m128d xy = _mm_loadu_pd(c);
    const __m128d z = _mm_load_sd(c + 2);
    this->MinXY = _mm_min_pd(xy, this->MinXY);
    this->MaxXY = _mm_max_pd(xy, this->MaxXY);
    this->MinZ = _mm_min_sd(z, this->MinZ);
    this->MaxZ = _mm_max_sd(z, this->MaxZ);
  }
  void Get(double cMin[3], double cMax[3]) const
  {
    _mm_storeu_pd(cMin, this->MinXY);
    _mm_store_sd(cMin + 2, this->MinZ);
    _mm_storeu_pd(cMax, this->MaxXY);
    _mm_store_sd(cMax + 2, this->MaxZ);
  }
#else
  double Lo[3] = { std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
    std::numeric_limits<double>::infinity() };
  double Hi[3] = { -std::numeric_limits<double>::infinity(),
    -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity() };
  void Add(const double c[3])
  {
    for (int a = 0; a < 3; ++a)
    {
      this->Lo[a] = c[a] < this->Lo[a] ? c[a] : this->Lo[a];
      this->Hi[a] = c[a] > this->Hi[a] ? c[a] : this->Hi[a];
    }
  }
  void Get(double cMin[3], double cMax[3]) const
  {
    std::copy(this->Lo, this->Lo + 3, cMin);
    std::copy(this->Hi, this->Hi + 3, cMax);
  }
#endif
};

// ---------------------------------------------------------------------------------------------
// The build's working types

struct BVH::PrimRef
{
  BVHBox Box;
  uint32_t Id;
  double C[3]; // Centroid2 per axis, computed once (every level reads them)
};

static BVH::PrimRef MakeRef(const BVHBox& b, uint32_t id)
{
  return BVH::PrimRef{ b, id, { Centroid2(b, 0), Centroid2(b, 1), Centroid2(b, 2) } };
}

namespace
{
struct Bin
{
  BVHBox Box;
  uint32_t Count;
};
} // namespace

struct BVH::Split
{
  int Axis = -1;
  int Bin = 0; // left side: bins < Bin
  int NumBins = 0;
  double Scale = 0;
  double Cost = std::numeric_limits<double>::infinity();
};

/// Box and centroid bounds of a range of PrimRefs.
struct BVH::Bounds
{
  BVHBox Box = EmptyBox();
  double CMin[3] = { std::numeric_limits<double>::infinity(),
    std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity() };
  double CMax[3] = { -std::numeric_limits<double>::infinity(),
    -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity() };

  /// The union of bd and the accumulated boxes and centroids.
  void Set(const BoxAcc& box, const CentroidAcc& c)
  {
    this->Box = box.Get();
    c.Get(this->CMin, this->CMax);
  }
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

/// Build's progress and cancellation.
struct BVH::BuildMonitor
{
  BuildContext* Ctx = nullptr;
  double Lo = 0, Hi = 1;
  uint32_t Placed = 0; ///< primitives in finished leaves
  uint32_t Total = 1;
};

/// Nodes at least this large check the BuildContext: a subtree below it
/// builds in a few ms.
static constexpr uint32_t kCheckPrimitives = 16384;

// ---------------------------------------------------------------------------------------------
// The build

namespace
{
/// The references of the boxes that are not empty (a box with Min > Max, or
/// NaN, holds nothing), in index order; toFloat maps a box to the BVH's.
template <typename Box, typename ToFloat>
std::vector<BVH::PrimRef> ValidRefs(const std::vector<Box>& primBoxes, ToFloat toFloat)
{
  if (primBoxes.size() >= 0xFFFFFFFFu)
  {
    throw std::length_error("cq::BVH: too many primitives");
  }
  std::vector<BVH::PrimRef> refs;
  ReserveTable(refs, primBoxes.size());
  for (size_t i = 0; i < primBoxes.size(); ++i)
  {
    const Box& b = primBoxes[i];
    bool valid = true;
    for (int a = 0; a < 3; ++a)
    {
      valid = valid && b.Min[a] <= b.Max[a]; // false for NaN too
    }
    if (valid)
    {
      refs.push_back(MakeRef(toFloat(b), static_cast<uint32_t>(i)));
    }
  }
  return refs;
}
} // namespace

void BVH::Build(
  const std::vector<Box3>& primBoxes, int maxLeafSize, BuildContext* ctx, double lo, double hi)
{
  this->Clear();
  std::vector<BVH::PrimRef> refs =
    ValidRefs(primBoxes, [](const Box3& b) { return ToFloatBox(b); });
  this->BuildRefs(refs, maxLeafSize, ctx, lo, hi);
}

void BVH::BuildFromFloatBoxes(
  const std::vector<BVHBox>& primBoxes, int maxLeafSize, BuildContext* ctx, double lo, double hi)
{
  this->Clear();
  std::vector<BVH::PrimRef> refs = ValidRefs(primBoxes, [](const BVHBox& b) { return b; });
  this->BuildRefs(refs, maxLeafSize, ctx, lo, hi);
}

void BVH::BuildRefs(
  std::vector<PrimRef>& refs, int maxLeafSize, BuildContext* ctx, double lo, double hi)
{
  this->MaxLeaf = static_cast<uint32_t>(std::min(255, std::max(1, maxLeafSize)));
  this->MinLeaf = this->MaxLeaf >= 3 ? 2 : 1;
  const size_t n = refs.size();
  const uint32_t n32 = static_cast<uint32_t>(n);
  if (n == 0)
  {
    return;
  }
  // Exact node bound (leaves hold >= MinLeaf primitives): no reallocation.
  const size_t maxLeaves = std::max<size_t>(1, n / this->MinLeaf);
  ReserveTable(this->Nodes, 2 * maxLeaves - 1);
  this->Nodes.push_back(BVHNode{});
  BuildMonitor mon{ ctx, lo, hi, 0, n32 };
  this->BuildNode(refs, mon, 0, 0, n32, 0, ComputeBounds(refs, 0, n32));
  if (ctx && ctx->Cancelled)
  {
    this->Clear();
    return;
  }
  if (this->Nodes.size() < this->Nodes.capacity())
  {
    std::vector<BVHNode> nodes;
    ReserveTable(nodes, this->Nodes.size());
    nodes.assign(this->Nodes.begin(), this->Nodes.end());
    this->Nodes.swap(nodes);
  }
  // Written once each (no zero-fill first).
  ReserveTable(this->Boxes, n);
  ReserveTable(this->Order, n);
  for (size_t i = 0; i < n; ++i)
  {
    this->Boxes.push_back(refs[i].Box);
    this->Order.push_back(refs[i].Id);
  }
}

BVH::Bounds BVH::ComputeBounds(const std::vector<PrimRef>& refs, uint32_t begin, uint32_t end)
{
  BoxAcc box;
  box.Reset();
  CentroidAcc c;
  for (uint32_t i = begin; i < end; ++i)
  {
    box.Add(refs[i].Box);
    c.Add(refs[i].C);
  }
  Bounds bd;
  bd.Set(box, c);
  return bd;
}

void BVH::BuildNode(std::vector<PrimRef>& refs, BuildMonitor& mon, uint32_t nodeIdx, uint32_t begin,
  uint32_t end, int depth, const Bounds& bd)
{
  this->Nodes[nodeIdx].Box = bd.Box;
  this->Depth = std::max(this->Depth, depth);
  const uint32_t count = end - begin;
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
  this->BuildNode(refs, mon, child, begin, mid, depth + 1, left);
  this->BuildNode(refs, mon, child + 1, mid, end, depth + 1, right);
}

BVH::Split BVH::FindSahSplit(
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
  }
  if (!usable[0] && !usable[1] && !usable[2])
  {
    return Split{};
  }
  // Two sets of accumulators, for even and odd primitives: neighbours often
  // fall in the same bin, and one set would make each wait for the last.
  // Min and max do not depend on the order, so the bins are the same.
  BoxAcc acc[2][3][kBins];
  uint32_t count[3][kBins];
  // Small nodes (most nodes) use one set: its setup would cost more.
  const int sets = end - begin >= 64 ? 2 : 1;
  for (int h = 0; h < sets; ++h)
  {
    for (int a = 0; a < 3; ++a)
    {
      for (int k = 0; k < nBins; ++k)
      {
        acc[h][a][k].Reset();
        count[a][k] = 0;
      }
    }
  }
  uint32_t i = begin;
  for (; sets == 2 && i + 1 < end; i += 2)
  {
    for (int h = 0; h < 2; ++h)
    {
      const PrimRef& r = refs[i + h];
      for (int a = 0; a < 3; ++a)
      {
        if (usable[a])
        {
          const int k = BinOf(r.C[a], bd.CMin[a], scale[a], nBins);
          acc[h][a][k].Add(r.Box);
          ++count[a][k];
        }
      }
    }
  }
  for (; i < end; ++i)
  {
    const PrimRef& r = refs[i];
    for (int a = 0; a < 3; ++a)
    {
      if (usable[a])
      {
        const int k = BinOf(r.C[a], bd.CMin[a], scale[a], nBins);
        acc[0][a][k].Add(r.Box);
        ++count[a][k];
      }
    }
  }
  for (int a = 0; a < 3; ++a)
  {
    for (int k = 0; k < nBins; ++k)
    {
      if (sets == 2)
      {
        acc[0][a][k].Add(acc[1][a][k]);
      }
      bins[a][k] = Bin{ count[a][k] ? acc[0][a][k].Get() : EmptyBox(), count[a][k] };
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

uint32_t BVH::Partition(std::vector<PrimRef>& refs, uint32_t begin, uint32_t end,
  const Split& split, double cMin, Bounds& left, Bounds& right)
{
  BoxAcc boxL, boxR;
  boxL.Reset();
  boxR.Reset();
  CentroidAcc cL, cR;
  auto isLeft = [&](const PrimRef& r)
  {
    const bool l = BinOf(r.C[split.Axis], cMin, split.Scale, split.NumBins) < split.Bin;
    (l ? boxL : boxR).Add(r.Box);
    (l ? cL : cR).Add(r.C);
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
  left.Set(boxL, cL);
  right.Set(boxR, cR);
  return i;
}

uint32_t BVH::MedianSplit(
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
        const double cp = p.C[axis];
        const double cq = q.C[axis];
        return cp < cq || (cp == cq && p.Id < q.Id);
      });
  }
  return begin + (end - begin) / 2;
}

// ---------------------------------------------------------------------------------------------
// Node marking

void BVH::MarkNodes(const uint8_t* primFlag, std::vector<uint8_t>& nodeMask) const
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

} // namespace cq
