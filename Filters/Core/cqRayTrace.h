// SPDX-License-Identifier: BSD-3-Clause
// Tracing rays through a mesh of curved quadratic tetrahedra, the parts in
// the order a ray meets them:
//   cqTraceScene.h        the per-mesh BVH over the faces and the face kinds
//   cqFieldTables.h       per-element bounds of the field and its derivatives
//   cqCulling.h           one render's masks of the elements it can see
//   cqSegments.h          face hits of a ray and the segments they bound
//   cqParameterCurve.h    a segment's curve in the element's parameter space
//   cqFieldAlongSegment.h the field along a segment as a polynomial
//   cqIntegrate.h         the emission-absorption integral of a segment
//   cqVolumeShading.h     lit volumes: the exact gradient along a segment piece
//   cqIsoSurface.h        iso crossings along a segment, on the exact field
//   cqFieldExtrema.h      a segment's field extrema and mean (the projections)
//   cqTraceRay.h          all of it for one ray (the ray caster's pixel)
//   cqSurfaceView.h       a surface pixel: the first boundary hit, lit, with edges
#ifndef cqRayTrace_h
#define cqRayTrace_h

#include "cqCulling.h"
#include "cqFieldAlongSegment.h"
#include "cqFieldExtrema.h"
#include "cqFieldTables.h"
#include "cqIsoSurface.h"
#include "cqParameterCurve.h"
#include "cqSegments.h"
#include "cqSurfaceView.h"
#include "cqTraceOptions.h"
#include "cqTraceRay.h"
#include "cqTraceScene.h"
#include "cqVolumeShading.h"

#endif
