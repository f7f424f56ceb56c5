// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster's lit volumes: COMPOSITE_BLEND with the volume
// property's ShadeOn (a headlight, two-sided Blinn-Phong on n = grad f /
// |grad f|, emission c(f) D + S) and with a gradient opacity (the opacity
// times clamp(g(|grad f|), 0, 1)), each alone and both together, against the
// independent reference cqref::MarchReference (its own gradient of the nodal
// maps, its own headlight from the ray contract, no code shared with the
// filters) on the paper's twisted mesh and on a curved mapped mesh with a
// non-polynomial field, at MaximumError 1e-2, 1e-3 and 1e-5. Also: ShadeOn
// with PAPER or SAMPLED is an error, and the image does not depend on the
// number of threads.
#include "cqMarchReference.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace
{
using RC = vtkCurvedQuadraticRayCaster;

constexpr int kW = 40, kH = 36;
const double kErrors[] = { 1e-2, 1e-3, 1e-5 };
/// Half an ulp of the float "RGBA" output, relative: the output's rounding,
/// not the trace's error.
constexpr double kFloatRounding = 0x1p-24;

/// What is lit: Shade, the gradient opacity, or both.
enum Lighting
{
  SHADE = 1,
  GRADIENT = 2,
  BOTH = 3,
};

const char* LightingName(int lighting)
{
  return lighting == SHADE ? "shade" : (lighting == GRADIENT ? "gradient opacity" : "both");
}

struct Scene
{
  std::string Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  vtkSmartPointer<vtkCamera> Camera;
  double Range[2] = { 0, 1 };
  double Diagonal = 1;
  /// A typical |grad f| (the gradient opacity's nodes are placed by it).
  double GradientScale = 1;
  vtkDataArray* Field() const { return this->Grid->GetPointData()->GetArray(0); }
};

double DiagonalOf(vtkUnstructuredGrid* g)
{
  double b[6];
  g->GetBounds(b);
  return std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
}

/// The paper's twisted mesh (320 curved tetrahedra, f = 3/4 |x|^2 at the
/// nodes, so |grad f| ~ 1.5 |x| falls to 0 at the centre, where n turns
/// fast), its camera.
Scene Twisted()
{
  Scene s;
  s.Name = "twisted";
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->Update();
  s.Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  s.Grid->DeepCopy(src->GetOutput());
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(
    vtkCurvedQuadraticPaperSource::TWISTED_CUBES, s.Camera);
  s.Field()->GetRange(s.Range, 0);
  s.Diagonal = DiagonalOf(s.Grid);
  s.GradientScale = 1.0;
  return s;
}

/// A curved mapped mesh: the twisted mesh at resolution 2 (40 tetrahedra)
/// with every node moved by a smooth non-polynomial bend, and a
/// non-polynomial field at the moved nodes (interpolated quadratically).
Scene Mapped()
{
  Scene s;
  s.Name = "mapped";
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(2);
  src->Update();
  s.Grid = cqtest::MapPoints(src->GetOutput(),
    [](const double* p, double* q)
    {
      q[0] = p[0] + 0.15 * std::sin(2.5 * p[1] + 0.3);
      q[1] = p[1] + 0.12 * std::cos(2.0 * p[2] - 0.4) - 0.1 * p[0] * p[0];
      q[2] = p[2] + 0.1 * std::sin(3.0 * p[0]);
    });
  vtkNew<vtkDoubleArray> f;
  f->SetName("g");
  for (vtkIdType i = 0; i < s.Grid->GetNumberOfPoints(); ++i)
  {
    double x[3];
    s.Grid->GetPoint(i, x);
    f->InsertNextValue(std::sin(2.2 * x[0] + 0.5) * std::cos(1.6 * x[1]) + 0.5 * std::exp(x[2]));
  }
  s.Grid->GetPointData()->Initialize();
  s.Grid->GetPointData()->SetScalars(f);
  s.Camera = cqtest::MakeCamera({ -1.6, -2.2, 1.4 }, { 0.02, -0.03, 0.01 }, { 0, 0, 1 }, 32);
  s.Field()->GetRange(s.Range, 0);
  s.Diagonal = DiagonalOf(s.Grid);
  s.GradientScale = 2.0;
  return s;
}

/// cqrender's default ramp (the diverging cool to warm map over the field's
/// range, opacity 0.2 -> 0.8, unit distance diagonal / 20), lit as asked:
/// a bright material (so that the specular term shows), and a gradient
/// opacity rising from 0.1 to 1 at half the scene's typical gradient, down
/// to 0.6 (corners at both nodes, and where it reaches 1).
vtkSmartPointer<vtkVolumeProperty> MakeProperty(const Scene& s, int lighting)
{
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToDiverging();
  ctf->AddRGBPoint(s.Range[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(s.Range[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> pwf;
  pwf->AddPoint(s.Range[0], 0.2);
  pwf->AddPoint(s.Range[1], 0.8);
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  p->SetColor(ctf);
  p->SetScalarOpacity(pwf);
  p->SetScalarOpacityUnitDistance(s.Diagonal / 20);
  p->SetInterpolationTypeToLinear();
  if (lighting & SHADE)
  {
    p->ShadeOn();
    p->SetAmbient(0.25);
    p->SetDiffuse(0.6);
    p->SetSpecular(0.5);
    p->SetSpecularPower(8);
  }
  if (lighting & GRADIENT)
  {
    vtkNew<vtkPiecewiseFunction> g;
    g->AddPoint(0, 0.1);
    g->AddPoint(0.5 * s.GradientScale, 1.0);
    g->AddPoint(s.GradientScale, 0.6);
    p->SetGradientOpacity(g);
  }
  return p;
}

cqtest::Image RenderAt(
  const Scene& s, vtkVolumeProperty* p, double maximumError, double* seconds = nullptr)
{
  auto rc = cqtest::MakeCaster(s.Grid, s.Camera, p, kW, kH);
  rc->SetMaximumError(maximumError);
  return cqtest::Render(rc, seconds);
}

/// `count` seeded pixels the mesh covers, plus the 10 where the loosest and
/// the tightest images differ most (where accuracy matters most).
std::vector<int> ChoosePixels(
  const cqtest::Image& loose, const cqtest::Image& tight, int count, uint64_t seed)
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
  std::vector<int> out(covered.begin(), covered.begin() + std::min<size_t>(count, covered.size()));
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

/// One scene and lighting: the filter at every MaximumError against the
/// reference at ~50 pixels. Returns the largest error per MaximumError.
std::map<double, double> CheckLit(const Scene& s, int lighting, uint64_t seed)
{
  const std::string name = s.Name + ", " + LightingName(lighting);
  SCOPED_TRACE(name);
  auto prop = MakeProperty(s, lighting);
  std::map<double, cqtest::Image> images;
  for (double e : kErrors)
  {
    double seconds = 0;
    images[e] = RenderAt(s, prop, e, &seconds);
    std::printf("[ lit ] %s: E = %.0e rendered in %.2f s\n", name.c_str(), e, seconds);
  }
  const cqtest::Image& tight = images[kErrors[2]];
  EXPECT_GT(cqtest::MaxAlpha(tight), 0.05) << "an (almost) empty image shows nothing";
  // The lighting shows: the unlit image is far from the lit one.
  {
    auto unlit = MakeProperty(s, 0);
    const cqtest::ErrorStats d = cqtest::Compare(RenderAt(s, unlit, 1e-3), images[1e-3]);
    std::printf("[ lit ] %s: max |lit - unlit| = %.3g\n", name.c_str(), d.Max);
    EXPECT_GT(d.Max, 0.03) << "the lighting changes the image";
  }
  const std::vector<int> pixels = ChoosePixels(images[kErrors[0]], tight, 40, seed);
  cqref::Options opt;
  cqref::MarchReference::Headlight(s.Camera, kW, kH, opt.ToLight);
  cqref::MarchReference march;
  std::string err;
  const auto t0 = cqtest::Clock::now();
  if (!march.Build(s.Grid, s.Field(), false, prop, opt, err))
  {
    ADD_FAILURE() << "reference: " << err;
    return {};
  }
  const std::vector<cqref::PixelResult> ref = march.Pixels(s.Camera, kW, kH, pixels);
  double self = 0;
  for (const cqref::PixelResult& r : ref)
  {
    self = std::max(self, r.SelfDifference);
  }
  std::printf("[ lit ] %s: reference at %zu pixels in %.2f s, max SelfDifference %.3g\n",
    name.c_str(), pixels.size(), cqtest::Seconds(t0), self);
  std::map<double, double> worst;
  for (size_t q = 0; q < pixels.size(); ++q)
  {
    const int p = pixels[q];
    const cqref::PixelResult& r = ref[q];
    // The reference's own error: its 2 x Samples run against its 1 x run
    // (~1e-14 here), far below the tightest MaximumError.
    EXPECT_TRUE(r.Converged) << "pixel " << p;
    EXPECT_LE(r.SelfDifference, 1e-10) << "pixel " << p;
    for (double e : kErrors)
    {
      for (int c = 0; c < 4; ++c)
      {
        const double got = images[e].RGBA[4 * static_cast<size_t>(p) + c];
        const double d = std::fabs(got - r.RGBA[c]);
        worst[e] = std::max(worst[e], d);
        // E, plus the float output's rounding, plus the reference's own error.
        const double allowed = e + kFloatRounding * std::fabs(r.RGBA[c]) + r.SelfDifference;
        EXPECT_LE(d, allowed) << name << " E = " << e << " pixel (" << p % kW << ", " << p / kW
                              << ") channel " << c << ": " << got << " vs " << r.RGBA[c];
      }
    }
  }
  for (double e : kErrors)
  {
    std::printf("[ lit ] %s: E = %.0e: max |RGBA - reference| = %.3g\n", name.c_str(), e, worst[e]);
  }
  return worst;
}

//------------------------------------------------------------------------------
// Against the reference
//------------------------------------------------------------------------------

TEST(LitVolume, TwistedShade)
{
  CheckLit(Twisted(), SHADE, 21);
}

TEST(LitVolume, TwistedGradientOpacity)
{
  CheckLit(Twisted(), GRADIENT, 22);
}

TEST(LitVolume, MappedShade)
{
  CheckLit(Mapped(), SHADE, 24);
}

TEST(LitVolume, MappedGradientOpacity)
{
  CheckLit(Mapped(), GRADIENT, 25);
}

TEST(LitVolume, MappedShadeAndGradientOpacity)
{
  CheckLit(Mapped(), BOTH, 26);
}

/// Pinned: rays of the twisted scene (40 x 36 image) that pass a minimum of
/// f inside one element, where n = grad f / |grad f| turns to face the viewer
/// (grad f . v changes sign) and n.l jumps from about +0.22 to -0.22 (l and
/// v differ by ~12 degrees off the image's middle), so D steps from ~0.38 to
/// Ambient: pixel (14, 4), one element (cell 6, t in [2.9647, 3.0697], the
/// minimum at t ~ 3.0433), and pixel (35, 24) (cell 258, the minimum at t ~
/// 3.0200, just behind the entry at 3.0179).
TEST(LitVolume, PinnedNormalTurnAtFieldMinimum)
{
  const Scene s = Twisted();
  auto prop = MakeProperty(s, SHADE);
  cqref::Options opt;
  cqref::MarchReference::Headlight(s.Camera, kW, kH, opt.ToLight);
  cqref::MarchReference march;
  std::string err;
  ASSERT_TRUE(march.Build(s.Grid, s.Field(), false, prop, opt, err)) << err;
  const int pixels[2][2] = { { 14, 4 }, { 35, 24 } };
  const long long cells[2] = { 6, 258 };
  for (int q = 0; q < 2; ++q)
  {
    double o[3], d[3];
    cqref::MarchReference::PixelRay(s.Camera, kW, kH, pixels[q][0], pixels[q][1], o, d);
    const std::vector<cqref::Interval> iv = march.Intervals(o, d, 512);
    ASSERT_EQ(iv.size(), 1u) << q;
    EXPECT_EQ(iv[0].Cell, cells[q]) << q;
  }
  const std::vector<cqref::PixelResult> ref =
    march.Pixels(s.Camera, kW, kH, { 4 * kW + 14, 24 * kW + 35 });
  for (double e : { 1e-3, 1e-5 })
  {
    const cqtest::Image img = RenderAt(s, prop, e);
    for (int q = 0; q < 2; ++q)
    {
      const int i = pixels[q][0], j = pixels[q][1];
      const cqref::PixelResult& r = ref[q];
      EXPECT_TRUE(r.Converged);
      EXPECT_GT(r.RGBA[3], 0.3);
      for (int c = 0; c < 4; ++c)
      {
        const double got = img.At(i, j, c);
        const double allowed = e + kFloatRounding * std::fabs(r.RGBA[c]) + r.SelfDifference;
        EXPECT_LE(std::fabs(got - r.RGBA[c]), allowed)
          << "E = " << e << " pixel (" << i << ", " << j << ") channel " << c << ": " << got
          << " vs " << r.RGBA[c];
      }
    }
  }
}

//------------------------------------------------------------------------------
// Settings and threads
//------------------------------------------------------------------------------

/// ShadeOn needs Method EXACT: PAPER and SAMPLED are one error and an empty
/// output; the next update with EXACT renders.
TEST(LitVolume, ShadeNeedsExactMethod)
{
  const Scene s = Twisted();
  auto prop = MakeProperty(s, SHADE);
  for (int method : { RC::PAPER, RC::SAMPLED })
  {
    auto rc = cqtest::MakeCaster(s.Grid, s.Camera, prop, 8, 6);
    vtkNew<cqtest::MessageObserver> msg, executive; // the latter only keeps the log quiet
    msg->Watch(rc);
    executive->Watch(rc->GetExecutive());
    rc->SetMethod(method);
    rc->Update();
    EXPECT_EQ(msg->Errors, 1) << method << ": " << msg->LastError;
    EXPECT_TRUE(cqtest::Contains(msg->LastError, "EXACT")) << msg->LastError;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0) << method;
    EXPECT_EQ(rc->GetOutput()->GetPointData()->GetArray("RGBA"), nullptr) << method;
    msg->Clear();
    rc->SetMethodToExact();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << msg->LastError;
    vtkDataArray* a = rc->GetOutput()->GetPointData()->GetArray("RGBA");
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a->GetNumberOfTuples(), 48);
  }
}

/// Lit images are the same bits with one and two threads.
TEST(LitVolume, BitIdenticalAcrossThreads)
{
  for (const Scene& s : { Twisted(), Mapped() })
  {
    auto prop = MakeProperty(s, BOTH);
    vtkSMPTools::Initialize(1);
    const cqtest::Image one = RenderAt(s, prop, 1e-3);
    vtkSMPTools::Initialize(2);
    const cqtest::Image two = RenderAt(s, prop, 1e-3);
    vtkSMPTools::Initialize(0);
    ASSERT_EQ(one.RGBA.size(), two.RGBA.size());
    ASSERT_FALSE(one.RGBA.empty());
    EXPECT_EQ(std::memcmp(one.RGBA.data(), two.RGBA.data(), one.RGBA.size() * sizeof(double)), 0)
      << s.Name;
    EXPECT_GT(cqtest::MaxAlpha(one), 0.05) << s.Name;
  }
}

} // namespace
