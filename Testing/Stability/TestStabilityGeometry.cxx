// SPDX-License-Identifier: BSD-3-Clause
// Stability suite, stiff geometry: boundary-layer slivers of aspect
// 1e2..1e4, elements at the edge of validity (min det J -> 0+), rays through
// vertices and along edges, rays grazing curved faces where two intersection
// roots merge. Every case against the closed form of cqStabilityUtil.h (the
// region's chord and the field through the inverse map), both filters where
// they apply, no NaN, no crack (pixel-wise chords), a bounded time.
//
// Tolerances used below, and why they hold:
// - kFloat = 1e-6 on RGBA: the output is float (half an ulp at 1 is 6e-8) and
//   the exact path at 1e-9 adds ~1e-8; what is left is the hit positions,
//   which Newton refines to round-off (a relative 1e-15 of the element,
//   times sigma * chord <= ~5 here). A crack or a double count of any element
//   segment longer than 1e-6 / sigma fails it.
// - kCut = 1e-10 of the range on cutter values: the cutter's inversion stops
//   at a parameter step below 1e-13, the closed form is exact; |grad_u f| is
//   at most a few times the range, so ~1e-12 is expected.
#include "cqStabilityUtil.h"

#include "vtkCellType.h"
#include "vtkIntArray.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace
{
using cq::Vec3;
using namespace cqstab;

constexpr double kFloat = 1e-6;
constexpr double kCut = 1e-10;
constexpr double kTangent = 1e-5; // see GrazingRaysWhereTwoRootsMerge
// Defaults (FieldTolerance 1e-7, IntegrationTolerance 1e-4, termination 1e-6):
// the README's bound is 1e-4 per ray + 1e-6 + 1e-7 x range x the opacity
// slope x chord / unit (~1e-7 here: the field along a curved segment is a fit);
// 2e-5 is tighter, since the integrator delivers 20-40x below its request
// (these cases: <= 5e-8), so a regression of the default path shows; a missed
// or doubled segment costs orders of magnitude more.
constexpr double kDefaults = 2e-5;
constexpr double kLimit = 30; // s per case: ~100x the Release time (x CQ_TIME_GUARD_SCALE)
const char* kSuite = "geometry";

RefTF LinearTF(double unit)
{
  RefTF tf;
  tf.Opacity = { { 0.0, 0.05 }, { 1.0, 0.6 } };
  tf.Color[0] = 0.9;
  tf.Color[1] = 0.5;
  tf.Color[2] = 0.2;
  tf.Unit = unit;
  return tf;
}

double NodalRange(vtkUnstructuredGrid* g)
{
  double r[2];
  g->GetPointData()->GetScalars()->GetRange(r);
  return r[1] - r[0];
}
} // namespace

//==============================================================================
// Boundary-layer slivers: the bent layer z = 0.3 (x - 0.1)^2 +- T/2 over
// [-1/2, 1/2]^2 in 2 x 2 x 2 cubes: elements 0.5 wide and T/2 thick, aspect
// ratio 1/T = 1e2, 1e3, 1e4, curved (the bend is exact). Field quadratic in
// the parameters (steep across the layer: 0.3 over T). Unit distance T, so
// sigma * chord is O(1) for rays crossing the layer. Views: an oblique
// perspective one from above, and a grazing parallel one along x where rays
// meet the curved faces at small angles (nearly tangent at the layer's low
// point) and travel inside the layer. Cutter: the plane x = 0.37 across the
// layer (a flat strip in that plane), 48 x 48 over twice the thickness.
//==============================================================================
TEST(StabilityGeometry, BoundaryLayerSlivers)
{
  const Field F = [](const Vec3& X) { return 0.5 + 0.3 * X.z + 0.2 * X.x * X.x - 0.1 * X.y; };
  for (double T : { 1e-2, 1e-3, 1e-4 })
  {
    const LayerShape shape(T, 0.3, 0.1);
    auto g = MakeMesh(2, shape, F);
    const std::string aspect = "aspect" + std::to_string(static_cast<int>(std::lround(1 / T)));
    const RefTF tf = LinearTF(T);
    auto above = cqtest::MakeCamera({ 0.6, -0.9, 1.5 }, { 0, 0, 0.05 }, { 0, 0, 1 }, 40);
    auto grazing =
      cqtest::MakeCamera({ -1.5, 0.013, 0.05 }, { 0, 0.02, 0.0503 }, { 0, 0, 1 }, 30, true, 0.06);
    const struct
    {
      const char* Name;
      vtkCamera* Cam;
    } views[] = { { "above", above }, { "grazing", grazing } };
    for (const auto& v : views)
    {
      CheckRender(kSuite, "sliver-" + aspect + "-" + v.Name, g, v.Cam, 32, 32, shape, F, tf, kFloat,
        kDefaults, 1e-9, kLimit);
    }
    const double zc = 0.3 * 0.27 * 0.27;
    const CutCheck c = CheckCut(g, Vec3(0.37, -0.55, zc - T), Vec3(0.37, 0.55, zc - T),
      Vec3(0.37, -0.55, zc + T), 48, 48, shape, F, NodalRange(g), 1e-9 * T);
    EXPECT_EQ(c.NonFinite, 0);
    EXPECT_EQ(c.Wrong, 0) << aspect;
    EXPECT_GT(c.Valid, 48 * 48 / 4) << aspect;
    Record(kSuite, "sliver-" + aspect + "-cut", c.MaxError, kCut, c.Seconds, kLimit);
  }
}

//==============================================================================
// Elements at the edge of validity: one straight tetrahedron whose edge node
// on (0, 1) sits at 1/4 + delta of the edge (delta = 1/4: the midpoint). At
// 1/4 (the quarter-point element) det J vanishes at corner 0; here
// min det J = 4 delta x the straight value, delta = 1e-2, 1e-4, 1e-6. The
// region is still the straight tetrahedron (the node moves along the straight
// edge), and a field linear in x is reproduced exactly (f o x is quadratic in
// the parameters), so the closed form is the chord of four planes and the
// linear field, whatever the parametrization. The inversion near corner 0 is
// ill-conditioned in u (du ~ dx / (4 delta)) but f(u(x)) = g.x(u) depends on
// the residual only, so the value tolerance stays kCut. The cutter samples
// the plane z = 3e-3 next to the singular corner and the plane z = 0.3.
//==============================================================================
namespace
{
vtkSmartPointer<vtkUnstructuredGrid> QuarterPointTet(
  const TetShape& t, double delta, const Field& F)
{
  Vec3 x[10];
  for (int k = 0; k < 4; ++k)
  {
    x[k] = t.P[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& a = t.P[cq::kTetEdge[e][0]];
    const Vec3& b = t.P[cq::kTetEdge[e][1]];
    const double w = e == 0 ? 0.25 + delta : 0.5;
    x[4 + e] = a + w * (b - a);
  }
  return QuadraticTetGrid(x, F);
}
} // namespace

TEST(StabilityGeometry, NearlyInvalidQuarterPointElements)
{
  TetShape shape;
  shape.P[0] = Vec3(0, 0, 0);
  shape.P[1] = Vec3(1, 0, 0);
  shape.P[2] = Vec3(0, 1, 0);
  shape.P[3] = Vec3(0, 0, 1);
  const Field F = [](const Vec3& x) { return 0.5 + 0.3 * x.x - 0.5 * x.y + 0.8 * x.z; };
  const double range = 1.3; // corner values 0.5, 0.8, 0, 1.3
  auto cam = cqtest::MakeCamera({ 1.7, -1.1, 1.3 }, { 0.25, 0.25, 0.25 }, { 0, 0, 1 }, 40);
  // A view into the singular corner: a narrow cone around the ray to corner 0.
  auto corner = cqtest::MakeCamera({ -0.3, -0.2, -0.25 }, { 0, 0, 0 }, { 0, 0, 1 }, 3);
  for (double delta : { 1e-2, 1e-4, 1e-6 })
  {
    auto g = QuarterPointTet(shape, delta, F);
    char name[64];
    std::snprintf(name, sizeof(name), "quarterpoint-%.0e", delta);
    const RefTF tf = LinearTF(0.2);
    const RenderResult r =
      RenderAndCompare(g, cam, 40, 40, shape, F, tf, Accuracy::Reference, 1e-9);
    Record(kSuite, std::string(name) + "-oblique", r.Error, kFloat, r.Seconds, kLimit);
    const RenderResult c =
      RenderAndCompare(g, corner, 32, 32, shape, F, tf, Accuracy::Reference, 1e-9);
    Record(kSuite, std::string(name) + "-corner", c.Error, kFloat, c.Seconds, kLimit);
    for (double z : { 0.3, 3e-3 })
    {
      const double h = z < 0.1 ? 4 * z : 0.75;
      const CutCheck k = CheckCut(g, Vec3(-0.01, -0.01, z), Vec3(h, -0.01, z), Vec3(-0.01, h, z),
        40, 40, shape, F, range, 1e-12);
      EXPECT_EQ(k.NonFinite, 0);
      EXPECT_EQ(k.Wrong, 0) << name << " z = " << z;
      EXPECT_GT(k.Valid, 40 * 40 / 4);
      Record(kSuite, std::string(name) + "-cut-z" + (z < 0.1 ? "3e-3" : "0.3"), k.MaxError, kCut,
        k.Seconds, kLimit);
    }
  }
}

//==============================================================================
// Rays through vertices and along edges of curved elements: the cube with
// curved interior faces (x_k = X_k + (1/4 - X_k^2) / 2: outer faces flat, the
// cube faces X_k = 0 map to the flat planes x_k = 1/8, the tetrahedra's
// diagonal faces curved), constant density, so alpha = 1 - exp(-sigma chord)
// pixel by pixel: any crack or double count at a shared vertex, edge or face
// shows. (1) Parallel rays along z on the lattice x, y = k/32: through every
// mesh vertex (x_k in {-1/2, 1/8, 1/2}), along every vertical edge (the
// images of edges along Z are vertical lines), in the flat internal faces
// x = 1/8 and y = 1/8; rays on the outer faces (x or y = +-1/2) lie on the
// boundary, where either answer is consistent, and are skipped (margin).
// (2) Perspective along the main diagonal, which holds the corners
// (-1/2)^3, (1/8)^3 and (1/2)^3: the centre pixel's ray enters and leaves at
// cube corners and passes the interior vertex.
//==============================================================================
TEST(StabilityGeometry, RaysThroughVerticesAndAlongEdges)
{
  const CubeShape shape(0.5);
  const Field F = ConstantField;
  auto g = MakeMesh(2, shape, F);
  const RefTF tf = DensityTF();
  auto lattice = cqtest::MakeCamera(
    { 1.0 / 64, 1.0 / 64, 2 }, { 1.0 / 64, 1.0 / 64, 0 }, { 0, 1, 0 }, 30, true, 1.0);
  const RenderResult a =
    RenderAndCompare(g, lattice, 64, 64, shape, F, tf, Accuracy::Defaults, 1e-9);
  EXPECT_LE(a.Skipped, 4 * 64 + 8) << "only the rays on the outer faces are skipped";
  Record(kSuite, "lattice-vertices-edges", a.Error, kFloat, a.Seconds, kLimit);
  auto diagonal = cqtest::MakeCamera({ 1.5, 1.5, 1.5 }, { 0.125, 0.125, 0.125 }, { 0, 0, 1 }, 20);
  const RenderResult d =
    RenderAndCompare(g, diagonal, 33, 33, shape, F, tf, Accuracy::Defaults, 1e-9);
  EXPECT_NEAR(d.Img.At(16, 16, 3), d.Exact.At(16, 16, 3), kFloat) << "the diagonal ray";
  EXPECT_GT(d.Exact.At(16, 16, 3), 0.9);
  Record(kSuite, "diagonal-through-vertices", d.Error, kFloat, d.Seconds, kLimit);
}

//==============================================================================
// Grazing rays where two roots merge: the bent layer z = 0.5 (x - 0.13)^2 +-
// T/2, T = 1/4, constant density (sigma = 4 ln 2 with opacity 1/2 per unit
// 1/4). Rays tangent to the bottom face (outside the layer, touching it) and
// to the top face (inside, touching it from below), at the lowest point
// (along x) and at x = 0.33 (slope 0.2), then moved by e T in z,
// e = +-1e-8, +-1e-10, 1e-9, +-1e-12, 0. Bottom, e > 0: a chord of
// 2 sqrt(e T / C) (1.4e-4 at e = 1e-8, 1.4e-6 at e = 1e-12); e <= 0: nothing
// (alpha 0, no segment). Top, e > 0: the ray leaves and re-enters, the chord
// shrinks by 2 sqrt(e T / C); e <= 0: unbroken.
//
// Resolvable contacts (|e| >= 1e-10): kFloat. Near a double root the root
// positions are conditioned as sqrt(rounding / C): a relative 2e-16
// perturbation moves them by ~3e-8, alpha by sigma x 3e-8 ~ 1e-7, so a lost
// or spurious chord of 1.4e-5 (e = 1e-10: 4e-5 in alpha) fails by far.
// Ambiguous contacts (|e| <= 1e-12): cqPatch.h calls a hit Tangent, by
// design, when |cos(ray, normal)| <= kPatchTangentSafety sqrt(noise / size)
// = 8 sqrt(16 eps x 1.2 / 0.35) ~ 8.8e-7 (noise: round-off of the patch
// projected from the ray origin ~1.2 away; size: the face's ~0.35), and a
// tangent contact contributes no length. Here |cos| = 2 C u at the roots
// +-u, so a chord of up to 2u = 8.8e-7 / C = 1.8e-6 may be dropped: alpha
// by sigma x 1.8e-6 = 5e-6. kTangent = 1e-5 states that bound (e = 1e-12
// is just inside it: |cos| = 7.1e-7); the chord must still be continuous
// (no spurious segment, nothing larger lost).
// Segment counts: no segment on a miss; e < 0 at the top gives the count of
// e = -1e-8; e >= 0 at most two more (the element at the tangency split in
// two, or its two neighbours); a resolvable bottom chord at least one.
//==============================================================================
TEST(StabilityGeometry, GrazingRaysWhereTwoRootsMerge)
{
  const double T = 0.25, C = 0.5, X0 = 0.13;
  const LayerShape shape(T, C, X0);
  const Field F = ConstantField;
  auto g = MakeMesh(2, shape, F);
  const RefTF tf = DensityTF();
  auto rc = Caster(g, RayCamera({ Vec3(-0.7, 0.21, 0), Vec3(1, 0, 0) }), tf, 1, 1);
  cqtest::SetReferenceAccuracy(rc, 1e-9);
  rc->ComputeSegmentCountsOn();
  const double es[] = { -1e-8, -1e-10, -1e-12, 0, 1e-12, 1e-10, 1e-9, 1e-8 };
  for (double ut : { 0.0, 0.2 })
  {
    for (int side : { -1, 1 })
    {
      double err = 0, errAmbiguous = 0, seconds = 0;
      int base = -1;
      for (double e : es)
      {
        // Tangent line to z = C u^2 + side T/2 at u = ut, moved by e T in z.
        const double slope = 2 * C * ut;
        const double x0 = -0.7, u0 = x0 - X0;
        const double z0 = C * ut * ut + side * 0.5 * T + slope * (u0 - ut) + e * T;
        cq::Ray ray;
        ray.Origin = Vec3(x0, 0.21, z0);
        ray.Direction = cq::Normalized(Vec3(1, 0, slope));
        rc->SetCamera(RayCamera(ray));
        double s = 0;
        const Image img = cqtest::Render(rc, &s);
        seconds += s;
        double exact[4];
        ExactRay(ray, shape, F, tf, exact);
        ASSERT_EQ(NonFinite(img), 0);
        const bool ambiguous = std::fabs(e) <= 1e-12;
        for (int c = 0; c < 4; ++c)
        {
          double& m = ambiguous ? errAmbiguous : err;
          m = std::max(m, std::fabs(img.At(0, 0, c) - exact[c]));
        }
        auto* counts =
          vtkIntArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("SegmentCount"));
        ASSERT_NE(counts, nullptr);
        const int n = counts->GetValue(0);
        std::printf("  grazing u=%.1f side=%+d e=%+.0e: alpha %.9f exact %.9f segments %d\n", ut,
          side, e, img.At(0, 0, 3), exact[3], n);
        if (side < 0 && e <= 0)
        {
          EXPECT_EQ(n, 0) << "a ray outside the layer has no segment";
          EXPECT_EQ(img.At(0, 0, 3), 0.0);
        }
        if (side > 0 && e < 0)
        {
          base = base < 0 ? n : base;
          EXPECT_EQ(n, base) << "no spurious segment inside the layer, e = " << e;
        }
        if (side > 0 && e >= 0)
        {
          EXPECT_GE(n, base);
          EXPECT_LE(n, base + 2) << "e = " << e;
        }
        if (side < 0 && e > 0)
        {
          if (!ambiguous) // within 1e-12 of tangency either answer is right
          {
            EXPECT_GE(n, 1) << "the short chord is found, e = " << e;
          }
          EXPECT_LE(n, 2);
        }
      }
      char name[64];
      std::snprintf(name, sizeof(name), "grazing-%s-u%.1f", side < 0 ? "bottom" : "top", ut);
      Record(kSuite, name, err, kFloat, seconds, kLimit);
      Record(kSuite, std::string(name) + "-ambiguous", errAmbiguous, kTangent, 0, kLimit);
    }
  }
}

//==============================================================================
// Faces nearly tangent to the ray: parallel rays at an angle eta = 1e-4 and
// 1e-8 to the cube's flat top face z = 1/2 (entering through it at a glancing
// angle) and to the flat internal face z = 1/8 of the curved cube (the image
// of Z = 0, between two layers of curved elements), constant density. The
// chord is the box's; near the top face it changes by 1/eta per unit of
// height, so a ray direction rounded differently (1e-16) moves the entry by
// 1e-16 / eta <= 1e-8 and alpha by sigma x that: within kFloat (pixels
// within 1e-9 eta of the silhouette are left out). A crack or a
// double count along the long glancing crossing of the internal face (up to
// 1 / eta long in the face's neighbourhood) fails by far.
//==============================================================================
TEST(StabilityGeometry, FacesNearlyTangentToTheRay)
{
  const CubeShape shape(0.5);
  const Field F = ConstantField;
  auto g = MakeMesh(2, shape, F);
  const RefTF tf = DensityTF();
  for (double zc : { 0.5, 0.125 })
  {
    for (double eta : { 1e-4, 1e-8 })
    {
      // Parallel scale eta: the 64 rows span heights zc + eta / 2 +- eta at
      // x = -1/2, i.e. glancing entries (and, below the top face, glancing
      // exits) all along the cube.
      auto cam =
        cqtest::MakeCamera({ -1, 0.1, zc + eta }, { 0, 0.1, zc }, { 0, 0, 1 }, 30, true, eta);
      const RenderResult r =
        RenderAndCompare(g, cam, 8, 64, shape, F, tf, Accuracy::Defaults, 1e-9 * eta);
      int partial = 0;
      for (size_t k = 3; k < r.Exact.RGBA.size(); k += 4)
      {
        partial += r.Exact.RGBA[k] > 0.01 && r.Exact.RGBA[k] < 0.9;
      }
      if (zc == 0.5) // the internal face leaves the chord (1) whole
      {
        EXPECT_GT(partial, 8 * 16) << "rays of partial chords (glancing crossings)";
      }
      char name[64];
      std::snprintf(
        name, sizeof(name), "tangent-%s-face-%.0e", zc == 0.5 ? "outer" : "internal", eta);
      Record(kSuite, name, r.Error, kFloat, r.Seconds, kLimit);
    }
  }
}
