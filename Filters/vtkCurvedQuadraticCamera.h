// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticCamera.h
 * @brief   A vtkCamera's rays (docs/design.md, "The ray contract"), built
 *          from the one matrix VTK draws with, and the lengths of those rays
 *          to the points a depth buffer shows.
 */
#ifndef vtkCurvedQuadraticCamera_h
#define vtkCurvedQuadraticCamera_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "cqCameraRays.h"
#include "cqTypes.h"

#include <string>
#include <vector>

class vtkCamera;

namespace vtkCurvedQuadraticCamera
{
/**
 * The camera's world-to-clip matrix for images of aspect `aspect` (width /
 * height) as VTK draws geometry: GetProjectionTransformMatrix(aspect, -1, 1)
 * times GetModelViewTransformMatrix (view, user-view and model transforms;
 * the projection holds WindowCenter, ViewShear, UseHorizontalViewAngle, the
 * off-axis, explicit and user transforms), in the frame shifted by -shift:
 * the model-view matrix is composed with the translation by `shift` first,
 * so a mesh far from the origin (1e9) loses no more than the camera's own
 * rounding. `eyePlane` is row 2 of that model-view matrix: eye-space z as a
 * function of the point.
 */
CURVEDQUADRATICFILTERS_EXPORT void GetMatrices(vtkCamera* camera, double aspect,
  const cq::Vec3& shift, double worldToClip[16], double eyePlane[4]);

/**
 * False (with `error` saying why) for a camera that defines no view: a
 * position, focal point or view-up that is not finite, a position at the
 * focal point, a view-up parallel to the view direction, a view angle
 * outside (0, 180) or a parallel scale <= 0 (the last two unless the
 * projection is explicit).
 */
CURVEDQUADRATICFILTERS_EXPORT bool CheckCamera(vtkCamera* camera, std::string& error);

/**
 * The rays of a w x h image, origins shifted by -shift. Without a camera: the
 * box `bounds` seen whole from +z with a 30 degree view angle, view-up +y.
 * Errors (false, `error` set) for a degenerate camera: a position, focal
 * point or view-up that is not finite, a position at the focal point, a
 * view-up parallel to the view direction, a view angle outside (0, 180), a
 * parallel scale <= 0, or a projection that defines no rays.
 */
CURVEDQUADRATICFILTERS_EXPORT bool MakeRays(vtkCamera* camera, const double bounds[6], int w, int h,
  const cq::Vec3& shift, cq::CameraRays& rays, std::string& error);

/// The length a ray runs before it meets what a depth buffer holds: far
/// enough for any mesh and finite (the BVH's slab tests would turn an
/// infinity times zero into NaN).
constexpr float kNoGeometry = 3.4028234e38f;

/**
 * For every pixel of a w x h depth buffer (OpenGL window depth in [0, 1],
 * row-major, j = 0 the bottom row), the distance along the pixel's ray of
 * `camera` from its origin to the point the buffer shows there, unprojected
 * at the pixel centre; kNoGeometry where the buffer holds the cleared depth 1
 * or the point is not finite. False (with `error`) when the camera defines no
 * rays.
 */
CURVEDQUADRATICFILTERS_EXPORT bool RayLengthsFromDepth(vtkCamera* camera, int w, int h,
  const float* depth, std::vector<float>& lengths, std::string& error);
}

#endif
