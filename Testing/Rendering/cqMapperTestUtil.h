// SPDX-License-Identifier: BSD-3-Clause
// Shared by the volume mapper's tests (Testing/Rendering): the display kept
// open under Xvfb, the paper's twisted mesh in an offscreen window, the ray
// caster's own image of the same view, pixel comparisons, the contract's
// pixel rays and opaque actors whose hits are known in closed form.
#ifndef cqMapperTestUtil_h
#define cqMapperTestUtil_h

#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkMath.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkSphereSource.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace cqmaptest
{
/// Xvfb resets when its last client disconnects and refuses connections while
/// it does, so a window opened right after another one closed could fail
/// ("bad X server connection"). One window held open for the whole run
/// keeps a client connected.
class DisplayKeeper : public ::testing::Environment
{
public:
  void SetUp() override
  {
    this->Window = vtkSmartPointer<vtkRenderWindow>::New();
    this->Window->SetOffScreenRendering(1);
    this->Window->SetSize(8, 8);
    this->Window->Render(); // opens the display
  }
  void TearDown() override { this->Window = nullptr; }

private:
  vtkSmartPointer<vtkRenderWindow> Window;
};
// Each test program is one translation unit: registered once.
[[maybe_unused]] inline ::testing::Environment* const kDisplayKeeper =
  ::testing::AddGlobalTestEnvironment(new DisplayKeeper);

/// The paper's twisted mesh (320 curved tets) in a width x height offscreen
/// window. `ramp`: cqrender's "ramp" transfer function (opacity 0.2 -> 0.8,
/// cool to warm, unit distance diagonal / 20), smooth inside the mesh;
/// otherwise the paper's peaks.
struct MapperScene
{
  vtkNew<vtkRenderWindow> Window;
  vtkNew<vtkRenderer> Renderer;
  vtkNew<vtkCurvedQuadraticPaperSource> Source;
  vtkNew<vtkCurvedQuadraticVolumeMapper> Mapper;
  vtkNew<vtkVolumeProperty> Property;
  vtkNew<vtkVolume> Volume;
  const int Width, Height;

  MapperScene(int width, int height, bool ramp = false)
    : Width(width)
    , Height(height)
  {
    this->Window->SetOffScreenRendering(1);
    this->Window->SetMultiSamples(0); // identical rasterisation on every run
    this->Window->SetSize(width, height);
    this->Window->AddRenderer(this->Renderer);
    this->Renderer->SetBackground(0, 0, 0);
    if (ramp)
    {
      this->Source->Update();
      vtkUnstructuredGrid* grid = this->Source->GetOutput();
      double range[2];
      grid->GetPointData()->GetScalars()->GetRange(range);
      vtkNew<vtkColorTransferFunction> color;
      color->SetColorSpaceToDiverging();
      color->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
      color->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
      vtkNew<vtkPiecewiseFunction> opacity;
      opacity->AddPoint(range[0], 0.2);
      opacity->AddPoint(range[1], 0.8);
      this->Property->SetColor(color);
      this->Property->SetScalarOpacity(opacity);
      this->Property->SetScalarOpacityUnitDistance(grid->GetLength() / 20);
    }
    else
    {
      vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
        vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Property);
    }
    this->Mapper->SetInputConnection(this->Source->GetOutputPort());
    this->Volume->SetMapper(this->Mapper);
    this->Volume->SetProperty(this->Property);
    this->Renderer->AddVolume(this->Volume);
    vtkCurvedQuadraticPaperSource::ConfigureCamera(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Renderer->GetActiveCamera());
  }

  vtkCamera* Camera() { return this->Renderer->GetActiveCamera(); }

  /// Renders and reads the window back (RGB, j = 0 the bottom row).
  vtkSmartPointer<vtkImageData> Grab()
  {
    this->Renderer->ResetCameraClippingRange();
    this->Window->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(this->Window);
    grab->SetInputBufferTypeToRGB();
    grab->ShouldRerenderOff();
    grab->Update();
    auto image = vtkSmartPointer<vtkImageData>::New();
    image->DeepCopy(grab->GetOutput());
    return image;
  }

  /// A copy of the mapper's last cast image.
  vtkSmartPointer<vtkImageData> LastCast()
  {
    auto image = vtkSmartPointer<vtkImageData>::New();
    image->DeepCopy(this->Mapper->GetRayCaster()->GetOutput());
    return image;
  }

  /// The ray caster's own full-resolution image of the same view (black
  /// background), drawn as the mapper is set to draw (representation, blend
  /// mode, surface and edge settings); optionally with "Depth" and ray lengths.
  vtkSmartPointer<vtkImageData> RayCast(bool depth = false, const float* lengths = nullptr)
  {
    vtkNew<vtkCurvedQuadraticRayCaster> caster;
    caster->SetInputConnection(this->Source->GetOutputPort());
    caster->SetInputArrayToProcess(
      0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS_THEN_CELLS, vtkDataSetAttributes::SCALARS);
    caster->SetVolumeProperty(this->Property);
    caster->SetCamera(this->Camera());
    caster->SetImageSize(this->Width, this->Height);
    vtkCurvedQuadraticVolumeMapper* m = this->Mapper;
    caster->SetRepresentation(m->GetRepresentation());
    caster->SetBlendMode(m->GetBlendMode());
    caster->SetSurfaceColor(m->GetSurfaceColor());
    caster->SetEdgeVisibility(m->GetEdgeVisibility());
    caster->SetEdgeWidth(m->GetEdgeWidth());
    caster->SetEdgeColor(m->GetEdgeColor());
    caster->SetComputeDepth(depth);
    if (lengths)
    {
      caster->SetRayLengths(lengths, this->Width, this->Height);
    }
    caster->Update();
    auto image = vtkSmartPointer<vtkImageData>::New();
    image->DeepCopy(caster->GetOutput());
    return image;
  }
};

inline const unsigned char* Pixel(vtkImageData* image, int i, int j)
{
  return static_cast<const unsigned char*>(image->GetScalarPointer(i, j, 0));
}

/// The largest difference of the first n channels.
inline int ChannelDiff(const unsigned char* a, const unsigned char* b, int n = 3)
{
  int d = 0;
  for (int c = 0; c < n; ++c)
  {
    d = std::max(d, std::abs(int(a[c]) - int(b[c])));
  }
  return d;
}

/// Pixels whose RGB differ by more than `tolerance` levels (images of one size).
inline int CountDiffering(vtkImageData* a, vtkImageData* b, int tolerance)
{
  int dims[3];
  a->GetDimensions(dims);
  int n = 0;
  for (int j = 0; j < dims[1]; ++j)
  {
    for (int i = 0; i < dims[0]; ++i)
    {
      n += ChannelDiff(Pixel(a, i, j), Pixel(b, i, j)) > tolerance;
    }
  }
  return n;
}

/// Pixels that are not the black background.
inline int CountLit(vtkImageData* a)
{
  int dims[3];
  a->GetDimensions(dims);
  const unsigned char black[3] = { 0, 0, 0 };
  int n = 0;
  for (int j = 0; j < dims[1]; ++j)
  {
    for (int i = 0; i < dims[0]; ++i)
    {
      n += ChannelDiff(Pixel(a, i, j), black) > 0;
    }
  }
  return n;
}

/// The contract's ray (docs/design.md) of pixel (i, j) of a w x h image seen
/// by a perspective camera (direction normalised).
inline void PixelRay(vtkCamera* camera, int i, int j, int w, int h, double origin[3], double dir[3])
{
  double p[3], f[3], up[3], fwd[3], right[3], u[3];
  camera->GetPosition(p);
  camera->GetFocalPoint(f);
  camera->GetViewUp(up);
  for (int k = 0; k < 3; ++k)
  {
    fwd[k] = f[k] - p[k];
  }
  vtkMath::Normalize(fwd);
  vtkMath::Cross(fwd, up, right);
  vtkMath::Normalize(right);
  vtkMath::Cross(right, fwd, u);
  const double x = (i + 0.5) / w * 2 - 1, y = (j + 0.5) / h * 2 - 1;
  const double aspect = double(w) / h;
  const double t = std::tan(camera->GetViewAngle() * vtkMath::Pi() / 360);
  for (int k = 0; k < 3; ++k)
  {
    origin[k] = p[k];
    dir[k] = fwd[k] + x * t * aspect * right[k] + y * t * u[k];
  }
  vtkMath::Normalize(dir);
}

/// First hit of a ray (unit direction) with a sphere, -1 on a miss.
inline double SphereHit(const double o[3], const double d[3], const double c[3], double r)
{
  const double oc[3] = { o[0] - c[0], o[1] - c[1], o[2] - c[2] };
  const double b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
  const double q = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - r * r;
  const double disc = b * b - q;
  if (disc < 0)
  {
    return -1;
  }
  const double t = -b - std::sqrt(disc);
  return t >= 0 ? t : -1;
}

/// An opaque, lit sphere actor (64 x 32 polygons: they lie between the
/// sphere and one of 0.99 its radius).
inline vtkSmartPointer<vtkActor> MakeSphere(const double centre[3], double radius)
{
  vtkNew<vtkSphereSource> sphere;
  sphere->SetCenter(centre[0], centre[1], centre[2]);
  sphere->SetRadius(radius);
  sphere->SetThetaResolution(64);
  sphere->SetPhiResolution(32);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(sphere->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.85, 0.85, 0.9);
  return actor;
}
} // namespace cqmaptest

#endif
