// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster::SetMaximumError: every pixel's premultiplied
// RGBA within MaximumError of the exact emission-absorption integral, measured
// against the independent reference cqref::MarchReference (no code shared
// with the filters) on four scenes: the paper's Figure 7 tetrahedron with its
// peaks, the twisted mesh with cqrender's default ramp, a stiff ramp, and
// Figure 8's peaks. Also: the settings' range and their error messages, and
// the delivered error falling as MaximumError tightens.
#include "cqMarchReference.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace
{
constexpr int kW = 96, kH = 90;
const double kErrors[] = { 1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8 };

struct Scene
{
  std::string Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  vtkSmartPointer<vtkVolumeProperty> Property;
  vtkSmartPointer<vtkCamera> Camera;
  vtkDataArray* Field() const { return this->Grid->GetPointData()->GetArray(0); }
};

enum SceneId
{
  FIGURE7,
  TWISTED_RAMP,
  STIFF_RAMP,
  FIGURE8
};

Scene MakeScene(SceneId id)
{
  const int mesh = id == FIGURE7 ? vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON
                                 : vtkCurvedQuadraticPaperSource::TWISTED_CUBES;
  Scene s;
  const char* names[] = { "figure7", "twisted-ramp", "stiff-ramp", "figure8" };
  s.Name = names[id];
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetScene(mesh);
  src->Update();
  s.Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  s.Grid->DeepCopy(src->GetOutput());
  s.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(mesh, s.Camera);
  if (id == FIGURE7 || id == FIGURE8)
  {
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(mesh, s.Property);
    return s;
  }
  // cqrender's default ramp (Examples/cqrender.cxx): the diverging cool to
  // warm map over the field's range, opacity 0.2 -> 0.8, unit distance
  // diagonal / 20; the stiff variant 0.5 -> 0.999 over diagonal / 2000.
  double range[2], b[6];
  s.Field()->GetRange(range, 0);
  s.Grid->GetBounds(b);
  const double diag = std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToDiverging();
  ctf->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> pwf;
  const bool stiff = id == STIFF_RAMP;
  pwf->AddPoint(range[0], stiff ? 0.5 : 0.2);
  pwf->AddPoint(range[1], stiff ? 0.999 : 0.8);
  s.Property->SetColor(ctf);
  s.Property->SetScalarOpacity(pwf);
  s.Property->SetScalarOpacityUnitDistance(stiff ? diag / 2000 : diag / 20);
  return s;
}

cqtest::Image RenderAt(const Scene& s, double maximumError, double* seconds = nullptr)
{
  auto rc = cqtest::MakeCaster(s.Grid, s.Camera, s.Property, kW, kH);
  rc->SetMaximumError(maximumError);
  return cqtest::Render(rc, seconds);
}

/// 150 seeded pixels the mesh covers, plus the 10 where the tightest and
/// the loosest images differ most (where accuracy matters most).
std::vector<int> ChoosePixels(const cqtest::Image& loose, const cqtest::Image& tight, uint64_t seed)
{
  std::vector<int> covered;
  for (int p = 0; p < kW * kH; ++p)
  {
    if (tight.RGBA[4 * static_cast<size_t>(p) + 3] > 0)
    {
      covered.push_back(p);
    }
  }
  std::mt19937_64 rng(seed);
  std::shuffle(covered.begin(), covered.end(), rng);
  std::vector<int> out(covered.begin(), covered.begin() + std::min<size_t>(150, covered.size()));
  std::vector<int> all(kW * kH);
  std::iota(all.begin(), all.end(), 0);
  auto diff = [&](int p)
  {
    double d = 0;
    for (int c = 0; c < 4; ++c)
    {
      const size_t k = 4 * static_cast<size_t>(p) + c;
      d = std::max(d, std::fabs(tight.RGBA[k] - loose.RGBA[k]));
    }
    return d;
  };
  std::partial_sort(
    all.begin(), all.begin() + 10, all.end(), [&](int a, int b) { return diff(a) > diff(b); });
  out.insert(out.end(), all.begin(), all.begin() + 10);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

/// One scene: every MaximumError's image against the reference at the chosen
/// pixels. Returns the max error per MaximumError.
std::map<double, double> CheckScene(SceneId id, uint64_t seed, double tightest = 1e-8)
{
  const Scene s = MakeScene(id);
  SCOPED_TRACE(s.Name);
  std::map<double, cqtest::Image> images;
  for (double e : kErrors)
  {
    double seconds = 0;
    images[e] = RenderAt(s, e, &seconds);
    std::printf("[ max-error ] %s: E = %.0e rendered in %.2f s\n", s.Name.c_str(), e, seconds);
  }
  EXPECT_GT(cqtest::MaxAlpha(images[1e-8]), 0.05) << "an (almost) empty image shows nothing";
  const std::vector<int> pixels = ChoosePixels(images[1e-1], images[1e-8], seed);
  cqref::MarchReference march;
  std::string err;
  cqref::Options opt;
  const auto t0 = cqtest::Clock::now();
  if (!march.Build(s.Grid, s.Field(), false, s.Property, opt, err))
  {
    ADD_FAILURE() << "reference: " << err;
    return {};
  }
  const std::vector<cqref::PixelResult> ref = march.Pixels(s.Camera, kW, kH, pixels);
  std::printf("[ max-error ] %s: reference at %zu pixels in %.2f s\n", s.Name.c_str(),
    pixels.size(), cqtest::Seconds(t0));
  std::map<double, double> worst;
  for (size_t q = 0; q < pixels.size(); ++q)
  {
    const int p = pixels[q];
    const cqref::PixelResult& r = ref[q];
    // The reference's own error: its 2 x Samples run against its 1 x run
    // (~1e-12 on these scenes), far below the tightest MaximumError.
    EXPECT_TRUE(r.Converged) << "pixel " << p;
    EXPECT_LE(r.SelfDifference, 1e-10) << "pixel " << p;
    for (double e : kErrors)
    {
      if (e < tightest)
      {
        continue;
      }
      const cqtest::Image& img = images[e];
      for (int c = 0; c < 4; ++c)
      {
        const double got = img.RGBA[4 * static_cast<size_t>(p) + c];
        const double d = std::fabs(got - r.RGBA[c]);
        worst[e] = std::max(worst[e], d);
        // E, plus the rounding of the float "RGBA" array (half an ulp:
        // 2^-24 |v|, 3e-8 at 0.5: not the trace's error but the output's,
        // and above E = 1e-8 for values over 1/6) and the reference's own
        // error.
        const double allowed = e + 0x1p-24 * std::fabs(r.RGBA[c]) + r.SelfDifference;
        EXPECT_LE(d, allowed) << s.Name << " E = " << e << " pixel (" << p % kW << ", " << p / kW
                              << ") channel " << c << ": " << got << " vs " << r.RGBA[c];
      }
    }
  }
  for (double e : kErrors)
  {
    std::printf(
      "[ max-error ] %s: E = %.0e: max |RGBA - reference| = %.3g\n", s.Name.c_str(), e, worst[e]);
  }
  return worst;
}

/// Tightening MaximumError improves the image: at 1e-6 the error is well
/// below that at 1e-2 (a tenth, or already at the float output's rounding).
void ExpectFalls(const std::map<double, double>& worst, const char* name)
{
  if (worst.empty())
  {
    return;
  }
  EXPECT_LE(worst.at(1e-6), std::max(0.1 * worst.at(1e-2), 1e-7)) << name;
  EXPECT_LE(worst.at(1e-8), std::max(0.1 * worst.at(1e-4), 1e-7)) << name;
}

TEST(MaximumError, Figure7Peaks)
{
  ExpectFalls(CheckScene(FIGURE7, 7), "figure 7");
}

TEST(MaximumError, TwistedMeshDefaultRamp)
{
  ExpectFalls(CheckScene(TWISTED_RAMP, 11), "twisted ramp");
}

TEST(MaximumError, StiffRamp)
{
  ExpectFalls(CheckScene(STIFF_RAMP, 13), "stiff ramp");
}

TEST(MaximumError, Figure8Peaks)
{
  ExpectFalls(CheckScene(FIGURE8, 17), "figure 8");
}

//------------------------------------------------------------------------------
// Settings
//------------------------------------------------------------------------------

/// Updates with one setting changed; true when the filter produced an image.
/// `message` gets the last error.
bool Runs(const Scene& s, void (*set)(vtkCurvedQuadraticRayCaster*, double), double value,
  std::string& message, int& errors)
{
  auto rc = cqtest::MakeCaster(s.Grid, s.Camera, s.Property, 8, 6);
  vtkNew<cqtest::MessageObserver> msg, executive; // the latter only keeps the log quiet
  msg->Watch(rc);
  executive->Watch(rc->GetExecutive());
  set(rc, value);
  rc->Update();
  message = msg->LastError;
  errors = msg->Errors;
  vtkDataArray* a = rc->GetOutput()->GetPointData()->GetArray("RGBA");
  return a && a->GetNumberOfTuples() == 48;
}

TEST(MaximumError, SettingsRange)
{
  const Scene s = MakeScene(FIGURE7);
  {
    auto rc = vtkSmartPointer<vtkCurvedQuadraticRayCaster>::New();
    EXPECT_EQ(rc->GetMaximumError(), 1e-3);
    EXPECT_EQ(rc->GetFieldTolerance(), 0.0);
    EXPECT_EQ(rc->GetIntegrationTolerance(), 0.0);
  }
  auto setE = [](vtkCurvedQuadraticRayCaster* rc, double v) { rc->SetMaximumError(v); };
  auto setF = [](vtkCurvedQuadraticRayCaster* rc, double v) { rc->SetFieldTolerance(v); };
  auto setI = [](vtkCurvedQuadraticRayCaster* rc, double v) { rc->SetIntegrationTolerance(v); };
  std::string m;
  int errors = 0;
  for (double v : { 1e-8, 1e-3, 1e-1 })
  {
    EXPECT_TRUE(Runs(s, setE, v, m, errors)) << v << ": " << m;
    EXPECT_EQ(errors, 0) << v;
  }
  for (double v : { 0.0, 9.9e-9, 0.10001, -1e-3, 1.0, std::nan("") })
  {
    EXPECT_FALSE(Runs(s, setE, v, m, errors)) << v;
    EXPECT_EQ(errors, 1) << v << ": one clear error";
    EXPECT_NE(m.find("MaximumError"), std::string::npos) << v << ": " << m;
  }
  // 0: derived from MaximumError; positive overrides from 1e-13; negative
  // (or a positive below 1e-13) refused, naming the setting.
  for (auto set : { +setF, +setI })
  {
    const char* name = set == +setF ? "FieldTolerance" : "IntegrationTolerance";
    EXPECT_TRUE(Runs(s, set, 0.0, m, errors)) << name << ": " << m;
    EXPECT_TRUE(Runs(s, set, 1e-6, m, errors)) << name << ": " << m;
    for (double v : { -1e-6, -1.0, 1e-14 })
    {
      EXPECT_FALSE(Runs(s, set, v, m, errors)) << name << " " << v;
      EXPECT_EQ(errors, 1) << name << " " << v;
      EXPECT_NE(m.find(name), std::string::npos) << name << " " << v << ": " << m;
    }
  }
}

} // namespace
