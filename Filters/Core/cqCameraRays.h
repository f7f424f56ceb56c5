// SPDX-License-Identifier: BSD-3-Clause
// The rays of an image, all from one matrix (docs/design.md, "The ray
// contract"): the ray of a pixel is the line of points that the world-to-clip
// matrix maps to the pixel centre's NDC (x, y), pointing from the near plane
// (NDC z = -1) to the far one. Perspective rays start at the centre of
// projection; parallel rays where their line meets the eye plane (eye-space
// z = 0). Both origin and direction are affine in (x, y), so a pixel costs a
// few multiply-adds.
#ifndef cqCameraRays_h
#define cqCameraRays_h

#include "cqTypes.h"

namespace cq
{

struct CameraRays
{
  bool Parallel = false;
  /// Origin = Origin + x OriginX + y OriginY (OriginX, OriginY zero for
  /// perspective rays, which all start at the centre of projection).
  Vec3 Origin, OriginX, OriginY;
  /// Direction = Dir0 + x DirX + y DirY, normalised per pixel (parallel: Dir0,
  /// of unit length, for every pixel).
  Vec3 Dir0, DirX, DirY;
  int W = 1, H = 1;

  /// NDC of the centre of pixel (i, j) (j = 0 the bottom row).
  double NdcX(int i) const { return (i + 0.5) / this->W * 2 - 1; }
  double NdcY(int j) const { return (j + 0.5) / this->H * 2 - 1; }

  Ray PixelRay(int i, int j) const
  {
    const double x = this->NdcX(i), y = this->NdcY(j);
    Ray r;
    if (this->Parallel)
    {
      r.Origin = this->Origin + x * this->OriginX + y * this->OriginY;
      r.Direction = this->Dir0;
    }
    else
    {
      r.Origin = this->Origin;
      r.Direction = Normalized(this->Dir0 + x * this->DirX + y * this->DirY);
    }
    return r;
  }
};

/// Why MakeCameraRays refused (nullptr: it did not).
struct CameraRaysStatus
{
  const char* Error = nullptr;
  bool Ok() const { return !this->Error; }
};

/// The rays of a w x h image, in the frame `worldToClip` maps from (for the
/// ray caster the mesh-local one: the caller composes the shift into the
/// matrix before the large translations can cancel). worldToClip: row-major
/// 4x4 (VTK's vtkMatrix4x4 element order), the composite of projection and
/// view (and model) transforms. eyePlane: (a, b, c, d) with eye-space z =
/// a x + b y + c z + d, row 2 of the world-to-eye matrix; it places parallel
/// rays' origins (unused for perspective ones). Refuses a singular or
/// non-finite matrix, a centre of projection in the image's view plane (a
/// degenerate projective matrix) and an eye plane parallel to parallel rays.
CameraRaysStatus MakeCameraRays(
  const double worldToClip[16], const double eyePlane[4], int w, int h, CameraRays& rays);

/// The inverse of a row-major 4x4 matrix by Gauss-Jordan elimination with
/// partial pivoting; false when singular (a pivot below 1e-300 or not finite).
bool InvertMatrix4(const double m[16], double inverse[16]);

} // namespace cq

#endif
