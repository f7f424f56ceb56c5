// SPDX-License-Identifier: BSD-3-Clause
// Settings whose cost has no natural bound get a documented range, and a
// value outside it is one clear error before any work: the paper method's
// TessellationLevel (a ray's work and the memory grow as its square per
// curved face), the SAMPLED and PAPER sample distance (samples along the
// mesh), the EXACT tolerances (work to meet a tolerance below double
// precision). Inside the range the filters work and report the memory they
// hold; TestTimeBound times the ends of the ranges.
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticSceneCache.h"

#include "vtkCamera.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>

namespace
{
using Clock = std::chrono::steady_clock;

// The paper's twisted tetrahedra (320 at resolution 4), its property and camera.
struct Twisted
{
  vtkNew<vtkCurvedQuadraticPaperSource> Source;
  vtkNew<vtkVolumeProperty> Property;
  vtkNew<vtkCamera> Camera;
  explicit Twisted(int resolution = 4)
  {
    this->Source->SetSceneToTwistedCubes();
    this->Source->SetResolution(resolution);
    this->Source->Update();
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Property);
    vtkCurvedQuadraticPaperSource::ConfigureCamera(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Camera);
  }
  vtkSmartPointer<vtkCurvedQuadraticRayCaster> Caster(int w, int h)
  {
    return cqtest::MakeCaster(this->Source->GetOutput(), this->Camera, this->Property, w, h);
  }
};

// One update: the number of errors, the last one, and the seconds it took.
struct Outcome
{
  int Errors = 0;
  std::string Error;
  double Seconds = 0;
};

Outcome UpdateOnce(vtkAlgorithm* alg)
{
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(alg);
  const auto t0 = Clock::now();
  alg->Modified();
  alg->Update();
  Outcome o;
  o.Seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  o.Errors = msg->Errors;
  o.Error = msg->LastError;
  alg->RemoveObservers(vtkCommand::ErrorEvent);
  alg->RemoveObservers(vtkCommand::WarningEvent);
  return o;
}
} // namespace

// TessellationLevel 65, above [1, 64], is refused at once by both filters
// (a ray tests up to 65^2 triangles per curved face it meets); 64 renders and
// its tessellation is in the reported memory.
TEST(SettingsBounds, TessellationLevelIsBounded)
{
  Twisted t;
  auto rc = t.Caster(16, 16);
  rc->SetMethodToPaper();
  rc->SetTessellationLevel(vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel + 1);
  Outcome o = UpdateOnce(rc);
  std::printf("[ bounds ] TessellationLevel 65: %.3f s, error: %s\n", o.Seconds,
    cqtest::MessageText(o.Error).c_str());
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "TessellationLevel 65 is outside [1, 64]")) << o.Error;
  EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0);
  EXPECT_LT(o.Seconds, 1.0 * CQ_TIME_GUARD_SCALE);

  rc->SetTessellationLevel(20);
  o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 0) << o.Error;
  const size_t at20 = rc->GetAccelerationMemory();
  rc->SetTessellationLevel(vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel);
  o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 0) << o.Error;
  EXPECT_GT(cqtest::MaxAlpha(cqtest::Grab(rc)), 0.05);
  // 64 instead of 20: 2145 instead of 231 vertices and 64 instead of 20 row
  // boxes per curved face are now held (over 100 curved faces).
  EXPECT_GT(rc->GetAccelerationMemory(), at20 + 100 * ((2145 - 231) * 24 + (64 - 20) * 48));

  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputConnection(t.Source->GetOutputPort());
  cutter->SetMethod(vtkCurvedQuadraticCutter::PAPER);
  cutter->SetTessellationLevel(1000);
  cutter->SetResolution(16, 16);
  o = UpdateOnce(cutter);
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "TessellationLevel 1000 is outside [1, 64]")) << o.Error;
  cutter->SetTessellationLevel(vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel);
  o = UpdateOnce(cutter);
  EXPECT_EQ(o.Errors, 0) << o.Error;
}

// Level 64, inside [1, 64], would take ~2.4 GiB for the 29160 tetrahedra of
// resolution 18: refused before any allocation, naming the memory and the
// limit.
TEST(SettingsBounds, TessellationMemoryIsBounded)
{
  Twisted t(18);
  auto rc = t.Caster(4, 4);
  Outcome o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 0) << o.Error;
  const size_t before = rc->GetAccelerationMemory();
  rc->SetMethodToPaper();
  rc->SetTessellationLevel(vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel);
  o = UpdateOnce(rc);
  std::printf("[ bounds ] TessellationLevel 64, 29160 tets: %.3f s, error: %s\n", o.Seconds,
    cqtest::MessageText(o.Error).c_str());
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "TessellationLevel 64 needs")) << o.Error;
  EXPECT_TRUE(cqtest::Contains(o.Error, "2048 MiB limit")) << o.Error;
  EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0);
  EXPECT_EQ(rc->GetAccelerationMemory(), before) << "nothing tessellated";
  EXPECT_LT(o.Seconds, 1.0 * CQ_TIME_GUARD_SCALE);

  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputConnection(t.Source->GetOutputPort());
  cutter->SetMethod(vtkCurvedQuadraticCutter::PAPER);
  cutter->SetTessellationLevel(vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel);
  cutter->SetResolution(4, 4);
  o = UpdateOnce(cutter);
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "TessellationLevel 64 needs")) << o.Error;
}

// A sample every 1e-12 (1e12 samples along the mesh) is refused at once, and
// so is one just below 2e-4 of the diagonal (5000 samples along it); 2e-4
// itself renders (TestTimeBound: within ~0.3 s at 64 x 64).
TEST(SettingsBounds, SampleDistanceIsBounded)
{
  Twisted t;
  auto rc = t.Caster(16, 16);
  rc->SetMethodToSampled();
  rc->SetSampleDistance(1e-12);
  Outcome o = UpdateOnce(rc);
  std::printf("[ bounds ] SampleDistance 1e-12: %.3f s, error: %s\n", o.Seconds,
    cqtest::MessageText(o.Error).c_str());
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "SampleDistance 1e-12 is below 0.0002 of the mesh"))
    << o.Error;
  EXPECT_TRUE(cqtest::Contains(o.Error, "use 0")) << o.Error;
  EXPECT_LT(o.Seconds, 1.0 * CQ_TIME_GUARD_SCALE);

  const double diagonal = std::sqrt(5.0); // of the twisted mesh's face boxes
  const double fraction = vtkCurvedQuadraticRayCaster::kMinimumSampleFraction;
  EXPECT_EQ(fraction, 2e-4);
  rc->SetSampleDistance(0.99 * fraction * diagonal);
  o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(o.Error, "is below 0.0002 of the mesh")) << o.Error;
  rc->SetSampleDistance(1.01 * fraction * diagonal);
  o = UpdateOnce(rc);
  std::printf("[ bounds ] SampleDistance 2e-4 of the diagonal, 16 x 16: %.3f s\n", o.Seconds);
  EXPECT_EQ(o.Errors, 0) << o.Error;
  EXPECT_GT(cqtest::MaxAlpha(cqtest::Grab(rc)), 0.05);
  EXPECT_LT(o.Seconds, 1.0 * CQ_TIME_GUARD_SCALE);
}

// Tolerance overrides below 1e-13 cannot be met in double precision: refused;
// 1e-13 itself renders. MaximumError outside [1e-8, 0.1] is refused; its
// ends render.
TEST(SettingsBounds, TolerancesAreBounded)
{
  Twisted t;
  auto rc = t.Caster(8, 8);
  for (double e : { 1e-9, 0.2 })
  {
    rc->SetMaximumError(e);
    const Outcome bad = UpdateOnce(rc);
    EXPECT_EQ(bad.Errors, 1);
    EXPECT_TRUE(cqtest::Contains(bad.Error, "MaximumError")) << bad.Error;
  }
  for (double e : { vtkCurvedQuadraticRayCaster::kMinimumMaximumError,
         vtkCurvedQuadraticRayCaster::kMaximumMaximumError })
  {
    rc->SetMaximumError(e);
    const Outcome good = UpdateOnce(rc);
    std::printf("[ bounds ] MaximumError %g, 8 x 8: %.3f s\n", e, good.Seconds);
    EXPECT_EQ(good.Errors, 0) << good.Error;
    EXPECT_GT(cqtest::MaxAlpha(cqtest::Grab(rc)), 0.05);
  }
  rc->SetMaximumError(1e-3);
  rc->SetFieldTolerance(1e-300);
  Outcome o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(
    cqtest::Contains(o.Error, "FieldTolerance 1e-300 must be 0 (from MaximumError) or >= 1e-13"))
    << o.Error;
  rc->SetFieldTolerance(1e-7);
  rc->SetIntegrationTolerance(1e-20);
  o = UpdateOnce(rc);
  EXPECT_EQ(o.Errors, 1);
  EXPECT_TRUE(cqtest::Contains(
    o.Error, "IntegrationTolerance 1e-20 must be 0 (from MaximumError) or >= 1e-13"))
    << o.Error;
  rc->SetFieldTolerance(vtkCurvedQuadraticRayCaster::kMinimumTolerance);
  rc->SetIntegrationTolerance(vtkCurvedQuadraticRayCaster::kMinimumTolerance);
  o = UpdateOnce(rc);
  std::printf("[ bounds ] both tolerances 1e-13, 8 x 8: %.3f s\n", o.Seconds);
  EXPECT_EQ(o.Errors, 0) << o.Error;
  EXPECT_GT(cqtest::MaxAlpha(cqtest::Grab(rc)), 0.05);
}
