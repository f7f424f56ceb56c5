// SPDX-License-Identifier: BSD-3-Clause
// A ray's segments by walking the mesh from face to face: the BVH finds where
// the ray enters (the camera's side of the mesh, or again after a gap), each
// element's exit comes from its parameter series (cqExitSeries.h) polished on
// the true face patch, and the next element is the face's other side. The
// shared face's hit is the next segment's entry, so consecutive segments
// meet bit for bit; no face is intersected twice and no futile root search
// is run on faces the ray passes by.
//
// The walk does not guess: near an edge or a vertex, at a grazing exit, with
// the camera inside the mesh, where hits of other surfaces lie within the
// group tolerance of an entry or an exit, or where a series does not
// converge, it gives up and the caller traces the ray by CollectHits and
// BuildSegments, which resolve those cases by counting. Both give the same
// segments where the walk succeeds (the same elements, the same ends up to
// the faces' round-off). No VTK includes.
#ifndef cqFaceWalk_h
#define cqFaceWalk_h

#include "cqFieldSeries.h"
#include "cqSegments.h"
#include "cqTraceScene.h"
#include "cqTypes.h"

#include <cstdint>
#include <vector>

namespace cq
{

/// An exit's face parameters must agree with the series' estimate this well
/// (else the polish went to another root).
constexpr double kWalkAgreement = 1e-3;
/// An exit whose ray direction makes less than this sine with the face is
/// grazing: left to the hits.
constexpr double kWalkMinSine = 1e-6;
/// A segment shorter than this many group tolerances is left to the hits
/// (a corner cut by the ray: its faces' hits are within a group).
constexpr double kWalkMinGroups = 100;
/// Newton on the face patch: at most this many iterations.
constexpr int kWalkPolishIterations = 12;
/// TraceRay walks meshes of at least this many elements: on smaller ones a ray
/// meets a handful of faces, which the face hits intersect in one traversal,
/// where the walk needs two boundary queries and a series per element
/// (one curved element at 487 x 473 took 26 % longer walked).
constexpr int64_t kWalkMinElements = 64;
/// At most this many elements per ray (a bound on the time, never reached on a
/// valid mesh: each step moves on by kWalkMinGroups group tolerances).
constexpr int64_t kWalkMaxSteps = int64_t(1) << 22;

/// What one walk did.
struct WalkStats
{
  int64_t Hits = 0;       ///< entries from the BVH and exits from the series
  int64_t Expansions = 0; ///< series expansions
};

/// The segments of the ray for s in [0, sEnd] (the same contract as
/// CollectHits + BuildSegments with the same groupTol and sEnd, without
/// culling). Returns false (segs unspecified) where the walk gives up; see
/// the file comment. Needs scene.ElementFaces and the boundary masks, and traces
/// the exact faces (not the paper's tessellations). curves (optional): per
/// segment, its parameter curve for FieldSeries (Order 0 where the exit took
/// several expansions or sEnd cut the segment).
bool WalkSegments(const TraceScene& scene, const Ray& ray, double groupTol,
  std::vector<RaySegment>& segs, double sEnd, WalkStats& stats,
  std::vector<SegmentCurve>* curves = nullptr);

} // namespace cq

#endif
