// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticCamera.h"

#include "vtkCamera.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"

#include <algorithm>
#include <cmath>

namespace vtkCurvedQuadraticCamera
{
void GetMatrices(vtkCamera* camera, double aspect, const cq::Vec3& shift, double worldToClip[16],
  double eyePlane[4])
{
  // Where the camera's own frame allows it, the shift moves the camera instead
  // (position and focal point minus shift, both near the mesh, so nearly
  // exact): its view matrix is then computed with small translations. At 1e9
  // from the origin VTK's own -R * position rounds to ~2e-7, 7x the rounding
  // of the position itself. Off-axis screens and model transforms live in
  // the unshifted frame: there the translation is composed into the matrix.
  vtkNew<vtkCamera> moved;
  cq::Vec3 rest = shift;
  vtkMatrix4x4* model = camera->GetModelTransformMatrix();
  if ((shift.x != 0 || shift.y != 0 || shift.z != 0) && !camera->GetUseOffAxisProjection() &&
    (!model || model->IsIdentity()))
  {
    moved->DeepCopy(camera);
    double p[3], f[3];
    camera->GetPosition(p);
    camera->GetFocalPoint(f);
    moved->SetPosition(p[0] - shift.x, p[1] - shift.y, p[2] - shift.z);
    moved->SetFocalPoint(f[0] - shift.x, f[1] - shift.y, f[2] - shift.z);
    moved->SetViewUp(camera->GetViewUp());
    camera = moved;
    rest = cq::Vec3();
  }
  double modelView[16];
  std::copy_n(camera->GetModelViewTransformMatrix()->GetData(), 16, modelView);
  for (int r = 0; r < 4; ++r)
  {
    double* row = modelView + 4 * r;
    row[3] += row[0] * rest.x + row[1] * rest.y + row[2] * rest.z;
  }
  vtkMatrix4x4::Multiply4x4(
    camera->GetProjectionTransformMatrix(aspect, -1, 1)->GetData(), modelView, worldToClip);
  std::copy_n(modelView + 8, 4, eyePlane);
}

// The checks VTK's camera does not make: it moves a focal point that equals
// the position and accepts a view-up along the view direction, both of which
// leave no frame to look through.
bool CheckCamera(vtkCamera* camera, std::string& error)
{
  double p[3], f[3], u[3];
  camera->GetPosition(p);
  camera->GetFocalPoint(f);
  camera->GetViewUp(u);
  const cq::Vec3 pos(p[0], p[1], p[2]), focal(f[0], f[1], f[2]), viewUp(u[0], u[1], u[2]);
  if (!std::isfinite(cq::Norm(pos) + cq::Norm(focal) + cq::Norm(viewUp)))
  {
    error = "the position, focal point or view-up is not finite";
    return false;
  }
  const cq::Vec3 dir = focal - pos;
  const double dist = cq::Norm(dir);
  if (!(dist > 0))
  {
    error = "the position equals the focal point (no view direction)";
    return false;
  }
  const cq::Vec3 right = cq::Cross((1.0 / dist) * dir, viewUp);
  if (!(cq::Norm(right) > 1e-12 * cq::Norm(viewUp)) || !std::isfinite(cq::Norm(right)))
  {
    error = "the view-up is parallel to the view direction (or zero)";
    return false;
  }
  if (camera->GetUseExplicitProjectionTransformMatrix())
  {
    return true; // angle and scale are not used
  }
  if (camera->GetParallelProjection())
  {
    const double scale = camera->GetParallelScale();
    if (!(scale > 0) || !std::isfinite(scale))
    {
      error = "the parallel scale (" + std::to_string(scale) + ") is not positive";
      return false;
    }
  }
  else
  {
    const double angle = camera->GetViewAngle();
    if (!(angle > 0 && angle < 180))
    {
      error = "the view angle (" + std::to_string(angle) + " degrees) is outside (0, 180)";
      return false;
    }
  }
  return true;
}

namespace
{
// The default view: the bounds seen whole from +z, 30 degrees.
void DefaultCamera(const double bounds[6], vtkCamera* camera)
{
  const double angle = 30.0;
  const cq::Vec3 c(
    0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]), 0.5 * (bounds[4] + bounds[5]));
  const double r = 0.5 *
    std::sqrt((bounds[1] - bounds[0]) * (bounds[1] - bounds[0]) +
      (bounds[3] - bounds[2]) * (bounds[3] - bounds[2]) +
      (bounds[5] - bounds[4]) * (bounds[5] - bounds[4]));
  const double d = (r > 0 ? r : 1.0) / std::sin(vtkMath::RadiansFromDegrees(angle) / 2);
  camera->SetFocalPoint(c.x, c.y, c.z);
  camera->SetPosition(c.x, c.y, c.z + d);
  camera->SetViewUp(0, 1, 0);
  camera->SetViewAngle(angle);
}
}

bool MakeRays(vtkCamera* camera, const double bounds[6], int w, int h, const cq::Vec3& shift,
  cq::CameraRays& rays, std::string& error)
{
  vtkNew<vtkCamera> fallback;
  if (!camera)
  {
    DefaultCamera(bounds, fallback);
    camera = fallback;
  }
  if (!CheckCamera(camera, error))
  {
    return false;
  }
  double worldToClip[16], eyePlane[4];
  GetMatrices(camera, static_cast<double>(w) / h, shift, worldToClip, eyePlane);
  const cq::CameraRaysStatus status = cq::MakeCameraRays(worldToClip, eyePlane, w, h, rays);
  if (!status.Ok())
  {
    error = status.Error;
    return false;
  }
  return true;
}

bool RayLengthsFromDepth(vtkCamera* camera, int w, int h, const float* depth,
  std::vector<float>& lengths, std::string& error)
{
  const double none[6] = { 0, 1, 0, 1, 0, 1 };
  cq::CameraRays rays;
  if (!MakeRays(camera, none, w, h, cq::Vec3(), rays, error))
  {
    return false;
  }
  double worldToClip[16], eyePlane[4], clipToWorld[16];
  GetMatrices(camera, static_cast<double>(w) / h, cq::Vec3(), worldToClip, eyePlane);
  if (!cq::InvertMatrix4(worldToClip, clipToWorld))
  {
    error = "the view-projection matrix is singular";
    return false;
  }
  lengths.assign(static_cast<size_t>(w) * h, kNoGeometry);
  for (int j = 0; j < h; ++j)
  {
    for (int i = 0; i < w; ++i)
    {
      const size_t pix = static_cast<size_t>(j) * w + i;
      const float z = depth[pix];
      if (!(z < 1.0f))
      {
        continue; // the cleared depth: nothing drawn here
      }
      const double ndc[4] = { rays.NdcX(i), rays.NdcY(j), 2.0 * z - 1.0, 1.0 };
      double q[4];
      vtkMatrix4x4::MultiplyPoint(clipToWorld, ndc, q);
      if (!(q[3] != 0) || !std::isfinite(q[3]))
      {
        continue;
      }
      const cq::Ray r = rays.PixelRay(i, j);
      const cq::Vec3 p(q[0] / q[3], q[1] / q[3], q[2] / q[3]);
      const double s = cq::Dot(p - r.Origin, r.Direction);
      if (std::isfinite(s))
      {
        lengths[pix] = static_cast<float>(std::min<double>(kNoGeometry, std::max(0.0, s)));
      }
    }
  }
  return true;
}
}
