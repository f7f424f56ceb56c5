// SPDX-License-Identifier: BSD-3-Clause
#include "cqSurfaceView.h"

#include "cqBasis.h"
#include "cqTetFace.h"

namespace cq
{

RayResult TraceSurface(
  const SurfaceInputs& in, const Ray& ray, const Ray& rayX, const Ray& rayY, double sMax)
{
  RayResult result;
  const double dirLen = Norm(ray.Direction);
  if (!(dirLen > 0))
  {
    return result;
  }
  const SurfaceHit h = FirstSurfaceHit(*in.Scene, *in.Boundary, ray, sMax);
  if (!h.Hit())
  {
    return result;
  }
  const Mesh& m = *in.Scene->M;
  double base[3] = { in.Color[0], in.Color[1], in.Color[2] };
  if (in.Field && in.Transfer)
  {
    const FaceSide& o = m.FaceOwner[h.Face];
    const double* c = in.Field + 10 * static_cast<int64_t>(o.Element);
    in.Transfer->ColorAt(EvalScalar(c, FaceParamToTet(o.LocalFace, h.U, h.V)), base);
  }
  double rgb[3];
  Shade(in.Light, base, h.Normal, (-1.0 / dirLen) * ray.Direction, rgb);
  if (in.Edges)
  {
    const double cover = EdgeCoverage(EdgeDistanceInPixels(m, h, ray, rayX, rayY), in.EdgeWidth);
    for (int k = 0; k < 3; ++k)
    {
      rgb[k] += cover * (in.EdgeColor[k] - rgb[k]);
    }
  }
  for (int k = 0; k < 3; ++k)
  {
    result.RGBA[k] = rgb[k];
  }
  result.RGBA[3] = 1;
  result.FirstHit = h.S * dirLen;
  return result;
}

} // namespace cq
