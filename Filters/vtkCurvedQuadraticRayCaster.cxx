// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCurvedQuadraticCamera.h"
#include "vtkCurvedQuadraticSceneCache.h"
#include "vtkCurvedQuadraticTransferFunction.h"

#include "cqCameraRays.h"
#include "cqTraceRay.h"

#include "vtkCamera.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkCurvedQuadraticRayCaster);

struct vtkCurvedQuadraticRayCaster::vtkInternals
{
  vtkCurvedQuadraticSceneCache Cache;
  cq::TraceStats Last;
  std::vector<float> RayLengths;
  int RayLengthSize[2] = { 0, 0 };
  // AbortExecute: set from any thread while the workers poll it.
  std::atomic<bool> Abort{ false };
};

namespace
{
// The output arrays of one render, zeroed: pixels an abort leaves unrendered
// read as empty, not as garbage.
struct Outputs
{
  vtkNew<vtkFloatArray> RGBA;
  vtkNew<vtkUnsignedCharArray> Colors;
  vtkSmartPointer<vtkFloatArray> Depth;
  vtkSmartPointer<vtkIntArray> Counts;

  Outputs(vtkIdType npix, bool depth, bool counts)
  {
    this->RGBA->SetName("RGBA");
    this->RGBA->SetNumberOfComponents(4);
    this->RGBA->SetNumberOfTuples(npix);
    this->RGBA->FillValue(0.0f);
    this->Colors->SetName("Colors");
    this->Colors->SetNumberOfComponents(4);
    this->Colors->SetNumberOfTuples(npix);
    this->Colors->FillValue(0);
    if (depth)
    {
      this->Depth = vtkSmartPointer<vtkFloatArray>::New();
      this->Depth->SetName("Depth");
      this->Depth->SetNumberOfTuples(npix);
    }
    if (counts)
    {
      this->Counts = vtkSmartPointer<vtkIntArray>::New();
      this->Counts->SetName("SegmentCount");
      this->Counts->SetNumberOfTuples(npix);
    }
  }

  void AttachTo(vtkImageData* image)
  {
    image->GetPointData()->AddArray(this->Colors);
    if (this->Depth)
    {
      image->GetPointData()->AddArray(this->Depth);
    }
    if (this->Counts)
    {
      image->GetPointData()->AddArray(this->Counts);
    }
    image->GetPointData()->SetScalars(this->RGBA);
  }
};

// Pixels go in 8 x 8 tiles (tile-major, then row-major inside a tile), so
// consecutive rays meet the same BVH nodes and elements and find them in
// the cache; index q runs over the tiles' pixels, those past the image's
// right and top edges are left out.
constexpr int kTile = 8;

static_assert(vtkCurvedQuadraticRayCaster::kMaximumTessellationLevel ==
    vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel,
  "one tessellation range for both filters");

// The field's rounding, in ulps of its largest value, below which FieldTolerance
// is not asked for: the evaluations through exact inversions carry ~10.
constexpr double kFieldRoundOffUlps = 64;

// Renders the pixels of tile-order indices [q0, q1): vtkSMPTools' functor.
struct TileRenderer
{
  const cq::TraceInputs& Trace;
  const cq::CameraRays& Camera;
  const float* RayLengths; // nullptr: no limit
  double Background[3];
  float* RGBA;
  unsigned char* Colors;
  float* Depth;
  int* Counts;
  vtkIdType TilesX;
  vtkSMPThreadLocal<cq::TraceScratch> Scratch;
  vtkSMPThreadLocal<cq::TraceStats> Stats;

  void operator()(vtkIdType q0, vtkIdType q1)
  {
    const int W = this->Camera.W, H = this->Camera.H;
    cq::TraceScratch& s = this->Scratch.Local();
    cq::TraceStats& st = this->Stats.Local();
    for (vtkIdType q = q0; q < q1; ++q)
    {
      const vtkIdType tile = q / (kTile * kTile), k = q % (kTile * kTile);
      const int i = static_cast<int>((tile % this->TilesX) * kTile + k % kTile);
      const int j = static_cast<int>((tile / this->TilesX) * kTile + k / kTile);
      if (i >= W || j >= H)
      {
        continue;
      }
      const vtkIdType p = static_cast<vtkIdType>(j) * W + i;
      const cq::Ray ray = this->Camera.PixelRay(i, j);
      const int64_t segBefore = st.Segments;
      const double sMax = this->RayLengths ? this->RayLengths[p] / cq::Norm(ray.Direction) : 1e300;
      const cq::RayResult r = cq::TraceRay(this->Trace, ray, s, st, sMax);
      if (r.Cancelled)
      {
        return; // an abort: this pixel and the rest of the range stay empty
      }
      const double* px = r.RGBA;
      for (int c = 0; c < 4; ++c)
      {
        this->RGBA[4 * p + c] = static_cast<float>(px[c]);
      }
      for (int c = 0; c < 3; ++c)
      {
        const double v = std::min(1.0, std::max(0.0, px[c] + (1.0 - px[3]) * this->Background[c]));
        this->Colors[4 * p + c] = static_cast<unsigned char>(v * 255.0 + 0.5);
      }
      this->Colors[4 * p + 3] = 255;
      if (this->Depth)
      {
        this->Depth[p] = static_cast<float>(r.FirstHit);
      }
      if (this->Counts)
      {
        this->Counts[p] = static_cast<int>(st.Segments - segBefore);
      }
    }
  }

  cq::TraceStats Totals()
  {
    cq::TraceStats t;
    for (const cq::TraceStats& st : this->Stats)
    {
      t.Hits += st.Hits;
      t.Segments += st.Segments;
      t.SkippedSegments += st.SkippedSegments;
      t.FieldEvaluations += st.FieldEvaluations;
      t.FitFailures += st.FitFailures;
    }
    return t;
  }
};
}

//------------------------------------------------------------------------------
vtkCurvedQuadraticRayCaster::vtkCurvedQuadraticRayCaster()
  : Internals(new vtkInternals)
{
  const cq::TraceOptions defaults;
  this->TessellationLevel = defaults.TessellationLevel;
  this->MaximumError = defaults.MaximumError;
  this->FieldTolerance = defaults.FieldTolerance;
  this->IntegrationTolerance = defaults.IntegrationTolerance;
  this->TerminationTransmittance = defaults.TerminationTransmittance;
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

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::SetAbortExecute(vtkTypeBool abort)
{
  // A flag only (it guards no data): relaxed. Modified() as vtkSetMacro does.
  if (this->Internals->Abort.exchange(abort != 0, std::memory_order_relaxed) != (abort != 0))
  {
    this->Modified();
  }
}

vtkTypeBool vtkCurvedQuadraticRayCaster::GetAbortExecute()
{
  return this->Internals->Abort.load(std::memory_order_relaxed) ? 1 : 0;
}

//------------------------------------------------------------------------------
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
void vtkCurvedQuadraticRayCaster::GetMeshBounds(double bounds[6]) const
{
  this->Internals->Cache.GetBounds(bounds);
}
vtkIdType vtkCurvedQuadraticRayCaster::GetNumberOfMeshBuilds() const
{
  return this->Internals->Cache.GetNumberOfMeshBuilds();
}
size_t vtkCurvedQuadraticRayCaster::GetAccelerationMemory() const
{
  return this->Internals->Cache.GetMemoryBytes();
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkUnstructuredGrid");
  // Composite inputs (the pieces of a .pvtu, a .vtm, Exodus blocks) as one mesh.
  info->Append(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkCompositeDataSet");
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
bool vtkCurvedQuadraticRayCaster::CheckSettings()
{
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  if (W <= 0 || H <= 0)
  {
    vtkErrorMacro("ImageSize " << W << " x " << H << " is not positive");
    return false;
  }
  if (static_cast<double>(W) * H > static_cast<double>(this->MaximumNumberOfPixels))
  {
    vtkErrorMacro("ImageSize " << W << " x " << H << " exceeds MaximumNumberOfPixels ("
                               << this->MaximumNumberOfPixels << ", "
                               << static_cast<double>(this->MaximumNumberOfPixels) * 16 / (1 << 20)
                               << " MiB of RGBA floats)");
    return false;
  }
  if (this->Method == PAPER &&
    !vtkCurvedQuadraticSceneCache::CheckTessellationLevel(this, this->TessellationLevel))
  {
    return false;
  }
  if (this->Method != EXACT && !(this->SampleDistance >= 0))
  {
    vtkErrorMacro("SampleDistance " << this->SampleDistance << " is negative");
    return false;
  }
  if (!(this->MaximumError >= kMinimumMaximumError && this->MaximumError <= kMaximumMaximumError))
  {
    vtkErrorMacro("MaximumError " << this->MaximumError << " is outside [" << kMinimumMaximumError
                                  << ", " << kMaximumMaximumError << "]");
    return false;
  }
  // Below 1e-13 neither tolerance can be met in double precision (the field
  // fit's floor is ~1e-10 of the range), and the work to try grows without end.
  if (!(this->FieldTolerance == 0 || this->FieldTolerance >= kMinimumTolerance))
  {
    vtkErrorMacro("FieldTolerance "
      << this->FieldTolerance << " must be 0 (from MaximumError) or >= " << kMinimumTolerance);
    return false;
  }
  if (!(this->IntegrationTolerance == 0 || this->IntegrationTolerance >= kMinimumTolerance))
  {
    vtkErrorMacro("IntegrationTolerance "
      << this->IntegrationTolerance
      << " must be 0 (from MaximumError) or >= " << kMinimumTolerance);
    return false;
  }
  if (!(this->TerminationTransmittance >= 0 && this->TerminationTransmittance < 1))
  {
    vtkErrorMacro(
      "TerminationTransmittance " << this->TerminationTransmittance << " must be in [0, 1)");
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticRayCaster::CheckRayLengths()
{
  const vtkInternals& in = *this->Internals;
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  if (in.RayLengths.empty())
  {
    return true;
  }
  if (in.RayLengthSize[0] != W || in.RayLengthSize[1] != H)
  {
    vtkErrorMacro("RayLengths were set for " << in.RayLengthSize[0] << " x " << in.RayLengthSize[1]
                                             << " rays, but ImageSize is " << W << " x " << H
                                             << ": set them again, or clear them with "
                                                "SetRayLengths(nullptr, 0, 0)");
    return false;
  }
  for (size_t p = 0; p < in.RayLengths.size(); ++p)
  {
    if (!(in.RayLengths[p] >= 0)) // negative or NaN; +inf is "no limit"
    {
      vtkErrorMacro("RayLengths: the length of ray ("
        << p % W << ", " << p / W << ") is " << in.RayLengths[p] << ", not a distance >= 0");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  vtkInternals& in = *this->Internals;
  vtkCurvedQuadraticSceneCache& cache = in.Cache;
  in.Last = cq::TraceStats();
  output->Initialize();

  // Settings first: they need no data.
  if (!this->CheckSettings())
  {
    return 0;
  }
  const int W = this->ImageSize[0], H = this->ImageSize[1];

  // Mesh tables, BVH, the field and its tables (each cached until what it
  // depends on changes). An abort returns an empty output and no error.
  vtkUnstructuredGrid* input = cache.ResolveInput(this, vtkDataObject::GetData(inputVector[0], 0));
  if (!input)
  {
    return 0;
  }
  if (!cache.UpdateMesh(this, input, this->SkipUnsupportedCells, this->SkipInvalidCells))
  {
    return this->GetAbortExecute() ? 1 : 0;
  }
  int association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
  vtkAbstractArray* scalars = this->GetInputAbstractArrayToProcess(0, input, association);
  if (!cache.UpdateField(this, scalars, association, this->VectorMode, this->VectorComponent, true))
  {
    return this->GetAbortExecute() ? 1 : 0;
  }
  const cq::Mesh& mesh = cache.GetMesh();
  const double* range = cache.GetFieldRange();
  const double diagonal = cache.GetScene().Size;
  if (this->Method != EXACT && this->SampleDistance > 0 &&
    !(this->SampleDistance >= kMinimumSampleFraction * diagonal))
  {
    // At most 1e6 samples along the mesh's diagonal: a ray's work stays bounded.
    vtkErrorMacro("SampleDistance " << this->SampleDistance << " is below "
                                    << kMinimumSampleFraction << " of the mesh's diagonal ("
                                    << diagonal << "); use 0 for diagonal / 500");
    return 0;
  }

  // What every ray reads.
  cq::TransferFunction tf;
  std::string why;
  // Resampled curves within their share of MaximumError, and within a tenth
  // of an overriding integration tolerance: the integrator runs across the
  // resampled points, whose corners must stay below what it resolves.
  double resampleTolerance = cq::kResampleShare * this->MaximumError;
  if (this->IntegrationTolerance > 0)
  {
    resampleTolerance = std::min(resampleTolerance, 0.1 * this->IntegrationTolerance);
  }
  if (!vtkCurvedQuadraticTransferFunction::Convert(this->VolumeProperty, range, diagonal, tf, why,
        cache.GetFieldScale(), resampleTolerance))
  {
    vtkErrorMacro("VolumeProperty: " << why);
    return 0;
  }
  cq::CameraRays camera;
  double bounds[6];
  cache.GetBounds(bounds);
  if (!vtkCurvedQuadraticCamera::MakeRays(this->Camera, bounds, W, H, mesh.Origin, camera, why))
  {
    vtkErrorMacro("Camera: " << why);
    return 0;
  }
  if (!this->CheckRayLengths())
  {
    return 0;
  }
  cq::TraceInputs trace;
  trace.Options.Method = static_cast<cq::TraceMethod>(this->Method);
  trace.Options.TessellationLevel = this->TessellationLevel;
  trace.Options.SampleDistance = this->SampleDistance > 0 ? this->SampleDistance : diagonal / 500;
  trace.Options.MaximumError = this->MaximumError;
  trace.Options.FieldTolerance = this->FieldTolerance;
  trace.Options.IntegrationTolerance = this->IntegrationTolerance;
  // EXACT: the light a ray leaves behind is at most its transmittance times
  // the brightest colour, held to its share of MaximumError. 0 still stops
  // where the rest of the ray cannot matter (below 1e-3 of its tolerance,
  // where each segment stops too): past that point every segment would
  // still be fitted, for nothing (seconds under a stiff extinction).
  const double integrationTolerance = cq::IntegrationToleranceOf(trace.Options);
  trace.Options.TerminationTransmittance = this->Method != EXACT
    ? std::max(this->TerminationTransmittance, std::numeric_limits<double>::min())
    : std::max(std::min(this->TerminationTransmittance,
                 cq::kTerminationShare * this->MaximumError / tf.ColorScale),
        1e-3 * integrationTolerance);
  if (trace.Options.Method == cq::TraceMethod::Paper &&
    !cache.PrepareTessellation(this, this->TessellationLevel))
  {
    return 0;
  }
  // Leave out the elements this transfer function makes invisible (the image
  // is the same bit for bit); depth and segment counts report every element.
  // The paper's method traces every element, as published: its tessellated
  // faces can disagree with the true elements that BuildSegments' inversions
  // see, and there leaving elements out could change which one a ray is in.
  cq::CullMasks culling;
  if (!this->ComputeDepth && !this->ComputeSegmentCounts &&
    trace.Options.Method != cq::TraceMethod::Paper)
  {
    culling = cq::ComputeCulling(cache.GetScene(), cache.GetFieldTables().Bounds.data(), tf);
  }
  trace.Scene = &cache.GetScene();
  trace.Field = cache.GetField().data();
  trace.Tables = &cache.GetFieldTables();
  trace.FieldScale = range[1] > range[0]
    ? range[1] - range[0]
    : std::max(std::abs(range[0]), std::numeric_limits<double>::min());
  // No fit beats the rounding of the field's own values: a near-constant field
  // (solver noise on a constant, a range of a few ulps) is fitted to that, not
  // halved to the kernel's depth limit in every segment.
  const double magnitude = std::max(std::abs(range[0]), std::abs(range[1]));
  trace.FieldFloor = kFieldRoundOffUlps * std::numeric_limits<double>::epsilon() * magnitude;
  trace.Sensitivity = cq::SensitivityToField(tf);
  trace.HaveSensitivity = true;
  trace.Transfer = &tf;
  trace.Culling = culling.Active() ? &culling : nullptr;
  // An abort is seen within one piece of a segment, however slow a pixel is.
  trace.Cancel = [](void* abort)
  { return static_cast<std::atomic<bool>*>(abort)->load(std::memory_order_relaxed); };
  trace.CancelContext = &in.Abort;

  // The outputs, then the tiles.
  const vtkIdType npix = static_cast<vtkIdType>(W) * H;
  output->SetExtent(0, W - 1, 0, H - 1, 0, 0);
  output->SetSpacing(1, 1, 1);
  output->SetOrigin(0, 0, 0);
  Outputs out(npix, this->ComputeDepth, this->ComputeSegmentCounts);
  TileRenderer tiles{ trace, camera, in.RayLengths.empty() ? nullptr : in.RayLengths.data(),
    { this->Background[0], this->Background[1], this->Background[2] }, out.RGBA->GetPointer(0),
    out.Colors->GetPointer(0), out.Depth ? out.Depth->GetPointer(0) : nullptr,
    out.Counts ? out.Counts->GetPointer(0) : nullptr, (W + kTile - 1) / kTile, {}, {} };
  this->RenderTiles(tiles, (H + kTile - 1) / kTile, cache.GetProgressAfterBuild());
  in.Last = tiles.Totals();
  out.AttachTo(output);
  return 1;
}

//------------------------------------------------------------------------------
template <typename Functor>
void vtkCurvedQuadraticRayCaster::RenderTiles(Functor& tiles, vtkIdType tilesY, double progress0)
{
  // Tiles in chunks sized to ~25 ms, so progress is reported regularly (an
  // abort is seen inside the trace itself); inside a chunk, single tiles go to the threads
  // (rows would serialise a chunk of one slow row). Every pixel is computed
  // alone, so the image does not depend on the split.
  const vtkIdType nq = tiles.TilesX * tilesY * kTile * kTile;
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
    vtkSMPTools::For(next, end, kGrain, tiles);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    next = end;
    this->UpdateProgress(progress0 + (1 - progress0) * static_cast<double>(next) / nq);
    const double scale = dt > 1e-4 ? 0.025 / dt : 4.0;
    chunk =
      std::max(minChunk, static_cast<vtkIdType>(chunk * std::min(4.0, std::max(0.25, scale))));
  }
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticRayCaster::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  // The superclass prints its own member, which the atomic replaces.
  os << indent << "AbortExecute (this filter's): " << (this->GetAbortExecute() ? "On" : "Off")
     << "\n";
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
  os << indent << "MaximumError: " << this->MaximumError << "\n";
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
  os << indent << "RayLengths: " << (this->Internals->RayLengths.empty() ? "none" : "set") << "\n";
}
