// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticVolumeMapper while the user interacts: rays every
// ImageSampleDistance pixels resampled to the viewport, the distance adapted
// to the volume's allocated render time (AutoAdjustSampleDistances), still
// renders at full resolution, opaque geometry still cutting coarse rays.
// Offscreen render windows under xvfb-run. Nothing here is timed: the
// adaptation is driven by allocated times so small (or so large) that any
// measured render time lands on the clamps.
//
// The sample grid (vtkCurvedQuadraticVolumeMapper.h): for d >= 1 the cast
// image's pixel (i, j) is the ray of viewport pixel (i d, j d), so with an
// integer d those viewport pixels are the full-resolution ones.
#include "cqMapperTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkSphereSource.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

namespace
{
// Odd sizes: the last column and row lie beyond the last coarse ray for even d.
constexpr int kWidth = 201;
constexpr int kHeight = 151;

using cqmaptest::ChannelDiff;
using cqmaptest::Pixel;

/// The paper's twisted mesh in a kWidth x kHeight offscreen window (`ramp`:
/// cqrender's ramp, else the paper's peaks).
struct Scene : cqmaptest::MapperScene
{
  explicit Scene(bool ramp = false)
    : MapperScene(kWidth, kHeight, ramp)
  {
  }
};

bool IsLit(const unsigned char* p)
{
  return p[0] + p[1] + p[2] > 0;
}

const float* RGBA(vtkImageData* cast, int i, int j)
{
  auto* rgba = vtkArrayDownCast<vtkFloatArray>(cast->GetPointData()->GetArray("RGBA"));
  int dims[3];
  cast->GetDimensions(dims);
  return rgba->GetPointer(4 * (static_cast<vtkIdType>(j) * dims[0] + i));
}

/// Per pixel: does the (2 r + 1)^2 window around it hold both covered
/// (alpha > 0) and uncovered pixels of a full-resolution cast? Those pixels
/// are the silhouette's.
std::vector<char> NearSilhouette(vtkImageData* fullCast, int r)
{
  std::vector<char> near(kWidth * kHeight, 0);
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      bool covered = false, empty = false;
      for (int y = std::max(0, j - r); y <= std::min(kHeight - 1, j + r); ++y)
      {
        for (int x = std::max(0, i - r); x <= std::min(kWidth - 1, i + r); ++x)
        {
          (RGBA(fullCast, x, y)[3] > 0 ? covered : empty) = true;
        }
      }
      near[j * kWidth + i] = covered && empty;
    }
  }
  return near;
}

/// Pixels of `mask` eroded (grow < 0) or dilated (grow > 0) by |grow| pixels
/// (square neighbourhood).
std::vector<char> Morph(const std::vector<char>& mask, int grow)
{
  const int r = std::abs(grow);
  std::vector<char> out(mask.size(), 0);
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      bool any = false, all = true;
      for (int y = j - r; y <= j + r; ++y)
      {
        for (int x = i - r; x <= i + r; ++x)
        {
          const bool in = x >= 0 && y >= 0 && x < kWidth && y < kHeight && mask[y * kWidth + x];
          any = any || in;
          all = all && in;
        }
      }
      out[j * kWidth + i] = grow > 0 ? any : all;
    }
  }
  return out;
}
}

//------------------------------------------------------------------------------
// A fixed ImageSampleDistance (AutoAdjust off): the cast image has
// floor((W - 1) / d) + 1 x floor((H - 1) / d) + 1 rays (ceil(W / d) for an
// integer d); for an integer d the cast rays are the full-resolution rays of
// pixels (d i, d j), so the window equals the full-resolution one there (to
// 1 level: 8-bit rounding of RGBA equal to the integration tolerance). Elsewhere, away from the
// outer silhouette (more than d pixels from it), the bilinear image differs
// from the full-resolution one by at most 0.75 levels on average and by more
// than 10 levels in at most 1% of those pixels: the ramp's colours vary
// smoothly, but where parts of the twisted mesh pass in front of others the
// thickness along the rays has creases that a coarse grid rounds off (up to
// about 30 levels at d = 3, measured). Below 1 the pixel is the mean of its
// rays, to the same bounds.
TEST(VolumeMapperInteractive, FixedImageSampleDistance)
{
  Scene scene(true);
  scene.Mapper->AutoAdjustSampleDistancesOff();
  auto full = scene.Grab();
  auto fullCast = scene.LastCast();
  int dims[3];
  fullCast->GetDimensions(dims);
  ASSERT_EQ(dims[0], kWidth);
  ASSERT_EQ(dims[1], kHeight);
  int lit = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      lit += IsLit(Pixel(full, i, j));
    }
  }
  ASSERT_GT(lit, 5000);

  vtkIdType casts = scene.Mapper->GetNumberOfRayCasts();
  for (const float d : { 2.0f, 3.0f, 2.5f, 0.5f })
  {
    SCOPED_TRACE("ImageSampleDistance " + std::to_string(d));
    scene.Mapper->SetImageSampleDistance(d);
    auto image = scene.Grab();
    EXPECT_EQ(scene.Mapper->GetImageSampleDistance(), d) << "AutoAdjust is off";
    EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), ++casts);
    auto cast = scene.LastCast();
    cast->GetDimensions(dims);
    const int w = d < 1 ? int(std::floor(kWidth / d)) : int(std::floor((kWidth - 1) / d)) + 1;
    const int h = d < 1 ? int(std::floor(kHeight / d)) : int(std::floor((kHeight - 1) / d)) + 1;
    EXPECT_EQ(dims[0], w);
    EXPECT_EQ(dims[1], h);
    EXPECT_EQ(dims[2], 1);
    if (d == 2)
    {
      EXPECT_EQ(w, (kWidth + 1) / 2); // ceil(W / 2)
      EXPECT_EQ(h, (kHeight + 1) / 2);
    }
    if (dims[0] != w || dims[1] != h)
    {
      continue;
    }

    // Integer d: the coarse rays are full-resolution rays (to round-off in
    // their directions), and their pixels show them unchanged.
    if (d == std::floor(d))
    {
      const int step = static_cast<int>(d);
      float worstRGBA = 0;
      int worstPixel = 0;
      for (int j = 0; j < h; ++j)
      {
        for (int i = 0; i < w; ++i)
        {
          const float* a = RGBA(cast, i, j);
          const float* b = RGBA(fullCast, step * i, step * j);
          for (int c = 0; c < 4; ++c)
          {
            worstRGBA = std::max(worstRGBA, std::abs(a[c] - b[c]));
          }
          worstPixel = std::max(worstPixel,
            ChannelDiff(Pixel(image, step * i, step * j), Pixel(full, step * i, step * j)));
        }
      }
      // Round-off apart, so equal up to the integrator's tolerance (two
      // answers each within it; measured: below 1e-5).
      EXPECT_LE(worstRGBA, 2 * scene.Mapper->GetIntegrationTolerance());
      EXPECT_LE(worstPixel, 1);
    }

    // Away from the silhouette: the interpolation error of a smooth image.
    const std::vector<char> near = NearSilhouette(fullCast, static_cast<int>(std::ceil(d)));
    int beyond = 0, compared = 0;
    double sum = 0;
    for (int j = 0; j < kHeight; ++j)
    {
      for (int i = 0; i < kWidth; ++i)
      {
        if (near[j * kWidth + i])
        {
          continue;
        }
        const int diff = ChannelDiff(Pixel(image, i, j), Pixel(full, i, j));
        beyond += diff > 10;
        sum += diff;
        ++compared;
      }
    }
    EXPECT_GT(compared, kWidth * kHeight / 2);
    EXPECT_LE(sum / compared, 0.75);
    EXPECT_LE(beyond, compared / 100);
  }

  // Back to one ray per pixel: the full-resolution image again.
  scene.Mapper->SetImageSampleDistance(1);
  auto again = scene.Grab();
  int worst = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      worst = std::max(worst, ChannelDiff(Pixel(again, i, j), Pixel(full, i, j)));
    }
  }
  EXPECT_EQ(worst, 0);
}

//------------------------------------------------------------------------------
// AutoAdjust (default on): a render window asking for a million frames per
// second gives the volume an allocated time of about a microsecond, so the
// distance grows to the maximum (any cast takes longer); a still render
// (VTK's StillUpdateRate, 0.0001: 10000 s) returns to the minimum, casts
// again at full resolution although the camera did not move, and an unchanged
// still view is then not cast again.
TEST(VolumeMapperInteractive, AutoAdjustFollowsTheAllocatedRenderTime)
{
  Scene scene;
  EXPECT_TRUE(scene.Mapper->GetAutoAdjustSampleDistances());
  scene.Grab(); // the window's default DesiredUpdateRate, 0.0001: a still render
  EXPECT_GE(scene.Volume->GetAllocatedRenderTime(), 1000);
  EXPECT_EQ(scene.Mapper->GetImageSampleDistance(), 1.0f);
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 1);
  int dims[3];
  scene.Mapper->GetRayCaster()->GetOutput()->GetDimensions(dims);
  EXPECT_EQ(dims[0], kWidth);
  EXPECT_EQ(dims[1], kHeight);

  scene.Window->SetDesiredUpdateRate(1e6); // as the interactor does, at 15
  for (int frame = 0; frame < 3; ++frame)
  {
    scene.Camera()->Azimuth(5);
    scene.Grab();
    EXPECT_LT(scene.Volume->GetAllocatedRenderTime(), 1e-5);
    const float d = scene.Mapper->GetImageSampleDistance();
    EXPECT_GT(d, 1.0f) << "frame " << frame;
    EXPECT_LE(d, scene.Mapper->GetMaximumImageSampleDistance()) << "frame " << frame;
    EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 2 + frame);
    scene.Mapper->GetRayCaster()->GetOutput()->GetDimensions(dims);
    EXPECT_EQ(dims[0], int(std::floor((kWidth - 1) / d)) + 1) << "frame " << frame;
    EXPECT_EQ(dims[1], int(std::floor((kHeight - 1) / d)) + 1) << "frame " << frame;
  }
  scene.Mapper->SetMaximumImageSampleDistance(4);
  scene.Camera()->Azimuth(5);
  scene.Grab();
  EXPECT_GT(scene.Mapper->GetImageSampleDistance(), 1.0f);
  EXPECT_LE(scene.Mapper->GetImageSampleDistance(), 4.0f);
  const vtkIdType interactiveCasts = scene.Mapper->GetNumberOfRayCasts();

  // Still: the camera as it was for the last interactive frame.
  scene.Window->SetDesiredUpdateRate(0.0001);
  auto still = scene.Grab();
  EXPECT_EQ(scene.Mapper->GetImageSampleDistance(), scene.Mapper->GetMinimumImageSampleDistance());
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), interactiveCasts + 1)
    << "the still render reused the coarse image";
  scene.Mapper->GetRayCaster()->GetOutput()->GetDimensions(dims);
  EXPECT_EQ(dims[0], kWidth);
  EXPECT_EQ(dims[1], kHeight);
  auto reference = scene.RayCast();
  auto* colors =
    vtkArrayDownCast<vtkUnsignedCharArray>(reference->GetPointData()->GetArray("Colors"));
  ASSERT_NE(colors, nullptr);
  int worst = 0, lit = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const unsigned char* c = colors->GetPointer(4 * (j * kWidth + i));
      worst = std::max(worst, ChannelDiff(c, Pixel(still, i, j)));
      lit += IsLit(c);
    }
  }
  EXPECT_GT(lit, 2000);
  EXPECT_LE(worst, 1) << "the still frame is the full-resolution image";

  scene.Grab();
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), interactiveCasts + 1)
    << "an unchanged still view was cast again";
  EXPECT_EQ(scene.Mapper->GetImageSampleDistance(), 1.0f);

  // A minimum above 1 holds for still renders too.
  scene.Mapper->SetMinimumImageSampleDistance(2);
  scene.Grab();
  EXPECT_EQ(scene.Mapper->GetImageSampleDistance(), 2.0f);
  scene.Mapper->GetRayCaster()->GetOutput()->GetDimensions(dims);
  EXPECT_EQ(dims[0], (kWidth + 1) / 2);
}

//------------------------------------------------------------------------------
// The rule itself, with the mapper's own measured times as input (nothing is
// asserted about how long anything takes): each render's distance is the
// previous one times sqrt(previous TimeToDraw / allocated time), clamped.
// An allocated time of a quarter of the still render's time asks for half
// the rays in each direction: d = 2.
TEST(VolumeMapperInteractive, AutoAdjustRule)
{
  Scene scene;
  scene.Mapper->SetMaximumImageSampleDistance(100);
  scene.Grab();
  ASSERT_EQ(scene.Mapper->GetImageSampleDistance(), 1.0f);
  const double still = scene.Mapper->GetTimeToDraw();
  ASSERT_GT(still, 0);
  scene.Window->SetDesiredUpdateRate(4 / still);
  double expected = 2;
  for (int frame = 0; frame < 3; ++frame)
  {
    scene.Camera()->Azimuth(3);
    scene.Grab();
    // One renderer, one prop: the volume gets the whole 1 / DesiredUpdateRate.
    const double allocated = scene.Volume->GetAllocatedRenderTime();
    EXPECT_NEAR(allocated, still / 4, 1e-6 * still);
    EXPECT_NEAR(scene.Mapper->GetImageSampleDistance(), expected, 1e-4 * expected)
      << "frame " << frame;
    const double d = scene.Mapper->GetImageSampleDistance();
    const double time = scene.Mapper->GetTimeToDraw();
    expected = std::min(100.0, std::max(1.0, d * std::sqrt(time / allocated)));
  }
}

//------------------------------------------------------------------------------
// The setters clamp as vtkUnstructuredGridVolumeRayCastMapper's do (distances
// to [0.1, 100], AutoAdjust to {0, 1}), modify only on a change, and PrintSelf
// says them.
TEST(VolumeMapperInteractive, SettersClampAndPrint)
{
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  EXPECT_EQ(mapper->GetImageSampleDistance(), 1.0f);
  EXPECT_EQ(mapper->GetMinimumImageSampleDistance(), 1.0f);
  EXPECT_EQ(mapper->GetMaximumImageSampleDistance(), 10.0f);
  EXPECT_EQ(mapper->GetAutoAdjustSampleDistances(), 1);

  mapper->SetImageSampleDistance(0.01f);
  EXPECT_EQ(mapper->GetImageSampleDistance(), 0.1f);
  mapper->SetImageSampleDistance(1000.0f);
  EXPECT_EQ(mapper->GetImageSampleDistance(), 100.0f);
  mapper->SetMinimumImageSampleDistance(-1.0f);
  EXPECT_EQ(mapper->GetMinimumImageSampleDistance(), 0.1f);
  mapper->SetMaximumImageSampleDistance(500.0f);
  EXPECT_EQ(mapper->GetMaximumImageSampleDistance(), 100.0f);
  mapper->SetAutoAdjustSampleDistances(7);
  EXPECT_EQ(mapper->GetAutoAdjustSampleDistances(), 1);
  mapper->SetAutoAdjustSampleDistances(-2);
  EXPECT_EQ(mapper->GetAutoAdjustSampleDistances(), 0);
  mapper->AutoAdjustSampleDistancesOn();
  EXPECT_EQ(mapper->GetAutoAdjustSampleDistances(), 1);

  vtkMTimeType t = mapper->GetMTime();
  mapper->SetImageSampleDistance(100.0f); // clamped to what it is
  EXPECT_EQ(mapper->GetMTime(), t);
  mapper->SetImageSampleDistance(2.5f);
  EXPECT_GT(mapper->GetMTime(), t);

  mapper->SetMinimumImageSampleDistance(1.5f);
  mapper->SetMaximumImageSampleDistance(7.0f);
  mapper->AutoAdjustSampleDistancesOff();
  std::ostringstream printed;
  mapper->Print(printed);
  const std::string text = printed.str();
  EXPECT_NE(text.find("ImageSampleDistance: 2.5\n"), std::string::npos) << text;
  EXPECT_NE(text.find("MinimumImageSampleDistance: 1.5\n"), std::string::npos) << text;
  EXPECT_NE(text.find("MaximumImageSampleDistance: 7\n"), std::string::npos) << text;
  EXPECT_NE(text.find("AutoAdjustSampleDistances: 0\n"), std::string::npos) << text;
}

//------------------------------------------------------------------------------
// Opaque geometry in front of the volume cuts the coarse rays too: with rays
// every 4 pixels, the pixels of an unlit sphere between the camera and the
// mesh more than 4 pixels inside its silhouette show the sphere alone,
// although the volume is lit behind them; pixels more than 4 pixels outside
// it are the coarse volume alone. Without IntermixIntersectingGeometry the
// volume covers the sphere (the check can fail).
TEST(VolumeMapperInteractive, OpaqueGeometryStopsCoarseRays)
{
  Scene scene;
  double p[3], f[3], bounds[6];
  scene.Camera()->GetPosition(p);
  scene.Camera()->GetFocalPoint(f);
  scene.Source->Update();
  scene.Source->GetOutput()->GetBounds(bounds);
  const double radius = 0.5 *
    std::sqrt(std::pow(bounds[1] - bounds[0], 2) + std::pow(bounds[3] - bounds[2], 2) +
      std::pow(bounds[5] - bounds[4], 2));
  const double distance =
    std::sqrt(std::pow(p[0] - f[0], 2) + std::pow(p[1] - f[1], 2) + std::pow(p[2] - f[2], 2));
  // A sphere of a quarter of the mesh's radius just in front of its bounding
  // sphere (centred on the focal point), seen before every part of the mesh.
  const double r = 0.25 * radius;
  ASSERT_GT(distance, radius + 3 * r) << "the camera is too close for the sphere to fit";
  double centre[3];
  for (int k = 0; k < 3; ++k)
  {
    centre[k] = f[k] + (radius + 1.5 * r) * (p[k] - f[k]) / distance;
  }
  const double fc[3] = { 0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
    0.5 * (bounds[4] + bounds[5]) };
  ASSERT_LT(
    std::sqrt(std::pow(fc[0] - f[0], 2) + std::pow(fc[1] - f[1], 2) + std::pow(fc[2] - f[2], 2)),
    0.5 * r)
    << "the camera does not look at the mesh's centre";
  vtkNew<vtkSphereSource> sphere;
  sphere->SetCenter(centre);
  sphere->SetRadius(r);
  sphere->SetThetaResolution(48);
  sphere->SetPhiResolution(24);
  vtkNew<vtkPolyDataMapper> sphereMapper;
  sphereMapper->SetInputConnection(sphere->GetOutputPort());
  vtkNew<vtkActor> actor;
  actor->SetMapper(sphereMapper);
  actor->GetProperty()->SetColor(1.0, 0.5, 0.0);
  actor->GetProperty()->LightingOff(); // one flat colour: every pixel of it is the same
  scene.Renderer->AddActor(actor);

  const int d = 4;
  scene.Mapper->AutoAdjustSampleDistancesOff();
  scene.Mapper->SetImageSampleDistance(d);

  scene.Volume->VisibilityOff();
  auto sphereOnly = scene.Grab();
  scene.Volume->VisibilityOn();
  actor->VisibilityOff();
  auto volumeOnly = scene.Grab();
  actor->VisibilityOn();
  auto both = scene.Grab();
  int dims[3];
  scene.Mapper->GetRayCaster()->GetOutput()->GetDimensions(dims);
  EXPECT_EQ(dims[0], (kWidth - 1) / d + 1);

  std::vector<char> covered(kWidth * kHeight, 0);
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      covered[j * kWidth + i] = IsLit(Pixel(sphereOnly, i, j));
    }
  }
  const std::vector<char> inside = Morph(covered, -(d + 1));
  const std::vector<char> outside = Morph(covered, d + 1);
  int insideLit = 0, insideWorst = 0, outsideWorst = 0, outsideLit = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const int k = j * kWidth + i;
      if (inside[k])
      {
        insideLit += IsLit(Pixel(volumeOnly, i, j));
        insideWorst =
          std::max(insideWorst, ChannelDiff(Pixel(both, i, j), Pixel(sphereOnly, i, j)));
      }
      else if (!outside[k])
      {
        outsideLit += IsLit(Pixel(volumeOnly, i, j));
        outsideWorst =
          std::max(outsideWorst, ChannelDiff(Pixel(both, i, j), Pixel(volumeOnly, i, j)));
      }
    }
  }
  EXPECT_GT(insideLit, 200) << "the volume must be behind the sphere for this to test anything";
  EXPECT_EQ(insideWorst, 0) << "volume drawn over the opaque sphere";
  EXPECT_GT(outsideLit, 500);
  EXPECT_EQ(outsideWorst, 0) << "the sphere changed the volume away from its edge";

  // The control: rays that ignore the sphere cover it.
  scene.Mapper->IntermixIntersectingGeometryOff();
  auto over = scene.Grab();
  int overDiffering = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      overDiffering +=
        inside[j * kWidth + i] && ChannelDiff(Pixel(over, i, j), Pixel(sphereOnly, i, j)) > 2;
    }
  }
  EXPECT_GT(overDiffering, 100);
}
