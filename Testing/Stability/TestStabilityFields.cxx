// SPDX-License-Identifier: BSD-3-Clause
// Stability suite, stiff fields: steep layers (a tanh opacity of
// width 1e-3 of the field's variation over an element), field ranges of
// 1e-12 and 1e12, transfer-function peaks 1e-3 of the range wide, opacity
// near 1 (early termination), exactly 1, and exactly 0. Against the closed
// form of cqStabilityUtil.h: the chord of the cube and the field through the
// inverse map, the optical depth integrated piece by piece between the
// transfer-function nodes (where the integrand is smooth) to 1e-12.
//
// Tolerances used below, and why they hold:
// - kFloat = 1e-6 (the exact path at 1e-9): float output (half an ulp at 1
//   is 6e-8) + the integration tolerance 1e-9 per ray + the field fit (exact
//   on the straight cubes; 1e-9 x range x the opacity slope on curved ones).
// - kDefaults = 1e-3 (defaults): the accuracy contract at the default
//   MaximumError, every case (measured: <= 3e-5; the figures go to
//   stability.csv, where a regression shows before it breaks the bound).
#include "cqStabilityUtil.h"

#include "vtkCellType.h"
#include "vtkDoubleArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkPointData.h"
#include "vtkPoints.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <string>
#include <vector>

namespace
{
using cq::Vec3;
using namespace cqstab;

constexpr double kFloat = 1e-6;
constexpr double kDefaults = 1e-3;
constexpr double kLimit = 30; // s per case: ~100x the Release time (x CQ_TIME_GUARD_SCALE)
const char* kSuite = "fields";

/// Linear field on the straight cubes: 0.05 .. 0.95 over [-1/2, 1/2]^3.
double Linear(const Vec3& X)
{
  return 0.5 + 0.4 * X.x + 0.3 * X.y + 0.2 * X.z;
}

vtkSmartPointer<vtkCamera> Oblique()
{
  return cqtest::MakeCamera({ 1.6, -2.2, 1.4 }, { 0.03, -0.02, 0.01 }, { 0, 0, 1 }, 30);
}

RefTF WithColor(RefTF tf)
{
  tf.Color[0] = 0.8;
  tf.Color[1] = 0.4;
  tf.Color[2] = 0.1;
  return tf;
}
} // namespace

//==============================================================================
// A steep layer: opacity 0.45 (1 + tanh((f - 0.52) / w)) through 41 nodes over
// +-6 w, with w = 1e-3 x 0.27 (the field's variation across an element of
// the 2 x 2 x 2 straight cubes: |grad f| 0.54 x edge 0.5), i.e. a layer
// 2.5e-4 thick in space. The field is linear, so on straight elements the
// field along a segment is exact and only the integration is left.
//==============================================================================
TEST(StabilityFields, SteepTanhLayer)
{
  const CubeShape shape;
  auto g = MakeMesh(2, shape, Linear);
  const double w = 1e-3 * 0.27;
  RefTF tf;
  tf.Opacity.push_back({ 0.0, 0.45 * (1 + std::tanh(-0.52 / w)) });
  for (int k = 0; k <= 40; ++k)
  {
    const double f = 0.52 + w * (-6 + 12.0 * k / 40);
    tf.Opacity.push_back({ f, 0.45 * (1 + std::tanh((f - 0.52) / w)) });
  }
  tf.Opacity.push_back({ 1.0, 0.9 });
  tf.Unit = 0.25;
  tf = WithColor(tf);
  auto cam = Oblique();
  const auto r = CheckRender(
    kSuite, "tanh-layer", g, cam, 40, 40, shape, Linear, tf, kFloat, kDefaults, 1e-9, kLimit);
  EXPECT_GT(cqtest::MaxAlpha(r[1].Img), 0.5);
}

//==============================================================================
// Field ranges from 1e-300 to 1.7e308 (near the largest double, where the
// Bezier conversion 2 f_mid - (f_a + f_b) / 2 overflows unless scaled): the
// field times k, the transfer-function nodes times k: the same image in exact
// arithmetic. What differs is the rounding of k f and k x (a relative 1e-16,
// i.e. ~1e-15 in opacity) and, possibly, an adaptive decision taken the other
// way (each image is within its accuracy of the integral): at the exact path
// 2 x 1e-9 + a float ulp (1.2e-7) -> 2e-7; at the defaults 2 x kDefaults.
// Each scaled image is also checked against the closed form at kFloat. On the
// curved cube (fitted field).
//==============================================================================
TEST(StabilityFields, FieldRangesFrom1em300To1e308)
{
  const CubeShape shape(0.5);
  const RefTF base = SmoothTF();
  auto cam = Oblique();
  auto g1 = MakeMesh(2, shape, QuadraticField);
  Image ref1[2];
  for (int a = 0; a < 2; ++a)
  {
    ref1[a] = RenderAndCompare(g1, cam, 32, 32, shape, QuadraticField, base,
      a == 0 ? Accuracy::Reference : Accuracy::Defaults, 1e-9)
                .Img;
  }
  for (double k : { 1e-300, 1e-12, 1e12, 1e300, 1e307, 1.7e308 })
  {
    const Field Fk = [k](const Vec3& X) { return k * QuadraticField(X); };
    auto g = MakeMesh(2, shape, Fk);
    RefTF tf = base;
    for (auto& n : tf.Opacity)
    {
      n[0] *= k;
    }
    char name[64];
    std::snprintf(name, sizeof(name), "range-%.2g", k);
    const auto r =
      CheckRender(kSuite, name, g, cam, 32, 32, shape, Fk, tf, kFloat, kDefaults, 1e-9, kLimit);
    const double d0 = cqtest::Compare(r[0].Img, ref1[0]).Max;
    const double d1 = cqtest::Compare(r[1].Img, ref1[1]).Max;
    Record(kSuite, std::string(name) + "-vs-unscaled", d0, 2e-7, r[0].Seconds, kLimit);
    Record(
      kSuite, std::string(name) + "-vs-unscaled-defaults", d1, 2 * kDefaults, r[1].Seconds, kLimit);
  }
}

//==============================================================================
// Vector magnitudes whose squares leave the doubles: components k f (0.6, 0,
// 0.8) have the magnitude k f, and with the nodes times k the image is the
// scalar field's. At k = 1e-200 the squares underflow to 0 and at 1e200 and
// 1e308 they overflow, unless the sum is taken relative to the largest
// component. Tolerances: 0.6^2 + 0.8^2 = 1 to a few ulps, so the exact path
// is within 2e-7 of the unscaled scalar image, as in the ranges case.
//==============================================================================
TEST(StabilityFields, VectorMagnitudesFrom1em200To1e308)
{
  const CubeShape shape(0.5);
  const RefTF base = SmoothTF();
  auto cam = Oblique();
  auto g = MakeMesh(2, shape, QuadraticField);
  auto scalarCaster = Caster(g, cam, base, 32, 32);
  cqtest::SetReferenceAccuracy(scalarCaster, 1e-9);
  const Image scalar = cqtest::Render(scalarCaster);
  vtkDataArray* f = g->GetPointData()->GetArray("f");
  for (double k : { 1e-200, 1.0, 1e200, 1e308 })
  {
    vtkNew<vtkDoubleArray> v;
    v->SetName("v");
    v->SetNumberOfComponents(3);
    v->SetNumberOfTuples(f->GetNumberOfTuples());
    for (vtkIdType i = 0; i < f->GetNumberOfTuples(); ++i)
    {
      const double x = k * f->GetComponent(i, 0);
      v->SetTuple3(i, 0.6 * x, 0.0, 0.8 * x);
    }
    g->GetPointData()->AddArray(v);
    RefTF tf = base;
    for (auto& n : tf.Opacity)
    {
      n[0] *= k;
    }
    auto rc = Caster(g, cam, tf, 32, 32);
    rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "v");
    cqtest::SetReferenceAccuracy(rc, 1e-9);
    vtkNew<cqtest::MessageObserver> messages;
    messages->Watch(rc);
    double seconds = 0;
    const Image img = cqtest::Render(rc, &seconds);
    EXPECT_EQ(messages->Errors, 0) << "k = " << k << ": " << messages->LastError;
    EXPECT_EQ(NonFinite(img), 0);
    char name[64];
    std::snprintf(name, sizeof(name), "magnitude-%.2g-vs-scalar", k);
    Record(kSuite, name, cqtest::Compare(img, scalar).Max, 2e-7, seconds, kLimit);
  }
}

//==============================================================================
// The cutter near the largest double: the field k F with k = 1.7e308 (the
// nodes' interpolation sum overflows unless scaled) is resampled to kCut =
// 1e-10 of its range (the cutter's inversion tolerance, as in the geometry
// suite), with no Inf or NaN; an overshoot past DBL_MAX saturates at it.
//==============================================================================
TEST(StabilityFields, CutNearTheLargestDouble)
{
  const CubeShape shape(0.5);
  for (double k : { 1.0, 1.7e308 })
  {
    const Field Fk = [k](const Vec3& X) { return k * QuadraticField(X); };
    auto g = MakeMesh(2, shape, Fk);
    double range[2];
    g->GetPointData()->GetArray("f")->GetRange(range);
    const CutCheck c = CheckCut(g, Vec3(-0.6, -0.6, 0.1), Vec3(0.6, -0.6, 0.1),
      Vec3(-0.6, 0.6, 0.1), 41, 41, shape, Fk, range[1] - range[0], 1e-9);
    EXPECT_EQ(c.NonFinite, 0) << k;
    EXPECT_EQ(c.Wrong, 0) << k;
    EXPECT_GT(c.Valid, 41 * 41 / 4) << k;
    char name[64];
    std::snprintf(name, sizeof(name), "cut-%.2g", k);
    Record(kSuite, name, c.MaxError, 1e-10, c.Seconds, kLimit);
  }
  // Edge nodes at the largest double and corners at 0.9 of it: inside an
  // element the quadratic overshoots past DBL_MAX (by 5% at the centroid) and
  // saturates there.
  auto g = MakeMesh(1, shape, [](const Vec3&) { return 0.9 * DBL_MAX; });
  vtkDataArray* f = g->GetPointData()->GetArray("f");
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    vtkIdType n;
    const vtkIdType* ids;
    g->GetCellPoints(c, n, ids);
    for (vtkIdType k = 4; k < n; ++k)
    {
      f->SetComponent(ids[k], 0, DBL_MAX); // edge nodes; the corners stay at 0.9 of it
    }
  }
  vtkSmartPointer<vtkImageData> img =
    Cut(g, Vec3(-0.45, -0.45, 0.05), Vec3(0.45, -0.45, 0.05), Vec3(-0.45, 0.45, 0.05), 21, 21);
  vtkDataArray* out = img->GetPointData()->GetArray("f");
  ASSERT_NE(out, nullptr);
  double hi = 0;
  for (vtkIdType i = 0; i < out->GetNumberOfTuples(); ++i)
  {
    ASSERT_TRUE(std::isfinite(out->GetComponent(i, 0))) << i;
    hi = std::max(hi, out->GetComponent(i, 0));
  }
  EXPECT_EQ(hi, DBL_MAX) << "no sample saturates";
}

//==============================================================================
// Transfer-function peaks 1e-3 of the field's range wide (a triangle 0 -> 0.9
// -> 0 over 6.8e-4, and one 0 -> 0.6 -> 0), zero elsewhere, on the curved
// cube with a quadratic field: the defaults within 1e-3 of the integral (the
// accuracy contract: every segment is split at the nodes, so a peak is never
// missed, and the field tolerance follows the peak's slope 0.9 / 3.4e-4 of the
// range), the exact path within 1e-5 (its field tolerance 1e-9 x the same
// slope ~3e-6, + kFloat). The image must show
// the peaks: many pixels with alpha > 1e-2.
//==============================================================================
TEST(StabilityFields, NarrowTransferFunctionPeaks)
{
  const CubeShape shape(0.5);
  auto g = MakeMesh(2, shape, QuadraticField);
  double range[2];
  g->GetPointData()->GetScalars()->GetRange(range);
  const double w = 1e-3 * (range[1] - range[0]);
  const double p1 = 0.4137, p2 = 0.6071;
  RefTF tf;
  tf.Opacity = { { 0.0, 0.0 }, { p1 - w / 2, 0.0 }, { p1, 0.9 }, { p1 + w / 2, 0.0 },
    { p2 - w / 2, 0.0 }, { p2, 0.6 }, { p2 + w / 2, 0.0 }, { 1.0, 0.0 } };
  tf.Unit = 0.01;
  tf = WithColor(tf);
  auto cam = Oblique();
  const auto r = CheckRender(
    kSuite, "narrow-peaks", g, cam, 40, 40, shape, QuadraticField, tf, 1e-5, 1e-3, 1e-9, kLimit);
  int lit = 0;
  for (size_t k = 3; k < r[1].Img.RGBA.size(); k += 4)
  {
    lit += r[1].Img.RGBA[k] > 1e-2;
  }
  std::printf("  narrow peaks: %d of %d pixels with alpha > 1e-2, max alpha %.3f\n", lit,
    r[1].Img.W * r[1].Img.H, cqtest::MaxAlpha(r[1].Img));
  EXPECT_GT(lit, r[1].Img.W * r[1].Img.H / 10) << "the peaks are missed";
}

//==============================================================================
// Opacity near 1 (early termination), exactly 1, and reaching 1 at one node.
// - a = 1 - 1e-9 everywhere: sigma = 20.7 / u, alpha = 1 - exp(-sigma chord);
//   the defaults stop once T < 1e-6, so alpha is at most 1e-6 short: 2e-6
//   with the float output; the exact path (no termination) within kFloat.
// - a = 1 everywhere: every ray that enters is opaque at once: RGBA =
//   (c, 1) exactly (float rounding of c: 3e-8), 0 elsewhere.
// - a ramp 0.1 -> 1 -> 0.1 with a = 1 at f = 0.6 only: opaque where the
//   field crosses 0.6 (the contract's "a = 1 is opaque", a single point
//   included), finite elsewhere.
//==============================================================================
TEST(StabilityFields, OpacityNearAndAtOne)
{
  const CubeShape shape;
  auto g = MakeMesh(2, shape, Linear);
  auto cam = Oblique();
  RefTF nearOne;
  nearOne.Opacity = { { 0.0, 1 - 1e-9 }, { 1.0, 1 - 1e-9 } };
  nearOne.Unit = 0.25;
  nearOne = WithColor(nearOne);
  const auto a = CheckRender(
    kSuite, "opacity-1-1e-9", g, cam, 40, 40, shape, Linear, nearOne, kFloat, 2e-6, 1e-9, kLimit);
  RefTF one = nearOne;
  one.Opacity = { { 0.0, 1.0 }, { 1.0, 1.0 } };
  CheckRender(
    kSuite, "opacity-exactly-1", g, cam, 40, 40, shape, Linear, one, 1e-7, 1e-7, 1e-9, kLimit);
  RefTF touch = nearOne;
  touch.Opacity = { { 0.0, 0.1 }, { 0.6, 1.0 }, { 1.0, 0.1 } };
  touch.Unit = 2;
  const auto t = CheckRender(kSuite, "opacity-1-at-a-node", g, cam, 40, 40, shape, Linear, touch,
    kFloat, kDefaults, 1e-9, kLimit);
  int opaque = 0, partial = 0;
  for (size_t k = 3; k < t[0].Exact.RGBA.size(); k += 4)
  {
    opaque += t[0].Exact.RGBA[k] == 1.0;
    partial += t[0].Exact.RGBA[k] > 0 && t[0].Exact.RGBA[k] < 1.0;
  }
  EXPECT_GT(opaque, 50) << "rays crossing f = 0.6";
  EXPECT_GT(partial, 50) << "rays that do not";
}

//==============================================================================
// Opacity exactly 0: everywhere (the image is exactly 0, no NaN from
// -ln(1 - 0) / u or 0 x inf), and on [0, 0.55] with a ramp above, on the
// curved cube (segments whose fitted field range maps to zero opacity are
// skipped: no segment with a non-zero part may be).
//==============================================================================
TEST(StabilityFields, OpacityExactlyZero)
{
  const CubeShape shape(0.5);
  auto g = MakeMesh(2, shape, QuadraticField);
  auto cam = Oblique();
  RefTF zero;
  zero.Opacity = { { 0.0, 0.0 }, { 1.0, 0.0 } };
  zero = WithColor(zero);
  auto rc = Caster(g, cam, zero, 40, 40);
  double seconds = 0;
  const Image img = cqtest::Render(rc, &seconds);
  double m = 0;
  for (double v : img.RGBA)
  {
    m = std::max(m, std::isfinite(v) ? std::fabs(v) : HUGE_VAL);
  }
  ASSERT_EQ(img.RGBA.size(), static_cast<size_t>(4 * 40 * 40));
  Record(kSuite, "opacity-exactly-0", m, 0.0, seconds, kLimit);
  RefTF part = zero;
  part.Opacity = { { 0.0, 0.0 }, { 0.55, 0.0 }, { 0.7, 0.5 }, { 1.0, 0.5 } };
  part.Unit = 0.2;
  CheckRender(kSuite, "opacity-0-below-0.55", g, cam, 40, 40, shape, QuadraticField, part, kFloat,
    kDefaults, 1e-9, kLimit);
}

//==============================================================================
// Near-constant fields (solver noise): one straight quadratic tetrahedron
// (corners 0, e_x, e_y, e_z) whose nodal field is base + d i, i the VTK point
// index, with base, d = 1e5, 1e-11 (16 x 16) and 1, 1e-15 (32 x 32): a field
// range of 9 d, ~6 and ~40 units in the last place of base. Rendered at the
// defaults with a ramp property over the nodal range (opacity 0 -> 0.9,
// constant colour) and with no property (the gray ramp over the range,
// opacity 0 -> 1, unit 1/10 of the diagonal sqrt 3). The transfer functions'
// nodes sit at the field's round-off level: the evaluated field, and so sigma
// and c, are noise between quadrature nodes.
//
// Closed form: the field is the quadratic interpolant base + g(x) of the
// offsets d_i = fl(base + d i) - base (exact doubles); opacity increases with
// the field, so the exact image of the field shifted by -delta and +delta
// brackets every pixel's alpha, where delta = 32 units in the last place of
// base bounds the filter's field error: its evaluation round-off (< 6 ulps)
// and the fit through the exact inverse map, whose tolerance (1e-7 x range =
// 1e-21 here) is below round-off, so it ends at the round-off of the
// inversions and the fit (16 ulps is measurably too few: one pixel of the
// 1 + 1e-15 i image falls 0.049 below its bracket; 32 holds). The references
// integrate g -+ delta against the shifted nodes, free of the cancellation.
// Outside the bracket by at most tol 1e-4 + float output: 2e-4. For 1e5 the
// bracket is [0, 1] (the field is not resolved at all: it is constant to
// round-off, and each segment takes the closed form of one value over its
// chord, A = 1 - (1 - a)^(L / u), RGB = c A: with the gray ramp c = a, so
// R = a A is checked pixel by pixel, a = 1 - (1 - A)^(u / L), to 1e-5: float
// output 6e-8 over the slope dA / da <= L / u (1 - a)^(L / u - 1) ~ 6). With
// the property's constant colour RGB = c A holds for any field, to the
// integration tolerance 1e-4 (measured: 5e-8 and 3e-6).
// Hang guard: 0.5 s per image (x CQ_TIME_GUARD_SCALE; Release: <= 0.04 s;
// the unbounded subdivision took 1.2 to 8 s on these images, and far longer
// on finer ones).
//==============================================================================
namespace
{
/// Quadratic shape functions of VTK_QUADRATIC_TETRA on the tetrahedron 0,
/// e_x, e_y, e_z at the barycentric point (1 - x - y - z, x, y, z).
double TetInterpolant(const double v[10], const Vec3& p)
{
  const double l[4] = { 1 - p.x - p.y - p.z, p.x, p.y, p.z };
  double s = 0;
  for (int k = 0; k < 4; ++k)
  {
    s += v[k] * l[k] * (2 * l[k] - 1);
  }
  for (int e = 0; e < 6; ++e)
  {
    s += v[4 + e] * 4 * l[cq::kTetEdge[e][0]] * l[cq::kTetEdge[e][1]];
  }
  return s;
}

vtkSmartPointer<vtkUnstructuredGrid> NoisyTet(const TetShape& t, const double f[10])
{
  Vec3 x[10];
  StraightTetNodes(t.P, x);
  return QuadraticTetGrid(x, f);
}
} // namespace

TEST(StabilityFields, NearConstantFieldsFromSolverNoise)
{
  constexpr double kNearConstantLimit = 0.5;
  TetShape shape;
  shape.P[0] = Vec3(0, 0, 0);
  shape.P[1] = Vec3(1, 0, 0);
  shape.P[2] = Vec3(0, 1, 0);
  shape.P[3] = Vec3(0, 0, 1);
  auto cam = cqtest::MakeCamera({ 1.7, -1.1, 1.3 }, { 0.25, 0.25, 0.25 }, { 0, 0, 1 }, 25);
  struct Case
  {
    double Base, D;
    int N;
  };
  for (const Case& c : { Case{ 1e5, 1e-11, 16 }, Case{ 1, 1e-15, 32 } })
  {
    double f[10], off[10];
    for (int i = 0; i < 10; ++i)
    {
      f[i] = c.Base + c.D * i;
      off[i] = f[i] - c.Base; // exact (Sterbenz)
    }
    const double lo = *std::min_element(off, off + 10), hi = *std::max_element(off, off + 10);
    ASSERT_GT(hi, lo);
    auto g = NoisyTet(shape, f);
    const double delta = 32 * c.Base * DBL_EPSILON;
    const cqtest::ContractRays rays(cam, c.N, c.N);
    for (int withProperty = 0; withProperty < 2; ++withProperty)
    {
      // The reference transfer function on the offsets (constant colour for
      // the property; the gray ramp's alpha alone without).
      RefTF ref;
      ref.Opacity = { { lo, 0.0 }, { hi, withProperty ? 0.9 : 1.0 } };
      ref.Unit = withProperty ? 0.3 : std::sqrt(3.0) / 10;
      ref = withProperty ? WithColor(ref) : ref;
      RefTF prop = ref;
      prop.Opacity = { { c.Base + lo, 0.0 }, { c.Base + hi, 0.9 } };
      auto rc = withProperty ? Caster(g, cam, prop, c.N, c.N)
                             : cqtest::MakeCaster(g, cam, nullptr, c.N, c.N);
      double seconds = 0;
      const Image img = cqtest::Render(rc, &seconds);
      ASSERT_EQ(img.RGBA.size(), static_cast<size_t>(4 * c.N * c.N));
      EXPECT_EQ(NonFinite(img), 0);
      double worst = 0, worstConsistency = 0;
      int covered = 0;
      for (int j = 0; j < c.N; ++j)
      {
        for (int i = 0; i < c.N; ++i)
        {
          const cq::Ray r = rays.Pixel(i, j);
          std::vector<Interval> iv;
          shape.Intervals(r, iv);
          double lower[4], upper[4];
          ExactRay(
            r, shape, [&](const Vec3& x) { return TetInterpolant(off, x) - delta; }, ref, lower);
          ExactRay(
            r, shape, [&](const Vec3& x) { return TetInterpolant(off, x) + delta; }, ref, upper);
          const double A = img.At(i, j, 3);
          worst = std::max({ worst, lower[3] - A, A - upper[3] });
          if (iv.empty() || iv[0][1] - iv[0][0] < 1e-3)
          {
            continue; // missed or grazing: the silhouette, where A is ~0 anyway
          }
          ++covered;
          if (withProperty)
          {
            for (int k = 0; k < 3; ++k)
            {
              worstConsistency =
                std::max(worstConsistency, std::fabs(img.At(i, j, k) - ref.Color[k] * A));
            }
          }
          else if (c.Base == 1e5 && A < 1)
          {
            const double L = iv[0][1] - iv[0][0];
            const double a = img.At(i, j, 0) / A;
            worstConsistency =
              std::max(worstConsistency, std::fabs(A - (1 - std::pow(1 - a, L / ref.Unit))));
          }
        }
      }
      char name[96];
      std::snprintf(name, sizeof(name), "near-constant-%g+%gi-%s", c.Base, c.D,
        withProperty ? "ramp" : "no-property");
      std::printf(
        "  %s: %d covered pixels, max alpha %.3f\n", name, covered, cqtest::MaxAlpha(img));
      EXPECT_GT(covered, c.N * c.N / 8) << name;
      EXPECT_GT(cqtest::MaxAlpha(img), 0.05) << name;
      // Outside the bracket by at most the float output (6e-8) + tol 1e-4.
      Record(kSuite, name, std::max(worst, 0.0), 2e-4, seconds, kNearConstantLimit);
      Record(kSuite, std::string(name) + "-closed-form", worstConsistency,
        withProperty ? 1e-4 : 1e-5, seconds, kNearConstantLimit);
    }
  }
}

//==============================================================================
// Stiff extinction: one curved quadratic tetrahedron 1e6 in size (a part in
// micrometres) with VTK's default unit distance 1 (so sigma is ~1e6 / the
// element size), opacity and gray ramps over [0, 1024], and the field
// F(x) = 900 + 100 x_1 / 1e6 (F is linear and the map quadratic, so the
// element reproduces F exactly). The ray is opaque within ~1 / sigma(F) < 1
// unit of where it enters: EXACT must give A = 1 and the colour at the entry
// point, c = F(entry) / 1024 (the limit sigma -> inf). Tolerance 1e-4: the
// colour changes by 1e-4 / 1024 per unit, so over the few units the light
// comes from by < 1e-6; the entry point from the float Depth output (ulp 0.25
// at 2e6) adds 2.5e-8, the float RGBA 6e-8. SAMPLED (its first sample half a
// step, 1/1000 of the diagonal, inside) must agree within 2e-3
// (100 / 1024 x 1.7e3 / 1e6 ~ 1.7e-4, and its opacity correction).
//==============================================================================
TEST(StabilityFields, StiffExtinctionInAMicrometreElement)
{
  const double size = 1e6;
  const Vec3 P[4] = { Vec3(0, 0, 0), Vec3(size, 0, 0), Vec3(0, size, 0), Vec3(0, 0, size) };
  auto F = [&](const Vec3& x) { return 900 + 100 * x.x / size; };
  Vec3 x[10];
  StraightTetNodes(P, x);
  for (int k = 4; k < 10; ++k)
  {
    // Bulge the edge midpoints outwards (curved faces; a valid element).
    x[k] = x[k] + 0.06 * size * cq::Normalized(x[k] - Vec3(0.25, 0.25, 0.25) * size);
  }
  auto g = QuadraticTetGrid(x, F);
  auto cam =
    cqtest::MakeCamera(Vec3(1.7, -1.1, 1.3) * size, Vec3(0.25, 0.25, 0.25) * size, { 0, 0, 1 }, 40);
  const int n = 16;
  // VTK's default unit distance 1; opacity and gray ramps over [0, 1024]
  // (VTK's default gray map; its default opacity, 1 everywhere here, would
  // make every ray opaque at the entry without any integration).
  vtkNew<vtkVolumeProperty> prop;
  vtkNew<vtkPiecewiseFunction> opacity;
  opacity->AddPoint(0, 0);
  opacity->AddPoint(1024, 1);
  vtkNew<vtkPiecewiseFunction> gray;
  gray->AddPoint(0, 0);
  gray->AddPoint(1024, 1);
  prop->SetScalarOpacity(opacity);
  prop->SetColor(gray);
  ASSERT_EQ(prop->GetScalarOpacityUnitDistance(), 1.0);
  Image img[2];
  double seconds[2];
  vtkFloatArray* depth = nullptr;
  vtkSmartPointer<vtkCurvedQuadraticRayCaster> keep;
  for (int m = 0; m < 2; ++m)
  {
    auto rc = cqtest::MakeCaster(g, cam, prop, n, n);
    rc->SetComputeDepth(true);
    if (m == 1)
    {
      rc->SetMethodToSampled();
    }
    img[m] = cqtest::Render(rc, &seconds[m]);
    if (m == 0)
    {
      depth = vtkFloatArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("Depth"));
      keep = rc;
    }
  }
  ASSERT_NE(depth, nullptr);
  const cqtest::ContractRays rays(cam, n, n);
  double errFront = 0, errSampled = 0;
  int covered = 0;
  for (int j = 0; j < n; ++j)
  {
    for (int i = 0; i < n; ++i)
    {
      const double d = depth->GetValue(j * n + i);
      if (d < 0 || img[1].At(i, j, 3) < 0.5)
      {
        continue; // a miss, or a ray grazing the silhouette (SAMPLED sees little)
      }
      ++covered;
      const cq::Ray r = rays.Pixel(i, j);
      const double c = F(r.Origin + d * cq::Normalized(r.Direction)) / 1024;
      errFront = std::max(errFront, std::fabs(img[0].At(i, j, 3) - 1));
      for (int k = 0; k < 3; ++k)
      {
        errFront = std::max(errFront, std::fabs(img[0].At(i, j, k) - c));
        errSampled = std::max(errSampled, std::fabs(img[0].At(i, j, k) - img[1].At(i, j, k)));
      }
    }
  }
  std::printf("  stiff: %d covered pixels, EXACT centre (%.6f, %.3f), SAMPLED %.6f\n", covered,
    img[0].At(n / 2, n / 2, 0), img[0].At(n / 2, n / 2, 3), img[1].At(n / 2, n / 2, 0));
  EXPECT_GT(covered, n * n / 8);
  EXPECT_EQ(NonFinite(img[0]), 0);
  Record(kSuite, "stiff-1e6-element-vs-front-colour", errFront, 1e-4, seconds[0], kLimit);
  Record(kSuite, "stiff-1e6-element-vs-sampled", errSampled, 2e-3, seconds[1], kLimit);
}
