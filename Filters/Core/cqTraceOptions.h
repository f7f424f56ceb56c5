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

struct TraceOptions
{
  TraceMethod Method = TraceMethod::Exact;
  /// Paper: sub-triangles per face edge (N = 20 is the paper's 400 triangles),
  /// in [kMinTessellationLevel, kMaxTessellationLevel].
  int TessellationLevel = 20;
  /// Paper / Sampled: distance between samples along the ray (world units, > 0).
  double SampleDistance = 0.01;
  /// Exact: absolute accuracy of the field fit along a segment, as a fraction of
  /// the field's range. 1e-7 of the range moves the integral by far less than
  /// 1e-3 even for peaks 1e-3 of the range wide with opacity slopes of 1e3.
  double FieldTolerance = 1e-7;
  /// Exact: absolute tolerance of a ray's RGB and alpha integral, shared out
  /// among its segments by length (so it bounds the whole ray, however many
  /// elements it crosses). 1e-4: the integrator's error control is
  /// conservative (measured errors 20-40x below the request on the paper's
  /// scenes), so 1e-4 delivers a few 1e-6, below the field fit's share on
  /// the paper's scenes; 1e-5 cost 7-13 % more time for no measured change.
  double IntegrationTolerance = 1e-4;
  /// A ray stops once its transmittance drops below this (its remaining
  /// contribution is then below it too).
  double TerminationTransmittance = 1e-6;
};

/// Statistics of one ray (summed by the caller for diagnostics).
struct TraceStats
{
  int64_t Hits = 0;
  int64_t Segments = 0;
  int64_t SkippedSegments = 0; ///< zero opacity over the element's field range
  int64_t FieldEvaluations = 0;
  int64_t FitFailures = 0; ///< fits that needed subdivision
};

} // namespace cq

#endif
