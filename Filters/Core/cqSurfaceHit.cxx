// SPDX-License-Identifier: BSD-3-Clause
#include "cqSurfaceHit.h"

#include "cqFlatTriangle.h"
#include "cqIntersectPatch.h"
#include "cqPatch.h"

#include <cmath>
#include <limits>

namespace cq
{

BoundaryMasks MakeBoundaryMasks(const TraceScene& scene, const uint8_t* excluded)
{
  BoundaryMasks masks;
  const Mesh& m = *scene.M;
  const int64_t nf = m.NumFaces();
  masks.Face.resize(static_cast<size_t>(nf));
  for (int64_t f = 0; f < nf; ++f)
  {
    masks.Face[f] = m.FaceOther[f].Element < 0 && !(excluded && excluded[f]) ? 1 : 0;
  }
  scene.Faces.MarkNodes(masks.Face.data(), masks.Node);
  return masks;
}

SurfaceHit FirstSurfaceHit(
  const TraceScene& scene, const BoundaryMasks& masks, const Ray& ray, double sMax)
{
  SurfaceHit best;
  const Mesh& m = *scene.M;
  const WatertightRay wray = MakeWatertightRay(ray);
  const PatchRay pray = MakePatchRay(ray);
  PatchHit ph[kMaxPatchHits];
  double sBest = sMax;
  scene.Faces.Traverse(
    ray, 0.0, sMax,
    [&](uint32_t f, double, double) -> double
    {
      const BezierTri patch = m.FacePatch(f);
      int n = 0;
      if (scene.FaceAffine[f])
      {
        n = IntersectFlatTriangle(wray, patch.P[0], patch.P[1], patch.P[2], 0.0, sBest, ph[0]);
      }
      else
      {
        n = IntersectPatch(patch, pray, 0.0, sBest, ph, nullptr, true);
      }
      for (int k = 0; k < n; ++k)
      {
        // Ties (a ray through an edge meets both faces at one s): the lower
        // face id, so the pick does not depend on the traversal order. The
        // first hit is taken even at s == sMax: the range is closed.
        if (!best.Hit() || ph[k].S < sBest ||
          (ph[k].S == sBest && static_cast<int32_t>(f) < best.Face))
        {
          sBest = ph[k].S;
          best.S = ph[k].S;
          best.Face = static_cast<int32_t>(f);
          best.U = ph[k].U;
          best.V = ph[k].V;
        }
      }
      return sBest;
    },
    masks.Face.data(), masks.Node.data());
  if (best.Hit())
  {
    best.Normal = Normalized(PatchNormal(m.FacePatch(best.Face), best.U, best.V));
  }
  return best;
}

double EdgeDistanceInPixels(
  const Mesh& m, const SurfaceHit& h, const Ray& ray, const Ray& rayX, const Ray& rayY)
{
  const BezierTri patch = m.FacePatch(h.Face);
  Vec3 dS, dT;
  PatchDerivs(patch, h.U, h.V, dS, dT);
  const Vec3 x = ray.Origin + h.S * ray.Direction;
  const Vec3 n = Cross(dS, dT);
  // Where a neighbouring ray meets the tangent plane, in (s, t): solve
  // [dS dT] (ds, dt) = dx in the least-squares sense (2 x 2 normal equations).
  const double a = Dot(dS, dS), b = Dot(dS, dT), c = Dot(dT, dT);
  const double det = a * c - b * b;
  if (!(det > 0))
  {
    return std::numeric_limits<double>::infinity();
  }
  double dParam[2][2]; // [pixel direction][s or t]
  const Ray* next[2] = { &rayX, &rayY };
  for (int k = 0; k < 2; ++k)
  {
    const double dn = Dot(n, next[k]->Direction);
    if (dn == 0)
    {
      return std::numeric_limits<double>::infinity();
    }
    const double sk = Dot(n, x - next[k]->Origin) / dn;
    const Vec3 dx = next[k]->Origin + sk * next[k]->Direction - x;
    const double ps = Dot(dS, dx), pt = Dot(dT, dx);
    dParam[k][0] = (c * ps - b * pt) / det;
    dParam[k][1] = (a * pt - b * ps) / det;
  }
  // m0 = 1 - s - t, m1 = s, m2 = t and their changes per pixel.
  const double w[3] = { 1.0 - h.U - h.V, h.U, h.V };
  double d = std::numeric_limits<double>::infinity();
  for (int e = 0; e < 3; ++e)
  {
    double gx, gy;
    if (e == 0)
    {
      gx = -dParam[0][0] - dParam[0][1];
      gy = -dParam[1][0] - dParam[1][1];
    }
    else
    {
      gx = dParam[0][e - 1];
      gy = dParam[1][e - 1];
    }
    const double g = std::sqrt(gx * gx + gy * gy);
    if (g > 0 && std::isfinite(g))
    {
      d = std::min(d, std::max(0.0, w[e]) / g);
    }
  }
  return d;
}

} // namespace cq
