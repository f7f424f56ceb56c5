// SPDX-License-Identifier: BSD-3-Clause
// A ray's light in pieces, for meshes split across processes: each process
// traces a ray through its own cells only and hands on what its runs of
// consecutive segments give (fragments) or, for the intensity projections,
// its running extreme and mean. Cells do not overlap, so the fragments of
// one ray from different processes are disjoint in the ray parameter:
// sorted by where they start and composited "over", they give the light of
// the whole ray (docs/design.md, "Distributed runs").
#ifndef cqRayFragments_h
#define cqRayFragments_h

#include "cqTraceOptions.h"
#include "cqTransferFunction.h"
#include "cqTypes.h"

#include <cstdint>

namespace cq
{

/// One run of consecutive segments of a ray (or, for iso surfaces, the
/// crossings in it): premultiplied colour and transmittance as if the ray
/// started there, so "over" composites runs in any grouping.
struct RayFragment
{
  double S = 0;     ///< ray parameter where the run starts
  float Depth = -1; ///< distance from the ray origin to its first hit, -1: none
  float RGB[3] = { 0, 0, 0 };
  float Transmittance = 1;
};

/// Front to back: rgba (premultiplied, rgba[3] = 1 - transmittance) and the
/// transmittance left, over `f`.
inline void CompositeFragment(double rgba[4], double& transmittance, const RayFragment& f)
{
  for (int k = 0; k < 3; ++k)
  {
    rgba[k] += transmittance * f.RGB[k];
  }
  transmittance *= f.Transmittance;
  rgba[3] = 1.0 - transmittance;
}

/// The running state of an intensity projection along part of a ray.
struct ProjectionState
{
  bool Any = false; ///< some segment with length > 0 was seen
  double Best = 0;  ///< Maximum / MinimumIntensity: the extreme so far
  double Sum = 0;   ///< AverageIntensity: integral of f over the length
  double Total = 0; ///< ... and the length
  double FirstHit = -1;
};

/// The state of the whole ray from two parts of it (any order).
void MergeProjection(BlendMode mode, ProjectionState& into, const ProjectionState& other);

/// The pixel of a projection: (a c(f*), a) with a = opacity(f*), f* the
/// extreme or the mean; zero when nothing was seen.
void FinishProjection(
  const TransferFunction& tf, BlendMode mode, const ProjectionState& state, double rgba[4]);

/// Length of the part of the ray origin + s direction, 0 <= s <= sMax,
/// inside the box (world units, |direction| counted): an upper bound of the
/// ray's length in any cells the box holds.
double ChordLength(const Box3& box, const Ray& ray, double sMax);

} // namespace cq

#endif
