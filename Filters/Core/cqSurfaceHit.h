// SPDX-License-Identifier: BSD-3-Clause
// The mesh's exact curved boundary (the faces used by one element) as a
// surface: the first hit of a ray, its normal, the field there and the
// distance to the face's edges in pixels (for edges drawn at a width).
#ifndef cqSurfaceHit_h
#define cqSurfaceHit_h

#include "cqMesh.h"
#include "cqTraceScene.h"
#include "cqTypes.h"

#include <cstdint>
#include <vector>

namespace cq
{

/// The boundary faces and the BVH nodes that hold one (BVH::Traverse's
/// masks), built once per mesh.
struct BoundaryMasks
{
  std::vector<uint8_t> Face;
  std::vector<uint8_t> Node;
  size_t MemoryBytes() const { return this->Face.capacity() + this->Node.capacity(); }
};

/// excluded (optional, one per face): faces left out although on the
/// boundary (a piece's faces shared with another process's piece).
BoundaryMasks MakeBoundaryMasks(const TraceScene& scene, const uint8_t* excluded = nullptr);

/// The first boundary crossing of a ray.
struct SurfaceHit
{
  double S = -1;       ///< ray parameter (units of |Direction|); -1: the ray misses
  int32_t Face = -1;   ///< the mesh face
  double U = 0, V = 0; ///< its owner patch's parameters (s, t)
  Vec3 Normal;         ///< unit normal of the patch there (either orientation)
  bool Hit() const { return this->Face >= 0; }
};

/// The nearest boundary face hit with s in [0, sMax]: the exact patch
/// intersection (IntersectPatch, refined to round-off), or the watertight
/// flat-triangle test for flat faces. The BVH is traversed nearest first and
/// pruned at the nearest hit found so far, so faces behind the surface are
/// not intersected (BVH nodes whose boxes start before the hit may be).
SurfaceHit FirstSurfaceHit(
  const TraceScene& scene, const BoundaryMasks& masks, const Ray& ray, double sMax = 1e300);

/// The distance in pixels from a surface hit to the nearest edge of its face,
/// measured in the face's own parameters: each barycentric weight m_k of the
/// hit divided by the length of its gradient across the image, the gradient
/// from ray differentials on the patch's tangent plane (rayX, rayY: the rays
/// of the next pixel to the right and above). Exact at the edge (m_k = 0) and
/// first-order accurate within a few pixels of it, which is all that an edge
/// of a few pixels' width reads. +inf where the tangent plane is parallel to
/// the neighbouring rays.
double EdgeDistanceInPixels(
  const Mesh& m, const SurfaceHit& h, const Ray& ray, const Ray& rayX, const Ray& rayY);

/// Coverage in [0, 1] of an edge line of width w pixels at distance d from
/// its centre line: a one-pixel box filter across the line's border, so a
/// line fades over one pixel instead of stair-stepping.
inline double EdgeCoverage(double d, double w)
{
  const double c = 0.5 * w + 0.5 - d;
  return c <= 0 ? 0.0 : (c >= 1 ? 1.0 : c);
}

} // namespace cq

#endif
