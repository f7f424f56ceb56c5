// SPDX-License-Identifier: BSD-3-Clause
#include "cqRayFragments.h"

#include <algorithm>
#include <cmath>

namespace cq
{

void MergeProjection(BlendMode mode, ProjectionState& into, const ProjectionState& other)
{
  if (other.FirstHit >= 0 && (into.FirstHit < 0 || other.FirstHit < into.FirstHit))
  {
    into.FirstHit = other.FirstHit;
  }
  if (!other.Any)
  {
    return;
  }
  if (!into.Any)
  {
    into.Best = other.Best;
  }
  else if (mode == BlendMode::MaximumIntensity)
  {
    into.Best = std::max(into.Best, other.Best);
  }
  else if (mode == BlendMode::MinimumIntensity)
  {
    into.Best = std::min(into.Best, other.Best);
  }
  into.Sum += other.Sum;
  into.Total += other.Total;
  into.Any = true;
}

void FinishProjection(
  const TransferFunction& tf, BlendMode mode, const ProjectionState& state, double rgba[4])
{
  rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
  if (!state.Any)
  {
    return;
  }
  const double f = mode == BlendMode::AverageIntensity ? state.Sum / state.Total : state.Best;
  const double a = std::min(1.0, std::max(0.0, tf.OpacityAt(f)));
  double rgb[3];
  tf.ColorAt(f, rgb);
  for (int c = 0; c < 3; ++c)
  {
    rgba[c] = a * rgb[c];
  }
  rgba[3] = a;
}

double ChordLength(const Box3& box, const Ray& ray, double sMax)
{
  // Slabs; a direction component of 0 keeps the slab only if the origin is in it.
  double s0 = 0, s1 = sMax;
  for (int i = 0; i < 3; ++i)
  {
    const double o = ray.Origin[i], d = ray.Direction[i];
    if (d == 0)
    {
      if (o < box.Min[i] || o > box.Max[i])
      {
        return 0;
      }
      continue;
    }
    double a = (box.Min[i] - o) / d, b = (box.Max[i] - o) / d;
    if (a > b)
    {
      std::swap(a, b);
    }
    s0 = std::max(s0, a);
    s1 = std::min(s1, b);
  }
  return s1 > s0 ? (s1 - s0) * Norm(ray.Direction) : 0.0;
}

} // namespace cq
