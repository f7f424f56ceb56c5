// SPDX-License-Identifier: BSD-3-Clause
#include "cqCameraRays.h"

#include <algorithm>
#include <cmath>

namespace cq
{

bool InvertMatrix4(const double m[16], double inverse[16])
{
  double a[4][8];
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      a[r][c] = m[4 * r + c];
      a[r][4 + c] = r == c ? 1.0 : 0.0;
    }
  }
  for (int c = 0; c < 4; ++c)
  {
    int pivot = c;
    for (int r = c + 1; r < 4; ++r)
    {
      if (std::abs(a[r][c]) > std::abs(a[pivot][c]))
      {
        pivot = r;
      }
    }
    if (!(std::abs(a[pivot][c]) > 1e-300) || !std::isfinite(a[pivot][c]))
    {
      return false;
    }
    std::swap(a[c], a[pivot]);
    const double inv = 1.0 / a[c][c];
    for (int k = 0; k < 8; ++k)
    {
      a[c][k] *= inv;
    }
    for (int r = 0; r < 4; ++r)
    {
      if (r != c && a[r][c] != 0)
      {
        const double f = a[r][c];
        for (int k = 0; k < 8; ++k)
        {
          a[r][k] -= f * a[c][k];
        }
      }
    }
  }
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      inverse[4 * r + c] = a[r][4 + c];
      if (!std::isfinite(inverse[4 * r + c]))
      {
        return false;
      }
    }
  }
  return true;
}

CameraRaysStatus MakeCameraRays(
  const double worldToClip[16], const double eyePlane[4], int w, int h, CameraRays& rays)
{
  CameraRaysStatus status;
  rays = CameraRays();
  rays.W = std::max(w, 1);
  rays.H = std::max(h, 1);
  for (int k = 0; k < 16; ++k)
  {
    if (!std::isfinite(worldToClip[k]))
    {
      status.Error = "the view-projection matrix is not finite";
      return status;
    }
  }
  double inv[16];
  if (!InvertMatrix4(worldToClip, inv))
  {
    status.Error = "the view-projection matrix is singular";
    return status;
  }
  // Column k of the clip-to-world matrix: the homogeneous world image of the
  // clip basis vector e_k.
  auto column = [&inv](int k, Vec3& xyz, double& wk)
  {
    xyz = Vec3(inv[k], inv[4 + k], inv[8 + k]);
    wk = inv[12 + k];
  };
  Vec3 c0, c1, c2, c3;
  double w0, w1, w2, w3;
  column(0, c0, w0);
  column(1, c1, w1);
  column(2, c2, w2);
  column(3, c3, w3);
  // Clip w depends on the world point only for a perspective (projective)
  // matrix; an affine one (bottom row 0 0 0 s) is a parallel projection.
  const double* b = worldToClip + 12;
  rays.Parallel = b[0] == 0 && b[1] == 0 && b[2] == 0;
  if (rays.Parallel)
  {
    // w is constant (w3); NDC z moves the point along c2 / w3.
    if (!(w3 != 0))
    {
      status.Error = "the view-projection matrix maps no point to finite NDC";
      return status;
    }
    const Vec3 d = (1.0 / w3) * c2;
    const double len = Norm(d);
    const Vec3 n(eyePlane[0], eyePlane[1], eyePlane[2]);
    const double nd = Dot(n, d);
    if (!(len > 0) || !(std::abs(nd) > 1e-12 * len * Norm(n)))
    {
      status.Error = "the rays are parallel to the eye plane";
      return status;
    }
    // The point of NDC (x, y, 0), then along d to eye-space z = 0: each term
    // affine in (x, y).
    auto toPlane = [&](const Vec3& p, double constant)
    { return p - ((Dot(n, p) + constant) / nd) * d; };
    const Vec3 p0 = (1.0 / w3) * c3, px = (1.0 / w3) * c0, py = (1.0 / w3) * c1;
    rays.Origin = toPlane(p0, eyePlane[3]);
    rays.OriginX = toPlane(px, 0.0);
    rays.OriginY = toPlane(py, 0.0);
    rays.Dir0 = (1.0 / len) * d;
    return status;
  }
  // The centre of projection: the world point whose clip x, y and w vanish.
  if (!(std::abs(w2) > 0))
  {
    status.Error = "the view-projection matrix has no finite centre of projection";
    return status;
  }
  const Vec3 centre = (1.0 / w2) * c2;
  // The ray of NDC (x, y) runs from the centre through the homogeneous point
  // x c0 + y c1 + c3 (NDC z = 0); as a direction, Q.xyz - Q.w centre, affine
  // in (x, y). Its sign: towards points in front, where Q.w has the sign it
  // has at the image centre.
  const double sign = w3 > 0 ? 1.0 : -1.0;
  if (!(std::abs(w3) > 0))
  {
    status.Error = "the centre of projection lies in the image's view plane";
    return status;
  }
  rays.Origin = centre;
  rays.Dir0 = sign * (c3 - w3 * centre);
  rays.DirX = sign * (c0 - w0 * centre);
  rays.DirY = sign * (c1 - w1 * centre);
  return status;
}

} // namespace cq
