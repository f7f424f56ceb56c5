// SPDX-License-Identifier: BSD-3-Clause
// Leaving out, for one render, the elements a transfer function makes
// invisible: an element whose field range maps to zero opacity adds nothing to
// any ray, so it is treated as empty space: faces between two such elements
// (or such an element and the outside) are never tested, and BVH subtrees
// holding only those are never entered. The BVH itself is not rebuilt.
#ifndef cqCulling_h
#define cqCulling_h

#include "cqTraceScene.h"
#include "cqTransferFunction.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace cq
{

/// The masks of one render (all empty: nothing is left out).
struct CullMasks
{
  std::vector<uint8_t> Element; ///< per element: 1 if it may be seen
  std::vector<uint8_t> Face;    ///< per face: bounds a visible element
  std::vector<uint8_t> Node;    ///< per BVH node: holds a visible face

  bool Active() const { return !this->Element.empty(); }
  size_t MemoryBytes() const
  {
    return this->Element.capacity() + this->Face.capacity() + this->Node.capacity();
  }
};

/// Culling is worth its masks when it leaves out at least this share of the
/// elements: below it the masks are empty, every element is traced, and the
/// rays may take the face walk (TraceRay), which culled rays do not.
constexpr double kCullMinHiddenShare = 0.1;

/// The masks that leave out the elements whose field bounds (ElementFieldBounds) map to zero
/// opacity, for the renders with this field and transfer function; O(elements
/// + faces + BVH nodes); empty (inactive) when they would leave out less than
/// kCullMinHiddenShare of the elements. Images are bit for bit those of the
/// face-hit path without culling (TraceOptions::FaceWalk false): such
/// elements' segments are skipped anyway (TraceRay) and the segments of the
/// others are bounded by their own faces, which all stay.
CullMasks ComputeCulling(
  const TraceScene& scene, const double* fieldBounds, const TransferFunction& tf);

} // namespace cq

#endif
