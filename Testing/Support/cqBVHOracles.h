// SPDX-License-Identifier: BSD-3-Clause
// Box queries on a cq::BVH, which the library does not need (it only traces rays): for the
// tests and the point locator of the independent reference (cqReference.h).
#ifndef cqBVHOracles_h
#define cqBVHOracles_h

#include "cqBVH.h"

#include <cstdint>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace cq
{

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

/// Calls visit(primId) for every primitive of bvh whose stored box meets the closed box q,
/// left subtree first. visit may return bool (false stops) or void.
template <class Visitor>
void QueryBox(const BVH& bvh, const Box3& q, Visitor&& visit)
{
  for (int a = 0; a < 3; ++a)
  {
    if (!(q.Min[a] <= q.Max[a]))
    {
      return; // empty or NaN query
    }
  }
  using R = decltype(visit(uint32_t{}));
  const std::vector<BVHNode>& nodes = bvh.NodeArray();
  const std::vector<BVHBox>& boxes = bvh.PrimitiveBoxes();
  const std::vector<uint32_t>& order = bvh.PrimitiveOrder();
  if (nodes.empty() || !BoxesOverlap(nodes[0].Box, q))
  {
    return;
  }
  uint32_t stack[BVH::kStackSize];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0)
  {
    const BVHNode& nd = nodes[stack[--sp]];
    if (nd.Count == 0)
    {
      // Right first on the stack so the left subtree is visited first.
      for (uint32_t c = nd.Index + 2; c-- > nd.Index;)
      {
        if (BoxesOverlap(nodes[c].Box, q))
        {
          if (sp >= BVH::kStackSize) // cannot happen: depth <= BVH::kMaxDepth
          {
            throw std::logic_error("cq::QueryBox: stack overflow");
          }
          stack[sp++] = c;
        }
      }
      continue;
    }
    for (uint32_t s = nd.Index; s < nd.Index + nd.Count; ++s)
    {
      if (!BoxesOverlap(boxes[s], q))
      {
        continue;
      }
      if constexpr (std::is_same_v<std::decay_t<R>, bool>)
      {
        if (!visit(order[s]))
        {
          return;
        }
      }
      else
      {
        visit(order[s]);
      }
    }
  }
}

} // namespace cq

#endif
