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
// - kDefaults = 2e-5 (defaults), where the slope is moderate: tighter than the
//   README's bound (IntegrationTolerance 1e-4 per ray + TerminationTransmittance
//   1e-6 + FieldTolerance 1e-7 x range x slope) because the integrator's error
//   control delivers 20-40x below its request (these cases: <= 1.1e-6 at
//   IntegrationTolerance 1e-4), so a regression of the default path shows; for
//   the narrow peaks the slope is ~2000 / range and the issue-3 promise 1e-3 is
//   asserted instead.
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
// Field ranges 1e-12 and 1e12: the field times k, the transfer-function nodes
// times k: the same image in exact arithmetic. What differs is the rounding
// of k f and k x (a relative 1e-16, i.e. ~1e-15 in opacity) and, possibly,
// an adaptive decision taken the other way (each image is within its
// accuracy of the integral): at the exact path 2 x 1e-9 + a float ulp
// (1.2e-7) -> 2e-7; at the defaults 2 x kDefaults. Each scaled image is also
// checked against the closed form at kFloat. On the curved cube (fitted field).
//==============================================================================
TEST(StabilityFields, FieldRangesOf1em12And1e12)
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
  for (double k : { 1e-12, 1e12 })
  {
    const Field Fk = [k](const Vec3& X) { return k * QuadraticField(X); };
    auto g = MakeMesh(2, shape, Fk);
    RefTF tf = base;
    for (auto& n : tf.Opacity)
    {
      n[0] *= k;
    }
    char name[64];
    std::snprintf(name, sizeof(name), "range-%.0e", k);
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
// Transfer-function peaks 1e-3 of the field's range wide (a triangle 0 -> 0.9
// -> 0 over 6.8e-4, and one 0 -> 0.6 -> 0), zero elsewhere, on the curved
// cube with a quadratic field: the defaults within 1e-3 of the integral (the
// issue-3 promise: every segment is split at the nodes, so a peak is never
// missed; the field fit's 1e-7 x range error is multiplied by the peak's
// slope 0.9 / 3.4e-4 of the range, ~3e-4), the exact path within 1e-5 (its
// field tolerance 1e-9 x the same slope ~3e-6, + kFloat). The image must show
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
