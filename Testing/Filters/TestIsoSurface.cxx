// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster's ISOSURFACE_BLEND against closed forms and
// the independent reference (cqref::MarchReference, no code shared with the
// filters):
// - a sphere f = |x - c0|^2 = R^2 on a straight-sided quadratic mesh (the
//   field is exact there): Depth is the ray-sphere distance and the colour
//   the headlight's Blinn-Phong of the radial normal, perspective and
//   parallel; a level lying on interior mesh faces is one layer;
// - a curved (twisted) mesh with a smooth field: the first crossing and its
//   normal against a root solve on the reference's own inversion (its
//   Intervals, Locate and Field) and central differences of its field;
// - nested shells of opacity < 1: the "over" composition of the reference's
//   layers;
// - bad settings (one error each, empty output, recovery), a value outside
//   the field's range (one warning, no layer), threads (same bits), and
//   what is left out (rays end at an opaque layer; segments whose field
//   bounds miss every value are skipped, those holding a crossing are not).
//
// The "RGBA" and "Depth" arrays are float: comparisons add their rounding,
// half an ulp, 2^-24 of the value (6e-8 at 1), stated where used.
#include "cqMarchReference.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkCellType.h"
#include "vtkColorTransferFunction.h"
#include "vtkContourValues.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace
{
using cq::Vec3;
using cqtest::Clock;
using cqtest::ContractRays;
using cqtest::Grab;
using cqtest::Image;
using cqtest::MakeCamera;
using cqtest::MakeCaster;
using cqtest::MaxAlpha;
using cqtest::Rng;
using cqtest::Seconds;

constexpr double kFloatRounding = 0x1p-24; // half an ulp of a float, relative

//------------------------------------------------------------------------------
// Meshes and fields
//------------------------------------------------------------------------------

/// n^3 cubes of edge `edge` from `lo`, each cut into the 6 tetrahedra around
/// its diagonal from (0,0,0) to (1,1,1) (the same cut in every cube, so the
/// faces match), as VTK_QUADRATIC_TETRA with every edge node at its edge's
/// midpoint and shared: a straight-sided mesh on which any quadratic in x is
/// exact. Corners are ordered so that every tetrahedron is positive.
struct CubeMesh
{
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  std::vector<std::array<Vec3, 4>> Tets; ///< corners of each cell, in cell order
};

CubeMesh MakeCubeMesh(int n, const Vec3& lo, double edge)
{
  CubeMesh out;
  out.Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  auto corner = [&](int i, int j, int k) { return (k * (n + 1) + j) * (n + 1) + i; };
  for (int k = 0; k <= n; ++k)
  {
    for (int j = 0; j <= n; ++j)
    {
      for (int i = 0; i <= n; ++i)
      {
        pts->InsertNextPoint(lo.x + i * edge, lo.y + j * edge, lo.z + k * edge);
      }
    }
  }
  std::map<std::pair<vtkIdType, vtkIdType>, vtkIdType> mids;
  auto mid = [&](vtkIdType a, vtkIdType b)
  {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    auto it = mids.find(key);
    if (it != mids.end())
    {
      return it->second;
    }
    double pa[3], pb[3];
    pts->GetPoint(a, pa);
    pts->GetPoint(b, pb);
    const vtkIdType id =
      pts->InsertNextPoint(0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2]));
    mids.emplace(key, id);
    return id;
  };
  const int perms[6][3] = { { 0, 1, 2 }, { 0, 2, 1 }, { 1, 0, 2 }, { 1, 2, 0 }, { 2, 0, 1 },
    { 2, 1, 0 } };
  const int edges[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };
  out.Grid->Allocate(6 * n * n * n);
  for (int k = 0; k < n; ++k)
  {
    for (int j = 0; j < n; ++j)
    {
      for (int i = 0; i < n; ++i)
      {
        for (const auto& p : perms)
        {
          int c[3] = { i, j, k };
          vtkIdType ids[10];
          ids[0] = corner(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s)
          {
            ++c[p[s]];
            ids[s + 1] = corner(c[0], c[1], c[2]);
          }
          // det(e_p0, e_p0 + e_p1, e_p0 + e_p1 + e_p2) is the permutation's
          // sign: swap two corners of the odd ones.
          const bool odd =
            (p[0] == 0 && p[1] == 2) || (p[0] == 1 && p[1] == 0) || (p[0] == 2 && p[1] == 1);
          if (odd)
          {
            std::swap(ids[1], ids[2]);
          }
          for (int e = 0; e < 6; ++e)
          {
            ids[4 + e] = mid(ids[edges[e][0]], ids[edges[e][1]]);
          }
          out.Grid->InsertNextCell(VTK_QUADRATIC_TETRA, 10, ids);
          std::array<Vec3, 4> t;
          for (int q = 0; q < 4; ++q)
          {
            double x[3];
            pts->GetPoint(ids[q], x);
            t[q] = Vec3(x[0], x[1], x[2]);
          }
          out.Tets.push_back(t);
        }
      }
    }
  }
  out.Grid->SetPoints(pts);
  return out;
}

/// Point scalars "f" = field(point).
void SetField(vtkUnstructuredGrid* g, const std::function<double(const Vec3&)>& field)
{
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfTuples(g->GetNumberOfPoints());
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    double p[3];
    g->GetPoint(i, p);
    f->SetValue(i, field(Vec3(p[0], p[1], p[2])));
  }
  g->GetPointData()->SetScalars(f);
}

double Diagonal(vtkUnstructuredGrid* g)
{
  double b[6];
  g->GetBounds(b);
  return std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
}

//------------------------------------------------------------------------------
// The sphere scene (closed form)
//------------------------------------------------------------------------------
const Vec3 kCubeLo(-0.8, -1.1, -0.7); // 3 cubes of 2/3: [-0.8, 1.2] x [-1.1, 0.9] x [-0.7, 1.3]
const Vec3 kCentre = kCubeLo + Vec3(1.07, 0.95, 1.04);
constexpr double kRadius = 0.75; // 0.93 from every face: the sphere is inside the mesh

struct Material
{
  double Ambient = 0.15, Diffuse = 0.8, Specular = 0, Power = 1;
};

/// Colour ramp (lo -> hi), opacity by iso value: `opacity` points (x, a).
vtkSmartPointer<vtkVolumeProperty> IsoProperty(double lo, double hi,
  const std::vector<std::array<double, 2>>& opacity, const std::vector<double>& values,
  const Material& mat = Material())
{
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkNew<vtkColorTransferFunction> c;
  c->SetColorSpaceToRGB();
  c->AddRGBPoint(lo, 0.2, 0.45, 0.9);
  c->AddRGBPoint(hi, 0.95, 0.55, 0.1);
  vtkNew<vtkPiecewiseFunction> o;
  for (const auto& n : opacity)
  {
    o->AddPoint(n[0], n[1]);
  }
  p->SetColor(c);
  p->SetScalarOpacity(o);
  p->SetAmbient(mat.Ambient);
  p->SetDiffuse(mat.Diffuse);
  p->SetSpecular(mat.Specular);
  p->SetSpecularPower(mat.Power);
  for (size_t k = 0; k < values.size(); ++k)
  {
    p->GetIsoSurfaceValues()->SetValue(static_cast<int>(k), values[k]);
  }
  return p;
}

/// The contract's shading (docs: two-sided Blinn-Phong under the headlight
/// l = -view direction), written out here: n turned to face the viewer v,
/// base (ka + kd max(0, n.l)) + ks max(0, n.h)^p, h = (l + v) / |l + v|.
void ExpectedShade(const double base[3], Vec3 n, const Vec3& toViewer, const Vec3& toLight,
  const Material& m, double out[3])
{
  n = cq::Normalized(n);
  if (cq::Dot(n, toViewer) < 0)
  {
    n = -n;
  }
  const Vec3 h = cq::Normalized(toLight + toViewer);
  const double diffuse = std::max(0.0, cq::Dot(n, toLight));
  const double nh = std::max(0.0, cq::Dot(n, h));
  const double spec = m.Specular > 0 && nh > 0 ? m.Specular * std::pow(nh, m.Power) : 0.0;
  for (int c = 0; c < 3; ++c)
  {
    out[c] = base[c] * (m.Ambient + m.Diffuse * diffuse) + spec;
  }
}

std::vector<double> GetDepth(vtkCurvedQuadraticRayCaster* rc)
{
  std::vector<double> d;
  vtkDataArray* a = rc->GetOutput()->GetPointData()->GetArray("Depth");
  if (!a)
  {
    ADD_FAILURE() << "no Depth array";
    return d;
  }
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    d.push_back(a->GetComponent(t, 0));
  }
  return d;
}

Vec3 CameraForward(vtkCamera* cam)
{
  double p[3], f[3];
  cam->GetPosition(p);
  cam->GetFocalPoint(f);
  return cq::Normalized(Vec3(f[0] - p[0], f[1] - p[1], f[2] - p[2]));
}

struct SphereCheck
{
  int Hits = 0, Misses = 0, Grazing = 0;
  double WorstDepth = 0;    ///< |Depth - exact| / diagonal
  double WorstDepthNet = 0; ///< the same beyond the float's rounding
  double WorstColour = 0;
};

/// Every pixel of an iso render of the sphere against the closed form: the
/// first intersection of the ray with |x - c0| = R, shaded with the radial
/// normal; rays that miss it have nothing (RGBA 0, Depth -1). Tolerances:
/// Depth 1e-9 of the diagonal (the crossing is polished to 1e-12 of it) plus
/// the float's rounding of the distance; RGBA 1e-6 (the normal is exact to
/// ~1e-12 on a straight element: the field is the exact quadratic). Rays
/// within 1e-6 R^2 of tangent (the discriminant) could go either way and
/// are left out: none at these sizes.
SphereCheck CheckSphere(vtkUnstructuredGrid* g, vtkCamera* cam, const Material& mat, int w, int h)
{
  SphereCheck st;
  const double level = kRadius * kRadius;
  auto prop = IsoProperty(0, 4, { { { 0.0, 1.0 } }, { { 4.0, 1.0 } } }, { level }, mat);
  auto rc = MakeCaster(g, cam, prop, w, h);
  rc->SetBlendModeToIsoSurface();
  rc->ComputeDepthOn();
  rc->Update();
  const Image img = Grab(rc);
  const std::vector<double> depth = GetDepth(rc);
  EXPECT_EQ(depth.size(), static_cast<size_t>(w) * h);
  if (depth.size() != static_cast<size_t>(w) * h || img.RGBA.empty())
  {
    return st;
  }
  const double diag = Diagonal(g);
  const ContractRays rays(cam, w, h);
  const Vec3 toLight = -CameraForward(cam);
  double base[3];
  vtkColorTransferFunction::SafeDownCast(prop->GetRGBTransferFunction(0))->GetColor(level, base);
  for (int j = 0; j < h; ++j)
  {
    for (int i = 0; i < w; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      const Vec3 oc = r.Origin - kCentre;
      const double b = cq::Dot(r.Direction, oc);
      const double disc = b * b - (cq::Dot(oc, oc) - level);
      const size_t p = static_cast<size_t>(j) * w + i;
      if (std::fabs(disc) < 1e-6 * level)
      {
        ++st.Grazing;
        continue;
      }
      if (disc < 0)
      {
        ++st.Misses;
        EXPECT_EQ(depth[p], -1) << "pixel " << i << ", " << j;
        for (int c = 0; c < 4; ++c)
        {
          EXPECT_EQ(img.At(i, j, c), 0) << "pixel " << i << ", " << j << " channel " << c;
        }
        continue;
      }
      ++st.Hits;
      const double s = -b - std::sqrt(disc);
      const double dd = std::fabs(depth[p] - s);
      st.WorstDepth = std::max(st.WorstDepth, dd / diag);
      st.WorstDepthNet = std::max(st.WorstDepthNet, std::max(0.0, dd - kFloatRounding * s) / diag);
      EXPECT_LE(dd, 1e-9 * diag + kFloatRounding * s) << "pixel " << i << ", " << j;
      const Vec3 x = r.Origin + s * r.Direction;
      double rgb[3];
      ExpectedShade(base, x - kCentre, -r.Direction, toLight, mat, rgb);
      for (int c = 0; c < 3; ++c)
      {
        const double dc = std::fabs(img.At(i, j, c) - rgb[c]);
        st.WorstColour = std::max(st.WorstColour, dc);
        EXPECT_LE(dc, 1e-6) << "pixel " << i << ", " << j << " channel " << c;
      }
      EXPECT_NEAR(img.At(i, j, 3), 1.0, kFloatRounding) << "pixel " << i << ", " << j;
    }
  }
  std::printf("[ iso sphere ] %s %dx%d: %d hits, %d misses, %d grazing left out; worst depth "
              "%.2e of the diagonal (%.2e beyond the float's rounding), worst colour %.2e\n",
    cam->GetParallelProjection() ? "parallel" : "perspective", w, h, st.Hits, st.Misses, st.Grazing,
    st.WorstDepth, st.WorstDepthNet, st.WorstColour);
  return st;
}

CubeMesh SphereMesh()
{
  CubeMesh m = MakeCubeMesh(3, kCubeLo, 2.0 / 3);
  SetField(m.Grid, [](const Vec3& x) { return cq::Dot(x - kCentre, x - kCentre); });
  return m;
}

//==============================================================================
// 1. Closed forms on a straight-sided mesh
//==============================================================================
TEST(IsoSurface, SphereDepthAndShadingPerspective)
{
  const CubeMesh m = SphereMesh();
  auto cam = MakeCamera(kCentre + Vec3(2.1, -3.0, 1.6), kCentre, Vec3(0, 0, 1), 32);
  const SphereCheck st = CheckSphere(m.Grid, cam, Material(), 48, 40);
  EXPECT_GT(st.Hits, 400);
  EXPECT_GT(st.Misses, 100);
  // With a specular term (n.h differs from n.l off the axis in perspective).
  Material shiny;
  shiny.Specular = 0.35;
  shiny.Power = 12;
  const SphereCheck sp = CheckSphere(m.Grid, cam, shiny, 40, 40);
  EXPECT_GT(sp.Hits, 400);
}

TEST(IsoSurface, SphereDepthAndShadingParallel)
{
  const CubeMesh m = SphereMesh();
  auto cam = MakeCamera(kCentre + Vec3(-2.5, 1.4, 2.2), kCentre, Vec3(0, 1, 0), 30, true, 0.9);
  const SphereCheck st = CheckSphere(m.Grid, cam, Material(), 44, 36);
  EXPECT_GT(st.Hits, 500);
  EXPECT_GT(st.Misses, 100);
}

// f = x on 2 x 2 x 2 cubes: the level of the middle grid plane lies on the
// faces between elements, where one piece of every ray ends and the next
// starts with the same value. The surface is the plane: one layer of
// opacity 0.5 on every ray that crosses it inside the mesh, at the plane's
// distance, lit with the normal +-x.
TEST(IsoSurface, LevelOnMeshFacesIsOneLayer)
{
  const Vec3 lo(-0.9, -0.6, -0.7);
  CubeMesh m = MakeCubeMesh(2, lo, 0.75);
  SetField(m.Grid, [](const Vec3& x) { return x.x; });
  const double level = lo.x + 0.75; // the middle plane of nodes
  const Material mat;
  auto prop =
    IsoProperty(lo.x, lo.x + 1.5, { { { lo.x, 0.5 } }, { { lo.x + 1.5, 0.5 } } }, { level }, mat);
  const Vec3 centre = lo + Vec3(0.75, 0.75, 0.75);
  auto cam = MakeCamera(centre + Vec3(-3.1, 1.3, 0.9), centre, Vec3(0, 0, 1), 30);
  const int w = 40, h = 32;
  auto rc = MakeCaster(m.Grid, cam, prop, w, h);
  rc->SetBlendModeToIsoSurface();
  rc->ComputeDepthOn();
  rc->Update();
  const Image img = Grab(rc);
  const std::vector<double> depth = GetDepth(rc);
  ASSERT_EQ(depth.size(), static_cast<size_t>(w * h));
  const ContractRays rays(cam, w, h);
  double base[3];
  vtkColorTransferFunction::SafeDownCast(prop->GetRGBTransferFunction(0))->GetColor(level, base);
  const double diag = Diagonal(m.Grid);
  int on = 0, off = 0;
  double worst = 0;
  for (int j = 0; j < h; ++j)
  {
    for (int i = 0; i < w; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      const double s = (level - r.Origin.x) / r.Direction.x;
      const Vec3 x = r.Origin + s * r.Direction;
      // Inside the square of the plane in the mesh, 1e-6 away from its edges
      // (rays along the mesh's boundary could go either way).
      const double margin = 1e-6;
      const bool inside = s > 0 && x.y > lo.y + margin && x.y < lo.y + 1.5 - margin &&
        x.z > lo.z + margin && x.z < lo.z + 1.5 - margin;
      const bool edge = !inside &&
        (std::fabs(x.y - lo.y) < margin || std::fabs(x.y - lo.y - 1.5) < margin ||
          std::fabs(x.z - lo.z) < margin || std::fabs(x.z - lo.z - 1.5) < margin);
      if (edge)
      {
        continue;
      }
      const size_t p = static_cast<size_t>(j) * w + i;
      if (!inside)
      {
        ++off;
        EXPECT_EQ(img.At(i, j, 3), 0) << "pixel " << i << ", " << j;
        EXPECT_EQ(depth[p], -1) << "pixel " << i << ", " << j;
        continue;
      }
      ++on;
      // One layer: A = 0.5 (two would give 0.75, none 0).
      EXPECT_NEAR(img.At(i, j, 3), 0.5, kFloatRounding) << "pixel " << i << ", " << j;
      EXPECT_LE(std::fabs(depth[p] - s), 1e-9 * diag + kFloatRounding * s)
        << "pixel " << i << ", " << j;
      double rgb[3];
      ExpectedShade(base, Vec3(1, 0, 0), -r.Direction, -CameraForward(cam), mat, rgb);
      for (int c = 0; c < 3; ++c)
      {
        const double d = std::fabs(img.At(i, j, c) - 0.5 * rgb[c]);
        worst = std::max(worst, d);
        EXPECT_LE(d, 1e-6) << "pixel " << i << ", " << j << " channel " << c;
      }
    }
  }
  std::printf(
    "[ iso plane on faces ] %d pixels on the plane, %d off; worst colour %.2e\n", on, off, worst);
  EXPECT_GT(on, 300);
  EXPECT_GT(off, 50);
}

//==============================================================================
// 2, 3. A curved mesh against the reference
//==============================================================================

/// The 3^3-cube mesh of [-1, 1]^3, its points turned about z by 0.35 z
/// radians and pushed out radially by 6 % of (1 - |x|^2 / 3) (nodes mapped,
/// so every edge is curved), with f = sqrt(0.3 + |x - c|^2) + 0.15 sin(2.1 x
/// + 0.3) + 0.1 y z at the mapped nodes: smooth, not quadratic in x, its
/// level sets near sqrt(0.3 + r^2) closed shells about c of radius ~r.
vtkSmartPointer<vtkUnstructuredGrid> CurvedMesh()
{
  const CubeMesh straight = MakeCubeMesh(3, Vec3(-1, -1, -1), 2.0 / 3);
  auto g = cqtest::MapPoints(straight.Grid,
    [](const double* p, double* q)
    {
      const double a = 0.35 * p[2];
      const double bulge = 1 + 0.06 * (1 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / 3);
      q[0] = bulge * (std::cos(a) * p[0] - std::sin(a) * p[1]);
      q[1] = bulge * (std::sin(a) * p[0] + std::cos(a) * p[1]);
      q[2] = bulge * p[2];
    });
  SetField(g,
    [](const Vec3& x)
    {
      const Vec3 c(0.1, -0.05, 0.08);
      return std::sqrt(0.3 + cq::Dot(x - c, x - c)) + 0.15 * std::sin(2.1 * x.x + 0.3) +
        0.1 * x.y * x.z;
    });
  return g;
}

vtkSmartPointer<vtkCamera> CurvedCamera()
{
  return MakeCamera(Vec3(3.4, -4.1, 2.9), Vec3(0.05, -0.02, 0.03), Vec3(0, 0, 1), 22);
}

/// One crossing of the reference: distance along the unit ray, level, the
/// field's gradient there by central differences (GradOk: all six points in
/// the crossing's own element, so the differences do not straddle a face,
/// where the gradient jumps).
struct RefLayer
{
  double T = 0;
  double Value = 0;
  Vec3 Grad;
  bool GradOk = false;
};

struct RefRay
{
  std::vector<RefLayer> Layers;
  bool Grazing = false; ///< a level within 1e-4 of the range of an extremum along the ray
  bool Hits = false;    ///< the ray meets the mesh
  bool Ok = true;
};

/// The reference's crossings of `levels` along a pixel's ray: its element
/// intervals, in each the field f(t) = Field(Locate(o + t d)) at 48 + 1
/// points, every interior local extremum of the samples refined by golden
/// section, and every sign change of f - c between those knots bisected to
/// 1e-13 of the diagonal. The normal: central differences with h = 1e-5 of
/// the diagonal, whose truncation (h^2 |f'''| / 6 ~ 1e-9 of |grad f| here)
/// and round-off (the reference's inversion to ~1e-15 of the element, over
/// h) are far below what the 1e-6 colour tolerance can see.
struct Reference
{
  cqref::MarchReference March;
  double Diagonal = 1, Range = 1;

  bool FieldAt(const Vec3& x, double& f, long long* cellOut = nullptr) const
  {
    const double p[3] = { x.x, x.y, x.z };
    long long cell;
    double xi[3];
    if (!this->March.Locate(p, cell, xi))
    {
      return false;
    }
    f = this->March.Field(cell, xi);
    if (cellOut)
    {
      *cellOut = cell;
    }
    return std::isfinite(f);
  }

  RefRay Crossings(const double o[3], const double d[3], const std::vector<double>& levels) const
  {
    RefRay out;
    const Vec3 O(o[0], o[1], o[2]);
    const Vec3 D = cq::Normalized(Vec3(d[0], d[1], d[2]));
    auto at = [&](double t, double& f) { return this->FieldAt(O + t * D, f); };
    const std::vector<cqref::Interval> intervals = this->March.Intervals(o, d, 512);
    out.Hits = !intervals.empty();
    for (const cqref::Interval& iv : intervals)
    {
      // The mesh's boundary is only met to ~1e-14 of the diagonal: an end
      // that does not locate is moved inside by up to 1e-10 of it.
      auto atEnd = [&](double t, double inward, double& f)
      {
        for (double nudge : { 0.0, 1e-12, 1e-10 })
        {
          if (at(t + inward * nudge * this->Diagonal, f))
          {
            return true;
          }
        }
        return false;
      };
      const int n = 48;
      std::vector<std::pair<double, double>> knots; // (t, f)
      std::vector<std::pair<double, double>> samples;
      for (int k = 0; k <= n; ++k)
      {
        // The ends too (no gap between intervals): a point on a face may
        // locate in the neighbour, whose field is the same there.
        const double t = k == n ? iv.T1 : iv.T0 + (iv.T1 - iv.T0) * k / n;
        double f;
        if (!(k == 0 ? atEnd(t, 1, f) : (k == n ? atEnd(t, -1, f) : at(t, f))))
        {
          out.Ok = false;
          return out;
        }
        samples.emplace_back(t, f);
      }
      for (int k = 0; k <= n; ++k)
      {
        knots.push_back(samples[k]);
        if (k == 0 || k == n)
        {
          continue;
        }
        const double fl = samples[k - 1].second, fm = samples[k].second, fr = samples[k + 1].second;
        const bool isMax = fm > fl && fm > fr, isMin = fm < fl && fm < fr;
        if (!isMax && !isMin)
        {
          continue;
        }
        // Golden section on [t_{k-1}, t_{k+1}].
        const double g = 0.5 * (std::sqrt(5.0) - 1);
        double a = samples[k - 1].first, b = samples[k + 1].first;
        double x1 = b - g * (b - a), x2 = a + g * (b - a), f1, f2;
        if (!at(x1, f1) || !at(x2, f2))
        {
          out.Ok = false;
          return out;
        }
        std::pair<double, double> best = samples[k];
        for (int it = 0; it < 60; ++it)
        {
          if (isMax ? f1 > f2 : f1 < f2)
          {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            at(x1, f1);
          }
          else
          {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            at(x2, f2);
          }
          if (isMax ? f1 > best.second : f1 < best.second)
          {
            best = { x1, f1 };
          }
          if (isMax ? f2 > best.second : f2 < best.second)
          {
            best = { x2, f2 };
          }
        }
        for (double c : levels)
        {
          out.Grazing = out.Grazing || std::fabs(best.second - c) < 1e-4 * this->Range;
        }
        knots.push_back(best);
      }
      std::sort(knots.begin(), knots.end());
      for (size_t k = 0; k + 1 < knots.size(); ++k)
      {
        std::vector<RefLayer> here;
        for (double c : levels)
        {
          const double fa = knots[k].second - c, fb = knots[k + 1].second - c;
          if (!(fa * fb < 0))
          {
            continue;
          }
          double a = knots[k].first, b = knots[k + 1].first;
          while (b - a > 1e-13 * this->Diagonal)
          {
            const double m = 0.5 * (a + b);
            double f;
            if (!(m > a && m < b) || !at(m, f))
            {
              break;
            }
            ((f - c) * fa > 0 ? a : b) = m;
          }
          RefLayer L;
          L.T = 0.5 * (a + b);
          L.Value = c;
          this->Gradient(O + L.T * D, L);
          here.push_back(L);
        }
        std::sort(
          here.begin(), here.end(), [](const RefLayer& x, const RefLayer& y) { return x.T < y.T; });
        out.Layers.insert(out.Layers.end(), here.begin(), here.end());
      }
    }
    return out;
  }

  void Gradient(const Vec3& x, RefLayer& L) const
  {
    long long cell0 = -1;
    double f0 = 0;
    L.GradOk = this->FieldAt(x, f0, &cell0);
    const double h = 1e-5 * this->Diagonal;
    for (int a = 0; a < 3 && L.GradOk; ++a)
    {
      Vec3 e;
      e[a] = h;
      long long cp = -1, cm = -1;
      double fp = 0, fm = 0;
      L.GradOk = this->FieldAt(x + e, fp, &cp) && this->FieldAt(x - e, fm, &cm) && cp == cell0 &&
        cm == cell0;
      L.Grad[a] = (fp - fm) / (2 * h);
    }
  }
};

/// The over-composition of the reference's layers, front to back, the
/// contract's: a = clamp(opacity(c)), rgb = shade(colour(c), grad f),
/// RGB += T a rgb, A += T a, T *= 1 - a, stopping below `stopT`. Depth: the
/// first layer with a > 0. VTK's own transfer functions give a and colour.
void Compose(const RefRay& ray, vtkVolumeProperty* prop, const Vec3& dir, const Vec3& toLight,
  const Material& mat, double rgba[4], double& depth, double stopT = 1e-6)
{
  double T = 1;
  rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
  depth = -1;
  for (const RefLayer& L : ray.Layers)
  {
    const double a = std::min(1.0, std::max(0.0, prop->GetScalarOpacity(0)->GetValue(L.Value)));
    if (a <= 0)
    {
      continue;
    }
    if (depth < 0)
    {
      depth = L.T;
    }
    double base[3], rgb[3];
    prop->GetRGBTransferFunction(0)->GetColor(L.Value, base);
    ExpectedShade(base, L.Grad, -dir, toLight, mat, rgb);
    for (int c = 0; c < 3; ++c)
    {
      rgba[c] += T * a * rgb[c];
    }
    rgba[3] += T * a;
    T *= 1 - a;
    if (T < stopT)
    {
      break;
    }
  }
}

struct CurvedScene
{
  vtkSmartPointer<vtkUnstructuredGrid> Grid = CurvedMesh();
  vtkSmartPointer<vtkCamera> Camera = CurvedCamera();
  double Range[2] = { 0, 0 };
  Reference Ref;
  bool Ok = false;

  CurvedScene()
  {
    this->Grid->GetPointData()->GetScalars()->GetRange(this->Range);
    this->Ref.Diagonal = Diagonal(this->Grid);
    this->Ref.Range = this->Range[1] - this->Range[0];
    // The reference's transfer functions are not used (only its geometry
    // and field): any valid property.
    auto prop = IsoProperty(this->Range[0], this->Range[1],
      { { { this->Range[0], 1.0 } }, { { this->Range[1], 1.0 } } }, {});
    std::string err;
    this->Ok = this->Ref.March.Build(
      this->Grid, this->Grid->GetPointData()->GetScalars(), false, prop, cqref::Options(), err);
    EXPECT_TRUE(this->Ok) << "reference: " << err;
  }
  /// The level of the shell of radius ~r.
  static double Level(double r) { return std::sqrt(0.3 + r * r); }
};

struct LayerStats
{
  int Pixels = 0, WithLayers = 0, Layers = 0, MaxLayers = 0, Grazing = 0, NoGradient = 0;
  double WorstDepth = 0, WorstRGBA = 0;
  double WorstDepthNet = 0; ///< beyond the float's rounding
};

/// Renders `values` (opacity per value by `opacity`) and checks `n` pixels
/// that see the mesh (the centre, then seeded ones, alternately with and
/// without a layer in the render) against the composition of the reference's
/// layers: Depth to 1e-9 of the diagonal plus the float's rounding, RGBA to
/// 1e-6 (the normal through central differences is good to ~1e-9; the
/// float output adds 6e-8).
LayerStats CheckAgainstReference(const CurvedScene& sc, const std::vector<double>& values,
  const std::vector<std::array<double, 2>>& opacity, int w, int h, int n, uint64_t seed)
{
  LayerStats st;
  const Material mat;
  auto prop = IsoProperty(sc.Range[0], sc.Range[1], opacity, values, mat);
  auto rc = MakeCaster(sc.Grid, sc.Camera, prop, w, h);
  rc->SetBlendModeToIsoSurface();
  rc->ComputeDepthOn();
  double seconds = 0;
  const Image img = cqtest::Render(rc, &seconds);
  const std::vector<double> depth = GetDepth(rc);
  if (img.RGBA.empty() || depth.size() != static_cast<size_t>(w) * h)
  {
    ADD_FAILURE() << "no image";
    return st;
  }
  std::vector<double> levels = values;
  std::sort(levels.begin(), levels.end());
  const Vec3 toLight = -CameraForward(sc.Camera);
  // Half the pixels where the render has a layer, half where it has none
  // (seeded; the reference then says whether either is right).
  std::vector<int> layered, empty;
  for (int p = 0; p < w * h; ++p)
  {
    (img.RGBA[4 * static_cast<size_t>(p) + 3] > 0 ? layered : empty).push_back(p);
  }
  Rng rng(seed);
  auto shuffle = [&](std::vector<int>& v)
  {
    for (size_t k = v.size(); k > 1; --k)
    {
      std::swap(v[k - 1], v[static_cast<size_t>(rng.Uniform() * k)]);
    }
  };
  shuffle(layered);
  shuffle(empty);
  std::vector<int> order = { (h / 2) * w + w / 2 }; // the centre: through every shell
  for (size_t k = 0; k < std::max(layered.size(), empty.size()); ++k)
  {
    if (k < layered.size())
    {
      order.push_back(layered[k]);
    }
    if (k < empty.size())
    {
      order.push_back(empty[k]);
    }
  }
  const auto t0 = Clock::now();
  for (size_t q = 0; q < order.size() && st.Pixels < n; ++q)
  {
    const int i = order[q] % w, j = order[q] / w;
    double o[3], d[3];
    cqref::MarchReference::PixelRay(sc.Camera, w, h, i, j, o, d);
    const RefRay ray = sc.Ref.Crossings(o, d, levels);
    if (!ray.Ok)
    {
      ADD_FAILURE() << "the reference failed on pixel " << i << ", " << j;
      continue;
    }
    if (!ray.Hits)
    {
      continue; // only rays through the mesh are worth the time
    }
    if (ray.Grazing)
    {
      ++st.Grazing;
      continue;
    }
    bool gradOk = true;
    for (const RefLayer& L : ray.Layers)
    {
      gradOk = gradOk && L.GradOk;
    }
    if (!gradOk)
    {
      ++st.NoGradient; // a crossing within 1e-5 of the diagonal of a face
      continue;
    }
    ++st.Pixels;
    st.Layers += static_cast<int>(ray.Layers.size());
    st.MaxLayers = std::max(st.MaxLayers, static_cast<int>(ray.Layers.size()));
    st.WithLayers += ray.Layers.empty() ? 0 : 1;
    double rgba[4], dref;
    Compose(ray, prop, cq::Normalized(Vec3(d[0], d[1], d[2])), toLight, mat, rgba, dref);
    const size_t p = static_cast<size_t>(j) * w + i;
    if (dref < 0)
    {
      EXPECT_EQ(depth[p], -1) << "pixel " << i << ", " << j;
    }
    else
    {
      const double dd = std::fabs(depth[p] - dref);
      st.WorstDepth = std::max(st.WorstDepth, dd / sc.Ref.Diagonal);
      st.WorstDepthNet =
        std::max(st.WorstDepthNet, std::max(0.0, dd - kFloatRounding * dref) / sc.Ref.Diagonal);
      EXPECT_LE(dd, 1e-9 * sc.Ref.Diagonal + kFloatRounding * dref)
        << "pixel " << i << ", " << j << ": " << depth[p] << " vs " << dref;
    }
    for (int c = 0; c < 4; ++c)
    {
      const double e = std::fabs(img.At(i, j, c) - rgba[c]);
      st.WorstRGBA = std::max(st.WorstRGBA, e);
      EXPECT_LE(e, 1e-6) << "pixel " << i << ", " << j << " channel " << c << ": "
                         << img.At(i, j, c) << " vs " << rgba[c] << " (" << ray.Layers.size()
                         << " reference layers)";
    }
  }
  std::printf("[ iso reference ] %zu values in [%.4g, %.4g]: render %.3f s, reference %.2f s; %d "
              "pixels (%d with "
              "layers, %d layers), %d grazing and %d near faces left out; worst depth %.2e of the "
              "diagonal (%.2e beyond the float's rounding), worst RGBA %.2e\n",
    values.size(), sc.Range[0], sc.Range[1], seconds, Seconds(t0), st.Pixels, st.WithLayers,
    st.Layers, st.Grazing, st.NoGradient, st.WorstDepth, st.WorstDepthNet, st.WorstRGBA);
  EXPECT_EQ(st.Pixels, n) << "too few pixels could be checked";
  return st;
}

// One opaque value: the first crossing's depth and the shading of its
// normal (specular 0: the colour is base (ka + kd max(0, n.l)), so a normal
// error e moves it by at most ~kd e).
TEST(IsoSurface, CurvedMeshFirstCrossingAndNormal)
{
  const CurvedScene sc;
  ASSERT_TRUE(sc.Ok);
  const LayerStats st = CheckAgainstReference(
    sc, { sc.Level(0.75) }, { { { sc.Range[0], 1.0 } }, { { sc.Range[1], 1.0 } } }, 40, 36, 30, 11);
  EXPECT_GE(st.WithLayers, 12) << "too few pixels see the surface";
  EXPECT_LT(st.WithLayers, st.Pixels) << "some chosen rays should miss the surface";
}

// Three nested values of opacity 0.35, 0.5 and 0.25 (the opacity function
// interpolates between them): every crossing a layer, "over" composited.
TEST(IsoSurface, NestedShellsComposeOver)
{
  const CurvedScene sc;
  ASSERT_TRUE(sc.Ok);
  const std::vector<double> values = { sc.Level(0.9), sc.Level(0.4), sc.Level(0.65) };
  const LayerStats st = CheckAgainstReference(sc, values,
    { { { sc.Range[0], 0.2 } }, { { values[1], 0.35 } }, { { values[2], 0.5 } },
      { { values[0], 0.25 } }, { { sc.Range[1], 0.1 } } },
    40, 36, 30, 12);
  EXPECT_EQ(st.MaxLayers, 6) << "no ray through all three shells (the centre pixel's should be)";
  EXPECT_GE(st.Layers, 2 * st.WithLayers) << "the shells are not nested along most rays";
}

//==============================================================================
// 4. Bad settings
//==============================================================================
TEST(IsoSurface, BadSettingsAreReportedAndRecovered)
{
  const CubeMesh m = SphereMesh();
  const double level = kRadius * kRadius;
  auto prop = IsoProperty(0, 4, { { { 0.0, 1.0 } }, { { 4.0, 1.0 } } }, { level });
  auto cam = MakeCamera(kCentre + Vec3(2.1, -3.0, 1.6), kCentre, Vec3(0, 0, 1), 32);
  auto rc = MakeCaster(m.Grid, cam, prop, 16, 16);
  rc->SetBlendModeToIsoSurface();
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  vtkNew<cqtest::MessageObserver> execMsg; // the executive's "returned failure"
  execMsg->Watch(rc->GetExecutive());
  auto values = [&](const std::vector<double>& v)
  {
    prop->GetIsoSurfaceValues()->SetNumberOfContours(0);
    for (size_t k = 0; k < v.size(); ++k)
    {
      prop->GetIsoSurfaceValues()->SetValue(static_cast<int>(k), v[k]);
    }
  };
  auto expectGood = [&](const std::string& after)
  {
    values({ level });
    rc->SetBlendModeToIsoSurface();
    rc->SetMethodToExact();
    msg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << "after " << after << ": " << msg->LastError;
    EXPECT_EQ(msg->Warnings, 0) << "after " << after << ": " << msg->LastWarning;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 256) << "after " << after;
    EXPECT_GT(MaxAlpha(Grab(rc)), 0.99) << "after " << after;
  };
  auto expectError = [&](const std::string& what, const std::string& says)
  {
    msg->Clear();
    execMsg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 1) << what << ": " << msg->LastError;
    EXPECT_TRUE(cqtest::Contains(msg->LastError, says))
      << what << ": the error does not say '" << says << "': " << msg->LastError;
    EXPECT_TRUE(cqtest::Contains(execMsg->LastError, "returned failure"))
      << what << ": " << execMsg->LastError;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0) << what << ": output not empty";
    std::printf(
      "[ iso bad setting: %s ] %s\n", what.c_str(), cqtest::MessageText(msg->LastError).c_str());
    expectGood(what);
  };

  expectGood("the first update");
  values({});
  expectError("no iso values", "needs iso values");
  values({ level, std::numeric_limits<double>::quiet_NaN() });
  expectError("a NaN iso value", "not a number");
  rc->SetBlendMode(4);
  expectError("ADDITIVE_BLEND", "BlendMode 4");
  rc->SetBlendMode(6);
  expectError("SLICE_BLEND", "BlendMode 6");
  rc->SetMethodToPaper();
  expectError("ISOSURFACE_BLEND with PAPER", "needs Method EXACT");

  // A value outside the field's range (f >= 0): one warning, the render goes
  // on, and the image is the one without it, bit for bit.
  expectGood("the errors");
  std::vector<float> only;
  {
    vtkFloatArray* a =
      vtkFloatArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("RGBA"));
    ASSERT_NE(a, nullptr);
    only.assign(a->GetPointer(0), a->GetPointer(0) + 4 * a->GetNumberOfTuples());
  }
  values({ -0.5, level });
  msg->Clear();
  rc->Update();
  EXPECT_EQ(msg->Errors, 0) << msg->LastError;
  EXPECT_EQ(msg->Warnings, 1) << msg->LastWarning;
  EXPECT_TRUE(cqtest::Contains(msg->LastWarning, "outside the field's range")) << msg->LastWarning;
  std::printf("[ iso warning ] %s\n", cqtest::MessageText(msg->LastWarning).c_str());
  vtkFloatArray* a = vtkFloatArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("RGBA"));
  ASSERT_NE(a, nullptr);
  ASSERT_EQ(static_cast<size_t>(4 * a->GetNumberOfTuples()), only.size());
  EXPECT_EQ(std::memcmp(a->GetPointer(0), only.data(), only.size() * sizeof(float)), 0)
    << "a value outside the range changed the image";
  // It alone: a warning and an empty image.
  values({ 9.5 });
  msg->Clear();
  rc->Update();
  EXPECT_EQ(msg->Errors, 0) << msg->LastError;
  EXPECT_EQ(msg->Warnings, 1) << msg->LastWarning;
  EXPECT_EQ(MaxAlpha(Grab(rc)), 0);
  expectGood("the warnings");
}

//==============================================================================
// 5. Threads
//==============================================================================
TEST(IsoSurface, SameBitsWithOneAndTwoThreads)
{
  if (std::string(vtkSMPTools::GetBackend()) == "Sequential")
  {
    GTEST_SKIP() << "vtkSMPTools' Sequential backend runs one thread: nothing to compare";
  }
  const CurvedScene sc;
  const std::vector<double> values = { sc.Level(0.4), sc.Level(0.65), sc.Level(0.9) };
  auto prop = IsoProperty(
    sc.Range[0], sc.Range[1], { { { sc.Range[0], 0.3 } }, { { sc.Range[1], 0.6 } } }, values);
  std::vector<float> bits[2], depth[2];
  int threads[2] = { 0, 0 };
  for (int t = 0; t < 2; ++t)
  {
    auto rc = MakeCaster(sc.Grid, sc.Camera, prop, 64, 56);
    rc->SetBlendModeToIsoSurface();
    rc->ComputeDepthOn();
    vtkSMPTools::LocalScope(vtkSMPTools::Config{ t + 1 },
      [&]()
      {
        threads[t] = vtkSMPTools::GetEstimatedNumberOfThreads();
        rc->Update();
      });
    vtkPointData* pd = rc->GetOutput()->GetPointData();
    vtkFloatArray* a = vtkFloatArray::SafeDownCast(pd->GetArray("RGBA"));
    vtkFloatArray* d = vtkFloatArray::SafeDownCast(pd->GetArray("Depth"));
    ASSERT_NE(a, nullptr);
    ASSERT_NE(d, nullptr);
    bits[t].assign(a->GetPointer(0), a->GetPointer(0) + 4 * a->GetNumberOfTuples());
    depth[t].assign(d->GetPointer(0), d->GetPointer(0) + d->GetNumberOfTuples());
  }
  EXPECT_EQ(threads[0], 1);
  EXPECT_EQ(threads[1], 2);
  ASSERT_EQ(bits[0].size(), bits[1].size());
  EXPECT_EQ(std::memcmp(bits[0].data(), bits[1].data(), bits[0].size() * sizeof(float)), 0)
    << "RGBA differs between 1 and 2 threads";
  EXPECT_EQ(std::memcmp(depth[0].data(), depth[1].data(), depth[0].size() * sizeof(float)), 0)
    << "Depth differs between 1 and 2 threads";
  EXPECT_GT(*std::max_element(bits[0].begin(), bits[0].end()), 0.3f);
  std::printf("[ iso threads ] backend %s, %d vs %d threads: bits %s\n", vtkSMPTools::GetBackend(),
    threads[0], threads[1], bits[0] == bits[1] && depth[0] == depth[1] ? "identical" : "DIFFER");
}

//==============================================================================
// 6. Leave out
//==============================================================================

/// The chord [s0, s1] of a straight tetrahedron along a unit ray (s >= 0):
/// its barycentric weights are affine in s.
bool TetChord(const std::array<Vec3, 4>& t, const cq::Ray& r, double& s0, double& s1)
{
  const Vec3 a = t[1] - t[0], b = t[2] - t[0], c = t[3] - t[0];
  const double det = cq::Det3(a, b, c);
  const Vec3 o = r.Origin - t[0];
  const Vec3 d = r.Direction;
  const double u0 = cq::Det3(o, b, c) / det, v0 = cq::Det3(a, o, c) / det,
               w0 = cq::Det3(a, b, o) / det;
  const double u1 = cq::Det3(d, b, c) / det, v1 = cq::Det3(a, d, c) / det,
               w1 = cq::Det3(a, b, d) / det;
  const double A[4] = { 1 - u0 - v0 - w0, u0, v0, w0 };
  const double B[4] = { -u1 - v1 - w1, u1, v1, w1 };
  s0 = 0;
  s1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k)
  {
    if (B[k] == 0)
    {
      if (A[k] < 0)
      {
        return false;
      }
      continue;
    }
    const double s = -A[k] / B[k];
    if (B[k] > 0)
    {
      s0 = std::max(s0, s); // the weight grows: it is >= 0 from s on
    }
    else
    {
      s1 = std::min(s1, s);
    }
  }
  return s1 > s0;
}

// On the sphere mesh, per pixel, the exact chords of its straight elements:
// a ray visits every element it crosses when the layer lets light through
// (opacity 0.1) and only those up to the first crossing when it is opaque;
// the skipped segments are at least those of elements whose Bezier
// coefficients (which bound the field) all miss the value, and at most those
// whose exact field along the chord does.
TEST(IsoSurface, LeaveOut)
{
  const CubeMesh m = SphereMesh();
  const double level = kRadius * kRadius;
  auto cam = MakeCamera(kCentre + Vec3(2.1, -3.0, 1.6), kCentre, Vec3(0, 0, 1), 32);
  const int w = 40, h = 36;
  // The elements' coefficient bounds, from the nodal values (b_ij = 2 f_ij -
  // (f_i + f_j) / 2 on the edges).
  vtkDataArray* f = m.Grid->GetPointData()->GetScalars();
  std::vector<bool> hullMisses;
  for (vtkIdType c = 0; c < m.Grid->GetNumberOfCells(); ++c)
  {
    vtkNew<vtkIdList> ids;
    m.Grid->GetCellPoints(c, ids);
    const int edges[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < 10; ++k)
    {
      double v = f->GetTuple1(ids->GetId(k));
      if (k >= 4)
      {
        v = 2 * v -
          0.5 *
            (f->GetTuple1(ids->GetId(edges[k - 4][0])) + f->GetTuple1(ids->GetId(edges[k - 4][1])));
      }
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    hullMisses.push_back(level < lo || level > hi);
  }
  // Expected counts per render from the chords.
  const ContractRays rays(cam, w, h);
  const double diag = Diagonal(m.Grid);
  long long visitAll = 0, visitOpaque = 0, skipLoAll = 0, skipHiAll = 0, skipLoOpaque = 0,
            skipHiOpaque = 0;
  std::vector<int> countAll(w * h, 0), countOpaque(w * h, 0);
  std::vector<bool> ambiguous(w * h, false);
  for (int j = 0; j < h; ++j)
  {
    for (int i = 0; i < w; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      const Vec3 oc = r.Origin - kCentre;
      const double b = cq::Dot(r.Direction, oc);
      const double disc = b * b - (cq::Dot(oc, oc) - level);
      const double sHit = disc > 0 ? -b - std::sqrt(disc) : 1e300;
      const int p = j * w + i;
      for (size_t e = 0; e < m.Tets.size(); ++e)
      {
        double s0, s1;
        if (!TetChord(m.Tets[e], r, s0, s1))
        {
          continue;
        }
        // Chords that are almost points (a ray through an edge or a corner)
        // may or may not be a segment; so may one ending at the crossing.
        if (s1 - s0 < 1e-6 * diag || std::fabs(s0 - sHit) < 1e-9 * diag ||
          std::fabs(s1 - sHit) < 1e-9 * diag)
        {
          ambiguous[p] = true;
        }
        // The exact range of |o + s d - c0|^2 over the chord.
        const double sm = std::min(std::max(-b, s0), s1);
        auto g = [&](double s) { return cq::Dot(oc + s * r.Direction, oc + s * r.Direction); };
        const double flo = g(sm), fhi = std::max(g(s0), g(s1));
        const bool exactMisses = level < flo || level > fhi;
        ++countAll[p];
        skipLoAll += hullMisses[e];
        skipHiAll += exactMisses;
        if (s0 < sHit)
        {
          ++countOpaque[p];
          skipLoOpaque += hullMisses[e];
          skipHiOpaque += exactMisses;
        }
      }
      visitAll += countAll[p];
      visitOpaque += countOpaque[p];
    }
  }
  struct Run
  {
    long long Segments, Skipped;
    std::vector<int> Counts;
  };
  auto render = [&](double opacity)
  {
    auto prop = IsoProperty(0, 4, { { { 0.0, opacity } }, { { 4.0, opacity } } }, { level });
    auto rc = MakeCaster(m.Grid, cam, prop, w, h);
    rc->SetBlendModeToIsoSurface();
    rc->ComputeSegmentCountsOn();
    rc->Update();
    Run run{ rc->GetLastNumberOfSegments(), rc->GetLastNumberOfSkippedSegments(), {} };
    vtkIntArray* c =
      vtkIntArray::SafeDownCast(rc->GetOutput()->GetPointData()->GetArray("SegmentCount"));
    EXPECT_NE(c, nullptr);
    if (c)
    {
      run.Counts.assign(c->GetPointer(0), c->GetPointer(0) + c->GetNumberOfTuples());
    }
    return run;
  };
  const Run see = render(0.1), opaque = render(1.0);
  ASSERT_EQ(see.Counts.size(), static_cast<size_t>(w * h));
  ASSERT_EQ(opaque.Counts.size(), static_cast<size_t>(w * h));
  int checked = 0;
  long long sumSee = 0, sumOpaque = 0;
  for (int p = 0; p < w * h; ++p)
  {
    sumSee += see.Counts[p];
    sumOpaque += opaque.Counts[p];
    if (ambiguous[p])
    {
      continue;
    }
    ++checked;
    EXPECT_EQ(see.Counts[p], countAll[p]) << "pixel " << p % w << ", " << p / w << " (opacity 0.1)";
    EXPECT_EQ(opaque.Counts[p], countOpaque[p])
      << "pixel " << p % w << ", " << p / w << " (opaque)";
  }
  EXPECT_EQ(see.Segments, sumSee);
  EXPECT_EQ(opaque.Segments, sumOpaque);
  EXPECT_LT(opaque.Segments, see.Segments) << "an opaque layer did not end its rays";
  std::printf("[ iso leave out ] %d of %d pixels checked; segments %lld (opacity 0.1, chords %lld) "
              "vs %lld (opaque, chords %lld); skipped %lld in [%lld, %lld] and %lld in [%lld, "
              "%lld]\n",
    checked, w * h, see.Segments, visitAll, opaque.Segments, visitOpaque, see.Skipped, skipLoAll,
    skipHiAll, opaque.Skipped, skipLoOpaque, skipHiOpaque);
  EXPECT_GT(checked, 0.9 * w * h);
  // Totals over all pixels: the ambiguous ones move them by a few segments
  // at most, so the bounds get that slack (their count).
  const long long slack = std::count(ambiguous.begin(), ambiguous.end(), true) * 2;
  EXPECT_GE(see.Skipped, skipLoAll - slack);
  EXPECT_LE(see.Skipped, skipHiAll + slack);
  EXPECT_GE(opaque.Skipped, skipLoOpaque - slack);
  EXPECT_LE(opaque.Skipped, skipHiOpaque + slack);
  EXPECT_GT(skipLoAll, visitAll / 10) << "few elements miss the value: the bound shows little";
}

} // namespace
