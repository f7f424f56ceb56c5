// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCurvedQuadraticCamera.h"
#include "vtkCurvedQuadraticDistributed.h"
#include "vtkCurvedQuadraticFragmentCompositor.h"
#include "vtkCurvedQuadraticSceneCache.h"
#include "vtkCurvedQuadraticTransferFunction.h"

#include "cqCameraRays.h"
#include "cqSurfaceView.h"
#include "cqTraceRay.h"

#include "vtkCamera.h"
#include "vtkCompositeDataSet.h"
#include "vtkContourValues.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkMultiProcessController.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPiecewiseFunction.h"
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
#include <cstring>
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
  // SURFACE: the boundary faces of the mesh of build MaskBuild.
  cq::BoundaryMasks Boundary;
  vtkIdType MaskBuild = -1;
  // ISOSURFACE_BLEND: the property's values, ascending and distinct.
  std::vector<double> IsoValues;
  // Lit volumes: the property's gradient opacity, when it has one.
  cq::GradientOpacityFunction GradientOpacity;
  // AbortExecute: set from any thread while the workers poll it.
  std::atomic<bool> Abort{ false };
  // This render's input (the grid the cache resolved), whether it has a
  // field to draw, and whether that is a cell array.
  vtkUnstructuredGrid* Input = nullptr;
  bool HaveField = false;
  bool CellField = false;
  // Distributed runs: this rank's part of the last render.
  vtkIdType LastFragments = 0;
  vtkIdType LastBytesSent = 0;
  vtkIdType LastMergedPixels = 0;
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

// Pixel (i, j) of tile-order index q; false past the image's edges.
inline bool TilePixel(vtkIdType q, vtkIdType tilesX, int W, int H, int& i, int& j)
{
  const vtkIdType tile = q / (kTile * kTile), k = q % (kTile * kTile);
  i = static_cast<int>((tile % tilesX) * kTile + k % kTile);
  j = static_cast<int>((tile / tilesX) * kTile + k / kTile);
  return i < W && j < H;
}

static_assert(vtkCurvedQuadraticRayCaster::kMaximumTessellationLevel ==
    vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel,
  "one tessellation range for both filters");

// The field's rounding, in ulps of its largest value, below which FieldTolerance
// is not asked for: the evaluations through exact inversions carry ~10.
constexpr double kFieldRoundOffUlps = 64;

// The property's gradient opacity (component 0) when it has one and it is not
// disabled: its nodes, or where it has midpoints or sharpness other than the
// linear ones, 1024 samples of VTK's curve over its range (clamped beyond).
// A gradient opacity that is 1 everywhere (the default VTK makes when anyone
// asks the property for one) changes nothing and is not in use.
bool GradientOpacityInUse(vtkVolumeProperty* property)
{
  if (!property || !property->HasGradientOpacity(0) || property->GetDisableGradientOpacity(0))
  {
    return false;
  }
  vtkPiecewiseFunction* g = property->GetStoredGradientOpacity(0);
  const int n = g ? g->GetSize() : 0;
  for (int i = 0; i < n; ++i)
  {
    double node[4];
    g->GetNodeValue(i, node);
    if (!(node[1] >= 1))
    {
      return true;
    }
  }
  return false;
}

void ConvertGradientOpacity(vtkVolumeProperty* property, cq::GradientOpacityFunction& out)
{
  out.X.clear();
  out.Y.clear();
  if (!GradientOpacityInUse(property))
  {
    return;
  }
  vtkPiecewiseFunction* g = property->GetStoredGradientOpacity(0);
  const int n = g->GetSize();
  bool linear = true;
  for (int i = 0; i < n; ++i)
  {
    double node[4];
    g->GetNodeValue(i, node);
    linear = linear && node[2] == 0.5 && node[3] == 0;
    out.X.push_back(node[0]);
    out.Y.push_back(node[1]);
  }
  if (!linear && n > 1)
  {
    const double lo = out.X.front(), hi = out.X.back();
    out.X.clear();
    out.Y.clear();
    constexpr int kSamples = 1024;
    for (int i = 0; i <= kSamples; ++i)
    {
      const double x = lo + (hi - lo) * i / kSamples;
      out.X.push_back(x);
      out.Y.push_back(g->GetValue(x));
    }
  }
}

// The headlight of iso surfaces and the surface representation: along the
// view direction (the central ray's), with the property's material.
cq::Lighting MakeLighting(vtkVolumeProperty* property, const cq::CameraRays& camera)
{
  cq::Lighting light;
  if (property)
  {
    light.Ambient = property->GetAmbient(0);
    light.Diffuse = property->GetDiffuse(0);
    light.Specular = property->GetSpecular(0);
    light.SpecularPower = property->GetSpecularPower(0);
  }
  light.ToLight = -1.0 * cq::Normalized(camera.Dir0);
  return light;
}

// Renders the pixels of tile-order indices [q0, q1): vtkSMPTools' functor.
struct TileRenderer
{
  const cq::TraceInputs& Trace;
  const cq::SurfaceInputs* Surface; // SURFACE: these pixels instead of Trace's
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
      int i, j;
      if (!TilePixel(q, this->TilesX, W, H, i, j))
      {
        continue;
      }
      const vtkIdType p = static_cast<vtkIdType>(j) * W + i;
      const cq::Ray ray = this->Camera.PixelRay(i, j);
      const int64_t segBefore = st.Segments;
      const double sMax = this->RayLengths ? this->RayLengths[p] / cq::Norm(ray.Direction) : 1e300;
      cq::RayResult r;
      if (this->Surface)
      {
        // The neighbours' rays give the edges' width in pixels.
        r = cq::TraceSurface(*this->Surface, ray, this->Camera.PixelRay(i + 1, j),
          this->Camera.PixelRay(i, j + 1), sMax);
        st.Segments += r.FirstHit >= 0 ? 1 : 0;
      }
      else
      {
        r = cq::TraceRay(this->Trace, ray, s, st, sMax);
      }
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
      t.WalkFallbacks += st.WalkFallbacks;
    }
    return t;
  }
};

// The number of cells of a grid or of a composite dataset's leaves.
vtkIdType CellCount(vtkDataObject* data)
{
  if (auto* ds = vtkDataSet::SafeDownCast(data))
  {
    return ds->GetNumberOfCells();
  }
  if (auto* cd = vtkCompositeDataSet::SafeDownCast(data))
  {
    return cd->GetNumberOfCells();
  }
  return 0;
}

// Distributed runs: one fragment of one pixel.
struct PixelFragment
{
  vtkIdType Pixel;
  cq::RayFragment Fragment;
};

// Distributed runs: renders the pixels of tile-order indices [q0, q1) into
// fragments (or projection states): vtkSMPTools' functor.
struct FragmentRenderer
{
  const cq::TraceInputs& Trace;
  const cq::SurfaceInputs* Surface;
  const cq::CameraRays& Camera;
  const float* RayLengths;
  bool KeepEmpty; // fragments that add no light still carry a depth
  int Cap;
  cq::ProjectionState* Projection; // the projections: one per pixel
  int* Counts;
  vtkIdType TilesX;
  vtkSMPThreadLocal<cq::TraceScratch> Scratch;
  vtkSMPThreadLocal<cq::TraceStats> Stats;
  vtkSMPThreadLocal<std::vector<PixelFragment>> Out;
  vtkSMPThreadLocal<vtkIdType> Merged;

  void operator()(vtkIdType q0, vtkIdType q1)
  {
    const int W = this->Camera.W, H = this->Camera.H;
    cq::TraceScratch& s = this->Scratch.Local();
    cq::TraceStats& st = this->Stats.Local();
    std::vector<PixelFragment>& out = this->Out.Local();
    vtkIdType& merged = this->Merged.Local();
    for (vtkIdType q = q0; q < q1; ++q)
    {
      int i, j;
      if (!TilePixel(q, this->TilesX, W, H, i, j))
      {
        continue;
      }
      const vtkIdType p = static_cast<vtkIdType>(j) * W + i;
      const cq::Ray ray = this->Camera.PixelRay(i, j);
      const int64_t segBefore = st.Segments;
      const double sMax = this->RayLengths ? this->RayLengths[p] / cq::Norm(ray.Direction) : 1e300;
      if (this->Surface)
      {
        const cq::RayResult r = cq::TraceSurface(*this->Surface, ray,
          this->Camera.PixelRay(i + 1, j), this->Camera.PixelRay(i, j + 1), sMax);
        s.Fragments.clear();
        if (r.FirstHit >= 0)
        {
          st.Segments += 1;
          cq::RayFragment f;
          f.S = r.FirstHit; // distances: the same order as ray parameters
          f.Depth = static_cast<float>(r.FirstHit);
          for (int c = 0; c < 3; ++c)
          {
            f.RGB[c] = static_cast<float>(r.RGBA[c]);
          }
          f.Transmittance = static_cast<float>(1 - r.RGBA[3]);
          s.Fragments.push_back(f);
        }
      }
      else
      {
        const cq::RayResult r = cq::TraceRay(this->Trace, ray, s, st, sMax);
        if (r.Cancelled)
        {
          return;
        }
        if (this->Projection)
        {
          this->Projection[p] = r.Projection;
        }
      }
      if (this->Counts)
      {
        this->Counts[p] = static_cast<int>(st.Segments - segBefore);
      }
      // The runs that matter, the farther ones beyond the cap composited into one.
      size_t n = 0;
      for (const cq::RayFragment& f : s.Fragments)
      {
        const bool dark = f.Transmittance == 1 && f.RGB[0] == 0 && f.RGB[1] == 0 && f.RGB[2] == 0;
        if (dark && !(this->KeepEmpty && f.Depth >= 0))
        {
          continue;
        }
        if (n < static_cast<size_t>(this->Cap))
        {
          out.push_back(PixelFragment{ p, f });
          ++n;
          continue;
        }
        cq::RayFragment& last = out.back().Fragment;
        if (n == static_cast<size_t>(this->Cap))
        {
          ++merged;
          ++n;
        }
        for (int c = 0; c < 3; ++c)
        {
          last.RGB[c] += last.Transmittance * f.RGB[c];
        }
        last.Transmittance *= f.Transmittance;
      }
    }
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
  this->SetController(vtkMultiProcessController::GetGlobalController());
}

//------------------------------------------------------------------------------
vtkCurvedQuadraticRayCaster::~vtkCurvedQuadraticRayCaster()
{
  this->SetCamera(nullptr);
  this->SetVolumeProperty(nullptr);
  this->SetController(nullptr);
}

//------------------------------------------------------------------------------
vtkCxxSetObjectMacro(vtkCurvedQuadraticRayCaster, Controller, vtkMultiProcessController);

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
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfWalkFallbacks() const
{
  return this->Internals->Last.WalkFallbacks;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfFragments() const
{
  return this->Internals->LastFragments;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfBytesSent() const
{
  return this->Internals->LastBytesSent;
}
vtkIdType vtkCurvedQuadraticRayCaster::GetLastNumberOfMergedPixels() const
{
  return this->Internals->LastMergedPixels;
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
  const int blend = this->BlendMode;
  if (blend != COMPOSITE_BLEND && blend != MAXIMUM_INTENSITY_BLEND &&
    blend != MINIMUM_INTENSITY_BLEND && blend != AVERAGE_INTENSITY_BLEND &&
    blend != ISOSURFACE_BLEND)
  {
    vtkErrorMacro(
      "BlendMode " << blend
                   << " is not supported: use COMPOSITE_BLEND, MAXIMUM_INTENSITY_BLEND, "
                      "MINIMUM_INTENSITY_BLEND, AVERAGE_INTENSITY_BLEND or "
                      "ISOSURFACE_BLEND (vtkVolumeMapper's values 0, 1, 2, 3, 5)");
    return false;
  }
  if (this->Representation == VOLUME && blend != COMPOSITE_BLEND && this->Method != EXACT)
  {
    vtkErrorMacro("BlendMode " << blend << " needs Method EXACT");
    return false;
  }
  vtkVolumeProperty* vp = this->VolumeProperty;
  const bool shade = vp && vp->GetShade(0);
  const bool gradientOpacity = GradientOpacityInUse(vp);
  if (this->Representation == VOLUME && blend == COMPOSITE_BLEND && this->Method != EXACT &&
    (shade || gradientOpacity))
  {
    vtkErrorMacro("VolumeProperty " << (shade ? "ShadeOn (lit volumes)" : "gradient opacity")
                                    << " needs Method EXACT");
    return false;
  }
  if (this->Representation == SURFACE && this->EdgeVisibility &&
    !(this->EdgeWidth > 0 && this->EdgeWidth <= 1000))
  {
    vtkErrorMacro("EdgeWidth " << this->EdgeWidth << " must be in (0, 1000] pixels");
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
bool vtkCurvedQuadraticRayCaster::GatherIsoValues(const double range[2])
{
  std::vector<double>& values = this->Internals->IsoValues;
  values.clear();
  vtkContourValues* iso =
    this->VolumeProperty ? this->VolumeProperty->GetIsoSurfaceValues() : nullptr;
  const int n = iso ? iso->GetNumberOfContours() : 0;
  if (n == 0)
  {
    vtkErrorMacro("ISOSURFACE_BLEND needs iso values: set them with "
                  "GetVolumeProperty()->GetIsoSurfaceValues()->SetValue(i, value)");
    return false;
  }
  for (int i = 0; i < n; ++i)
  {
    const double v = iso->GetValue(i);
    if (!std::isfinite(v))
    {
      vtkErrorMacro("Iso value " << i << " is " << v << ", not a number");
      return false;
    }
    if (v < range[0] || v > range[1])
    {
      vtkWarningMacro("Iso value " << v << " is outside the field's range [" << range[0] << ", "
                                   << range[1] << "] (the bounds of its element polynomials)"
                                   << ": no surface has it");
    }
    values.push_back(v);
  }
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  return true;
}

//------------------------------------------------------------------------------
// What every ray of one render reads (pointers into the cache and the filter).
struct vtkCurvedQuadraticRayCaster::vtkFrame
{
  cq::TransferFunction TF;
  cq::CameraRays Camera;
  cq::TraceInputs Trace;
  cq::CullMasks Culling;
  cq::SurfaceInputs Surface;
  bool IsSurface = false;
  cq::Box3 LengthBox;
};

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::PrepareMesh(
  vtkInformationVector** inputVector, bool allowEmpty, bool& empty)
{
  vtkInternals& in = *this->Internals;
  vtkCurvedQuadraticSceneCache& cache = in.Cache;
  vtkDataObject* data = vtkDataObject::GetData(inputVector[0], 0);
  empty = allowEmpty && data && CellCount(data) == 0;
  in.HaveField = false;
  in.Input = nullptr;
  if (empty)
  {
    return vtkCurvedQuadraticDistributed::OK;
  }
  // Mesh tables, BVH, the field and its tables (each cached until what it
  // depends on changes). An abort returns an empty output and no error.
  vtkUnstructuredGrid* input = cache.ResolveInput(this, data);
  in.Input = input;
  if (!input)
  {
    return vtkCurvedQuadraticDistributed::FAILED;
  }
  if (!cache.UpdateMesh(this, input, this->SkipUnsupportedCells, this->SkipInvalidCells))
  {
    if (allowEmpty && !this->GetAbortExecute() && cache.NoTetrahedra())
    {
      // A piece with nothing to draw (only faces, or every cell skipped).
      empty = true;
      in.Input = nullptr;
      return vtkCurvedQuadraticDistributed::OK;
    }
    return this->GetAbortExecute() ? vtkCurvedQuadraticDistributed::ABORTED
                                   : vtkCurvedQuadraticDistributed::FAILED;
  }
  int association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
  vtkAbstractArray* scalars = this->GetInputAbstractArrayToProcess(0, input, association);
  // The surface of a mesh without data is drawn in one colour; an array asked
  // for by name must still be there.
  vtkInformation* arrayInfo = this->GetInputArrayInformation(0);
  in.HaveField = scalars || this->Representation != SURFACE ||
    (arrayInfo && arrayInfo->Has(vtkDataObject::FIELD_NAME()));
  in.CellField = association == vtkDataObject::FIELD_ASSOCIATION_CELLS;
  if (in.HaveField &&
    !cache.UpdateField(this, scalars, association, this->VectorMode, this->VectorComponent, true))
  {
    return this->GetAbortExecute() ? vtkCurvedQuadraticDistributed::ABORTED
                                   : vtkCurvedQuadraticDistributed::FAILED;
  }
  return vtkCurvedQuadraticDistributed::OK;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticRayCaster::PrepareFrame(
  vtkFrame& frame, const double bounds[6], const double range[2], double diagonal, bool empty)
{
  vtkInternals& in = *this->Internals;
  vtkCurvedQuadraticSceneCache& cache = in.Cache;
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  const cq::Mesh& mesh = cache.GetMesh();
  const bool surface = this->Representation == SURFACE;
  frame.IsSurface = surface;
  const bool haveField = in.HaveField || (empty && !surface);
  const bool iso = !surface && this->BlendMode == ISOSURFACE_BLEND;
  if (iso && in.CellField && !empty)
  {
    vtkErrorMacro("ISOSURFACE_BLEND needs point data: the cell array is constant in each "
                  "element, it has no iso surfaces");
    return false;
  }
  if (iso && !this->GatherIsoValues(range))
  {
    return false;
  }
  if (this->Method != EXACT && this->SampleDistance > 0 &&
    !(this->SampleDistance >= kMinimumSampleFraction * diagonal))
  {
    // At most 1e6 samples along the mesh's diagonal: a ray's work stays bounded.
    vtkErrorMacro("SampleDistance " << this->SampleDistance << " is below "
                                    << kMinimumSampleFraction << " of the mesh's diagonal ("
                                    << diagonal << "); use 0 for diagonal / 500");
    return false;
  }

  // The transfer function: resampled curves within their share of
  // MaximumError, and within a tenth of an overriding integration tolerance
  // (the integrator runs across the resampled points, whose corners must stay
  // below what it resolves).
  cq::TransferFunction& tf = frame.TF;
  std::string why;
  double resampleTolerance = cq::kResampleShare * this->MaximumError;
  if (this->IntegrationTolerance > 0)
  {
    resampleTolerance = std::min(resampleTolerance, 0.1 * this->IntegrationTolerance);
  }
  const double fieldScale = empty ? 1.0 : cache.GetFieldScale();
  if (haveField &&
    !vtkCurvedQuadraticTransferFunction::Convert(
      this->VolumeProperty, range, diagonal, tf, why, fieldScale, resampleTolerance))
  {
    vtkErrorMacro("VolumeProperty: " << why);
    return false;
  }
  cq::CameraRays& camera = frame.Camera;
  if (!vtkCurvedQuadraticCamera::MakeRays(this->Camera, bounds, W, H, mesh.Origin, camera, why))
  {
    vtkErrorMacro("Camera: " << why);
    return false;
  }
  if (!this->CheckRayLengths())
  {
    return false;
  }
  cq::TraceInputs& trace = frame.Trace;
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
  // Lit volumes: the light of a point, c D + S, is at most this bright.
  trace.Light = MakeLighting(this->VolumeProperty, camera);
  const bool lit = !surface && this->BlendMode == COMPOSITE_BLEND && this->Method == EXACT;
  trace.Shade = lit && this->VolumeProperty && this->VolumeProperty->GetShade(0);
  ConvertGradientOpacity(lit ? this->VolumeProperty : nullptr, in.GradientOpacity);
  trace.GradientOpacity = in.GradientOpacity.Active() ? &in.GradientOpacity : nullptr;
  const double brightest = trace.Shade
    ? tf.ColorScale * std::max(1.0, trace.Light.Ambient + trace.Light.Diffuse) +
      trace.Light.Specular
    : tf.ColorScale;
  trace.Options.TerminationTransmittance = this->Method != EXACT
    ? std::max(this->TerminationTransmittance, std::numeric_limits<double>::min())
    : std::max(std::min(this->TerminationTransmittance,
                 cq::kTerminationShare * this->MaximumError / brightest),
        1e-3 * integrationTolerance);
  if (!empty && trace.Options.Method == cq::TraceMethod::Paper &&
    !cache.PrepareTessellation(this, this->TessellationLevel))
  {
    return false;
  }
  // Leave out the elements this transfer function makes invisible, where
  // there are enough of them (cq::ComputeCulling; culled rays take the face
  // hits, whose image it changes no bit of); depth and segment counts report
  // every element.
  // The paper's method traces every element, as published: its tessellated
  // faces can disagree with the true elements that BuildSegments' inversions
  // see, and there leaving elements out could change which one a ray is in.
  if (!empty && !this->ComputeDepth && !this->ComputeSegmentCounts &&
    trace.Options.Method != cq::TraceMethod::Paper && !surface &&
    this->BlendMode == COMPOSITE_BLEND)
  {
    frame.Culling = cq::ComputeCulling(cache.GetScene(), cache.GetFieldTables().Bounds.data(), tf);
  }
  trace.Options.Blend = static_cast<cq::BlendMode>(this->BlendMode);
  trace.Scene = &cache.GetScene();
  trace.Field = haveField && !empty ? cache.GetField().data() : nullptr;
  trace.Tables = &cache.GetFieldTables();
  trace.IsoValues = in.IsoValues.data();
  trace.NumberOfIsoValues = iso ? static_cast<int>(in.IsoValues.size()) : 0;
  trace.FieldScale = range[1] > range[0]
    ? range[1] - range[0]
    : std::max(std::abs(range[0]), std::numeric_limits<double>::min());
  // No fit beats the rounding of the field's own values: a near-constant field
  // (solver noise on a constant, a range of a few ulps) is fitted to that, not
  // halved to the kernel's depth limit in every segment.
  const double magnitude = std::max(std::abs(range[0]), std::abs(range[1]));
  trace.FieldFloor = kFieldRoundOffUlps * std::numeric_limits<double>::epsilon() * magnitude;
  if (haveField)
  {
    // Lit volumes count the steps (cq::kStepWidth): a field error reaches
    // their pixels through the light too, beyond what the first-order bound
    // covers (with the steps left out, 4.4 E at E = 1e-5 on the benchmark's
    // lit twisted ramp).
    const bool litVolume = trace.Shade || trace.GradientOpacity;
    trace.Sensitivity = cq::SensitivityToField(tf, trace.FieldScale, litVolume);
    trace.ProjectionSlope = cq::ProjectionSensitivity(tf);
    trace.HaveSensitivity = true;
  }
  trace.Transfer = &tf;
  trace.Culling = frame.Culling.Active() ? &frame.Culling : nullptr;
  // An abort is seen within one piece of a segment, however slow a pixel is.
  trace.Cancel = [](void* abort)
  { return static_cast<std::atomic<bool>*>(abort)->load(std::memory_order_relaxed); };
  trace.CancelContext = &in.Abort;
  if (surface && !empty)
  {
    if (in.MaskBuild != cache.GetNumberOfMeshBuilds())
    {
      in.Boundary = cq::MakeBoundaryMasks(cache.GetScene());
      in.MaskBuild = cache.GetNumberOfMeshBuilds();
    }
    cq::SurfaceInputs& surfaceIn = frame.Surface;
    surfaceIn.Scene = &cache.GetScene();
    surfaceIn.Boundary = &in.Boundary;
    surfaceIn.Field = trace.Field;
    surfaceIn.Transfer = haveField ? &tf : nullptr;
    std::copy(this->SurfaceColor, this->SurfaceColor + 3, surfaceIn.Color);
    surfaceIn.Light = trace.Light;
    surfaceIn.Edges = this->EdgeVisibility;
    surfaceIn.EdgeWidth = this->EdgeWidth;
    std::copy(this->EdgeColor, this->EdgeColor + 3, surfaceIn.EdgeColor);
  }
  // The whole mesh's bounds in this rank's frame, a little wider (an upper
  // bound of any ray's length in the mesh: distributed runs).
  const double pad = 1e-9 * diagonal;
  for (int i = 0; i < 3; ++i)
  {
    frame.LengthBox.Min[i] = bounds[2 * i] - mesh.Origin[i] - pad;
    frame.LengthBox.Max[i] = bounds[2 * i + 1] - mesh.Origin[i] + pad;
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  if (!this->Superclass::RequestUpdateExtent(request, inputVector, outputVector))
  {
    return 0;
  }
  vtkCurvedQuadraticDistributed::RequestPiece(
    this->Controller, inputVector[0]->GetInformationObject(0));
  return 1;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  vtkInternals& in = *this->Internals;
  vtkCurvedQuadraticSceneCache& cache = in.Cache;
  in.Last = cq::TraceStats();
  in.LastFragments = in.LastBytesSent = in.LastMergedPixels = 0;
  output->Initialize();
  if (vtkMultiProcessController* controller =
        vtkCurvedQuadraticDistributed::Active(this->Controller))
  {
    return this->RenderDistributed(controller, inputVector, output);
  }

  // Settings first: they need no data.
  if (!this->CheckSettings())
  {
    return 0;
  }
  bool empty = false;
  const int status = this->PrepareMesh(inputVector, false, empty);
  if (status != vtkCurvedQuadraticDistributed::OK)
  {
    return status == vtkCurvedQuadraticDistributed::ABORTED ? 1 : 0;
  }
  const double unitRange[2] = { 0, 1 };
  double bounds[6];
  cache.GetBounds(bounds);
  vtkFrame frame;
  if (!this->PrepareFrame(frame, bounds, in.HaveField ? cache.GetFieldRange() : unitRange,
        cache.GetScene().Size, false))
  {
    return 0;
  }

  // The outputs, then the tiles.
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  const vtkIdType npix = static_cast<vtkIdType>(W) * H;
  output->SetExtent(0, W - 1, 0, H - 1, 0, 0);
  output->SetSpacing(1, 1, 1);
  output->SetOrigin(0, 0, 0);
  Outputs out(npix, this->ComputeDepth, this->ComputeSegmentCounts);
  TileRenderer tiles{ frame.Trace, frame.IsSurface ? &frame.Surface : nullptr, frame.Camera,
    in.RayLengths.empty() ? nullptr : in.RayLengths.data(),
    { this->Background[0], this->Background[1], this->Background[2] }, out.RGBA->GetPointer(0),
    out.Colors->GetPointer(0), out.Depth ? out.Depth->GetPointer(0) : nullptr,
    out.Counts ? out.Counts->GetPointer(0) : nullptr, (W + kTile - 1) / kTile, {}, {} };
  this->RenderTiles(tiles, (H + kTile - 1) / kTile, cache.GetProgressAfterBuild());
  in.Last = tiles.Totals();
  out.AttachTo(output);
  return 1;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticRayCaster::RenderDistributed(
  vtkMultiProcessController* controller, vtkInformationVector** inputVector, vtkImageData* output)
{
  namespace D = vtkCurvedQuadraticDistributed;
  vtkInternals& in = *this->Internals;
  vtkCurvedQuadraticSceneCache& cache = in.Cache;
  const int rank = controller->GetLocalProcessId();
  const int nranks = controller->GetNumberOfProcesses();
  // Every rank takes every step below, whatever its own state, and the steps
  // that can fail end in an agreement: no rank waits on one that left.
  D::Agreement agree(this, controller);

  // This rank's piece (none is fine).
  bool empty = false;
  D::Status status = D::FAILED;
  if (this->CheckSettings())
  {
    status = static_cast<D::Status>(this->PrepareMesh(inputVector, true, empty));
    if (empty)
    {
      agree.Clear(); // the intake's "no tetrahedra" of a piece is no failure
    }
  }
  if ((status = agree(status)) != D::OK)
  {
    return status == D::ABORTED ? 1 : 0;
  }

  // The whole mesh's bounds and field range.
  double bounds[6];
  cache.GetBounds(bounds);
  const bool anyCells = D::ReduceBounds(controller, bounds, !empty);
  double range[2] = { 0, 1 };
  if (in.HaveField)
  {
    std::copy(cache.GetFieldRange(), cache.GetFieldRange() + 2, range);
  }
  if (!D::ReduceRange(controller, range, in.HaveField))
  {
    range[0] = 0;
    range[1] = 1;
  }
  if (!anyCells)
  {
    agree.Fail(
      "Input mesh: no rank has cells (all " + std::to_string(nranks) + " pieces are empty)");
    return 0;
  }
  double diagonal = 0;
  for (int i = 0; i < 3; ++i)
  {
    diagonal += (bounds[2 * i + 1] - bounds[2 * i]) * (bounds[2 * i + 1] - bounds[2 * i]);
  }
  diagonal = std::max(std::sqrt(diagonal), std::numeric_limits<double>::min());
  vtkFrame frame;
  status = this->PrepareFrame(frame, bounds, range, diagonal, empty) ? D::OK : D::FAILED;
  if (agree(status) != D::OK)
  {
    return 0;
  }
  frame.Trace.CollectFragments = true;
  frame.Trace.LengthBox = &frame.LengthBox;
  if (frame.IsSurface)
  {
    // The surface is the whole mesh's: the faces between pieces are not on it.
    const std::vector<uint8_t> shared = D::SharedBoundaryFaces(
      controller, empty ? nullptr : &cache.GetMesh(), empty ? nullptr : in.Input->GetPoints());
    if (!empty)
    {
      in.Boundary = cq::MakeBoundaryMasks(cache.GetScene(), shared.data());
      in.MaskBuild = -1; // the other pieces may change without this one
    }
  }

  // This rank's fragments.
  const int W = this->ImageSize[0], H = this->ImageSize[1];
  const vtkIdType npix = static_cast<vtkIdType>(W) * H;
  const bool projection = !frame.IsSurface &&
    (this->BlendMode == MAXIMUM_INTENSITY_BLEND || this->BlendMode == MINIMUM_INTENSITY_BLEND ||
      this->BlendMode == AVERAGE_INTENSITY_BLEND);
  std::vector<cq::ProjectionState> states(projection ? static_cast<size_t>(npix) : 0);
  std::vector<int> counts(this->ComputeSegmentCounts ? static_cast<size_t>(npix) : 0, 0);
  FragmentRenderer tiles{ frame.Trace, frame.IsSurface ? &frame.Surface : nullptr, frame.Camera,
    in.RayLengths.empty() ? nullptr : in.RayLengths.data(), this->ComputeDepth,
    this->MaximumNumberOfFragments, projection ? states.data() : nullptr,
    counts.empty() ? nullptr : counts.data(), (W + kTile - 1) / kTile, {}, {}, {}, {} };
  if (!empty)
  {
    this->RenderTiles(tiles, (H + kTile - 1) / kTile, cache.GetProgressAfterBuild());
  }
  if (agree(this->GetAbortExecute() ? D::ABORTED : D::OK) != D::OK)
  {
    return 1;
  }
  agree.Release();
  cq::TraceStats& last = in.Last;
  for (const cq::TraceStats& st : tiles.Stats)
  {
    last.Hits += st.Hits;
    last.Segments += st.Segments;
    last.SkippedSegments += st.SkippedSegments;
    last.FieldEvaluations += st.FieldEvaluations;
    last.FitFailures += st.FitFailures;
    last.WalkFallbacks += st.WalkFallbacks;
  }
  for (vtkIdType m : tiles.Merged)
  {
    in.LastMergedPixels += m;
  }
  if (in.LastMergedPixels > 0)
  {
    vtkWarningMacro("rank " << rank << " of " << nranks << ": " << in.LastMergedPixels
                            << " pixels had more than MaximumNumberOfFragments ("
                            << this->MaximumNumberOfFragments
                            << ") fragments here; their farther ones were composited into one");
  }

  // Each pixel's fragments in order (one thread traced each pixel, in order).
  std::vector<uint16_t> count(static_cast<size_t>(npix), 0);
  for (const std::vector<PixelFragment>& v : tiles.Out)
  {
    for (const PixelFragment& pf : v)
    {
      ++count[pf.Pixel];
    }
  }
  std::vector<vtkIdType> begin(static_cast<size_t>(npix) + 1, 0);
  for (vtkIdType p = 0; p < npix; ++p)
  {
    begin[p + 1] = begin[p] + count[p];
  }
  std::vector<cq::RayFragment> frags(static_cast<size_t>(begin[npix]));
  {
    std::vector<vtkIdType> at(begin.begin(), begin.end() - 1);
    for (std::vector<PixelFragment>& v : tiles.Out)
    {
      for (const PixelFragment& pf : v)
      {
        frags[at[pf.Pixel]++] = pf.Fragment;
      }
      std::vector<PixelFragment>().swap(v);
    }
  }
  in.LastFragments = static_cast<vtkIdType>(frags.size());

  // The image: composited over the ranks, on rank 0.
  vtkCurvedQuadraticFragmentCompositor::LocalImage local;
  local.Width = W;
  local.Height = H;
  local.Count = std::move(count);
  local.Begin = std::move(begin);
  local.Fragments = std::move(frags);
  local.Projection = std::move(states);
  local.SegmentCounts = std::move(counts);
  vtkCurvedQuadraticFragmentCompositor::Settings how;
  how.Mode = static_cast<cq::BlendMode>(this->BlendMode);
  how.Projection = projection;
  how.Surface = frame.IsSurface;
  how.Transfer = &frame.TF;
  std::copy(this->Background, this->Background + 3, how.Background);
  std::unique_ptr<Outputs> out;
  if (rank == 0)
  {
    output->SetExtent(0, W - 1, 0, H - 1, 0, 0);
    output->SetSpacing(1, 1, 1);
    output->SetOrigin(0, 0, 0);
    out.reset(new Outputs(npix, this->ComputeDepth, this->ComputeSegmentCounts));
  }
  in.LastBytesSent = vtkCurvedQuadraticFragmentCompositor::Composite(controller, local, how,
    out ? out->RGBA->GetPointer(0) : nullptr, out ? out->Colors->GetPointer(0) : nullptr,
    out && out->Depth ? out->Depth->GetPointer(0) : nullptr,
    out && out->Counts ? out->Counts->GetPointer(0) : nullptr);
  if (out)
  {
    out->AttachTo(output); // the other ranks' outputs stay empty
  }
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
  const char* blends[] = { "COMPOSITE_BLEND", "MAXIMUM_INTENSITY_BLEND", "MINIMUM_INTENSITY_BLEND",
    "AVERAGE_INTENSITY_BLEND", "ADDITIVE_BLEND", "ISOSURFACE_BLEND", "SLICE_BLEND" };
  os << indent << "BlendMode: "
     << (this->BlendMode >= 0 && this->BlendMode <= 6 ? blends[this->BlendMode] : "(unknown)")
     << " (" << this->BlendMode << ")\n";
  os << indent << "Representation: " << (this->Representation == SURFACE ? "SURFACE" : "VOLUME")
     << "\n";
  os << indent << "SurfaceColor: " << this->SurfaceColor[0] << ", " << this->SurfaceColor[1] << ", "
     << this->SurfaceColor[2] << "\n";
  os << indent << "EdgeVisibility: " << this->EdgeVisibility << "\n";
  os << indent << "EdgeWidth: " << this->EdgeWidth << "\n";
  os << indent << "EdgeColor: " << this->EdgeColor[0] << ", " << this->EdgeColor[1] << ", "
     << this->EdgeColor[2] << "\n";
  os << indent << "RayLengths: " << (this->Internals->RayLengths.empty() ? "none" : "set") << "\n";
  os << indent << "Controller: " << this->Controller;
  if (this->Controller)
  {
    os << " (" << this->Controller->GetNumberOfProcesses() << " processes)";
  }
  os << "\n";
  os << indent << "MaximumNumberOfFragments: " << this->MaximumNumberOfFragments << "\n";
}
