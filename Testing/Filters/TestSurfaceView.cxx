// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster's SURFACE representation: the exact curved
// boundary, first hit per pixel, lit by the headlight, against references that
// share no code with the filter: the independent marcher cqref::MarchReference
// (entry distances, point location and the field there), the box's slab
// entry, and a ray/quadratic-triangle Newton solve on the grid's own nodes
// (the boundary faces found from the grid's connectivity, their normals from
// the nodal triangle's analytic derivatives). Also the edges at a width in
// pixels against their closed form on a flat face, the settings' errors, a
// mesh without point data, threads, and the leave-out of interior faces.
//
// The output arrays are float: a value v of the kernel's double arrives
// rounded by up to 2^-24 |v| (half an ulp), which every tolerance on "RGBA"
// and "Depth" adds to the kernel's own. Where the brief of a check is
// tighter than that (1e-9), the kernel's double result for the same ray
// (cq::TraceSurface on the intake's tables) is checked too.
#include "cqMarchReference.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqSurfaceHit.h"
#include "cqSurfaceView.h"
#include "cqTraceScene.h"
#include "cqTypes.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace
{
using cq::Vec3;
using cqtest::Clock;
using cqtest::ContractRays;
using cqtest::Grab;
using cqtest::Image;
using cqtest::MakeCamera;
using cqtest::Seconds;

/// Half an ulp of a float, relative: the rounding of the float output arrays.
constexpr double kFloatRound = 0x1p-24;

//------------------------------------------------------------------------------
// Meshes
//------------------------------------------------------------------------------

/// The straight cube [-1/2, 1/2]^3 of res^3 cubes of 5 quadratic tetrahedra,
/// point array "f" = 3/4 |x|^2 at the nodes (the paper source, untwisted).
vtkSmartPointer<vtkUnstructuredGrid> Box(int res)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(res);
  src->SetTwistAngle(0);
  src->Update();
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  return g;
}

/// The box's points mapped onto the ball of radius 1/2 by the smooth cube to
/// sphere map (in units of the half edge: x' = x sqrt(1 - y^2/2 - z^2/2 +
/// y^2 z^2 / 3), and cyclically), which takes the cube's surface onto the
/// sphere: the boundary is a curved quadratic surface through points of the
/// sphere. Arrays unchanged. Resolution 3 folds the corner cubes' elements
/// (the three faces at a cube corner become nearly coplanar); 2 and 4 are
/// valid.
vtkSmartPointer<vtkUnstructuredGrid> Ball(int res)
{
  return cqtest::MapPoints(Box(res),
    [](const double* p, double* q)
    {
      const double x = 2 * p[0], y = 2 * p[1], z = 2 * p[2];
      const double x2 = x * x, y2 = y * y, z2 = z * z;
      q[0] = 0.5 * x * std::sqrt(1 - y2 / 2 - z2 / 2 + y2 * z2 / 3);
      q[1] = 0.5 * y * std::sqrt(1 - z2 / 2 - x2 / 2 + z2 * x2 / 3);
      q[2] = 0.5 * z * std::sqrt(1 - x2 / 2 - y2 / 2 + x2 * y2 / 3);
    });
}

vtkSmartPointer<vtkUnstructuredGrid> WithoutPointData(vtkUnstructuredGrid* g)
{
  auto out = vtkSmartPointer<vtkUnstructuredGrid>::New();
  out->DeepCopy(g);
  out->GetPointData()->Initialize();
  return out;
}

double Diagonal(vtkUnstructuredGrid* g)
{
  double b[6];
  g->GetBounds(b);
  return std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
}

//------------------------------------------------------------------------------
// An independent first hit: the grid's boundary faces (faces of one cell,
// matched by their corner ids) as nodal quadratic triangles, and Newton on
// P(u, v) = o + t d from several starts on every face whose node box the ray
// crosses. No code of the filter or its kernel.
//------------------------------------------------------------------------------
struct NodalTriangle
{
  Vec3 N[6]; ///< corners a, b, c, then the nodes on (a,b), (b,c), (c,a)
  Vec3 Lo, Hi;
};

/// P(u, v) = sum_k m_k (2 m_k - 1) N_k + 4 (m0 m1 N3 + m1 m2 N4 + m2 m0 N5),
/// m = (1 - u - v, u, v), and its analytic derivatives.
Vec3 TriPoint(const NodalTriangle& f, double u, double v)
{
  const double m0 = 1 - u - v, m1 = u, m2 = v;
  return (m0 * (2 * m0 - 1)) * f.N[0] + (m1 * (2 * m1 - 1)) * f.N[1] +
    (m2 * (2 * m2 - 1)) * f.N[2] + (4 * m0 * m1) * f.N[3] + (4 * m1 * m2) * f.N[4] +
    (4 * m2 * m0) * f.N[5];
}

void TriDerivs(const NodalTriangle& f, double u, double v, Vec3& du, Vec3& dv)
{
  const double m0 = 1 - u - v, m1 = u, m2 = v;
  du = (-(4 * m0 - 1)) * f.N[0] + (4 * m1 - 1) * f.N[1] + (4 * (m0 - m1)) * f.N[3] +
    (4 * m2) * f.N[4] + (-4 * m2) * f.N[5];
  dv = (-(4 * m0 - 1)) * f.N[0] + (4 * m2 - 1) * f.N[2] + (-4 * m1) * f.N[3] + (4 * m1) * f.N[4] +
    (4 * (m0 - m2)) * f.N[5];
}

struct SurfacePoint
{
  double T = -1; ///< distance along the unit ray; -1: none
  Vec3 Normal;   ///< unit normal of the face there (either orientation)
};

class BoundaryOracle
{
public:
  explicit BoundaryOracle(vtkUnstructuredGrid* g)
  {
    // VTK_QUADRATIC_TETRA: the node on edge (i, j).
    static const int kEdgeNode[4][4] = { { -1, 4, 6, 7 }, { 4, -1, 5, 8 }, { 6, 5, -1, 9 },
      { 7, 8, 9, -1 } };
    static const int kFaces[4][3] = { { 0, 1, 2 }, { 0, 1, 3 }, { 1, 2, 3 }, { 0, 2, 3 } };
    std::map<std::array<vtkIdType, 3>, std::vector<std::array<vtkIdType, 6>>> faces;
    vtkNew<vtkIdList> ids;
    for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
    {
      g->GetCellPoints(c, ids);
      if (ids->GetNumberOfIds() != 10)
      {
        continue;
      }
      for (const auto& f : kFaces)
      {
        std::array<vtkIdType, 6> n;
        for (int k = 0; k < 3; ++k)
        {
          n[k] = ids->GetId(f[k]);
          n[3 + k] = ids->GetId(kEdgeNode[f[k]][f[(k + 1) % 3]]);
        }
        std::array<vtkIdType, 3> key = { n[0], n[1], n[2] };
        std::sort(key.begin(), key.end());
        faces[key].push_back(n);
      }
    }
    for (const auto& kv : faces)
    {
      if (kv.second.size() != 1)
      {
        continue; // interior
      }
      NodalTriangle t;
      t.Lo = Vec3(1e300, 1e300, 1e300);
      t.Hi = -1.0 * t.Lo;
      for (int k = 0; k < 6; ++k)
      {
        double p[3];
        g->GetPoint(kv.second[0][k], p);
        t.N[k] = Vec3(p[0], p[1], p[2]);
      }
      // P - (the flat triangle of the corners) = sum 4 m_i m_j (N_ij - (N_i
      // + N_j) / 2) and sum 4 m_i m_j <= 4/3: the triangle stays within its
      // corners' box widened by 4/3 of the largest mid-node offset.
      double bulge = 0;
      for (int k = 0; k < 3; ++k)
      {
        bulge = std::max(bulge, cq::Norm(t.N[3 + k] - 0.5 * (t.N[k] + t.N[(k + 1) % 3])));
      }
      bulge *= 4.0 / 3.0;
      for (const Vec3& p : t.N)
      {
        for (int a = 0; a < 3; ++a)
        {
          t.Lo[a] = std::min(t.Lo[a], p[a] - bulge - 1e-9);
          t.Hi[a] = std::max(t.Hi[a], p[a] + bulge + 1e-9);
        }
      }
      this->Faces.push_back(t);
    }
  }

  const std::vector<NodalTriangle>& GetFaces() const { return this->Faces; }
  /// The nearest boundary point of the ray (unit direction), t > 0.
  SurfacePoint FirstHit(const cq::Ray& r) const
  {
    SurfacePoint best;
    for (const NodalTriangle& f : this->Faces)
    {
      double t0, t1;
      if (!cqtest::BoxChord(r, f.Lo, f.Hi, t0, t1))
      {
        continue;
      }
      const double starts[5][2] = { { 1.0 / 3, 1.0 / 3 }, { 0.1, 0.1 }, { 0.8, 0.1 }, { 0.1, 0.8 },
        { 0.45, 0.45 } };
      for (const auto& s : starts)
      {
        double u = s[0], v = s[1];
        double t = cq::Dot(TriPoint(f, u, v) - r.Origin, r.Direction);
        if (!this->Newton(f, r, u, v, t))
        {
          continue;
        }
        const double w = 1 - u - v;
        if (u < -1e-10 || v < -1e-10 || w < -1e-10 || !(t > 0))
        {
          continue;
        }
        if (best.T < 0 || t < best.T)
        {
          Vec3 du, dv;
          TriDerivs(f, u, v, du, dv);
          best.T = t;
          best.Normal = cq::Normalized(cq::Cross(du, dv));
        }
      }
    }
    return best;
  }

private:
  /// Newton on F(u, v, t) = P(u, v) - o - t d, to round-off: once the step
  /// is below 1e-12, two more (quadratic convergence: then at round-off).
  static bool Newton(const NodalTriangle& f, const cq::Ray& r, double& u, double& v, double& t)
  {
    int polish = -1;
    for (int it = 0; it < 60 && polish != 0; ++it, polish = polish > 0 ? polish - 1 : polish)
    {
      const Vec3 F = TriPoint(f, u, v) - r.Origin - t * r.Direction;
      Vec3 du, dv;
      TriDerivs(f, u, v, du, dv);
      const Vec3 md = -1.0 * r.Direction;
      const double det = cq::Det3(du, dv, md);
      if (!(std::fabs(det) > 0))
      {
        return false;
      }
      const Vec3 mF = -1.0 * F;
      const double eu = cq::Det3(mF, dv, md) / det, ev = cq::Det3(du, mF, md) / det,
                   et = cq::Det3(du, dv, mF) / det;
      u += eu;
      v += ev;
      t += et;
      if (!(std::fabs(u) < 10 && std::fabs(v) < 10))
      {
        return false;
      }
      if (polish < 0 && std::fabs(eu) + std::fabs(ev) < 1e-12 &&
        std::fabs(et) < 1e-12 * (1 + std::fabs(t)))
      {
        polish = 3;
      }
    }
    const Vec3 res = TriPoint(f, u, v) - r.Origin - t * r.Direction;
    return polish == 0 && cq::Norm(res) < 1e-12 * (1 + std::fabs(t));
  }

  std::vector<NodalTriangle> Faces;
};

//------------------------------------------------------------------------------
// Rendering
//------------------------------------------------------------------------------
struct Material
{
  double Ambient = 0.15, Diffuse = 0.8, Specular = 0, Power = 10;
};

vtkSmartPointer<vtkVolumeProperty> LitProperty(const Material& m)
{
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  p->SetAmbient(m.Ambient);
  p->SetDiffuse(m.Diffuse);
  p->SetSpecular(m.Specular);
  p->SetSpecularPower(m.Power);
  vtkNew<vtkPiecewiseFunction> o;
  o->AddPoint(0, 1);
  o->AddPoint(1, 1);
  p->SetScalarOpacity(o);
  return p;
}

vtkSmartPointer<vtkCurvedQuadraticRayCaster> SurfaceCaster(
  vtkUnstructuredGrid* g, vtkCamera* cam, vtkVolumeProperty* prop, int w, int h)
{
  auto rc = cqtest::MakeCaster(g, cam, prop, w, h);
  rc->SetRepresentationToSurface();
  rc->ComputeDepthOn();
  return rc;
}

std::vector<double> FloatArray(vtkCurvedQuadraticRayCaster* rc, const char* name)
{
  std::vector<double> v;
  vtkDataArray* a = rc->GetOutput()->GetPointData()->GetArray(name);
  if (!a)
  {
    ADD_FAILURE() << "no " << name << " array in the output";
    return v;
  }
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    v.push_back(a->GetComponent(t, 0));
  }
  return v;
}

/// The headlight's shading of a surface of colour base with unit normal n
/// seen along the unit ray direction d: n turned to the viewer, then
/// Blinn-Phong with l = -forward (the camera's view direction).
void ExpectedShade(const Material& m, const double base[3], Vec3 n, const Vec3& d,
  const Vec3& forward, double rgb[3])
{
  const Vec3 v = -1.0 * d, l = -1.0 * forward;
  if (cq::Dot(n, v) < 0)
  {
    n = -1.0 * n;
  }
  const double diffuse = std::max(0.0, cq::Dot(n, l));
  const double spec = m.Specular > 0
    ? m.Specular * std::pow(std::max(0.0, cq::Dot(n, cq::Normalized(l + v))), m.Power)
    : 0;
  for (int c = 0; c < 3; ++c)
  {
    rgb[c] = base[c] * (m.Ambient + m.Diffuse * diffuse) + spec;
  }
}

/// The kernel's own double-precision surface pixel for the contract's ray
/// (cq::TraceSurface on the intake's tables), for checks finer than float.
struct KernelSurface
{
  vtkCurvedQuadraticIntake Intake;
  cq::TraceScene Scene;
  cq::BoundaryMasks Masks;
  cq::SurfaceInputs In;

  KernelSurface(
    vtkUnstructuredGrid* g, const Material& m, const double color[3], const Vec3& forward)
  {
    std::string err;
    std::vector<std::string> warn;
    if (!this->Intake.UpdateMesh(g, cq::MeshOptions(), err, warn))
    {
      ADD_FAILURE() << "intake: " << err;
      return;
    }
    cq::BuildTraceScene(this->Intake.GetMesh(), this->Scene);
    this->Masks = cq::MakeBoundaryMasks(this->Scene);
    this->In.Scene = &this->Scene;
    this->In.Boundary = &this->Masks;
    std::copy(color, color + 3, this->In.Color);
    this->In.Light.Ambient = m.Ambient;
    this->In.Light.Diffuse = m.Diffuse;
    this->In.Light.Specular = m.Specular;
    this->In.Light.SpecularPower = m.Power;
    this->In.Light.ToLight = -1.0 * forward;
  }
  cq::RayResult Pixel(const ContractRays& rays, int i, int j) const
  {
    auto local = [&](int a, int b)
    {
      cq::Ray r = rays.Pixel(a, b);
      r.Origin = r.Origin - this->Intake.GetMesh().Origin;
      return r;
    };
    return cq::TraceSurface(this->In, local(i, j), local(i + 1, j), local(i, j + 1));
  }
};

/// The reference's entry distance of pixel (i, j) (its own contract ray):
/// the first element interval's T0, -1 when the ray misses the mesh.
double ReferenceEntry(const cqref::MarchReference& ref, vtkCamera* cam, int w, int h, int i, int j)
{
  double o[3], d[3];
  cqref::MarchReference::PixelRay(cam, w, h, i, j, o, d);
  const std::vector<cqref::Interval> iv = ref.Intervals(o, d, 512);
  return iv.empty() ? -1.0 : iv.front().T0;
}

bool BuildReference(cqref::MarchReference& ref, vtkUnstructuredGrid* g, vtkDataArray* field)
{
  vtkNew<vtkVolumeProperty> prop; // only its unit distance is read for intervals and fields
  std::string err;
  if (!ref.Build(g, field, false, prop, cqref::Options(), err))
  {
    ADD_FAILURE() << "reference: " << err;
    return false;
  }
  return true;
}

struct LambertResult
{
  int Covered = 0, Pixels = 0;
  double MaxFloatErr = 0, MaxKernelErr = 0, MaxDepthErr = 0, MaxRefDepthErr = 0, MaxOracleVsRef = 0;
};

/// One uniform-colour render against the oracle at every pixel and the
/// reference's entry distance at `samples` seeded pixels.
LambertResult CheckLambert(vtkUnstructuredGrid* g, vtkCamera* cam, int W, int H, int samples,
  uint64_t seed, const char* name, bool box = false)
{
  SCOPED_TRACE(name);
  LambertResult res;
  const Material m;
  const double color[3] = { 0.9, 0.6, 0.3 };
  auto rc = SurfaceCaster(g, cam, LitProperty(m), W, H);
  rc->SetSurfaceColor(color[0], color[1], color[2]);
  const auto t0 = Clock::now();
  rc->Update();
  const double seconds = Seconds(t0);
  const Image img = Grab(rc);
  const std::vector<double> depth = FloatArray(rc, "Depth");
  if (img.RGBA.empty() || depth.size() != static_cast<size_t>(W * H))
  {
    ADD_FAILURE() << "no image";
    return res;
  }
  const ContractRays rays(cam, W, H);
  const BoundaryOracle oracle(g);
  const KernelSurface kernel(g, m, color, rays.F);
  const double diag = Diagonal(g);
  for (int j = 0; j < H; ++j)
  {
    for (int i = 0; i < W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      const SurfacePoint sp = oracle.FirstHit(r);
      const size_t p = static_cast<size_t>(j) * W + i;
      ++res.Pixels;
      const bool covered = img.At(i, j, 3) != 0;
      EXPECT_EQ(covered, sp.T >= 0)
        << "pixel (" << i << ", " << j << ") covered " << covered << ", oracle t " << sp.T;
      if (!covered || sp.T < 0)
      {
        EXPECT_EQ(depth[p], -1.0);
        for (int c = 0; c < 4; ++c)
        {
          EXPECT_EQ(img.At(i, j, c), 0.0);
        }
        continue;
      }
      ++res.Covered;
      EXPECT_EQ(img.At(i, j, 3), 1.0) << "the surface is opaque";
      if (box)
      {
        // The box [-1/2, 1/2]^3: the slab entry and the axis normal there.
        double s0 = -1, s1 = -1;
        EXPECT_TRUE(cqtest::Slab(r, -0.5, 0.5, s0, s1)) << "(" << i << ", " << j << ")";
        EXPECT_NEAR(sp.T, s0, 1e-14 * diag);
        const Vec3 x = r.Origin + s0 * r.Direction;
        const double big = std::max(std::fabs(x.x), std::max(std::fabs(x.y), std::fabs(x.z)));
        EXPECT_NEAR(big, 0.5, 1e-14);
        for (int a = 0; a < 3; ++a)
        {
          // Off the box's edges (none of these rays meets one) the normal is
          // the axis of the coordinate at +-1/2.
          EXPECT_NEAR(std::fabs(sp.Normal[a]), std::fabs(x[a]) == big ? 1.0 : 0.0, 1e-14);
        }
      }
      double expect[3];
      ExpectedShade(m, color, sp.Normal, r.Direction, rays.F, expect);
      const cq::RayResult kr = kernel.Pixel(rays, i, j);
      for (int c = 0; c < 3; ++c)
      {
        const double e = std::fabs(img.At(i, j, c) - expect[c]);
        res.MaxFloatErr = std::max(res.MaxFloatErr, e);
        EXPECT_LE(e, 1e-9 + kFloatRound * expect[c])
          << "pixel (" << i << ", " << j << ") channel " << c << ": " << img.At(i, j, c) << " vs "
          << expect[c];
        const double ek = std::fabs(kr.RGBA[c] - expect[c]);
        res.MaxKernelErr = std::max(res.MaxKernelErr, ek);
        EXPECT_LE(ek, 1e-9) << "kernel, pixel (" << i << ", " << j << ") channel " << c;
      }
      const double ed = std::fabs(depth[p] - sp.T);
      res.MaxDepthErr = std::max(res.MaxDepthErr, std::fabs(kr.FirstHit - sp.T));
      EXPECT_LE(ed, 1e-9 * diag + kFloatRound * sp.T) << "Depth at (" << i << ", " << j << ")";
      EXPECT_LE(std::fabs(kr.FirstHit - sp.T), 1e-9 * diag)
        << "kernel depth (" << i << ", " << j << ")";
    }
  }
  // The reference's entry distances on a sample of pixels, covered or not.
  cqref::MarchReference ref;
  if (!BuildReference(ref, g, nullptr))
  {
    return res;
  }
  const auto t1 = Clock::now();
  // Seeded pixels. Not the silhouette: there, on the ball, the reference's
  // point location reports points well inside boundary elements as outside
  // (VTK's own cell inversion finds them inside) and its entry comes late;
  // the oracle above is the judge of every pixel, the silhouette included.
  const std::vector<std::array<int, 2>> pixels = cqtest::SpreadPixels(W, H, samples, seed);
  for (const auto& px : pixels)
  {
    const int i = px[0], j = px[1];
    const size_t p = static_cast<size_t>(j) * W + i;
    const double t = ReferenceEntry(ref, cam, W, H, i, j);
    EXPECT_EQ(t >= 0, img.At(i, j, 3) == 1.0) << "reference coverage at (" << i << ", " << j << ")";
    if (t < 0 || img.At(i, j, 3) != 1.0)
    {
      continue;
    }
    // The reference's bisection ends within 1e-14 of the diagonal.
    const double e = std::fabs(depth[p] - t);
    res.MaxRefDepthErr = std::max(res.MaxRefDepthErr, e);
    EXPECT_LE(e, 1e-9 * diag + kFloatRound * t)
      << "Depth vs reference at (" << i << ", " << j << ")";
    EXPECT_LE(std::fabs(kernel.Pixel(rays, i, j).FirstHit - t), 1e-9 * diag)
      << "kernel depth vs reference at (" << i << ", " << j << ")";
    const SurfacePoint sp = oracle.FirstHit(rays.Pixel(i, j));
    res.MaxOracleVsRef = std::max(res.MaxOracleVsRef, std::fabs(sp.T - t));
    EXPECT_LE(std::fabs(sp.T - t), 1e-9 * diag)
      << "oracle vs reference at (" << i << ", " << j << ")";
  }
  std::printf("[ lambert ] %s: %d of %d pixels covered (render %.3f s, reference %.2f s for %d "
              "pixels); "
              "max |RGB - closed form| %.2e (float), %.2e (kernel double); max |Depth - exact| "
              "%.2e (kernel), vs reference %.2e (float); oracle vs reference %.2e\n",
    name, res.Covered, res.Pixels, seconds, Seconds(t1), static_cast<int>(pixels.size()),
    res.MaxFloatErr, res.MaxKernelErr, res.MaxDepthErr, res.MaxRefDepthErr, res.MaxOracleVsRef);
  return res;
}

vtkSmartPointer<vtkCamera> ObliquePerspective()
{
  return MakeCamera({ 1.7, -1.1, 1.3 }, { 0.02, 0.01, -0.03 }, { 0, 0, 1 }, 35);
}

vtkSmartPointer<vtkCamera> ObliqueParallel()
{
  return MakeCamera({ -1.2, 2.0, 1.5 }, { 0.01, -0.02, 0.0 }, { 0.1, 0, 1 }, 30, true, 0.62);
}

TEST(SurfaceView, LambertOnTheBoxsFlatFaces)
{
  auto g = WithoutPointData(Box(3));
  const LambertResult a =
    CheckLambert(g, ObliquePerspective(), 64, 60, 60, 1, "box, perspective", true);
  const LambertResult b = CheckLambert(g, ObliqueParallel(), 60, 64, 60, 2, "box, parallel", true);
  EXPECT_GT(a.Covered, 600);
  EXPECT_GT(b.Covered, 600);
}

TEST(SurfaceView, LambertOnTheCurvedBall)
{
  // Resolution 4: faces a sixteenth of the sphere's cube; 2: four times as
  // large, strongly curved.
  auto g4 = WithoutPointData(Ball(4));
  const LambertResult a =
    CheckLambert(g4, ObliquePerspective(), 64, 60, 60, 3, "ball 4, perspective");
  const LambertResult b = CheckLambert(g4, ObliqueParallel(), 60, 64, 60, 4, "ball 4, parallel");
  auto g2 = WithoutPointData(Ball(2));
  const LambertResult c =
    CheckLambert(g2, ObliquePerspective(), 64, 60, 60, 5, "ball 2, perspective");
  // From inside the ball every ray meets the surface from within: the
  // outward normal faces away and is turned to the viewer (two-sided
  // shading). The reference's first interval starts at the eye there, so
  // only the oracle judges.
  auto inside = MakeCamera({ 0.1, -0.05, 0.08 }, { 0.3, 0.2, -0.1 }, { 0, 0, 1 }, 100);
  const LambertResult d = CheckLambert(g2, inside, 48, 40, 0, 6, "ball 2, from inside");
  EXPECT_GT(a.Covered, 600);
  EXPECT_GT(b.Covered, 600);
  EXPECT_GT(c.Covered, 600);
  EXPECT_EQ(d.Covered, d.Pixels);
}

//------------------------------------------------------------------------------
// Coloured by the field
//------------------------------------------------------------------------------
TEST(SurfaceView, ColouredByThePointField)
{
  // The ball with the paper source's f = 3/4 |x|^2 at the (unmapped) nodes:
  // at the surface's nodes f runs over [0.1875, 0.5625] (face centres to
  // corners); a
  // three-node RGB map over it and a highlight (Specular 0.2) on top of
  // Lambert.
  auto g = Ball(2);
  vtkDataArray* f = g->GetPointData()->GetArray("f");
  ASSERT_NE(f, nullptr);
  Material m;
  m.Specular = 0.2;
  m.Power = 12;
  auto prop = LitProperty(m);
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToRGB();
  ctf->AddRGBPoint(0.2, 0.1, 0.3, 0.9);
  ctf->AddRGBPoint(0.35, 0.9, 0.8, 0.2);
  ctf->AddRGBPoint(0.55, 0.8, 0.1, 0.1);
  prop->SetColor(ctf);
  auto cam = ObliquePerspective();
  const int W = 64, H = 60;
  auto rc = SurfaceCaster(g, cam, prop, W, H);
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "f");
  rc->SetSurfaceColor(0.3, 0.3, 0.3); // not used: there is a field
  rc->Update();
  const Image img = Grab(rc);
  ASSERT_FALSE(img.RGBA.empty());
  cqref::MarchReference ref;
  ASSERT_TRUE(BuildReference(ref, g, f));
  const ContractRays rays(cam, W, H);
  const BoundaryOracle oracle(g);
  const double diag = Diagonal(g);
  double maxErr = 0, fLo = 1e300, fHi = -1e300;
  int covered = 0, located = 0;
  for (int j = 0; j < H; ++j)
  {
    for (int i = 0; i < W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      const SurfacePoint sp = oracle.FirstHit(r);
      EXPECT_EQ(img.At(i, j, 3) != 0, sp.T >= 0) << "(" << i << ", " << j << ")";
      if (sp.T < 0 || img.At(i, j, 3) == 0)
      {
        continue;
      }
      ++covered;
      // The field at the hit: the reference's location and field at two
      // points a hair inside (eps and 2 eps along the ray, eps 1e-9 of the
      // diagonal), extrapolated linearly to the hit: within ~f'' eps^2, far
      // below 1e-12 (the field's slope along a ray reaches ~30 here, so the
      // first point alone would be ~5e-8 off).
      const double eps = 1e-9 * diag;
      double fAt[2];
      bool found = true;
      for (int k = 0; k < 2; ++k)
      {
        const Vec3 x = r.Origin + (sp.T + (k + 1) * eps) * r.Direction;
        const double xp[3] = { x.x, x.y, x.z };
        long long cell;
        double xi[3];
        found = found && ref.Locate(xp, cell, xi);
        fAt[k] = found ? ref.Field(cell, xi) : 0.0;
      }
      if (!found)
      {
        ADD_FAILURE() << "the reference does not locate the hit of (" << i << ", " << j << ")";
        continue;
      }
      ++located;
      const double fx = 2 * fAt[0] - fAt[1];
      fLo = std::min(fLo, fx);
      fHi = std::max(fHi, fx);
      double base[3], expect[3];
      ctf->GetColor(fx, base);
      ExpectedShade(m, base, sp.Normal, r.Direction, rays.F, expect);
      for (int c = 0; c < 3; ++c)
      {
        // The float output's rounding, plus 1e-9 for the rest: the colour's
        // slope (~5 per unit of f) times the extrapolated field's error
        // (< 1e-12), and the normal's round-off through the highlight.
        const double e = std::fabs(img.At(i, j, c) - expect[c]);
        maxErr = std::max(maxErr, e);
        EXPECT_LE(e, 1e-9 + kFloatRound * expect[c])
          << "(" << i << ", " << j << ") channel " << c << ": " << img.At(i, j, c) << " vs "
          << expect[c] << " at f = " << fx;
      }
    }
  }
  std::printf("[ field ] %d covered pixels, %d located; f on the surface in [%.4f, %.4f]; max "
              "|RGB - shaded c(f)| %.2e\n",
    covered, located, fLo, fHi, maxErr);
  EXPECT_GT(covered, 600);
  // Both intervals of the colour map are in play, and its clamped low end.
  EXPECT_LT(fLo, 0.2);
  EXPECT_GT(fHi, 0.5);
  // SurfaceColor is not used when there is a field: the same bits without it.
  std::vector<float> bits(img.RGBA.begin(), img.RGBA.end());
  rc->SetSurfaceColor(1, 0, 1);
  rc->Update();
  const Image again = Grab(rc);
  EXPECT_TRUE(std::equal(bits.begin(), bits.end(), again.RGBA.begin()));
}

//------------------------------------------------------------------------------
// Edges
//------------------------------------------------------------------------------

/// The box seen straight along -z by a parallel camera of 64 x 64 pixels and
/// scale 1, shifted half a pixel so that pixel (i, j) sees (x, y) = ((i - 31)
/// / 32, (j - 31) / 32): with resolution 4 every face edge of the front face
/// z = 1/2 (the lattice lines and the cube diagonals, all multiples of 1/4
/// apart) passes through pixel centres.
vtkSmartPointer<vtkCamera> FrontCamera()
{
  return MakeCamera({ 1.0 / 64, 1.0 / 64, 3 }, { 1.0 / 64, 1.0 / 64, 0 }, { 0, 1, 0 }, 30, true, 1);
}

double SegmentDistance(double px, double py, const Vec3& a, const Vec3& b)
{
  const double ux = b.x - a.x, uy = b.y - a.y;
  const double s =
    std::max(0.0, std::min(1.0, ((px - a.x) * ux + (py - a.y) * uy) / (ux * ux + uy * uy)));
  return std::hypot(px - a.x - s * ux, py - a.y - s * uy);
}

TEST(SurfaceView, EdgesOnTheFrontFaceAgainstTheirClosedForm)
{
  auto g = WithoutPointData(Box(4));
  Material m;
  m.Specular = 0.25; // n = h at the front face: the highlight is Specular exactly
  m.Power = 7;
  auto prop = LitProperty(m);
  auto cam = FrontCamera();
  const int W = 64, H = 64;
  const double pixel = 1.0 / 32;
  const double color[3] = { 0.2, 0.4, 0.8 }, edge[3] = { 1, 0.9, 0 };
  // The closed-form distances: to the segments of the grid's boundary
  // triangles on z = 1/2 (the nearest edge of the triangle a point is in is
  // the nearest of all), at the pixels strictly inside the face (the outline
  // pixels' rays lie in the side faces' planes).
  const BoundaryOracle oracle(g);
  std::vector<std::array<Vec3, 3>> front;
  for (const NodalTriangle& t : oracle.GetFaces())
  {
    if (t.N[0].z == 0.5 && t.N[1].z == 0.5 && t.N[2].z == 0.5)
    {
      front.push_back({ t.N[0], t.N[1], t.N[2] });
    }
  }
  ASSERT_EQ(front.size(), 32u) << "4 x 4 squares of two triangles";
  std::vector<double> dist(static_cast<size_t>(W * H), -1.0);
  for (int j = 0; j < H; ++j)
  {
    for (int i = 0; i < W; ++i)
    {
      const double x = (i - 31) * pixel, y = (j - 31) * pixel;
      if (std::fabs(x) >= 0.5 || std::fabs(y) >= 0.5)
      {
        continue;
      }
      double d = 1e300;
      for (const auto& t : front)
      {
        for (int k = 0; k < 3; ++k)
        {
          d = std::min(d, SegmentDistance(x, y, t[k], t[(k + 1) % 3]));
        }
      }
      dist[static_cast<size_t>(j) * W + i] = d / pixel;
    }
  }
  double shaded[3];
  ExpectedShade(m, color, Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(0, 0, -1), shaded);
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_EQ(shaded[c], color[c] * (m.Ambient + m.Diffuse) + m.Specular);
  }
  auto rc = SurfaceCaster(g, cam, prop, W, H);
  rc->SetSurfaceColor(color[0], color[1], color[2]);
  rc->SetEdgeColor(edge[0], edge[1], edge[2]);
  const ContractRays rays(cam, W, H);
  KernelSurface kernel(g, m, color, rays.F);
  kernel.In.Edges = true;
  std::copy(edge, edge + 3, kernel.In.EdgeColor);
  std::vector<double> lastTint(static_cast<size_t>(W * H), 0.0);
  int lastTinted = 0;
  for (double w : { 0.0, 1.0, 2.0, 3.5 })
  {
    SCOPED_TRACE("EdgeWidth " + std::to_string(w));
    rc->SetEdgeVisibility(w > 0);
    rc->SetEdgeWidth(w > 0 ? w : 1);
    kernel.In.EdgeWidth = w;
    rc->Update();
    const Image img = Grab(rc);
    ASSERT_FALSE(img.RGBA.empty());
    int tinted = 0, onEdge = 0, clear = 0, checked = 0;
    double maxErr = 0, maxKernelErr = 0;
    for (int j = 0; j < H; ++j)
    {
      for (int i = 0; i < W; ++i)
      {
        const size_t p = static_cast<size_t>(j) * W + i;
        const double d = dist[p];
        if (d < 0)
        {
          continue;
        }
        ++checked;
        const double cover = w > 0 ? std::min(1.0, std::max(0.0, 0.5 * w + 0.5 - d)) : 0.0;
        double tint = 0;
        for (int c = 0; c < 3; ++c)
        {
          const double expect = shaded[c] + cover * (edge[c] - shaded[c]);
          const double e = std::fabs(img.At(i, j, c) - expect);
          maxErr = std::max(maxErr, e);
          // Flat face, parallel rays: the kernel's distance is exact to
          // round-off; the rest is the float output.
          EXPECT_LE(e, 1e-9 + kFloatRound * expect)
            << "(" << i << ", " << j << ") channel " << c << ", " << d << " pixels from an edge";
          if (w > 0)
          {
            const double ek = std::fabs(kernel.Pixel(rays, i, j).RGBA[c] - expect);
            maxKernelErr = std::max(maxKernelErr, ek);
            EXPECT_LE(ek, 1e-9) << "kernel (" << i << ", " << j << ") channel " << c;
          }
          tint =
            std::max(tint, std::fabs(img.At(i, j, c) - shaded[c]) / std::fabs(edge[c] - shaded[c]));
        }
        EXPECT_EQ(img.At(i, j, 3), 1.0);
        // The pixel's share of edge colour, as the image shows it.
        tinted += tint > 1e-6 ? 1 : 0;
        if (w > 0 && d == 0)
        {
          ++onEdge; // the ray passes exactly through an edge: EdgeColor
          for (int c = 0; c < 3; ++c)
          {
            EXPECT_NEAR(img.At(i, j, c), edge[c], kFloatRound) << "(" << i << ", " << j << ")";
          }
        }
        if (d >= 0.5 * w + 1)
        {
          ++clear; // far from every edge: no tint at all
          EXPECT_LE(tint, 1e-6) << "(" << i << ", " << j << ")";
        }
        // Wider lines cover at least as much of every pixel.
        EXPECT_GE(tint, lastTint[p] - 1e-6) << "(" << i << ", " << j << ")";
        lastTint[p] = tint;
      }
    }
    std::printf("[ edges ] width %.1f: %d face pixels, %d on an edge, %d tinted, %d clear; max "
                "|RGB - closed form| %.2e (float), %.2e (kernel double)\n",
      w, checked, onEdge, tinted, clear, maxErr, maxKernelErr);
    EXPECT_EQ(checked, 31 * 31);
    if (w == 0)
    {
      EXPECT_EQ(tinted, 0);
    }
    else
    {
      // Lattice lines every 8 pixels and diagonals through pixel centres.
      EXPECT_GT(onEdge, 150);
      EXPECT_GT(tinted, lastTinted) << "the lines do not grow with the width";
      if (w <= 2)
      {
        EXPECT_GT(clear, 50); // no pixel is 2.75 pixels from every edge: none at 3.5
      }
    }
    lastTinted = tinted;
  }
}

TEST(SurfaceView, EdgesThroughCurvedEdgeNodes)
{
  // An odd image: the centre pixel's ray is the view axis, aimed here at a
  // boundary corner node or a boundary edge's middle node of the ball (on
  // its curved edge). That pixel is EdgeColor; the edges are drawn from the
  // face's own parameters, so this holds on curved faces too.
  auto g = WithoutPointData(Ball(2));
  const BoundaryOracle oracle(g);
  const Material m;
  auto prop = LitProperty(m);
  int checked = 0;
  for (size_t k = 0; k < oracle.GetFaces().size() && checked < 12; k += 5)
  {
    for (int node : { 0, 3 })
    {
      const Vec3 target = oracle.GetFaces()[k].N[node];
      const Vec3 eye = 4.0 * target + Vec3(0.05, -0.03, 0.02); // outside, looking in at it
      auto cam = MakeCamera(eye, target, { 0.3, 0.2, 1 }, 20);
      auto rc = SurfaceCaster(g, cam, prop, 33, 33);
      rc->EdgeVisibilityOn();
      rc->SetEdgeWidth(1);
      rc->SetEdgeColor(0.0, 1.0, 0.5);
      rc->Update();
      const Image img = Grab(rc);
      ASSERT_FALSE(img.RGBA.empty());
      // The target is the first hit (the surface is convex there).
      const SurfacePoint sp = oracle.FirstHit(ContractRays(cam, 33, 33).Pixel(16, 16));
      ASSERT_GE(sp.T, 0);
      ASSERT_NEAR(sp.T, cq::Norm(target - eye), 1e-12);
      const double want[3] = { 0.0, 1.0, 0.5 };
      for (int c = 0; c < 3; ++c)
      {
        // At the edge the smallest weight is round-off (~1e-16): coverage 1
        // to ~1e-13, then the float output.
        EXPECT_NEAR(img.At(16, 16, c), want[c], 1e-9 + kFloatRound)
          << "face " << k << " node " << node;
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 12);
}

//------------------------------------------------------------------------------
// Settings and input
//------------------------------------------------------------------------------
TEST(SurfaceView, BadEdgeWidthIsAnErrorAndRecovers)
{
  auto g = WithoutPointData(Box(2));
  auto rc = SurfaceCaster(g, ObliquePerspective(), LitProperty(Material()), 16, 16);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  vtkNew<cqtest::MessageObserver> execMsg;
  execMsg->Watch(rc->GetExecutive());
  auto good = [&](const std::string& after)
  {
    msg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << after << ": " << msg->LastError;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 256) << after;
    EXPECT_GT(cqtest::MaxAlpha(Grab(rc)), 0.5) << after;
  };
  good("the first update");
  rc->EdgeVisibilityOn();
  for (double w : { 0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), 1000.5,
         std::numeric_limits<double>::infinity() })
  {
    const std::string what = "EdgeWidth " + std::to_string(w);
    rc->SetEdgeWidth(w);
    msg->Clear();
    execMsg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 1) << what;
    EXPECT_TRUE(cqtest::Contains(msg->LastError, "EdgeWidth")) << what << ": " << msg->LastError;
    EXPECT_TRUE(cqtest::Contains(execMsg->LastError, "returned failure")) << what;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0) << what << ": output not empty";
    std::printf("[ bad edge width ] %s\n", cqtest::MessageText(msg->LastError).c_str());
    rc->SetEdgeWidth(2);
    good("after " + what);
  }
  // The range's ends, and any width while edges are off.
  rc->SetEdgeWidth(1000);
  good("EdgeWidth 1000");
  rc->SetEdgeWidth(1e-3);
  good("EdgeWidth 1e-3");
  rc->EdgeVisibilityOff();
  rc->SetEdgeWidth(-5);
  good("EdgeWidth -5 with the edges off");
}

TEST(SurfaceView, MeshWithoutPointDataAndMissingArrays)
{
  auto g = WithoutPointData(Box(2));
  const Material m;
  auto rc = SurfaceCaster(g, ObliqueParallel(), LitProperty(m), 40, 36);
  const double color[3] = { 0.7, 0.35, 0.95 }, bg[3] = { 0.25, 0.5, 0.75 };
  rc->SetSurfaceColor(color[0], color[1], color[2]);
  rc->SetBackground(bg[0], bg[1], bg[2]);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  auto checkSurfaceColor = [&](const std::string& when)
  {
    SCOPED_TRACE(when);
    msg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << msg->LastError;
    const Image img = Grab(rc);
    ASSERT_FALSE(img.RGBA.empty());
    vtkUnsignedCharArray* bytes =
      vtkUnsignedCharArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("Colors"));
    ASSERT_NE(bytes, nullptr);
    int covered = 0;
    for (int p = 0; p < img.W * img.H; ++p)
    {
      const double a = img.RGBA[4 * static_cast<size_t>(p) + 3];
      for (int c = 0; c < 3; ++c)
      {
        const double v = img.RGBA[4 * static_cast<size_t>(p) + c];
        if (a == 1)
        {
          // SurfaceColor times the light's factor in [ka, ka + kd]: the
          // channels keep the colour's ratios (to float rounding).
          EXPECT_NEAR(v / color[c], img.RGBA[4 * static_cast<size_t>(p)] / color[0], 1e-6);
          EXPECT_GE(v, color[c] * m.Ambient * (1 - 1e-6));
          EXPECT_LE(v, color[c] * (m.Ambient + m.Diffuse) * (1 + 1e-6));
        }
        // "Colors": the RGBA over the background, in bytes.
        const double over = std::min(1.0, std::max(0.0, v + (1 - a) * bg[c]));
        EXPECT_EQ(bytes->GetValue(4 * p + c), static_cast<int>(over * 255 + 0.5)) << "pixel " << p;
      }
      EXPECT_EQ(bytes->GetValue(4 * p + 3), 255);
      covered += a == 1 ? 1 : 0;
    }
    EXPECT_GT(covered, 200);
  };
  checkSurfaceColor("no point data");
  // An array asked for by name must exist, data or not.
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "no-such-array");
  msg->Clear();
  rc->Update();
  EXPECT_EQ(msg->Errors, 1);
  EXPECT_TRUE(cqtest::Contains(msg->LastError, "no-such-array")) << msg->LastError;
  EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0);
  std::printf("[ missing array ] %s\n", cqtest::MessageText(msg->LastError).c_str());
  // Back to the active scalars (there are none): SurfaceColor again.
  rc->SetInputArrayToProcess(
    0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
  checkSurfaceColor("the active scalars again");
  // A point array that is there but not the one named: still an error.
  auto withF = Box(2);
  rc->SetInputData(withF);
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "g");
  msg->Clear();
  rc->Update();
  EXPECT_EQ(msg->Errors, 1);
  EXPECT_TRUE(cqtest::Contains(msg->LastError, "'g'")) << msg->LastError;
  // The volume has no colour without a field: that is still an error there.
  rc->SetInputData(g);
  rc->SetInputArrayToProcess(
    0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
  rc->SetRepresentationToVolume();
  msg->Clear();
  rc->Update();
  EXPECT_EQ(msg->Errors, 1) << "VOLUME without a field";
  rc->SetRepresentationToSurface();
  checkSurfaceColor("SURFACE after the VOLUME error");
}

//------------------------------------------------------------------------------
// Threads, leave-out
//------------------------------------------------------------------------------
TEST(SurfaceView, SameBitsWithOneAndTwoThreads)
{
  if (std::string(vtkSMPTools::GetBackend()) == "Sequential")
  {
    GTEST_SKIP() << "vtkSMPTools' Sequential backend runs one thread: nothing to compare";
  }
  auto g = Ball(4);
  Material m;
  m.Specular = 0.3;
  auto prop = LitProperty(m);
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->AddRGBPoint(0.2, 0.1, 0.3, 0.9);
  ctf->AddRGBPoint(0.7, 0.8, 0.1, 0.1);
  prop->SetColor(ctf);
  std::vector<float> bits[2], depth[2];
  std::vector<unsigned char> bytes[2];
  int threads[2] = { 0, 0 };
  for (int t = 0; t < 2; ++t)
  {
    auto rc = SurfaceCaster(g, ObliquePerspective(), prop, 64, 60);
    rc->EdgeVisibilityOn();
    rc->SetEdgeWidth(1.5);
    vtkSMPTools::LocalScope(vtkSMPTools::Config{ t + 1 },
      [&]()
      {
        threads[t] = vtkSMPTools::GetEstimatedNumberOfThreads();
        rc->Update();
      });
    vtkPointData* pd = rc->GetOutput()->GetPointData();
    auto* rgba = vtkFloatArray::SafeDownCast(pd->GetArray("RGBA"));
    auto* d = vtkFloatArray::SafeDownCast(pd->GetArray("Depth"));
    auto* c = vtkUnsignedCharArray::SafeDownCast(pd->GetArray("Colors"));
    ASSERT_TRUE(rgba && d && c);
    bits[t].assign(rgba->GetPointer(0), rgba->GetPointer(0) + 4 * rgba->GetNumberOfTuples());
    depth[t].assign(d->GetPointer(0), d->GetPointer(0) + d->GetNumberOfTuples());
    bytes[t].assign(c->GetPointer(0), c->GetPointer(0) + 4 * c->GetNumberOfTuples());
  }
  ASSERT_EQ(bits[0].size(), bits[1].size());
  EXPECT_EQ(std::memcmp(bits[0].data(), bits[1].data(), bits[0].size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(depth[0].data(), depth[1].data(), depth[0].size() * sizeof(float)), 0);
  EXPECT_EQ(bytes[0], bytes[1]);
  EXPECT_EQ(threads[0], 1);
  EXPECT_EQ(threads[1], 2);
  std::printf("[ threads ] backend %s, %d vs %d threads: RGBA, Depth and Colors %s\n",
    vtkSMPTools::GetBackend(), threads[0], threads[1], bits[0] == bits[1] ? "identical" : "DIFFER");
  EXPECT_GT(*std::max_element(bits[0].begin(), bits[0].end()), 0.5f);
}

TEST(SurfaceView, OnlyTheBoundaryIsIntersected)
{
  // SURFACE: one segment per covered pixel and no ray/face hits counted
  // (the volume trace's counter); the volume render of the same mesh and view
  // crosses several elements per ray.
  auto g = Ball(4);
  auto prop = LitProperty(Material());
  auto rc = SurfaceCaster(g, ObliqueParallel(), prop, 48, 48);
  rc->ComputeSegmentCountsOn();
  rc->Update();
  const std::vector<double> sc = FloatArray(rc, "SegmentCount");
  const Image img = Grab(rc);
  ASSERT_EQ(sc.size(), 48u * 48u);
  long long surfaceSum = 0, covered = 0;
  for (size_t p = 0; p < sc.size(); ++p)
  {
    const bool hit = img.RGBA[4 * p + 3] == 1;
    EXPECT_EQ(sc[p], hit ? 1.0 : 0.0) << "pixel " << p;
    surfaceSum += static_cast<long long>(sc[p]);
    covered += hit ? 1 : 0;
  }
  EXPECT_GT(covered, 500);
  EXPECT_EQ(rc->GetLastNumberOfHits(), 0);
  EXPECT_EQ(rc->GetLastNumberOfSegments(), covered);
  // A faint volume, so that rays go through (an opaque one stops at the first element).
  vtkNew<vtkVolumeProperty> faint;
  vtkNew<vtkPiecewiseFunction> o;
  o->AddPoint(0, 0.02);
  o->AddPoint(1, 0.02);
  faint->SetScalarOpacity(o);
  rc->SetVolumeProperty(faint);
  rc->SetRepresentationToVolume();
  rc->Update();
  const std::vector<double> vc = FloatArray(rc, "SegmentCount");
  ASSERT_EQ(vc.size(), sc.size());
  long long volumeSum = 0;
  double most = 0;
  for (size_t p = 0; p < vc.size(); ++p)
  {
    // The same pixels meet the mesh.
    EXPECT_EQ(vc[p] > 0, sc[p] > 0) << "pixel " << p;
    volumeSum += static_cast<long long>(vc[p]);
    most = std::max(most, vc[p]);
  }
  std::printf("[ leave out ] segments: surface %lld (hits counted %lld), volume %lld (hits %lld), "
              "at most %.0f per volume ray\n",
    surfaceSum, static_cast<long long>(0), volumeSum,
    static_cast<long long>(rc->GetLastNumberOfHits()), most);
  EXPECT_GT(volumeSum, 2 * surfaceSum);
  EXPECT_GE(most, 4);
  EXPECT_GT(rc->GetLastNumberOfHits(), volumeSum);
}

//------------------------------------------------------------------------------
// A real file
//------------------------------------------------------------------------------
TEST(SurfaceView, EscherFile)
{
  const std::string path = cqtest::DataDir() + "/escher-p2.vtk";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  ASSERT_TRUE(g && g->GetNumberOfCells() > 0) << path;
  ASSERT_EQ(g->GetPointData()->GetNumberOfArrays(), 0) << "the file has no point data";
  double b[6];
  g->GetBounds(b);
  const Vec3 centre(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]));
  const double diag = Diagonal(g);
  auto cam = MakeCamera(
    centre + (1.6 * diag) * cq::Normalized(Vec3(0.8, -0.5, 0.6)), centre, { 0, 0, 1 }, 30);
  Material m;
  auto rc = SurfaceCaster(g, cam, LitProperty(m), 64, 64);
  const double color[3] = { 1, 0.5, 0.25 };
  rc->SetSurfaceColor(color[0], color[1], color[2]);
  const auto t0 = Clock::now();
  rc->Update();
  const double seconds = Seconds(t0);
  const Image img = Grab(rc);
  ASSERT_FALSE(img.RGBA.empty());
  const std::vector<double> depth = FloatArray(rc, "Depth");
  std::vector<std::array<int, 2>> covered;
  for (int j = 0; j < 64; ++j)
  {
    for (int i = 0; i < 64; ++i)
    {
      if (img.At(i, j, 3) == 1)
      {
        covered.push_back({ i, j });
        // SurfaceColor's ratios: 1 : 1/2 : 1/4 (powers of two: exact in float).
        EXPECT_EQ(img.At(i, j, 1), 0.5 * img.At(i, j, 0));
        EXPECT_EQ(img.At(i, j, 2), 0.25 * img.At(i, j, 0));
      }
    }
  }
  ASSERT_GT(covered.size(), 200u) << "the mesh covers the view";
  cqref::MarchReference ref;
  ASSERT_TRUE(BuildReference(ref, g, nullptr));
  // ~20 covered pixels, seeded, plus as many misses.
  std::mt19937_64 rng(7);
  std::shuffle(covered.begin(), covered.end(), rng);
  const ContractRays rays(cam, 64, 64);
  const KernelSurface kernel(g, m, color, rays.F);
  double worst = 0, worstKernel = 0;
  for (size_t k = 0; k < 20; ++k)
  {
    const int i = covered[k][0], j = covered[k][1];
    const double t = ReferenceEntry(ref, cam, 64, 64, i, j);
    ASSERT_GE(t, 0) << "(" << i << ", " << j << ")";
    const double e = std::fabs(depth[static_cast<size_t>(j) * 64 + i] - t);
    worst = std::max(worst, e);
    // 1e-8 of the diagonal, and the float "Depth"; the kernel's double
    // distance for the same ray without the float.
    EXPECT_LE(e, 1e-8 * diag + kFloatRound * t) << "(" << i << ", " << j << ")";
    const double ek = std::fabs(kernel.Pixel(rays, i, j).FirstHit - t);
    worstKernel = std::max(worstKernel, ek);
    EXPECT_LE(ek, 1e-8 * diag) << "kernel at (" << i << ", " << j << ")";
  }
  int misses = 0;
  for (int p = 0; p < 64 * 64 && misses < 20; p += 37)
  {
    if (img.RGBA[4 * static_cast<size_t>(p) + 3] == 0)
    {
      EXPECT_LT(ReferenceEntry(ref, cam, 64, 64, p % 64, p / 64), 0) << "pixel " << p;
      EXPECT_EQ(depth[static_cast<size_t>(p)], -1.0);
      ++misses;
    }
  }
  EXPECT_GT(misses, 5);
  std::printf("[ escher ] %zu cells, %zu of 4096 pixels covered in %.3f s; max |Depth - reference| "
              "%.2e (float), %.2e (kernel double); diagonal %.3f\n",
    static_cast<size_t>(g->GetNumberOfCells()), covered.size(), seconds, worst, worstKernel, diag);
}

} // namespace
