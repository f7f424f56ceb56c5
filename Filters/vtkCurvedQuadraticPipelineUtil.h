// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticPipelineUtil.h
 * @brief   Glue shared by the ray caster, the cutter and the volume mapper:
 *          mesh and field intake with VTK error reporting, transfer functions
 *          copied out of a vtkVolumeProperty, and the camera's rays.
 */
#ifndef vtkCurvedQuadraticPipelineUtil_h
#define vtkCurvedQuadraticPipelineUtil_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "cqIntegrate.h"
#include "cqRayTrace.h"
#include "cqTypes.h"

#include "vtkType.h"

#include <string>

class vtkAbstractArray;
class vtkAlgorithm;
class vtkCamera;
class vtkInformationVector;
class vtkUnstructuredGrid;
class vtkVolumeProperty;
class vtkCurvedQuadraticIntake;

namespace vtkCurvedQuadraticPipelineUtil
{
/// A cq::BuildContext for `alg`'s kernel loops: per-element loops in chunks of
/// 16384 through vtkSMPTools, `alg`'s progress between chunks (the loop's
/// fractions mapped to [lo, hi]) and its AbortExecute flag checked there.
CURVEDQUADRATICFILTERS_EXPORT cq::BuildContext MakeBuildContext(
  vtkAlgorithm* alg, double lo, double hi);

/// Share of a filter's progress that a mesh and BVH build reports, when one
/// happens in the update ([0, kBuildProgressShare]); the work after it then
/// reports in [kBuildProgressShare, 1] (BuildProgressOffset).
constexpr double kBuildProgressShare = 0.25;

/**
 * Brings the mesh tables (`intake`) and the face BVH (`scene`) up to date with
 * `input`, reporting errors with vtkErrorMacro and the intake's warnings (once
 * per rebuild) with vtkWarningMacro on `alg`. The BVH is rebuilt only when the
 * mesh changed; `builds` counts the rebuilds. A build runs its per-element
 * loops through vtkSMPTools, reports progress on `alg` and stops within a
 * chunk (~25 ms) or a BVH node once `alg`'s AbortExecute is set. Returns false
 * (scene invalid) when the mesh cannot be used, or when the build was aborted
 * (then without an error message: the caller returns 1 with an empty output).
 * `progress0`: where the filter's progress goes on from, kBuildProgressShare
 * after a build, else 0.
 */
CURVEDQUADRATICFILTERS_EXPORT bool UpdateScene(vtkAlgorithm* alg, vtkCurvedQuadraticIntake& intake,
  vtkUnstructuredGrid* input, bool skipUnsupported, bool skipInvalid, cq::TraceScene& scene,
  bool& sceneValid, vtkIdType& builds, double& progress0);

/**
 * The scalar chosen as input array 0 of `alg` (`array`, found with
 * GetInputAbstractArrayToProcess, and its association) into the intake's
 * Bezier field. A missing, non-numeric or empty array is an error.
 */
CURVEDQUADRATICFILTERS_EXPORT bool UpdateField(vtkAlgorithm* alg,
  vtkCurvedQuadraticIntake& intake, vtkAbstractArray* array, int association, int vectorMode,
  int component);

/**
 * Component 0 of `property` as piecewise-linear tables. Without a property:
 * a gray ramp over `range`, opacity 0 to 1, unit distance diagonal / 10.
 */
CURVEDQUADRATICFILTERS_EXPORT bool ConvertTransferFunction(vtkVolumeProperty* property,
  const double range[2], double diagonal, cq::TransferFunction& tf, std::string& error);

/// The rays of DESIGN.md's contract, in a frame shifted by -origin.
struct CameraRays
{
  cq::Vec3 Position, Forward, Right, Up;
  bool Parallel = false;
  double TanHalf = 0, Scale = 0, Aspect = 1;
  int W = 1, H = 1;

  cq::Ray PixelRay(int i, int j) const
  {
    const double x = (i + 0.5) / this->W * 2 - 1;
    const double y = (j + 0.5) / this->H * 2 - 1;
    cq::Ray r;
    if (this->Parallel)
    {
      r.Origin = this->Position + (x * this->Scale * this->Aspect) * this->Right +
        (y * this->Scale) * this->Up;
      r.Direction = this->Forward;
    }
    else
    {
      r.Origin = this->Position;
      r.Direction = cq::Normalized(this->Forward + (x * this->TanHalf * this->Aspect) * this->Right +
        (y * this->TanHalf) * this->Up);
    }
    return r;
  }
};

/**
 * Camera frame for a W x H image. Without a camera: the bounds seen whole
 * from +z with a 30 degree view angle. Errors for a degenerate camera.
 */
/// The camera settings SetupCamera does not apply (the rays are always those
/// of a centred, square-pixel frustum): their names, comma-separated, or "".
CURVEDQUADRATICFILTERS_EXPORT std::string IgnoredCameraSettings(vtkCamera* camera);
/// mesh.NodeBounds as VTK bounds (xmin, xmax, ymin, ymax, zmin, zmax).
CURVEDQUADRATICFILTERS_EXPORT void MeshBounds(const cq::Mesh& mesh, double bounds[6]);

CURVEDQUADRATICFILTERS_EXPORT bool SetupCamera(vtkCamera* camera, const double bounds[6], int w,
  int h, const cq::Vec3& origin, CameraRays& rays, std::string& error);
}

#endif
