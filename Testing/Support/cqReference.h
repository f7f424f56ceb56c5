// SPDX-License-Identifier: BSD-3-Clause
// An independent reference for tests and the benchmark: point location by a
// BVH over element bounds plus exact inversion, and fine uniform marching of
// the emission-absorption integral. It shares nothing with the face-hit and
// segment code of cqRayTrace.h, so agreement between the two checks both.
// Cost: O(samples x candidate elements) per ray; meant for small images.
#ifndef cqReference_h
#define cqReference_h

#include "cqBVH.h"
#include "cqBVHOracles.h"
#include "cqElement.h"
#include "cqIntegrate.h"
#include "cqMesh.h"

#include <vector>

namespace cq
{

/// Point location over a mesh: BVH of the elements' control-point boxes
/// (which contain the elements, by the convex hull property).
struct PointLocator
{
  const Mesh* M = nullptr;
  BVH Elements;

  void Build(const Mesh& m)
  {
    this->M = &m;
    std::vector<Box3> boxes(static_cast<size_t>(m.NumElements()));
    for (int64_t e = 0; e < m.NumElements(); ++e)
    {
      boxes[e] = ElementBounds(m.Element(e));
    }
    this->Elements.Build(boxes, 4);
  }

  /// The element containing x (local coordinates) and its parameters, or -1.
  /// Among several (a point on a shared face), the one with the largest
  /// minimum barycentric weight wins, so the choice does not depend on order.
  int32_t Locate(const Vec3& x, Vec3& uvw) const
  {
    int32_t best = -1;
    double bestWeight = -1e300;
    Box3 q;
    q.Add(x);
    QueryBox(this->Elements, q,
      [&](uint32_t e)
      {
        const BezierTet tet = this->M->Element(e);
        const InverseResult r = LocateInElement(tet, x);
        if (r.Status != InverseStatus::Inside)
        {
          return;
        }
        const double w = MinWeight(r.Uvw);
        if (w > bestWeight)
        {
          bestWeight = w;
          best = static_cast<int32_t>(e);
          uvw = r.Uvw;
        }
      });
    return best;
  }
};

/// Marches the ray from s = 0 to sMax (ray units) with midpoint samples every
/// `step` (world units), opacity corrected per step (1 - (1 - a)^(step / u)).
/// Converges to the integral as O(step^2) away from discontinuities.
inline void MarchRay(const PointLocator& loc, const double* fieldCoeffs, const TransferFunction& tf,
  const Ray& ray, double sMax, double step, double rgba[4])
{
  rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
  const double len = Norm(ray.Direction);
  if (!(len > 0))
  {
    return;
  }
  const double ds = step / len;
  double T = 1;
  const int64_t n = static_cast<int64_t>(sMax / ds);
  for (int64_t k = 0; k < n; ++k)
  {
    const double s = (k + 0.5) * ds;
    Vec3 uvw;
    const int32_t e = loc.Locate(ray.Origin + s * ray.Direction, uvw);
    if (e < 0)
    {
      continue;
    }
    const double f = EvalScalar(fieldCoeffs + 10 * static_cast<int64_t>(e), uvw);
    const double a = std::min(1.0, std::max(0.0, tf.OpacityAt(f)));
    double c[3];
    tf.ColorAt(f, c);
    const double alpha = a >= 1 ? 1.0 : 1.0 - std::pow(1.0 - a, step / tf.UnitDistance);
    for (int q = 0; q < 3; ++q)
    {
      rgba[q] += T * alpha * c[q];
    }
    T *= 1.0 - alpha;
  }
  rgba[3] = 1.0 - T;
}

/// Distance along the ray (ray units) to where it leaves the locator's box.
inline double RayExtent(const PointLocator& loc, const Ray& ray)
{
  const std::vector<BVHNode>& nodes = loc.Elements.NodeArray();
  if (nodes.empty())
  {
    return 0;
  }
  const BVHBox& b = nodes[0].Box;
  double sFar = 0;
  const double lo[3] = { b.Min[0], b.Min[1], b.Min[2] };
  const double hi[3] = { b.Max[0], b.Max[1], b.Max[2] };
  for (int corner = 0; corner < 8; ++corner)
  {
    const Vec3 p(
      corner & 1 ? hi[0] : lo[0], corner & 2 ? hi[1] : lo[1], corner & 4 ? hi[2] : lo[2]);
    sFar = std::max(sFar, Dot(p - ray.Origin, ray.Direction) / Dot(ray.Direction, ray.Direction));
  }
  return sFar;
}

} // namespace cq

#endif
