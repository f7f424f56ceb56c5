// SPDX-License-Identifier: BSD-3-Clause
#include "cqMarchReference.h"

#include "vtkCamera.h"
#include "vtkCellType.h"
#include "vtkCellTypes.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkGenericCell.h"
#include "vtkIdList.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <mutex>
#include <sstream>

namespace cqref
{
namespace
{

// Edge nodes 4..9 of the contract's node order.
constexpr int Edges[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

// Newton stops at a residual of this much of the element size (the contract).
constexpr double ResidualTolerance = 1e-14;
// A converged preimage farther outside than this (barycentric) may be a spurious
// root of the extended quadratic map, so the next start point is tried.
constexpr double NearOutside = 0.5;
// Bisection on the location stops at this much of the mesh diagonal.
constexpr double TransitionTolerance = 1e-14;
// Panels of larger optical depth are split before the doubling starts, so no
// panel is stiff whatever the unit distance.
constexpr double MaxPanelDepth = 0.5;
// Below this transmittance nothing left can change a double result (colours
// are O(1)), so the rest of a piece is not integrated. Not an early ray
// termination in the sense of the filters (1e-6): 34 orders further down.
constexpr long double NegligibleTransmittance = 1e-40L;

// The 4-stage Gauss-Legendre collocation method on [0, 1]: nodes C, weights B,
// and A[i][j] = integral_0^C[i] of the j-th Lagrange basis polynomial, so that
// tau at the nodes follows from sigma at the nodes (the method is explicit here
// because sigma does not depend on tau).
struct GaussTableau
{
  long double C[4], B[4], A[4][4];
  GaussTableau()
  {
    const long double r = std::sqrt(6.0L / 5.0L);
    const long double x[4] = { -std::sqrt(3.0L / 7.0L + 2.0L / 7.0L * r),
      -std::sqrt(3.0L / 7.0L - 2.0L / 7.0L * r), std::sqrt(3.0L / 7.0L - 2.0L / 7.0L * r),
      std::sqrt(3.0L / 7.0L + 2.0L / 7.0L * r) };
    const long double s30 = std::sqrt(30.0L);
    const long double w[4] = { (18 - s30) / 36, (18 + s30) / 36, (18 + s30) / 36, (18 - s30) / 36 };
    for (int i = 0; i < 4; ++i)
    {
      this->C[i] = (1 + x[i]) / 2;
      this->B[i] = w[i] / 2;
    }
    for (int j = 0; j < 4; ++j)
    {
      // Monomial coefficients of l_j(x) = prod_{k != j} (x - C_k) / (C_j - C_k).
      long double p[4] = { 1, 0, 0, 0 };
      int deg = 0;
      for (int k = 0; k < 4; ++k)
      {
        if (k == j)
        {
          continue;
        }
        const long double den = this->C[j] - this->C[k];
        for (int d = deg + 1; d >= 0; --d)
        {
          const long double lower = d > 0 ? p[d - 1] : 0;
          p[d] = (lower - this->C[k] * (d <= deg ? p[d] : 0)) / den;
        }
        ++deg;
      }
      for (int i = 0; i < 4; ++i)
      {
        long double v = 0, xp = this->C[i];
        for (int d = 0; d < 4; ++d)
        {
          v += p[d] * xp / (d + 1);
          xp *= this->C[i];
        }
        this->A[i][j] = v;
      }
    }
  }
};
const GaussTableau Gauss;

// One element in nodal form, coordinates relative to its corner 0 so that
// residuals carry round-off of the element's size, not of its position.
struct Element
{
  double O[3];
  double X[10][3];
  double F[10];     // nodal field; F[0] is the value for cell data
  double Box[6];    // control-point box (world), padded for round-off
  double Size;      // its diagonal
  double Minv[9];   // inverse of the corner edge matrix: the linear-tet guess
  double Reject[4]; // a corner-tet barycentric below this: outside (see Inside)
  bool HasMinv;
  bool Constant;  // one field value (cell data, or equal nodal values)
  double DfNoise; // |df/dt| below this is round-off, not a slope
};

double MaxAbs3(const double v[3])
{
  return std::max(std::fabs(v[0]), std::max(std::fabs(v[1]), std::fabs(v[2])));
}

bool Inverse3(const double m[9], double inv[9])
{
  const double c0 = m[4] * m[8] - m[5] * m[7];
  const double c1 = m[5] * m[6] - m[3] * m[8];
  const double c2 = m[3] * m[7] - m[4] * m[6];
  const double det = m[0] * c0 + m[1] * c1 + m[2] * c2;
  if (!(std::fabs(det) > 0) || !std::isfinite(det))
  {
    return false;
  }
  const double id = 1 / det;
  inv[0] = c0 * id;
  inv[1] = (m[2] * m[7] - m[1] * m[8]) * id;
  inv[2] = (m[1] * m[5] - m[2] * m[4]) * id;
  inv[3] = c1 * id;
  inv[4] = (m[0] * m[8] - m[2] * m[6]) * id;
  inv[5] = (m[2] * m[3] - m[0] * m[5]) * id;
  inv[6] = c2 * id;
  inv[7] = (m[1] * m[6] - m[0] * m[7]) * id;
  inv[8] = (m[0] * m[4] - m[1] * m[3]) * id;
  for (int k = 0; k < 9; ++k)
  {
    if (!std::isfinite(inv[k]))
    {
      return false;
    }
  }
  return true;
}

void Barycentrics(const double xi[3], double L[4])
{
  L[0] = 1 - xi[0] - xi[1] - xi[2];
  L[1] = xi[0];
  L[2] = xi[1];
  L[3] = xi[2];
}

double MinBarycentric(const double xi[3])
{
  double L[4];
  Barycentrics(xi, L);
  return std::min(std::min(L[0], L[1]), std::min(L[2], L[3]));
}

// x(xi) (local) and the Jacobian dx/dxi, row-major J[3 * row + col], of the
// quadratic map: corners L_i (2 L_i - 1), edge nodes 4 L_a L_b.
void Map(const Element& e, const double xi[3], double x[3], double J[9])
{
  double L[4];
  Barycentrics(xi, L);
  double g[4][3] = {};
  x[0] = x[1] = x[2] = 0;
  for (int i = 0; i < 4; ++i)
  {
    const double w = L[i] * (2 * L[i] - 1), d = 4 * L[i] - 1;
    for (int c = 0; c < 3; ++c)
    {
      x[c] += w * e.X[i][c];
      g[i][c] += d * e.X[i][c];
    }
  }
  for (int k = 0; k < 6; ++k)
  {
    const int a = Edges[k][0], b = Edges[k][1];
    const double w = 4 * L[a] * L[b];
    for (int c = 0; c < 3; ++c)
    {
      x[c] += w * e.X[4 + k][c];
      g[a][c] += 4 * L[b] * e.X[4 + k][c];
      g[b][c] += 4 * L[a] * e.X[4 + k][c];
    }
  }
  for (int c = 0; c < 3; ++c)
  {
    for (int k = 0; k < 3; ++k)
    {
      J[3 * c + k] = g[k + 1][c] - g[0][c];
    }
  }
}

// The nodal field and its gradient with respect to xi.
double FieldAndGradient(const Element& e, const double xi[3], double grad[3])
{
  double L[4];
  Barycentrics(xi, L);
  double g[4] = {};
  double f = 0;
  for (int i = 0; i < 4; ++i)
  {
    f += L[i] * (2 * L[i] - 1) * e.F[i];
    g[i] += (4 * L[i] - 1) * e.F[i];
  }
  for (int k = 0; k < 6; ++k)
  {
    const int a = Edges[k][0], b = Edges[k][1];
    f += 4 * L[a] * L[b] * e.F[4 + k];
    g[a] += 4 * L[b] * e.F[4 + k];
    g[b] += 4 * L[a] * e.F[4 + k];
  }
  for (int k = 0; k < 3; ++k)
  {
    grad[k] = g[k + 1] - g[0];
  }
  return f;
}

// Newton on x(xi) = pl from xi. On convergence one more step polishes xi to
// round-off and Jinv is the inverse Jacobian there.
bool Newton(const Element& e, const double pl[3], double xi[3], double Jinv[9])
{
  const double tol = ResidualTolerance * e.Size;
  for (int it = 0; it < 40; ++it)
  {
    double x[3], J[9];
    Map(e, xi, x, J);
    const double r[3] = { x[0] - pl[0], x[1] - pl[1], x[2] - pl[2] };
    if (!Inverse3(J, Jinv))
    {
      return false;
    }
    double d[3];
    for (int c = 0; c < 3; ++c)
    {
      d[c] = Jinv[3 * c] * r[0] + Jinv[3 * c + 1] * r[1] + Jinv[3 * c + 2] * r[2];
    }
    const bool done = MaxAbs3(r) <= tol;
    // Damped: never more than the element's parametric size at once.
    const double dn = MaxAbs3(d);
    const double scale = dn > 1 ? 1 / dn : 1;
    for (int c = 0; c < 3; ++c)
    {
      xi[c] -= scale * d[c];
    }
    if (done)
    {
      return true;
    }
    if (!(MaxAbs3(xi) < 1e3))
    {
      return false;
    }
  }
  return false;
}

enum PreimageStatus
{
  NoPreimage = 0,
  FarPreimage = 1,
  NearPreimage = 2,
};

// The preimage of pl (local) in e: Newton from the warm start (if any), the
// linear-tet guess, the centroid and four points toward the corners. The
// first converged one inside the element (InsideTolerance) is taken; else the
// converged one within NearOutside that lies deepest, else the first farther
// one. A curved map can have several preimages near the element: one just
// outside must not hide the one inside (a point of a strongly curved
// boundary element was reported outside when Newton from the linear guess
// found the other first).
int Preimage(const Element& e, const double pl[3], double xi[3], bool warm, double Jinv[9])
{
  static const double lattice[5][3] = { { 0.25, 0.25, 0.25 }, { 0.125, 0.125, 0.125 },
    { 0.625, 0.125, 0.125 }, { 0.125, 0.625, 0.125 }, { 0.125, 0.125, 0.625 } };
  double far[3];
  double farJinv[9];
  bool haveFar = false;
  double nearXi[3], nearJinv[9];
  double nearDepth = -HUGE_VAL;
  for (int k = -2; k < 5; ++k)
  {
    double x[3];
    if (k == -2)
    {
      if (!warm)
      {
        continue;
      }
      std::copy(xi, xi + 3, x);
    }
    else if (k == -1)
    {
      if (!e.HasMinv)
      {
        continue;
      }
      for (int c = 0; c < 3; ++c)
      {
        x[c] = e.Minv[3 * c] * pl[0] + e.Minv[3 * c + 1] * pl[1] + e.Minv[3 * c + 2] * pl[2];
      }
    }
    else
    {
      std::copy(lattice[k], lattice[k] + 3, x);
    }
    if (!Newton(e, pl, x, Jinv))
    {
      continue;
    }
    const double depth = MinBarycentric(x);
    if (depth >= -MarchReference::InsideTolerance)
    {
      std::copy(x, x + 3, xi);
      return NearPreimage;
    }
    if (depth >= -NearOutside)
    {
      if (depth > nearDepth)
      {
        nearDepth = depth;
        std::copy(x, x + 3, nearXi);
        std::copy(Jinv, Jinv + 9, nearJinv);
      }
      continue;
    }
    if (!haveFar)
    {
      std::copy(x, x + 3, far);
      std::copy(Jinv, Jinv + 9, farJinv);
      haveFar = true;
    }
  }
  if (nearDepth > -HUGE_VAL)
  {
    std::copy(nearXi, nearXi + 3, xi);
    std::copy(nearJinv, nearJinv + 9, Jinv);
    return NearPreimage;
  }
  if (haveFar)
  {
    std::copy(far, far + 3, xi);
    std::copy(farJinv, farJinv + 9, Jinv);
    return FarPreimage;
  }
  return NoPreimage;
}

bool InBox(const double b[6], const double p[3])
{
  return p[0] >= b[0] && p[0] <= b[1] && p[1] >= b[2] && p[1] <= b[3] && p[2] >= b[4] &&
    p[2] <= b[5];
}

// Whether world point p lies in e (closure, InsideTolerance); xi its preimage.
bool Inside(const Element& e, const double p[3], double xi[3], bool warm)
{
  if (!InBox(e.Box, p))
  {
    return false;
  }
  const double pl[3] = { p[0] - e.O[0], p[1] - e.O[1], p[2] - e.O[2] };
  if (e.HasMinv)
  {
    // The element lies within Reject's distance of its corner tetrahedron, so
    // a point farther out than that from one of its face planes is outside.
    double L[4];
    L[0] = 1;
    for (int c = 0; c < 3; ++c)
    {
      L[c + 1] = e.Minv[3 * c] * pl[0] + e.Minv[3 * c + 1] * pl[1] + e.Minv[3 * c + 2] * pl[2];
      L[0] -= L[c + 1];
    }
    for (int k = 0; k < 4; ++k)
    {
      if (L[k] < e.Reject[k])
      {
        return false;
      }
    }
  }
  double Jinv[9];
  return Preimage(e, pl, xi, warm, Jinv) == NearPreimage &&
    MinBarycentric(xi) >= -MarchReference::InsideTolerance;
}

// Breakpoints of the transfer functions in field space: between two of them the
// clamped opacity and the colour are smooth functions of the field.
struct Break
{
  double V;
  bool Opaque; // the clamped opacity is 1 at V (or the opacity reaches 1 there)
};

// Deep copies that keep duplicate nodes (steps): VTK 9.1's DeepCopy does not
// copy AllowDuplicateScalars and so merges them.
vtkSmartPointer<vtkPiecewiseFunction> CopyOf(vtkPiecewiseFunction* src)
{
  auto c = vtkSmartPointer<vtkPiecewiseFunction>::New();
  c->SetAllowDuplicateScalars(src->GetAllowDuplicateScalars());
  c->DeepCopy(src);
  return c;
}

vtkSmartPointer<vtkColorTransferFunction> CopyOf(vtkColorTransferFunction* src)
{
  auto c = vtkSmartPointer<vtkColorTransferFunction>::New();
  c->SetAllowDuplicateScalars(src->GetAllowDuplicateScalars());
  c->DeepCopy(src);
  return c;
}

// One thread's copies of the transfer functions (VTK's are not thread-safe).
struct Transfer
{
  vtkSmartPointer<vtkPiecewiseFunction> Opacity;
  vtkSmartPointer<vtkColorTransferFunction> Color;
  vtkSmartPointer<vtkPiecewiseFunction> Gray;
  double Unit = 1;
  // Lit volumes: the gradient opacity (null: none) and the headlight model.
  vtkSmartPointer<vtkPiecewiseFunction> GradientOpacity;
  bool Shade = false;
  double Ambient = 0, Diffuse = 0, Specular = 0, SpecularPower = 1;
  double ToLight[3] = { 0, 0, 1 };

  // Whether the integrand needs the field's gradient; without, every path is
  // the unlit one, operation for operation.
  bool Lit() const { return this->Shade || this->GradientOpacity; }
  // clamp(g(|grad f|), 0, 1).
  double GradientFactor(const double g[3])
  {
    const double m = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    const double v = this->GradientOpacity->GetValue(m);
    return v > 0 ? (v < 1 ? v : 1) : 0;
  }

  double Alpha(double f)
  {
    const double a = this->Opacity->GetValue(f);
    return a > 0 ? (a < 1 ? a : 1) : 0;
  }
  // sigma of a clamped opacity below 1 (a = 1 only reaches here at round-off
  // distance from an opaque point, where the ray stops anyway).
  double Sigma(double a) const
  {
    return -std::log1p(-std::min(a, 1 - std::numeric_limits<double>::epsilon() / 2)) / this->Unit;
  }
  void Colour(double f, double c[3])
  {
    if (this->Gray)
    {
      c[0] = c[1] = c[2] = this->Gray->GetValue(f);
    }
    else
    {
      this->Color->GetColor(f, c);
    }
  }
  Transfer Copy() const
  {
    Transfer t;
    t.Unit = this->Unit;
    t.Opacity = CopyOf(this->Opacity);
    if (this->GradientOpacity)
    {
      t.GradientOpacity = CopyOf(this->GradientOpacity);
    }
    t.Shade = this->Shade;
    t.Ambient = this->Ambient;
    t.Diffuse = this->Diffuse;
    t.Specular = this->Specular;
    t.SpecularPower = this->SpecularPower;
    std::copy(this->ToLight, this->ToLight + 3, t.ToLight);
    if (this->Gray)
    {
      t.Gray = CopyOf(this->Gray);
    }
    else
    {
      t.Color = CopyOf(this->Color);
    }
    return t;
  }
};

struct Hint
{
  long long Element = -1;
  double Xi[3] = { 0.25, 0.25, 0.25 };
};

struct Transition
{
  double T;
  long long From, To; // element indices, -1 outside
};

// What one integration of one ray returns.
struct RunResult
{
  double RGBA[4] = { 0, 0, 0, 0 };
  bool Converged = true;
  long long Evaluations = 0;
};

// The contract's camera frame.
struct Frame
{
  double Position[3], Forward[3], Right[3], Up[3];
  double Tan = 1, Scale = 1;
  bool Parallel = false;
};

void Normalize(double v[3])
{
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (n > 0)
  {
    v[0] /= n;
    v[1] /= n;
    v[2] /= n;
  }
}

void Cross(const double a[3], const double b[3], double c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

Frame MakeFrame(vtkCamera* cam)
{
  Frame fr;
  double fp[3], vu[3];
  cam->GetPosition(fr.Position);
  cam->GetFocalPoint(fp);
  cam->GetViewUp(vu);
  for (int c = 0; c < 3; ++c)
  {
    fr.Forward[c] = fp[c] - fr.Position[c];
  }
  Normalize(fr.Forward);
  Cross(fr.Forward, vu, fr.Right);
  Normalize(fr.Right);
  Cross(fr.Right, fr.Forward, fr.Up);
  fr.Parallel = cam->GetParallelProjection() != 0;
  fr.Tan = std::tan(cam->GetViewAngle() * 3.14159265358979323846 / 360.0);
  fr.Scale = cam->GetParallelScale();
  return fr;
}

// The ray of NDC (x, y) in a w x h image.
void NdcRay(const Frame& fr, int w, int h, double x, double y, double o[3], double d[3])
{
  const double aspect = static_cast<double>(w) / h;
  for (int c = 0; c < 3; ++c)
  {
    if (fr.Parallel)
    {
      o[c] = fr.Position[c] + x * fr.Scale * aspect * fr.Right[c] + y * fr.Scale * fr.Up[c];
      d[c] = fr.Forward[c];
    }
    else
    {
      o[c] = fr.Position[c];
      d[c] = fr.Forward[c] + x * fr.Tan * aspect * fr.Right[c] + y * fr.Tan * fr.Up[c];
    }
  }
  Normalize(d);
}

void FrameRay(const Frame& fr, int w, int h, int i, int j, double o[3], double d[3])
{
  NdcRay(fr, w, h, (i + 0.5) / w * 2 - 1, (j + 0.5) / h * 2 - 1, o, d);
}

const char* CellTypeName(int type)
{
  switch (type)
  {
    case VTK_VOXEL:
      return "VTK_VOXEL";
    case VTK_HEXAHEDRON:
      return "VTK_HEXAHEDRON";
    case VTK_WEDGE:
      return "VTK_WEDGE";
    case VTK_PYRAMID:
      return "VTK_PYRAMID";
    case VTK_PENTAGONAL_PRISM:
      return "VTK_PENTAGONAL_PRISM";
    case VTK_HEXAGONAL_PRISM:
      return "VTK_HEXAGONAL_PRISM";
    case VTK_QUADRATIC_HEXAHEDRON:
      return "VTK_QUADRATIC_HEXAHEDRON";
    case VTK_QUADRATIC_WEDGE:
      return "VTK_QUADRATIC_WEDGE";
    case VTK_QUADRATIC_PYRAMID:
      return "VTK_QUADRATIC_PYRAMID";
    case VTK_TRIQUADRATIC_HEXAHEDRON:
      return "VTK_TRIQUADRATIC_HEXAHEDRON";
    case VTK_QUADRATIC_LINEAR_WEDGE:
      return "VTK_QUADRATIC_LINEAR_WEDGE";
    case VTK_BIQUADRATIC_QUADRATIC_WEDGE:
      return "VTK_BIQUADRATIC_QUADRATIC_WEDGE";
    case VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON:
      return "VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON";
    case VTK_CONVEX_POINT_SET:
      return "VTK_CONVEX_POINT_SET";
    case VTK_POLYHEDRON:
      return "VTK_POLYHEDRON";
    case VTK_LAGRANGE_HEXAHEDRON:
      return "VTK_LAGRANGE_HEXAHEDRON";
    case VTK_LAGRANGE_WEDGE:
      return "VTK_LAGRANGE_WEDGE";
    case VTK_BEZIER_HEXAHEDRON:
      return "VTK_BEZIER_HEXAHEDRON";
    case VTK_BEZIER_WEDGE:
      return "VTK_BEZIER_WEDGE";
    case VTK_LAGRANGE_TETRAHEDRON:
      return "VTK_LAGRANGE_TETRAHEDRON";
    case VTK_BEZIER_TETRAHEDRON:
      return "VTK_BEZIER_TETRAHEDRON";
    default:
      return vtkCellTypes::GetClassNameFromTypeId(type);
  }
}

}

namespace
{

// The field along one interval of a ray, by inversion in its element, warm
// started from the previous evaluation.
struct Walker
{
  const Element& E;
  const double* O;
  const double* D;
  double Xi[3];
  bool Failed = false;
  long long Evaluations = 0;

  Walker(const Element& e, const double* o, const double* d, const double xi[3])
    : E(e)
    , O(o)
    , D(d)
  {
    std::copy(xi, xi + 3, this->Xi);
  }

  // f(t), df/dt and the world gradient of f (each when asked for).
  double Eval(double t, double* df, double* grad = nullptr)
  {
    if (this->E.Constant)
    {
      if (df)
      {
        *df = 0;
      }
      if (grad)
      {
        grad[0] = grad[1] = grad[2] = 0;
      }
      return this->E.F[0];
    }
    ++this->Evaluations;
    double pl[3];
    for (int c = 0; c < 3; ++c)
    {
      pl[c] = this->O[c] + t * this->D[c] - this->E.O[c];
    }
    double Jinv[9];
    if (Preimage(this->E, pl, this->Xi, true, Jinv) != NearPreimage)
    {
      this->Failed = true;
      double x[3], J[9];
      Map(this->E, this->Xi, x, J);
      if (!Inverse3(J, Jinv))
      {
        std::fill(Jinv, Jinv + 9, 0.0);
      }
    }
    double g[3];
    const double f = FieldAndGradient(this->E, this->Xi, g);
    if (df)
    {
      double dxi[3];
      for (int c = 0; c < 3; ++c)
      {
        dxi[c] =
          Jinv[3 * c] * this->D[0] + Jinv[3 * c + 1] * this->D[1] + Jinv[3 * c + 2] * this->D[2];
      }
      *df = g[0] * dxi[0] + g[1] * dxi[1] + g[2] * dxi[2];
    }
    if (grad)
    {
      // grad f = J^-T grad_xi f at the same preimage.
      for (int c = 0; c < 3; ++c)
      {
        grad[c] = g[0] * Jinv[c] + g[1] * Jinv[3 + c] + g[2] * Jinv[6 + c];
      }
    }
    return f;
  }
};

// The headlight seen along one ray: v = -direction (unit), h = (l + v) / |l + v|.
struct View
{
  double V[3], H[3];
  bool HasH = false;
  View(const Transfer& tf, const double d[3])
  {
    double hn = 0;
    for (int c = 0; c < 3; ++c)
    {
      this->V[c] = -d[c];
      this->H[c] = tf.ToLight[c] + this->V[c];
      hn += this->H[c] * this->H[c];
    }
    hn = std::sqrt(hn);
    this->HasH = hn > 0;
    for (int c = 0; c < 3 && this->HasH; ++c)
    {
      this->H[c] /= hn;
    }
  }
};

// The lit colour c D + S at a point of field gradient g: n = g / |g| turned
// to face the viewer, D = Ambient + Diffuse max(0, n.l), S = Specular
// max(0, n.h)^SpecularPower (white; 0 where n.h <= 0); |g| = 0: D = Ambient.
void LitColour(const Transfer& tf, const View& view, const double g[3], double c[3])
{
  const double m = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  double nl = 0, nh = 0;
  if (m > 0 && std::isfinite(m))
  {
    double n[3] = { g[0] / m, g[1] / m, g[2] / m };
    if (n[0] * view.V[0] + n[1] * view.V[1] + n[2] * view.V[2] < 0)
    {
      n[0] = -n[0];
      n[1] = -n[1];
      n[2] = -n[2];
    }
    nl = std::max(0.0, n[0] * tf.ToLight[0] + n[1] * tf.ToLight[1] + n[2] * tf.ToLight[2]);
    if (view.HasH)
    {
      nh = std::max(0.0, n[0] * view.H[0] + n[1] * view.H[1] + n[2] * view.H[2]);
    }
  }
  const double D = tf.Ambient + tf.Diffuse * nl;
  const double S = nh > 0 ? tf.Specular * std::pow(nh, tf.SpecularPower) : 0.0;
  for (int k = 0; k < 3; ++k)
  {
    c[k] = c[k] * D + S;
  }
}

// The lit integrand at t: extinction of a(f) clamp(g(|grad f|), 0, 1) and
// colour c(f) (D + S with Shade).
void LitPoint(Walker& w, Transfer& tf, const View& view, double t, long double& sigma, double c[3])
{
  double g[3];
  const double f = w.Eval(t, nullptr, g);
  double a = tf.Alpha(f);
  if (tf.GradientOpacity)
  {
    a *= tf.GradientFactor(g);
  }
  sigma = tf.Sigma(a);
  tf.Colour(f, c);
  if (tf.Shade)
  {
    LitColour(tf, view, g, c);
  }
}

// Gauss collocation over one panel [s, s + h]: the colour gathered (relative
// to the transmittance entering it) and the optical depth. The colour is
// (1 - exp(-depth)) sum w_i c_i / sum w_i, w_i = b_i sigma_i exp(-tau_i): the
// method's colour increment over its alpha increment, times the exact alpha
// of its depth. Exact for constant colour at any depth, order 8 otherwise.
void GaussPanel(Walker& w, Transfer& tf, const View& view, double s, double h, long double rgb[3],
  long double& depth)
{
  long double sigma[4], col[4][3];
  for (int i = 0; i < 4; ++i)
  {
    double c[3];
    if (tf.Lit())
    {
      LitPoint(w, tf, view, s + static_cast<double>(Gauss.C[i]) * h, sigma[i], c);
    }
    else
    {
      const double f = w.Eval(s + static_cast<double>(Gauss.C[i]) * h, nullptr);
      sigma[i] = tf.Sigma(tf.Alpha(f));
      tf.Colour(f, c);
    }
    for (int k = 0; k < 3; ++k)
    {
      col[i][k] = c[k];
    }
  }
  long double W = 0, num[3] = { 0, 0, 0 };
  depth = 0;
  for (int i = 0; i < 4; ++i)
  {
    long double tau = 0;
    for (int j = 0; j < 4; ++j)
    {
      tau += Gauss.A[i][j] * sigma[j];
    }
    const long double wi = Gauss.B[i] * sigma[i] * std::exp(-h * tau);
    W += wi;
    for (int k = 0; k < 3; ++k)
    {
      num[k] += wi * col[i][k];
    }
    depth += Gauss.B[i] * sigma[i];
  }
  depth *= h;
  const long double A = -std::expm1(-depth);
  for (int k = 0; k < 3; ++k)
  {
    rgb[k] = W > 0 ? A * num[k] / W : 0;
  }
}

struct Panel
{
  double S, H;
};

// A point where f crosses a breakpoint (or an interval end).
struct Split
{
  double T, F;
  bool Opaque;
};

}

struct MarchReference::Impl
{
  std::vector<Element> Elements;
  std::vector<long long> CellOf;    // element -> input cell id
  std::vector<long long> ElementOf; // input cell id -> element, -1 if ignored
  bool CellData = false;
  Options Opt;
  double Box[6] = { 0, -1, 0, -1, 0, -1 };
  double Diagonal = 0;
  int GN[3] = { 1, 1, 1 };
  double G0[3] = { 0, 0, 0 }, GD[3] = { 1, 1, 1 };
  std::vector<long long> GStart;
  std::vector<int32_t> GItems; // element indices (Build refuses 2^31 elements)
  Transfer Master;
  mutable std::mutex CopyMutex; // the masters are read by one copy at a time
  std::vector<Break> Breaks;
  std::vector<double> GradientBreaks; // of the gradient opacity, in |grad f|

  bool BuildGrid();
  void AddBreaks(vtkPiecewiseFunction* pf, bool opacity, vtkPiecewiseFunction* op,
    std::vector<Break>& out) const;
  long long LocateWith(const double p[3], const Hint* hints, int nh, double xi[3]) const;
  void Bisect(const double o[3], const double d[3], double ta, const Hint& la, double tb,
    const Hint& lb, int depth, std::vector<Transition>& out) const;
  std::vector<Interval> March(const double o[3], const double d[3], int samples, double& len) const;
  void Candidates(
    const double o[3], const double d[3], double t0, double t1, std::vector<int32_t>& out) const;
  double Depth(const Element& e, const double p[3], double xi[3], bool warm) const;
  void AddMissed(const double o[3], const double d[3], double t0, double t1,
    std::vector<Interval>& result) const;
  std::vector<Split> Splits(
    Walker& w, Transfer& tf, const View& view, double a0, double a1, int samples, double len) const;
  void LitSplits(Walker& w, Transfer& tf, const View& view, double a0, double a1, int K,
    const std::vector<double>& extrema, std::vector<Split>& splits) const;
  bool Integrate(Walker& w, Transfer& tf, const View& view, double a, double b, bool opaqueEnd,
    long double& T, long double rgb[3]) const;
  RunResult Run(const double o[3], const double d[3], int samples, Transfer& tf) const;
  PixelResult Pixel(const double o[3], const double d[3], Transfer& tf) const;
  Transfer CopyTransfer() const
  {
    std::lock_guard<std::mutex> lock(this->CopyMutex);
    return this->Master.Copy();
  }
};

bool MarchReference::Impl::BuildGrid()
{
  const long long n = static_cast<long long>(this->Elements.size());
  this->Box[0] = this->Box[2] = this->Box[4] = std::numeric_limits<double>::infinity();
  this->Box[1] = this->Box[3] = this->Box[5] = -std::numeric_limits<double>::infinity();
  for (const Element& e : this->Elements)
  {
    for (int c = 0; c < 3; ++c)
    {
      this->Box[2 * c] = std::min(this->Box[2 * c], e.Box[2 * c]);
      this->Box[2 * c + 1] = std::max(this->Box[2 * c + 1], e.Box[2 * c + 1]);
    }
  }
  double ext[3];
  for (int c = 0; c < 3; ++c)
  {
    ext[c] = this->Box[2 * c + 1] - this->Box[2 * c];
  }
  this->Diagonal = std::sqrt(ext[0] * ext[0] + ext[1] * ext[1] + ext[2] * ext[2]);
  if (n == 0)
  {
    return true;
  }
  // About 8 grid cells per element (a cell about half an element wide), capped.
  const double target = std::min(8.0 * static_cast<double>(n), 16777216.0);
  const double ref = std::max(std::max(ext[0], ext[1]), ext[2]);
  double vol = 1;
  for (int c = 0; c < 3; ++c)
  {
    vol *= std::max(ext[c], ref * 1e-3);
  }
  const double cell = std::cbrt(vol / target);
  for (int c = 0; c < 3; ++c)
  {
    this->GN[c] = static_cast<int>(std::min(512.0, std::max(1.0, std::ceil(ext[c] / cell))));
    this->G0[c] = this->Box[2 * c];
    this->GD[c] = ext[c] > 0 ? ext[c] / this->GN[c] : 1;
  }
  auto range = [this](const Element& e, int c, int& lo, int& hi)
  {
    lo = static_cast<int>(std::floor((e.Box[2 * c] - this->G0[c]) / this->GD[c]));
    hi = static_cast<int>(std::floor((e.Box[2 * c + 1] - this->G0[c]) / this->GD[c]));
    lo = std::max(0, std::min(this->GN[c] - 1, lo));
    hi = std::max(0, std::min(this->GN[c] - 1, hi));
  };
  const long long cells = static_cast<long long>(this->GN[0]) * this->GN[1] * this->GN[2];
  this->GStart.assign(cells + 1, 0);
  for (int pass = 0; pass < 2; ++pass)
  {
    std::vector<long long> fill;
    if (pass == 1)
    {
      for (long long k = 0; k < cells; ++k)
      {
        this->GStart[k + 1] += this->GStart[k];
      }
      this->GItems.resize(this->GStart[cells]);
      fill.assign(this->GStart.begin(), this->GStart.end() - 1);
    }
    for (long long id = 0; id < n; ++id)
    {
      int lo[3], hi[3];
      for (int c = 0; c < 3; ++c)
      {
        range(this->Elements[id], c, lo[c], hi[c]);
      }
      for (int k = lo[2]; k <= hi[2]; ++k)
      {
        for (int j = lo[1]; j <= hi[1]; ++j)
        {
          for (int i = lo[0]; i <= hi[0]; ++i)
          {
            const long long g = (static_cast<long long>(k) * this->GN[1] + j) * this->GN[0] + i;
            if (pass == 0)
            {
              ++this->GStart[g + 1];
            }
            else
            {
              this->GItems[fill[g]++] = static_cast<int32_t>(id);
            }
          }
        }
      }
    }
  }
  return true;
}

// Breakpoints of pf into out; opacity: also where pf reaches 0 or 1 (the
// clamp's corners). op: the scalar opacity that flags opaque breakpoints
// (null: none flagged).
void MarchReference::Impl::AddBreaks(
  vtkPiecewiseFunction* pf, bool opacity, vtkPiecewiseFunction* op, std::vector<Break>& out) const
{
  auto opaqueAt = [op](double v) { return op && op->GetValue(v) >= 1; };
  const int n = pf->GetSize();
  for (int i = 0; i < n; ++i)
  {
    double nv[4];
    pf->GetNodeValue(i, nv);
    out.push_back({ nv[0], opaqueAt(nv[0]) || (op && opacity && nv[1] >= 1) });
    double next[4];
    if (i + 1 == n || (pf->GetNodeValue(i + 1, next), !(next[0] > nv[0])))
    {
      continue;
    }
    // Away from 0.5 VTK remaps the position at the midpoint (a kink), and
    // sharpness 1 is a step there: one more breakpoint.
    std::vector<std::pair<double, double>> ends{ { nv[0], nv[1] } };
    if (nv[2] != 0.5 || nv[3] != 0)
    {
      const double xm = nv[0] + nv[2] * (next[0] - nv[0]);
      out.push_back({ xm, opaqueAt(xm) });
      ends.emplace_back(xm, pf->GetValue(xm));
    }
    ends.emplace_back(next[0], next[1]);
    if (!opacity)
    {
      continue;
    }
    // Where the clamped opacity reaches 0 or 1 between breakpoints (VTK's
    // curves are monotone between nodes).
    for (size_t k = 0; k + 1 < ends.size(); ++k)
    {
      const double ylo = ends[k].second, yhi = ends[k + 1].second;
      for (double level : { 0.0, 1.0 })
      {
        if (!((ylo - level) * (yhi - level) < 0))
        {
          continue;
        }
        double a = ends[k].first, b = ends[k + 1].first;
        for (int it = 0; it < 200; ++it)
        {
          const double m = 0.5 * (a + b);
          if (m <= a || m >= b)
          {
            break;
          }
          ((pf->GetValue(m) - level) * (ylo - level) > 0 ? a : b) = m;
        }
        out.push_back({ 0.5 * (a + b), op && level == 1.0 });
      }
    }
  }
}

long long MarchReference::Impl::LocateWith(
  const double p[3], const Hint* hints, int nh, double xi[3]) const
{
  for (int k = 0; k < nh; ++k)
  {
    if (hints[k].Element < 0)
    {
      continue;
    }
    std::copy(hints[k].Xi, hints[k].Xi + 3, xi);
    if (Inside(this->Elements[hints[k].Element], p, xi, true))
    {
      return hints[k].Element;
    }
  }
  if (this->Elements.empty() || !InBox(this->Box, p))
  {
    return -1;
  }
  int g[3];
  for (int c = 0; c < 3; ++c)
  {
    g[c] = static_cast<int>(std::floor((p[c] - this->G0[c]) / this->GD[c]));
    g[c] = std::max(0, std::min(this->GN[c] - 1, g[c]));
  }
  const long long cell = (static_cast<long long>(g[2]) * this->GN[1] + g[1]) * this->GN[0] + g[0];
  for (long long k = this->GStart[cell]; k < this->GStart[cell + 1]; ++k)
  {
    const long long id = this->GItems[k];
    bool tried = false;
    for (int h = 0; h < nh; ++h)
    {
      tried = tried || hints[h].Element == id;
    }
    if (!tried && Inside(this->Elements[id], p, xi, false))
    {
      return id;
    }
  }
  return -1;
}

void MarchReference::Impl::Bisect(const double o[3], const double d[3], double ta, const Hint& la0,
  double tb, const Hint& lb0, int depth, std::vector<Transition>& out) const
{
  Hint la = la0, lb = lb0;
  const double eps = TransitionTolerance * this->Diagonal;
  while (tb - ta > eps)
  {
    const double tm = 0.5 * (ta + tb);
    if (!(tm > ta && tm < tb))
    {
      break;
    }
    const double p[3] = { o[0] + tm * d[0], o[1] + tm * d[1], o[2] + tm * d[2] };
    const Hint hs[2] = { la, lb };
    Hint lm;
    lm.Element = this->LocateWith(p, hs, 2, lm.Xi);
    if (lm.Element == la.Element)
    {
      ta = tm;
      la = lm;
    }
    else if (lm.Element == lb.Element)
    {
      tb = tm;
      lb = lm;
    }
    else if (depth < 64)
    {
      // A third element in between: both halves have a change.
      this->Bisect(o, d, ta, la, tm, lm, depth + 1, out);
      this->Bisect(o, d, tm, lm, tb, lb, depth + 1, out);
      return;
    }
    else
    {
      ta = tm;
      la = lm;
    }
  }
  out.push_back({ 0.5 * (ta + tb), la.Element, lb.Element });
}

std::vector<Interval> MarchReference::Impl::March(
  const double o[3], const double d[3], int samples, double& len) const
{
  std::vector<Interval> result;
  len = 0;
  if (this->Elements.empty() || !(std::fabs(d[0]) + std::fabs(d[1]) + std::fabs(d[2]) > 0) ||
    !std::isfinite(d[0] + d[1] + d[2] + o[0] + o[1] + o[2]))
  {
    return result;
  }
  // Clip to the box of all control points.
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 3; ++c)
  {
    if (d[c] == 0)
    {
      if (o[c] < this->Box[2 * c] || o[c] > this->Box[2 * c + 1])
      {
        return result;
      }
      continue;
    }
    double a = (this->Box[2 * c] - o[c]) / d[c], b = (this->Box[2 * c + 1] - o[c]) / d[c];
    if (a > b)
    {
      std::swap(a, b);
    }
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t1 > t0))
  {
    return result;
  }
  len = t1 - t0;
  const int n = std::max(1, samples);
  std::vector<Hint> loc(n + 1);
  std::vector<double> ts(n + 1);
  for (int k = 0; k <= n; ++k)
  {
    ts[k] = k == n ? t1 : t0 + (t1 - t0) * k / n;
    const double p[3] = { o[0] + ts[k] * d[0], o[1] + ts[k] * d[1], o[2] + ts[k] * d[2] };
    const Hint prev = k > 0 ? loc[k - 1] : Hint();
    loc[k].Element = this->LocateWith(p, &prev, 1, loc[k].Xi);
  }
  long long cur = loc[0].Element;
  double start = ts[0];
  std::vector<Transition> tr;
  for (int k = 0; k < n; ++k)
  {
    if (loc[k].Element == loc[k + 1].Element)
    {
      continue;
    }
    tr.clear();
    this->Bisect(o, d, ts[k], loc[k], ts[k + 1], loc[k + 1], 0, tr);
    for (const Transition& x : tr)
    {
      if (cur >= 0 && x.T > start)
      {
        result.push_back({ cur, start, x.T });
      }
      cur = x.To;
      start = std::max(start, x.T);
    }
  }
  if (cur >= 0 && ts[n] > start)
  {
    result.push_back({ cur, start, ts[n] });
  }
  this->AddMissed(o, d, t0, t1, result);
  return result;
}

void MarchReference::Impl::Candidates(
  const double o[3], const double d[3], double t0, double t1, std::vector<int32_t>& out) const
{
  // The grid cells the segment crosses (Amanatides and Woo's walk), their
  // elements, each once.
  out.clear();
  const double tm = t0 + 1e-9 * (t1 - t0);
  int g[3], step[3];
  double tMax[3], tDelta[3];
  for (int c = 0; c < 3; ++c)
  {
    const double p = o[c] + tm * d[c];
    g[c] = static_cast<int>(std::floor((p - this->G0[c]) / this->GD[c]));
    g[c] = std::max(0, std::min(this->GN[c] - 1, g[c]));
    if (d[c] > 0)
    {
      step[c] = 1;
      tMax[c] = (this->G0[c] + (g[c] + 1) * this->GD[c] - o[c]) / d[c];
      tDelta[c] = this->GD[c] / d[c];
    }
    else if (d[c] < 0)
    {
      step[c] = -1;
      tMax[c] = (this->G0[c] + g[c] * this->GD[c] - o[c]) / d[c];
      tDelta[c] = -this->GD[c] / d[c];
    }
    else
    {
      step[c] = 0;
      tMax[c] = tDelta[c] = std::numeric_limits<double>::infinity();
    }
  }
  for (;;)
  {
    const long long cell = (static_cast<long long>(g[2]) * this->GN[1] + g[1]) * this->GN[0] + g[0];
    out.insert(out.end(), this->GItems.begin() + this->GStart[cell],
      this->GItems.begin() + this->GStart[cell + 1]);
    const int a = tMax[0] < tMax[1] ? (tMax[0] < tMax[2] ? 0 : 2) : (tMax[1] < tMax[2] ? 1 : 2);
    if (!(tMax[a] <= t1))
    {
      break;
    }
    g[a] += step[a];
    if (g[a] < 0 || g[a] >= this->GN[a])
    {
      break;
    }
    tMax[a] += tDelta[a];
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

double MarchReference::Impl::Depth(
  const Element& e, const double p[3], double xi[3], bool warm) const
{
  const double pl[3] = { p[0] - e.O[0], p[1] - e.O[1], p[2] - e.O[2] };
  double Jinv[9];
  return Preimage(e, pl, xi, warm, Jinv) == NoPreimage ? -HUGE_VAL : MinBarycentric(xi);
}

void MarchReference::Impl::AddMissed(
  const double o[3], const double d[3], double t0, double t1, std::vector<Interval>& result) const
{
  // Pieces shorter than the sample spacing (a ray that cuts a corner or grazes
  // a curved face between two samples outside, or a sliver between two samples
  // in its neighbours) are found element by element: the largest
  // min-barycentric of the preimage along the ray inside the element's box,
  // from 16 samples refined by golden-section search. It is concave for a
  // straight element and nearly so for a curved one, so its maximum lies in
  // the bracket of the best sample; a maximum >= -InsideTolerance is a point
  // of the element, and bisection from it finds the piece's ends.
  std::vector<int32_t> cand;
  this->Candidates(o, d, t0, t1, cand);
  const double eps = TransitionTolerance * this->Diagonal;
  for (int32_t id : cand)
  {
    if (std::any_of(
          result.begin(), result.end(), [id](const Interval& iv) { return iv.Cell == id; }))
    {
      continue;
    }
    const Element& e = this->Elements[id];
    double b0 = t0, b1 = t1;
    for (int c = 0; c < 3 && b1 > b0; ++c)
    {
      if (d[c] == 0)
      {
        if (o[c] < e.Box[2 * c] || o[c] > e.Box[2 * c + 1])
        {
          b1 = b0 - 1;
        }
        continue;
      }
      double a = (e.Box[2 * c] - o[c]) / d[c], b = (e.Box[2 * c + 1] - o[c]) / d[c];
      if (a > b)
      {
        std::swap(a, b);
      }
      b0 = std::max(b0, a);
      b1 = std::min(b1, b);
    }
    if (!(b1 > b0))
    {
      continue;
    }
    auto at = [&](double t, double xi[3], bool warm)
    {
      const double p[3] = { o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2] };
      return this->Depth(e, p, xi, warm);
    };
    constexpr int M = 16;
    double ts[M + 1], hs[M + 1], xi[3] = { 0.25, 0.25, 0.25 };
    int best = 0;
    for (int k = 0; k <= M; ++k)
    {
      ts[k] = k == M ? b1 : b0 + (b1 - b0) * k / M;
      hs[k] = at(ts[k], xi, k > 0 && hs[k - 1] > -HUGE_VAL);
      best = hs[k] > hs[best] ? k : best;
    }
    if (!(hs[best] > -HUGE_VAL))
    {
      continue;
    }
    double ta = ts[std::max(0, best - 1)], tb = ts[std::min(M, best + 1)];
    double tin = ts[best], hin = hs[best];
    const double phi = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = tb - phi * (tb - ta), x2 = ta + phi * (tb - ta);
    double xi1[3], xi2[3];
    double h1 = at(x1, xi1, false), h2 = at(x2, xi2, false);
    for (int it = 0; it < 100 && hin < -MarchReference::InsideTolerance && tb - ta > eps; ++it)
    {
      if (h1 > h2)
      {
        tb = x2;
        x2 = x1;
        h2 = h1;
        x1 = tb - phi * (tb - ta);
        h1 = at(x1, xi1, false);
      }
      else
      {
        ta = x1;
        x1 = x2;
        h1 = h2;
        x2 = ta + phi * (tb - ta);
        h2 = at(x2, xi2, false);
      }
      if (std::max(h1, h2) > hin)
      {
        hin = std::max(h1, h2);
        tin = h1 > h2 ? x1 : x2;
      }
    }
    if (hin < -MarchReference::InsideTolerance)
    {
      continue;
    }
    // The piece around tin: its ends by bisection on "inside e" towards the
    // box's ends (outside: the box holds the element with a margin).
    auto inside = [&](double t)
    {
      const double p[3] = { o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2] };
      double x[3];
      return Inside(e, p, x, false);
    };
    auto end = [&](double in, double out)
    {
      while (std::fabs(out - in) > eps)
      {
        const double m = 0.5 * (in + out);
        if (m == in || m == out)
        {
          break;
        }
        (inside(m) ? in : out) = m;
      }
      return 0.5 * (in + out);
    };
    if (!inside(tin))
    {
      continue;
    }
    const double c0 = inside(b0) ? b0 : end(tin, b0);
    const double c1 = inside(b1) ? b1 : end(tin, b1);
    if (!(c1 - c0 > eps))
    {
      continue;
    }
    // Elements do not overlap: what the samples gave [c0, c1] to is e's.
    std::vector<Interval> merged;
    for (const Interval& iv : result)
    {
      if (iv.T0 < c0)
      {
        merged.push_back({ iv.Cell, iv.T0, std::min(iv.T1, c0) });
      }
      if (iv.T1 > c1)
      {
        merged.push_back({ iv.Cell, std::max(iv.T0, c1), iv.T1 });
      }
    }
    merged.push_back({ id, c0, c1 });
    std::sort(merged.begin(), merged.end(),
      [](const Interval& a, const Interval& b) { return a.T0 < b.T0; });
    result.swap(merged);
  }
}

std::vector<Split> MarchReference::Impl::Splits(
  Walker& w, Transfer& tf, const View& view, double a0, double a1, int samples, double len) const
{
  std::vector<Split> splits;
  double df0 = 0;
  const double f0 = w.Eval(a0, &df0);
  splits.push_back({ a0, f0, false });
  if (w.E.Constant)
  {
    splits.push_back({ a1, f0, false });
    return splits;
  }
  // Extrema of f from a scan of f' (bisected), so that f is monotone between
  // consecutive nodes nt.
  const int K = 4 + static_cast<int>(std::min(2.0 * samples, std::ceil(samples * (a1 - a0) / len)));
  std::vector<double> nt{ a0 }, nf{ f0 };
  // Signs of f' with a dead band of round-off: inside it the sign stays.
  const double noise = w.E.DfNoise;
  auto sign = [noise](double v, int prev) { return v > noise ? 1 : (v < -noise ? -1 : prev); };
  double tp = a0;
  int sp = sign(df0, 0);
  for (int k = 1; k <= K; ++k)
  {
    const double t = k == K ? a1 : a0 + (a1 - a0) * k / K;
    double dk = 0;
    const double fk = w.Eval(t, &dk);
    const int sk = sign(dk, sp);
    if (sp != 0 && sk != sp)
    {
      double lo = tp, hi = t;
      while (hi - lo > 1e-13 * (a1 - a0))
      {
        const double m = 0.5 * (lo + hi);
        if (m <= lo || m >= hi)
        {
          break;
        }
        double dm = 0;
        w.Eval(m, &dm);
        ((dm < 0) == (sp < 0) ? lo : hi) = m;
      }
      const double te = 0.5 * (lo + hi);
      nt.push_back(te);
      nf.push_back(w.Eval(te, nullptr));
    }
    if (k == K)
    {
      nt.push_back(t);
      nf.push_back(fk);
    }
    tp = t;
    sp = sk;
  }
  // The crossings of every breakpoint on each monotone stretch, in ray order.
  const double rootEps = 1e-15 * this->Diagonal;
  for (size_t m = 0; m + 1 < nt.size(); ++m)
  {
    const double fa = nf[m], fb = nf[m + 1];
    if (fa == fb)
    {
      continue;
    }
    const bool up = fb > fa;
    auto first = std::upper_bound(this->Breaks.begin(), this->Breaks.end(), std::min(fa, fb),
      [](double v, const Break& b) { return v < b.V; });
    auto last = std::lower_bound(this->Breaks.begin(), this->Breaks.end(), std::max(fa, fb),
      [](const Break& b, double v) { return b.V < v; });
    std::vector<Break> crossed(first, last);
    if (!up)
    {
      std::reverse(crossed.begin(), crossed.end());
    }
    double lo0 = nt[m];
    for (const Break& b : crossed)
    {
      // Safeguarded Newton on f(t) = v in a bracket (f is monotone here).
      double lo = lo0, hi = nt[m + 1];
      double t = std::min(std::max(lo + (hi - lo) * (b.V - fa) / (fb - fa), lo), hi);
      double ft = fa;
      for (int it = 0; it < 200; ++it)
      {
        double dt = 0;
        ft = w.Eval(t, &dt);
        const double g = ft - b.V;
        if (g == 0)
        {
          break;
        }
        ((g < 0) == up ? lo : hi) = t;
        double tn = t - g / dt;
        if (!(tn > lo && tn < hi))
        {
          tn = 0.5 * (lo + hi);
        }
        const bool done = std::fabs(tn - t) <= rootEps || hi - lo <= rootEps;
        t = tn;
        if (done)
        {
          ft = w.Eval(t, nullptr);
          break;
        }
      }
      splits.push_back({ t, ft, b.Opaque });
      lo0 = t;
    }
  }
  double df1 = 0;
  splits.push_back({ a1, w.Eval(a1, &df1), false });
  if (tf.Lit())
  {
    this->LitSplits(w, tf, view, a0, a1, K, nt, splits);
  }
  if (tf.GradientOpacity)
  {
    // Opaque where the effective opacity a(f) clamp(g(|grad f|)) is 1.
    for (Split& sp : splits)
    {
      if (sp.Opaque || tf.Alpha(sp.F) >= 1)
      {
        double g[3];
        w.Eval(sp.T, nullptr, g);
        sp.Opaque = tf.GradientFactor(g) >= 1;
      }
    }
  }
  return splits;
}

void MarchReference::Impl::LitSplits(Walker& w, Transfer& tf, const View& view, double a0,
  double a1, int K, const std::vector<double>& extrema, std::vector<Split>& splits) const
{
  // The lit integrand's corners and steps besides those of f: where n turns
  // to face the viewer, grad f . v = -f' = 0, at the extrema of f the scan
  // above found (a step of D and S unless n.l = 0 there); where n.l and n.h
  // cross 0 (max(0, .)); and where |grad f| crosses a breakpoint of the
  // gradient opacity. The last two are found as the extrema are: sign
  // changes on the same K + 1 scan points, bisected.
  const int nq = tf.Shade ? (view.HasH ? 2 : 1) : 0;
  const double* dirs[2] = { tf.ToLight, view.H };
  const std::vector<double>& gb = this->GradientBreaks;
  const bool grad = tf.GradientOpacity && !gb.empty();
  if (nq == 0 && !grad)
  {
    return;
  }
  const size_t given = splits.size();
  if (tf.Shade)
  {
    for (double te : extrema)
    {
      splits.push_back({ te, w.Eval(te, nullptr), false });
    }
  }
  // Signs of grad f . l and grad f . h with a dead band of round-off (as a
  // cosine), and |grad f| - breakpoint.
  auto probe = [&](double t, int q[2], double& m)
  {
    double g[3];
    w.Eval(t, nullptr, g);
    m = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    for (int k = 0; k < nq; ++k)
    {
      const double* u = dirs[k];
      const double v = g[0] * u[0] + g[1] * u[1] + g[2] * u[2];
      q[k] = v > 1e-12 * m ? 1 : (v < -1e-12 * m ? -1 : 0);
    }
  };
  const double eps = 1e-13 * (a1 - a0);
  auto bisect = [&](double lo, double hi, const std::function<bool(double)>& atLo)
  {
    while (hi - lo > eps)
    {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi)
      {
        break;
      }
      (atLo(mid) ? lo : hi) = mid;
    }
    const double t = 0.5 * (lo + hi);
    splits.push_back({ t, w.Eval(t, nullptr), false });
  };
  double tp = a0, mp = 0;
  int qp[2] = { 0, 0 };
  probe(a0, qp, mp);
  for (int k = 1; k <= K; ++k)
  {
    const double t = k == K ? a1 : a0 + (a1 - a0) * k / K;
    int qk[2] = { 0, 0 };
    double mk = 0;
    probe(t, qk, mk);
    for (int j = 0; j < nq; ++j)
    {
      if (qk[j] == 0)
      {
        qk[j] = qp[j]; // inside the dead band the sign stays
      }
      if (qp[j] != 0 && qk[j] != qp[j])
      {
        const int sa = qp[j];
        bisect(tp, t,
          [&](double x)
          {
            int q[2];
            double m;
            probe(x, q, m);
            return q[j] == sa || q[j] == 0;
          });
      }
    }
    if (grad)
    {
      for (double b : gb)
      {
        if ((mp - b) * (mk - b) < 0)
        {
          const bool below = mp < b;
          bisect(tp, t,
            [&](double x)
            {
              int q[2];
              double m;
              probe(x, q, m);
              return (m < b) == below;
            });
        }
      }
    }
    tp = t;
    mp = mk;
    qp[0] = qk[0];
    qp[1] = qk[1];
  }
  if (splits.size() == given)
  {
    return;
  }
  // In ray order, the new ones strictly inside (a0, a1).
  std::vector<Split> added(splits.begin() + given, splits.end());
  splits.resize(given);
  const Split last = splits.back();
  splits.pop_back();
  for (const Split& sp : added)
  {
    if (sp.T > a0 && sp.T < a1)
    {
      splits.push_back(sp);
    }
  }
  std::stable_sort(
    splits.begin(), splits.end(), [](const Split& a, const Split& b) { return a.T < b.T; });
  splits.push_back(last);
}

bool MarchReference::Impl::Integrate(Walker& w, Transfer& tf, const View& view, double a, double b,
  bool opaqueEnd, long double& T, long double rgb[3]) const
{
  // Base panels: geometric toward an opaque end (log-singular sigma), then
  // halved until each has optical depth <= MaxPanelDepth. They give level 0.
  std::vector<std::pair<double, double>> segs;
  if (opaqueEnd)
  {
    double s = a, wdt = (b - a) / 2;
    for (int g = 0; g < 50; ++g, wdt /= 2)
    {
      segs.emplace_back(s, b - wdt);
      s = b - wdt;
    }
    segs.emplace_back(s, b);
  }
  else
  {
    segs.emplace_back(a, b);
  }
  std::vector<Panel> base;
  long double prev[4] = { 0, 0, 0, 0 };
  {
    long double Tp = T;
    for (const auto& sg : segs)
    {
      const double hiS = sg.second, minW = (sg.second - sg.first) * 0x1p-40;
      double s = sg.first, hw = sg.second - sg.first;
      bool last = false;
      while (!last && Tp >= NegligibleTransmittance)
      {
        if (hiS - s <= hw)
        {
          hw = hiS - s;
          last = true;
        }
        long double prgb[3], depth = 0;
        for (;;)
        {
          GaussPanel(w, tf, view, s, hw, prgb, depth);
          if (depth > MaxPanelDepth && hw > minW)
          {
            hw *= 0.5;
            last = false;
            continue;
          }
          break;
        }
        base.push_back({ s, hw });
        for (int c = 0; c < 3; ++c)
        {
          prev[c] += Tp * prgb[c];
        }
        Tp *= std::exp(-depth);
        if (!(s + hw > s))
        {
          break; // below the resolution of t
        }
        s += hw;
        hw *= 2;
      }
    }
    prev[3] = T - Tp;
  }
  // Doubling: every base panel split into 2^level equal panels.
  long double V[4] = { 0, 0, 0, 0 };
  bool conv = false;
  for (int level = 1; level <= this->Opt.MaxDoublings; ++level)
  {
    const long long m = 1LL << level;
    long double Tp = T, acc[3] = { 0, 0, 0 };
    for (const Panel& pn : base)
    {
      for (long long q = 0; q < m; ++q)
      {
        const double s = pn.S + pn.H * static_cast<double>(q) / static_cast<double>(m);
        const double e = q + 1 == m ? pn.S + pn.H : pn.S + pn.H * static_cast<double>(q + 1) / m;
        long double prgb[3], depth = 0;
        GaussPanel(w, tf, view, s, e - s, prgb, depth);
        for (int c = 0; c < 3; ++c)
        {
          acc[c] += Tp * prgb[c];
        }
        Tp *= std::exp(-depth);
      }
    }
    std::copy(acc, acc + 3, V);
    V[3] = T - Tp;
    long double diff = 0;
    for (int c = 0; c < 4; ++c)
    {
      diff = std::max(diff, std::fabs(V[c] - prev[c]));
      prev[c] = V[c];
    }
    if (level >= 2 && diff <= this->Opt.Tolerance)
    {
      conv = true;
      break;
    }
    if (static_cast<double>(base.size()) * static_cast<double>(m) > 2e6)
    {
      break; // the next level would cost more than ~3e7 evaluations
    }
  }
  for (int c = 0; c < 3; ++c)
  {
    rgb[c] += V[c];
  }
  T = std::max(0.0L, T - V[3]);
  return conv;
}

RunResult MarchReference::Impl::Run(
  const double o[3], const double d[3], int samples, Transfer& tf) const
{
  RunResult rr;
  double len = 0;
  const std::vector<Interval> intervals = this->March(o, d, samples, len);
  long double T = 1, rgb[3] = { 0, 0, 0 };
  bool stopped = false;
  const View view(tf, d);
  // The ray stops at an opaque point: it adds T c there (the limit of the
  // integral as sigma -> infinity), lit with Shade.
  auto stop = [&](Walker& w, double t, double f)
  {
    double c[3];
    tf.Colour(f, c);
    if (tf.Shade)
    {
      double g[3];
      w.Eval(t, nullptr, g);
      LitColour(tf, view, g, c);
    }
    for (int k = 0; k < 3; ++k)
    {
      rgb[k] += T * c[k];
    }
    T = 0;
    stopped = true;
  };
  for (const Interval& iv : intervals)
  {
    if (stopped || T < NegligibleTransmittance)
    {
      break;
    }
    const Element& e = this->Elements[iv.Cell];
    // Warm starts from the preimage of the interval's midpoint.
    Hint h0;
    Walker w(e, o, d, h0.Xi);
    if (!e.Constant)
    {
      const double tm = 0.5 * (iv.T0 + iv.T1);
      double pl[3], Jinv[9];
      for (int c = 0; c < 3; ++c)
      {
        pl[c] = o[c] + tm * d[c] - e.O[c];
      }
      Preimage(e, pl, w.Xi, false, Jinv);
    }
    const std::vector<Split> splits = this->Splits(w, tf, view, iv.T0, iv.T1, samples, len);
    // The opacity at t: with a gradient opacity, a(f) clamp(g(|grad f|)).
    auto alphaAt = [&](double t, double f)
    {
      double a = tf.Alpha(f);
      if (tf.GradientOpacity && a > 0)
      {
        double g[3];
        w.Eval(t, nullptr, g);
        a *= tf.GradientFactor(g);
      }
      return a;
    };
    for (size_t k = 0; k + 1 < splits.size() && !stopped; ++k)
    {
      const Split& sa = splits[k];
      const Split& sb = splits[k + 1];
      if (sa.Opaque || (k == 0 && alphaAt(sa.T, sa.F) >= 1))
      {
        stop(w, sa.T, sa.F);
        break;
      }
      if (!(sb.T > sa.T))
      {
        continue;
      }
      const double tm = 0.5 * (sa.T + sb.T);
      const double fm = w.Eval(tm, nullptr);
      const double am = tf.Alpha(fm);
      if ((tf.GradientOpacity ? alphaAt(tm, fm) : am) >= 1)
      {
        stop(w, sa.T, sa.F);
        break;
      }
      if (am <= 0 && tf.Alpha(sa.F) <= 0 && tf.Alpha(sb.F) <= 0)
      {
        continue; // sigma = 0 on the whole piece (breakpoints at a = 0)
      }
      rr.Converged = this->Integrate(w, tf, view, sa.T, sb.T, sb.Opaque, T, rgb) && rr.Converged;
    }
    rr.Evaluations += w.Evaluations;
    rr.Converged = rr.Converged && !w.Failed;
  }
  for (int c = 0; c < 3; ++c)
  {
    rr.RGBA[c] = static_cast<double>(rgb[c]);
  }
  rr.RGBA[3] = static_cast<double>(1 - T);
  return rr;
}

PixelResult MarchReference::Impl::Pixel(const double o[3], const double d[3], Transfer& tf) const
{
  double dn[3] = { d[0], d[1], d[2] };
  Normalize(dn);
  const RunResult coarse = this->Run(o, dn, this->Opt.Samples, tf);
  const RunResult fine = this->Run(o, dn, 2 * this->Opt.Samples, tf);
  PixelResult r;
  r.SelfDifference = 0;
  for (int c = 0; c < 4; ++c)
  {
    r.RGBA[c] = fine.RGBA[c];
    r.Coarse[c] = coarse.RGBA[c];
    r.SelfDifference = std::max(r.SelfDifference, std::fabs(fine.RGBA[c] - coarse.RGBA[c]));
  }
  r.Converged = coarse.Converged && fine.Converged;
  r.Evaluations = coarse.Evaluations + fine.Evaluations;
  return r;
}

MarchReference::MarchReference()
  : P(new Impl)
{
}

MarchReference::~MarchReference() = default;

bool MarchReference::Build(vtkUnstructuredGrid* grid, vtkDataArray* field, bool cellData,
  vtkVolumeProperty* property, const Options& o, std::string& err)
{
  this->P.reset(new Impl);
  Impl& M = *this->P;
  std::ostringstream msg;
  auto fail = [&]()
  {
    err = msg.str();
    this->P.reset(new Impl);
    return false;
  };
  if (!grid || !property)
  {
    msg << "a grid and a volume property are required";
    return fail();
  }
  if (!(o.Samples >= 1) || !(o.Tolerance > 0) || !std::isfinite(o.Tolerance) ||
    !(o.MaxDoublings >= 2 && o.MaxDoublings <= 40))
  {
    msg << "options out of range: Samples >= 1, Tolerance > 0, MaxDoublings in [2, 40]";
    return fail();
  }
  M.Opt = o;
  M.CellData = cellData;
  const long long nc = grid->GetNumberOfCells();
  if (nc >= (1LL << 31))
  {
    msg << "more than 2^31 - 1 cells";
    return fail();
  }
  const long long np = grid->GetNumberOfPoints();
  if (field)
  {
    if (field->GetNumberOfComponents() != 1)
    {
      msg << "the field must have one component (it has " << field->GetNumberOfComponents() << ")";
      return fail();
    }
    const long long want = cellData ? nc : np;
    if (field->GetNumberOfTuples() != want)
    {
      msg << "the field has " << field->GetNumberOfTuples() << " values for " << want
          << (cellData ? " cells" : " points");
      return fail();
    }
  }
  const double u = property->GetScalarOpacityUnitDistance(0);
  if (!(u > 0) || !std::isfinite(u))
  {
    msg << "the scalar opacity unit distance must be > 0 (it is " << u << ")";
    return fail();
  }
  M.Master.Unit = u;
  M.Master.Opacity = CopyOf(property->GetScalarOpacity(0));
  if (property->GetColorChannels(0) == 1)
  {
    M.Master.Gray = CopyOf(property->GetGrayTransferFunction(0));
  }
  else
  {
    M.Master.Color = CopyOf(property->GetRGBTransferFunction(0));
  }
  M.AddBreaks(M.Master.Opacity, true, M.Master.Opacity, M.Breaks);
  if (M.Master.Gray)
  {
    M.AddBreaks(M.Master.Gray, false, M.Master.Opacity, M.Breaks);
  }
  else
  {
    const int n = M.Master.Color->GetSize();
    for (int i = 0; i < n; ++i)
    {
      double nv[6];
      M.Master.Color->GetNodeValue(i, nv);
      M.Breaks.push_back({ nv[0], M.Master.Opacity->GetValue(nv[0]) >= 1 });
      // VTK's diverging space passes through white halfway (in the position
      // the midpoint remaps) between two saturated nodes of distant hues: a
      // corner of the curve, at the midpoint.
      const bool diverging = M.Master.Color->GetColorSpace() == VTK_CTF_DIVERGING;
      if (i + 1 < n && (nv[4] != 0.5 || nv[5] != 0 || diverging))
      {
        double next[6];
        M.Master.Color->GetNodeValue(i + 1, next);
        const double xm = nv[0] + nv[4] * (next[0] - nv[0]);
        M.Breaks.push_back({ xm, M.Master.Opacity->GetValue(xm) >= 1 });
      }
    }
  }
  std::sort(
    M.Breaks.begin(), M.Breaks.end(), [](const Break& a, const Break& b) { return a.V < b.V; });
  {
    std::vector<Break> merged;
    for (const Break& b : M.Breaks)
    {
      if (!std::isfinite(b.V))
      {
        continue;
      }
      if (!merged.empty() && merged.back().V == b.V)
      {
        merged.back().Opaque = merged.back().Opaque || b.Opaque;
      }
      else
      {
        merged.push_back(b);
      }
    }
    M.Breaks.swap(merged);
  }
  // Lit volumes (see the header, 5.): read only when asked for, so that an
  // unlit property renders as before, bit for bit.
  if (property->HasGradientOpacity(0) && !property->GetDisableGradientOpacity(0))
  {
    M.Master.GradientOpacity = CopyOf(property->GetGradientOpacity(0));
    std::vector<Break> gb;
    M.AddBreaks(M.Master.GradientOpacity, true, nullptr, gb);
    for (const Break& b : gb)
    {
      if (std::isfinite(b.V) && b.V > 0)
      {
        M.GradientBreaks.push_back(b.V); // |grad f| >= 0 crosses no value <= 0
      }
    }
    std::sort(M.GradientBreaks.begin(), M.GradientBreaks.end());
    M.GradientBreaks.erase(
      std::unique(M.GradientBreaks.begin(), M.GradientBreaks.end()), M.GradientBreaks.end());
  }
  if (property->GetShade(0))
  {
    Transfer& t = M.Master;
    t.Shade = true;
    t.Ambient = property->GetAmbient(0);
    t.Diffuse = property->GetDiffuse(0);
    t.Specular = property->GetSpecular(0);
    t.SpecularPower = property->GetSpecularPower(0);
    const double* l = o.ToLight;
    const double ln = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    if (!(ln > 0) || !std::isfinite(ln))
    {
      msg << "Options::ToLight must be a finite non-zero direction with Shade on";
      return fail();
    }
    for (int c = 0; c < 3; ++c)
    {
      t.ToLight[c] = l[c] / ln;
    }
    if (!std::isfinite(t.Ambient + t.Diffuse + t.Specular + t.SpecularPower))
    {
      msg << "the material (Ambient, Diffuse, Specular, SpecularPower) must be finite";
      return fail();
    }
  }

  vtkDataArray* weights =
    grid->GetPointData() ? grid->GetPointData()->GetRationalWeights() : nullptr;
  vtkPoints* pts = grid->GetPoints();
  M.ElementOf.assign(nc, -1);
  vtkNew<vtkIdList> ids;
  vtkNew<vtkGenericCell> gc;
  for (long long c = 0; c < nc; ++c)
  {
    const int type = grid->GetCellType(c);
    const bool tet = type == VTK_TETRA;
    if (!(tet || type == VTK_QUADRATIC_TETRA || type == VTK_LAGRANGE_TETRAHEDRON ||
          type == VTK_BEZIER_TETRAHEDRON))
    {
      if (type == VTK_EMPTY_CELL)
      {
        continue;
      }
      grid->GetCell(c, gc);
      if (gc->GetCellDimension() < 3)
      {
        continue; // vertices, lines, faces: not part of the volume
      }
      msg << "cell " << c << " is a " << CellTypeName(type) << " (type " << type
          << "): only VTK_TETRA, VTK_QUADRATIC_TETRA and 10-node VTK_LAGRANGE_TETRAHEDRON and "
             "VTK_BEZIER_TETRAHEDRON cells are supported";
      return fail();
    }
    grid->GetCellPoints(c, ids);
    const int want = tet ? 4 : 10;
    if (ids->GetNumberOfIds() != want)
    {
      msg << "cell " << c << " (" << CellTypeName(type) << ") has " << ids->GetNumberOfIds()
          << " points; " << want << " are supported";
      return fail();
    }
    Element e{};
    double x[10][3], f[10] = {};
    for (int k = 0; k < want; ++k)
    {
      const vtkIdType id = ids->GetId(k);
      pts->GetPoint(id, x[k]);
      if (!std::isfinite(x[k][0]) || !std::isfinite(x[k][1]) || !std::isfinite(x[k][2]))
      {
        msg << "cell " << c << " has a non-finite point (" << id << ")";
        return fail();
      }
      if (field && !cellData)
      {
        f[k] = field->GetComponent(id, 0);
      }
      if (type == VTK_BEZIER_TETRAHEDRON && weights && weights->GetComponent(id, 0) != 1)
      {
        msg << "cell " << c << ": rational Bezier weights are not supported";
        return fail();
      }
    }
    if (tet)
    {
      // The straight element: edge nodes at the midpoints, a linear field.
      for (int k = 0; k < 6; ++k)
      {
        const int a = Edges[k][0], b = Edges[k][1];
        for (int j = 0; j < 3; ++j)
        {
          x[4 + k][j] = 0.5 * (x[a][j] + x[b][j]);
        }
        f[4 + k] = 0.5 * (f[a] + f[b]);
      }
    }
    else if (type == VTK_BEZIER_TETRAHEDRON)
    {
      // Control points to nodes: x_ij = (b_ij + (x_i + x_j) / 2) / 2.
      for (int k = 0; k < 6; ++k)
      {
        const int a = Edges[k][0], b = Edges[k][1];
        for (int j = 0; j < 3; ++j)
        {
          x[4 + k][j] = 0.5 * (x[4 + k][j] + 0.5 * (x[a][j] + x[b][j]));
        }
        f[4 + k] = 0.5 * (f[4 + k] + 0.5 * (f[a] + f[b]));
      }
    }
    if (field && cellData)
    {
      f[0] = field->GetComponent(c, 0);
    }
    for (int k = 0; k < 10; ++k)
    {
      if (!std::isfinite(f[k]))
      {
        msg << "cell " << c << " has a non-finite field value";
        return fail();
      }
    }
    std::copy(x[0], x[0] + 3, e.O);
    for (int k = 0; k < 10; ++k)
    {
      for (int j = 0; j < 3; ++j)
      {
        e.X[k][j] = x[k][j] - e.O[j];
      }
      e.F[k] = f[k];
    }
    // Box of the corners and the Bezier control points b = 2 x_ij - (x_i + x_j) / 2.
    for (int j = 0; j < 3; ++j)
    {
      double lo = x[0][j], hi = x[0][j];
      for (int k = 1; k < 4; ++k)
      {
        lo = std::min(lo, x[k][j]);
        hi = std::max(hi, x[k][j]);
      }
      for (int k = 0; k < 6; ++k)
      {
        const double b = 2 * x[4 + k][j] - 0.5 * (x[Edges[k][0]][j] + x[Edges[k][1]][j]);
        lo = std::min(lo, b);
        hi = std::max(hi, b);
      }
      e.Box[2 * j] = lo;
      e.Box[2 * j + 1] = hi;
    }
    const double ex = e.Box[1] - e.Box[0], ey = e.Box[3] - e.Box[2], ez = e.Box[5] - e.Box[4];
    e.Size = std::sqrt(ex * ex + ey * ey + ez * ez);
    for (int j = 0; j < 3; ++j)
    {
      const double pad = 1e-12 * e.Size +
        4 * std::numeric_limits<double>::epsilon() *
          std::max(std::fabs(e.Box[2 * j]), std::fabs(e.Box[2 * j + 1]));
      e.Box[2 * j] -= pad;
      e.Box[2 * j + 1] += pad;
    }
    const double m[9] = { e.X[1][0], e.X[2][0], e.X[3][0], e.X[1][1], e.X[2][1], e.X[3][1],
      e.X[1][2], e.X[2][2], e.X[3][2] };
    e.HasMinv = Inverse3(m, e.Minv);
    if (e.HasMinv)
    {
      // x(xi) - x_linear(xi) = sum over edges of 4 L_a L_b (x_ab - midpoint), and
      // sum 4 L_a L_b <= 3/2: the element is within 1.5 delta of its corner
      // tetrahedron. A barycentric's gradient has the length 1 / height.
      double delta = 0;
      for (int k = 0; k < 6; ++k)
      {
        double d2 = 0;
        for (int j = 0; j < 3; ++j)
        {
          const double dv = x[4 + k][j] - 0.5 * (x[Edges[k][0]][j] + x[Edges[k][1]][j]);
          d2 += dv * dv;
        }
        delta = std::max(delta, std::sqrt(d2));
      }
      const double reach = 1.5 * delta * (1 + 1e-12) + 1e-12 * e.Size;
      double g0[3] = { 0, 0, 0 };
      for (int k = 0; k < 3; ++k)
      {
        const double* row = e.Minv + 3 * k;
        e.Reject[k + 1] = -reach * std::sqrt(row[0] * row[0] + row[1] * row[1] + row[2] * row[2]);
        for (int j = 0; j < 3; ++j)
        {
          g0[j] -= row[j];
        }
      }
      e.Reject[0] = -reach * std::sqrt(g0[0] * g0[0] + g0[1] * g0[1] + g0[2] * g0[2]);
    }
    double fmin = f[0], fmax = f[0];
    for (int k = 1; k < 10; ++k)
    {
      fmin = std::min(fmin, f[k]);
      fmax = std::max(fmax, f[k]);
    }
    e.Constant = cellData || !field || fmin == fmax;
    e.DfNoise = 1e-13 * (fmax - fmin + std::max(std::fabs(fmin), std::fabs(fmax))) / e.Size;
    M.ElementOf[c] = static_cast<long long>(M.Elements.size());
    M.Elements.push_back(e);
    M.CellOf.push_back(c);
  }
  M.BuildGrid();
  return true;
}

std::vector<Interval> MarchReference::Intervals(
  const double origin[3], const double direction[3], int samples) const
{
  double d[3] = { direction[0], direction[1], direction[2] };
  Normalize(d);
  double len = 0;
  std::vector<Interval> r = this->P->March(origin, d, samples, len);
  for (Interval& iv : r)
  {
    iv.Cell = this->P->CellOf[iv.Cell];
  }
  return r;
}

PixelResult MarchReference::Ray(const double origin[3], const double direction[3]) const
{
  Transfer tf = this->P->CopyTransfer();
  return this->P->Pixel(origin, direction, tf);
}

void MarchReference::PixelRay(
  vtkCamera* cam, int w, int h, int i, int j, double origin[3], double direction[3])
{
  FrameRay(MakeFrame(cam), w, h, i, j, origin, direction);
}

void MarchReference::Headlight(vtkCamera* cam, int w, int h, double toLight[3])
{
  double o[3], d[3];
  NdcRay(MakeFrame(cam), w, h, 0.0, 0.0, o, d);
  for (int c = 0; c < 3; ++c)
  {
    toLight[c] = -d[c];
  }
}

std::vector<PixelResult> MarchReference::Pixels(
  vtkCamera* cam, int w, int h, const std::vector<int>& pixels) const
{
  std::vector<PixelResult> out(pixels.size());
  const Frame fr = MakeFrame(cam);
  const Impl& M = *this->P;
  vtkSMPTools::For(0, static_cast<vtkIdType>(pixels.size()), 1,
    [&](vtkIdType b, vtkIdType e)
    {
      Transfer tf = M.CopyTransfer(); // this batch's own transfer functions
      for (vtkIdType k = b; k < e; ++k)
      {
        double o[3], d[3];
        FrameRay(fr, w, h, pixels[k] % w, pixels[k] / w, o, d);
        out[k] = M.Pixel(o, d, tf);
      }
    });
  return out;
}

bool MarchReference::Locate(const double x[3], long long& cell, double xi[3]) const
{
  const long long e = this->P->LocateWith(x, nullptr, 0, xi);
  cell = e >= 0 ? this->P->CellOf[e] : -1;
  return e >= 0;
}

double MarchReference::Field(long long cell, const double xi[3]) const
{
  if (cell < 0 || cell >= static_cast<long long>(this->P->ElementOf.size()) ||
    this->P->ElementOf[cell] < 0)
  {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const Element& e = this->P->Elements[this->P->ElementOf[cell]];
  if (this->P->CellData)
  {
    return e.F[0];
  }
  double g[3];
  return FieldAndGradient(e, xi, g);
}

bool MarchReference::Gradient(long long cell, const double xi[3], double grad[3]) const
{
  grad[0] = grad[1] = grad[2] = 0;
  if (cell < 0 || cell >= static_cast<long long>(this->P->ElementOf.size()) ||
    this->P->ElementOf[cell] < 0)
  {
    return false;
  }
  const Element& e = this->P->Elements[this->P->ElementOf[cell]];
  if (e.Constant)
  {
    return true;
  }
  double x[3], J[9], Jinv[9], g[3];
  Map(e, xi, x, J);
  if (!Inverse3(J, Jinv))
  {
    return false;
  }
  FieldAndGradient(e, xi, g);
  for (int c = 0; c < 3; ++c)
  {
    grad[c] = g[0] * Jinv[c] + g[1] * Jinv[3 + c] + g[2] * Jinv[6 + c];
  }
  return true;
}

}
