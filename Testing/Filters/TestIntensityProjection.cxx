// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticRayCaster's intensity projections (BlendMode
// MAXIMUM_INTENSITY_BLEND, MINIMUM_INTENSITY_BLEND, AVERAGE_INTENSITY_BLEND):
// the pixel is the transfer function at f*, the largest, smallest or
// length-weighted mean field value along the ray's path in the mesh,
// premultiplied RGBA = (a c(f*), a), a = opacity(f*).
//
// Checked against closed forms on straight meshes (a quadratic field is
// exact there, its extremes along a ray those of a clipped parabola), against
// the independent reference cqref::MarchReference on a curved mesh with a
// non-polynomial field and on a real CalculiX file (its intervals and point
// location, with dense sampling, golden-section refinement and an adaptive
// integral written here), rays that miss or graze one element, bad settings,
// threads, and the segments MIP leaves out.
//
// Transfer functions are evaluated here from their nodes (piecewise linear,
// clamped), not through the kernel's tables, and rays come from the ray
// contract (ContractRays, cqref::MarchReference::PixelRay), not from the
// filter's camera code.
#include "cqMarchReference.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqTypes.h"

#include "vtkCamera.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPointData.h"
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
#include <string>
#include <vector>

namespace
{
using cqtest::ContractRays;
using cqtest::Image;
using cqtest::MakeCamera;
using cqtest::MakeCaster;
using cqtest::MakeProperty;
using cqtest::Render;
using cqtest::TFSpec;
using RC = vtkCurvedQuadraticRayCaster;

/// Half an ulp of the float "RGBA" output, relative: the output's rounding,
/// not the trace's error (3e-8 at 0.5, above MaximumError 1e-8 only).
constexpr double kFloatRounding = 0x1p-24;

const int kModes[] = { RC::MAXIMUM_INTENSITY_BLEND, RC::MINIMUM_INTENSITY_BLEND,
  RC::AVERAGE_INTENSITY_BLEND };

const char* ModeName(int mode)
{
  return mode == RC::MAXIMUM_INTENSITY_BLEND
    ? "MIP"
    : (mode == RC::MINIMUM_INTENSITY_BLEND ? "MinIP" : "average");
}

/// What a ray's path gives: the three statistics the modes read.
struct PathStats
{
  double Max = 0, Min = 0, Mean = 0;
  double Of(int mode) const
  {
    return mode == RC::MAXIMUM_INTENSITY_BLEND ? Max
                                               : (mode == RC::MINIMUM_INTENSITY_BLEND ? Min : Mean);
  }
};

//------------------------------------------------------------------------------
// Transfer functions from their nodes
//------------------------------------------------------------------------------

/// Column `col` of piecewise-linear nodes (x first), clamped outside.
template <size_t N>
double Pwl(const std::vector<std::array<double, N>>& nodes, int col, double f)
{
  if (f <= nodes.front()[0])
  {
    return nodes.front()[col];
  }
  for (size_t k = 1; k < nodes.size(); ++k)
  {
    if (f <= nodes[k][0])
    {
      const double u = (f - nodes[k - 1][0]) / (nodes[k][0] - nodes[k - 1][0]);
      return nodes[k - 1][col] + u * (nodes[k][col] - nodes[k - 1][col]);
    }
  }
  return nodes.back()[col];
}

/// The contract's pixel for the field value f: (a c(f), a).
void PixelOf(const TFSpec& s, double f, double rgba[4])
{
  const double a = std::min(1.0, std::max(0.0, Pwl(s.Opacity, 1, f)));
  for (int c = 0; c < 3; ++c)
  {
    rgba[c] = a * Pwl(s.Color, 1 + c, f);
  }
  rgba[3] = a;
}

/// The largest change of any RGBA channel per field unit: |d(a c)| <= |a'| +
/// |c'| (a, c in [0, 1]).
double Slope(const TFSpec& s)
{
  double a = 0, c = 0;
  for (size_t k = 1; k < s.Opacity.size(); ++k)
  {
    a = std::max(a,
      std::fabs((s.Opacity[k][1] - s.Opacity[k - 1][1]) / (s.Opacity[k][0] - s.Opacity[k - 1][0])));
  }
  for (size_t k = 1; k < s.Color.size(); ++k)
  {
    for (int j = 1; j <= 3; ++j)
    {
      c = std::max(
        c, std::fabs((s.Color[k][j] - s.Color[k - 1][j]) / (s.Color[k][0] - s.Color[k - 1][0])));
    }
  }
  return a + c;
}

/// Opacity from aLo to aHi over [lo, hi] (and a middle node, if mid), colour
/// from blue to orange.
TFSpec Ramp(double lo, double hi, double aLo = 0.1, double aHi = 0.9, bool mid = false)
{
  TFSpec s;
  s.Opacity = { { lo, aLo }, { hi, aHi } };
  if (mid)
  {
    s.Opacity.insert(s.Opacity.begin() + 1, { lo + 0.6 * (hi - lo), 0.25 });
  }
  s.Color = { { lo, 0.1, 0.2, 0.9 }, { hi, 1.0, 0.55, 0.1 } };
  s.Unit = 0.5; // not used by the projections
  return s;
}

//------------------------------------------------------------------------------
// Meshes and fields
//------------------------------------------------------------------------------

/// The box [-1/2, 1/2]^3 as n^3 cubes of straight VTK_QUADRATIC_TETRA (edge
/// nodes at the midpoints: the paper's twisted cubes, untwisted).
vtkSmartPointer<vtkUnstructuredGrid> Box(int n)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(n);
  src->SetTwistAngle(0.0);
  src->Update();
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  return g;
}

/// Replaces the point scalars with f at every point (a double array "f").
void SetField(vtkUnstructuredGrid* g, const std::function<double(const double*)>& f)
{
  vtkNew<vtkDoubleArray> a;
  a->SetName("f");
  a->SetNumberOfTuples(g->GetNumberOfPoints());
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    double p[3];
    g->GetPoint(i, p);
    a->SetValue(i, f(p));
  }
  g->GetPointData()->SetScalars(a);
}

/// f(x) = C + B.x + x^T M x (M symmetric): exact on straight quadratic elements.
struct QuadField
{
  double C = 0;
  double B[3] = { 0, 0, 0 };
  double M[3][3] = { { 0, 0, 0 }, { 0, 0, 0 }, { 0, 0, 0 } };

  double operator()(const double* x) const
  {
    double v = C;
    for (int i = 0; i < 3; ++i)
    {
      v += B[i] * x[i];
      for (int j = 0; j < 3; ++j)
      {
        v += x[i] * M[i][j] * x[j];
      }
    }
    return v;
  }
  /// f(o + s d) = a[0] + a[1] s + a[2] s^2.
  void AlongRay(const cq::Vec3& o, const cq::Vec3& d, double a[3]) const
  {
    const double op[3] = { o.x, o.y, o.z }, dp[3] = { d.x, d.y, d.z };
    a[0] = (*this)(op);
    a[1] = a[2] = 0;
    for (int i = 0; i < 3; ++i)
    {
      a[1] += B[i] * dp[i];
      for (int j = 0; j < 3; ++j)
      {
        a[1] += 2 * op[i] * M[i][j] * dp[j];
        a[2] += dp[i] * M[i][j] * dp[j];
      }
    }
  }
};

/// 0.1 + 0.3 x - 0.2 y + 0.8 z.
QuadField LinearField()
{
  QuadField f;
  f.C = 0.1;
  f.B[0] = 0.3;
  f.B[1] = -0.2;
  f.B[2] = 0.8;
  return f;
}

/// -(z - 1.2 x - 0.1)^2 + 0.5 y: along z a parabola with its vertex at
/// z = 1.2 x + 0.1, inside the box for x < 1/3 and clipped beyond.
QuadField ParabolaField()
{
  const double w[3] = { -1.2, 0, 1 }; // z - 1.2 x - 0.1 = w.x - 0.1
  QuadField f;
  f.C = -0.01;
  for (int i = 0; i < 3; ++i)
  {
    f.B[i] = 0.2 * w[i] + (i == 1 ? 0.5 : 0.0);
    for (int j = 0; j < 3; ++j)
    {
      f.M[i][j] = -w[i] * w[j];
    }
  }
  return f;
}

/// Max, min and mean of a0 + a1 s + a2 s^2 over [s0, s1]: the end values and
/// the vertex when it lies inside; the mean integrated in closed form.
PathStats ChordStats(const double a[3], double s0, double s1)
{
  auto g = [&](double s) { return a[0] + s * (a[1] + s * a[2]); };
  PathStats r;
  r.Max = std::max(g(s0), g(s1));
  r.Min = std::min(g(s0), g(s1));
  if (a[2] != 0)
  {
    const double sv = -a[1] / (2 * a[2]);
    if (sv > s0 && sv < s1)
    {
      r.Max = std::max(r.Max, g(sv));
      r.Min = std::min(r.Min, g(sv));
    }
  }
  r.Mean = a[0] + a[1] * 0.5 * (s0 + s1) + a[2] * (s0 * s0 + s0 * s1 + s1 * s1) / 3;
  return r;
}

/// Nodal range of the point scalars.
void FieldRange(vtkUnstructuredGrid* g, double range[2])
{
  g->GetPointData()->GetScalars()->GetRange(range, 0);
}

/// |got - want| against MaximumError plus the float output's rounding (and
/// `extra`, the reference's own error through the transfer function).
struct PixelCheck
{
  double Worst = 0; ///< max |got - want|
  int Failures = 0;
  std::string First;

  void Add(const Image& img, int i, int j, const double want[4], double e, double extra,
    const std::string& what)
  {
    for (int c = 0; c < 4; ++c)
    {
      const double got = img.At(i, j, c);
      const double d = std::fabs(got - want[c]);
      const double allowed = e + kFloatRounding * std::fabs(want[c]) + extra;
      this->Worst = std::max(this->Worst, d);
      if (!(d <= allowed))
      {
        if (this->Failures++ == 0)
        {
          char buf[256];
          std::snprintf(buf, sizeof buf, " pixel (%d, %d) channel %d: %.9g vs %.9g (allowed %.3g)",
            i, j, c, got, want[c], allowed);
          this->First = what + buf;
        }
      }
    }
  }
};

/// True when any channel of pixel (i, j) is not 0.
bool AnyNonZero(const Image& img, int i, int j)
{
  for (int c = 0; c < 4; ++c)
  {
    if (img.At(i, j, c) != 0)
    {
      return true;
    }
  }
  return false;
}

} // namespace

//==============================================================================
// 1. Closed form: straight box, a linear and a quadratic field. On straight
// elements the quadratic field is exact (the field along a segment is the
// parabola itself, no fit error), so every pixel is the transfer function at
// the clipped parabola's max, min or mean to round-off; it must be within
// MaximumError (1e-3, the default, and 1e-6) plus the float output's
// rounding. Rays that miss the box are 0 in every channel.
//==============================================================================
TEST(IntensityProjection, StraightBoxClosedForm)
{
  struct Field
  {
    const char* Name;
    QuadField F;
  } fields[] = { { "linear", LinearField() }, { "parabola", ParabolaField() } };
  struct View
  {
    const char* Name;
    vtkSmartPointer<vtkCamera> Camera;
    int W, H;
  };
  // Along -z, pixel centres off the lattice planes; an oblique parallel view
  // whose rays cross element faces at every angle; and a perspective camera
  // inside the box, whose rays start in an element (the path from s = 0).
  const View views[] = {
    { "along z",
      MakeCamera({ 0.013, -0.021, 3 }, { 0.013, -0.021, 0 }, { 0, 1, 0 }, 30, true, 0.62), 40, 36 },
    { "oblique",
      MakeCamera({ 2.1, 1.3, -1.1 }, { -0.02, 0.01, 0.03 }, { 0.2, 0, 1 }, 30, true, 0.95), 36,
      40 },
    { "inside", MakeCamera({ 0.05, -0.08, 0.1 }, { 0.3, 0.2, -0.4 }, { 0, 0, 1 }, 70), 32, 30 },
  };
  int vertexInside = 0, vertexClipped = 0;
  for (const Field& fd : fields)
  {
    auto g = Box(3);
    SetField(g, fd.F);
    double range[2];
    FieldRange(g, range);
    const TFSpec spec = Ramp(range[0], range[1]);
    auto prop = MakeProperty(spec);
    for (const View& v : views)
    {
      const ContractRays rays(v.Camera, v.W, v.H);
      for (double e : { 1e-3, 1e-6 })
      {
        double worst[3] = { 0, 0, 0 };
        for (int m = 0; m < 3; ++m)
        {
          const int mode = kModes[m];
          auto rc = MakeCaster(g, v.Camera, prop, v.W, v.H);
          rc->SetBlendMode(mode);
          rc->SetMaximumError(e);
          const Image img = Render(rc);
          PixelCheck check;
          int covered = 0, missed = 0, lit = 0;
          for (int j = 0; j < v.H; ++j)
          {
            for (int i = 0; i < v.W; ++i)
            {
              const cq::Ray r = rays.Pixel(i, j);
              double s0, s1;
              if (!cqtest::Slab(r, -0.5, 0.5, s0, s1))
              {
                ++missed;
                lit += AnyNonZero(img, i, j);
                continue;
              }
              ++covered;
              double a[3];
              fd.F.AlongRay(r.Origin, r.Direction, a);
              const PathStats st = ChordStats(a, s0, s1);
              if (mode == RC::MAXIMUM_INTENSITY_BLEND && fd.F.M[2][2] != 0 && a[2] != 0)
              {
                const double sv = -a[1] / (2 * a[2]);
                (sv > s0 && sv < s1 ? vertexInside : vertexClipped) += e == 1e-3;
              }
              double want[4];
              PixelOf(spec, st.Of(mode), want);
              check.Add(img, i, j, want, e, 0, std::string(fd.Name) + " " + v.Name);
            }
          }
          worst[m] = check.Worst;
          EXPECT_EQ(check.Failures, 0) << ModeName(mode) << " E = " << e << ": " << check.Failures
                                       << " values; first" << check.First;
          EXPECT_EQ(lit, 0) << ModeName(mode) << " " << fd.Name << " " << v.Name
                            << ": rays that miss the box must be 0";
          EXPECT_GT(covered, v.W * v.H / 3) << v.Name;
          // From inside every ray is in the box; the others must show misses too.
          EXPECT_EQ(missed > 0, std::string(v.Name) != "inside") << v.Name;
        }
        std::printf("[ closed form, %s field, %s, E = %.0e ] max |RGBA - exact|: MIP %.3g, "
                    "MinIP %.3g, average %.3g\n",
          fd.Name, v.Name, e, worst[0], worst[1], worst[2]);
      }
    }
  }
  // The parabola's maximum must be met both inside a chord and at its clipped end.
  std::printf("[ closed form ] parabola vertex inside the chord on %d rays, clipped on %d\n",
    vertexInside, vertexClipped);
  EXPECT_GT(vertexInside, 100);
  EXPECT_GT(vertexClipped, 100);
}

//==============================================================================
// The reference: cqref::MarchReference's element intervals along the ray and
// its point location and field (no code shared with the filters), with the
// max and min by dense sampling and golden-section refinement, and the mean
// by adaptive Simpson quadrature, all written here.
//==============================================================================
namespace
{
struct RefStats
{
  PathStats S;
  bool Hit = false, Ok = true;
  long long Evaluations = 0;
};

class RefRay
{
public:
  RefRay(const cqref::MarchReference& m, const double o[3], const double d[3])
    : M(m)
  {
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k)
    {
      this->O[k] = o[k];
      this->D[k] = d[k] / n; // Intervals' t is a distance along the unit direction
    }
  }

  /// `locationSamples`: the reference's interval search; `samples`: dense
  /// field samples along the whole path (shared out by length, >= 16 per
  /// interval); `tol`: the adaptive integral's absolute tolerance per unit
  /// length, `minDepth` its fewest halvings.
  RefStats Compute(int locationSamples, int samples, double tol, int minDepth)
  {
    this->MinDepth = minDepth;
    RefStats r;
    const std::vector<cqref::Interval> iv = this->M.Intervals(this->O, this->D, locationSamples);
    double total = 0;
    for (const cqref::Interval& v : iv)
    {
      total += std::max(0.0, v.T1 - v.T0);
    }
    if (!(total > 0))
    {
      return r;
    }
    r.Hit = true;
    r.S.Max = -HUGE_VAL;
    r.S.Min = HUGE_VAL;
    double integral = 0;
    this->Evaluations = 0;
    this->Ok = true;
    for (const cqref::Interval& v : iv)
    {
      const double t0 = v.T0, t1 = v.T1, len = t1 - t0;
      if (!(len > 0))
      {
        continue;
      }
      this->T0 = t0;
      this->T1 = t1;
      const int n = std::max(16, static_cast<int>(std::ceil(samples * len / total)));
      std::vector<double> f(n + 1);
      for (int k = 0; k <= n; ++k)
      {
        f[k] = this->F(t0 + len * k / n);
      }
      for (int k = 0; k <= n; ++k)
      {
        r.S.Max = std::max(r.S.Max, f[k]);
        r.S.Min = std::min(r.S.Min, f[k]);
      }
      for (int k = 1; k < n; ++k)
      {
        const double a = t0 + len * (k - 1) / n, b = t0 + len * (k + 1) / n;
        if (f[k] >= f[k - 1] && f[k] >= f[k + 1] && f[k] != f[k - 1])
        {
          r.S.Max = std::max(r.S.Max, this->Golden(a, b, +1, 1e-10 * len));
        }
        if (f[k] <= f[k - 1] && f[k] <= f[k + 1] && f[k] != f[k - 1])
        {
          r.S.Min = std::min(r.S.Min, this->Golden(a, b, -1, 1e-10 * len));
        }
      }
      const double fm = this->F(0.5 * (t0 + t1));
      integral +=
        this->Simpson(t0, t1, f[0], fm, f[n], len / 6 * (f[0] + 4 * fm + f[n]), tol * len, 0);
    }
    r.S.Mean = integral / total;
    r.Ok = this->Ok;
    r.Evaluations = this->Evaluations;
    return r;
  }

private:
  /// The field at distance t, inside the current interval: where a point on
  /// the mesh boundary rounds outside, it is nudged toward the middle (by
  /// 1e-13 of the interval, doubling: the field moves by |f'| x that).
  double F(double t)
  {
    ++this->Evaluations;
    const double mid = 0.5 * (this->T0 + this->T1);
    double step = 1e-13 * (this->T1 - this->T0);
    for (int k = 0; k < 30; ++k)
    {
      const double x[3] = { this->O[0] + t * this->D[0], this->O[1] + t * this->D[1],
        this->O[2] + t * this->D[2] };
      long long cell;
      double xi[3];
      if (this->M.Locate(x, cell, xi))
      {
        return this->M.Field(cell, xi);
      }
      t = t < mid ? std::min(mid, t + step) : std::max(mid, t - step);
      step *= 2;
    }
    this->Ok = false;
    return std::numeric_limits<double>::quiet_NaN();
  }

  /// Golden-section search for the extreme of sign * f on [a, b] (one
  /// extremum there: the dense samples bracket it), to a bracket of width tol.
  double Golden(double a, double b, int sign, double tol)
  {
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = sign * this->F(x1), f2 = sign * this->F(x2);
    while (b - a > tol)
    {
      if (f1 < f2)
      {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = sign * this->F(x2);
      }
      else
      {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = sign * this->F(x1);
      }
    }
    return sign * std::max(f1, f2);
  }

  /// Adaptive Simpson with Richardson's correction, at least MinDepth levels
  /// deep (so an unlucky first estimate cannot stop it), at most 40.
  double Simpson(
    double a, double b, double fa, double fm, double fb, double whole, double tol, int depth)
  {
    const double m = 0.5 * (a + b), lm = 0.5 * (a + m), rm = 0.5 * (m + b);
    const double flm = this->F(lm), frm = this->F(rm);
    const double left = (m - a) / 6 * (fa + 4 * flm + fm);
    const double right = (b - m) / 6 * (fm + 4 * frm + fb);
    const double delta = left + right - whole;
    if (depth >= 40 || (depth >= this->MinDepth && std::fabs(delta) <= 15 * tol))
    {
      return left + right + delta / 15;
    }
    return this->Simpson(a, m, fa, flm, fm, left, 0.5 * tol, depth + 1) +
      this->Simpson(m, b, fm, frm, fb, right, 0.5 * tol, depth + 1);
  }

  const cqref::MarchReference& M;
  double O[3], D[3];
  double T0 = 0, T1 = 0;
  int MinDepth = 4;
  long long Evaluations = 0;
  bool Ok = true;
};

/// The reference at two resolutions (the reference's 512 and 1024 location
/// samples, 2000 and 4000 dense samples, integral tolerance 1e-11 and 1e-12
/// per unit length on at least 2^4 and 2^6 panels per interval): the fine
/// result, and the largest difference of the three statistics between them,
/// the reference's own error estimate.
struct RefPixel
{
  RefStats Fine;
  double SelfDifference = 0;
};

RefPixel ReferencePixel(const cqref::MarchReference& m, vtkCamera* cam, int w, int h, int i, int j)
{
  double o[3], d[3];
  cqref::MarchReference::PixelRay(cam, w, h, i, j, o, d);
  RefRay ray(m, o, d);
  const RefStats coarse = ray.Compute(512, 2000, 1e-11, 4);
  RefPixel p;
  p.Fine = ray.Compute(1024, 4000, 1e-12, 6);
  if (coarse.Hit != p.Fine.Hit)
  {
    p.SelfDifference = HUGE_VAL;
  }
  else if (p.Fine.Hit)
  {
    p.SelfDifference = std::max({ std::fabs(coarse.S.Max - p.Fine.S.Max),
      std::fabs(coarse.S.Min - p.Fine.S.Min), std::fabs(coarse.S.Mean - p.Fine.S.Mean) });
  }
  p.Fine.Evaluations += coarse.Evaluations;
  p.Fine.Ok = p.Fine.Ok && coarse.Ok;
  return p;
}

bool BuildReference(
  cqref::MarchReference& m, vtkUnstructuredGrid* g, vtkDataArray* field, vtkVolumeProperty* prop)
{
  std::string err;
  cqref::Options opt;
  if (!m.Build(g, field, false, prop, opt, err))
  {
    ADD_FAILURE() << "reference: " << err;
    return false;
  }
  return true;
}

/// Seeded pixels of a w x h image whose ray the reference sees in the mesh
/// (`hits` of them) and that it sees miss (`misses`).
void ChoosePixels(const cqref::MarchReference& m, vtkCamera* cam, int w, int h, int hits,
  int misses, uint64_t seed, std::vector<int>& in, std::vector<int>& out)
{
  cqtest::Rng rng(seed);
  for (int tries = 0; tries < 100 * (hits + misses) &&
       (static_cast<int>(in.size()) < hits || static_cast<int>(out.size()) < misses);
       ++tries)
  {
    const int p = static_cast<int>(rng.Uniform() * w * h);
    if (std::find(in.begin(), in.end(), p) != in.end() ||
      std::find(out.begin(), out.end(), p) != out.end())
    {
      continue;
    }
    double o[3], d[3];
    cqref::MarchReference::PixelRay(cam, w, h, p % w, p / w, o, d);
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double& c : d)
    {
      c /= n;
    }
    const bool hit = !m.Intervals(o, d, 512).empty();
    std::vector<int>& list = hit ? in : out;
    if (static_cast<int>(list.size()) < (hit ? hits : misses))
    {
      list.push_back(p);
    }
  }
}

/// The smooth, curved box: Box(3) with every node moved by a non-polynomial
/// map (edges and faces become curved; the elements stay valid), and a
/// non-polynomial nodal field at the moved nodes.
vtkSmartPointer<vtkUnstructuredGrid> CurvedBox()
{
  auto g = cqtest::MapPoints(Box(3),
    [](const double* p, double* q)
    {
      q[0] = p[0] + 0.1 * std::sin(4 * p[1] + 0.5);
      q[1] = p[1] + 0.1 * std::sin(4 * p[2] - 0.3);
      q[2] = p[2] + 0.08 * std::cos(3.5 * p[0]);
    });
  SetField(g,
    [](const double* x) {
      return std::sin(2.1 * x[0] + 0.4) * std::cos(1.7 * x[1] - 0.2) + 0.6 * std::exp(0.8 * x[2]);
    });
  return g;
}

vtkSmartPointer<vtkCamera> CurvedBoxCamera()
{
  return MakeCamera({ 1.7, -2.1, 1.5 }, { 0.02, -0.01, 0.03 }, { 0, 0, 1 }, 30);
}
} // namespace

//==============================================================================
// 2. Curved mesh, non-polynomial field, against the reference on 30 pixels
// (24 seeded, 6 where the loosest and the tightest images differ most) at
// MaximumError 1e-2, 1e-4 and 1e-6. Allowed: E, plus the float output's
// rounding, plus the reference's own error (its self-difference between the
// two resolutions, <= 1e-9 asserted, ~1e-15 measured, in field units, times
// the transfer function's slope). Where the reference's error comes from:
// interval ends by bisection to 1e-14 of the diagonal, the field by Newton to
// round-off, golden-section brackets of 1e-10 of the interval (at a smooth
// extremum the value then errs by |f''| 1e-20), Simpson to 1e-12 per unit
// length; what it could miss, an extremum narrower than the dense spacing
// (1/2000 of the path), would show in the self-difference. Rays the
// reference sees miss must be 0.
//==============================================================================
TEST(IntensityProjection, CurvedMeshAgainstReference)
{
  auto g = CurvedBox();
  double range[2];
  FieldRange(g, range);
  const TFSpec spec = Ramp(range[0], range[1], 0.05, 0.95, true);
  auto prop = MakeProperty(spec);
  auto cam = CurvedBoxCamera();
  const int W = 48, H = 40;
  const double errors[] = { 1e-2, 1e-4, 1e-6 };
  Image images[3][3]; // [mode][error]
  for (int m = 0; m < 3; ++m)
  {
    for (int k = 0; k < 3; ++k)
    {
      auto rc = MakeCaster(g, cam, prop, W, H);
      rc->SetBlendMode(kModes[m]);
      rc->SetMaximumError(errors[k]);
      double seconds = 0;
      vtkNew<cqtest::MessageObserver> msg;
      msg->Watch(rc);
      images[m][k] = Render(rc, &seconds);
      ASSERT_EQ(msg->Errors, 0) << msg->LastError;
      std::printf("[ curved, %s, E = %.0e ] rendered in %.3f s (%lld segments, %lld skipped, %lld "
                  "field evaluations)\n",
        ModeName(kModes[m]), errors[k], seconds,
        static_cast<long long>(rc->GetLastNumberOfSegments()),
        static_cast<long long>(rc->GetLastNumberOfSkippedSegments()),
        static_cast<long long>(rc->GetLastNumberOfFieldEvaluations()));
    }
  }
  cqref::MarchReference ref;
  ASSERT_TRUE(BuildReference(ref, g, g->GetPointData()->GetScalars(), prop));
  std::vector<int> pixels, misses;
  ChoosePixels(ref, cam, W, H, 24, 3, 2024, pixels, misses);
  ASSERT_EQ(pixels.size(), 24u);
  ASSERT_EQ(misses.size(), 3u);
  {
    // Where accuracy matters most: the 6 pixels the loosest and tightest differ most.
    std::vector<std::pair<double, int>> diff;
    for (int p = 0; p < W * H; ++p)
    {
      double d = 0;
      for (int m = 0; m < 3; ++m)
      {
        for (int c = 0; c < 4; ++c)
        {
          d = std::max(d, std::fabs(images[m][0].RGBA[4 * p + c] - images[m][2].RGBA[4 * p + c]));
        }
      }
      if (std::find(pixels.begin(), pixels.end(), p) == pixels.end())
      {
        diff.push_back({ d, p });
      }
    }
    std::partial_sort(diff.begin(), diff.begin() + 6, diff.end(),
      [](const std::pair<double, int>& a, const std::pair<double, int>& b) { return a > b; });
    for (int k = 0; k < 6; ++k)
    {
      pixels.push_back(diff[k].second);
    }
  }
  const double slope = Slope(spec);
  const auto t0 = cqtest::Clock::now();
  double worstSelf = 0;
  long long evaluations = 0;
  PixelCheck checks[3][3];
  for (int p : pixels)
  {
    const int i = p % W, j = p / W;
    const RefPixel r = ReferencePixel(ref, cam, W, H, i, j);
    evaluations += r.Fine.Evaluations;
    ASSERT_TRUE(r.Fine.Hit) << "pixel " << i << ", " << j;
    EXPECT_TRUE(r.Fine.Ok) << "reference location failed at pixel " << i << ", " << j;
    // The reference's own error estimate, far below the tightest E's share.
    EXPECT_LE(r.SelfDifference, 1e-9) << "pixel " << i << ", " << j;
    worstSelf = std::max(worstSelf, r.SelfDifference);
    for (int m = 0; m < 3; ++m)
    {
      double want[4];
      PixelOf(spec, r.Fine.S.Of(kModes[m]), want);
      for (int k = 0; k < 3; ++k)
      {
        checks[m][k].Add(images[m][k], i, j, want, errors[k], slope * r.SelfDifference,
          std::string(ModeName(kModes[m])));
      }
    }
  }
  std::printf("[ curved ] reference at %zu pixels in %.2f s (%lld field evaluations), largest "
              "self-difference %.3g (field units)\n",
    pixels.size(), cqtest::Seconds(t0), evaluations, worstSelf);
  for (int m = 0; m < 3; ++m)
  {
    for (int k = 0; k < 3; ++k)
    {
      std::printf("[ curved, %s, E = %.0e ] max |RGBA - reference| = %.3g\n", ModeName(kModes[m]),
        errors[k], checks[m][k].Worst);
      EXPECT_EQ(checks[m][k].Failures, 0)
        << ModeName(kModes[m]) << " E = " << errors[k] << ": " << checks[m][k].First;
    }
    EXPECT_GT(cqtest::MaxAlpha(images[m][2]), 0.3) << ModeName(kModes[m]);
  }
  for (int p : misses)
  {
    for (int m = 0; m < 3; ++m)
    {
      EXPECT_FALSE(AnyNonZero(images[m][2], p % W, p / W))
        << ModeName(kModes[m]) << ": pixel " << p % W << ", " << p / W
        << " misses the mesh, it must be 0";
    }
  }
}

//==============================================================================
// 3. Rays that miss are 0; a ray that crosses one element only (grazing the
// box's corner) gives that element's extreme and mean. Straight elements,
// the parabola field (exact there): every element is clipped here by its
// four face planes, so which elements a ray crosses, and its chord in each,
// are known independently of the filter. Checked: the pixels whose ray
// crosses exactly one element (by more than 1e-9) and misses every other by
// more than 1e-6 (in distance along the ray), and the pixels whose ray
// misses every element by that margin (all four channels exactly 0).
//==============================================================================
namespace
{
struct Tet
{
  cq::Vec3 N[4]; ///< unit outward normals
  double D[4];   ///< inside: N.x <= D
};

std::vector<Tet> StraightTets(vtkUnstructuredGrid* g)
{
  static const int faces[4][3] = { { 0, 1, 3 }, { 1, 2, 3 }, { 2, 0, 3 }, { 0, 2, 1 } };
  std::vector<Tet> tets(static_cast<size_t>(g->GetNumberOfCells()));
  vtkNew<vtkIdList> ids;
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
      cq::Vec3 n =
        cq::Normalized(cq::Cross(x[faces[f][1]] - x[faces[f][0]], x[faces[f][2]] - x[faces[f][0]]));
      double d = cq::Dot(n, x[faces[f][0]]);
      if (cq::Dot(n, centre) > d) // outward, whatever the node order
      {
        n = -1.0 * n;
        d = -d;
      }
      tets[c].N[f] = n;
      tets[c].D[f] = d;
    }
  }
  return tets;
}

/// The ray's chord [s0, s1] in the tetrahedron (s >= 0); s1 - s0 < 0 is a miss.
void Chord(const Tet& t, const cq::Ray& r, double& s0, double& s1)
{
  s0 = 0;
  s1 = HUGE_VAL;
  for (int f = 0; f < 4; ++f)
  {
    const double nd = cq::Dot(t.N[f], r.Direction);
    const double room = t.D[f] - cq::Dot(t.N[f], r.Origin);
    if (nd > 0)
    {
      s1 = std::min(s1, room / nd);
    }
    else if (nd < 0)
    {
      s0 = std::max(s0, room / nd);
    }
    else if (room < 0)
    {
      s1 = -HUGE_VAL;
    }
  }
}
} // namespace

TEST(IntensityProjection, MissesAreZeroAndOneGrazedElementGivesItsExtreme)
{
  auto g = Box(2);
  const QuadField field = ParabolaField();
  SetField(g, field);
  double range[2];
  FieldRange(g, range);
  const TFSpec spec = Ramp(range[0], range[1]);
  auto prop = MakeProperty(spec);
  const std::vector<Tet> tets = StraightTets(g);
  // A parallel view 0.08 across of the corner (1/2, -1/2, 1/2), a vertex of
  // the box's outline from this side: about half the rays miss, the others
  // cut off pieces near the corner, of one element or a few.
  const int W = 32, H = 32;
  const cq::Vec3 corner(0.5, -0.5, 0.5);
  auto cam = MakeCamera(
    corner + 3.0 * cq::Normalized(cq::Vec3(0.3, 0.2, 1)), corner, { 0, 1, 0 }, 30, true, 0.08);
  const ContractRays rays(cam, W, H);
  for (int mode : kModes)
  {
    auto rc = MakeCaster(g, cam, prop, W, H);
    rc->SetBlendMode(mode);
    rc->SetMaximumError(1e-6);
    const Image img = Render(rc);
    PixelCheck check;
    int single = 0, misses = 0, lit = 0;
    double shortest = HUGE_VAL;
    for (int j = 0; j < H; ++j)
    {
      for (int i = 0; i < W; ++i)
      {
        const cq::Ray r = rays.Pixel(i, j);
        int crossed = 0, near = 0;
        double c0 = 0, c1 = 0;
        for (const Tet& t : tets)
        {
          double s0, s1;
          Chord(t, r, s0, s1);
          if (s1 - s0 > 1e-9)
          {
            ++crossed;
            c0 = s0;
            c1 = s1;
          }
          else if (s1 - s0 >= -1e-6)
          {
            ++near; // touches or nearly: either answer could be right
          }
        }
        if (near > 0)
        {
          continue;
        }
        if (crossed == 0)
        {
          ++misses;
          lit += AnyNonZero(img, i, j);
        }
        else if (crossed == 1)
        {
          ++single;
          shortest = std::min(shortest, c1 - c0);
          double a[3];
          field.AlongRay(r.Origin, r.Direction, a);
          double want[4];
          PixelOf(spec, ChordStats(a, c0, c1).Of(mode), want);
          check.Add(img, i, j, want, 1e-6, 0, ModeName(mode));
        }
      }
    }
    std::printf("[ graze, %s ] %d misses, %d rays in one element (shortest chord %.3g, element "
                "edge 0.5), max |RGBA - exact| %.3g\n",
      ModeName(mode), misses, single, shortest, check.Worst);
    EXPECT_EQ(lit, 0) << ModeName(mode) << ": rays that miss must be 0";
    EXPECT_EQ(check.Failures, 0) << check.First;
    EXPECT_GT(misses, 100);
    EXPECT_GT(single, 20);
    EXPECT_LT(shortest, 0.01) << "no ray grazes its element";
  }
}

//==============================================================================
// 4. Bad settings: the projections need Method EXACT. With PAPER or SAMPLED
// the update reports one error naming it, returns failure with an empty
// output, and the same filter renders on the next good update. Blend modes
// the filter does not have (vtkVolumeMapper's ADDITIVE_BLEND 4 and
// SLICE_BLEND 6, and junk) likewise.
//==============================================================================
TEST(IntensityProjection, BadSettingsAreReportedAndRecovered)
{
  auto g = CurvedBox();
  double range[2];
  FieldRange(g, range);
  auto prop = MakeProperty(Ramp(range[0], range[1]));
  auto rc = MakeCaster(g, CurvedBoxCamera(), prop, 16, 12);
  vtkNew<cqtest::MessageObserver> msg, exec; // the latter: the executive's "returned failure"
  msg->Watch(rc);
  exec->Watch(rc->GetExecutive());
  auto expectGood = [&](const std::string& after)
  {
    msg->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 0) << "after " << after << ": " << msg->LastError;
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 16 * 12) << "after " << after;
    EXPECT_GT(cqtest::MaxAlpha(cqtest::Grab(rc)), 0.1) << "after " << after;
  };
  auto expectError = [&](const std::string& what, const std::vector<std::string>& words)
  {
    msg->Clear();
    exec->Clear();
    rc->Update();
    EXPECT_EQ(msg->Errors, 1) << what << ": one error";
    EXPECT_TRUE(cqtest::Contains(exec->LastError, "returned failure")) << what;
    for (const std::string& w : words)
    {
      EXPECT_TRUE(cqtest::Contains(msg->LastError, w))
        << what << ": the error does not say '" << w << "': " << msg->LastError;
    }
    EXPECT_EQ(rc->GetOutput()->GetNumberOfPoints(), 0) << what << ": output not empty";
    std::printf(
      "[ bad setting: %s ] %s\n", what.c_str(), cqtest::MessageText(msg->LastError).c_str());
  };
  for (int mode : kModes)
  {
    rc->SetBlendMode(mode);
    rc->SetMethodToExact();
    expectGood(std::string(ModeName(mode)) + " EXACT");
    for (int method : { RC::PAPER, RC::SAMPLED })
    {
      rc->SetMethod(method);
      const std::string what =
        std::string(ModeName(mode)) + (method == RC::PAPER ? " with PAPER" : " with SAMPLED");
      expectError(what, { "BlendMode", "EXACT" });
      rc->SetMethodToExact();
      expectGood(what);
    }
  }
  for (int mode : { 4, 6, -1, 99 })
  {
    rc->SetBlendMode(mode);
    expectError("BlendMode " + std::to_string(mode), { "BlendMode", "not supported" });
    rc->SetBlendMode(RC::MAXIMUM_INTENSITY_BLEND);
    expectGood("BlendMode " + std::to_string(mode));
  }
}

//==============================================================================
// 5. Every pixel is computed alone: the same bits with 1 and 2 threads.
//==============================================================================
TEST(IntensityProjection, SameBitsWithOneAndTwoThreads)
{
  if (std::string(vtkSMPTools::GetBackend()) == "Sequential")
  {
    GTEST_SKIP() << "vtkSMPTools' Sequential backend runs one thread: nothing to compare";
  }
  auto g = CurvedBox();
  double range[2];
  FieldRange(g, range);
  auto prop = MakeProperty(Ramp(range[0], range[1], 0.05, 0.95, true));
  auto cam = CurvedBoxCamera();
  for (int mode : kModes)
  {
    std::vector<float> bits[2];
    int threads[2] = { 0, 0 };
    for (int t = 0; t < 2; ++t)
    {
      auto rc = MakeCaster(g, cam, prop, 64, 60);
      rc->SetBlendMode(mode);
      rc->SetMaximumError(1e-5);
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
    EXPECT_EQ(threads[0], 1);
    EXPECT_EQ(threads[1], 2);
    ASSERT_EQ(bits[0].size(), bits[1].size());
    EXPECT_EQ(std::memcmp(bits[0].data(), bits[1].data(), bits[0].size() * sizeof(float)), 0)
      << ModeName(mode) << ": 1 and 2 threads differ";
    EXPECT_GT(*std::max_element(bits[0].begin(), bits[0].end()), 0.3f);
    std::printf("[ threads, %s ] %s, %d vs %d threads: RGBA bits %s\n", ModeName(mode),
      vtkSMPTools::GetBackend(), threads[0], threads[1],
      bits[0] == bits[1] ? "identical" : "DIFFER");
  }
}

//==============================================================================
// 6. Leave out: a segment whose field bounds cannot beat the extreme so far
// is not fitted. Field z - 0.3 ((x - 0.1)^2 + (y + 0.15)^2) on the straight
// box, exact there: seen from +z it decreases along every ray, so for MIP
// every element below the first ones cannot beat what the ray met first,
// and from -z the same holds for MinIP. Those renders must skip segments
// and still equal the closed form (the max at the entry, the min at the
// exit) within MaximumError; seen the other way round, every segment holds
// a new extreme and fewer can be left out.
//==============================================================================
TEST(IntensityProjection, SegmentsThatCannotBeatTheExtremeAreSkipped)
{
  QuadField field;
  field.C = -0.3 * (0.1 * 0.1 + 0.15 * 0.15);
  field.B[0] = 0.3 * 2 * 0.1;
  field.B[1] = -0.3 * 2 * 0.15;
  field.B[2] = 1;
  field.M[0][0] = field.M[1][1] = -0.3;
  auto g = Box(4);
  SetField(g, field);
  double range[2];
  FieldRange(g, range);
  const TFSpec spec = Ramp(range[0], range[1]);
  auto prop = MakeProperty(spec);
  const int W = 40, H = 36;
  auto fromTop =
    MakeCamera({ 0.011, -0.017, 3 }, { 0.011, -0.017, 0 }, { 0, 1, 0 }, 30, true, 0.62);
  auto fromBelow =
    MakeCamera({ 0.011, -0.017, -3 }, { 0.011, -0.017, 0 }, { 0, 1, 0 }, 30, true, 0.62);
  struct Case
  {
    int Mode;
    vtkCamera* Favourable; ///< the extreme is met first
    vtkCamera* Other;
  } cases[] = { { RC::MAXIMUM_INTENSITY_BLEND, fromTop, fromBelow },
    { RC::MINIMUM_INTENSITY_BLEND, fromBelow, fromTop } };
  for (const Case& c : cases)
  {
    vtkIdType skipped[2] = { 0, 0 }, segments[2] = { 0, 0 };
    for (int k = 0; k < 2; ++k)
    {
      vtkCamera* cam = k == 0 ? c.Favourable : c.Other;
      auto rc = MakeCaster(g, cam, prop, W, H);
      rc->SetBlendMode(c.Mode);
      const Image img = Render(rc);
      skipped[k] = rc->GetLastNumberOfSkippedSegments();
      segments[k] = rc->GetLastNumberOfSegments();
      const ContractRays rays(cam, W, H);
      PixelCheck check;
      for (int j = 0; j < H; ++j)
      {
        for (int i = 0; i < W; ++i)
        {
          const cq::Ray r = rays.Pixel(i, j);
          double s0, s1;
          if (!cqtest::Slab(r, -0.5, 0.5, s0, s1))
          {
            continue;
          }
          double a[3];
          field.AlongRay(r.Origin, r.Direction, a);
          double want[4];
          PixelOf(spec, ChordStats(a, s0, s1).Of(c.Mode), want);
          check.Add(img, i, j, want, rc->GetMaximumError(), 0, ModeName(c.Mode));
        }
      }
      EXPECT_EQ(check.Failures, 0)
        << (k == 0 ? "favourable view: " : "other view: ") << check.First;
      std::printf("[ leave out, %s, %s view ] %lld of %lld segments skipped, max |RGBA - exact| "
                  "%.3g\n",
        ModeName(c.Mode), k == 0 ? "favourable" : "other", static_cast<long long>(skipped[k]),
        static_cast<long long>(segments[k]), check.Worst);
    }
    // The elements of the three cube layers behind the first (of four) are
    // at least 0.25 lower in z than the ray's entry, more than the quadratic
    // term can make up across one element (0.3 x 0.74 = 0.22 in the box): they
    // cannot beat the entry value, and hold about 3/4 of the segments.
    EXPECT_GT(skipped[0], segments[0] / 2) << ModeName(c.Mode);
    EXPECT_GT(skipped[0], skipped[1]) << ModeName(c.Mode);
  }
}

//==============================================================================
// 7. Real data: CalculiX's ball (2259 curved quadratic tetrahedra), the
// magnitude of the displacement "U" (asked for by name, VectorMode
// MAGNITUDE), MIP at 64 x 48 against the reference on 10 pixels the
// reference sees in the mesh (and 2 it sees miss), within MaximumError 1e-3.
// The reference gets the nodal magnitudes as a scalar array (the filter
// interpolates the nodal magnitudes too); its own error as in test 2, its
// self-difference asserted below 1e-9 of the largest |U|.
//==============================================================================
TEST(IntensityProjection, BallDisplacementMagnitudeMIP)
{
  const std::string path = cqtest::DataDir() + "/ball.2.vtu";
  CQ_REQUIRE_DATA(path);
  vtkSmartPointer<vtkUnstructuredGrid> g = cqtest::ReadGrid(path);
  ASSERT_TRUE(g);
  vtkDataArray* u = g->GetPointData()->GetArray("U");
  ASSERT_NE(u, nullptr) << "ball.2.vtu has no array U";
  ASSERT_EQ(u->GetNumberOfComponents(), 3);
  vtkNew<vtkDoubleArray> mag;
  mag->SetName("|U|");
  mag->SetNumberOfTuples(u->GetNumberOfTuples());
  for (vtkIdType i = 0; i < u->GetNumberOfTuples(); ++i)
  {
    double v[3];
    u->GetTuple(i, v);
    mag->SetValue(i, std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
  }
  double range[2];
  mag->GetRange(range, 0);
  ASSERT_GT(range[1], range[0]);
  const TFSpec spec = Ramp(range[0], range[1], 0.1, 0.95, true);
  auto prop = MakeProperty(spec);
  double b[6];
  g->GetBounds(b);
  const cq::Vec3 centre(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]));
  const double radius = 0.5 *
    std::sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) +
      (b[5] - b[4]) * (b[5] - b[4]));
  const cq::Vec3 dir = cq::Normalized(cq::Vec3(1, -1.3, 0.8));
  auto cam = MakeCamera(centre + (3.2 * radius) * dir, centre, { 0, 0, 1 }, 30);
  const int W = 64, H = 48;
  auto rc = MakeCaster(g, cam, prop, W, H);
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "U");
  rc->SetVectorMode(RC::MAGNITUDE);
  rc->SetBlendMode(RC::MAXIMUM_INTENSITY_BLEND);
  rc->SetMaximumError(1e-3);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  double seconds = 0;
  const Image img = Render(rc, &seconds);
  ASSERT_EQ(msg->Errors, 0) << msg->LastError;
  cqref::MarchReference ref;
  ASSERT_TRUE(BuildReference(ref, g, mag, prop));
  std::vector<int> pixels, misses;
  ChoosePixels(ref, cam, W, H, 10, 2, 77, pixels, misses);
  ASSERT_EQ(pixels.size(), 10u);
  ASSERT_EQ(misses.size(), 2u);
  const double slope = Slope(spec);
  PixelCheck check;
  double worstSelf = 0;
  const auto t0 = cqtest::Clock::now();
  for (int p : pixels)
  {
    const RefPixel r = ReferencePixel(ref, cam, W, H, p % W, p / W);
    ASSERT_TRUE(r.Fine.Hit);
    EXPECT_TRUE(r.Fine.Ok) << "reference location failed at pixel " << p;
    EXPECT_LE(r.SelfDifference, 1e-9 * range[1]) << "pixel " << p;
    worstSelf = std::max(worstSelf, r.SelfDifference);
    double want[4];
    PixelOf(spec, r.Fine.S.Max, want);
    check.Add(img, p % W, p / W, want, 1e-3, slope * r.SelfDifference, "ball MIP");
  }
  for (int p : misses)
  {
    EXPECT_FALSE(AnyNonZero(img, p % W, p / W)) << "pixel " << p << " misses the ball";
  }
  std::printf("[ ball, |U| MIP 64x48 ] rendered in %.3f s; reference at %zu pixels in %.2f s, "
              "self-difference %.3g (|U| range %.3g); max |RGBA - reference| %.3g\n",
    seconds, pixels.size(), cqtest::Seconds(t0), worstSelf, range[1] - range[0], check.Worst);
  EXPECT_EQ(check.Failures, 0) << check.First;
  EXPECT_GT(cqtest::MaxAlpha(img), 0.3);
}
