// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticPipelineUtil.h"

#include "vtkCurvedQuadraticIntake.h"

#include "vtkAbstractArray.h"
#include "vtkAlgorithm.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkDataObject.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cmath>

namespace vtkCurvedQuadraticPipelineUtil
{
cq::BuildContext MakeBuildContext(vtkAlgorithm* alg, double lo, double hi)
{
  cq::BuildContext ctx;
  ctx.Report = [alg, lo, hi](double done)
  {
    alg->UpdateProgress(lo + (hi - lo) * done);
    return !alg->GetAbortExecute();
  };
  ctx.For = [alg, lo, hi](int64_t n, const cq::BuildContext::Body& body, double a, double b)
  {
    // 16384 elements: ~25 ms of validity proofs on two threads, the longest an
    // abort waits here.
    constexpr int64_t kChunk = 16384;
    for (int64_t j = 0; j < n; j += kChunk)
    {
      if (alg->GetAbortExecute())
      {
        return false;
      }
      const int64_t e = std::min(n, j + kChunk);
      vtkSMPTools::For(j, e, 256, [&](vtkIdType b0, vtkIdType b1) { body(b0, b1); });
      alg->UpdateProgress(lo + (hi - lo) * (a + (b - a) * static_cast<double>(e) / n));
    }
    return !alg->GetAbortExecute();
  };
  return ctx;
}

bool UpdateScene(vtkAlgorithm* alg, vtkCurvedQuadraticIntake& intake, vtkUnstructuredGrid* input,
  bool skipUnsupported, bool skipInvalid, cq::TraceScene& scene, bool& sceneValid,
  vtkIdType& builds, double& progress0)
{
  progress0 = 0.0;
  if (!input)
  {
    vtkErrorWithObjectMacro(alg, "No input: connect a vtkUnstructuredGrid to port 0");
    sceneValid = false;
    return false;
  }
  cq::MeshOptions opt;
  opt.SkipUnsupportedCells = skipUnsupported;
  opt.SkipInvalidCells = skipInvalid;
  std::string error;
  std::vector<std::string> warnings;
  bool rebuilt = false;
  // Mesh tables, then the BVH: about half of a build each (1.31 M twisted tets).
  cq::BuildContext meshCtx = MakeBuildContext(alg, 0.0, 0.5 * kBuildProgressShare);
  const bool ok = intake.UpdateMesh(input, opt, error, warnings, &rebuilt, &meshCtx);
  if (meshCtx.Cancelled)
  {
    sceneValid = false;
    return false;
  }
  if (rebuilt)
  {
    sceneValid = false;
    for (const std::string& w : warnings)
    {
      vtkWarningWithObjectMacro(alg, "Input mesh: " << w);
    }
  }
  if (!ok)
  {
    vtkErrorWithObjectMacro(alg, "Input mesh: " << error);
    sceneValid = false;
    return false;
  }
  if (!sceneValid)
  {
    cq::BuildContext sceneCtx =
      MakeBuildContext(alg, 0.5 * kBuildProgressShare, kBuildProgressShare);
    if (!cq::BuildTraceScene(intake.GetMesh(), scene, &sceneCtx))
    {
      return false; // aborted; sceneValid stays false
    }
    sceneValid = true;
    ++builds;
    progress0 = kBuildProgressShare;
  }
  return true;
}

bool UpdateField(vtkAlgorithm* alg, vtkCurvedQuadraticIntake& intake, vtkAbstractArray* abstract,
  int association, int vectorMode, int component)
{
  if (!abstract)
  {
    vtkInformation* info = alg->GetInputArrayInformation(0);
    const char* name = info && info->Has(vtkDataObject::FIELD_NAME())
      ? info->Get(vtkDataObject::FIELD_NAME())
      : nullptr;
    if (name)
    {
      vtkErrorWithObjectMacro(alg,
        "Scalar array '" << name << "' not found in the input's "
                         << (association == vtkDataObject::FIELD_ASSOCIATION_CELLS ? "cell"
                                                                                   : "point")
                         << " data");
    }
    else
    {
      vtkErrorWithObjectMacro(
        alg, "The input has no active point scalars: choose an array with SetInputArrayToProcess");
    }
    return false;
  }
  vtkDataArray* array = vtkDataArray::SafeDownCast(abstract);
  const std::string name = abstract->GetName() ? abstract->GetName() : "(unnamed)";
  if (!array)
  {
    vtkErrorWithObjectMacro(alg,
      "Scalar array '" << name << "' is a " << abstract->GetClassName() << ", not a numeric array");
    return false;
  }
  if (array->GetNumberOfTuples() == 0 || array->GetNumberOfComponents() == 0)
  {
    vtkErrorWithObjectMacro(alg, "Scalar array '" << name << "' is empty");
    return false;
  }
  const bool cellData = association == vtkDataObject::FIELD_ASSOCIATION_CELLS;
  if (!cellData && association != vtkDataObject::FIELD_ASSOCIATION_POINTS)
  {
    vtkErrorWithObjectMacro(alg,
      "Scalar array '" << name << "' must be point or cell data (association " << association
                       << ")");
    return false;
  }
  std::string error;
  if (!intake.UpdateField(array, cellData, vectorMode, component, error))
  {
    vtkErrorWithObjectMacro(alg, "Scalar field: " << error);
    return false;
  }
  return true;
}

namespace
{
// Appends (x, y) to a piecewise table, resampling a node interval that is not
// linear (midpoint != 0.5 or sharpness != 0) at 64 points through `eval`.
constexpr int kResample = 64;
}

bool ConvertTransferFunction(vtkVolumeProperty* property, const double range[2], double diagonal,
  cq::TransferFunction& tf, std::string& error)
{
  tf = cq::TransferFunction();
  if (!property)
  {
    const double lo = range[0], hi = range[1] > range[0] ? range[1] : range[0] + 1;
    tf.OpacityX = { lo, hi };
    tf.Opacity = { 0.0, 1.0 };
    tf.ColorX = { lo, hi };
    tf.R = { 0.0, 1.0 };
    tf.G = { 0.0, 1.0 };
    tf.B = { 0.0, 1.0 };
    tf.UnitDistance = diagonal / 10;
    tf.Finalize();
    return true;
  }
  vtkPiecewiseFunction* opacity = property->GetScalarOpacity(0);
  if (!opacity || opacity->GetSize() == 0)
  {
    error = "the scalar opacity function has no nodes";
    return false;
  }
  tf.UnitDistance = property->GetScalarOpacityUnitDistance(0);
  if (!(tf.UnitDistance > 0))
  {
    error =
      "the scalar opacity unit distance (" + std::to_string(tf.UnitDistance) + ") is not positive";
    return false;
  }
  // Opacity nodes.
  const int no = opacity->GetSize();
  for (int k = 0; k < no; ++k)
  {
    double v[4];
    opacity->GetNodeValue(k, v);
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]))
    {
      error = "opacity node " + std::to_string(k) + " is not finite";
      return false;
    }
    tf.OpacityX.push_back(v[0]);
    tf.Opacity.push_back(v[1]);
    if (k + 1 < no && (v[2] != 0.5 || v[3] != 0.0))
    {
      double w[4];
      opacity->GetNodeValue(k + 1, w);
      for (int q = 1; q < kResample; ++q)
      {
        const double x = v[0] + (w[0] - v[0]) * q / kResample;
        tf.OpacityX.push_back(x);
        tf.Opacity.push_back(opacity->GetValue(x));
      }
    }
  }
  if (!opacity->GetClamping())
  {
    // Outside its range the function is 0.
    const double lo = tf.OpacityX.front(), hi = tf.OpacityX.back();
    const double eps = 1e-12 * std::max(1.0, std::max(std::abs(lo), std::abs(hi)));
    tf.OpacityX.insert(tf.OpacityX.begin(), lo - eps);
    tf.Opacity.insert(tf.Opacity.begin(), 0.0);
    tf.OpacityX.push_back(hi + eps);
    tf.Opacity.push_back(0.0);
  }
  // Colour nodes (RGB, or gray for one-channel properties).
  if (property->GetColorChannels(0) == 1)
  {
    vtkPiecewiseFunction* gray = property->GetGrayTransferFunction(0);
    const int ng = gray ? gray->GetSize() : 0;
    for (int k = 0; k < ng; ++k)
    {
      double v[4];
      gray->GetNodeValue(k, v);
      tf.ColorX.push_back(v[0]);
      tf.R.push_back(v[1]);
      tf.G.push_back(v[1]);
      tf.B.push_back(v[1]);
    }
  }
  else
  {
    vtkColorTransferFunction* color = property->GetRGBTransferFunction(0);
    const int nc = color ? color->GetSize() : 0;
    const bool linearSpace = color && color->GetColorSpace() == VTK_CTF_RGB;
    for (int k = 0; k < nc; ++k)
    {
      double v[6];
      color->GetNodeValue(k, v);
      tf.ColorX.push_back(v[0]);
      tf.R.push_back(v[1]);
      tf.G.push_back(v[2]);
      tf.B.push_back(v[3]);
      if (k + 1 < nc && (!linearSpace || v[4] != 0.5 || v[5] != 0.0))
      {
        double w[6];
        color->GetNodeValue(k + 1, w);
        for (int q = 1; q < kResample; ++q)
        {
          const double x = v[0] + (w[0] - v[0]) * q / kResample;
          double rgb[3];
          color->GetColor(x, rgb);
          tf.ColorX.push_back(x);
          tf.R.push_back(rgb[0]);
          tf.G.push_back(rgb[1]);
          tf.B.push_back(rgb[2]);
        }
      }
    }
  }
  if (tf.ColorX.empty())
  {
    // VTK's default: white.
    tf.ColorX = { range[0] };
    tf.R = { 1.0 };
    tf.G = { 1.0 };
    tf.B = { 1.0 };
  }
  tf.Finalize();
  return true;
}

std::string IgnoredCameraSettings(vtkCamera* camera)
{
  if (!camera)
  {
    return std::string();
  }
  std::string names;
  auto add = [&names](const char* name)
  { names += (names.empty() ? "" : ", ") + std::string(name); };
  const double* wc = camera->GetWindowCenter();
  const double* shear = camera->GetViewShear();
  if (camera->GetUseHorizontalViewAngle())
  {
    add("UseHorizontalViewAngle");
  }
  if (wc[0] != 0 || wc[1] != 0)
  {
    add("WindowCenter");
  }
  if (shear[0] != 0 || shear[1] != 0)
  {
    add("ViewShear");
  }
  if (camera->GetUseOffAxisProjection())
  {
    add("UseOffAxisProjection");
  }
  if (camera->GetUseExplicitProjectionTransformMatrix())
  {
    add("UseExplicitProjectionTransformMatrix");
  }
  if (camera->GetUserTransform() || camera->GetUserViewTransform())
  {
    add("UserTransform / UserViewTransform");
  }
  if (camera->GetModelTransformMatrix() && !camera->GetModelTransformMatrix()->IsIdentity())
  {
    add("ModelTransformMatrix");
  }
  return names;
}

void MeshBounds(const cq::Mesh& mesh, double bounds[6])
{
  const cq::Box3& b = mesh.NodeBounds;
  for (int a = 0; a < 3; ++a)
  {
    bounds[2 * a] = b.Empty() ? 0.0 : b.Min[a];
    bounds[2 * a + 1] = b.Empty() ? 1.0 : b.Max[a];
  }
}

bool SetupCamera(vtkCamera* camera, const double bounds[6], int w, int h, const cq::Vec3& origin,
  CameraRays& rays, std::string& error)
{
  rays.W = w;
  rays.H = h;
  rays.Aspect = static_cast<double>(w) / h;
  cq::Vec3 pos, focal, viewUp;
  double angle = 30.0;
  bool parallel = false;
  double scale = 1.0;
  if (camera)
  {
    double p[3], f[3], u[3];
    camera->GetPosition(p);
    camera->GetFocalPoint(f);
    camera->GetViewUp(u);
    pos = cq::Vec3(p[0], p[1], p[2]);
    focal = cq::Vec3(f[0], f[1], f[2]);
    viewUp = cq::Vec3(u[0], u[1], u[2]);
    angle = camera->GetViewAngle();
    parallel = camera->GetParallelProjection() != 0;
    scale = camera->GetParallelScale();
  }
  else
  {
    const cq::Vec3 c(
      0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]), 0.5 * (bounds[4] + bounds[5]));
    const double r = 0.5 *
      std::sqrt((bounds[1] - bounds[0]) * (bounds[1] - bounds[0]) +
        (bounds[3] - bounds[2]) * (bounds[3] - bounds[2]) +
        (bounds[5] - bounds[4]) * (bounds[5] - bounds[4]));
    const double d = (r > 0 ? r : 1.0) / std::sin(vtkMath::RadiansFromDegrees(angle) / 2);
    focal = c;
    pos = c + cq::Vec3(0, 0, d);
    viewUp = cq::Vec3(0, 1, 0);
  }
  const cq::Vec3 dir = focal - pos;
  const double dist = cq::Norm(dir);
  if (!std::isfinite(cq::Norm(pos) + cq::Norm(focal) + cq::Norm(viewUp)))
  {
    error = "the position, focal point or view-up is not finite";
    return false;
  }
  if (!(dist > 0))
  {
    error = "the position equals the focal point (no view direction)";
    return false;
  }
  rays.Forward = (1.0 / dist) * dir;
  const cq::Vec3 right = cq::Cross(rays.Forward, viewUp);
  if (!(cq::Norm(right) > 1e-12 * cq::Norm(viewUp)) || !std::isfinite(cq::Norm(right)))
  {
    error = "the view-up is parallel to the view direction (or zero)";
    return false;
  }
  rays.Right = cq::Normalized(right);
  rays.Up = cq::Cross(rays.Right, rays.Forward);
  rays.Parallel = parallel;
  if (parallel)
  {
    if (!(scale > 0) || !std::isfinite(scale))
    {
      error = "the parallel scale (" + std::to_string(scale) + ") is not positive";
      return false;
    }
    rays.Scale = scale;
  }
  else
  {
    if (!(angle > 0 && angle < 180))
    {
      error = "the view angle (" + std::to_string(angle) + " degrees) is outside (0, 180)";
      return false;
    }
    rays.TanHalf = std::tan(vtkMath::RadiansFromDegrees(angle) / 2);
  }
  rays.Position = pos - origin;
  return true;
}
}
