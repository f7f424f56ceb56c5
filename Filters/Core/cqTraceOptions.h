// SPDX-License-Identifier: BSD-3-Clause
// What a trace is asked (method and accuracy) and what it reports (counts).
// The defaults here are the filters' defaults: they read them from here.
#ifndef cqTraceOptions_h
#define cqTraceOptions_h

#include <cstdint>

namespace cq
{

/// The range of TraceOptions::TessellationLevel (the paper's method): N x N
/// triangles per face.
constexpr int kMinTessellationLevel = 1;
constexpr int kMaxTessellationLevel = 1000;

/// The range of TraceOptions::MaximumError: below 1e-8 the field's and the
/// integrals' double round-off takes a visible share; above 0.1 a pixel could
/// be anything.
constexpr double kMinMaximumError = 1e-8;
constexpr double kMaxMaximumError = 1e-1;
/// How MaximumError is shared out: the integration's tolerance, the field
/// fits' error (through the transfer function's sensitivity, per ray), the
/// resampling of transfer functions that are not piecewise linear, and the
/// light left behind when a ray stops early. They add up to 1.
constexpr double kIntegrationShare = 0.5;
constexpr double kFieldShare = 0.4;
constexpr double kResampleShare = 0.05;
constexpr double kTerminationShare = 0.05;
/// Lit volumes (shading or a gradient opacity): the fits of the light along
/// each piece take this much of the field's share.
constexpr double kLightShare = 0.1;

/// How segments are found and integrated.
enum class TraceMethod : int
{
  /// Exact patch intersections (Newton to round-off), the exact field along
  /// each segment (polynomial fit to FieldTolerance through exact inversions)
  /// and the integral split at transfer-function breakpoints.
  Exact = 0,
  /// The paper (Wiley et al. 2004, sections 4-6): curved faces tessellated
  /// into N x N triangles, the parameter curve C(t) from ray tangents, the
  /// quadratic functional fit C^c(t) of eq. 13, uniform samples.
  Paper = 1,
  /// Exact segments and field, uniformly sampled like VTK's volume mappers.
  Sampled = 2,
};

/// What a ray gives, with vtkVolumeMapper's BlendModes values.
enum class BlendMode : int
{
  /// The emission-absorption integral (docs/design.md, "The compositing contract").
  Composite = 0,
  /// The colour and opacity at the field's largest, smallest or mean value
  /// along the ray's length in the mesh: RGBA = (a c(f*), a), a = opacity(f*).
  MaximumIntensity = 1,
  MinimumIntensity = 2,
  AverageIntensity = 3,
  /// Every crossing of an iso value c, front to back, an opaque layer of
  /// opacity a(c) and shaded colour c(c) each.
  Isosurface = 5,
};

struct TraceOptions
{
  TraceMethod Method = TraceMethod::Exact;
  BlendMode Blend = BlendMode::Composite;
  /// Paper: sub-triangles per face edge (N = 20 is the paper's 400 triangles),
  /// in [kMinTessellationLevel, kMaxTessellationLevel].
  int TessellationLevel = 20;
  /// Paper / Sampled: distance between samples along the ray (world units, > 0).
  double SampleDistance = 0.01;
  /// Exact: the bound on every pixel's premultiplied RGBA error against the
  /// compositing contract's integral, in [kMinMaximumError, kMaxMaximumError].
  /// It is shared out (kIntegrationShare, kFieldShare, kResampleShare,
  /// kTerminationShare) into the tolerances below when they are 0. 1e-3 is a
  /// quarter of an 8-bit level.
  double MaximumError = 1e-3;
  /// Exact, expert override (0, the default: derived from MaximumError per
  /// ray, see FieldToleranceForRay): absolute accuracy of the field fit
  /// along a segment, as a fraction of the field's range.
  double FieldTolerance = 0;
  /// Exact, expert override (0, the default: kIntegrationShare x
  /// MaximumError): absolute tolerance of a ray's RGB and alpha integral,
  /// shared out among its segments by length (so it bounds the whole ray,
  /// however many elements it crosses).
  double IntegrationTolerance = 0;
  /// A ray stops once its transmittance drops below this (its remaining
  /// contribution is then below it too).
  double TerminationTransmittance = 1e-6;
  /// Exact: segments by walking from face to face (cqFaceWalk.h), the rays
  /// it cannot vouch for by every face hit; false: every ray by its face hits
  /// (the reference path: the same segments up to the faces' round-off).
  bool FaceWalk = true;
};

/// The integration tolerance a trace uses: the override, or its share of
/// MaximumError.
inline double IntegrationToleranceOf(const TraceOptions& o)
{
  return o.IntegrationTolerance > 0 ? o.IntegrationTolerance : kIntegrationShare * o.MaximumError;
}

/// Statistics of one ray (summed by the caller for diagnostics).
struct TraceStats
{
  int64_t Hits = 0;
  int64_t Segments = 0;
  int64_t SkippedSegments = 0; ///< zero opacity over the element's field range
  int64_t FieldEvaluations = 0;
  int64_t FitFailures = 0;   ///< fits that needed subdivision
  int64_t WalkFallbacks = 0; ///< rays the face walk left to the face hits
};

} // namespace cq

#endif
