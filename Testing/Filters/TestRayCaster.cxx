// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster: the image against exact integrals that do not
// depend on the mesh (slab chords, the global quadratic field), against the
// independent point-location marcher (cqReference.h), and the pipeline
// contract (arrays, MTime, caching, threads, abort, leave-out, bad input).
//
// Rays come from the ray contract of docs/design.md in world coordinates
// (ContractRays in cqRayCasterTestUtil.h), independently of the filter's
// camera code, so a contract slip there shows up as an image error.
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticSceneCache.h"

#include "cqIntegrate.h"
#include "cqIntegrateOracles.h"
#include "cqPolynomial.h"
#include "cqReference.h"

#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkCellType.h"
#include "vtkColorTransferFunction.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkIntArray.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkStringArray.h"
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
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace
{
using cqtest::Clock;
using cqtest::Compare;
using cqtest::ConstantTF;
using cqtest::ContractRays;
using cqtest::ErrorStats;
using cqtest::Grab;
using cqtest::Image;
using cqtest::MakeCamera;
using cqtest::MakeCaster;
using cqtest::MakeCqTF;
using cqtest::MakeProperty;
using cqtest::MarchCheck;
using cqtest::Marcher;
using cqtest::MaxAlpha;
using cqtest::Render;
using cqtest::Rng;
using cqtest::Seconds;
using cqtest::SetReferenceAccuracy;
using cqtest::Slab;
using cqtest::SpreadPixels;
using cqtest::TFSpec;
using cqtest::Where;

using cqtest::Contains;

//------------------------------------------------------------------------------
// Meshes
//------------------------------------------------------------------------------
vtkSmartPointer<vtkUnstructuredGrid> Cubes(int resolution, double twist)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(resolution);
  src->SetTwistAngle(twist);
  src->Update();
  vtkSmartPointer<vtkUnstructuredGrid> g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  return g;
}

/// The paper's transfer functions and camera for the twisted cubes (Figure 8).
vtkSmartPointer<vtkVolumeProperty> TwistedProperty()
{
  auto prop = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
    vtkCurvedQuadraticPaperSource::TWISTED_CUBES, prop);
  return prop;
}

vtkSmartPointer<vtkCamera> TwistedCamera()
{
  auto cam = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, cam);
  return cam;
}

/// The straight cubes [-1/2, 1/2]^3 of `resolution`^3 cubes with every edge
/// node that is not on the cube's boundary moved by `amplitude` x the cube
/// edge length in a seeded random direction: curved interior faces, flat outer
/// faces. Point scalars "rho" = `value` everywhere.
vtkSmartPointer<vtkUnstructuredGrid> CurvedInteriorCube(
  int resolution, double amplitude, uint64_t seed, double value, int* moved = nullptr)
{
  auto g = Cubes(resolution, 0.0);
  vtkPoints* pts = g->GetPoints();
  const double h = 1.0 / resolution;
  Rng rng(seed);
  int count = 0;
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i)
  {
    double p[3];
    pts->GetPoint(i, p);
    bool corner = true, boundary = false;
    for (int k = 0; k < 3; ++k)
    {
      const long a = std::lround((p[k] + 0.5) * 2 * resolution); // lattice of half edges
      corner = corner && (a % 2 == 0);
      boundary = boundary || a == 0 || a == 2 * resolution;
    }
    double v[3];
    rng.UnitVector(v); // drawn for every point, so the pattern does not depend on order tricks
    if (corner || boundary || amplitude == 0)
    {
      continue;
    }
    for (int k = 0; k < 3; ++k)
    {
      p[k] += amplitude * h * v[k];
    }
    pts->SetPoint(i, p);
    ++count;
  }
  pts->Modified();
  vtkNew<vtkDoubleArray> rho;
  rho->SetName("rho");
  rho->SetNumberOfTuples(pts->GetNumberOfPoints());
  rho->Fill(value);
  g->GetPointData()->SetScalars(rho);
  if (moved)
  {
    *moved = count;
  }
  return g;
}

/// Smooth transfer function over the cubes' field range [0, 0.5625]: an
/// opacity ramp with two moderate peaks and a three-node colour ramp.
TFSpec SmoothTF()
{
  TFSpec s;
  s.Opacity = { { 0.0, 0.0 }, { 0.12, 0.05 }, { 0.2, 0.45 }, { 0.27, 0.08 }, { 0.38, 0.15 },
    { 0.43, 0.6 }, { 0.48, 0.2 }, { 0.5625, 0.35 } };
  s.Color = { { 0.0, 0.1, 0.2, 0.9 }, { 0.25, 0.2, 0.9, 0.3 }, { 0.5625, 1.0, 0.3, 0.1 } };
  s.Unit = 0.3;
  return s;
}

vtkSmartPointer<vtkCamera> ObliqueCamera()
{
  return MakeCamera({ 1.6, -2.2, 1.4 }, { 0.03, -0.02, 0.01 }, { 0, 0, 1 }, 30);
}

vtkSmartPointer<vtkCamera> ObliqueParallelCamera()
{
  return MakeCamera({ 2.1, 1.3, -1.1 }, { -0.02, 0.01, 0.03 }, { 0.2, 0, 1 }, 30, true, 0.95);
}

//------------------------------------------------------------------------------
// Exact references for straight meshes
//------------------------------------------------------------------------------

/// Exact image of the straight cubes with f = 3/4 |x|^2: the ray's chord of
/// [-1/2, 1/2]^3 and the global quadratic along it, integrated to 1e-13.
Image QuadraticFieldReference(const ContractRays& rays, const cq::TransferFunction& tf)
{
  Image img;
  img.W = rays.W;
  img.H = rays.H;
  img.RGBA.assign(static_cast<size_t>(4 * rays.W * rays.H), 0.0);
  for (int j = 0; j < rays.H; ++j)
  {
    for (int i = 0; i < rays.W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      double s0, s1;
      if (!Slab(r, -0.5, 0.5, s0, s1))
      {
        continue;
      }
      const double L = s1 - s0;
      const cq::Vec3 p0 = r.Origin + s0 * r.Direction;
      // f(p0 + t L d) = 3/4 (|p0|^2 + 2 t L p0.d + t^2 L^2), |d| = 1.
      const double a[3] = { 0.75 * cq::Dot(p0, p0), 1.5 * L * cq::Dot(p0, r.Direction),
        0.75 * L * L };
      const cq::BernsteinPoly f = cq::FromMonomial(a, 2);
      const cq::SegmentResult s = cq::IntegrateSegmentExact(f, L, tf, 1e-13);
      double* px = &img.RGBA[4 * (static_cast<size_t>(j) * rays.W + i)];
      for (int c = 0; c < 3; ++c)
      {
        px[c] = s.RGB[c];
      }
      px[3] = 1.0 - s.Transmittance;
    }
  }
  return img;
}

/// Exact image of a straight-tet mesh with one constant per element: every
/// tetrahedron clipped by its four planes, the segments sorted and composited
/// with the closed form of a constant field.
Image CellConstantReference(vtkUnstructuredGrid* g, const std::vector<double>& value,
  const ContractRays& rays, const cq::TransferFunction& tf)
{
  struct Tet
  {
    cq::Vec3 N[4];
    double D[4]; // inside: N.x <= D
  };
  std::vector<Tet> tets(static_cast<size_t>(g->GetNumberOfCells()));
  vtkNew<vtkIdList> ids;
  static const int faces[4][3] = { { 0, 1, 3 }, { 1, 2, 3 }, { 2, 0, 3 }, { 0, 2, 1 } };
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    g->GetCellPoints(c, ids);
    cq::Vec3 x[4];
    for (int k = 0; k < 4; ++k)
    {
      double p[3];
      g->GetPoint(ids->GetId(k), p);
      x[k] = cq::Vec3(p[0], p[1], p[2]);
    }
    const cq::Vec3 centre = 0.25 * (x[0] + x[1] + x[2] + x[3]);
    for (int f = 0; f < 4; ++f)
    {
      cq::Vec3 n = cq::Cross(x[faces[f][1]] - x[faces[f][0]], x[faces[f][2]] - x[faces[f][0]]);
      double d = cq::Dot(n, x[faces[f][0]]);
      if (cq::Dot(n, centre) > d) // orient outward whatever the node order
      {
        n = -n;
        d = -d;
      }
      tets[c].N[f] = n;
      tets[c].D[f] = d;
    }
  }
  Image img;
  img.W = rays.W;
  img.H = rays.H;
  img.RGBA.assign(static_cast<size_t>(4 * rays.W * rays.H), 0.0);
  struct Seg
  {
    double S0, S1;
    size_t Cell;
  };
  std::vector<Seg> segs;
  for (int j = 0; j < rays.H; ++j)
  {
    for (int i = 0; i < rays.W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      segs.clear();
      for (size_t c = 0; c < tets.size(); ++c)
      {
        double s0 = 0, s1 = HUGE_VAL;
        for (int f = 0; f < 4 && s0 < s1; ++f)
        {
          const double nd = cq::Dot(tets[c].N[f], r.Direction);
          const double no = tets[c].D[f] - cq::Dot(tets[c].N[f], r.Origin);
          if (nd == 0)
          {
            if (no < 0)
            {
              s1 = -1;
            }
          }
          else if (nd > 0)
          {
            s1 = std::min(s1, no / nd);
          }
          else
          {
            s0 = std::max(s0, no / nd);
          }
        }
        if (s1 > s0)
        {
          segs.push_back({ s0, s1, c });
        }
      }
      std::sort(segs.begin(), segs.end(), [](const Seg& a, const Seg& b) { return a.S0 < b.S0; });
      double rgba[4] = { 0, 0, 0, 0 }, T = 1;
      for (const Seg& s : segs)
      {
        cq::Composite(rgba, T, cq::IntegrateConstantField(value[s.Cell], s.S1 - s.S0, tf));
      }
      double* px = &img.RGBA[4 * (static_cast<size_t>(j) * rays.W + i)];
      std::copy(rgba, rgba + 4, px);
    }
  }
  return img;
}
} // namespace

//==============================================================================
// 1. Linear-edge mesh, quadratic field: RGBA within 1e-6 of the exact integral.
//
// Why 1e-6 holds: on linear-edge elements the field along a segment is the
// exact quadratic (no fit error), faces are planes (hits to round-off), and
// each ray is integrated to MaximumError 1e-6, the bound this test holds it
// to (2.3e-6 measured at the default 1e-3; float output, relative rounding
// 6e-8 on values <= 1). The reference is computed without the mesh at all
// (slab chord + the global polynomial 3/4 |x|^2).
//==============================================================================
TEST(RayCaster, LinearEdgeQuadraticFieldIsExact)
{
  auto g = Cubes(4, 0.0);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  const cq::TransferFunction tf = MakeCqTF(spec);
  struct View
  {
    const char* Name;
    vtkSmartPointer<vtkCamera> Camera;
    int W, H;
  };
  const View views[] = { { "oblique perspective", ObliqueCamera(), 48, 40 },
    { "oblique parallel", ObliqueParallelCamera(), 40, 48 } };
  for (const View& v : views)
  {
    auto rc = MakeCaster(g, v.Camera, prop, v.W, v.H);
    rc->SetMaximumError(1e-6);
    const auto t0 = Clock::now();
    const Image img = Render(rc);
    const double t = Seconds(t0);
    const Image ref = QuadraticFieldReference(ContractRays(v.Camera, v.W, v.H), tf);
    const ErrorStats e = Compare(img, ref);
    std::printf("[ linear-edge, %s %dx%d ] max %.3g rms %.3g (%.1f ms, %lld segments)\n", v.Name,
      v.W, v.H, e.Max, e.Rms, 1e3 * t, static_cast<long long>(rc->GetLastNumberOfSegments()));
    EXPECT_GT(MaxAlpha(ref), 0.3) << v.Name << ": the scene must be visibly opaque";
    EXPECT_LE(e.Max, 1e-6) << v.Name << Where(img, e);
  }
}

//==============================================================================
// 2. Constant density in a cube of curved interior elements with flat outer
// faces: alpha = 1 - exp(-sigma chord), RGB = c alpha, within 1e-6 on every
// pixel. The field is constant, so the integral along any union of segments is
// the closed form of the total length: any crack (missing length) or double
// count (extra length) between neighbours shows as a chord error of
// d alpha = sigma T d(chord). 1e-6 holds because nothing is approximated but
// the hit positions (round-off) and the float output (6e-8).
//
// Views: an oblique perspective view, and an axis-aligned parallel view whose
// pixel centres are exactly (in binary) the points x, y = k/16, so rays run in
// the lattice planes x = k/4 and y = k/4 and along the lattice lines where
// both hold: along the shared flat faces and edges of the straight mesh, and
// through the shared (unmoved) vertices of the curved one. Rays in the outer
// planes x = +-1/2 or y = +-1/2 lie on the boundary: there either answer (0,
// or the full chord) is a consistent convention, half of it is not.
//==============================================================================
namespace
{
struct DensityResult
{
  double MaxAlphaErr = 0, MaxColorErr = 0, MaxVertexErr = 0;
  int InsidePixels = 0, BoundaryRays = 0, BoundaryInside = 0, VertexRays = 0;
};

constexpr uint64_t kDisplacementSeed = 20240611u;

/// Axis-aligned view: 32 x 32 pixels, parallel scale 1, camera shifted by 1/32
/// so pixel centres are (i - 15) / 16 exactly.
vtkSmartPointer<vtkCamera> LatticeCamera()
{
  return MakeCamera(
    { 1.0 / 32, 1.0 / 32, 3 }, { 1.0 / 32, 1.0 / 32, 0 }, { 0, 1, 0 }, 30, true, 1.0);
}

/// Renders the constant-density cube and checks every pixel, the rays along
/// lattice vertex lines (x and y both multiples of 1/4) included; those are
/// counted (VertexRays) and their largest error reported separately.
DensityResult CheckConstantDensity(double amplitude, vtkCamera* cam, int W, int H, const char* name)
{
  const double a = 0.3, colour[3] = { 0.2, 0.6, 0.9 };
  const TFSpec spec = ConstantTF(a, colour);
  auto prop = MakeProperty(spec);
  const double sigma = -std::log1p(-a) / spec.Unit;
  int moved = 0;
  auto g = CurvedInteriorCube(4, amplitude, kDisplacementSeed, 0.5, &moved);
  if (amplitude > 0)
  {
    EXPECT_GT(moved, 200) << "interior edge nodes moved";
  }
  auto rc = MakeCaster(g, cam, prop, W, H);
  const Image img = Render(rc);
  DensityResult res;
  if (img.W != W)
  {
    ADD_FAILURE() << name << ": no image";
    return res;
  }
  const ContractRays rays(cam, W, H);
  double maxChord = 0;
  for (int j = 0; j < H; ++j)
  {
    for (int i = 0; i < W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      double s0 = 0, s1 = 0;
      const double chord = Slab(r, -0.5, 0.5, s0, s1) ? s1 - s0 : 0.0;
      const double alpha = -std::expm1(-sigma * chord);
      const double got = img.At(i, j, 3);
      const double ax = std::fabs(r.Origin.x), ay = std::fabs(r.Origin.y);
      const bool onBoundary = rays.Parallel && (ax == 0.5 || ay == 0.5) && ax <= 0.5 && ay <= 0.5;
      const bool vertexRay =
        rays.Parallel && chord > 0 && std::fmod(ax, 0.25) == 0 && std::fmod(ay, 0.25) == 0;
      double err = std::fabs(got - alpha);
      if (onBoundary)
      {
        ++res.BoundaryRays;
        res.BoundaryInside += std::fabs(got - alpha) < std::fabs(got) ? 1 : 0;
        err = std::min(err, std::fabs(got)); // 0 or the full chord
      }
      else if (chord > 0)
      {
        ++res.InsidePixels;
      }
      maxChord = std::max(maxChord, chord);
      std::ostringstream what;
      what << name << ", amplitude " << amplitude << ": pixel (" << i << ", " << j << ") at x "
           << r.Origin.x << ", y " << r.Origin.y << ": alpha " << got << ", exact " << alpha
           << " (chord " << chord << ", so the filter's chord is "
           << (got < 1 ? -std::log1p(-got) / sigma : HUGE_VAL) << ")";
      if (vertexRay)
      {
        ++res.VertexRays;
        res.MaxVertexErr = std::max(res.MaxVertexErr, err);
        EXPECT_LE(err, 1e-6) << what.str();
      }
      else
      {
        EXPECT_LE(err, 1e-6) << what.str();
        res.MaxAlphaErr = std::max(res.MaxAlphaErr, err);
      }
      for (int c = 0; c < 3; ++c)
      {
        const double ec = std::fabs(img.At(i, j, c) - colour[c] * got);
        res.MaxColorErr = std::max(res.MaxColorErr, ec);
        EXPECT_LE(ec, 1e-6) << name << ": colour " << c << " at (" << i << ", " << j
                            << ") is not c * alpha";
      }
    }
  }
  std::printf("[ constant density, amplitude %.2f (%d nodes moved), %s %dx%d ] alpha max err "
              "%.3g (vertex rays: %.3g over %d), colour max err %.3g, longest chord %.4f; %d "
              "boundary rays (%d counted inside); %lld segments\n",
    amplitude, moved, name, W, H, res.MaxAlphaErr, res.MaxVertexErr, res.VertexRays,
    res.MaxColorErr, maxChord, res.BoundaryRays, res.BoundaryInside,
    static_cast<long long>(rc->GetLastNumberOfSegments()));
  EXPECT_GE(res.InsidePixels, rays.Parallel ? 200 : W * H / 4) << name;
  return res;
}
} // namespace

TEST(RayCaster, ConstantDensityStraightCubeOblique)
{
  CheckConstantDensity(0.0, ObliqueCamera(), 40, 36, "oblique perspective");
}

TEST(RayCaster, ConstantDensityStraightCubeAlongFacesAndEdges)
{
  const DensityResult r =
    CheckConstantDensity(0.0, LatticeCamera(), 32, 32, "axis-aligned parallel on lattice lines");
  EXPECT_EQ(r.VertexRays, 25);
}

TEST(RayCaster, ConstantDensityCurvedInteriorOblique)
{
  CheckConstantDensity(0.03, ObliqueCamera(), 40, 36, "oblique perspective");
}

TEST(RayCaster, ConstantDensityCurvedInteriorAlongLatticeLines)
{
  // Every ray is asserted, including the 25 through lattice vertex lines
  // (x, y multiples of 1/4), which cross shared vertices of curved faces
  // (regression: an entry group at such a vertex once produced a segment from
  // the ray origin to the entry point).
  const DensityResult r =
    CheckConstantDensity(0.03, LatticeCamera(), 32, 32, "axis-aligned parallel on lattice lines");
  EXPECT_EQ(r.VertexRays, 25);
}

//==============================================================================
// 4. Camera inside the mesh, parallel projection, cell data, vector arrays.
//
// The twisted mesh has no closed-form integral, so these compare the default
// settings with the filter's own converged EXACT path (tolerance 1e-3, the
// documented default accuracy) AND, on a spread of pixels, with the
// independent marcher of cqReference.h (point location + exact inversion),
// which shares no face-hit or segment code with the filter. The marcher's
// midpoint rule has a first-order error where the ray enters or leaves the
// mesh (the cell containing the boundary is counted whole or not at all):
// |error| <= sigma_max * step / 2 per boundary crossing (sigma_max = 3.05
// here: 2e-4 at step 1.25e-4), plus O(step^2) inside. The step-halving
// difference (printed, asserted <= 5e-4) measures it: the marcher at the fine
// step is then within ~5e-4 of the integral, and 1e-3 is asserted.
//==============================================================================
TEST(RayCaster, CameraInsideTheTwistedMesh)
{
  auto g = Cubes(4, M_PI / 2);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  Marcher m(g, g->GetPointData()->GetScalars(), false, 0, 0, MakeCqTF(spec));
  ASSERT_TRUE(m.Ok);
  // At the centre (a vertex shared by many elements) and just off it.
  const cq::Vec3 positions[] = { { 0, 0, 0 }, { 0.031, -0.017, 0.011 } };
  for (const cq::Vec3& pos : positions)
  {
    auto cam = MakeCamera(pos, pos + cq::Vec3(1, 0.35, 0.2), { 0, 0, 1 }, 70);
    const int W = 32, H = 28;
    auto rc = MakeCaster(g, cam, prop, W, H);
    const Image img = Render(rc);
    auto ref = MakeCaster(g, cam, prop, W, H);
    SetReferenceAccuracy(ref);
    auto t0 = Clock::now();
    const Image exact = Render(ref);
    const double tRef = Seconds(t0);
    const ErrorStats e = Compare(img, exact);
    double minAlpha = 1;
    for (size_t k = 3; k < img.RGBA.size(); k += 4)
    {
      minAlpha = std::min(minAlpha, img.RGBA[k]);
    }
    double marchErr, marchConv;
    t0 = Clock::now();
    MarchCheck(
      m, ContractRays(cam, W, H), exact, SpreadPixels(W, H, 6, 7), 2.5e-4, marchErr, marchConv);
    const double tMarch = Seconds(t0);
    std::printf("[ camera inside at (%g, %g, %g) ] defaults vs reference: max %.3g rms %.3g; "
                "reference vs marcher: %.3g (step halving %.3g); alpha in [%.3f, %.3f]; "
                "reference %.2f s, marcher %.2f s\n",
      pos.x, pos.y, pos.z, e.Max, e.Rms, marchErr, marchConv, minAlpha, MaxAlpha(img), tRef,
      tMarch);
    // Every ray starts inside and runs out through rising f: nothing is empty.
    EXPECT_GT(minAlpha, 1e-3) << "a ray from inside the mesh saw nothing";
    EXPECT_LE(e.Max, 1e-3) << Where(img, e);
    EXPECT_LE(marchErr, 1e-3);
    EXPECT_LE(marchConv, 5e-4);
  }
}

TEST(RayCaster, ParallelProjectionTwistedMesh)
{
  auto g = Cubes(4, M_PI / 2);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  auto cam = ObliqueParallelCamera();
  const int W = 40, H = 32;
  auto rc = MakeCaster(g, cam, prop, W, H);
  const Image img = Render(rc);
  auto ref = MakeCaster(g, cam, prop, W, H);
  SetReferenceAccuracy(ref);
  const Image exact = Render(ref);
  const ErrorStats e = Compare(img, exact);
  Marcher m(g, g->GetPointData()->GetScalars(), false, 0, 0, MakeCqTF(spec));
  ASSERT_TRUE(m.Ok);
  double marchErr, marchConv;
  MarchCheck(
    m, ContractRays(cam, W, H), exact, SpreadPixels(W, H, 6, 11), 2.5e-4, marchErr, marchConv);
  std::printf("[ parallel, twisted ] defaults vs reference: max %.3g rms %.3g; reference vs "
              "marcher: %.3g (step halving %.3g)\n",
    e.Max, e.Rms, marchErr, marchConv);
  EXPECT_GT(MaxAlpha(img), 0.3);
  EXPECT_LE(e.Max, 1e-3) << Where(img, e);
  EXPECT_LE(marchErr, 1e-3);
  EXPECT_LE(marchConv, 5e-4);
}

//==============================================================================
// Cell data: a seeded random constant per element. On the straight cubes the
// exact image is computed by clipping the ray against every tetrahedron's four
// planes (closed form per segment): within 1e-6 for the same reasons as test 2.
// On the twisted mesh: the marcher with the intake's cell field (constant
// coefficients per element), within 2e-3: the marcher has a first-order error
// at every face where the value jumps (|sigma jump| * step / 2 <= 2e-4 per
// face at step 1.25e-4, ~10 faces per ray); the halving difference is printed.
//==============================================================================
TEST(RayCaster, CellDataScalars)
{
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  const cq::TransferFunction tf = MakeCqTF(spec);
  for (double twist : { 0.0, M_PI / 2 })
  {
    auto g = Cubes(4, twist);
    Rng rng(99);
    vtkNew<vtkDoubleArray> cv;
    cv->SetName("cellvalue");
    std::vector<double> values;
    for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
    {
      values.push_back(0.5625 * rng.Uniform());
      cv->InsertNextValue(values.back());
    }
    g->GetCellData()->AddArray(cv);
    auto cam = ObliqueCamera();
    const int W = 40, H = 36;
    auto rc = MakeCaster(g, cam, prop, W, H);
    rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_CELLS, "cellvalue");
    const Image img = Render(rc);
    ASSERT_FALSE(img.RGBA.empty());
    const ContractRays rays(cam, W, H);
    if (twist == 0)
    {
      const Image exact = CellConstantReference(g, values, rays, tf);
      const ErrorStats e = Compare(img, exact);
      std::printf(
        "[ cell data, straight cubes ] vs exact clipping: max %.3g rms %.3g\n", e.Max, e.Rms);
      EXPECT_GT(MaxAlpha(exact), 0.3);
      EXPECT_LE(e.Max, 1e-6) << Where(img, e);
    }
    else
    {
      Marcher m(g, cv, true, 0, 0, MakeCqTF(spec));
      ASSERT_TRUE(m.Ok);
      double marchErr, marchConv;
      MarchCheck(m, rays, img, SpreadPixels(W, H, 6, 5), 2.5e-4, marchErr, marchConv);
      std::printf(
        "[ cell data, twisted ] vs marcher: %.3g (step halving %.3g)\n", marchErr, marchConv);
      EXPECT_GT(MaxAlpha(img), 0.3);
      EXPECT_LE(marchErr, 2e-3);
    }
    // The point field gives a different picture: the association is honoured.
    auto pointRc = MakeCaster(g, cam, prop, W, H);
    const ErrorStats d = Compare(Render(pointRc), img);
    EXPECT_GT(d.Max, 0.05);
  }
}

//==============================================================================
// A 3-component point array by MAGNITUDE and by COMPONENT equals the same
// scalar supplied directly. The scalar arrays hold the very doubles the modes
// derive (sqrt of the sum of squares, the component), so the images agree to
// the float output (1e-6 allows for a last-bit difference in the magnitude).
//==============================================================================
TEST(RayCaster, VectorMagnitudeAndComponent)
{
  auto g = Cubes(4, M_PI / 2);
  vtkDataArray* f = g->GetPointData()->GetScalars();
  vtkNew<vtkDoubleArray> vec, mag, comp;
  vec->SetName("vec");
  vec->SetNumberOfComponents(3);
  mag->SetName("vmag");
  comp->SetName("vcomp1");
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    double p[3];
    g->GetPoint(i, p);
    const double v[3] = { f->GetComponent(i, 0), 0.4 * p[0] + 0.25, 0.3 * p[1] * p[2] };
    vec->InsertNextTuple(v);
    mag->InsertNextValue(std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    comp->InsertNextValue(v[1]);
  }
  g->GetPointData()->AddArray(vec);
  g->GetPointData()->AddArray(mag);
  g->GetPointData()->AddArray(comp);
  TFSpec spec = SmoothTF(); // over [0, 0.5625]; |v| spans about [0.05, 0.7]
  auto prop = MakeProperty(spec);
  auto cam = ObliqueCamera();
  const int W = 36, H = 32;
  auto render = [&](const char* name, int mode, int component)
  {
    auto rc = MakeCaster(g, cam, prop, W, H);
    rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, name);
    rc->SetVectorMode(mode);
    rc->SetVectorComponent(component);
    return Render(rc);
  };
  const Image byMag = render("vec", vtkCurvedQuadraticRayCaster::MAGNITUDE, 0);
  const Image direct = render("vmag", vtkCurvedQuadraticRayCaster::MAGNITUDE, 0);
  const Image byComp = render("vec", vtkCurvedQuadraticRayCaster::COMPONENT, 1);
  const Image directComp = render("vcomp1", vtkCurvedQuadraticRayCaster::MAGNITUDE, 0);
  const ErrorStats em = Compare(byMag, direct);
  const ErrorStats ec = Compare(byComp, directComp);
  const ErrorStats modes = Compare(byMag, byComp);
  std::printf("[ vectors ] magnitude vs scalar: max %.3g; component 1 vs scalar: max %.3g; "
              "magnitude vs component: %.3g\n",
    em.Max, ec.Max, modes.Max);
  EXPECT_GT(MaxAlpha(direct), 0.2);
  EXPECT_GT(MaxAlpha(directComp), 0.2);
  EXPECT_LE(em.Max, 1e-6) << Where(byMag, em);
  EXPECT_LE(ec.Max, 1e-6) << Where(byComp, ec);
  EXPECT_GT(modes.Max, 0.05) << "MAGNITUDE and COMPONENT gave the same image";
}

//==============================================================================
// 6. Pipeline behaviour.
//==============================================================================
TEST(RayCaster, OutputArraysAndDepth)
{
  auto g = Cubes(4, 0.0);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  auto cam = ObliqueCamera();
  const int W = 37, H = 23;
  auto rc = MakeCaster(g, cam, prop, W, H);
  rc->Update();
  vtkImageData* out = rc->GetOutput();
  int dims[3];
  out->GetDimensions(dims);
  EXPECT_EQ(dims[0], W);
  EXPECT_EQ(dims[1], H);
  EXPECT_EQ(dims[2], 1);
  vtkDataArray* rgba = out->GetPointData()->GetArray("RGBA");
  ASSERT_NE(rgba, nullptr);
  EXPECT_EQ(rgba->GetDataType(), VTK_FLOAT);
  EXPECT_EQ(rgba->GetNumberOfComponents(), 4);
  EXPECT_EQ(rgba->GetNumberOfTuples(), W * H);
  vtkDataArray* colors = out->GetPointData()->GetArray("Colors");
  ASSERT_NE(colors, nullptr);
  EXPECT_EQ(colors->GetDataType(), VTK_UNSIGNED_CHAR);
  EXPECT_EQ(colors->GetNumberOfComponents(), 4);
  EXPECT_EQ(colors->GetNumberOfTuples(), W * H);
  EXPECT_EQ(out->GetPointData()->GetArray("Depth"), nullptr);
  EXPECT_EQ(out->GetPointData()->GetArray("SegmentCount"), nullptr);
  EXPECT_EQ(out->GetPointData()->GetNumberOfArrays(), 2);

  // Colors = RGBA over the background, 8 bits (one level of rounding).
  rc->SetBackground(0.1, 0.5, 0.9);
  rc->ComputeDepthOn();
  rc->ComputeSegmentCountsOn();
  rc->Update();
  out = rc->GetOutput();
  rgba = out->GetPointData()->GetArray("RGBA");
  colors = out->GetPointData()->GetArray("Colors");
  vtkDataArray* depth = out->GetPointData()->GetArray("Depth");
  vtkDataArray* counts = out->GetPointData()->GetArray("SegmentCount");
  ASSERT_NE(depth, nullptr);
  ASSERT_NE(counts, nullptr);
  EXPECT_EQ(depth->GetDataType(), VTK_FLOAT);
  EXPECT_EQ(depth->GetNumberOfComponents(), 1);
  EXPECT_EQ(depth->GetNumberOfTuples(), W * H);
  EXPECT_EQ(counts->GetDataType(), VTK_INT);
  EXPECT_EQ(counts->GetNumberOfTuples(), W * H);
  const double bg[3] = { 0.1, 0.5, 0.9 };
  const ContractRays rays(cam, W, H);
  double maxDepthErr = 0, maxColorErr = 0;
  long long countSum = 0;
  int hits = 0, misses = 0;
  for (int j = 0; j < H; ++j)
  {
    for (int i = 0; i < W; ++i)
    {
      const vtkIdType p = static_cast<vtkIdType>(j) * W + i;
      const double a = rgba->GetComponent(p, 3);
      for (int c = 0; c < 3; ++c)
      {
        const double want =
          255.0 * std::min(1.0, std::max(0.0, rgba->GetComponent(p, c) + (1 - a) * bg[c]));
        maxColorErr = std::max(maxColorErr, std::fabs(colors->GetComponent(p, c) - want));
      }
      double s0, s1;
      const cq::Ray r = rays.Pixel(i, j);
      const double d = depth->GetComponent(p, 0);
      const int n = static_cast<int>(counts->GetComponent(p, 0));
      countSum += n;
      if (Slab(r, -0.5, 0.5, s0, s1))
      {
        ++hits;
        // |direction| = 1: the slab entry distance is the distance to the first hit.
        maxDepthErr = std::max(maxDepthErr, std::fabs(d - s0));
        EXPECT_GE(n, 1) << "pixel " << i << ", " << j;
      }
      else
      {
        ++misses;
        EXPECT_EQ(d, -1.0) << "pixel " << i << ", " << j;
        EXPECT_EQ(n, 0) << "pixel " << i << ", " << j;
      }
    }
  }
  std::printf("[ output arrays ] %d hit and %d missed pixels; depth max err %.3g; Colors max "
              "err %.3g levels; %lld segments\n",
    hits, misses, maxDepthErr, maxColorErr, countSum);
  EXPECT_GT(hits, 100);
  EXPECT_GT(misses, 50);
  // Depth ~ 3 as float: rounding 3 * 6e-8; 1e-5 leaves room for the hit solve.
  EXPECT_LE(maxDepthErr, 1e-5);
  EXPECT_LE(maxColorErr, 0.5 + 1e-3);
  EXPECT_EQ(countSum, rc->GetLastNumberOfSegments());
}

TEST(RayCaster, MTimeFollowsCameraPropertyAndMesh)
{
  auto g = Cubes(4, M_PI / 2);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  auto cam = ObliqueCamera();
  auto rc = MakeCaster(g, cam, prop, 24, 24);
  Image last = Render(rc);
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1);
  auto changed = [&](const char* what)
  {
    const Image now = Render(rc);
    const double d = Compare(now, last).Max;
    EXPECT_GT(d, 1e-4) << what << " did not change the output";
    last = now;
    return d;
  };
  // Nothing changed: no new render (the output object keeps its MTime).
  const vtkMTimeType before = rc->GetOutput()->GetMTime();
  rc->Update();
  EXPECT_EQ(rc->GetOutput()->GetMTime(), before) << "re-executed without a change";

  cam->Azimuth(12);
  changed("the camera");
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1);
  prop->SetScalarOpacityUnitDistance(0.15);
  changed("the unit distance");
  prop->GetScalarOpacity()->AddPoint(0.3, 0.9);
  changed("a scalar opacity node");
  prop->GetRGBTransferFunction()->AddRGBPoint(0.4, 1, 1, 1);
  changed("a colour node");
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1) << "camera or transfer functions rebuilt the mesh";

  // A field change re-renders without rebuilding the mesh tables.
  vtkDataArray* f = g->GetPointData()->GetScalars();
  for (vtkIdType i = 0; i < f->GetNumberOfTuples(); ++i)
  {
    f->SetComponent(i, 0, 0.9 * f->GetComponent(i, 0));
  }
  f->Modified();
  changed("the field");
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1) << "a field change rebuilt the mesh";

  // Moving points rebuilds.
  vtkPoints* pts = g->GetPoints();
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i)
  {
    double p[3];
    pts->GetPoint(i, p);
    p[2] += 0.07;
    pts->SetPoint(i, p);
  }
  pts->Modified();
  changed("moving the points");
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 2);
}

TEST(RayCaster, SameBitsWithOneAndTwoThreads)
{
  if (std::string(vtkSMPTools::GetBackend()) == "Sequential")
  {
    GTEST_SKIP() << "vtkSMPTools' Sequential backend runs one thread: nothing to compare";
  }
  auto g = Cubes(4, M_PI / 2);
  auto prop = TwistedProperty();
  auto cam = TwistedCamera();
  for (int method : { vtkCurvedQuadraticRayCaster::EXACT, vtkCurvedQuadraticRayCaster::PAPER })
  {
    std::vector<float> bits[2];
    int threads[2] = { 0, 0 };
    for (int t = 0; t < 2; ++t)
    {
      auto rc = MakeCaster(g, cam, prop, 64, 60);
      rc->SetMethod(method);
      vtkSMPTools::LocalScope(vtkSMPTools::Config{ t + 1 },
        [&]()
        {
          threads[t] = vtkSMPTools::GetEstimatedNumberOfThreads();
          rc->Update();
        });
      vtkFloatArray* a =
        vtkFloatArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("RGBA"));
      ASSERT_NE(a, nullptr);
      bits[t].assign(a->GetPointer(0), a->GetPointer(0) + 4 * a->GetNumberOfTuples());
    }
    ASSERT_EQ(bits[0].size(), bits[1].size());
    EXPECT_EQ(std::memcmp(bits[0].data(), bits[1].data(), bits[0].size() * sizeof(float)), 0)
      << "method " << method << ": 1 and 2 threads differ";
    EXPECT_GT(*std::max_element(bits[0].begin(), bits[0].end()), 0.1f);
    std::printf("[ threads, method %d ] backend %s, %d vs %d threads: RGBA bits %s\n", method,
      vtkSMPTools::GetBackend(), threads[0], threads[1],
      bits[0] == bits[1] ? "identical" : "DIFFER");
    EXPECT_EQ(threads[0], 1);
    EXPECT_EQ(threads[1], 2);
  }
}

namespace
{
class AbortOnProgress : public vtkCommand
{
public:
  static AbortOnProgress* New() { return new AbortOnProgress; }
  void Execute(vtkObject* caller, unsigned long, void* data) override
  {
    const double p = data ? *static_cast<double*>(data) : 0;
    ++this->Events;
    if (p > 0 && !this->Requested)
    {
      this->Requested = true;
      this->At = Clock::now();
      this->Progress = p;
      static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1);
    }
  }
  bool Requested = false;
  int Events = 0;
  double Progress = 0;
  Clock::time_point At;
};

class ProgressLog : public vtkCommand
{
public:
  static ProgressLog* New() { return new ProgressLog; }
  void Execute(vtkObject*, unsigned long, void* data) override
  {
    this->Values.push_back(data ? *static_cast<double*>(data) : -1.0);
  }
  std::vector<double> Values;
};
} // namespace

TEST(RayCaster, AbortExecuteStopsSoon)
{
  auto g = Cubes(4, M_PI / 2);
  auto prop = TwistedProperty();
  auto cam = TwistedCamera();
  // Throughput from a small render, to know how long the big one would take.
  auto small = MakeCaster(g, cam, prop, 24, 24);
  SetReferenceAccuracy(small, 1e-11);
  auto t0 = Clock::now();
  small->Update();
  const double perPixel = Seconds(t0) / (24 * 24);
  // Rows enough for a full render of >= ~20 s on this machine, whatever its
  // speed (1024 x 960, ~90 s, on the project's 2-core machine); the cap
  // (16 M pixels, 256 MiB of RGBA) would take a machine ~100x faster.
  const int W = 1024;
  const int H =
    static_cast<int>(std::min(16384.0, std::max(960.0, std::ceil(20.0 / (perPixel * W)))));
  const double estimate = perPixel * W * H;

  auto rc = MakeCaster(g, cam, prop, 8, 8);
  SetReferenceAccuracy(rc, 1e-11);
  rc->Update(); // the mesh and BVH, so the abort below lands in the render loop
  rc->SetImageSize(W, H);
  vtkNew<AbortOnProgress> obs;
  rc->AddObserver(vtkCommand::ProgressEvent, obs);
  t0 = Clock::now();
  rc->Update();
  const double total = Seconds(t0);
  ASSERT_TRUE(obs->Requested) << "no progress event with progress > 0";
  const double latency = std::chrono::duration<double>(Clock::now() - obs->At).count();
  std::printf("[ abort ] full render would take ~%.1f s; aborted at progress %.3f, Update "
              "returned %.3f s after the request (%.3f s in all, %d progress events)\n",
    estimate, obs->Progress, latency, total, obs->Events);
  EXPECT_GT(estimate, 10.0) << "the test render is too small to show an abort";
  EXPECT_LT(latency, 2.0 * CQ_TIME_GUARD_SCALE);
  EXPECT_LT(total, 0.5 * estimate);

  // The filter is usable again afterwards (the executive clears the flag on
  // the next update).
  rc->RemoveAllObservers();
  rc->SetImageSize(16, 16);
  rc->SetTerminationTransmittance(1e-6);
  rc->Update();
  const Image img = Grab(rc);
  EXPECT_EQ(img.W, 16);
  EXPECT_GT(MaxAlpha(img), 0.1);
}

// An abort is seen inside the render's work: slow pixels (SAMPLED at the
// smallest sample distance the settings allow, a faint constant opacity that
// never terminates a ray, 8^3 twisted cubes) in a 64 x 64 image, which is one
// render chunk (the first chunk holds >= 4096 pixels), so only the trace's own
// check, before every piece of every segment, can stop it before the chunk
// ends. The abort comes from another thread a quarter of the way into the
// render, timed from an unaborted render on the same machine.
TEST(RayCaster, AbortWithinASlowPixel)
{
  auto g = Cubes(8, M_PI / 2);
  const double white[3] = { 1, 1, 1 };
  cqtest::TFSpec faint = cqtest::ConstantTF(0.5, white);
  faint.Unit = 1e300;
  auto rc = MakeCaster(g, TwistedCamera(), cqtest::MakeProperty(faint), 64, 64);
  rc->SetMethodToSampled();
  double b[6];
  g->GetBounds(b);
  const double diagonal = std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
  rc->SetSampleDistance(1.01 * vtkCurvedQuadraticRayCaster::kMinimumSampleFraction * diagonal);
  rc->SetTerminationTransmittance(0);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  rc->Update(); // the tables: built once, outside the timings
  rc->Modified();
  auto t0 = Clock::now();
  rc->Update();
  const double full = Seconds(t0);
  ASSERT_GT(full, 0.05) << "the render is too fast to abort inside it";
  rc->Modified();
  Clock::time_point requested;
  std::thread aborter(
    [&]()
    {
      std::this_thread::sleep_for(std::chrono::duration<double>(0.25 * full));
      requested = Clock::now();
      rc->SetAbortExecute(1);
    });
  t0 = Clock::now();
  rc->Update();
  const auto t1 = Clock::now();
  aborter.join();
  const double latency = std::chrono::duration<double>(t1 - requested).count();
  std::printf("[ abort in a pixel ] Update returned %.4f s after the request (%.3f s in all; "
              "%.3f s unaborted)\n",
    latency, std::chrono::duration<double>(t1 - t0).count(), full);
  EXPECT_EQ(msg->Errors, 0) << msg->LastError;
  EXPECT_GT(t1, requested) << "returned before the abort";
  // Without the trace's check the chunk would run for another ~0.75 full.
  EXPECT_LT(latency, 0.25 * full);
}

// An abort during the mesh and BVH build (the first update of a large mesh:
// 69 120 curved elements here, 1.31 M take ~7 s): Update returns within a
// chunk of elements, with an empty output and no error; nothing half-built is
// kept, so the next update builds and renders normally. Progress is monotone
// across the build and the render.
TEST(RayCaster, AbortDuringTheMeshBuildStopsSoon)
{
  auto g = Cubes(24, M_PI / 2);
  auto rc = MakeCaster(g, TwistedCamera(), TwistedProperty(), 16, 16);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  vtkNew<AbortOnProgress> obs;
  rc->AddObserver(vtkCommand::ProgressEvent, obs);
  const auto t0 = Clock::now();
  rc->Update();
  const double total = Seconds(t0);
  ASSERT_TRUE(obs->Requested);
  const double latency = std::chrono::duration<double>(Clock::now() - obs->At).count();
  std::printf("[ abort in build ] requested at progress %.4f, Update returned %.3f s later "
              "(%.3f s in all)\n",
    obs->Progress, latency, total);
  EXPECT_LT(obs->Progress, vtkCurvedQuadraticSceneCache::kBuildProgressShare);
  EXPECT_EQ(msg->Errors, 0) << msg->LastError;
  EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0);
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 0);
  EXPECT_LT(latency, 1.0 * CQ_TIME_GUARD_SCALE); // hang guard; ~0.02 s here

  // Again without the abort: a full build, progress monotone up to 1.
  rc->RemoveAllObservers();
  vtkNew<ProgressLog> log;
  rc->AddObserver(vtkCommand::ProgressEvent, log);
  rc->Modified();
  rc->Update();
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1);
  EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 256);
  EXPECT_GT(MaxAlpha(Grab(rc)), 0.1);
  ASSERT_GE(log->Values.size(), 3u);
  EXPECT_TRUE(std::is_sorted(log->Values.begin(), log->Values.end()));
  EXPECT_EQ(log->Values.back(), 1.0);
  EXPECT_LT(log->Values.front(), vtkCurvedQuadraticSceneCache::kBuildProgressShare);
}

// The default view frames the points the tetrahedra use: an unused point far
// away, or holding NaN (as FE files with dropped elements can carry), changes
// nothing.
TEST(RayCaster, DefaultViewFramesTheElements)
{
  auto g = Cubes(4, M_PI / 2);
  auto prop = TwistedProperty();
  auto plain = MakeCaster(g, nullptr, prop, 24, 20);
  const Image ref = Render(plain);
  ASSERT_GT(MaxAlpha(ref), 0.1);
  for (double far : { 1e3, std::nan("") })
  {
    vtkNew<vtkUnstructuredGrid> extra;
    extra->DeepCopy(g);
    extra->GetPoints()->InsertNextPoint(far, 0, 0);
    vtkDataArray* f = extra->GetPointData()->GetScalars();
    f->InsertNextTuple1(0.0);
    auto rc = MakeCaster(extra, nullptr, prop, 24, 20);
    vtkNew<cqtest::MessageObserver> msg;
    msg->Watch(rc);
    const Image img = Render(rc);
    EXPECT_EQ(msg->Errors, 0) << far << ": " << msg->LastError;
    EXPECT_EQ(img.RGBA, ref.RGBA) << "an unused point at x = " << far << " moved the view";
  }
}

TEST(RayCaster, ZeroOpacitySegmentsAreSkipped)
{
  auto g = Cubes(4, M_PI / 2);
  auto cam = ObliqueCamera();
  const double c[3] = { 1, 1, 1 };
  // Zero everywhere, and zero over the field's range [0, 0.5625] only.
  TFSpec zero = ConstantTF(0.0, c);
  TFSpec outside;
  outside.Opacity = { { 0.0, 0.0 }, { 0.9, 0.0 }, { 1.0, 1.0 } };
  outside.Color = zero.Color;
  outside.Unit = 0.25;
  for (const TFSpec* spec : { &zero, &outside })
  {
    auto prop = MakeProperty(*spec);
    auto rc = MakeCaster(g, cam, prop, 40, 36);
    const Image img = Render(rc);
    std::printf("[ leave out ] %lld segments, %lld skipped, %lld field evaluations, %lld hits\n",
      static_cast<long long>(rc->GetLastNumberOfSegments()),
      static_cast<long long>(rc->GetLastNumberOfSkippedSegments()),
      static_cast<long long>(rc->GetLastNumberOfFieldEvaluations()),
      static_cast<long long>(rc->GetLastNumberOfHits()));
    EXPECT_EQ(MaxAlpha(img), 0.0);
    double maxRGB = 0;
    for (size_t k = 0; k < img.RGBA.size(); ++k)
    {
      maxRGB = std::max(maxRGB, std::fabs(img.RGBA[k]));
    }
    EXPECT_EQ(maxRGB, 0.0);
    EXPECT_EQ(rc->GetLastNumberOfSkippedSegments(), rc->GetLastNumberOfSegments());
    EXPECT_EQ(rc->GetLastNumberOfFieldEvaluations(), 0);
    // Every element is invisible, so none is even intersected.
    EXPECT_EQ(rc->GetLastNumberOfHits(), 0);
    if (spec == &outside)
    {
      // Segment counts keep every element: the rays do cross them, and the
      // segments are skipped without a field evaluation.
      rc->SetComputeSegmentCounts(1);
      const Image counted = Render(rc);
      EXPECT_EQ(MaxAlpha(counted), 0.0);
      EXPECT_GT(rc->GetLastNumberOfSegments(), 1000) << "rays must still cross the elements";
      EXPECT_EQ(rc->GetLastNumberOfSkippedSegments(), rc->GetLastNumberOfSegments());
      EXPECT_EQ(rc->GetLastNumberOfFieldEvaluations(), 0);
    }
  }
}

// Culling the elements whose field range maps to zero opacity (the default
// when neither depth nor segment counts are asked for) must not change a bit
// of the image: renders with it are compared with renders that keep every
// element (ComputeSegmentCounts), for each method, from outside, from inside
// an invisible element and along shared faces, on a mesh where most elements
// are invisible under the paper's narrow peaks.
TEST(RayCaster, CullingInvisibleElementsChangesNoBit)
{
  auto g = Cubes(8, M_PI / 2);
  auto prop = TwistedProperty();
  auto paper = TwistedCamera();
  auto inside = MakeCamera({ 0.031, -0.017, 0.011 }, { 1, 0.35, 0.2 }, { 0, 0, 1 }, 70);
  auto lattice = LatticeCamera();
  struct Case
  {
    const char* Name;
    vtkCamera* Camera;
  } cases[] = { { "paper camera", paper }, { "camera inside", inside },
    { "along faces", lattice } };
  for (const Case& c : cases)
  {
    for (int method : { vtkCurvedQuadraticRayCaster::EXACT, vtkCurvedQuadraticRayCaster::PAPER,
           vtkCurvedQuadraticRayCaster::SAMPLED })
    {
      auto culled = MakeCaster(g, c.Camera, prop, 48, 44);
      culled->SetMethod(method);
      const Image a = Render(culled);
      auto full = MakeCaster(g, c.Camera, prop, 48, 44);
      full->SetMethod(method);
      full->SetComputeSegmentCounts(1);
      const Image b = Render(full);
      ASSERT_EQ(a.RGBA.size(), b.RGBA.size());
      size_t differ = 0;
      for (size_t k = 0; k < a.RGBA.size(); ++k)
      {
        differ += a.RGBA[k] != b.RGBA[k];
      }
      std::printf("[ culling, %s, method %d ] hits %lld vs %lld, segments %lld vs %lld, "
                  "max alpha %.3f, %zu values differ\n",
        c.Name, method, static_cast<long long>(culled->GetLastNumberOfHits()),
        static_cast<long long>(full->GetLastNumberOfHits()),
        static_cast<long long>(culled->GetLastNumberOfSegments()),
        static_cast<long long>(full->GetLastNumberOfSegments()), MaxAlpha(a), differ);
      EXPECT_EQ(differ, 0u) << c.Name << ", method " << method;
      EXPECT_GT(MaxAlpha(a), 0.05) << "nothing visible: the comparison would be empty";
      if (method == vtkCurvedQuadraticRayCaster::PAPER)
      {
        // The paper's method traces every element (its tessellated faces can disagree
        // with the true elements; see the class documentation).
        EXPECT_EQ(culled->GetLastNumberOfHits(), full->GetLastNumberOfHits());
        continue;
      }
      // (measured: 35-60 % fewer face hits on this mesh)
      EXPECT_LT(culled->GetLastNumberOfHits(), 0.8 * full->GetLastNumberOfHits())
        << "culling left out less than a fifth of the face hits";
    }
  }
}

//==============================================================================
// 7. Bad input: an error naming the problem, Update returns, empty output, and
// the same filter renders again on the next good update.
//==============================================================================
TEST(RayCaster, BadInputIsReportedAndRecovered)
{
  auto good = Cubes(2, M_PI / 2);
  const TFSpec spec = SmoothTF();
  auto prop = MakeProperty(spec);
  auto cam = ObliqueCamera();
  auto rc = MakeCaster(good, cam, prop, 16, 16);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  vtkNew<cqtest::MessageObserver> execMsg; // the executive's "returned failure" line
  execMsg->Watch(rc->GetExecutive());

  auto expectGood = [&](const std::string& after)
  {
    rc->SetInputData(good);
    rc->SetInputArrayToProcess(
      0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
    rc->SetCamera(cam);
    rc->SetImageSize(16, 16);
    rc->SetMaximumNumberOfPixels(vtkIdType(1) << 26);
    msg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << "after " << after << ": " << msg->LastError;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 256) << "after " << after;
    EXPECT_GT(MaxAlpha(Grab(rc)), 0.1) << "after " << after;
  };
  auto expectError = [&](const std::string& what, const std::vector<std::string>& words)
  {
    msg->Clear();
    execMsg->Clear();
    const auto t0 = Clock::now();
    rc->Update();
    EXPECT_LT(Seconds(t0), 5.0 * CQ_TIME_GUARD_SCALE) << what;
    EXPECT_GE(msg->Errors, 1) << what << ": no error reported";
    // RequestData returned 0 (VTK's convention for a failed request).
    EXPECT_TRUE(Contains(execMsg->LastError, "returned failure"))
      << what << ": " << execMsg->LastError;
    for (const std::string& w : words)
    {
      EXPECT_TRUE(Contains(msg->LastError, w))
        << what << ": the error does not say '" << w << "': " << msg->LastError;
    }
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0) << what << ": output not empty";
    std::printf("[ bad input: %s ] %s\n", what.c_str(), msg->LastError.c_str());
    expectGood(what);
  };

  expectGood("the first update");

  vtkNew<vtkUnstructuredGrid> empty;
  rc->SetInputData(empty);
  expectError("empty grid", { "empty" });

  {
    vtkNew<vtkUnstructuredGrid> flat;
    vtkNew<vtkPoints> pts;
    pts->InsertNextPoint(0, 0, 0);
    pts->InsertNextPoint(1, 0, 0);
    pts->InsertNextPoint(0, 1, 0);
    flat->SetPoints(pts);
    const vtkIdType tri[3] = { 0, 1, 2 };
    flat->InsertNextCell(VTK_TRIANGLE, 3, tri);
    const vtkIdType line[2] = { 0, 1 };
    flat->InsertNextCell(VTK_LINE, 2, line);
    vtkNew<vtkDoubleArray> s;
    s->SetName("s");
    s->SetNumberOfTuples(3);
    s->Fill(0.1);
    flat->GetPointData()->SetScalars(s);
    rc->SetInputData(flat);
    expectError("only lower-dimensional cells", { "no tetrahedra" });
  }
  {
    vtkNew<vtkUnstructuredGrid> mixed;
    mixed->DeepCopy(good);
    const vtkIdType hex[8] = { 0, 1, 2, 3, 4, 5, 6, 7 };
    mixed->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
    rc->SetInputData(mixed);
    expectError("a hexahedron among tetrahedra", { "VTK_HEXAHEDRON" });
  }
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "no-such-array");
  expectError("a missing array", { "no-such-array", "not found" });
  {
    vtkNew<vtkUnstructuredGrid> withText;
    withText->DeepCopy(good);
    vtkNew<vtkStringArray> names;
    names->SetName("labels");
    names->SetNumberOfValues(withText->GetNumberOfPoints());
    for (vtkIdType i = 0; i < withText->GetNumberOfPoints(); ++i)
    {
      names->SetValue(i, "p" + std::to_string(i));
    }
    withText->GetPointData()->AddArray(names);
    rc->SetInputData(withText);
    rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "labels");
    expectError("a string array as scalars", { "labels", "numeric" });
  }
  {
    auto bad = MakeCamera({ 1, 2, 3 }, { 1, 2, 3 }, { 0, 0, 1 });
    double p[3], f[3];
    bad->GetPosition(p);
    bad->GetFocalPoint(f);
    std::printf("[ bad input ] vtkCamera with position = focal point keeps position (%g, %g, "
                "%g), focal point (%.17g, %.17g, %.17g)\n",
      p[0], p[1], p[2], f[0], f[1], f[2]);
    rc->SetCamera(bad);
    expectError("camera position at the focal point", { "focal point" });
  }
  {
    auto bad = MakeCamera({ 0, 0, 3 }, { 0, 0, 0 }, { 0, 0, 1 });
    rc->SetCamera(bad);
    expectError("view-up parallel to the view direction", { "view-up" });
  }
  rc->SetImageSize(0, 16);
  expectError("image width 0", { "ImageSize", "0" });
  rc->SetImageSize(16, -3);
  expectError("negative image height", { "ImageSize", "-3" });
  rc->SetMaximumNumberOfPixels(1000);
  rc->SetImageSize(40, 30);
  expectError("more pixels than MaximumNumberOfPixels", { "MaximumNumberOfPixels" });
}
