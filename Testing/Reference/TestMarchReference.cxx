// SPDX-License-Identifier: BSD-3-Clause
// Tests of the benchmark's independent reference (cqMarchReference) against
// closed forms: chords through curved faces (exact images of tetrahedra under
// a volume-preserving quadratic shear, whose faces are quadric graphs), the
// emission-absorption integral of linear fields in straight elements, opaque
// regions, stiff extinction, cell data and the camera contract; and lit
// volumes: the gradient, a linear field's constant lighting, a constant
// gradient opacity, the unlit path's bits, and an independent quadrature of
// the lit integral on the curved mesh.
#include "cqMarchReference.h"

#include "vtkCamera.h"
#include "vtkCellType.h"
#include "vtkColorTransferFunction.h"
#include "vtkDoubleArray.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkQuadraticTetra.h"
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
#include <random>
#include <vector>

namespace
{

using LD = long double;
using Quad = std::array<LD, 3>; // c0 + c1 t + c2 t^2

constexpr int Edges[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

// ---------------------------------------------------------------- meshes

struct Mesh
{
  vtkSmartPointer<vtkUnstructuredGrid> Grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkSmartPointer<vtkPoints> Points = vtkSmartPointer<vtkPoints>::New();
  vtkSmartPointer<vtkDoubleArray> F = vtkSmartPointer<vtkDoubleArray>::New();
  Mesh()
  {
    this->Points->SetDataTypeToDouble(); // float nodes would move the faces by ~1e-8
    this->Grid->SetPoints(this->Points);
    this->Grid->Allocate(16);
    this->F->SetName("f");
  }
  vtkIdType Add(const double x[3], double f)
  {
    this->F->InsertNextValue(f);
    return this->Points->InsertNextPoint(x);
  }
  void Cell(int type, const std::vector<vtkIdType>& ids)
  {
    this->Grid->InsertNextCell(type, static_cast<vtkIdType>(ids.size()), ids.data());
  }
};

// x = R (X + (0, 0, k X Y)) + C: a quadratic map of Jacobian 1, so the
// 10-node element on phi's nodes is exactly phi(straight tetrahedron), with
// faces Z = 0 -> z = k x y and X + Y + Z = 1 -> a hyperbolic paraboloid.
struct Shear
{
  double K = 0.6;
  double R[9];
  double C[3] = { 0.1, -0.2, 0.3 };
  Shear()
  {
    const double a = 0.4, b = -0.7, c = 0.25;
    const double rz[9] = { std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1 };
    const double ry[9] = { std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b) };
    const double rx[9] = { 1, 0, 0, 0, std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c) };
    double t[9];
    Mul(rz, ry, t);
    Mul(t, rx, this->R);
  }
  static void Mul(const double a[9], const double b[9], double c[9])
  {
    for (int i = 0; i < 3; ++i)
    {
      for (int j = 0; j < 3; ++j)
      {
        c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
      }
    }
  }
  void Phi(const double X[3], double x[3]) const
  {
    const double y[3] = { X[0], X[1], X[2] + this->K * X[0] * X[1] };
    for (int i = 0; i < 3; ++i)
    {
      x[i] =
        this->R[3 * i] * y[0] + this->R[3 * i + 1] * y[1] + this->R[3 * i + 2] * y[2] + this->C[i];
    }
  }
  // The ray o + t d in X coordinates, polynomials of degree <= 2 in t.
  void RayInX(const double o[3], const double d[3], Quad X[3]) const
  {
    LD y0[3], y1[3];
    for (int i = 0; i < 3; ++i)
    {
      y0[i] = y1[i] = 0;
      for (int k = 0; k < 3; ++k)
      {
        y0[i] += static_cast<LD>(this->R[3 * k + i]) * (static_cast<LD>(o[k]) - this->C[k]);
        y1[i] += static_cast<LD>(this->R[3 * k + i]) * d[k];
      }
    }
    X[0] = { y0[0], y1[0], 0 };
    X[1] = { y0[1], y1[1], 0 };
    const LD k = this->K;
    X[2] = { y0[2] - k * y0[0] * y0[1], y1[2] - k * (y0[0] * y1[1] + y1[0] * y0[1]),
      -k * y1[0] * y1[1] };
  }
};

// The two tetrahedra of the curved mesh in X coordinates (sharing a face).
const double CurvedTets[2][4][3] = { { { 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } },
  { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 }, { 1, 1, 1 } } };

// A quadratic in X, so every quadratic element reproduces it exactly.
double CurvedField(const double X[3])
{
  return 0.2 + 0.5 * X[0] + 0.3 * X[1] * X[2] + 0.4 * X[2] * X[2] - 0.1 * X[0] * X[1];
}

// The curved mesh as cells of the given type (24, 71 or 78); Bezier cells get
// control points and coefficients b = 2 x_ij - (x_i + x_j) / 2.
Mesh CurvedMesh(const Shear& sh, int type)
{
  Mesh m;
  for (const auto& tet : CurvedTets)
  {
    double X[10][3];
    for (int k = 0; k < 4; ++k)
    {
      std::copy(tet[k], tet[k] + 3, X[k]);
    }
    for (int k = 0; k < 6; ++k)
    {
      for (int c = 0; c < 3; ++c)
      {
        X[4 + k][c] = 0.5 * (tet[Edges[k][0]][c] + tet[Edges[k][1]][c]);
      }
    }
    double x[10][3], f[10];
    for (int k = 0; k < 10; ++k)
    {
      sh.Phi(X[k], x[k]);
      f[k] = CurvedField(X[k]);
    }
    if (type == VTK_BEZIER_TETRAHEDRON)
    {
      for (int k = 0; k < 6; ++k)
      {
        const int a = Edges[k][0], b = Edges[k][1];
        for (int c = 0; c < 3; ++c)
        {
          x[4 + k][c] = 2 * x[4 + k][c] - 0.5 * (x[a][c] + x[b][c]);
        }
        f[4 + k] = 2 * f[4 + k] - 0.5 * (f[a] + f[b]);
      }
    }
    std::vector<vtkIdType> ids;
    for (int k = 0; k < 10; ++k)
    {
      ids.push_back(m.Add(x[k], f[k]));
    }
    m.Cell(type, ids);
  }
  return m;
}

// Linear field of the straight mesh.
const double LinG[3] = { 0.3, -0.2, 0.25 };
const double LinF0 = 0.5;
double LinearField(const double x[3])
{
  return LinF0 + LinG[0] * x[0] + LinG[1] * x[1] + LinG[2] * x[2];
}
const double CubeLo[3] = { -0.5, -0.5, -0.5 };
const double CubeSize = 1.0;

// The cube [-1/2, 1/2]^3 in six tetrahedra around its diagonal (Kuhn),
// alternately VTK_TETRA and straight VTK_QUADRATIC_TETRA, field LinearField.
Mesh CubeMesh()
{
  Mesh m;
  vtkIdType corner[2][2][2];
  for (int i = 0; i < 2; ++i)
  {
    for (int j = 0; j < 2; ++j)
    {
      for (int k = 0; k < 2; ++k)
      {
        const double x[3] = { CubeLo[0] + i * CubeSize, CubeLo[1] + j * CubeSize,
          CubeLo[2] + k * CubeSize };
        corner[i][j][k] = m.Add(x, LinearField(x));
      }
    }
  }
  const int perms[6][3] = { { 0, 1, 2 }, { 0, 2, 1 }, { 1, 0, 2 }, { 1, 2, 0 }, { 2, 0, 1 },
    { 2, 1, 0 } };
  for (int p = 0; p < 6; ++p)
  {
    int at[3] = { 0, 0, 0 };
    std::vector<vtkIdType> ids{ corner[0][0][0] };
    for (int s = 0; s < 3; ++s)
    {
      at[perms[p][s]] = 1;
      ids.push_back(corner[at[0]][at[1]][at[2]]);
    }
    if (p % 2 == 1)
    {
      for (int k = 0; k < 6; ++k)
      {
        double a[3], b[3], x[3];
        m.Points->GetPoint(ids[Edges[k][0]], a);
        m.Points->GetPoint(ids[Edges[k][1]], b);
        for (int c = 0; c < 3; ++c)
        {
          x[c] = 0.5 * (a[c] + b[c]);
        }
        ids.push_back(m.Add(x, LinearField(x)));
      }
      m.Cell(VTK_QUADRATIC_TETRA, ids);
    }
    else
    {
      m.Cell(VTK_TETRA, ids);
    }
  }
  return m;
}

// ---------------------------------------------------------------- transfer functions

vtkSmartPointer<vtkVolumeProperty> Property(const std::vector<std::array<double, 2>>& opacity,
  const std::vector<std::array<double, 4>>& colour, double unit, bool duplicates = false)
{
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkNew<vtkPiecewiseFunction> o;
  o->SetAllowDuplicateScalars(duplicates);
  for (const auto& n : opacity)
  {
    o->AddPoint(n[0], n[1]);
  }
  vtkNew<vtkColorTransferFunction> c;
  for (const auto& n : colour)
  {
    c->AddRGBPoint(n[0], n[1], n[2], n[3]);
  }
  p->SetScalarOpacity(o);
  p->SetColor(c);
  p->SetScalarOpacityUnitDistance(unit);
  return p;
}

// ---------------------------------------------------------------- closed forms

LD Eval(const Quad& q, LD t)
{
  return q[0] + t * (q[1] + t * q[2]);
}

// Real roots of q in (lo, hi), polished by Newton in long double.
void Roots(const Quad& q, LD lo, LD hi, std::vector<LD>& out)
{
  std::vector<LD> r;
  const LD a = q[2], b = q[1], c = q[0];
  const LD scale = std::fabs(a) + std::fabs(b) + std::fabs(c);
  if (std::fabs(a) <= 1e-15L * scale)
  {
    if (b != 0)
    {
      r.push_back(-c / b);
    }
  }
  else
  {
    const LD disc = b * b - 4 * a * c;
    if (disc >= 0)
    {
      const LD s = std::sqrt(disc);
      const LD qq = -0.5L * (b + (b >= 0 ? s : -s));
      r.push_back(qq / a);
      if (qq != 0)
      {
        r.push_back(c / qq);
      }
    }
  }
  for (LD t : r)
  {
    for (int it = 0; it < 3; ++it)
    {
      const LD d = q[1] + 2 * q[2] * t;
      if (d != 0)
      {
        t -= Eval(q, t) / d;
      }
    }
    if (t > lo && t < hi)
    {
      out.push_back(t);
    }
  }
}

struct Piece
{
  int Cell;
  LD T0, T1;
};

// Where all four quadratics are >= 0 on [lo, hi].
std::vector<Piece> InsideSet(int cell, const Quad lam[4], LD lo, LD hi)
{
  std::vector<LD> ts{ lo, hi };
  for (int k = 0; k < 4; ++k)
  {
    Roots(lam[k], lo, hi, ts);
  }
  std::sort(ts.begin(), ts.end());
  std::vector<Piece> out;
  for (size_t k = 0; k + 1 < ts.size(); ++k)
  {
    const LD m = 0.5L * (ts[k] + ts[k + 1]);
    bool in = ts[k + 1] > ts[k];
    for (int j = 0; j < 4 && in; ++j)
    {
      in = Eval(lam[j], m) >= 0;
    }
    if (!in)
    {
      continue;
    }
    if (!out.empty() && out.back().T1 == ts[k])
    {
      out.back().T1 = ts[k + 1];
    }
    else
    {
      out.push_back({ cell, ts[k], ts[k + 1] });
    }
  }
  return out;
}

// The exact pieces of the ray (unit d) in the curved mesh, in ray order.
std::vector<Piece> CurvedPieces(const Shear& sh, const double o[3], const double d[3])
{
  Quad X[3];
  sh.RayInX(o, d, X);
  std::vector<Piece> all;
  for (int c = 0; c < 2; ++c)
  {
    const auto& q = CurvedTets[c];
    // Barycentrics of X in the straight tetrahedron q: linear in X.
    LD m[9];
    for (int i = 0; i < 3; ++i)
    {
      for (int k = 0; k < 3; ++k)
      {
        m[3 * i + k] = static_cast<LD>(q[k + 1][i]) - q[0][i];
      }
    }
    const LD det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
      m[2] * (m[3] * m[7] - m[4] * m[6]);
    LD inv[9] = { (m[4] * m[8] - m[5] * m[7]) / det, (m[2] * m[7] - m[1] * m[8]) / det,
      (m[1] * m[5] - m[2] * m[4]) / det, (m[5] * m[6] - m[3] * m[8]) / det,
      (m[0] * m[8] - m[2] * m[6]) / det, (m[2] * m[3] - m[0] * m[5]) / det,
      (m[3] * m[7] - m[4] * m[6]) / det, (m[1] * m[6] - m[0] * m[7]) / det,
      (m[0] * m[4] - m[1] * m[3]) / det };
    Quad lam[4];
    lam[0] = { 1, 0, 0 };
    for (int k = 1; k < 4; ++k)
    {
      for (int p = 0; p < 3; ++p)
      {
        LD v = 0;
        for (int i = 0; i < 3; ++i)
        {
          v += inv[3 * (k - 1) + i] * (X[i][p] - (p == 0 ? static_cast<LD>(q[0][i]) : 0));
        }
        lam[k][p] = v;
        lam[0][p] -= v;
      }
    }
    for (const Piece& pc : InsideSet(c, lam, 0, 100))
    {
      all.push_back(pc);
    }
  }
  std::sort(all.begin(), all.end(), [](const Piece& a, const Piece& b) { return a.T0 < b.T0; });
  return all;
}

// The reference's intervals with touching pieces of one cell merged.
std::vector<cqref::Interval> Merged(const std::vector<cqref::Interval>& in)
{
  std::vector<cqref::Interval> out;
  for (const auto& iv : in)
  {
    if (!out.empty() && out.back().Cell == iv.Cell && std::fabs(out.back().T1 - iv.T0) < 1e-12)
    {
      out.back().T1 = iv.T1;
    }
    else
    {
      out.push_back(iv);
    }
  }
  return out;
}

// Chord [s0, s1] (s0 >= 0) of the ray in the cube; false if it misses.
bool CubeChord(const double o[3], const double d[3], LD& s0, LD& s1)
{
  s0 = 0;
  s1 = 1e30L;
  for (int c = 0; c < 3; ++c)
  {
    const LD lo = CubeLo[c], hi = static_cast<LD>(CubeLo[c]) + CubeSize;
    if (d[c] == 0)
    {
      if (o[c] < lo || o[c] > hi)
      {
        return false;
      }
      continue;
    }
    LD a = (lo - o[c]) / d[c], b = (hi - o[c]) / d[c];
    if (a > b)
    {
      std::swap(a, b);
    }
    s0 = std::max(s0, a);
    s1 = std::min(s1, b);
  }
  return s1 > s0;
}

// f = p + q s along the ray.
void LinearAlong(const double o[3], const double d[3], LD& p, LD& q)
{
  p = LinF0;
  q = 0;
  for (int c = 0; c < 3; ++c)
  {
    p += static_cast<LD>(LinG[c]) * o[c];
    q += static_cast<LD>(LinG[c]) * d[c];
  }
}

// tau = integral over [s0, s1] of -ln(1 - (A + B s)) / u ds, closed form.
LD LinearTau(LD A, LD B, LD s0, LD s1, LD u)
{
  const LD w0 = 1 - (A + B * s0), w1 = 1 - (A + B * s1);
  if (std::fabs(B * (s1 - s0)) < 1e-9L)
  {
    return -(s1 - s0) * std::log(0.5L * (w0 + w1)) / u;
  }
  auto F = [](LD w) { return w > 0 ? w * std::log(w) - w : 0; };
  return (F(w1) - F(w0)) / (u * B);
}

// RGB of constant extinction sigma over [0, S] with colour c0 + c1 s.
LD ConstantSigmaColour(LD sigma, LD S, LD c0, LD c1)
{
  const LD A = -std::expm1(-sigma * S);
  return c0 * A + c1 * (A / sigma - S * std::exp(-sigma * S));
}

// Tanh-sinh quadrature on [a, b] in long double (endpoint singularities); fn
// takes the distances from a and to b.
template <class Fn>
LD TanhSinh(Fn fn, LD a, LD b)
{
  const LD h = 1.0L / 64, pi2 = 1.5707963267948966192313216916397514L;
  LD sum = 0;
  for (int k = -6 * 64; k <= 6 * 64; ++k)
  {
    const LD t = k * h;
    const LD u = pi2 * std::sinh(t);
    const LD w = pi2 * std::cosh(t) / (std::cosh(u) * std::cosh(u));
    // Distances from a and to b without cancellation: (b - a)(1 +- tanh u) / 2.
    const LD la = (b - a) / (1 + std::exp(-2 * u)), lb = (b - a) / (1 + std::exp(2 * u));
    if (la <= 0 || lb <= 0 || w == 0)
    {
      continue;
    }
    sum += w * fn(la, lb);
  }
  return sum * h * (b - a) / 2;
}

std::mt19937_64& Rng()
{
  static std::mt19937_64 g(20261217);
  return g;
}

double Uniform(double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(Rng());
}

void RandomDirection(double d[3])
{
  std::normal_distribution<double> n;
  double len = 0;
  do
  {
    for (int c = 0; c < 3; ++c)
    {
      d[c] = n(Rng());
    }
    len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  } while (len < 1e-3);
  for (int c = 0; c < 3; ++c)
  {
    d[c] /= len;
  }
}

/// A random ray through the cube mesh, from 2 units before a point of
/// [-0.4, 0.4]^3: its chord [S0, S1] (Hit: it has one) and the linear field
/// P + Q s along it.
struct CubeRay
{
  double O[3], D[3];
  LD S0 = 0, S1 = 0, P = 0, Q = 0;
  bool Hit = false;
};

CubeRay RandomCubeRay()
{
  CubeRay r;
  RandomDirection(r.D);
  const double x[3] = { Uniform(-0.4, 0.4), Uniform(-0.4, 0.4), Uniform(-0.4, 0.4) };
  for (int k = 0; k < 3; ++k)
  {
    r.O[k] = x[k] - 2 * r.D[k];
  }
  r.Hit = CubeChord(r.O, r.D, r.S0, r.S1);
  LinearAlong(r.O, r.D, r.P, r.Q);
  return r;
}

// A random point of the curved mesh (world) and its X.
void RandomCurvedPoint(const Shear& sh, int cell, double x[3], double X[3])
{
  double w[4], s = 0;
  for (double& v : w)
  {
    v = -std::log(Uniform(1e-9, 1));
    s += v;
  }
  for (int c = 0; c < 3; ++c)
  {
    X[c] = 0;
    for (int k = 0; k < 4; ++k)
    {
      X[c] += w[k] / s * CurvedTets[cell][k][c];
    }
  }
  sh.Phi(X, x);
}

cqref::MarchReference& BuildOrDie(cqref::MarchReference& ref, vtkUnstructuredGrid* g,
  vtkDataArray* f, bool cellData, vtkVolumeProperty* p, const cqref::Options& o = {})
{
  std::string err;
  EXPECT_TRUE(ref.Build(g, f, cellData, p, o, err)) << err;
  return ref;
}

// ---------------------------------------------------------------- tests

// The reference's map and node order against VTK's own quadratic tetrahedron:
// Locate inverts vtkQuadraticTetra's interpolation, Field reproduces the
// quadratic field.
TEST(MarchReference, LocateInvertsVTKShapeFunctions)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  auto prop = Property({ { 0, 0.5 }, { 1, 0.5 } }, { { 0, 1, 1, 1 } }, 1);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  double maxXi = 0, maxF = 0;
  for (int n = 0; n < 200; ++n)
  {
    const int cell = n % 2;
    double w[4], s = 0;
    for (double& v : w)
    {
      v = -std::log(Uniform(1e-9, 1)) + 0.05; // away from the shared face
      s += v;
    }
    const double pc[3] = { w[1] / s, w[2] / s, w[3] / s };
    double N[10], x[3] = { 0, 0, 0 }, f = 0;
    vtkQuadraticTetra::InterpolationFunctions(pc, N);
    vtkIdType npts;
    const vtkIdType* ids;
    m.Grid->GetCellPoints(cell, npts, ids);
    for (int k = 0; k < 10; ++k)
    {
      double p[3];
      m.Points->GetPoint(ids[k], p);
      for (int c = 0; c < 3; ++c)
      {
        x[c] += N[k] * p[c];
      }
      f += N[k] * m.F->GetValue(ids[k]);
    }
    long long found = -1;
    double xi[3];
    ASSERT_TRUE(ref.Locate(x, found, xi));
    ASSERT_EQ(found, cell);
    for (int c = 0; c < 3; ++c)
    {
      maxXi = std::max(maxXi, std::fabs(xi[c] - pc[c]));
    }
    maxF = std::max(maxF, std::fabs(ref.Field(found, xi) - f));
  }
  std::printf("[measured] Locate: max |xi - pcoords| %.3g, max |field - VTK| %.3g\n", maxXi, maxF);
  EXPECT_LT(maxXi, 1e-12);
  EXPECT_LT(maxF, 1e-13);
  const double away[3] = { 5, 5, 5 };
  long long c = 0;
  double xi[3];
  EXPECT_FALSE(ref.Locate(away, c, xi));
  EXPECT_EQ(c, -1);
}

// Chords through curved faces: every piece's ends are roots of quadratics,
// solved in closed form; and a constant medium over the closed-form chord.
void CurvedChords(double kappa)
{
  Shear sh;
  sh.K = kappa;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  const double a = 0.3, u = 0.7, col[3] = { 0.2, 0.5, 0.9 };
  auto prop = Property({ { 0, a }, { 1, a } }, { { 0, col[0], col[1], col[2] } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, nullptr, false, prop);
  int used = 0, twoPieceRays = 0, reentries = 0;
  double maxT = 0, maxL = 0, maxA = 0, maxRGB = 0;
  for (int n = 0; n < 400 && used < 60; ++n)
  {
    double x[3], X[3], d[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const std::vector<Piece> exact = CurvedPieces(sh, o, d);
    // Pieces or gaps shorter than a few sample spacings are beyond the method.
    bool fine = !exact.empty();
    for (size_t k = 0; k < exact.size() && fine; ++k)
    {
      const LD gap = k == 0 ? 1 : exact[k].T0 - exact[k - 1].T1;
      fine = exact[k].T1 - exact[k].T0 > 0.03L && (std::fabs(gap) < 1e-12L || gap > 0.03L);
    }
    if (!fine)
    {
      continue;
    }
    ++used;
    twoPieceRays += exact.size() > 1;
    for (size_t k = 1; k < exact.size(); ++k)
    {
      reentries +=
        exact[k].Cell == exact[k - 1].Cell || (k > 1 && exact[k].Cell == exact[k - 2].Cell);
    }
    const std::vector<cqref::Interval> got = Merged(ref.Intervals(o, d, 512));
    ASSERT_EQ(got.size(), exact.size()) << "ray " << n;
    LD L = 0, Lgot = 0;
    for (size_t k = 0; k < exact.size(); ++k)
    {
      EXPECT_EQ(got[k].Cell, exact[k].Cell);
      maxT = std::max(maxT, static_cast<double>(std::fabs(got[k].T0 - exact[k].T0)));
      maxT = std::max(maxT, static_cast<double>(std::fabs(got[k].T1 - exact[k].T1)));
      L += exact[k].T1 - exact[k].T0;
      Lgot += static_cast<LD>(got[k].T1) - got[k].T0;
    }
    maxL = std::max(maxL, static_cast<double>(std::fabs(L - Lgot)));
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    const LD A = -std::expm1(L / u * std::log1p(-static_cast<LD>(a)));
    maxA = std::max(maxA, static_cast<double>(std::fabs(r.RGBA[3] - A)));
    for (int c = 0; c < 3; ++c)
    {
      maxRGB = std::max(maxRGB, static_cast<double>(std::fabs(r.RGBA[c] - col[c] * A)));
    }
  }
  std::printf("[measured] curved chords, k = %g: %d rays (%d with several pieces, %d "
              "re-entries), max |t - exact| %.3g, max |L - exact| %.3g, max |A - exact| %.3g, max "
              "|RGB - exact| %.3g\n",
    kappa, used, twoPieceRays, reentries, maxT, maxL, maxA, maxRGB);
  EXPECT_GE(used, 40);
  EXPECT_GE(twoPieceRays, 10);
  // Element size ~1.7: 1e-9 relative.
  EXPECT_LT(maxT, 1e-9);
  EXPECT_LT(maxL, 1e-9);
  EXPECT_LT(maxA, 1e-9);
  EXPECT_LT(maxRGB, 1e-9);
}

TEST(MarchReference, CurvedChordsClosedForm)
{
  CurvedChords(0.6);
  CurvedChords(1.5); // strongly curved: faces bulge by ~0.4 of the edge
}

// A linear field in straight elements sharing faces, opacity linear in f,
// constant colour: tau in closed form.
TEST(MarchReference, LinearFieldStraightElements)
{
  Mesh m = CubeMesh();
  const double u = 0.5, a0 = 0.05, a1 = 0.85, col[3] = { 0.9, 0.4, 0.1 };
  auto prop = Property({ { 0, a0 }, { 1, a1 } }, { { 0, col[0], col[1], col[2] } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  double maxErr = 0;
  int used = 0;
  for (int n = 0; n < 60; ++n)
  {
    const CubeRay ray = RandomCubeRay();
    ASSERT_TRUE(ray.Hit);
    const double *o = ray.O, *d = ray.D;
    const LD s0 = ray.S0, s1 = ray.S1, p = ray.P, q = ray.Q;
    const LD tau = LinearTau(a0 + (a1 - a0) * p, (a1 - a0) * q, s0, s1, u);
    const LD A = -std::expm1(-tau);
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[3] - A)));
    for (int c = 0; c < 3; ++c)
    {
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[c] - col[c] * A)));
    }
    ++used;
  }
  std::printf(
    "[measured] linear field, straight elements: %d rays, max |RGBA - exact| %.3g\n", used, maxErr);
  EXPECT_LT(maxErr, 1e-12);
}

// 78 (control points) and 71 (nodes) input give the 24 result.
TEST(MarchReference, BezierAndLagrangeMatchQuadratic)
{
  Shear sh;
  auto prop = Property({ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } },
    { { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 }, { 1.2, 0, 0, 1 } }, 0.3);
  Mesh m24 = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  Mesh m71 = CurvedMesh(sh, VTK_LAGRANGE_TETRAHEDRON);
  Mesh m78 = CurvedMesh(sh, VTK_BEZIER_TETRAHEDRON);
  cqref::MarchReference r24, r71, r78;
  BuildOrDie(r24, m24.Grid, m24.F, false, prop);
  BuildOrDie(r71, m71.Grid, m71.F, false, prop);
  BuildOrDie(r78, m78.Grid, m78.F, false, prop);
  double max71 = 0, max78 = 0, maxA = 0;
  for (int n = 0; n < 12; ++n)
  {
    double x[3], X[3], d[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const cqref::PixelResult a = r24.Ray(o, d), b = r71.Ray(o, d), c = r78.Ray(o, d);
    EXPECT_TRUE(a.Converged && b.Converged && c.Converged);
    for (int k = 0; k < 4; ++k)
    {
      max71 = std::max(max71, std::fabs(a.RGBA[k] - b.RGBA[k]));
      max78 = std::max(max78, std::fabs(a.RGBA[k] - c.RGBA[k]));
    }
    maxA = std::max(maxA, a.RGBA[3]);
  }
  std::printf("[measured] 71 vs 24: %.3g, 78 vs 24: %.3g (max alpha %.3f)\n", max71, max78, maxA);
  EXPECT_GT(maxA, 0.1);
  EXPECT_EQ(max71, 0.0); // the same nodes
  EXPECT_LT(max78, 1e-12);
}

// Cell data: constant per element, composited over the closed-form pieces.
// Up to `count` seeded rays through the curved mesh whose exact pieces are all
// longer than 0.03 (well above the sample spacing): fn(o, d, pieces) for
// each; returns how many.
template <typename Fn>
int ForLongPieceRays(const Shear& sh, int count, Fn fn)
{
  int used = 0;
  for (int n = 0; n < 400 && used < count; ++n)
  {
    double x[3], X[3], d[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const std::vector<Piece> exact = CurvedPieces(sh, o, d);
    bool fine = !exact.empty();
    for (const Piece& p : exact)
    {
      fine = fine && p.T1 - p.T0 > 0.03L;
    }
    if (fine)
    {
      ++used;
      fn(o, d, exact);
    }
  }
  return used;
}

TEST(MarchReference, CellDataField)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  vtkNew<vtkDoubleArray> cf;
  cf->InsertNextValue(0.25);
  cf->InsertNextValue(0.75);
  const double u = 0.6;
  auto prop = Property({ { 0, 0 }, { 1, 0.8 } }, { { 0, 1, 0, 0 }, { 1, 0, 0, 1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, cf, true, prop);
  double maxErr = 0;
  const int used = ForLongPieceRays(sh, 30,
    [&](const double o[3], const double d[3], const std::vector<Piece>& exact)
    {
      LD T = 1, rgb[3] = { 0, 0, 0 };
      for (const Piece& p : exact)
      {
        const LD f = p.Cell == 0 ? 0.25L : 0.75L;
        const LD a = 0.8L * f;
        const LD Tp = std::exp((p.T1 - p.T0) / u * std::log1p(-a));
        const LD c[3] = { 1 - f, 0, f };
        for (int k = 0; k < 3; ++k)
        {
          rgb[k] += T * c[k] * (1 - Tp);
        }
        T *= Tp;
      }
      const cqref::PixelResult r = ref.Ray(o, d);
      EXPECT_TRUE(r.Converged);
      for (int k = 0; k < 3; ++k)
      {
        maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[k] - rgb[k])));
      }
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[3] - (1 - T))));
    });
  std::printf("[measured] cell data: %d rays, max |RGBA - exact| %.3g\n", used, maxErr);
  EXPECT_GE(used, 20);
  EXPECT_LT(maxErr, 1e-9);
}

// The camera contract, by hand: 90 degree perspective and a parallel camera.
TEST(MarchReference, PixelRayContract)
{
  vtkNew<vtkCamera> cam;
  cam->SetPosition(1, 2, 5);
  cam->SetFocalPoint(1, 2, 0);
  cam->SetViewUp(0, 1, 0);
  cam->SetViewAngle(90);
  double o[3], d[3];
  // 4 x 2 image, pixel (3, 1): NDC (0.75, 0.5); tan 45 = 1, aspect 2.
  cqref::MarchReference::PixelRay(cam, 4, 2, 3, 1, o, d);
  const double e[3] = { 1.5, 0.5, -1 };
  const double n = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_NEAR(d[c], e[c] / n, 1e-15);
  }
  EXPECT_EQ(o[0], 1);
  EXPECT_EQ(o[1], 2);
  EXPECT_EQ(o[2], 5);
  cam->ParallelProjectionOn();
  cam->SetParallelScale(3);
  // Pixel (0, 0): NDC (-0.75, -0.5): origin + x * 3 * 2 * right + y * 3 * up.
  cqref::MarchReference::PixelRay(cam, 4, 2, 0, 0, o, d);
  EXPECT_NEAR(o[0], 1 - 0.75 * 6, 1e-14);
  EXPECT_NEAR(o[1], 2 - 0.5 * 3, 1e-14);
  EXPECT_NEAR(o[2], 5, 1e-14);
  EXPECT_NEAR(d[2], -1, 1e-15);
}

// Rays start at the camera: inside the mesh the chord starts at 0.
TEST(MarchReference, CameraInsideMesh)
{
  Mesh m = CubeMesh();
  const double u = 0.5, a0 = 0.05, a1 = 0.85;
  auto prop = Property({ { 0, a0 }, { 1, a1 } }, { { 0, 1, 1, 1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  vtkNew<vtkCamera> cam;
  cam->SetPosition(0.1, -0.15, 0.2);
  cam->SetFocalPoint(0.3, 0.4, -1);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(100);
  std::vector<int> px;
  const int w = 5, h = 4;
  for (int k = 0; k < w * h; ++k)
  {
    px.push_back(k);
  }
  const std::vector<cqref::PixelResult> r = ref.Pixels(cam, w, h, px);
  double maxErr = 0;
  for (int k = 0; k < w * h; ++k)
  {
    double o[3], d[3];
    cqref::MarchReference::PixelRay(cam, w, h, k % w, k / w, o, d);
    LD s0, s1, p, q;
    ASSERT_TRUE(CubeChord(o, d, s0, s1));
    ASSERT_EQ(s0, 0);
    LinearAlong(o, d, p, q);
    const LD A = -std::expm1(-LinearTau(a0 + (a1 - a0) * p, (a1 - a0) * q, s0, s1, u));
    maxErr = std::max(maxErr, static_cast<double>(std::fabs(r[k].RGBA[3] - A)));
    maxErr = std::max(maxErr, static_cast<double>(std::fabs(r[k].RGBA[0] - A)));
    EXPECT_TRUE(r[k].Converged);
  }
  std::printf("[measured] camera inside: max |RGBA - exact| %.3g\n", maxErr);
  EXPECT_LT(maxErr, 1e-12);
}

// A parallel camera: every pixel against the closed form (misses give 0).
TEST(MarchReference, ParallelCamera)
{
  Mesh m = CubeMesh();
  const double u = 0.5, a0 = 0.05, a1 = 0.85;
  auto prop = Property({ { 0, a0 }, { 1, a1 } }, { { 0, 1, 1, 1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  vtkNew<vtkCamera> cam;
  cam->SetPosition(2, 1.5, 3);
  cam->SetFocalPoint(0, 0, 0);
  cam->SetViewUp(0, 1, 0);
  cam->ParallelProjectionOn();
  cam->SetParallelScale(0.9);
  const int w = 7, h = 5;
  std::vector<int> px;
  for (int k = 0; k < w * h; ++k)
  {
    px.push_back(k);
  }
  const std::vector<cqref::PixelResult> r = ref.Pixels(cam, w, h, px);
  double maxErr = 0;
  int hits = 0;
  for (int k = 0; k < w * h; ++k)
  {
    double o[3], d[3];
    cqref::MarchReference::PixelRay(cam, w, h, k % w, k / w, o, d);
    LD s0, s1, p, q, A = 0;
    if (CubeChord(o, d, s0, s1))
    {
      ++hits;
      LinearAlong(o, d, p, q);
      A = -std::expm1(-LinearTau(a0 + (a1 - a0) * p, (a1 - a0) * q, s0, s1, u));
    }
    maxErr = std::max(maxErr, static_cast<double>(std::fabs(r[k].RGBA[3] - A)));
  }
  std::printf(
    "[measured] parallel camera: %d of %d pixels hit, max |A - exact| %.3g\n", hits, w * h, maxErr);
  EXPECT_GT(hits, 5);
  EXPECT_LT(hits, w * h);
  EXPECT_LT(maxErr, 1e-12);
}

// Cell data with an opaque element: A = 1 exactly and T at its entry (over
// the curved chord of the first element) times its colour.
TEST(MarchReference, OpaqueRegionCellData)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  vtkNew<vtkDoubleArray> cf;
  cf->InsertNextValue(0.25); // opacity 0.4
  cf->InsertNextValue(0.75); // opaque
  const double u = 0.6;
  auto prop = Property(
    { { 0, 0 }, { 0.25, 0.4 }, { 0.5, 1 }, { 1, 1 } }, { { 0, 1, 0, 0 }, { 1, 0, 0, 1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, cf, true, prop);
  double maxErr = 0;
  int throughFirst = 0;
  ForLongPieceRays(sh, 30,
    [&](const double o[3], const double d[3], const std::vector<Piece>& exact)
    {
      LD T = 1, rgb[3] = { 0, 0, 0 };
      for (const Piece& p : exact)
      {
        if (p.Cell == 1)
        {
          rgb[0] += T * 0.25L;
          rgb[2] += T * 0.75L;
          T = 0;
          break;
        }
        const LD Tp = std::exp((p.T1 - p.T0) / u * std::log1p(-0.4L));
        rgb[0] += T * 0.75L * (1 - Tp);
        rgb[2] += T * 0.25L * (1 - Tp);
        T *= Tp;
      }
      throughFirst += exact[0].Cell == 0 && exact.size() > 1;
      const cqref::PixelResult r = ref.Ray(o, d);
      if (T == 0)
      {
        EXPECT_EQ(r.RGBA[3], 1.0);
      }
      for (int k = 0; k < 3; ++k)
      {
        maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[k] - rgb[k])));
      }
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[3] - (1 - T))));
    });
  std::printf(
    "[measured] opaque cell: %d rays through the first element, max |RGBA - exact| %.3g\n",
    throughFirst, maxErr);
  EXPECT_GE(throughFirst, 5);
  EXPECT_LT(maxErr, 1e-9);
}

// Point data: opacity a0 below v1 and 1 above (a step), colour a ramp: the ray
// stops where f = v1 and adds T there times c(v1); before, constant sigma and
// a linear colour integrate in closed form.
TEST(MarchReference, OpaqueRegionPointData)
{
  Mesh m = CubeMesh();
  const double u = 0.4, a0 = 0.3, v1 = 0.55;
  auto prop = Property({ { 0, a0 }, { v1, a0 }, { v1, 1 }, { 1, 1 } },
    { { 0, 0.1, 0.2, 0.9 }, { 1, 0.9, 0.6, 0.1 } }, u, true);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  const LD c0[3] = { 0.1L, 0.2L, 0.9L }, c1[3] = { 0.9L, 0.6L, 0.1L };
  const LD sigma = -std::log1p(-static_cast<LD>(a0)) / u;
  double maxErr = 0;
  int stops = 0, entries = 0, passes = 0;
  for (int n = 0; n < 60; ++n)
  {
    const CubeRay ray = RandomCubeRay();
    ASSERT_TRUE(ray.Hit);
    const double *o = ray.O, *d = ray.D;
    const LD s0 = ray.S0, s1 = ray.S1, p = ray.P, q = ray.Q;
    const LD fin = p + q * s0;
    LD rgb[3], A;
    if (fin > v1)
    {
      ++entries;
      for (int k = 0; k < 3; ++k)
      {
        rgb[k] = c0[k] + (c1[k] - c0[k]) * fin;
      }
      A = 1;
    }
    else
    {
      const LD sStop = q > 0 ? (v1 - p) / q : 1e30L;
      const bool stop = sStop < s1;
      const LD S = (stop ? sStop : s1) - s0;
      const LD T = std::exp(-sigma * S);
      for (int k = 0; k < 3; ++k)
      {
        const LD ci = c0[k] + (c1[k] - c0[k]) * fin, dc = (c1[k] - c0[k]) * q;
        rgb[k] =
          ConstantSigmaColour(sigma, S, ci, dc) + (stop ? T * (c0[k] + (c1[k] - c0[k]) * v1) : 0);
      }
      A = stop ? 1 : 1 - T;
      stops += stop;
      passes += !stop;
    }
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    if (A == 1)
    {
      EXPECT_EQ(r.RGBA[3], 1.0);
    }
    for (int k = 0; k < 3; ++k)
    {
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[k] - rgb[k])));
    }
    maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[3] - A)));
  }
  std::printf("[measured] opaque step (point data): %d stops inside, %d at entry, %d through, "
              "max |RGBA - exact| %.3g\n",
    stops, entries, passes, maxErr);
  EXPECT_GT(stops, 5);
  EXPECT_GT(entries, 2);
  EXPECT_GT(passes, 5);
  EXPECT_LT(maxErr, 1e-12);
}

// Opacity rising linearly to 1: sigma is log-singular where the ray stops.
// By parts, RGB = c(entry) + c' * integral of T ds up to the stop, with T in
// closed form; A = 1 exactly.
TEST(MarchReference, OpacityRampToOne)
{
  Mesh m = CubeMesh();
  const double u = 1.0, v1 = 0.6;
  auto prop = Property({ { 0, 0 }, { v1, 1 } }, { { 0, 0.1, 0.2, 0.9 }, { 1, 0.9, 0.6, 0.1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  const LD c0[3] = { 0.1L, 0.2L, 0.9L }, c1[3] = { 0.9L, 0.6L, 0.1L };
  double maxErr = 0;
  int stops = 0;
  for (int n = 0; n < 200 && stops < 12; ++n)
  {
    const CubeRay ray = RandomCubeRay();
    ASSERT_TRUE(ray.Hit);
    const double *o = ray.O, *d = ray.D;
    const LD s0 = ray.S0, s1 = ray.S1, p = ray.P, q = ray.Q;
    const LD fin = p + q * s0;
    if (!(fin < v1 - 0.05 && q > 0 && (v1 - p) / q < s1 - 0.05))
    {
      continue;
    }
    ++stops;
    // a = f / v1 = A + B s; w = 1 - a; tau(s) = (F(w) - F(w_in)) / (u B).
    const LD B = q / v1, S = (v1 - p) / q - s0, win = 1 - fin / v1;
    auto F = [](LD w) { return w > 0 ? w * std::log(w) - w : 0; };
    // T as a function of the distance r before the stop (w = B r).
    const LD intT =
      TanhSinh([&](LD r, LD) { return std::exp(-(F(B * r) - F(win)) / (u * B)); }, 0, S);
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    EXPECT_EQ(r.RGBA[3], 1.0);
    for (int k = 0; k < 3; ++k)
    {
      const LD dc = (c1[k] - c0[k]) * q;
      const LD rgb = c0[k] + (c1[k] - c0[k]) * fin + dc * intT;
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[k] - rgb)));
    }
  }
  std::printf("[measured] opacity ramp to 1: %d rays, max |RGB - exact| %.3g\n", stops, maxErr);
  EXPECT_GE(stops, 8);
  EXPECT_LT(maxErr, 1e-11);
}

// A unit distance of 1e-6 (optical depth ~1e5 across the cube) with a colour
// ramp: RGB = c(entry) + c' / sigma to all digits.
TEST(MarchReference, StiffExtinction)
{
  Mesh m = CubeMesh();
  const double u = 1e-6, a = 0.5;
  auto prop = Property({ { 0, a }, { 1, a } }, { { 0, 0.1, 0.2, 0.9 }, { 1, 0.9, 0.6, 0.1 } }, u);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  const LD c0[3] = { 0.1L, 0.2L, 0.9L }, c1[3] = { 0.9L, 0.6L, 0.1L };
  const LD sigma = -std::log1p(-static_cast<LD>(a)) / u;
  double maxErr = 0;
  long long evals = 0;
  for (int n = 0; n < 10; ++n)
  {
    const CubeRay ray = RandomCubeRay();
    ASSERT_TRUE(ray.Hit);
    const double *o = ray.O, *d = ray.D;
    const LD s0 = ray.S0, s1 = ray.S1, p = ray.P, q = ray.Q;
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    evals += r.Evaluations;
    for (int k = 0; k < 3; ++k)
    {
      const LD ci = c0[k] + (c1[k] - c0[k]) * (p + q * s0), dc = (c1[k] - c0[k]) * q;
      maxErr = std::max(maxErr,
        static_cast<double>(std::fabs(r.RGBA[k] - ConstantSigmaColour(sigma, s1 - s0, ci, dc))));
    }
    EXPECT_EQ(r.RGBA[3], 1.0);
  }
  std::printf("[measured] stiff (u = 1e-6): max |RGB - exact| %.3g, %lld evaluations per ray\n",
    maxErr, evals / 10);
  EXPECT_LT(maxErr, 1e-12);
}

// SelfDifference: small on a smooth scene; large when the coarse run misses
// the mesh (one location sample per ray).
TEST(MarchReference, SelfConvergenceReported)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  auto prop = Property({ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } },
    { { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 }, { 1.2, 0, 0, 1 } }, 0.3);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  double maxSelf = 0, maxA = 0;
  for (int n = 0; n < 10; ++n)
  {
    double x[3], X[3], d[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const cqref::PixelResult r = ref.Ray(o, d);
    EXPECT_TRUE(r.Converged);
    maxSelf = std::max(maxSelf, r.SelfDifference);
    maxA = std::max(maxA, r.RGBA[3]);
  }
  std::printf("[measured] smooth scene: max SelfDifference %.3g\n", maxSelf);
  EXPECT_GT(maxA, 0.1);
  EXPECT_LT(maxSelf, 1e-10);

  // One sample (both ends of the box, outside): the element search alone
  // finds the pieces, so both runs agree with the well-sampled one.
  cqref::Options coarse;
  coarse.Samples = 1;
  cqref::MarchReference few;
  BuildOrDie(few, m.Grid, m.F, false, prop, coarse);
  const double X[3] = { 0.45, 0.45, 0.3 };
  double x[3];
  sh.Phi(X, x);
  const double d[3] = { 0.6, 0.0, 0.8 };
  const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
  const cqref::PixelResult r = few.Ray(o, d);
  const cqref::PixelResult good = ref.Ray(o, d);
  EXPECT_GT(good.RGBA[3], 0.05);
  EXPECT_NEAR(r.RGBA[3], good.RGBA[3], 1e-10);
  EXPECT_NEAR(r.Coarse[3], good.RGBA[3], 1e-10);
  EXPECT_LT(r.SelfDifference, 1e-10);
}

// Rays that cut the curved mesh near a corner or graze it, with pieces of
// 1e-6 to 1e-2 (the sample spacing is ~0.05): their length against the
// closed form, to 1e-9.
TEST(MarchReference, ShortPiecesBetweenSamples)
{
  Shear sh;
  sh.K = 1.5;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  cqref::Options o64;
  o64.Samples = 64;
  auto prop = Property({ { 0, 0.3 }, { 1, 0.3 } }, { { 0, 1, 1, 1 } }, 0.7);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, nullptr, false, prop, o64);
  int used = 0, shortest = 0;
  double maxL = 0;
  for (int n = 0; n < 20000 && used < 60; ++n)
  {
    // A point just inside a corner of the mesh, a random direction through it.
    const int corner = n % 4;
    const double eps = std::pow(10.0, -Uniform(1, 8));
    double X[3] = { 0, 0, 0 };
    const double* v = CurvedTets[0][corner];
    for (int c = 0; c < 3; ++c)
    {
      X[c] = v[c] + eps * (0.25 - v[c]);
    }
    double x[3], d[3];
    sh.Phi(X, x);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const std::vector<Piece> exact = CurvedPieces(sh, o, d);
    LD L = 0;
    for (const Piece& p : exact)
    {
      L += p.T1 - p.T0;
    }
    if (exact.empty() || L > 1e-2L)
    {
      continue;
    }
    ++used;
    shortest += L < 1e-5L;
    LD got = 0;
    for (const cqref::Interval& iv : ref.Intervals(o, d, o64.Samples))
    {
      got += static_cast<LD>(iv.T1) - iv.T0;
    }
    maxL = std::max(maxL, static_cast<double>(std::fabs(got - L)));
  }
  std::printf("[measured] short pieces: %d rays (%d shorter than 1e-5), max |L - exact| %.3g\n",
    used, shortest, maxL);
  EXPECT_GE(used, 40);
  EXPECT_GE(shortest, 3);
  EXPECT_LT(maxL, 1e-9);
}

// Input the reference does not take: named in the message.
TEST(MarchReference, BuildRefusesOtherCells)
{
  auto prop = Property({ { 0, 0.5 }, { 1, 0.5 } }, { { 0, 1, 1, 1 } }, 1);
  cqref::MarchReference ref;
  std::string err;
  {
    Mesh m = CubeMesh();
    std::vector<vtkIdType> hex;
    for (int k = 0; k < 8; ++k)
    {
      hex.push_back(k);
    }
    m.Cell(VTK_HEXAHEDRON, hex);
    EXPECT_FALSE(ref.Build(m.Grid, m.F, false, prop, {}, err));
    EXPECT_NE(err.find("cell 6"), std::string::npos) << err;
    EXPECT_NE(err.find("VTK_HEXAHEDRON"), std::string::npos) << err;
  }
  {
    // Lower-dimensional cells are left out silently.
    Mesh m = CubeMesh();
    m.Cell(VTK_TRIANGLE, { 0, 1, 2 });
    m.Cell(VTK_LINE, { 0, 1 });
    m.Cell(VTK_VERTEX, { 3 });
    err.clear();
    EXPECT_TRUE(ref.Build(m.Grid, m.F, false, prop, {}, err)) << err;
    const double o[3] = { 0.1, -0.3, 3 }, d[3] = { 0, 0, -1 };
    double len = 0;
    for (const auto& iv : ref.Intervals(o, d, 64))
    {
      len += iv.T1 - iv.T0;
    }
    EXPECT_NEAR(len, 1.0, 1e-12);
  }
  {
    Shear sh;
    Mesh m = CurvedMesh(sh, VTK_BEZIER_TETRAHEDRON);
    vtkNew<vtkDoubleArray> w;
    w->SetNumberOfValues(m.Points->GetNumberOfPoints());
    w->Fill(1);
    w->SetValue(5, 0.9);
    m.Grid->GetPointData()->SetRationalWeights(w);
    EXPECT_FALSE(ref.Build(m.Grid, m.F, false, prop, {}, err));
    EXPECT_NE(err.find("rational"), std::string::npos) << err;
  }
  {
    Mesh m = CubeMesh();
    vtkNew<vtkDoubleArray> v;
    v->SetNumberOfComponents(3);
    v->SetNumberOfTuples(m.Points->GetNumberOfPoints());
    EXPECT_FALSE(ref.Build(m.Grid, v, false, prop, {}, err));
    EXPECT_NE(err.find("one component"), std::string::npos) << err;
    cqref::Options bad;
    bad.Tolerance = 0;
    EXPECT_FALSE(ref.Build(m.Grid, m.F, false, prop, bad, err));
  }
}

// Pixels gives the same bits with one and two threads.
TEST(MarchReference, PixelsDeterministicAcrossThreads)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  auto prop = Property({ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } },
    { { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 }, { 1.2, 0, 0, 1 } }, 0.3);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop);
  vtkNew<vtkCamera> cam;
  double c[3];
  const double X[3] = { 0.4, 0.4, 0.4 };
  sh.Phi(X, c);
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + 2, c[1] + 1.5, c[2] + 3);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(40);
  const int w = 24, h = 16;
  std::vector<int> px;
  for (int k = 0; k < w * h; k += 3)
  {
    px.push_back(k);
  }
  vtkSMPTools::Initialize(1);
  const std::vector<cqref::PixelResult> one = ref.Pixels(cam, w, h, px);
  vtkSMPTools::Initialize(2);
  const std::vector<cqref::PixelResult> two = ref.Pixels(cam, w, h, px);
  vtkSMPTools::Initialize(0);
  ASSERT_EQ(one.size(), two.size());
  int hits = 0;
  for (size_t k = 0; k < one.size(); ++k)
  {
    EXPECT_EQ(std::memcmp(one[k].RGBA, two[k].RGBA, sizeof one[k].RGBA), 0) << k;
    EXPECT_EQ(std::memcmp(one[k].Coarse, two[k].Coarse, sizeof one[k].Coarse), 0) << k;
    EXPECT_EQ(one[k].Evaluations, two[k].Evaluations);
    hits += one[k].RGBA[3] > 0;
  }
  EXPECT_GT(hits, 10);
}

// ---------------------------------------------------------------- lit volumes

struct Material
{
  double Ambient, Diffuse, Specular, Power;
};

vtkSmartPointer<vtkVolumeProperty> Shaded(vtkSmartPointer<vtkVolumeProperty> p, const Material& m)
{
  p->ShadeOn();
  p->SetAmbient(m.Ambient);
  p->SetDiffuse(m.Diffuse);
  p->SetSpecular(m.Specular);
  p->SetSpecularPower(m.Power);
  return p;
}

vtkSmartPointer<vtkPiecewiseFunction> Function(const std::vector<std::array<double, 2>>& nodes)
{
  auto f = vtkSmartPointer<vtkPiecewiseFunction>::New();
  for (const auto& n : nodes)
  {
    f->AddPoint(n[0], n[1]);
  }
  return f;
}

LD Dot3(const LD a[3], const LD b[3])
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// The model's D and S for the gradient g on a ray of unit direction d, light
// l (unit): n = g / |g| turned to face v = -d, h = (l + v) / |l + v|.
// flipped: n was turned.
void LitTerms(const LD g[3], const double l[3], const double d[3], const Material& m, LD& D, LD& S,
  bool* flipped = nullptr)
{
  const LD gm = std::sqrt(Dot3(g, g));
  D = m.Ambient;
  S = 0;
  if (!(gm > 0))
  {
    return;
  }
  LD n[3], v[3], L[3], h[3];
  for (int c = 0; c < 3; ++c)
  {
    n[c] = g[c] / gm;
    v[c] = -d[c];
    L[c] = l[c];
    h[c] = L[c] + v[c];
  }
  const bool turn = Dot3(n, v) < 0;
  for (int c = 0; c < 3 && turn; ++c)
  {
    n[c] = -n[c];
  }
  if (flipped)
  {
    *flipped = turn;
  }
  const LD hn = std::sqrt(Dot3(h, h));
  D += m.Diffuse * std::max(0.0L, Dot3(n, L));
  const LD nh = hn > 0 ? Dot3(n, h) / hn : 0;
  S = nh > 0 ? m.Specular * std::pow(nh, static_cast<LD>(m.Power)) : 0;
}

// A linear field has one gradient, so along a ray D and S are constants and
// the lit integral is the unlit one with colour c D + S: with a constant
// colour, (c D + S) A with A from the closed-form tau. Four random lights (one
// given 3x too long: Build normalises it), both sides of n.l and n.v.
TEST(MarchReference, LitLinearFieldClosedForm)
{
  Mesh m = CubeMesh();
  const double u = 0.5, a0 = 0.1, a1 = 0.6, col[3] = { 0.6, 0.35, 0.15 };
  const Material mat{ 0.15, 0.55, 0.4, 7.5 };
  const LD g[3] = { LinG[0], LinG[1], LinG[2] };
  double maxErr = 0;
  int dark = 0, specular = 0, flips = 0, used = 0;
  for (int light = 0; light < 4; ++light)
  {
    double l[3];
    RandomDirection(l);
    cqref::Options opt;
    for (int c = 0; c < 3; ++c)
    {
      opt.ToLight[c] = light == 3 ? 3 * l[c] : l[c];
    }
    auto prop =
      Shaded(Property({ { 0, a0 }, { 1, a1 } }, { { 0, col[0], col[1], col[2] } }, u), mat);
    cqref::MarchReference ref;
    BuildOrDie(ref, m.Grid, m.F, false, prop, opt);
    for (int n = 0; n < 15; ++n)
    {
      const CubeRay ray = RandomCubeRay();
      ASSERT_TRUE(ray.Hit);
      LD D = 0, S = 0;
      bool flipped = false;
      LitTerms(g, l, ray.D, mat, D, S, &flipped);
      const LD tau = LinearTau(a0 + (a1 - a0) * ray.P, (a1 - a0) * ray.Q, ray.S0, ray.S1, u);
      const LD A = -std::expm1(-tau);
      const cqref::PixelResult r = ref.Ray(ray.O, ray.D);
      EXPECT_TRUE(r.Converged);
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[3] - A)));
      for (int c = 0; c < 3; ++c)
      {
        maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[c] - (col[c] * D + S) * A)));
      }
      dark += D == mat.Ambient;
      specular += S > 1e-3L;
      flips += flipped;
      ++used;
    }
  }
  std::printf("[measured] lit linear field: %d rays (%d n.l <= 0, %d specular, %d n turned), "
              "max |RGBA - exact| %.3g\n",
    used, dark, specular, flips, maxErr);
  EXPECT_GE(dark, 5);
  EXPECT_GE(specular, 5);
  EXPECT_GE(flips, 5);
  EXPECT_GE(used - flips, 5);
  EXPECT_LT(maxErr, 1e-12);
}

// The same with a colour ramp and an opacity with a corner: the lit
// reference against the unlit one whose colour nodes are c_i D + S (c D + S
// is affine in c, so it is the same piecewise linear map), per ray.
TEST(MarchReference, LitLinearFieldMatchesUnlitWithLitColours)
{
  Mesh m = CubeMesh();
  const double u = 0.4;
  const Material mat{ 0.2, 0.5, 0.3, 12 };
  const std::vector<std::array<double, 2>> opacity{ { 0, 0.1 }, { 0.5, 0.7 }, { 1, 0.3 } };
  const std::vector<std::array<double, 4>> colour{ { 0, 0.1, 0.5, 0.6 }, { 1, 0.6, 0.2, 0.3 } };
  cqref::Options opt;
  RandomDirection(opt.ToLight);
  cqref::MarchReference lit;
  BuildOrDie(lit, m.Grid, m.F, false, Shaded(Property(opacity, colour, u), mat), opt);
  const LD g[3] = { LinG[0], LinG[1], LinG[2] };
  double maxErr = 0, maxSpan = 0;
  for (int n = 0; n < 12; ++n)
  {
    const CubeRay ray = RandomCubeRay();
    ASSERT_TRUE(ray.Hit);
    LD D = 0, S = 0;
    LitTerms(g, opt.ToLight, ray.D, mat, D, S);
    std::vector<std::array<double, 4>> litColour = colour;
    for (auto& node : litColour)
    {
      for (int c = 1; c < 4; ++c)
      {
        node[c] = static_cast<double>(node[c] * D + S); // <= 0.6 0.7 + 0.3: not clamped
      }
    }
    cqref::MarchReference unlit;
    BuildOrDie(unlit, m.Grid, m.F, false, Property(opacity, litColour, u));
    const cqref::PixelResult a = lit.Ray(ray.O, ray.D), b = unlit.Ray(ray.O, ray.D);
    EXPECT_TRUE(a.Converged && b.Converged);
    for (int c = 0; c < 4; ++c)
    {
      maxErr = std::max(maxErr, std::fabs(a.RGBA[c] - b.RGBA[c]));
    }
    maxSpan = std::max(maxSpan, static_cast<double>(std::fabs(ray.Q * (ray.S1 - ray.S0))));
  }
  std::printf("[measured] lit ramp vs unlit with lit colours: max |RGBA diff| %.3g (field spans "
              "up to %.2f along a ray)\n",
    maxErr, maxSpan);
  EXPECT_GT(maxSpan, 0.2);  // the colour and the opacity's corner vary along the rays
  EXPECT_LT(maxErr, 1e-13); // both converge to 1e-13 per piece; the colours differ by rounding
}

// A gradient opacity g that is a constant g0 scales the opacity by g0 (the
// curved mesh, a quadratic field: the gradient varies); g0 > 1 is clamped to
// 1: the plain result; and it applies without Shade.
TEST(MarchReference, ConstantGradientOpacityScalesOpacity)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  const std::vector<std::array<double, 2>> opacity{ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } };
  const std::vector<std::array<double, 4>> colour{ { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 },
    { 1.2, 0, 0, 1 } };
  const double u = 0.3;
  cqref::MarchReference plain;
  BuildOrDie(plain, m.Grid, m.F, false, Property(opacity, colour, u));
  for (double g0 : { 0.45, 1.7 })
  {
    auto prop = Property(opacity, colour, u);
    prop->SetGradientOpacity(Function({ { 0, g0 }, { 50, g0 } }));
    std::vector<std::array<double, 2>> scaled = opacity;
    for (auto& node : scaled)
    {
      node[1] *= std::min(g0, 1.0);
    }
    cqref::MarchReference withG, byScale;
    BuildOrDie(withG, m.Grid, m.F, false, prop);
    BuildOrDie(byScale, m.Grid, m.F, false, Property(scaled, colour, u));
    double maxErr = 0, maxPlain = 0, maxA = 0;
    for (int n = 0; n < 12; ++n)
    {
      double x[3], X[3], d[3];
      RandomCurvedPoint(sh, n % 2, x, X);
      RandomDirection(d);
      const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
      const cqref::PixelResult a = withG.Ray(o, d), b = byScale.Ray(o, d), c = plain.Ray(o, d);
      EXPECT_TRUE(a.Converged && b.Converged);
      for (int k = 0; k < 4; ++k)
      {
        maxErr = std::max(maxErr, std::fabs(a.RGBA[k] - b.RGBA[k]));
        maxPlain = std::max(maxPlain, std::fabs(a.RGBA[k] - c.RGBA[k]));
      }
      maxA = std::max(maxA, a.RGBA[3]);
    }
    std::printf(
      "[measured] gradient opacity %.2f: max |RGBA - scaled opacity| %.3g, vs none %.3g\n", g0,
      maxErr, maxPlain);
    EXPECT_GT(maxA, 0.05);
    EXPECT_LT(maxErr, 1e-13); // the same pieces; a(f) g0 and the scaled nodes differ by rounding
    if (g0 < 1)
    {
      EXPECT_GT(maxPlain, 1e-2); // it does apply
    }
  }
}

// Cell data has no gradient inside an element: D = Ambient, S = 0 and the
// gradient opacity is g(0), so the lit result is the unlit one with colours
// times Ambient and the opacity times g(0).
TEST(MarchReference, LitCellDataIsAmbient)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  vtkNew<vtkDoubleArray> cf;
  cf->InsertNextValue(0.25);
  cf->InsertNextValue(0.75);
  const double u = 0.6, g0 = 0.6;
  const Material mat{ 0.35, 0.6, 0.8, 5 };
  auto prop =
    Shaded(Property({ { 0, 0 }, { 1, 0.8 } }, { { 0, 1, 0, 0 }, { 1, 0, 0, 1 } }, u), mat);
  prop->SetGradientOpacity(Function({ { 0, g0 }, { 1, 1 } }));
  auto ambient = Property(
    { { 0, 0 }, { 1, 0.8 * g0 } }, { { 0, mat.Ambient, 0, 0 }, { 1, 0, 0, mat.Ambient } }, u);
  cqref::Options opt;
  opt.ToLight[0] = 0.6;
  opt.ToLight[2] = 0.8;
  cqref::MarchReference lit, expect;
  BuildOrDie(lit, m.Grid, cf, true, prop, opt);
  BuildOrDie(expect, m.Grid, cf, true, ambient);
  double maxErr = 0, maxA = 0;
  for (int n = 0; n < 12; ++n)
  {
    double x[3], X[3], d[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    RandomDirection(d);
    const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
    const cqref::PixelResult a = lit.Ray(o, d), b = expect.Ray(o, d);
    for (int k = 0; k < 4; ++k)
    {
      maxErr = std::max(maxErr, std::fabs(a.RGBA[k] - b.RGBA[k]));
    }
    maxA = std::max(maxA, a.RGBA[3]);
  }
  std::printf("[measured] lit cell data: max |RGBA - ambient| %.3g\n", maxErr);
  EXPECT_GT(maxA, 0.1);
  EXPECT_LT(maxErr, 1e-13);
}

// Without Shade and without an enabled gradient opacity the material, a
// disabled gradient opacity and ToLight change no bit; Shade does change it.
TEST(MarchReference, UnlitPropertyBitIdentical)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  const std::vector<std::array<double, 2>> opacity{ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } };
  const std::vector<std::array<double, 4>> colour{ { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 },
    { 1.2, 0, 0, 1 } };
  auto plainProp = Property(opacity, colour, 0.3);
  auto decorated = Shaded(Property(opacity, colour, 0.3), { 0.4, 0.3, 0.9, 2 });
  decorated->SetGradientOpacity(Function({ { 0, 0.1 }, { 1, 0.9 } }));
  decorated->DisableGradientOpacityOn();
  decorated->ShadeOff();
  cqref::Options moved;
  moved.ToLight[0] = 1;
  moved.ToLight[2] = 0;
  cqref::MarchReference plain, same, lit;
  BuildOrDie(plain, m.Grid, m.F, false, plainProp);
  BuildOrDie(same, m.Grid, m.F, false, decorated, moved);
  decorated->ShadeOn();
  BuildOrDie(lit, m.Grid, m.F, false, decorated, moved);
  vtkNew<vtkCamera> cam;
  double c[3];
  const double X[3] = { 0.4, 0.4, 0.4 };
  sh.Phi(X, c);
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + 2, c[1] + 1.5, c[2] + 3);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(40);
  const int w = 16, h = 12;
  std::vector<int> px;
  for (int k = 0; k < w * h; ++k)
  {
    px.push_back(k);
  }
  const std::vector<cqref::PixelResult> a = plain.Pixels(cam, w, h, px);
  const std::vector<cqref::PixelResult> b = same.Pixels(cam, w, h, px);
  const std::vector<cqref::PixelResult> l = lit.Pixels(cam, w, h, px);
  int hits = 0;
  double litDiff = 0;
  for (size_t k = 0; k < a.size(); ++k)
  {
    EXPECT_EQ(std::memcmp(a[k].RGBA, b[k].RGBA, sizeof a[k].RGBA), 0) << k;
    EXPECT_EQ(std::memcmp(a[k].Coarse, b[k].Coarse, sizeof a[k].Coarse), 0) << k;
    EXPECT_EQ(a[k].Evaluations, b[k].Evaluations) << k;
    hits += a[k].RGBA[3] > 0.01;
    for (int q = 0; q < 3; ++q)
    {
      litDiff = std::max(litDiff, std::fabs(a[k].RGBA[q] - l[k].RGBA[q]));
    }
  }
  EXPECT_GT(hits, 10);
  EXPECT_GT(litDiff, 0.05);
  // Shade needs a light.
  cqref::Options none;
  none.ToLight[2] = 0;
  std::string err;
  EXPECT_FALSE(lit.Build(m.Grid, m.F, false, decorated, none, err));
  EXPECT_NE(err.find("ToLight"), std::string::npos) << err;
}

// The analytic gradient of the curved mesh's field: x = phi(X) with
// dx/dX = R M, M = I + k e_z (X1, X0, 0), so grad_x f = R M^-T grad_X f.
void CurvedGradient(const Shear& sh, const LD X[3], LD g[3])
{
  const LD gX[3] = { 0.5L - 0.1L * X[1], 0.3L * X[2] - 0.1L * X[0], 0.3L * X[1] + 0.8L * X[2] };
  const LD k = sh.K;
  const LD v[3] = { gX[0] - k * X[1] * gX[2], gX[1] - k * X[0] * gX[2], gX[2] };
  for (int i = 0; i < 3; ++i)
  {
    g[i] = sh.R[3 * i] * v[0] + sh.R[3 * i + 1] * v[1] + sh.R[3 * i + 2] * v[2];
  }
}

// Gradient (J^-T grad_xi f of the nodal map) against the closed form.
TEST(MarchReference, GradientMatchesClosedForm)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, Property({ { 0, 0.5 }, { 1, 0.5 } }, { { 0, 1, 1, 1 } }, 1));
  double maxErr = 0;
  for (int n = 0; n < 200; ++n)
  {
    double x[3], X[3], xi[3], g[3];
    RandomCurvedPoint(sh, n % 2, x, X);
    long long cell = -1;
    ASSERT_TRUE(ref.Locate(x, cell, xi));
    ASSERT_TRUE(ref.Gradient(cell, xi, g));
    const LD XL[3] = { X[0], X[1], X[2] };
    LD exact[3];
    CurvedGradient(sh, XL, exact);
    for (int c = 0; c < 3; ++c)
    {
      maxErr = std::max(maxErr, static_cast<double>(std::fabs(g[c] - exact[c])));
    }
  }
  std::printf("[measured] gradient: max |grad f - exact| %.3g\n", maxErr);
  EXPECT_LT(maxErr, 1e-12); // xi to ~1e-15, an O(1) Jacobian
  double g[3];
  const double xi[3] = { 0.25, 0.25, 0.25 };
  EXPECT_FALSE(ref.Gradient(7, xi, g));
}

// Gauss-Legendre nodes and weights on [0, 1] in long double (Newton on P_n).
void GaussLegendre(int n, std::vector<LD>& x, std::vector<LD>& w)
{
  x.assign(n, 0);
  w.assign(n, 0);
  const LD pi = 3.141592653589793238462643383279502884L;
  for (int i = 0; i < n; ++i)
  {
    LD z = std::cos(pi * (i + 0.75L) / (n + 0.5L)), dp = 0;
    for (int it = 0; it < 100; ++it)
    {
      LD p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k)
      {
        const LD p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const LD dz = p1 / dp;
      z -= dz;
      if (std::fabs(dz) < 1e-19L)
      {
        break;
      }
    }
    x[i] = (1 - z) / 2;
    w[i] = 1 / ((1 - z * z) * dp * dp);
  }
}

// The lit integral along one ray of the curved mesh, from the closed-form
// pieces and the analytic field and gradient: every piece cut where n.l,
// n.h, n.v (the turn) or |grad f| - a node of g change sign (2000 samples,
// bisection in long double), then composite Gauss-Legendre (8 nodes, the
// optical depth at each node by a Gauss-Legendre rule of its own).
struct LitExact
{
  const Shear& Sh;
  Material Mat;
  double L[3];
  std::vector<std::array<double, 2>> G; // gradient opacity nodes
  double U;
  int Cuts[4] = { 0, 0, 0, 0 }; // n.l, n.h, turn, g nodes

  // Opacity 0.1 + 0.35 f, colour (0.9, 0.2, 0.1) at 0 to (0.1, 0.5, 0.9) at 2.
  static LD Alpha(LD f) { return 0.1L + 0.35L * f; }
  static void Colour(LD f, LD c[3])
  {
    const LD s = f / 2;
    c[0] = 0.9L + (0.1L - 0.9L) * s;
    c[1] = 0.2L + (0.5L - 0.2L) * s;
    c[2] = 0.1L + (0.9L - 0.1L) * s;
  }
  LD GValue(LD m) const
  {
    if (m <= this->G.front()[0])
    {
      return this->G.front()[1];
    }
    for (size_t k = 0; k + 1 < this->G.size(); ++k)
    {
      if (m <= this->G[k + 1][0])
      {
        const LD s = (m - this->G[k][0]) / (this->G[k + 1][0] - this->G[k][0]);
        return this->G[k][1] + s * (this->G[k + 1][1] - this->G[k][1]);
      }
    }
    return this->G.back()[1];
  }
  void At(const Quad X[3], const double d[3], LD t, LD& sigma, LD c[3]) const
  {
    const LD Xt[3] = { Eval(X[0], t), Eval(X[1], t), Eval(X[2], t) };
    const LD f =
      0.2L + 0.5L * Xt[0] + 0.3L * Xt[1] * Xt[2] + 0.4L * Xt[2] * Xt[2] - 0.1L * Xt[0] * Xt[1];
    LD g[3];
    CurvedGradient(this->Sh, Xt, g);
    const LD gv = std::min(1.0L, std::max(0.0L, this->GValue(std::sqrt(Dot3(g, g)))));
    sigma = -std::log1p(-Alpha(f) * gv) / this->U;
    LD D, S;
    LitTerms(g, this->L, d, this->Mat, D, S);
    Colour(f, c);
    for (int k = 0; k < 3; ++k)
    {
      c[k] = c[k] * D + S;
    }
  }
  // The signed quantities whose sign changes are the integrand's corners.
  void Signs(const Quad X[3], const double d[3], LD t, LD q[8], int& nq) const
  {
    const LD Xt[3] = { Eval(X[0], t), Eval(X[1], t), Eval(X[2], t) };
    LD g[3];
    CurvedGradient(this->Sh, Xt, g);
    const LD v[3] = { -d[0], -d[1], -d[2] };
    LD l[3], h[3];
    for (int c = 0; c < 3; ++c)
    {
      l[c] = this->L[c];
      h[c] = l[c] + v[c];
    }
    q[0] = Dot3(g, l);
    q[1] = Dot3(g, h);
    q[2] = Dot3(g, v);
    nq = 3;
    for (const auto& node : this->G)
    {
      q[nq++] = std::sqrt(Dot3(g, g)) - node[0];
    }
  }
  void Integrate(const double o[3], const double d[3], int panels, LD rgba[4])
  {
    Quad X[3];
    this->Sh.RayInX(o, d, X);
    std::vector<LD> gx, gw;
    GaussLegendre(8, gx, gw);
    LD tau = 0, rgb[3] = { 0, 0, 0 };
    for (const Piece& p : CurvedPieces(this->Sh, o, d))
    {
      std::vector<LD> cuts{ p.T0, p.T1 };
      constexpr int N = 2000;
      LD qa[8], qb[8];
      int nq = 0;
      this->Signs(X, d, p.T0, qa, nq);
      for (int k = 1; k <= N; ++k)
      {
        const LD ta = p.T0 + (p.T1 - p.T0) * (k - 1) / N, tb = p.T0 + (p.T1 - p.T0) * k / N;
        this->Signs(X, d, tb, qb, nq);
        for (int j = 0; j < nq; ++j)
        {
          if ((qa[j] < 0) == (qb[j] < 0))
          {
            continue;
          }
          LD lo = ta, hi = tb;
          for (int it = 0; it < 80; ++it)
          {
            const LD mid = (lo + hi) / 2;
            LD qm[8];
            int nm = 0;
            this->Signs(X, d, mid, qm, nm);
            ((qm[j] < 0) == (qa[j] < 0) ? lo : hi) = mid;
          }
          cuts.push_back((lo + hi) / 2);
          ++this->Cuts[std::min(j, 3)];
        }
        std::copy(qb, qb + nq, qa);
      }
      std::sort(cuts.begin(), cuts.end());
      for (size_t k = 0; k + 1 < cuts.size(); ++k)
      {
        const LD a = cuts[k], hgt = (cuts[k + 1] - a) / panels;
        for (int pn = 0; pn < panels; ++pn)
        {
          const LD s0 = a + pn * hgt;
          LD panelTau = 0;
          for (int i = 0; i < 8; ++i)
          {
            const LD xi = s0 + gx[i] * hgt;
            LD inner = 0;
            for (int j = 0; j < 8; ++j)
            {
              LD sj, cj[3];
              this->At(X, d, s0 + gx[j] * (xi - s0), sj, cj);
              inner += gw[j] * sj;
            }
            LD si, ci[3];
            this->At(X, d, xi, si, ci);
            const LD Ti = std::exp(-(tau + inner * (xi - s0)));
            for (int c = 0; c < 3; ++c)
            {
              rgb[c] += gw[i] * hgt * si * ci[c] * Ti;
            }
            panelTau += gw[i] * si;
          }
          tau += panelTau * hgt;
        }
      }
    }
    std::copy(rgb, rgb + 3, rgba);
    rgba[3] = -std::expm1(-tau);
  }
};

// The lit integral with a gradient opacity on the curved mesh (quadratic
// field, curved elements: the gradient turns along the rays) against the
// independent one above; random lights so that n.l and n.h cross 0.
TEST(MarchReference, LitCurvedMeshIndependentQuadrature)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  const Material mat{ 0.2, 0.6, 0.5, 6.5 };
  const std::vector<std::array<double, 2>> gNodes{ { 0.3, 0.2 }, { 0.6, 1.0 }, { 0.8, 0.5 },
    { 5, 0.5 } };
  const double u = 0.5;
  auto prop = Shaded(Property({ { 0, static_cast<double>(LitExact::Alpha(0)) },
                                { 2, static_cast<double>(LitExact::Alpha(2)) } },
                       { { 0, 0.9, 0.2, 0.1 }, { 2, 0.1, 0.5, 0.9 } }, u),
    mat);
  auto gf = Function(gNodes);
  prop->SetGradientOpacity(gf);
  double maxErr = 0, maxSelf = 0, maxQuad = 0, maxA = 0;
  int used = 0;
  int cuts[4] = { 0, 0, 0, 0 };
  for (int light = 0; light < 3; ++light)
  {
    cqref::Options opt;
    RandomDirection(opt.ToLight);
    cqref::MarchReference ref;
    BuildOrDie(ref, m.Grid, m.F, false, prop, opt);
    LitExact exact{ sh, mat, { opt.ToLight[0], opt.ToLight[1], opt.ToLight[2] }, gNodes, u };
    for (int n = 0; n < 8; ++n)
    {
      double x[3], X[3], d[3];
      RandomCurvedPoint(sh, n % 2, x, X);
      RandomDirection(d);
      const double o[3] = { x[0] - 3 * d[0], x[1] - 3 * d[1], x[2] - 3 * d[2] };
      LD e8[4], e16[4];
      exact.Integrate(o, d, 8, e8);
      std::fill(exact.Cuts, exact.Cuts + 4, 0);
      exact.Integrate(o, d, 16, e16);
      for (int k = 0; k < 4; ++k)
      {
        cuts[k] += exact.Cuts[k];
      }
      std::fill(exact.Cuts, exact.Cuts + 4, 0);
      const cqref::PixelResult r = ref.Ray(o, d);
      EXPECT_TRUE(r.Converged);
      for (int k = 0; k < 4; ++k)
      {
        maxQuad = std::max(maxQuad, static_cast<double>(std::fabs(e8[k] - e16[k])));
        maxErr = std::max(maxErr, static_cast<double>(std::fabs(r.RGBA[k] - e16[k])));
      }
      maxSelf = std::max(maxSelf, r.SelfDifference);
      maxA = std::max(maxA, r.RGBA[3]);
      ++used;
    }
  }
  std::printf("[measured] lit curved mesh: %d rays, cuts n.l %d, n.h %d, turn %d, g nodes %d; "
              "max |RGBA - exact| %.3g, SelfDifference %.3g, quadrature 8 vs 16 panels %.3g\n",
    used, cuts[0], cuts[1], cuts[2], cuts[3], maxErr, maxSelf, maxQuad);
  EXPECT_GT(maxA, 0.1);
  for (int k = 0; k < 4; ++k)
  {
    EXPECT_GE(cuts[k], 2) << "corner kind " << k << " is exercised";
  }
  EXPECT_LT(maxQuad, 1e-14); // the yardstick itself
  EXPECT_LT(maxErr, 1e-12);
  EXPECT_LT(maxSelf, 1e-12);
}

// The headlight is minus the ray through the image's middle: for odd sizes
// the middle pixel's ray, bit for bit; and the view direction.
TEST(MarchReference, HeadlightIsTheCentralRay)
{
  for (bool parallel : { false, true })
  {
    vtkNew<vtkCamera> cam;
    cam->SetPosition(1, 2, 5);
    cam->SetFocalPoint(0.3, -0.4, 0.2);
    cam->SetViewUp(0, 1, 0);
    cam->SetViewAngle(35);
    cam->SetParallelProjection(parallel);
    double l[3], o[3], d[3];
    cqref::MarchReference::Headlight(cam, 7, 5, l);
    cqref::MarchReference::PixelRay(cam, 7, 5, 3, 2, o, d);
    double f[3] = { 0.3 - 1, -0.4 - 2, 0.2 - 5 };
    const double fn = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_EQ(l[c], -d[c]) << parallel;
      EXPECT_NEAR(l[c], -f[c] / fn, 1e-15) << parallel;
    }
  }
}

// Lit pixels (Shade and a gradient opacity) give the same bits with one and
// two threads.
TEST(MarchReference, LitPixelsDeterministicAcrossThreads)
{
  Shear sh;
  Mesh m = CurvedMesh(sh, VTK_QUADRATIC_TETRA);
  auto prop = Shaded(Property({ { 0.2, 0.05 }, { 0.6, 0.6 }, { 1.2, 0.2 } },
                       { { 0.2, 1, 0, 0 }, { 0.7, 0, 1, 0 }, { 1.2, 0, 0, 1 } }, 0.3),
    { 0.1, 0.7, 0.2, 10 });
  prop->SetGradientOpacity(Function({ { 0.3, 0.2 }, { 0.8, 1 } }));
  vtkNew<vtkCamera> cam;
  double c[3];
  const double X[3] = { 0.4, 0.4, 0.4 };
  sh.Phi(X, c);
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + 2, c[1] + 1.5, c[2] + 3);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(40);
  const int w = 24, h = 16;
  cqref::Options opt;
  cqref::MarchReference::Headlight(cam, w, h, opt.ToLight);
  cqref::MarchReference ref;
  BuildOrDie(ref, m.Grid, m.F, false, prop, opt);
  std::vector<int> px;
  for (int k = 0; k < w * h; k += 3)
  {
    px.push_back(k);
  }
  vtkSMPTools::Initialize(1);
  const std::vector<cqref::PixelResult> one = ref.Pixels(cam, w, h, px);
  vtkSMPTools::Initialize(2);
  const std::vector<cqref::PixelResult> two = ref.Pixels(cam, w, h, px);
  vtkSMPTools::Initialize(0);
  int hits = 0;
  for (size_t k = 0; k < one.size(); ++k)
  {
    EXPECT_EQ(std::memcmp(one[k].RGBA, two[k].RGBA, sizeof one[k].RGBA), 0) << k;
    EXPECT_EQ(std::memcmp(one[k].Coarse, two[k].Coarse, sizeof one[k].Coarse), 0) << k;
    hits += one[k].RGBA[3] > 0;
  }
  EXPECT_GT(hits, 10);
}

}
