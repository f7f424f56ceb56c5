// SPDX-License-Identifier: BSD-3-Clause
// One ray through the mesh, front to back: its segments, the field along
// each, and the emission-absorption integral (docs/design.md, "The
// compositing contract"). The ray caster traces one per pixel.
#ifndef cqTraceRay_h
#define cqTraceRay_h

#include "cqCulling.h"
#include "cqFieldSeries.h"
#include "cqFieldTables.h"
#include "cqIntegrate.h"
#include "cqRayFragments.h"
#include "cqSegments.h"
#include "cqShading.h"
#include "cqTraceOptions.h"
#include "cqTraceScene.h"
#include "cqTypes.h"
#include "cqVolumeShading.h"

#include <vector>

namespace cq
{

/// How often TraceRay may halve a segment whose field does not fit one
/// polynomial, and the depth of its stack of pieces.
constexpr int kMaxSplitDepth = 12;
constexpr int kSplitStack = 32;

/// A piece of a segment waiting on TraceRay's split stack.
struct SegmentPiece
{
  RaySegment Seg;
  int Depth;
};

/// Per-ray scratch space (one per thread).
struct TraceScratch
{
  std::vector<RayHit> Hits;
  std::vector<RaySegment> Segments;
  /// Per segment, its parameter curve when the face walk found it (Order > 0).
  std::vector<SegmentCurve> Curves;
  SegmentPiece Pieces[kSplitStack]; // here, not on TraceRay's stack: its Vec3s zero on construction
  /// TraceInputs::CollectFragments: the ray's fragments, front to back.
  std::vector<RayFragment> Fragments;
};

/// What a trace reads: the scene, the field and its tables, the transfer
/// function, this render's culling and the options. Plain pointers into
/// tables owned by the caller, who keeps them alive during the trace.
struct TraceInputs
{
  const TraceScene* Scene = nullptr;
  const double* Field = nullptr;       ///< 10 Bezier coefficients per element
  const FieldTables* Tables = nullptr; ///< Bounds required, Derivatives optional
  double FieldScale = 1;               ///< the field's range: FieldTolerance is relative to it
  /// The smallest field tolerance worth asking for (field units): the
  /// rounding of the field's own values.
  double FieldFloor = 0;
  /// The transfer function's SensitivityToField; computed by TraceRay when
  /// HaveSensitivity is false (callers tracing many rays set it once).
  FieldSensitivity Sensitivity;
  bool HaveSensitivity = false;
  const TransferFunction* Transfer = nullptr;
  const CullMasks* Culling = nullptr; ///< optional: elements left out as empty space
  TraceOptions Options;
  /// Isosurface: the iso values, ascending and distinct. Light: the light of
  /// iso surfaces, and of Composite volumes when Shade is on.
  const double* IsoValues = nullptr;
  int NumberOfIsoValues = 0;
  Lighting Light;
  /// Composite (Exact): lit volumes (emission c D + S with the exact
  /// gradient normal) and the gradient opacity (optional; applied when
  /// Active, with or without Shade).
  bool Shade = false;
  const GradientOpacityFunction* GradientOpacity = nullptr;
  /// The intensity projections: how far one field unit can move the pixel,
  /// ProjectionSensitivity of the transfer function (computed by TraceRay
  /// when HaveSensitivity is false).
  double ProjectionSlope = 0;
  /// Optional: polled before every piece of every segment (one field fit and
  /// its integral, the trace's unit of bounded work); true stops the ray at
  /// once, with RayResult::Cancelled set. So a caller's abort waits for one
  /// piece, not for a whole ray.
  bool (*Cancel)(void* context) = nullptr;
  void* CancelContext = nullptr;
  /// Part of a mesh split across processes (cqRayFragments.h). Composite and
  /// Isosurface: the ray's light goes to TraceScratch::Fragments, one per
  /// run of consecutive segments, each composited from transmittance 1 (so
  /// early termination is per run); RayResult's RGBA and FirstHit are then
  /// left empty.
  /// The projections: RayResult::Projection holds the state to merge.
  bool CollectFragments = false;
  /// Optional: the ray's length in the mesh, for its share of MaximumError,
  /// is taken as its chord through this box (local frame) instead of the
  /// length of its visible segments: the same on every process, and an
  /// upper bound of the whole ray's, so the tolerances hold for the whole.
  const Box3* LengthBox = nullptr;
};

/// What one ray gives.
struct RayResult
{
  double RGBA[4] = { 0, 0, 0, 0 }; ///< premultiplied; RGBA[3] = 1 - transmittance
  /// Distance from the origin to the first segment (Isosurface: to the
  /// first crossing), -1: none.
  double FirstHit = -1;
  bool Cancelled = false; ///< TraceInputs::Cancel stopped the ray: RGBA is incomplete
  /// The projections with TraceInputs::CollectFragments: the state to merge.
  ProjectionState Projection;
};

/// The field tolerance (field units) of a ray whose visible segments add up
/// to totalLength: the FieldTolerance override times FieldScale, or the
/// field's share of MaximumError through the transfer function's
/// sensitivity; never below FieldFloor.
double FieldToleranceForRay(const TraceInputs& in, const FieldSensitivity& s, double totalLength);

/// The largest change of premultiplied RGBA per field unit when a pixel is
/// the transfer function at one field value (the intensity projections):
/// max |c'| + ColorScale max |a'| over the function's intervals.
double ProjectionSensitivity(const TransferFunction& tf);

/// Traces one ray front to back, up to the ray parameter sMax, as
/// Options.Blend says. Composite: segments of elements whose field bounds
/// map to zero opacity are skipped, and with the field's derivative bounds so
/// are segments that provably stay there. Isosurface: segments whose field
/// bounds hold no iso value are skipped, and the ray stops once the layers in
/// front leave a transmittance below TerminationTransmittance (at the first
/// opaque one). Maximum / MinimumIntensity: segments whose field bounds
/// cannot beat the extreme so far are skipped.
RayResult TraceRay(const TraceInputs& in, const Ray& ray, TraceScratch& scratch, TraceStats& stats,
  double sMax = 1e300);

} // namespace cq

#endif
