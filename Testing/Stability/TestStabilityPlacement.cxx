// SPDX-License-Identifier: BSD-3-Clause
// Stability suite, extreme placements: coordinates offset by 1e6
// and 1e9, meshes scaled to 1e-6 and 1e6 (both filters, against the
// un-offset / unscaled result), the camera inside the mesh, on a face and at
// a vertex (against the closed form and the independent marcher), view
// angles of 0.01 and 170 degrees, images of 1 x 1 and 8192 x 1. The mesh is
// the curved cube of cqStabilityUtil.h (x_k = X_k + (1/4 - X_k^2) / 2: flat
// outer faces, curved diagonal faces) with a field quadratic in the
// parameters, or a constant density where any crack shows as a chord error.
//
// Tolerances used below, and why they hold:
// - kFloat = 1e-6 against the closed form at the exact path (1e-9): float
//   output (6e-8) + 1e-9 per ray + the field fit (1e-9 x range x slope ~1).
// - kDefaults = 2e-5 at the defaults: tighter than the README's bound
//   (IntegrationTolerance 1e-4 + termination 1e-6 + FieldTolerance 1e-7 x range
//   x slope) since the integrator delivers 20-40x below its request (these
//   cases: <= 4e-8), so a regression of the default path shows.
// - Offset / scaled against the original, both at the exact path: the input
//   differs by its rounding, delta = half an ulp of the offset per coordinate
//   (offset 1e6: 5.8e-11, 1e9: 6.0e-8; a scale by k: a relative 1.1e-16), for
//   the nodes, the camera and the cut rectangle alike. The image moves by
//   |d RGBA / dx| delta <= ~10 delta away from the silhouette (sigma <= 4,
//   chord slopes of a few on transversal crossings; pixels whose ray passes
//   within 1e-5 of the silhouette are left out, where a shift of delta may
//   flip the hit), plus one float ulp (1.2e-7) where the rounding of the
//   output flips, plus two adaptive decisions (2e-9): 2.5e-7 + 20 delta. Cut
//   values: |grad f| / range <= 3 per unit length, so 10 delta / 1 + 1e-12
//   (the inversions' own 1e-13 in parameters) relative to the range.
#include "cqStabilityUtil.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace
{
using cq::Vec3;
using namespace cqstab;

constexpr double kFloat = 1e-6;
constexpr double kDefaults = 2e-5;
constexpr double kLimit =
  60; // s per case: >= 10x the Release time (4.6 s at most), holds under ASan
const char* kSuite = "placement";

struct View
{
  Vec3 Pos, Focal, Up;
  double Angle = 30;
  bool Parallel = false;
  double Scale = 1;
  vtkSmartPointer<vtkCamera> Camera(double k = 1, const Vec3& shift = Vec3()) const
  {
    return cqtest::MakeCamera(k * this->Pos + shift, k * this->Focal + shift, this->Up, this->Angle,
      this->Parallel, k * this->Scale);
  }
};

const View kOblique{ { 1.6, -2.2, 1.4 }, { 0.03, -0.02, 0.01 }, { 0, 0, 1 } };

/// The "f" array of a cut, and its mask.
struct CutValues
{
  std::vector<double> F;
  std::vector<int> Mask;
};

CutValues Values(vtkImageData* img)
{
  CutValues v;
  vtkDataArray* f = img->GetPointData()->GetArray("f");
  vtkDataArray* m = img->GetPointData()->GetArray("vtkValidPointMask");
  if (!f || !m)
  {
    ADD_FAILURE() << "cutter output lacks f or vtkValidPointMask";
    return v;
  }
  for (vtkIdType i = 0; i < f->GetNumberOfTuples(); ++i)
  {
    v.F.push_back(f->GetComponent(i, 0));
    v.Mask.push_back(m->GetComponent(i, 0) != 0);
  }
  return v;
}

/// Both filters on the curved cube moved by x -> k x + shift, against the
/// original: image (exact path) and cut (values and mask).
void CheckPlacement(const std::string& name, double k, const Vec3& shift, double delta)
{
  const CubeShape shape0(0.5), shape(0.5, k, shift);
  auto g0 = MakeMesh(2, shape0, QuadraticField);
  auto g = MakeMesh(2, shape, QuadraticField);
  RefTF tf0 = SmoothTF(), tf = SmoothTF(0.3 * k);
  auto cam0 = kOblique.Camera(), cam = kOblique.Camera(k, shift);
  const RenderResult r0 =
    RenderAndCompare(g0, cam0, 40, 40, shape0, QuadraticField, tf0, Accuracy::Reference, 1e-9);
  EXPECT_LE(r0.Error, kFloat) << "the original against the closed form";
  auto rc = Caster(g, cam, tf, 40, 40);
  cqtest::SetReferenceAccuracy(rc, 1e-9);
  double seconds = 0;
  const Image img = cqtest::Render(rc, &seconds);
  EXPECT_EQ(NonFinite(img), 0);
  int skipped = 0;
  const double e = MaxDiffAwayFromSilhouette(
    img, r0.Img, cqtest::ContractRays(cam0, 40, 40), shape0, 1e-5, &skipped);
  EXPECT_LT(skipped, 40 * 4) << "only pixels near the silhouette are left out";
  Record(kSuite, name + "-raycaster", e, 2.5e-7 + 20 * delta, seconds, kLimit);

  // Cut: an oblique plane through the cube, 48 x 48 (orthogonal axes).
  const Vec3 o(-0.6, -0.6, -0.1), p1 = o + Vec3(1.2, 0, 0.24), p2 = o + Vec3(-0.03, 1.2, 0.15);
  double s0 = 0, s1 = 0;
  const CutValues c0 = Values(Cut(g0, o, p1, p2, 48, 48, &s0));
  const CutValues c1 = Values(Cut(g, k * o + shift, k * p1 + shift, k * p2 + shift, 48, 48, &s1));
  ASSERT_EQ(c0.F.size(), c1.F.size());
  double err = 0;
  int maskDiff = 0, valid = 0;
  for (size_t i = 0; i < c0.F.size(); ++i)
  {
    const int ii = static_cast<int>(i % 48), jj = static_cast<int>(i / 48);
    const Vec3 x = o + (ii / 47.0) * (p1 - o) + (jj / 47.0) * (p2 - o);
    EXPECT_TRUE(std::isfinite(c1.F[i]));
    if (c0.Mask[i] != c1.Mask[i])
    {
      maskDiff += std::fabs(shape0.Depth(x)) > 1e-5;
      continue;
    }
    if (c0.Mask[i])
    {
      ++valid;
      err = std::max(err, std::fabs(c1.F[i] - c0.F[i]) / 0.68); // nodal range 0.16 .. 0.84
    }
  }
  EXPECT_EQ(maskDiff, 0) << name << ": mask differs away from the boundary";
  EXPECT_GT(valid, 48 * 48 / 3);
  Record(kSuite, name + "-cutter", err, 1e-12 + 10 * delta, s1, kLimit);
}
} // namespace

//==============================================================================
// Offsets 1e6 and 1e9, scales 1e-6 and 1e6 (see the tolerances above).
//==============================================================================
TEST(StabilityPlacement, OffsetsOf1e6And1e9)
{
  CheckPlacement("offset-1e6", 1, Vec3(1e6, -1e6, 1e6), std::ldexp(1.0, 19 - 52 - 1));
  CheckPlacement("offset-1e9", 1, Vec3(1e9, 1e9, -1e9), std::ldexp(1.0, 29 - 52 - 1));
}

TEST(StabilityPlacement, ScaledTo1em6And1e6)
{
  CheckPlacement("scale-1e-6", 1e-6, Vec3(), 1.1e-16);
  CheckPlacement("scale-1e6", 1e6, Vec3(), 1.1e-16);
}

//==============================================================================
// The camera inside the mesh, on an internal face (the flat plane x = 1/8,
// the image of X = 0), at an interior vertex ((1/8)^3, shared by many curved
// elements), on an outer face and at an outer corner, perspective 90 degrees:
// rays start inside (or on) elements. Constant density: alpha = 1 - exp(
// -sigma chord) from the camera, pixel by pixel (a crack or a double count
// at the start shows), at the defaults too (a constant field is integrated
// exactly). Smooth field: closed form at kFloat / kDefaults, and the
// independent marcher (cqReference.h: point location + exact inversion,
// midpoint rule) on 6 pixels: its error is sigma_max (4) x step / 4 at the
// exit boundary + O(step^2) (it starts inside, no entry error): 1e-3 at the
// fine step 2.5e-4; the halving difference is printed.
//==============================================================================
TEST(StabilityPlacement, CameraInsideOnAFaceAtAVertex)
{
  const CubeShape shape(0.5);
  auto gd = MakeMesh(2, shape, ConstantField);
  auto gs = MakeMesh(2, shape, QuadraticField);
  const struct
  {
    const char* Name;
    View V;
  } cases[] = {
    { "inside", { { 0.01, -0.07, 0.23 }, { 0.4, 0.3, -0.2 }, { 0, 0, 1 }, 90 } },
    { "on-internal-face", { { 0.125, 0.03, -0.21 }, { -0.3, 0.2, 0.1 }, { 0, 0, 1 }, 90 } },
    { "at-vertex", { { 0.125, 0.125, 0.125 }, { 0.5, -0.3, 0.2 }, { 0, 0, 1 }, 90 } },
    { "on-outer-face", { { 0.5, 0.1, 0.2 }, { -0.5, 0, 0 }, { 0, 0, 1 }, 90 } },
    { "at-outer-corner", { { 0.5, 0.5, 0.5 }, { 0, 0, 0 }, { 0, 0, 1 }, 90 } },
  };
  const RefTF smooth = SmoothTF();
  cqtest::Marcher marcher(
    gs, gs->GetPointData()->GetScalars(), false, 0, 0, cqtest::MakeCqTF(smooth.Spec()));
  ASSERT_TRUE(marcher.Ok);
  for (const auto& c : cases)
  {
    auto cam = c.V.Camera();
    const std::string name = std::string("camera-") + c.Name;
    CheckRender(kSuite, name + "-density", gd, cam, 32, 32, shape, ConstantField, DensityTF(),
      kFloat, kFloat, 1e-9, kLimit);
    const auto r = CheckRender(kSuite, name + "-smooth", gs, cam, 32, 32, shape, QuadraticField,
      smooth, kFloat, kDefaults, 1e-9, kLimit);
    const auto t0 = cqtest::Clock::now();
    double err = 0, conv = 0;
    cqtest::MarchCheck(marcher, cqtest::ContractRays(cam, 32, 32), r[0].Img,
      cqtest::SpreadPixels(32, 32, 6, 17), 5e-4, err, conv);
    std::printf("  %s: marcher halving difference %.2e\n", name.c_str(), conv);
    Record(kSuite, name + "-marcher", err, 1e-3, cqtest::Seconds(t0), kLimit);
  }
}

//==============================================================================
// View angles of 0.01 degrees (the camera 5000 away: nearly parallel rays
// whose directions differ by 1.7e-6 rad across the image) and 170 degrees
// (inside the mesh: rays up to 85 degrees off axis; and 0.1 above a face),
// and a parallel view of scale 1e-4 (a 2e-4 wide window).
//==============================================================================
TEST(StabilityPlacement, ViewAnglesOf0p01And170Degrees)
{
  const CubeShape shape(0.5);
  auto g = MakeMesh(2, shape, QuadraticField);
  const RefTF tf = SmoothTF();
  const Vec3 dir = cq::Normalized(kOblique.Pos - kOblique.Focal);
  const View views[] = {
    { kOblique.Focal + 5000 * dir, kOblique.Focal, { 0, 0, 1 }, 0.01 },
    { { 0.05, -0.1, 0.02 }, { 1, 0.2, 0.1 }, { 0, 0, 1 }, 170 },
    { { 0.03, 0.02, 0.6 }, { 0, 0, 0 }, { 0, 1, 0 }, 170 },
    { kOblique.Pos, kOblique.Focal, { 0, 0, 1 }, 30, true, 1e-4 },
  };
  const char* names[] = { "angle-0.01", "angle-170-inside", "angle-170-above", "parallel-1e-4" };
  for (int v = 0; v < 4; ++v)
  {
    auto cam = views[v].Camera();
    CheckRender(
      kSuite, names[v], g, cam, 32, 32, shape, QuadraticField, tf, kFloat, kDefaults, 1e-9, kLimit);
  }
}

//==============================================================================
// Images of 1 x 1 (perspective: the ray through the focal point; parallel:
// the camera's own ray) and 8192 x 1 (parallel, across the whole mesh, 1.7e-4
// between rays; perspective from inside with aspect 8192: rays to within
// 0.03 degrees of perpendicular to the view direction at the row's ends).
//==============================================================================
TEST(StabilityPlacement, Images1x1And8192x1)
{
  const CubeShape shape(0.5);
  auto g = MakeMesh(2, shape, QuadraticField);
  const RefTF tf = SmoothTF();
  const struct
  {
    const char* Name;
    View V;
    int W;
  } cases[] = {
    { "image-1x1-perspective", kOblique, 1 },
    { "image-1x1-parallel", { kOblique.Pos, kOblique.Focal, { 0, 0, 1 }, 30, true, 0.5 }, 1 },
    { "image-8192x1-parallel", { { 0, 0.1, 2 }, { 0, 0.1, 0 }, { 0, 1, 0 }, 30, true, 0.7 / 8192 },
      8192 },
    { "image-8192x1-perspective-inside", { { 0.05, -0.1, 0.02 }, { 0.3, 0.9, 0.1 }, { 0, 0, 1 } },
      8192 },
  };
  for (const auto& c : cases)
  {
    auto cam = c.V.Camera();
    const auto r = CheckRender(
      kSuite, c.Name, g, cam, c.W, 1, shape, QuadraticField, tf, kFloat, kDefaults, 1e-9, kLimit);
    EXPECT_EQ(r[1].Img.W, c.W);
    EXPECT_EQ(r[1].Img.H, 1);
  }
}
