// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticVolumeMapper in offscreen render windows (run under xvfb-run):
// compositing with an opaque sphere, a textured cut plane beside the volume,
// the acceleration structure kept across camera changes, agreement with the
// ray caster's own image, scalar selection, the volume's matrix and errors.
//
// Baseline images (Testing/Baselines/Rendering/<name>.png) are compared per
// pixel: a pixel differs when one of its channels differs by more than
// kPixelTolerance levels; the test fails when more than kMaxDifferingFraction
// of the pixels differ or the mean channel difference exceeds kMaxMeanDiff.
// The tolerance absorbs rasterisation and lighting differences of other
// OpenGL drivers at polygon edges; the volume itself is computed on the CPU
// and is the same everywhere up to round-off. A missing or failing baseline
// writes the image to CQ_TEST_OUTPUT_DIR; CQ_UPDATE_BASELINES=1 writes the
// baselines instead (look at them before committing).
#include "cqMapperTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkCommand.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkImageMapToColors.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkPNGReader.h"
#include "vtkPNGWriter.h"
#include "vtkPlaneSource.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkSphereSource.h"
#include "vtkTexture.h"
#include "vtkTransform.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace
{
constexpr int kWidth = 200;
constexpr int kHeight = 150;
constexpr int kPixelTolerance = 8;
constexpr double kMaxDifferingFraction = 0.005;
constexpr double kMaxMeanDiff = 0.5;

using MessageCounter = cqtest::MessageObserver; // errors and warnings an object emits

using cqmaptest::ChannelDiff;
using cqmaptest::CountDiffering;
using cqmaptest::CountLit;
using cqmaptest::MakeSphere;
using cqmaptest::Pixel;
using cqmaptest::SphereHit;

/// The paper's twisted mesh in a kWidth x kHeight offscreen window.
struct Scene : cqmaptest::MapperScene
{
  Scene()
    : MapperScene(kWidth, kHeight)
  {
  }
};

/// Largest RGB difference between a window image and a ray caster's
/// "Colors", and the caster's lit pixels.
void CompareToCast(vtkImageData* image, vtkImageData* cast, int& worst, int& lit)
{
  auto* colors = vtkArrayDownCast<vtkUnsignedCharArray>(cast->GetPointData()->GetArray("Colors"));
  ASSERT_NE(colors, nullptr);
  worst = 0;
  lit = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const unsigned char* c = colors->GetPointer(4 * (j * kWidth + i));
      worst = std::max(worst, ChannelDiff(c, Pixel(image, i, j)));
      lit += c[0] + c[1] + c[2] > 0;
    }
  }
}

void WritePNG(vtkImageData* image, const std::string& path)
{
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputData(image);
  writer->SetFileName(path.c_str());
  writer->Write();
}

/// The comparison described at the top of this file.
::testing::AssertionResult MatchesBaseline(vtkImageData* image, const std::string& name)
{
  const std::string baseline = std::string(CQ_BASELINE_DIR) + "/" + name + ".png";
  const std::string output = std::string(CQ_TEST_OUTPUT_DIR) + "/" + name + ".png";
  const char* update = std::getenv("CQ_UPDATE_BASELINES");
  if (update && std::string(update) == "1")
  {
    WritePNG(image, baseline);
    return ::testing::AssertionSuccess() << "baseline written: " << baseline;
  }
  if (!std::ifstream(baseline).good())
  {
    WritePNG(image, output);
    return ::testing::AssertionFailure()
      << "no baseline " << baseline << "; the image is in " << output;
  }
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(baseline.c_str());
  reader->Update();
  vtkImageData* ref = reader->GetOutput();
  int dims[3], refDims[3];
  image->GetDimensions(dims);
  ref->GetDimensions(refDims);
  const int refComps = ref->GetNumberOfScalarComponents();
  if (dims[0] != refDims[0] || dims[1] != refDims[1] || refComps < 3)
  {
    WritePNG(image, output);
    return ::testing::AssertionFailure()
      << "baseline " << baseline << " is " << refDims[0] << " x " << refDims[1] << " with "
      << refComps << " components, the image " << dims[0] << " x " << dims[1]
      << "; the image is in " << output;
  }
  long differing = 0;
  double sum = 0;
  int worst = 0;
  for (int j = 0; j < dims[1]; ++j)
  {
    for (int i = 0; i < dims[0]; ++i)
    {
      const unsigned char* a = Pixel(image, i, j);
      const unsigned char* b = static_cast<const unsigned char*>(ref->GetScalarPointer(i, j, 0));
      int d = 0;
      for (int c = 0; c < 3; ++c)
      {
        const int dc = std::abs(int(a[c]) - int(b[c]));
        sum += dc;
        d = std::max(d, dc);
      }
      worst = std::max(worst, d);
      differing += d > kPixelTolerance;
    }
  }
  const double npix = double(dims[0]) * dims[1];
  const double mean = sum / (3 * npix);
  std::ostringstream report;
  report << name << ": " << differing << " of " << npix << " pixels differ by more than "
         << kPixelTolerance << " levels (largest " << worst << "), mean difference " << mean;
  if (differing > kMaxDifferingFraction * npix || mean > kMaxMeanDiff)
  {
    WritePNG(image, output);
    return ::testing::AssertionFailure() << report.str() << "; the image is in " << output;
  }
  return ::testing::AssertionSuccess() << report.str();
}

}

//------------------------------------------------------------------------------
// (1) An opaque sphere intersecting the volume: where the sphere is in front
// of the mesh the pixel is the sphere's alone; where the whole volume lies in
// front of the sphere, the pixel is the volume's integral composited over it.
TEST(VolumeMapper, OpaqueSphereIntersectingTheVolume)
{
  Scene scene;
  // Through the back and the top of the mesh: in front of it at the top,
  // behind all of it at the back, inside it in between.
  const double centre[3] = { -0.2, 0.6, 0.2 };
  const double radius = 0.5;
  auto sphere = MakeSphere(centre, radius);
  scene.Renderer->AddActor(sphere);

  scene.Volume->VisibilityOff();
  auto sphereOnly = scene.Grab();
  scene.Volume->VisibilityOn();
  auto both = scene.Grab();
  EXPECT_TRUE(MatchesBaseline(both, "VolumeMapperSphere"));

  // References from the ray caster: the first mesh hit, the whole integral,
  // and the integral up to the analytic sphere (outer bound of the polygons).
  auto depth = scene.RayCast(true);
  auto full = scene.RayCast();
  std::vector<float> outer(kWidth * kHeight, std::numeric_limits<float>::max());
  std::vector<double> inner(kWidth * kHeight, -1);
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      double o[3], d[3];
      cqmaptest::PixelRay(scene.Camera(), i, j, kWidth, kHeight, o, d);
      const double t = SphereHit(o, d, centre, radius);
      if (t >= 0)
      {
        outer[j * kWidth + i] = static_cast<float>(t);
      }
      // The 64 x 32 polygons lie between the sphere and one of 0.99 its radius.
      inner[j * kWidth + i] = SphereHit(o, d, centre, 0.99 * radius);
    }
  }
  auto clipped = scene.RayCast(false, outer.data());
  vtkDataArray* meshDepth = depth->GetPointData()->GetArray("Depth");
  vtkDataArray* fullRGBA = full->GetPointData()->GetArray("RGBA");
  vtkDataArray* clippedRGBA = clipped->GetPointData()->GetArray("RGBA");
  ASSERT_NE(meshDepth, nullptr);
  ASSERT_NE(fullRGBA, nullptr);
  ASSERT_NE(clippedRGBA, nullptr);

  int inFront = 0, inFrontOverMesh = 0, behind = 0, partly = 0;
  int worstFront = 0, worstBehind = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const int p = j * kWidth + i;
      if (inner[p] < 0)
      {
        continue; // not surely a sphere pixel
      }
      const double mesh = meshDepth->GetComponent(p, 0);
      const unsigned char* s = Pixel(sphereOnly, i, j);
      const unsigned char* b = Pixel(both, i, j);
      if (mesh < 0 || inner[p] < mesh)
      {
        // The polygons are hit before the mesh: the sphere's colour alone.
        ++inFront;
        inFrontOverMesh += mesh >= 0;
        worstFront = std::max(worstFront, ChannelDiff(s, b));
        continue;
      }
      double fr[4], cr[4];
      fullRGBA->GetTuple(p, fr);
      clippedRGBA->GetTuple(p, cr);
      double gap = 0;
      for (int c = 0; c < 4; ++c)
      {
        gap = std::max(gap, std::abs(fr[c] - cr[c]));
      }
      if (gap < 1e-6 && fr[3] > 0.05)
      {
        // All of the volume's light is emitted before the sphere: full over it.
        ++behind;
        unsigned char expect[3];
        for (int c = 0; c < 3; ++c)
        {
          const double v = fr[c] + (1 - fr[3]) * s[c] / 255.0;
          expect[c] = static_cast<unsigned char>(std::min(1.0, std::max(0.0, v)) * 255 + 0.5);
        }
        worstBehind = std::max(worstBehind, ChannelDiff(expect, b));
      }
      else if (gap > 0.05)
      {
        ++partly; // part of the volume is hidden by the sphere
      }
    }
  }
  // Enough pixels of each kind for the checks to mean something.
  EXPECT_GT(inFrontOverMesh, 150) << "sphere pixels in front of the mesh";
  EXPECT_GT(behind, 150) << "sphere pixels behind the whole volume";
  EXPECT_GT(partly, 150) << "sphere pixels inside the volume";
  EXPECT_LE(worstFront, 1) << "over " << inFront << " pixels where the sphere is in front";
  EXPECT_LE(worstBehind, 2) << "over " << behind << " pixels where the sphere is behind";

  // Without the depth buffer the whole volume is composited over the sphere.
  scene.Mapper->IntermixIntersectingGeometryOff();
  auto over = scene.Grab();
  int worstOver = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      double fr[4];
      fullRGBA->GetTuple(j * kWidth + i, fr);
      const unsigned char* s = Pixel(sphereOnly, i, j);
      unsigned char expect[3];
      for (int c = 0; c < 3; ++c)
      {
        const double v = fr[c] + (1 - fr[3]) * s[c] / 255.0;
        expect[c] = static_cast<unsigned char>(std::min(1.0, std::max(0.0, v)) * 255 + 0.5);
      }
      worstOver = std::max(worstOver, ChannelDiff(expect, Pixel(over, i, j)));
    }
  }
  EXPECT_LE(worstOver, 2);
  EXPECT_GT(CountDiffering(both, over, 2), 500);
}

//------------------------------------------------------------------------------
// (2) The cutter's plane, colour mapped with its mask, as a texture on a plane
// beside the volume.
TEST(VolumeMapper, CutPlaneTextureBesideTheVolume)
{
  Scene scene;
  const double o[3] = { -0.75, -0.75, 0.1 }, p1[3] = { 0.75, -0.75, 0.1 },
               p2[3] = { -0.75, 0.75, 0.1 };
  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputConnection(scene.Source->GetOutputPort());
  cutter->SetOrigin(o);
  cutter->SetPoint1(p1);
  cutter->SetPoint2(p2);
  cutter->SetResolution(96, 96);
  cutter->Update();
  vtkImageData* cut = cutter->GetOutput();
  vtkDataArray* mask = cut->GetPointData()->GetArray("vtkValidPointMask");
  ASSERT_NE(mask, nullptr);
  ASSERT_NE(cut->GetPointData()->GetArray("f"), nullptr);

  vtkNew<vtkColorTransferFunction> colors;
  vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(colors, 0.0, 0.6);
  vtkNew<vtkImageMapToColors> map;
  map->SetInputConnection(cutter->GetOutputPort());
  map->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "f");
  map->SetLookupTable(colors);
  map->SetOutputFormatToRGB();
  map->Update();
  vtkNew<vtkImageData> texImage;
  texImage->DeepCopy(map->GetOutput());
  // Samples outside the mesh are dark gray.
  auto* rgb = vtkArrayDownCast<vtkUnsignedCharArray>(texImage->GetPointData()->GetScalars());
  ASSERT_NE(rgb, nullptr);
  int outside = 0;
  for (vtkIdType k = 0; k < rgb->GetNumberOfTuples(); ++k)
  {
    if (mask->GetComponent(k, 0) == 0)
    {
      ++outside;
      for (int c = 0; c < 3; ++c)
      {
        rgb->SetComponent(k, c, 60);
      }
    }
  }
  EXPECT_GT(outside, 0);
  EXPECT_LT(outside, rgb->GetNumberOfTuples());

  vtkNew<vtkTexture> texture;
  texture->SetInputData(texImage);
  texture->InterpolateOn();
  const double shift = 1.7; // beside the volume, along x
  vtkNew<vtkPlaneSource> plane;
  plane->SetOrigin(o[0] + shift, o[1], o[2]);
  plane->SetPoint1(p1[0] + shift, p1[1], p1[2]);
  plane->SetPoint2(p2[0] + shift, p2[1], p2[2]);
  vtkNew<vtkPolyDataMapper> planeMapper;
  planeMapper->SetInputConnection(plane->GetOutputPort());
  vtkNew<vtkActor> planeActor;
  planeActor->SetMapper(planeMapper);
  planeActor->SetTexture(texture);
  planeActor->GetProperty()->LightingOff(); // the texture's colours as they are
  scene.Renderer->AddActor(planeActor);
  scene.Renderer->ResetCamera();
  scene.Camera()->Zoom(1.3);

  auto image = scene.Grab();
  EXPECT_TRUE(MatchesBaseline(image, "VolumeMapperCutPlane"));

  // The plane's centre shows the colour of the cut's centre sample.
  double centre[4] = { 0.5 * (p1[0] + p2[0]) + shift, 0.5 * (p1[1] + p2[1]), o[2], 1 };
  scene.Renderer->SetWorldPoint(centre);
  scene.Renderer->WorldToDisplay();
  double display[3];
  scene.Renderer->GetDisplayPoint(display);
  const int pi = static_cast<int>(display[0]), pj = static_cast<int>(display[1]);
  ASSERT_TRUE(pi >= 0 && pi < kWidth && pj >= 0 && pj < kHeight);
  double value = cut->GetPointData()->GetArray("f")->GetComponent(48 * 96 + 48, 0);
  double expect[3];
  colors->GetColor(value, expect);
  const unsigned char want[3] = { static_cast<unsigned char>(expect[0] * 255 + 0.5),
    static_cast<unsigned char>(expect[1] * 255 + 0.5),
    static_cast<unsigned char>(expect[2] * 255 + 0.5) };
  EXPECT_LE(ChannelDiff(want, Pixel(image, pi, pj)), 12)
    << "value " << value << " at pixel " << pi << ", " << pj;
}

//------------------------------------------------------------------------------
// (3) A camera change re-casts the image with the same acceleration structure;
// an unchanged view is not cast again.
TEST(VolumeMapper, CameraChangeReusesTheAccelerationStructure)
{
  Scene scene;
  auto first = scene.Grab();
  EXPECT_GT(CountLit(first), 2000);
  EXPECT_EQ(scene.Mapper->GetRayCaster()->GetNumberOfMeshBuilds(), 1);
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 1);

  auto again = scene.Grab();
  EXPECT_EQ(CountDiffering(first, again, 0), 0);
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 1) << "an unchanged view was cast again";

  scene.Camera()->Azimuth(10);
  auto turned = scene.Grab();
  EXPECT_EQ(scene.Mapper->GetRayCaster()->GetNumberOfMeshBuilds(), 1);
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 2);
  EXPECT_GT(CountDiffering(first, turned, 2), 1000);

  // A new mesh is a rebuild.
  scene.Source->SetTwistAngle(1.2);
  scene.Grab();
  EXPECT_EQ(scene.Mapper->GetRayCaster()->GetNumberOfMeshBuilds(), 2);
}

//------------------------------------------------------------------------------
// (4) With nothing else in the renderer the window shows the ray caster's own
// "Colors", for parallel and perspective projection (and the horizontal view
// angle converted to the vertical one).
TEST(VolumeMapper, MatchesTheRayCaster)
{
  for (int mode = 0; mode < 3; ++mode)
  {
    Scene scene;
    vtkCamera* camera = scene.Camera();
    if (mode == 0)
    {
      camera->ParallelProjectionOn();
      camera->SetParallelScale(0.85);
    }
    auto image = scene.Grab();
    auto cast = scene.RayCast();
    if (mode == 2)
    {
      // Same vertical angle, given as a horizontal one: the same image.
      const double aspect = double(kWidth) / kHeight;
      const double h =
        2 * std::atan(std::tan(camera->GetViewAngle() * vtkMath::Pi() / 360) * aspect);
      camera->UseHorizontalViewAngleOn();
      camera->SetViewAngle(h * 180 / vtkMath::Pi());
      image = scene.Grab();
    }
    int worst = 0, lit = 0;
    CompareToCast(image, cast, worst, lit);
    EXPECT_GT(lit, 2000) << "mode " << mode;
    EXPECT_LE(worst, 1) << "mode " << mode << " (0 parallel, 1 perspective, 2 horizontal angle)";
  }
}

//------------------------------------------------------------------------------
// A camera whose focal point is set to its position (VTK moves it 1e-20 along
// the old direction, which rounds back to the position, and its matrices turn
// to NaN): one warning that names the camera and why, nothing drawn, no
// repeat on the next frame, and a good camera draws again.
TEST(VolumeMapper, CameraAtItsFocalPointIsNamed)
{
  Scene scene;
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  double p[3], f[3];
  scene.Camera()->GetPosition(p);
  scene.Camera()->GetFocalPoint(f);
  scene.Camera()->SetFocalPoint(p);
  scene.Grab();
  scene.Grab();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  EXPECT_EQ(messages->Warnings, 1);
  EXPECT_NE(
    messages->LastWarning.find("camera: the position equals the focal point"), std::string::npos)
    << messages->LastWarning;
  scene.Camera()->SetFocalPoint(f);
  EXPECT_GT(CountLit(scene.Grab()), 2000);
  EXPECT_EQ(messages->Warnings, 1);
}

//------------------------------------------------------------------------------
// Off-centre, sheared and horizontal-angle projections: the mapper's rays come
// from the renderer's matrices, so its image is the ray caster's of the same
// camera (up to the colour buffer's rounding), with no warning.
TEST(VolumeMapper, EveryProjectionMatchesTheRayCaster)
{
  for (int mode = 0; mode < 3; ++mode)
  {
    Scene scene;
    vtkNew<MessageCounter> messages;
    messages->Watch(scene.Mapper);
    vtkCamera* camera = scene.Camera();
    if (mode == 0)
    {
      camera->SetWindowCenter(0.3, -0.1);
    }
    else if (mode == 1)
    {
      camera->SetViewShear(0.2, 0.1, 1.0);
    }
    else
    {
      camera->UseHorizontalViewAngleOn();
      camera->ParallelProjectionOn();
      camera->SetParallelScale(0.9);
      camera->SetWindowCenter(-0.2, 0.1);
    }
    auto image = scene.Grab();
    auto cast = scene.RayCast();
    int worst = 0, lit = 0;
    CompareToCast(image, cast, worst, lit);
    EXPECT_GT(lit, 1000) << "mode " << mode;
    EXPECT_LE(worst, 1) << "mode " << mode << " (0 window centre, 1 view shear, 2 parallel)";
    EXPECT_EQ(messages->Warnings, 0) << messages->LastWarning;
    EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  }
}

//------------------------------------------------------------------------------
// The volume's matrix: a translated and uniformly scaled volume seen from a
// camera moved with it is the same picture; a non-uniform scale is refused.
TEST(VolumeMapper, VolumeMatrix)
{
  Scene reference;
  auto expected = reference.Grab();

  Scene moved;
  moved.Volume->SetPosition(0.4, -0.2, 0.3);
  moved.Volume->SetScale(2.0);
  vtkCamera* camera = moved.Camera();
  double p[3], f[3];
  camera->GetPosition(p);
  camera->GetFocalPoint(f);
  const double t[3] = { 0.4, -0.2, 0.3 };
  camera->SetPosition(2 * p[0] + t[0], 2 * p[1] + t[1], 2 * p[2] + t[2]);
  camera->SetFocalPoint(2 * f[0] + t[0], 2 * f[1] + t[1], 2 * f[2] + t[2]);
  auto image = moved.Grab();
  EXPECT_LE(CountDiffering(expected, image, 1), 0);

  // A sheared, non-uniformly scaled and rotated volume lands where VTK puts
  // the transformed mesh: the ray caster's image of the mesh with its points
  // moved by the volume's matrix, seen by the same camera. Lengths along the
  // rays are data lengths in the mapper and world lengths in the moved mesh,
  // so the opacity is made stiff (unit distance 1e-5): every ray that meets a
  // peak is opaque there and takes its colour, whatever the length scale.
  Scene stretched;
  vtkNew<MessageCounter> messages;
  messages->Watch(stretched.Mapper);
  stretched.Property->SetScalarOpacityUnitDistance(1e-5);
  vtkNew<vtkTransform> transform;
  transform->Translate(0.1, -0.05, 0.0);
  transform->RotateY(15);
  transform->Scale(1.0, 0.8, 1.4);
  vtkNew<vtkMatrix4x4> shear;
  shear->SetElement(0, 1, 0.25);
  shear->SetElement(2, 0, -0.15);
  transform->Concatenate(shear);
  stretched.Volume->SetUserTransform(transform);
  auto drawn = stretched.Grab();
  EXPECT_EQ(messages->Warnings, 0) << messages->LastWarning;
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;

  stretched.Source->Update();
  vtkNew<vtkUnstructuredGrid> movedGrid;
  movedGrid->DeepCopy(stretched.Source->GetOutput());
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkMatrix4x4* m = stretched.Volume->GetMatrix();
  for (vtkIdType k = 0; k < movedGrid->GetNumberOfPoints(); ++k)
  {
    double in[4] = { 0, 0, 0, 1 }, out[4];
    movedGrid->GetPoint(k, in);
    m->MultiplyPoint(in, out);
    points->InsertNextPoint(out[0] / out[3], out[1] / out[3], out[2] / out[3]);
  }
  movedGrid->SetPoints(points);
  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->SetInputData(movedGrid);
  caster->SetVolumeProperty(stretched.Property);
  caster->SetCamera(stretched.Camera());
  caster->SetImageSize(kWidth, kHeight);
  caster->Update();
  auto* colors =
    vtkArrayDownCast<vtkUnsignedCharArray>(caster->GetOutput()->GetPointData()->GetArray("Colors"));
  ASSERT_NE(colors, nullptr);
  int lit = 0, differing = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const unsigned char* c = colors->GetPointer(4 * (j * kWidth + i));
      lit += c[0] + c[1] + c[2] > 0;
      differing += ChannelDiff(c, Pixel(drawn, i, j)) > kPixelTolerance;
    }
  }
  EXPECT_GT(lit, 2000);
  // Rays grazing a peak's edge (opaque in one frame, not yet in the other).
  EXPECT_LE(differing, lit / 100) << "of " << lit << " lit pixels";
}

//------------------------------------------------------------------------------
// Scalar mode and array selection reach the ray caster.
TEST(VolumeMapper, ScalarSelection)
{
  Scene scene;
  scene.Source->Update();
  vtkNew<vtkUnstructuredGrid> grid;
  grid->ShallowCopy(scene.Source->GetOutput());
  vtkDataArray* f = grid->GetPointData()->GetScalars();
  ASSERT_NE(f, nullptr);
  vtkNew<vtkDoubleArray> g; // the field reversed over its range
  g->SetName("g");
  g->SetNumberOfTuples(f->GetNumberOfTuples());
  for (vtkIdType k = 0; k < f->GetNumberOfTuples(); ++k)
  {
    g->SetValue(k, 0.5625 - f->GetComponent(k, 0));
  }
  grid->GetPointData()->AddArray(g);
  scene.Mapper->SetInputData(grid);
  auto byDefault = scene.Grab();

  scene.Mapper->SetScalarModeToUsePointFieldData();
  scene.Mapper->SelectScalarArray("g");
  auto byName = scene.Grab();
  EXPECT_GT(CountDiffering(byDefault, byName, 2), 1000);

  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->SetInputData(grid);
  caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "g");
  caster->SetVolumeProperty(scene.Property);
  caster->SetCamera(scene.Camera());
  caster->SetImageSize(kWidth, kHeight);
  caster->Update();
  auto* colors =
    vtkArrayDownCast<vtkUnsignedCharArray>(caster->GetOutput()->GetPointData()->GetArray("Colors"));
  ASSERT_NE(colors, nullptr);
  int worst = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      worst =
        std::max(worst, ChannelDiff(colors->GetPointer(4 * (j * kWidth + i)), Pixel(byName, i, j)));
    }
  }
  EXPECT_LE(worst, 1);

  // The same array by index.
  int index = -1;
  grid->GetPointData()->GetArray("g", index);
  scene.Mapper->SelectScalarArray(index);
  auto byIndex = scene.Grab();
  EXPECT_EQ(CountDiffering(byName, byIndex, 0), 0);

  // Cell data: a constant per element renders.
  vtkNew<vtkDoubleArray> c;
  c->SetName("c");
  c->SetNumberOfTuples(grid->GetNumberOfCells());
  for (vtkIdType k = 0; k < grid->GetNumberOfCells(); ++k)
  {
    c->SetValue(k, 0.2 + 0.3 * ((k % 7) / 6.0));
  }
  grid->GetCellData()->AddArray(c);
  grid->Modified();
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  scene.Mapper->SetScalarModeToUseCellFieldData();
  scene.Mapper->SelectScalarArray("c");
  auto cells = scene.Grab();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  EXPECT_GT(CountLit(cells), 1000);

  // A missing array is the mapper's error, relayed from the ray caster.
  scene.Mapper->SelectScalarArray("nothing");
  auto missing = scene.Grab();
  EXPECT_GE(messages->Errors, 1);
  EXPECT_NE(messages->LastError.find("Ray caster: Scalar array 'nothing'"), std::string::npos)
    << messages->LastError;
  EXPECT_EQ(CountLit(missing), 0);
}

//------------------------------------------------------------------------------
// Bad state is reported, never a crash; the window still renders the rest.
TEST(VolumeMapper, ErrorsWithoutCrashing)
{
  Scene scene;
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  scene.Mapper->RemoveAllInputConnections(0);
  const double centre[3] = { 0, 0, 0 };
  scene.Renderer->AddActor(MakeSphere(centre, 0.3));
  // Without input the volume has no bounds and the renderer culls it (VTK's
  // pipeline reports the missing connection); the rest is drawn.
  auto image = scene.Grab();
  EXPECT_GT(CountLit(image), 500) << "the sphere is still drawn";
  // Called anyway, the mapper says what is wrong.
  scene.Mapper->Render(scene.Renderer, scene.Volume);
  EXPECT_GE(messages->Errors, 1);
  EXPECT_NE(messages->LastError.find("No input"), std::string::npos) << messages->LastError;

  // Additive blending (vtkVolumeMapper's 4) is not supported.
  messages->Errors = 0;
  scene.Mapper->SetInputConnection(scene.Source->GetOutputPort());
  scene.Mapper->SetBlendMode(4);
  scene.Grab();
  EXPECT_GE(messages->Errors, 1);

  // Recovery: composite blending draws again.
  messages->Errors = 0;
  scene.Mapper->SetBlendModeToComposite();
  auto drawn = scene.Grab();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  EXPECT_GT(CountLit(drawn), CountLit(image));

  std::ostringstream printed;
  scene.Mapper->Print(printed);
  EXPECT_NE(printed.str().find("IntermixIntersectingGeometry"), std::string::npos);
  EXPECT_NE(printed.str().find("RayCaster"), std::string::npos);
}

// A render loop repeats a failure on every frame: the mapper says it once
// until the input, the mapper or the property changes (camera moves are not
// changes), and again after a frame that drew.
TEST(VolumeMapper, AnErrorIsReportedOnceUntilSomethingChanges)
{
  Scene scene;
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  scene.Mapper->SetBlendMode(4); // ADDITIVE_BLEND: not supported
  for (int k = 0; k < 3; ++k)
  {
    scene.Camera()->Azimuth(5);
    scene.Grab();
  }
  EXPECT_EQ(messages->Errors, 1) << messages->LastError;
  scene.Property->Modified();
  scene.Grab();
  EXPECT_EQ(messages->Errors, 2) << "a changed property tries again and says so";
  scene.Mapper->SetBlendModeToComposite();
  EXPECT_GT(CountLit(scene.Grab()), 2000);
  scene.Mapper->SetBlendMode(4);
  scene.Grab();
  EXPECT_EQ(messages->Errors, 3) << "after a good frame the same failure is news";

  // The ray caster's errors (an inverted element), relayed once too.
  Scene bad;
  vtkNew<MessageCounter> relayed;
  relayed->Watch(bad.Mapper);
  bad.Source->Update();
  vtkNew<vtkUnstructuredGrid> inverted;
  inverted->DeepCopy(bad.Source->GetOutput());
  cqtest::InvertCell(inverted, 7);
  bad.Mapper->SetInputData(inverted);
  for (int k = 0; k < 3; ++k)
  {
    bad.Camera()->Elevation(5);
    bad.Grab();
  }
  EXPECT_EQ(relayed->Errors, 1) << relayed->LastError;
  EXPECT_NE(relayed->LastError.find("inverted"), std::string::npos) << relayed->LastError;
}

// The accuracy settings forward to the mapper's ray caster, and the mapper's
// MTime moves only when the caster's value changes: a value the caster clamps
// to the one it already has (Method 7 -> SAMPLED twice) is no change.
TEST(VolumeMapper, ForwardedSettingsModifyOnlyOnChange)
{
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  mapper->SetFieldTolerance(1e-6);
  EXPECT_EQ(mapper->GetRayCaster()->GetFieldTolerance(), 1e-6);
  vtkMTimeType t = mapper->GetMTime();
  mapper->SetFieldTolerance(1e-6);
  EXPECT_EQ(mapper->GetMTime(), t);
  mapper->SetMethod(7);
  EXPECT_EQ(mapper->GetMethod(), vtkCurvedQuadraticRayCaster::SAMPLED);
  EXPECT_GT(mapper->GetMTime(), t);
  t = mapper->GetMTime();
  mapper->SetMethod(7);
  EXPECT_EQ(mapper->GetMTime(), t) << "a clamped, unchanged value modified the mapper";
}
