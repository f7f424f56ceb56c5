// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster on the paper's scenes (Wiley et al. 2004):
// Figure 7 (one curved tetrahedron) and Figure 8 (320 twisted tetrahedra) with
// the paper's narrow-peak transfer functions and cameras.
//
// - Accuracy: the reference is the filter's EXACT path converged as far as it
//   goes (FieldTolerance = IntegrationTolerance = 1e-11, no early ray
//   termination). The reference itself is cross-checked against the
//   independent point-location marcher of cqReference.h on a few pixels.
//   Defaults must be within 1e-3 (max over pixels and RGBA channels), tighter
//   settings within 1e-5; the PAPER and SAMPLED methods' errors are printed.
// - Regression PNGs of both figures ("Colors", 160 x 150) against the
//   baselines in Testing/Baselines/.
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqIntegrate.h"
#include "cqReference.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkImageData.h"
#include "vtkPNGReader.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkUnsignedCharArray.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace
{
using cqtest::Clock;
using cqtest::Compare;
using cqtest::ContractRays;
using cqtest::ErrorStats;
using cqtest::Image;
using cqtest::MaxAlpha;
using cqtest::Render;
using cqtest::Rng;
using cqtest::Seconds;
using cqtest::Where;

struct Scene
{
  int Id;
  const char* Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  vtkSmartPointer<vtkVolumeProperty> Property;
  vtkSmartPointer<vtkCamera> Camera;
};

Scene MakeScene(int id)
{
  Scene s;
  s.Id = id;
  s.Name = id == vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON ? "Figure 7" : "Figure 8";
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetScene(id);
  src->Update();
  s.Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  s.Grid->DeepCopy(src->GetOutput());
  s.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(id, s.Property);
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(id, s.Camera);
  return s;
}

/// The same transfer function for the marcher, read straight from the nodes
/// (all nodes of ConfigureVolumeProperty are linear: midpoint 0.5, sharpness 0).
cq::TransferFunction CopyTF(vtkVolumeProperty* p)
{
  cq::TransferFunction tf;
  vtkPiecewiseFunction* o = p->GetScalarOpacity();
  for (int k = 0; k < o->GetSize(); ++k)
  {
    double v[4];
    o->GetNodeValue(k, v);
    tf.OpacityX.push_back(v[0]);
    tf.Opacity.push_back(v[1]);
  }
  vtkColorTransferFunction* c = p->GetRGBTransferFunction();
  for (int k = 0; k < c->GetSize(); ++k)
  {
    double v[6];
    c->GetNodeValue(k, v);
    tf.ColorX.push_back(v[0]);
    tf.R.push_back(v[1]);
    tf.G.push_back(v[2]);
    tf.B.push_back(v[3]);
  }
  tf.UnitDistance = p->GetScalarOpacityUnitDistance();
  EXPECT_TRUE(tf.Finalize());
  return tf;
}

vtkSmartPointer<vtkCurvedQuadraticRayCaster> MakeCaster(const Scene& s, int w, int h)
{
  return cqtest::MakeCaster(s.Grid, s.Camera, s.Property, w, h);
}

//------------------------------------------------------------------------------
// The independent marcher (cqRayCasterTestUtil.h) on a scene, plus the field
// at the ray's mesh boundary, which picks the pixels it can check here.
//------------------------------------------------------------------------------
struct SceneMarcher : cqtest::Marcher
{
  explicit SceneMarcher(const Scene& s)
    : cqtest::Marcher(s.Grid, s.Grid->GetPointData()->GetScalars(), false, 0, 0, CopyTF(s.Property))
  {
  }
  bool FieldAt(const cq::Ray& r, double s, double& f) const
  {
    cq::Vec3 uvw;
    const int32_t e = Locator.Locate(r.Origin + s * r.Direction, uvw);
    if (e < 0)
    {
      return false;
    }
    f = cq::EvalScalar(Intake.GetField().data() + 10 * static_cast<int64_t>(e), uvw);
    return true;
  }
  /// Field values where the ray enters and leaves the mesh (first and last
  /// crossing, found by a scan at `scan` and bisection). False on a miss.
  bool BoundaryValues(const cq::Ray& world, double scan, double& fIn, double& fOut) const
  {
    const cq::Ray r = Local(world);
    const double sMax = cq::RayExtent(Locator, r);
    double f;
    double firstIn = -1, lastIn = -1;
    for (double s = 0; s <= sMax; s += scan)
    {
      if (FieldAt(r, s, f))
      {
        if (firstIn < 0)
        {
          firstIn = s;
        }
        lastIn = s;
      }
    }
    if (firstIn <= 0)
    {
      return false; // a miss, or the origin inside (not in these scenes)
    }
    auto edge = [&](double inside, double outside)
    {
      for (int it = 0; it < 60; ++it)
      {
        const double m = 0.5 * (inside + outside);
        (FieldAt(r, m, f) ? inside : outside) = m;
      }
      double v = 0;
      FieldAt(r, inside, v);
      return v;
    };
    fIn = edge(firstIn, firstIn - scan);
    fOut = edge(lastIn, lastIn + scan);
    return true;
  }
};

//------------------------------------------------------------------------------
// The accuracy study of one scene.
//------------------------------------------------------------------------------
void AccuracyStudy(int id, int W, int H)
{
  const Scene s = MakeScene(id);

  auto ref = MakeCaster(s, W, H);
  ref->SetFieldTolerance(1e-11);
  ref->SetIntegrationTolerance(1e-11);
  ref->SetTerminationTransmittance(0);
  double tRef;
  const Image exact = Render(ref, &tRef);
  ASSERT_EQ(exact.W, W);
  EXPECT_GT(MaxAlpha(exact), 0.3) << s.Name << ": the reference image is nearly empty";

  auto run = [&](const char* label, vtkCurvedQuadraticRayCaster* rc, double tol)
  {
    double t;
    const Image img = Render(rc, &t);
    const ErrorStats e = Compare(img, exact);
    std::printf("[ %s %dx%d, %s ] RGBA error max %.3g rms %.3g (%.3f s, reference %.3f s)\n",
      s.Name, W, H, label, e.Max, e.Rms, t, tRef);
    if (tol > 0)
    {
      EXPECT_LE(e.Max, tol) << s.Name << ", " << label << Where(img, e);
    }
    return e;
  };

  // Defaults: the documented accuracy 1e-3 (docs/design.md).
  auto def = MakeCaster(s, W, H);
  run("defaults", def, 1e-3);

  // Tighter: FieldTolerance 1e-9 (relative to the range), IntegrationTolerance
  // 1e-9 per segment, default early termination (alpha <= 1e-6 too small):
  // the sum over the ~10 segments of a ray stays far below 1e-5.
  auto tight = MakeCaster(s, W, H);
  tight->SetFieldTolerance(1e-9);
  tight->SetIntegrationTolerance(1e-9);
  run("FieldTolerance 1e-9, IntegrationTolerance 1e-9", tight, 1e-5);

  // The paper's method (400 triangles per curved face, quadratic fit, uniform
  // samples) and VTK-style sampling: approximations, so their errors are
  // bounded at ~3x what they measure (the benchmark's figures: PAPER RMS 0.024 on
  // Figure 7, 0.0024 on Figure 8; SAMPLED at diag / 500 7.3e-4 and 1.7e-3):
  // a regression guard for the reproduction, not an accuracy claim.
  auto paper = MakeCaster(s, W, H);
  paper->SetMethodToPaper();
  paper->SetTessellationLevel(20);
  const ErrorStats ep = run("PAPER, TessellationLevel 20", paper, 0);
  EXPECT_LT(ep.Rms, 0.07) << s.Name << ": the paper method is far off";
  auto sampled = MakeCaster(s, W, H);
  sampled->SetMethodToSampled();
  const ErrorStats es = run("SAMPLED, default step", sampled, 0);
  EXPECT_LT(es.Rms, 5e-3) << s.Name << ": sampling is far off";

  // The reference against the marcher, on pixels whose rays enter and leave
  // the mesh where the opacity is 0 (so the marcher has no first-order
  // boundary error) and that show something (alpha >= 0.05). Midpoint rule
  // with per-step opacity correction: error O(step^2) for the piecewise-smooth
  // integrand, so err(h/2) ~ |march(h) - march(h/2)| / 3. Asserted per pixel:
  // |reference - march(h/2)| <= 3 |march(h) - march(h/2)| + 2e-6 (9x the
  // estimate; the floor covers float output and the kink terms of the
  // piecewise-linear peaks, whose midpoint error oscillates with the step),
  // and the marcher's own convergence, halving difference <= 1e-4.
  SceneMarcher m(s);
  ASSERT_TRUE(m.Ok);
  const ContractRays rays(s.Camera, W, H);
  const double h = 2e-4;
  Rng rng(id == vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON ? 7 : 8);
  int checked = 0, tried = 0;
  double maxDiff = 0, maxConv = 0;
  const auto t0 = Clock::now();
  while (checked < 4 && tried < 400)
  {
    ++tried;
    const int i = static_cast<int>(rng.Uniform() * W), j = static_cast<int>(rng.Uniform() * H);
    if (exact.At(i, j, 3) < 0.05)
    {
      continue;
    }
    const cq::Ray r = rays.Pixel(i, j);
    double fIn, fOut;
    if (!m.BoundaryValues(r, 2e-3, fIn, fOut))
    {
      continue;
    }
    const double margin = 0.004; // field change over a few steps near the boundary
    if (m.TF.OpacityAt(fIn - margin) > 0 || m.TF.OpacityAt(fIn + margin) > 0 ||
      m.TF.OpacityAt(fIn) > 0 || m.TF.OpacityAt(fOut - margin) > 0 ||
      m.TF.OpacityAt(fOut + margin) > 0 || m.TF.OpacityAt(fOut) > 0)
    {
      continue;
    }
    double coarse[4], fine[4];
    m.March(r, h, coarse);
    m.March(r, h / 2, fine);
    double diff = 0, conv = 0;
    for (int c = 0; c < 4; ++c)
    {
      conv = std::max(conv, std::fabs(coarse[c] - fine[c]));
      diff = std::max(diff, std::fabs(exact.At(i, j, c) - fine[c]));
    }
    std::printf("[ %s, marcher at pixel (%d, %d) ] alpha %.4f; |reference - march(h/2)| %.3g, "
                "|march(h) - march(h/2)| %.3g (h = %g, boundary f %.3f / %.3f)\n",
      s.Name, i, j, exact.At(i, j, 3), diff, conv, h, fIn, fOut);
    EXPECT_LE(diff, 3 * conv + 2e-6)
      << s.Name << ": reference and marcher disagree at pixel (" << i << ", " << j << ")";
    maxDiff = std::max(maxDiff, diff);
    maxConv = std::max(maxConv, conv);
    ++checked;
  }
  std::printf("[ %s ] marcher cross-check: %d pixels (%d tried) in %.2f s; max |reference - "
              "march| %.3g, max halving difference %.3g\n",
    s.Name, checked, tried, Seconds(t0), maxDiff, maxConv);
  EXPECT_EQ(checked, 4) << s.Name << ": not enough pixels with transparent boundary values";
  EXPECT_LE(maxConv, 1e-4) << s.Name << ": the marcher has not converged at h = " << h;
}

//------------------------------------------------------------------------------
// Regression images.
//------------------------------------------------------------------------------
std::string BaselineDir()
{
  if (const char* env = std::getenv("CQ_BASELINE_DIR"))
  {
    return env;
  }
  return CQ_BASELINE_DIR; // Testing/Baselines in the source tree (set by CMake)
}

std::string OutputDir()
{
  return CQ_TEST_OUTPUT_DIR;
}

bool WritePng(vtkImageData* out, const std::string& path)
{
  vtkNew<vtkImageData> img;
  img->SetDimensions(out->GetDimensions());
  img->GetPointData()->SetScalars(out->GetPointData()->GetArray("Colors"));
  vtkNew<vtkPNGWriter> w;
  w->SetInputData(img);
  w->SetFileName(path.c_str());
  w->Write();
  return cqtest::HaveFile(path);
}

void RegressionImage(int id, const char* file)
{
  const Scene s = MakeScene(id);
  const int W = 160, H = 150;
  auto rc = MakeCaster(s, W, H);
  double t;
  Render(rc, &t);
  vtkImageData* out = rc->GetOutput();
  vtkUnsignedCharArray* colors =
    vtkUnsignedCharArray::SafeDownCast(out->GetPointData()->GetArray("Colors"));
  ASSERT_NE(colors, nullptr);
  ASSERT_EQ(colors->GetNumberOfComponents(), 4);
  ASSERT_EQ(colors->GetNumberOfTuples(), W * H);

  const std::string baseline = BaselineDir() + "/" + file;
  const std::string current = OutputDir() + "/" + file;
  if (!cqtest::HaveFile(baseline))
  {
    const bool wrote = WritePng(out, current);
    FAIL() << "baseline " << baseline << " is missing; "
           << (wrote ? "wrote the current image to " + current +
                    " (look at it, then copy it there to make it the baseline)"
                     : "could not write the current image to " + current);
  }
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(baseline.c_str());
  reader->Update();
  vtkImageData* base = reader->GetOutput();
  int dims[3];
  base->GetDimensions(dims);
  vtkDataArray* b = base->GetPointData()->GetScalars();
  ASSERT_NE(b, nullptr) << baseline;
  ASSERT_EQ(dims[0], W) << baseline;
  ASSERT_EQ(dims[1], H) << baseline;
  ASSERT_EQ(b->GetNumberOfComponents(), 4) << baseline;
  // Tolerance: 2 levels per channel on every pixel. The contract (RGBA error
  // <= 1e-3 at the defaults, i.e. 0.26 of a level) makes two conforming
  // renders differ by at most 1 level after rounding; the second level leaves
  // room for a kernel change that stays within twice the documented accuracy.
  // A real regression (a missed peak, a crack, a wrong colour map, flipped
  // rows) moves many pixels by tens of levels.
  int maxDiff = 0, differing = 0, worst = -1;
  for (vtkIdType p = 0; p < W * H; ++p)
  {
    for (int c = 0; c < 4; ++c)
    {
      const int d = std::abs(
        static_cast<int>(colors->GetComponent(p, c)) - static_cast<int>(b->GetComponent(p, c)));
      differing += d > 0 ? 1 : 0;
      if (d > maxDiff)
      {
        maxDiff = d;
        worst = static_cast<int>(p);
      }
    }
  }
  std::printf("[ %s regression %dx%d ] max channel difference %d levels, %d channels differ "
              "(render %.3f s)\n",
    s.Name, W, H, maxDiff, differing, t);
  if (maxDiff > 2)
  {
    WritePng(out, current);
    ADD_FAILURE() << s.Name << ": differs from " << baseline << " by " << maxDiff
                  << " levels at pixel (" << worst % W << ", " << worst / W << "); " << differing
                  << " channels differ; the current image is " << current;
  }
}
} // namespace

TEST(RayCasterPaperScenes, Figure7Accuracy)
{
  AccuracyStudy(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON, 64, 62);
}

TEST(RayCasterPaperScenes, Figure8Accuracy)
{
  AccuracyStudy(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, 64, 60);
}

TEST(RayCasterPaperScenes, Figure7RegressionImage)
{
  RegressionImage(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON, "RayCasterFigure7.png");
}

TEST(RayCasterPaperScenes, Figure8RegressionImage)
{
  RegressionImage(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, "RayCasterFigure8.png");
}
