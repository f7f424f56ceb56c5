// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPipelineUtil.h"

#include "cqRayTrace.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkCurvedQuadraticRayCaster);

struct vtkCurvedQuadraticRayCaster::vtkInternals
{
  vtkCurvedQuadraticIntake Intake;
  cq::TraceScene Scene;
  bool SceneValid = false;
  vtkIdType MeshBuilds = 0;
  std::vector<double> FieldBounds; // min, max of the 10 coefficients per element
  vtkMTimeType FieldTime = 0;
  cq::TraceStats Last;
  std::vector<float> RayLengths;
  int RayLengthSize[2] = { 0, 0 };
};

//------------------------------------------------------------------------------
vtkCurvedQuadraticRayCaster::vtkCurvedQuadraticRayCaster()
  : Internals(new vtkInternals)
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(1);
  this->SetInputArrayToProcess(
    0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
}

//------------------------------------------------------------------------------
vtkCurvedQuadraticRayCaster::~vtkCurvedQuadraticRayCaster()
{
  this->SetCamera(nullptr);
  this->SetVolumeProperty(nullptr);
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::SetCamera(vtkCamera* camera)
{
  vtkSetObjectBodyMacro(Camera, vtkCamera, camera);
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::SetVolumeProperty(vtkVolumeProperty* property)
{
  vtkSetObjectBodyMacro(VolumeProperty, vtkVolumeProperty, property);
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::SetRayLengths(const float* lengths, int w, int h)
{
  vtkInternals& in = *this->Internals;
  if (!lengths || w <= 0 || h <= 0)
  {
    in.RayLengths.clear();
    in.RayLengthSize[0] = in.RayLengthSize[1] = 0;
  }
  else
  {
    in.RayLengths.assign(lengths, lengths + static_cast<size_t>(w) * h);
    in.RayLengthSize[0] = w;
    in.RayLengthSize[1] = h;
  }
  this->Modified();
}

//------------------------------------------------------------------------------
vtkMTimeType vtkCurvedQuadraticRayCaster::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  if (this->Camera)
  {
    t = std::max(t, this->Camera->GetMTime());
  }
  if (this->VolumeProperty)
  {
    // vtkVolumeProperty::GetMTime includes its transfer functions.
    t = std::max(t, this->VolumeProperty->GetMTime());
  }
  return t;
}

vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfHits() const
{
  return this->Internals->Last.Hits;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfSegments() const
{
  return this->Internals->Last.Segments;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfSkippedSegments() const
{
  return this->Internals->Last.SkippedSegments;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfFieldEvaluations() const
{
  return this->Internals->Last.FieldEvaluations;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetNumberOfMeshBuilds() const
{
  return this->Internals->MeshBuilds;
}
size_t vtkCurvedQuadraticRayCaster::GetAccelerationMemory() const
{
  return this->Internals->Intake.GetMesh().MemoryBytes() + this->Internals->Scene.MemoryBytes();
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkUnstructuredGrid");
  return 1;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  const int w = std::max(this->ImageSize[0], 1);
  const int h = std::max(this->ImageSize[1], 1);
  const int extent[6] = { 0, w - 1, 0, h - 1, 0, 0 };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  const double spacing[3] = { 1, 1, 1 };
  const double origin[3] = { 0, 0, 0 };
  outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
  outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
  vtkDataObject::SetPointDataActiveScalarInfo(outInfo, VTK_FLOAT, 4);
  return 1;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkUnstructuredGrid* input = vtkUnstructuredGrid::GetData(inputVector[0], 0);
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  vtkInternals& in = *this->Internals;
  in.Last = cq::TraceStats();
  output->Initialize();

  // Settings first: they need no data.
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  if (W <= 0 || H <= 0)
  {
    vtkErrorMacro("ImageSize " << W << " x " << H << " is not positive");
    return 0;
  }
  if (static_cast<double>(W) * H > static_cast<double>(this->MaximumNumberOfPixels))
  {
    vtkErrorMacro("ImageSize " << W << " x " << H << " exceeds MaximumNumberOfPixels ("
                               << this->MaximumNumberOfPixels << ", "
                               << static_cast<double>(this->MaximumNumberOfPixels) * 16 / (1 << 20)
                               << " MiB of RGBA floats)");
    return 0;
  }
  if (this->Method == PAPER && (this->TessellationLevel < 1 || this->TessellationLevel > 1000))
  {
    vtkErrorMacro("TessellationLevel " << this->TessellationLevel << " is outside [1, 1000]");
    return 0;
  }
  if (this->Method != EXACT && !(this->SampleDistance >= 0))
  {
    vtkErrorMacro("SampleDistance " << this->SampleDistance << " is negative");
    return 0;
  }
  if (!(this->FieldTolerance > 0))
  {
    vtkErrorMacro("FieldTolerance " << this->FieldTolerance << " must be > 0");
    return 0;
  }
  if (!(this->IntegrationTolerance > 0))
  {
    vtkErrorMacro("IntegrationTolerance " << this->IntegrationTolerance << " must be > 0");
    return 0;
  }
  if (!(this->TerminationTransmittance >= 0 && this->TerminationTransmittance < 1))
  {
    vtkErrorMacro(
      "TerminationTransmittance " << this->TerminationTransmittance << " must be in [0, 1)");
    return 0;
  }

  // Mesh tables and acceleration structure (cached until the mesh changes).
  double progress0 = 0; // where the progress goes on after a build
  if (!vtkCurvedQuadraticPipelineUtil::UpdateScene(this, in.Intake, input,
        this->SkipUnsupportedCells, this->SkipInvalidCells, in.Scene, in.SceneValid, in.MeshBuilds,
        progress0))
  {
    return this->GetAbortExecute() ? 1 : 0; // aborted: empty output, no error
  }
  const cq::Mesh& mesh = in.Intake.GetMesh();

  // The scalar field.
  int association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
  vtkAbstractArray* scalars = this->GetInputAbstractArrayToProcess(0, inputVector, association);
  if (!vtkCurvedQuadraticPipelineUtil::UpdateField(
        this, in.Intake, scalars, association, this->VectorMode, this->VectorComponent))
  {
    return 0;
  }
  const std::vector<double>& field = in.Intake.GetField();
  if (in.FieldTime != in.Intake.GetFieldTime() ||
    in.Scene.ElementDerivatives.size() != static_cast<size_t>(mesh.NumElements()))
  {
    // Per element: field bounds and bounds on its first and second
    // derivatives (the scene is rebuilt empty when the mesh changes, hence the
    // size check). Curved elements take up to ~1.5 us each: threaded.
    cq::ElementFieldBounds(field, in.FieldBounds);
    cq::BuildContext ctx =
      vtkCurvedQuadraticPipelineUtil::MakeBuildContext(this, progress0, progress0);
    if (!cq::UpdateFieldDerivatives(in.Scene, field, &ctx))
    {
      return 1; // aborted: empty output; the bounds are computed again next time
    }
    in.FieldTime = in.Intake.GetFieldTime();
  }
  const double* range = in.Intake.GetFieldRange();

  // Transfer functions.
  cq::TransferFunction tf;
  std::string why;
  if (!vtkCurvedQuadraticPipelineUtil::ConvertTransferFunction(
        this->VolumeProperty, range, in.Scene.Size, tf, why))
  {
    vtkErrorMacro("VolumeProperty: " << why);
    return 0;
  }

  // The camera, in the mesh-local frame.
  vtkCurvedQuadraticPipelineUtil::CameraRays cam;
  const std::string ignored = vtkCurvedQuadraticPipelineUtil::IgnoredCameraSettings(this->Camera);
  if (!ignored.empty())
  {
    vtkWarningMacro("Camera: " << ignored
                               << " not applied: the rays are those of the centred frustum of "
                                  "the same position, focal point, view-up and view angle");
  }
  double bounds[6];
  vtkCurvedQuadraticPipelineUtil::MeshBounds(mesh, bounds);
  if (!vtkCurvedQuadraticPipelineUtil::SetupCamera(
        this->Camera, bounds, W, H, mesh.Origin, cam, why))
  {
    vtkErrorMacro("Camera: " << why);
    return 0;
  }

  cq::TraceOptions opt;
  opt.Method = static_cast<cq::TraceMethod>(this->Method);
  opt.TessellationLevel = this->TessellationLevel;
  opt.SampleDistance = this->SampleDistance > 0 ? this->SampleDistance : in.Scene.Size / 500;
  opt.FieldTolerance = this->FieldTolerance;
  opt.IntegrationTolerance = this->IntegrationTolerance;
  opt.TerminationTransmittance = this->TerminationTransmittance;
  if (opt.Method == cq::TraceMethod::Paper)
  {
    cq::PrepareTessellation(in.Scene, this->TessellationLevel);
  }
  // Leave out the elements this transfer function makes invisible (the image
  // is the same bit for bit); depth and segment counts report every element.
  // The paper's method traces every element, as published: its tessellated
  // faces can disagree with the true elements that BuildSegments' inversions
  // see, and there leaving elements out could change which one a ray is in.
  if (this->ComputeDepth || this->ComputeSegmentCounts || opt.Method == cq::TraceMethod::Paper)
  {
    cq::DisableCulling(in.Scene);
  }
  else
  {
    cq::UpdateCulling(in.Scene, in.FieldBounds.data(), tf);
  }
  const bool useLengths = !in.RayLengths.empty();
  if (useLengths)
  {
    if (in.RayLengthSize[0] != W || in.RayLengthSize[1] != H)
    {
      vtkErrorMacro("RayLengths were set for "
        << in.RayLengthSize[0] << " x " << in.RayLengthSize[1] << " rays, but ImageSize is " << W
        << " x " << H
        << ": set them again, or clear them with "
           "SetRayLengths(nullptr, 0, 0)");
      return 0;
    }
    for (size_t p = 0; p < in.RayLengths.size(); ++p)
    {
      if (!(in.RayLengths[p] >= 0)) // negative or NaN; +inf is "no limit"
      {
        vtkErrorMacro("RayLengths: the length of ray ("
          << p % W << ", " << p / W << ") is " << in.RayLengths[p] << ", not a distance >= 0");
        return 0;
      }
    }
  }

  // Output arrays.
  const vtkIdType npix = static_cast<vtkIdType>(W) * H;
  output->SetExtent(0, W - 1, 0, H - 1, 0, 0);
  output->SetSpacing(1, 1, 1);
  output->SetOrigin(0, 0, 0);
  vtkNew<vtkFloatArray> rgba;
  rgba->SetName("RGBA");
  rgba->SetNumberOfComponents(4);
  rgba->SetNumberOfTuples(npix);
  vtkNew<vtkUnsignedCharArray> colors;
  colors->SetName("Colors");
  colors->SetNumberOfComponents(4);
  colors->SetNumberOfTuples(npix);
  vtkSmartPointer<vtkFloatArray> depth;
  if (this->ComputeDepth)
  {
    depth = vtkSmartPointer<vtkFloatArray>::New();
    depth->SetName("Depth");
    depth->SetNumberOfTuples(npix);
  }
  vtkSmartPointer<vtkIntArray> counts;
  if (this->ComputeSegmentCounts)
  {
    counts = vtkSmartPointer<vtkIntArray>::New();
    counts->SetName("SegmentCount");
    counts->SetNumberOfTuples(npix);
  }
  // Zeros first: pixels an abort leaves unrendered read as empty, not as garbage.
  rgba->FillValue(0.0f);
  colors->FillValue(0);
  float* rgbaPtr = rgba->GetPointer(0);
  unsigned char* colPtr = colors->GetPointer(0);
  float* depthPtr = depth ? depth->GetPointer(0) : nullptr;
  int* countPtr = counts ? counts->GetPointer(0) : nullptr;
  const double bg[3] = { this->Background[0], this->Background[1], this->Background[2] };

  vtkSMPThreadLocal<cq::TraceScratch> scratch;
  vtkSMPThreadLocal<cq::TraceStats> stats;
  const double* fieldPtr = field.data();
  const double* boundsPtr = in.FieldBounds.data();
  const double fieldScale = range[1] > range[0]
    ? range[1] - range[0]
    : std::max(std::abs(range[0]), std::numeric_limits<double>::min());
  // Pixels go in 8 x 8 tiles (tile-major, then row-major inside a tile), so
  // consecutive rays meet the same BVH nodes and elements and find them in
  // the cache; index q runs over the tiles' pixels, those past the image's
  // right and top edges are left out.
  constexpr int kTile = 8;
  const vtkIdType tilesX = (W + kTile - 1) / kTile;
  const vtkIdType tilesY = (H + kTile - 1) / kTile;
  const vtkIdType nq = tilesX * tilesY * kTile * kTile;
  auto renderPixels = [&](vtkIdType q0, vtkIdType q1)
  {
    cq::TraceScratch& s = scratch.Local();
    cq::TraceStats& st = stats.Local();
    for (vtkIdType q = q0; q < q1; ++q)
    {
      const vtkIdType tile = q / (kTile * kTile), k = q % (kTile * kTile);
      const int i = static_cast<int>((tile % tilesX) * kTile + k % kTile);
      const int j = static_cast<int>((tile / tilesX) * kTile + k / kTile);
      if (i >= W || j >= H)
      {
        continue;
      }
      const vtkIdType p = static_cast<vtkIdType>(j) * W + i;
      cq::Ray ray = cam.PixelRay(i, j);
      double px[4];
      double first = -1;
      const int64_t segBefore = st.Segments;
      double sMax = 1e300;
      if (useLengths)
      {
        sMax = in.RayLengths[p] / cq::Norm(ray.Direction);
      }
      cq::TraceRay(in.Scene, fieldPtr, boundsPtr, fieldScale, tf, ray, opt, s, px,
        depthPtr ? &first : nullptr, st, sMax);
      for (int c = 0; c < 4; ++c)
      {
        rgbaPtr[4 * p + c] = static_cast<float>(px[c]);
      }
      for (int c = 0; c < 3; ++c)
      {
        const double v = std::min(1.0, std::max(0.0, px[c] + (1.0 - px[3]) * bg[c]));
        colPtr[4 * p + c] = static_cast<unsigned char>(v * 255.0 + 0.5);
      }
      colPtr[4 * p + 3] = 255;
      if (depthPtr)
      {
        depthPtr[p] = static_cast<float>(first);
      }
      if (countPtr)
      {
        countPtr[p] = static_cast<int>(st.Segments - segBefore);
      }
    }
  };

  // Tiles in chunks sized to ~25 ms, so progress is reported and an abort is
  // honoured well within 0.1 s; inside a chunk, single tiles go to the threads
  // (rows would serialise a chunk of one slow row). Every pixel is computed
  // alone, so the image does not depend on the split.
  constexpr vtkIdType kGrain = kTile * kTile;
  const vtkIdType minChunk = 4 * kGrain * std::max(1, vtkSMPTools::GetEstimatedNumberOfThreads());
  vtkIdType next = 0;
  vtkIdType chunk = std::max<vtkIdType>(minChunk, 4096);
  this->UpdateProgress(progress0);
  while (next < nq)
  {
    if (this->GetAbortExecute())
    {
      break;
    }
    const vtkIdType end = std::min<vtkIdType>(nq, next + chunk);
    const auto t0 = std::chrono::steady_clock::now();
    vtkSMPTools::For(next, end, kGrain, renderPixels);
    const double dt =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    next = end;
    this->UpdateProgress(progress0 + (1 - progress0) * static_cast<double>(next) / nq);
    const double scale = dt > 1e-4 ? 0.025 / dt : 4.0;
    chunk =
      std::max(minChunk, static_cast<vtkIdType>(chunk * std::min(4.0, std::max(0.25, scale))));
  }
  for (const cq::TraceStats& st : stats)
  {
    in.Last.Hits += st.Hits;
    in.Last.Segments += st.Segments;
    in.Last.SkippedSegments += st.SkippedSegments;
    in.Last.FieldEvaluations += st.FieldEvaluations;
    in.Last.FitFailures += st.FitFailures;
  }

  output->GetPointData()->AddArray(colors);
  if (depth)
  {
    output->GetPointData()->AddArray(depth);
  }
  if (counts)
  {
    output->GetPointData()->AddArray(counts);
  }
  output->GetPointData()->SetScalars(rgba);
  return 1;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Camera: " << this->Camera << "\n";
  os << indent << "VolumeProperty: " << this->VolumeProperty << "\n";
  os << indent << "ImageSize: " << this->ImageSize[0] << " x " << this->ImageSize[1] << "\n";
  os << indent << "MaximumNumberOfPixels: " << this->MaximumNumberOfPixels << "\n";
  os << indent << "Background: " << this->Background[0] << ", " << this->Background[1] << ", "
     << this->Background[2] << "\n";
  const char* methods[] = { "EXACT", "PAPER", "SAMPLED" };
  os << indent << "Method: " << methods[this->Method] << "\n";
  os << indent << "TessellationLevel: " << this->TessellationLevel << "\n";
  os << indent << "SampleDistance: " << this->SampleDistance << "\n";
  os << indent << "FieldTolerance: " << this->FieldTolerance << "\n";
  os << indent << "IntegrationTolerance: " << this->IntegrationTolerance << "\n";
  os << indent << "TerminationTransmittance: " << this->TerminationTransmittance << "\n";
  os << indent << "VectorMode: " << (this->VectorMode == MAGNITUDE ? "MAGNITUDE" : "COMPONENT")
     << "\n";
  os << indent << "VectorComponent: " << this->VectorComponent << "\n";
  os << indent << "SkipUnsupportedCells: " << this->SkipUnsupportedCells << "\n";
  os << indent << "SkipInvalidCells: " << this->SkipInvalidCells << "\n";
  os << indent << "ComputeDepth: " << this->ComputeDepth << "\n";
  os << indent << "ComputeSegmentCounts: " << this->ComputeSegmentCounts << "\n";
  os << indent << "RayLengths: "
     << (this->Internals->RayLengths.empty() ? "none" : "set") << "\n";
}
