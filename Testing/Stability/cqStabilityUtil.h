// SPDX-License-Identifier: BSD-3-Clause
// Shared pieces of the stability suite: meshes whose geometry and
// field are known in closed form, the exact references computed from that
// closed form alone (never through the filters' ray or segment code), and the
// record each case leaves (stability.csv in CQ_TEST_OUTPUT_DIR and a
// "[ stability ]" line in the log).
//
// Geometry. Every mesh is the paper source's straight cubes [-1/2, 1/2]^3
// (5 tetrahedra per cube, nodes at the edge midpoints) with all nodes moved by
// a quadratic polynomial map X -> x. A quadratic element whose nodes sit on a
// quadratic map reproduces that map exactly, so the region covered is exactly
// the image of the cube and the element parameters are affine in X: a field
// F(X) quadratic in X is reproduced exactly by the nodal values F(X_node).
// The references then need only the inverse map X(x) (closed form) and the
// region's chord along a ray (closed form: planes and quadrics).
#ifndef cqStabilityUtil_h
#define cqStabilityUtil_h

#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "cqTypes.h"

#include "vtkCharArray.h"
#include "vtkDoubleArray.h"
#include "vtkIntArray.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <fcntl.h> // open; the CSV is appended by parallel test processes
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace cqstab
{
using cq::Vec3;
using cqtest::Image;
using Interval = std::array<double, 2>;
using Field = std::function<double(const Vec3&)>; ///< F(X) on the parent cube

//------------------------------------------------------------------------------
// Record
//------------------------------------------------------------------------------
/// Appends "suite,case,error,tolerance,seconds" to stability.csv and prints
/// the case to the log; asserts error <= tol and seconds < limit (the hang
/// guard, generous enough for AddressSanitizer).
inline void Record(const std::string& suite, const std::string& name, double error, double tol,
  double seconds, double limit)
{
  const std::string path = std::string(CQ_TEST_OUTPUT_DIR) + "/stability.csv";
  char line[512];
  std::snprintf(
    line, sizeof(line), "%s,%s,%.3e,%.1e,%.4f\n", suite.c_str(), name.c_str(), error, tol, seconds);
  // ctest -j runs the cases as parallel processes: the header goes in under an
  // exclusive lock when the file is empty, and each line is one append.
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
  if (fd >= 0)
  {
    ::flock(fd, LOCK_EX);
    struct stat st;
    std::string text = line;
    if (::fstat(fd, &st) == 0 && st.st_size == 0)
    {
      text = "suite,case,error,tolerance,seconds\n" + text;
    }
    const ssize_t written = ::write(fd, text.data(), text.size());
    EXPECT_EQ(written, static_cast<ssize_t>(text.size())) << path;
    ::flock(fd, LOCK_UN);
    ::close(fd);
  }
  std::printf("[ stability ] %s/%s: error %.3e (tol %.1e) in %.4f s\n", suite.c_str(), name.c_str(),
    error, tol, seconds);
  std::fflush(stdout);
  EXPECT_LE(error, tol) << suite << "/" << name;
  // limit: a hang guard (never a speed target), widened for sanitized builds.
  EXPECT_LT(seconds, limit * CQ_TIME_GUARD_SCALE) << suite << "/" << name << ": hang guard";
}

/// Number of NaN / Inf values in the RGBA image.
inline int NonFinite(const Image& img)
{
  int n = 0;
  for (double v : img.RGBA)
  {
    n += !std::isfinite(v);
  }
  return n;
}

//------------------------------------------------------------------------------
// Shapes: the region a mesh covers and the inverse of its map, in closed form.
//------------------------------------------------------------------------------
struct Shape
{
  virtual ~Shape() = default;
  /// World x -> parent X in [-1/2, 1/2]^3.
  virtual Vec3 Pre(const Vec3& x) const = 0;
  /// Parent X -> world x (the map the mesh nodes are moved by).
  virtual Vec3 Map(const Vec3& X) const = 0;
  /// The ray's parameter intervals (s >= 0, unit direction) inside the region, sorted.
  virtual void Intervals(const cq::Ray& r, std::vector<Interval>& out) const = 0;
  /// > 0 inside, < 0 outside, about the distance to the boundary (world units).
  virtual double Depth(const Vec3& x) const = 0;
};

/// x = Scale * phi(X) + Shift with phi_k(X) = X_k + A (1/4 - X_k^2): the cube
/// onto itself (scaled, shifted), outer faces flat, the tetrahedra's diagonal
/// faces curved for A != 0 (phi' = 1 - 2 A X_k in [1 - A, 1 + A], A < 1).
struct CubeShape : Shape
{
  double A = 0, Scale = 1;
  Vec3 Shift;
  CubeShape(double a = 0, double scale = 1, const Vec3& shift = Vec3())
    : A(a)
    , Scale(scale)
    , Shift(shift)
  {
  }
  Vec3 Map(const Vec3& X) const override
  {
    Vec3 x;
    for (int k = 0; k < 3; ++k)
    {
      x[k] = this->Scale * (X[k] + this->A * (0.25 - X[k] * X[k])) + this->Shift[k];
    }
    return x;
  }
  Vec3 Pre(const Vec3& x) const override
  {
    Vec3 X;
    for (int k = 0; k < 3; ++k)
    {
      // A X^2 - X + (y - A/4) = 0, the root in [-1/2, 1/2] in the stable form.
      const double y = (x[k] - this->Shift[k]) / this->Scale - 0.25 * this->A;
      X[k] = 2 * y / (1 + std::sqrt(std::max(0.0, 1 - 4 * this->A * y)));
    }
    return X;
  }
  void Intervals(const cq::Ray& r, std::vector<Interval>& out) const override
  {
    out.clear();
    const double h = 0.5 * this->Scale;
    double s0, s1;
    if (cqtest::BoxChord(r, this->Shift - Vec3(h, h, h), this->Shift + Vec3(h, h, h), s0, s1))
    {
      out.push_back({ s0, s1 });
    }
  }
  double Depth(const Vec3& x) const override
  {
    double d = HUGE_VAL;
    for (int k = 0; k < 3; ++k)
    {
      d = std::min(d, 0.5 * this->Scale - std::fabs(x[k] - this->Shift[k]));
    }
    return d;
  }
};

/// A bent boundary layer: x = X, y = Y, z = T Z + C (X - X0)^2. Thickness T
/// over an in-plane size 1 (cubes of edge 1/n: aspect ratio ~ 1 / (n T)); the
/// faces z = C (x - X0)^2 +- T/2 are parabolic cylinders.
struct LayerShape : Shape
{
  double T = 1, C = 0, X0 = 0;
  LayerShape(double t, double c, double x0)
    : T(t)
    , C(c)
    , X0(x0)
  {
  }
  Vec3 Map(const Vec3& X) const override
  {
    const double u = X.x - this->X0;
    return Vec3(X.x, X.y, this->T * X.z + this->C * u * u);
  }
  Vec3 Pre(const Vec3& x) const override
  {
    const double u = x.x - this->X0;
    return Vec3(x.x, x.y, (x.z - this->C * u * u) / this->T);
  }
  /// g(s) - level = q2 s^2 + q1 s + q0 for g = z - C (x - X0)^2 along the ray.
  void Quadratic(const cq::Ray& r, double level, double q[3]) const
  {
    const double u = r.Origin.x - this->X0, dx = r.Direction.x;
    q[2] = -this->C * dx * dx;
    q[1] = r.Direction.z - 2 * this->C * u * dx;
    q[0] = (r.Origin.z - level) - this->C * u * u;
  }
  void Intervals(const cq::Ray& r, std::vector<Interval>& out) const override
  {
    out.clear();
    double s0, s1;
    const double big = 1e300;
    if (!cqtest::BoxChord(r, Vec3(-0.5, -0.5, -big), Vec3(0.5, 0.5, big), s0, s1))
    {
      return;
    }
    std::vector<double> cuts = { s0, s1 };
    for (double level : { -0.5 * this->T, 0.5 * this->T })
    {
      double q[3];
      this->Quadratic(r, level, q);
      for (double s : Roots(q))
      {
        if (s > s0 && s < s1)
        {
          cuts.push_back(s);
        }
      }
    }
    std::sort(cuts.begin(), cuts.end());
    for (size_t k = 0; k + 1 < cuts.size(); ++k)
    {
      const double m = 0.5 * (cuts[k] + cuts[k + 1]);
      if (cuts[k + 1] > cuts[k] && this->Depth(r.Origin + m * r.Direction) > 0)
      {
        if (!out.empty() && out.back()[1] == cuts[k])
        {
          out.back()[1] = cuts[k + 1];
        }
        else
        {
          out.push_back({ cuts[k], cuts[k + 1] });
        }
      }
    }
  }
  double Depth(const Vec3& x) const override
  {
    const double u = x.x - this->X0;
    const double g = x.z - this->C * u * u;
    const double slope = 2 * this->C * u;
    return std::min(std::min(0.5 - std::fabs(x.x), 0.5 - std::fabs(x.y)),
      (0.5 * this->T - std::fabs(g)) / std::sqrt(1 + slope * slope));
  }
  /// Real roots of q2 s^2 + q1 s + q0 (stable formula; q2 may be 0).
  static std::vector<double> Roots(const double q[3])
  {
    std::vector<double> r;
    if (q[2] == 0)
    {
      if (q[1] != 0)
      {
        r.push_back(-q[0] / q[1]);
      }
      return r;
    }
    const double disc = q[1] * q[1] - 4 * q[2] * q[0];
    if (disc < 0)
    {
      return r;
    }
    const double w = -0.5 * (q[1] + std::copysign(std::sqrt(disc), q[1]));
    if (w != 0)
    {
      r.push_back(w / q[2]);
      r.push_back(q[0] / w);
    }
    else
    {
      r.push_back(0);
    }
    return r;
  }
};

/// A straight tetrahedron (corners P[0..3], positively oriented) whose field
/// is given in world coordinates: Map and Pre are the identity.
struct TetShape : Shape
{
  Vec3 P[4];
  Vec3 Map(const Vec3& X) const override { return X; }
  Vec3 Pre(const Vec3& x) const override { return x; }
  /// Outward normal n and offset d of face k (inside: n.x <= d).
  void Plane(int k, Vec3& n, double& d) const
  {
    const Vec3& a = this->P[cq::kTetFace[k][0]];
    n = cq::Cross(this->P[cq::kTetFace[k][1]] - a, this->P[cq::kTetFace[k][2]] - a);
    n = cq::Normalized(n);
    d = cq::Dot(n, a);
  }
  void Intervals(const cq::Ray& r, std::vector<Interval>& out) const override
  {
    out.clear();
    double s0 = 0, s1 = HUGE_VAL;
    for (int k = 0; k < 4; ++k)
    {
      Vec3 n;
      double d;
      this->Plane(k, n, d);
      const double nd = cq::Dot(n, r.Direction), no = d - cq::Dot(n, r.Origin);
      if (nd == 0)
      {
        s1 = no < 0 ? -1 : s1;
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
      out.push_back({ s0, s1 });
    }
  }
  double Depth(const Vec3& x) const override
  {
    double m = HUGE_VAL;
    for (int k = 0; k < 4; ++k)
    {
      Vec3 n;
      double d;
      this->Plane(k, n, d);
      m = std::min(m, d - cq::Dot(n, x));
    }
    return m;
  }
};

//------------------------------------------------------------------------------
// Meshes
//------------------------------------------------------------------------------
/// One VTK_QUADRATIC_TETRA on the nodes x[10] (corners, then the edge nodes in
/// cq::kTetEdge order), double points, point scalars "f" = values[k].
inline vtkSmartPointer<vtkUnstructuredGrid> QuadraticTetGrid(
  const Vec3 x[10], const double values[10])
{
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  vtkIdType ids[10];
  for (int k = 0; k < 10; ++k)
  {
    ids[k] = pts->InsertNextPoint(x[k].x, x[k].y, x[k].z);
    f->InsertNextValue(values[k]);
  }
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->SetPoints(pts);
  g->InsertNextCell(VTK_QUADRATIC_TETRA, 10, ids);
  g->GetPointData()->SetScalars(f);
  return g;
}

/// The same with "f" = F at the nodes.
inline vtkSmartPointer<vtkUnstructuredGrid> QuadraticTetGrid(const Vec3 x[10], const Field& F)
{
  double values[10];
  for (int k = 0; k < 10; ++k)
  {
    values[k] = F(x[k]);
  }
  return QuadraticTetGrid(x, values);
}

/// The nodes of the straight tetrahedron on corners p[4] (edge nodes at the
/// edge midpoints), for QuadraticTetGrid.
inline void StraightTetNodes(const Vec3 p[4], Vec3 x[10])
{
  for (int k = 0; k < 10; ++k)
  {
    x[k] = k < 4 ? p[k] : 0.5 * (p[cq::kTetEdge[k - 4][0]] + p[cq::kTetEdge[k - 4][1]]);
  }
}

//------------------------------------------------------------------------------
/// The straight cubes of the paper source (n^3 cubes of 5 tetrahedra over
/// [-1/2, 1/2]^3, nodes at edge midpoints), point field "f" = F(X) at the
/// parent positions, nodes moved by shape.Map.
inline vtkSmartPointer<vtkUnstructuredGrid> MakeMesh(int n, const Shape& shape, const Field& F)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(n);
  src->SetTwistAngle(0.0);
  src->Update();
  vtkUnstructuredGrid* g = src->GetOutput();
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfTuples(g->GetNumberOfPoints());
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    double p[3];
    g->GetPoint(i, p);
    f->SetValue(i, F(Vec3(p[0], p[1], p[2])));
  }
  auto out = cqtest::MapPoints(g,
    [&](const double* p, double* q)
    {
      const Vec3 x = shape.Map(Vec3(p[0], p[1], p[2]));
      q[0] = x.x;
      q[1] = x.y;
      q[2] = x.z;
    });
  out->GetPointData()->SetScalars(f);
  return out;
}

//------------------------------------------------------------------------------
// The exact ray integral, from the closed-form chord and field alone.
//------------------------------------------------------------------------------
/// Piecewise-linear interpolation with clamped ends, written from the
/// vtkPiecewiseFunction definition (not the kernel's).
inline double Pwl(const std::vector<std::array<double, 2>>& n, double f)
{
  if (f <= n.front()[0])
  {
    return n.front()[1];
  }
  for (size_t k = 1; k < n.size(); ++k)
  {
    if (f <= n[k][0])
    {
      const double t = (f - n[k - 1][0]) / (n[k][0] - n[k - 1][0]);
      return n[k - 1][1] + t * (n[k][1] - n[k - 1][1]);
    }
  }
  return n.back()[1];
}

/// Adaptive 10-point Gauss-Legendre of a smooth g on [a, b], to abs tol (or
/// 1e-12 relative).
inline double Gauss(
  const std::function<double(double)>& g, double a, double b, double tol, int depth = 0)
{
  static const double x[5] = { 0.1488743389816312, 0.4333953941292472, 0.6794095682990244,
    0.8650633666889845, 0.9739065285171717 };
  static const double w[5] = { 0.2955242247147529, 0.2692667193099963, 0.2190863625159820,
    0.1494513491505806, 0.0666713443086881 };
  auto rule = [&](double lo, double hi)
  {
    const double c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
    double s = 0;
    for (int k = 0; k < 5; ++k)
    {
      s += w[k] * (g(c - h * x[k]) + g(c + h * x[k]));
    }
    return s * h;
  };
  const double m = 0.5 * (a + b);
  const double whole = rule(a, b), halves = rule(a, m) + rule(m, b);
  // tol, or 1e-12 relative: the integrand carries the rounding of the inverse
  // map (~1e-13 relative in a 1e-4 sliver), below which halving is noise.
  if (std::fabs(whole - halves) <= std::max(tol, 1e-12 * std::fabs(halves)) || depth > 18 ||
    !(b - a > 0))
  {
    return halves;
  }
  return Gauss(g, a, m, 0.5 * tol, depth + 1) + Gauss(g, m, b, 0.5 * tol, depth + 1);
}

/// The transfer function of the references: piecewise-linear opacity, one
/// constant colour (so RGB = colour * alpha exactly, opaque points included).
struct RefTF
{
  std::vector<std::array<double, 2>> Opacity;
  double Color[3] = { 1, 1, 1 };
  double Unit = 1;
  cqtest::TFSpec Spec() const
  {
    cqtest::TFSpec s;
    s.Opacity = this->Opacity;
    const double lo = this->Opacity.front()[0], hi = this->Opacity.back()[0];
    s.Color = { { lo, this->Color[0], this->Color[1], this->Color[2] },
      { hi, this->Color[0], this->Color[1], this->Color[2] } };
    s.Unit = this->Unit;
    return s;
  }
};

/// The fields and transfer functions the cases share.
/// A field quadratic in the parameters (0.16 .. 0.84 on the cube).
inline double QuadraticField(const Vec3& X)
{
  return 0.5 + 0.3 * X.x + 0.2 * X.y * X.y - 0.25 * X.y * X.z + 0.15 * X.z;
}

inline double ConstantField(const Vec3&)
{
  return 0.5;
}

/// Constant density: opacity 1/2 per unit 1/4 (sigma = 4 ln 2), so
/// alpha = 1 - exp(-sigma chord) and RGB = colour x alpha.
inline RefTF DensityTF()
{
  RefTF tf;
  tf.Opacity = { { 0.0, 0.5 }, { 1.0, 0.5 } };
  tf.Color[0] = 0.3;
  tf.Color[1] = 0.7;
  tf.Color[2] = 1.0;
  tf.Unit = 0.25;
  return tf;
}

/// A smooth opacity with four moderate slopes over [0, 1] (sigma <= 4 at u 0.3).
inline RefTF SmoothTF(double unit = 0.3)
{
  RefTF tf;
  tf.Opacity = { { 0.0, 0.02 }, { 0.3, 0.4 }, { 0.55, 0.1 }, { 0.8, 0.7 }, { 1.0, 0.3 } };
  tf.Color[0] = 0.8;
  tf.Color[1] = 0.4;
  tf.Color[2] = 0.1;
  tf.Unit = unit;
  return tf;
}

/// RGBA of one ray: f(s) = F(shape.Pre(o + s d)) on the shape's intervals,
/// split where f crosses a transfer-function node (bracketed on 256 samples
/// per interval, refined by bisection), optical depth by adaptive
/// Gauss-Legendre to 1e-14 (or 1e-12 relative) per piece; where a reaches 1
/// the ray is opaque.
inline void ExactRay(
  const cq::Ray& r, const Shape& shape, const Field& F, const RefTF& tf, double rgba[4])
{
  std::vector<Interval> iv;
  shape.Intervals(r, iv);
  auto f = [&](double s) { return F(shape.Pre(r.Origin + s * r.Direction)); };
  double tau = 0;
  bool opaque = false;
  for (const Interval& I : iv)
  {
    std::vector<double> cuts = { I[0], I[1] };
    double opaqueAt = HUGE_VAL; // first crossing of a node with a >= 1
    const int M = 256;
    for (const auto& node : tf.Opacity)
    {
      double sa = I[0], ga = f(sa) - node[0];
      for (int k = 1; k <= M; ++k)
      {
        const double sb = I[0] + (I[1] - I[0]) * k / M, gb = f(sb) - node[0];
        if ((ga < 0) != (gb < 0))
        {
          double lo = sa, hi = sb, glo = ga;
          for (int it = 0; it < 200 && hi - lo > 1e-17 * (1 + std::fabs(lo)); ++it)
          {
            const double mid = 0.5 * (lo + hi), gm = f(mid) - node[0];
            if ((gm < 0) == (glo < 0))
            {
              lo = mid;
              glo = gm;
            }
            else
            {
              hi = mid;
            }
          }
          cuts.push_back(0.5 * (lo + hi));
          if (node[1] >= 1)
          {
            opaqueAt = std::min(opaqueAt, cuts.back());
          }
        }
        sa = sb;
        ga = gb;
      }
    }
    std::sort(cuts.begin(), cuts.end());
    for (size_t k = 0; k + 1 < cuts.size() && !opaque; ++k)
    {
      const double a = cuts[k], b = std::min(cuts[k + 1], opaqueAt);
      if (Pwl(tf.Opacity, f(a)) >= 1 || Pwl(tf.Opacity, f(0.5 * (a + b))) >= 1)
      {
        opaque = true; // a = 1 over a whole piece
        break;
      }
      if (b > a)
      {
        tau += Gauss(
          [&](double s)
          {
            const double op = std::min(1.0, std::max(0.0, Pwl(tf.Opacity, f(s))));
            return -std::log1p(-op) / tf.Unit;
          },
          a, b, 1e-14 * (1 + tau));
      }
      opaque = b >= opaqueAt;
    }
    if (opaque)
    {
      break;
    }
  }
  const double alpha = opaque ? 1.0 : -std::expm1(-tau);
  for (int c = 0; c < 3; ++c)
  {
    rgba[c] = tf.Color[c] * alpha;
  }
  rgba[3] = alpha;
}

inline Image ExactImage(
  const cqtest::ContractRays& rays, const Shape& shape, const Field& F, const RefTF& tf)
{
  Image img;
  img.W = rays.W;
  img.H = rays.H;
  img.RGBA.assign(static_cast<size_t>(4) * rays.W * rays.H, 0.0);
  for (int j = 0; j < rays.H; ++j)
  {
    for (int i = 0; i < rays.W; ++i)
    {
      ExactRay(
        rays.Pixel(i, j), shape, F, tf, &img.RGBA[4 * (static_cast<size_t>(j) * rays.W + i)]);
    }
  }
  return img;
}

/// Largest |a - b| over pixels whose rays stay at least `margin` (world units)
/// from the region's silhouette, judged on the exact image by the chord of the
/// rays shifted by +-margin in both image directions: where the exact chord
/// jumps within the margin (a ray grazing the boundary), a position error of
/// the size of the input rounding may flip the answer, and only there.
inline double MaxDiffAwayFromSilhouette(const Image& a, const Image& b,
  const cqtest::ContractRays& rays, const Shape& shape, double margin, int* skipped = nullptr)
{
  double m = 0;
  int skip = 0;
  for (int j = 0; j < a.H; ++j)
  {
    for (int i = 0; i < a.W; ++i)
    {
      const cq::Ray r = rays.Pixel(i, j);
      std::vector<Interval> iv0;
      shape.Intervals(r, iv0);
      bool near = false;
      for (const Vec3& dir : { rays.R, rays.U, -rays.R, -rays.U })
      {
        cq::Ray q = r;
        q.Origin = r.Origin + margin * dir;
        std::vector<Interval> iv;
        shape.Intervals(q, iv);
        near = near || iv.size() != iv0.size();
      }
      if (near)
      {
        ++skip;
        continue;
      }
      for (int c = 0; c < 4; ++c)
      {
        const double d = std::fabs(a.At(i, j, c) - b.At(i, j, c));
        m = std::max(m, std::isfinite(d) ? d : HUGE_VAL);
      }
    }
  }
  if (skipped)
  {
    *skipped = skip;
  }
  return m;
}

//------------------------------------------------------------------------------
// The ray caster and the cutter on these meshes
//------------------------------------------------------------------------------
inline vtkSmartPointer<vtkCurvedQuadraticRayCaster> Caster(
  vtkUnstructuredGrid* g, vtkCamera* cam, const RefTF& tf, int w, int h)
{
  auto rc = cqtest::MakeCaster(g, cam, cqtest::MakeProperty(tf.Spec()), w, h);
  rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "f");
  return rc;
}

/// One ray as a 1 x 1 parallel image (the pixel's ray is the camera's own).
inline vtkSmartPointer<vtkCamera> RayCamera(const cq::Ray& r)
{
  const Vec3 d = cq::Normalized(r.Direction);
  const Vec3 up = std::fabs(d.z) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
  return cqtest::MakeCamera(r.Origin, r.Origin + d, up, 30, true, 1e-3);
}

/// Filter settings of a case: the defaults, or the exact path at 1e-9 (field
/// and integration tolerances, no early termination; converged to ~1e-8, see
/// TestRayCasterPaperScenes). 1e-11 costs several times more and adds
/// nothing the suite's 1e-6 image tolerances could see.
enum class Accuracy
{
  Defaults,
  Reference
};

struct RenderResult
{
  Image Img, Exact;
  double Error = 0; ///< max |RGBA - exact| away from the silhouette
  int Skipped = 0;  ///< pixels within the margin of the silhouette
  double Seconds = 0;
};

/// Renders g, asserts no NaN / Inf and a non-empty image, and compares every
/// pixel with the exact image except those whose ray passes within `margin`
/// of the silhouette (0: none skipped).
inline RenderResult RenderAndCompare(vtkUnstructuredGrid* g, vtkCamera* cam, int w, int h,
  const Shape& shape, const Field& F, const RefTF& tf, Accuracy acc, double margin = 0)
{
  RenderResult res;
  auto rc = Caster(g, cam, tf, w, h);
  if (acc == Accuracy::Reference)
  {
    cqtest::SetReferenceAccuracy(rc, 1e-9);
  }
  res.Img = cqtest::Render(rc, &res.Seconds);
  const cqtest::ContractRays rays(cam, w, h);
  res.Exact = ExactImage(rays, shape, F, tf);
  EXPECT_EQ(NonFinite(res.Img), 0);
  EXPECT_GT(cqtest::MaxAlpha(res.Img), 0.0) << "empty image";
  if (res.Img.RGBA.size() != res.Exact.RGBA.size())
  {
    ADD_FAILURE() << "image size";
    res.Error = HUGE_VAL;
    return res;
  }
  res.Error = margin > 0
    ? MaxDiffAwayFromSilhouette(res.Img, res.Exact, rays, shape, margin, &res.Skipped)
    : cqtest::Compare(res.Img, res.Exact).Max;
  return res;
}

/// RenderAndCompare at the reference accuracy (recorded as `name`, within
/// tolRef) and at the defaults (`name`-defaults, within tolDefaults).
inline std::array<RenderResult, 2> CheckRender(const std::string& suite, const std::string& name,
  vtkUnstructuredGrid* g, vtkCamera* cam, int w, int h, const Shape& shape, const Field& F,
  const RefTF& tf, double tolRef, double tolDefaults, double margin, double limit)
{
  std::array<RenderResult, 2> r;
  r[0] = RenderAndCompare(g, cam, w, h, shape, F, tf, Accuracy::Reference, margin);
  Record(suite, name, r[0].Error, tolRef, r[0].Seconds, limit);
  r[1] = RenderAndCompare(g, cam, w, h, shape, F, tf, Accuracy::Defaults, margin);
  Record(suite, name + "-defaults", r[1].Error, tolDefaults, r[1].Seconds, limit);
  return r;
}

struct CutCheck
{
  double MaxError = 0;     ///< max |value - F(X(x))| / range over valid samples
  vtkIdType Valid = 0;     ///< mask 1
  vtkIdType Wrong = 0;     ///< mask != exact inside, away from the boundary
  vtkIdType NonFinite = 0; ///< NaN / Inf values
  double Seconds = 0;
};

/// Cuts g on the rectangle (o, p1, p2) at nx x ny and checks every sample
/// against the closed form: mask against shape.Depth (samples within `tie`
/// world units of the boundary may go either way), value against F(Pre(x))
/// on valid samples, relative to `range`. Sample positions follow the
/// contract: o + i/(nx-1) (p1 - o) + j/(ny-1) (p2 - o); `exact` maps them
/// into the frame the closed form is written in (for shifted meshes).
inline vtkSmartPointer<vtkImageData> Cut(vtkUnstructuredGrid* g, const Vec3& o, const Vec3& p1,
  const Vec3& p2, int nx, int ny, double* seconds = nullptr)
{
  vtkNew<vtkCurvedQuadraticCutter> c;
  c->SetInputData(g);
  c->SetOrigin(o.x, o.y, o.z);
  c->SetPoint1(p1.x, p1.y, p1.z);
  c->SetPoint2(p2.x, p2.y, p2.z);
  c->SetResolution(nx, ny);
  const auto t0 = cqtest::Clock::now();
  c->Update();
  if (seconds)
  {
    *seconds = cqtest::Seconds(t0);
  }
  vtkSmartPointer<vtkImageData> img = c->GetOutput();
  return img;
}

inline CutCheck CheckCut(vtkUnstructuredGrid* g, const Vec3& o, const Vec3& p1, const Vec3& p2,
  int nx, int ny, const Shape& shape, const Field& F, double range, double tie,
  const std::function<Vec3(const Vec3&)>& exact = nullptr)
{
  CutCheck res;
  vtkSmartPointer<vtkImageData> img = Cut(g, o, p1, p2, nx, ny, &res.Seconds);
  vtkDataArray* v = img->GetPointData()->GetArray("f");
  vtkDataArray* mask = img->GetPointData()->GetArray("vtkValidPointMask");
  if (!v || !mask || v->GetNumberOfTuples() != static_cast<vtkIdType>(nx) * ny)
  {
    ADD_FAILURE() << "cutter output lacks f or vtkValidPointMask";
    res.MaxError = HUGE_VAL;
    return res;
  }
  for (int j = 0; j < ny; ++j)
  {
    for (int i = 0; i < nx; ++i)
    {
      const vtkIdType id = static_cast<vtkIdType>(j) * nx + i;
      Vec3 x = o + (static_cast<double>(i) / (nx - 1)) * (p1 - o) +
        (static_cast<double>(j) / (ny - 1)) * (p2 - o);
      if (exact)
      {
        x = exact(x);
      }
      const double val = v->GetComponent(id, 0);
      const bool valid = mask->GetComponent(id, 0) != 0;
      res.NonFinite += !std::isfinite(val);
      const double depth = shape.Depth(x);
      if (std::fabs(depth) > tie && valid != (depth > 0))
      {
        ++res.Wrong;
      }
      if (valid)
      {
        ++res.Valid;
        const double e = std::fabs(val - F(shape.Pre(x))) / range;
        res.MaxError = std::max(res.MaxError, std::isfinite(e) ? e : HUGE_VAL);
      }
    }
  }
  return res;
}
} // namespace cqstab

#endif
