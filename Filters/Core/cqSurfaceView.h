// SPDX-License-Identifier: BSD-3-Clause
// One pixel of the surface view: the first hit on the mesh's exact curved
// boundary, lit with the patch's exact normal, coloured by the field there
// (or one colour), with the element edges drawn at a width in pixels.
#ifndef cqSurfaceView_h
#define cqSurfaceView_h

#include "cqShading.h"
#include "cqSurfaceHit.h"
#include "cqTraceRay.h"
#include "cqTransferFunction.h"

namespace cq
{

/// What a surface pixel reads (plain pointers into tables the caller owns).
struct SurfaceInputs
{
  const TraceScene* Scene = nullptr;
  const BoundaryMasks* Boundary = nullptr;
  /// Optional (both or neither): 10 Bezier coefficients per element and the
  /// colour transfer function they go through; else Color.
  const double* Field = nullptr;
  const TransferFunction* Transfer = nullptr;
  double Color[3] = { 1, 1, 1 };
  Lighting Light;
  /// Edges: drawn where the distance to a face edge is within EdgeWidth / 2
  /// pixels (EdgeWidth > 0), anti-aliased over one pixel.
  bool Edges = false;
  double EdgeWidth = 1;
  double EdgeColor[3] = { 0, 0, 0 };
};

/// The pixel whose ray is `ray` (rayX, rayY: the rays of the pixels to its
/// right and above, for the edges' width in pixels), up to the ray parameter
/// sMax. Opaque where the ray hits the surface: RGBA = (shaded colour, 1),
/// FirstHit its distance; else all 0 and -1. Only the boundary faces are
/// intersected, nearest first, and nothing behind the first hit.
RayResult TraceSurface(
  const SurfaceInputs& in, const Ray& ray, const Ray& rayX, const Ray& rayY, double sMax = 1e300);

} // namespace cq

#endif
