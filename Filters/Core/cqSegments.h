// SPDX-License-Identifier: BSD-3-Clause
// A ray through the mesh as a list of segments, one element each: its face
// hits (exact or tessellated), sorted, then cut into segments.
//
// Watertightness comes from the mesh: each face is stored once and both
// neighbours use the same patch, so a ray crossing a shared face gets one hit.
// Hits closer than a group tolerance (rays through edges and vertices meet
// several faces at one point) are resolved together by counting, per element,
// entries minus exits; anything still ambiguous is settled by locating the
// middle of the next interval.
#ifndef cqSegments_h
#define cqSegments_h

#include "cqCulling.h"
#include "cqElement.h"
#include "cqMesh.h"
#include "cqTraceScene.h"
#include "cqTypes.h"

#include <cstdint>
#include <vector>

namespace cq
{

/// A face crossing along one ray.
struct RayHit
{
  double S;
  int32_t Face;
  float U, V; // owner-patch parameters (float: only used to seed, refined by inversion)
  double DDotN;
  bool Tangent;
};

/// A piece of the ray inside one element.
struct RaySegment
{
  int32_t Element;
  double S0, S1;
  Vec3 Uvw0, Uvw1;
};

/// Parameter point (u, v) of face `face` (owner-patch parameters), seen from
/// one side's element.
inline Vec3 FaceHitParam(const Mesh& m, int32_t face, double u, double v, bool ownerSide)
{
  const FaceSide& o = m.FaceOwner[face];
  if (ownerSide)
  {
    return FaceParamToTet(o.LocalFace, u, v);
  }
  const FaceSide& t = m.FaceOther[face];
  const double w[3] = { 1.0 - u - v, u, v };
  double l[3] = { 0, 0, 0 };
  for (int k = 0; k < 3; ++k)
  {
    l[m.OtherCorner[3 * face + k]] = w[k];
  }
  return FaceParamToTet(t.LocalFace, l[1], l[2]);
}

/// Parameter point of a face hit, seen from one side's element.
inline Vec3 HitParam(const Mesh& m, const RayHit& h, bool ownerSide)
{
  return FaceHitParam(m, h.Face, h.U, h.V, ownerSide);
}

/// Parameter point of hit h in element e, if h's face bounds e.
inline bool HitParamIn(const Mesh& m, const RayHit& h, int32_t e, Vec3& uvw)
{
  const bool own = m.FaceOwner[h.Face].Element == e;
  if (!own && m.FaceOther[h.Face].Element != e)
  {
    return false;
  }
  uvw = HitParam(m, h, own);
  return true;
}

/// All face hits of the ray with s in [0, sMax], sorted by s. culling
/// (optional): the faces and BVH nodes it leaves out are not tested.
void CollectHits(const TraceScene& scene, const Ray& ray, double sMax, bool tessellated,
  std::vector<RayHit>& hits, const CullMasks* culling = nullptr);

/// Drops the segments from sEnd on and ends the one across it there.
void ClipSegments(const Mesh& m, const Ray& ray, double sEnd, std::vector<RaySegment>& segs);

/// Cuts the ray into segments, one element each, from sorted hits.
/// groupTol: hits within it (ray units) are one crossing (edges, vertices).
/// sEnd: where the ray ends (a depth-buffer limit): segments are clipped
/// there. The hits must cover the whole ray, beyond sEnd too.
/// visible (optional, CullMasks::Element): elements with 0 are empty
/// space, as outside the mesh (the hits then need only the visible faces).
/// A segment starts and ends at hits on its own element's faces (where the
/// group holds several, the first exit and the last entry), never at another
/// face's hit in the same group: so hits of faces that culling leaves out
/// cannot move it, and consecutive segments at an edge or a vertex overlap or
/// leave a gap of at most groupTol there (in practice the faces' round-off).
void BuildSegments(const Mesh& m, const Ray& ray, const std::vector<RayHit>& hits, double groupTol,
  std::vector<RaySegment>& segs, double sEnd = 1e300, const uint8_t* visible = nullptr);

} // namespace cq

#endif
