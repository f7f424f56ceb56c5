// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticCutter: the output contract of docs/design.md, exact
// values against an independent reference (cq::PointLocator: BVH over element
// boxes + converged Newton inversion, sharing nothing with the cutter's ray /
// face-hit / segment code), special planes (on shared faces, through edges,
// touching the mesh at a vertex or an edge, missing it), the real file
// ball.2.vtu, bad settings, caching, far-off and tiny meshes, and the paper's
// method for comparison.
//
// Error measure (docs/design.md, "Error measures"): max over valid samples of
// |value - exact| / range, where range is the input array's nodal range.
//
// Tolerances, and why they hold:
// - 1e-13 of the range (straight cubes, quadratic field): the interpolant is
//   the field itself; what is left is round-off of a 10-term sum and of the
//   affine inverse, a few ulps of |f| <= 0.5625.
// - 1e-10 of the range (curved meshes, real file): the cutter's inversion stops
//   at a Newton step below 1e-13 in parameter units, the reference converges
//   to round-off, so both sit within |grad f| * 1e-13 of the exact value.
//   Float32 outputs (ball.2.vtu) are compared after discounting float rounding.
// - Mask: must equal "Locate >= 0" except at samples within 1e-9 (parameter
//   units) of the outer boundary ("boundary ties": the cutter and the
//   reference compute the sample position along different rounding paths, so
//   a sample exactly on the boundary in exact arithmetic can fall on either
//   side). Ties are reported; the contract that such samples count as inside
//   is asserted in SamplesExactlyOnTheOuterBoundaryCountAsInside.
// - vtkProbeFilter: sample by sample within its own error envelope (see
//   CompareToProbe).
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "cqElement.h"
#include "cqMesh.h"
#include "cqReference.h"

#include "vtkCellData.h"
#include "vtkCellType.h"
#include "vtkCharArray.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkProbeFilter.h" // VTK::FiltersCore, linked through VTK::RenderingCore
#include "vtkSMPTools.h"
#include "vtkStaticCellLocator.h" // VTK::CommonDataModel

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace
{
using cq::Vec3;
using Cutter = vtkCurvedQuadraticCutter;
using Source = vtkCurvedQuadraticPaperSource;

//------------------------------------------------------------------------------
// Meshes
vtkSmartPointer<vtkUnstructuredGrid> Twisted(int resolution = 4, double twist = vtkMath::Pi() / 2)
{
  vtkNew<Source> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(resolution);
  src->SetTwistAngle(twist);
  src->Update();
  vtkSmartPointer<vtkUnstructuredGrid> g = src->GetOutput();
  return g;
}

vtkSmartPointer<vtkUnstructuredGrid> StraightCubes(int resolution = 4)
{
  return Twisted(resolution, 0.0);
}

vtkSmartPointer<vtkUnstructuredGrid> Figure7()
{
  vtkNew<Source> src;
  src->SetSceneToFigure7();
  src->Update();
  vtkSmartPointer<vtkUnstructuredGrid> g = src->GetOutput();
  return g;
}

/// A copy with every point mapped by p -> scale * p + shift.
vtkSmartPointer<vtkUnstructuredGrid> Transformed(
  vtkUnstructuredGrid* g, double scale, const Vec3& shift)
{
  return cqtest::MapPoints(g,
    [&](const double* p, double* q)
    {
      for (int k = 0; k < 3; ++k)
      {
        q[k] = scale * p[k] + shift[k];
      }
    });
}

//------------------------------------------------------------------------------
// Rectangles (vtkPlaneSource convention)
struct Rect
{
  Vec3 O, P1, P2;
  int Nx = 2, Ny = 2;
  Vec3 U() const { return this->P1 - this->O; }
  Vec3 V() const { return this->P2 - this->O; }
  /// Sample (i, j) in world coordinates, as the contract states it.
  Vec3 World(int i, int j) const
  {
    return this->O + (static_cast<double>(i) / (this->Nx - 1)) * this->U() +
      (static_cast<double>(j) / (this->Ny - 1)) * this->V();
  }
};

/// Rectangle centred at c with orthonormal axes from u and v (v is made
/// orthogonal to u), half sizes hu, hv.
Rect Centred(const Vec3& c, const Vec3& u, const Vec3& v, double hu, double hv, int nx, int ny)
{
  const Vec3 eu = cq::Normalized(u);
  const Vec3 ev = cq::Normalized(v - cq::Dot(v, eu) * eu);
  Rect r;
  r.O = c - hu * eu - hv * ev;
  r.P1 = r.O + (2 * hu) * eu;
  r.P2 = r.O + (2 * hv) * ev;
  r.Nx = nx;
  r.Ny = ny;
  return r;
}

/// Rectangle in the plane n.x = d, centred at the projection of c.
Rect InPlane(const Vec3& n, const Vec3& c, double h, int nx, int ny)
{
  const Vec3 en = cq::Normalized(n);
  int least = 0;
  for (int k = 1; k < 3; ++k)
  {
    if (std::abs(en[k]) < std::abs(en[least]))
    {
      least = k;
    }
  }
  Vec3 a;
  a[least] = 1;
  const Vec3 u = cq::Cross(a, en);
  const Vec3 v = cq::Cross(en, cq::Normalized(u));
  return Centred(c, u, v, h, h, nx, ny);
}

Rect AxisRect(int axis, double value, double lo, double hi, int nx, int ny)
{
  // Axis-aligned: first axis the next coordinate, second the one after.
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;
  Rect r;
  r.O[axis] = r.P1[axis] = r.P2[axis] = value;
  r.O[a] = lo;
  r.O[b] = lo;
  r.P1 = r.O;
  r.P1[a] = hi;
  r.P2 = r.O;
  r.P2[b] = hi;
  r.Nx = nx;
  r.Ny = ny;
  return r;
}

void SetRect(Cutter* c, const Rect& r)
{
  c->SetOrigin(r.O.x, r.O.y, r.O.z);
  c->SetPoint1(r.P1.x, r.P1.y, r.P1.z);
  c->SetPoint2(r.P2.x, r.P2.y, r.P2.z);
  c->SetResolution(r.Nx, r.Ny);
}

struct CutResult
{
  vtkSmartPointer<vtkImageData> Image;
  int Errors = 0;
  int Warnings = 0;
  std::string LastError;
  vtkIdType ElementsTouched = 0;
};

CutResult Cut(vtkUnstructuredGrid* g, const Rect& r, int method = Cutter::EXACT)
{
  vtkNew<Cutter> c;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(c);
  c->SetInputData(g);
  SetRect(c, r);
  c->SetMethod(method);
  c->Update();
  CutResult res;
  res.Image = c->GetOutput();
  res.Errors = obs->Errors;
  res.Warnings = obs->Warnings;
  res.LastError = obs->LastError;
  res.ElementsTouched = c->GetLastNumberOfElementsTouched();
  return res;
}

const char* MaskName = "vtkValidPointMask";

vtkCharArray* MaskOf(vtkImageData* img)
{
  return vtkCharArray::SafeDownCast(img->GetPointData()->GetArray(MaskName));
}

using cqtest::Contains;

double RangeOf(vtkDataArray* a, int comp)
{
  double r[2];
  a->GetRange(r, comp);
  return r[1] > r[0] ? r[1] - r[0] : 1.0;
}

/// One float ulp at the magnitude of v (a bound on float(v) - v's doubled error).
double FloatUlp(double v)
{
  const double a = std::max(std::abs(v), static_cast<double>(std::numeric_limits<float>::min()));
  return std::ldexp(1.0, std::ilogb(a) - 23);
}

//------------------------------------------------------------------------------
// The independent reference.
class Reference
{
public:
  explicit Reference(vtkUnstructuredGrid* g)
    : Grid(g)
  {
    cq::MeshOptions opt;
    std::vector<std::string> warnings;
    this->Ok = this->Intake.UpdateMesh(g, opt, this->Error, warnings);
    if (this->Ok)
    {
      this->Loc.Build(this->Intake.GetMesh());
      cq::Box3 b;
      for (const Vec3& p : this->Intake.GetMesh().Control)
      {
        b.Add(p);
      }
      this->Size = cq::Norm(b.Max - b.Min);
    }
  }

  const cq::Mesh& Mesh() const { return this->Intake.GetMesh(); }

  /// Sample (i, j) in the mesh's local frame, computed the way the cutter
  /// does (origin moved to the local frame first, so far-off meshes keep
  /// their precision).
  Vec3 Local(const Rect& r, int i, int j) const
  {
    return (r.O - this->Mesh().Origin) + (static_cast<double>(i) / (r.Nx - 1)) * r.U() +
      (static_cast<double>(j) / (r.Ny - 1)) * r.V();
  }

  /// Bezier coefficients of one component of a point or cell array.
  std::vector<double> Field(vtkDataArray* a, int comp, bool cellData = false)
  {
    std::string err;
    const bool ok =
      this->Intake.UpdateField(a, cellData, vtkCurvedQuadraticIntake::COMPONENT, comp, err);
    EXPECT_TRUE(ok) << err;
    return ok ? this->Intake.GetField() : std::vector<double>();
  }

  /// Largest minimum barycentric weight over the converged inversions of the
  /// elements whose boxes are near x: > 0 inside, < 0 outside, ~0 on the
  /// boundary (-1e300 when no element is near).
  double DepthWeight(const Vec3& x) const
  {
    double best = -1e300;
    cq::Box3 q;
    const double pad = 1e-9 * this->Size;
    q.Add(x - Vec3(pad, pad, pad));
    q.Add(x + Vec3(pad, pad, pad));
    cq::QueryBox(this->Loc.Elements, q,
      [&](uint32_t e)
      {
        const cq::InverseResult r = cq::Invert(this->Mesh().Element(e), x);
        if (r.Status == cq::InverseStatus::Failed)
        {
          return;
        }
        best = std::max(best, cq::MinWeight(r.Uvw));
      });
    return best;
  }

  vtkUnstructuredGrid* Grid;
  vtkCurvedQuadraticIntake Intake;
  cq::PointLocator Loc;
  bool Ok = false;
  std::string Error;
  double Size = 1;
};

/// What a comparison found.
struct Check
{
  vtkIdType Samples = 0;
  vtkIdType Valid = 0;     ///< mask 1 in the cutter
  vtkIdType RefInside = 0; ///< Locate >= 0
  vtkIdType BoundaryTies =
    0; ///< mask != Locate, sample within 1e-9 (parameter units) of the boundary
  vtkIdType Disagreements = 0; ///< mask != Locate elsewhere (a bug)
  vtkIdType BadMaskOrZero = 0; ///< mask not 0/1, or a nonzero value where mask is 0
  double MaxErr = 0;           ///< relative to the array's range, over samples both call inside
  std::string Worst;
  std::string FirstDisagreement;

  void Print(const std::string& what) const
  {
    std::cout << "  [" << what << "] samples " << Samples << ", valid " << Valid
              << ", reference inside " << RefInside << ", max error " << MaxErr
              << " of the range, boundary ties " << BoundaryTies << ", disagreements "
              << Disagreements << "\n";
    if (!FirstDisagreement.empty())
    {
      std::cout << "    first mask difference: " << FirstDisagreement << "\n";
    }
  }
};

/// Compares every sample of `img` (array `name`, all components, point or cell
/// data of the input) against the reference.
Check CompareToReference(Reference& ref, vtkImageData* img, const Rect& r, const char* name)
{
  Check ck;
  vtkDataArray* in = ref.Grid->GetPointData()->GetArray(name);
  bool cellData = false;
  if (!in)
  {
    in = ref.Grid->GetCellData()->GetArray(name);
    cellData = true;
  }
  vtkDataArray* out = img->GetPointData()->GetArray(name);
  vtkCharArray* mask = MaskOf(img);
  EXPECT_NE(in, nullptr) << name;
  EXPECT_NE(out, nullptr) << name;
  EXPECT_NE(mask, nullptr);
  if (!in || !out || !mask)
  {
    ck.Disagreements = -1;
    return ck;
  }
  const int nc = in->GetNumberOfComponents();
  EXPECT_EQ(out->GetNumberOfComponents(), nc) << name;
  std::vector<std::vector<double>> coeffs(nc);
  std::vector<double> range(nc);
  for (int c = 0; c < nc; ++c)
  {
    coeffs[c] = ref.Field(in, c, cellData);
    range[c] = RangeOf(in, c);
  }
  const bool isFloat = out->GetDataType() == VTK_FLOAT;
  for (int j = 0; j < r.Ny; ++j)
  {
    for (int i = 0; i < r.Nx; ++i)
    {
      const vtkIdType id = static_cast<vtkIdType>(j) * r.Nx + i;
      ++ck.Samples;
      const Vec3 x = ref.Local(r, i, j);
      Vec3 uvw;
      const int32_t e = ref.Loc.Locate(x, uvw);
      const int m = mask->GetValue(id);
      if (m != 0 && m != 1)
      {
        ++ck.BadMaskOrZero;
      }
      ck.Valid += m == 1;
      ck.RefInside += e >= 0;
      if ((m == 1) != (e >= 0))
      {
        const double w = ref.DepthWeight(x);
        std::ostringstream s;
        s << "(" << i << ", " << j << ") at local (" << x.x << ", " << x.y << ", " << x.z
          << "): cutter mask " << m << ", Locate " << e << ", depth weight " << w;
        if (ck.FirstDisagreement.empty())
        {
          ck.FirstDisagreement = s.str();
        }

        if (std::abs(w) <= 1e-9)
        {
          ++ck.BoundaryTies;
        }
        else
        {
          ++ck.Disagreements;
        }
      }
      for (int c = 0; c < nc; ++c)
      {
        const double v = out->GetComponent(id, c);
        if (m != 1)
        {
          ck.BadMaskOrZero += v != 0.0;
          continue;
        }
        if (e < 0)
        {
          continue;
        }
        const double exact = cq::EvalScalar(coeffs[c].data() + 10 * static_cast<int64_t>(e), uvw);
        double err = std::abs(v - exact);
        if (isFloat)
        {
          // The output keeps the input's type: float rounding is not the cutter's error.
          err = std::max(0.0, err - 0.5 * FloatUlp(std::abs(exact) + 1e-10 * range[c]));
        }
        const double rel = err / range[c];
        if (rel > ck.MaxErr)
        {
          ck.MaxErr = rel;
          std::ostringstream s;
          s << name << "[" << c << "] at (" << i << ", " << j << "): cutter " << v << ", exact "
            << exact;
          ck.Worst = s.str();
        }
      }
    }
  }
  return ck;
}

/// vtkProbeFilter (with vtkStaticCellLocator) at the same sample points.
///
/// What vtkProbeFilter computes, from VTK's vtkQuadraticTetra::EvaluatePosition:
/// a damped Newton iteration (half steps) from the centre, stopped once every
/// parametric step is below 1e-5 (half steps shrink the error by 1/2, so the
/// error left equals the last step, < 1e-5 per coordinate), and a point counts
/// as inside a cell when its parametric coordinates are within 1e-3 outside
/// it; the first such cell the locator returns is interpolated, i.e. possibly
/// extrapolated up to 1e-3 beyond its faces. So, per sample, its value lies in
/// the envelope of f_e(x) +- 2e-5 |df_e/du|_1 over the elements e with
/// minimum barycentric weight >= -1e-3 at x (exact inversions; the factor 2
/// covers the Newton nonlinearity), widened by a float ulp (both outputs keep
/// the input's type) and 1e-12 of the range. That is asserted sample by sample;
/// the plain difference to the cutter relative to the range (vtkProbeFilter is
/// accurate to about 1e-5) is reported.
struct ProbeCheck
{
  vtkIdType BothValid = 0;
  vtkIdType MaskDiffers = 0;
  double MaxErr = 0;      ///< |cutter - probe| relative to the array's range
  vtkIdType Above1e5 = 0; ///< values differing by more than 1e-5 of the range
  vtkIdType Outside = 0;  ///< probe values outside their envelope
  std::string FirstOutside;
};

ProbeCheck CompareToProbe(
  Reference& ref, vtkUnstructuredGrid* g, vtkImageData* img, const Rect& r, const char* name)
{
  ProbeCheck pc;
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  for (int j = 0; j < r.Ny; ++j)
  {
    for (int i = 0; i < r.Nx; ++i)
    {
      const Vec3 x = r.World(i, j);
      pts->InsertNextPoint(x.x, x.y, x.z);
    }
  }
  vtkNew<vtkPolyData> probePoints;
  probePoints->SetPoints(pts);
  vtkNew<vtkProbeFilter> probe;
  vtkNew<vtkStaticCellLocator> locator;
  probe->SetInputData(probePoints);
  probe->SetSourceData(g);
  probe->SetCellLocatorPrototype(locator);
  probe->Update();
  vtkDataSet* po = probe->GetOutput();
  vtkDataArray* pv = po->GetPointData()->GetArray(name);
  vtkDataArray* pm = po->GetPointData()->GetArray(MaskName);
  vtkDataArray* cv = img->GetPointData()->GetArray(name);
  vtkCharArray* cm = MaskOf(img);
  EXPECT_NE(pv, nullptr);
  EXPECT_NE(pm, nullptr);
  if (!pv || !pm || !cv || !cm)
  {
    pc.Outside = -1;
    return pc;
  }
  vtkDataArray* in = g->GetPointData()->GetArray(name);
  const int nc = in->GetNumberOfComponents();
  std::vector<std::vector<double>> coeffs(nc);
  std::vector<double> range(nc);
  for (int c = 0; c < nc; ++c)
  {
    coeffs[c] = ref.Field(in, c);
    range[c] = RangeOf(in, c);
  }
  const bool isFloat = pv->GetDataType() == VTK_FLOAT;
  std::vector<double> lo(nc), hi(nc);
  for (int j = 0; j < r.Ny; ++j)
  {
    for (int i = 0; i < r.Nx; ++i)
    {
      const vtkIdType id = static_cast<vtkIdType>(j) * r.Nx + i;
      const bool a = cm->GetValue(id) == 1, b = pm->GetComponent(id, 0) != 0;
      pc.MaskDiffers += a != b;
      if (!(a && b))
      {
        continue;
      }
      ++pc.BothValid;
      // The envelope over the elements vtkProbeFilter may have used.
      const Vec3 x = ref.Local(r, i, j);
      std::fill(lo.begin(), lo.end(), 1e300);
      std::fill(hi.begin(), hi.end(), -1e300);
      cq::Box3 q;
      const double pad = 1e-3 * ref.Size;
      q.Add(x - Vec3(pad, pad, pad));
      q.Add(x + Vec3(pad, pad, pad));
      cq::QueryBox(ref.Loc.Elements, q,
        [&](uint32_t e)
        {
          const cq::InverseResult inv = cq::Invert(ref.Mesh().Element(e), x);
          if (inv.Status == cq::InverseStatus::Failed || cq::MinWeight(inv.Uvw) < -1e-3)
          {
            return;
          }
          for (int c = 0; c < nc; ++c)
          {
            const double* ce = coeffs[c].data() + 10 * static_cast<int64_t>(e);
            const double v = cq::EvalScalar(ce, inv.Uvw);
            const Vec3 du = cq::EvalScalarGradientParam(ce, inv.Uvw);
            const double slack = 2e-5 * (std::abs(du.x) + std::abs(du.y) + std::abs(du.z));
            lo[c] = std::min(lo[c], v - slack);
            hi[c] = std::max(hi[c], v + slack);
          }
        });
      for (int c = 0; c < nc; ++c)
      {
        const double vc = cv->GetComponent(id, c), vp = pv->GetComponent(id, c);
        const double d = std::abs(vc - vp);
        pc.MaxErr = std::max(pc.MaxErr, d / range[c]);
        pc.Above1e5 += d > 1e-5 * range[c];
        const double margin = (isFloat ? FloatUlp(std::abs(vp)) : 0.0) + 1e-12 * range[c];
        if (!(vp >= lo[c] - margin && vp <= hi[c] + margin))
        {
          if (pc.Outside++ == 0)
          {
            std::ostringstream s;
            s << name << "[" << c << "] at (" << i << ", " << j << "): probe " << vp
              << ", envelope [" << lo[c] << ", " << hi[c] << "], cutter " << vc;
            pc.FirstOutside = s.str();
          }
        }
      }
    }
  }
  return pc;
}

void PrintProbe(const ProbeCheck& pc, const std::string& what)
{
  std::cout << "  [" << what << " vs vtkProbeFilter] both valid " << pc.BothValid
            << ", mask differs " << pc.MaskDiffers << ", max difference " << pc.MaxErr
            << " of the range (" << pc.Above1e5 << " values above 1e-5), " << pc.Outside
            << " outside vtkProbeFilter's own error envelope\n";
}

/// The cut must be clean: no error, the contract's shape, masks 0/1, zeros outside.
void ExpectCleanCut(const CutResult& res, const Rect& r)
{
  EXPECT_EQ(res.Errors, 0) << res.LastError;
  ASSERT_NE(res.Image, nullptr);
  int dims[3];
  res.Image->GetDimensions(dims);
  EXPECT_EQ(dims[0], r.Nx);
  EXPECT_EQ(dims[1], r.Ny);
  EXPECT_EQ(dims[2], 1);
  ASSERT_NE(MaskOf(res.Image), nullptr);
}

/// Runs a cut and checks it against the reference: value error <= tol of the
/// range on every sample both call inside, no mask disagreement away from the
/// boundary (a disagreement within 1e-9 in parameter units of the boundary is a
/// tie decided by round-off in the sample position and is only reported), and
/// at most maxTies of those (< 0: any number; planes built to put samples
/// exactly on the outer boundary; the boundary rule itself is asserted in
/// SamplesExactlyOnTheOuterBoundaryCountAsInside).
Check CheckCut(vtkUnstructuredGrid* g, Reference& ref, const Rect& r, const char* name,
  const std::string& what, double tol = 1e-10, vtkIdType maxTies = 0)
{
  const CutResult res = Cut(g, r);
  ExpectCleanCut(res, r);
  const Check ck = CompareToReference(ref, res.Image, r, name);
  ck.Print(what);
  EXPECT_LE(ck.MaxErr, tol) << what << ": " << ck.Worst;
  EXPECT_EQ(ck.Disagreements, 0) << what << ": " << ck.FirstDisagreement;
  if (maxTies >= 0)
  {
    EXPECT_LE(ck.BoundaryTies, maxTies) << what << ": " << ck.FirstDisagreement;
  }
  EXPECT_EQ(ck.BadMaskOrZero, 0) << what;
  return ck;
}
} // namespace

//==============================================================================
// 1. Linear-edge mesh with a quadratic field: exact to round-off.
//==============================================================================
TEST(Cutter, StraightCubesReproduceTheQuadraticFieldExactly)
{
  // TwistAngle 0: all 320 tetrahedra have straight edges (node coordinates are
  // multiples of 1/8, exact in binary), and f = 3/4 |x|^2 is quadratic, so the
  // elements' interpolant is f itself. The only error is round-off in the
  // inversion and in the 10-term sum: a few ulps of |f| <= 0.5625, far below
  // the asserted 1e-13 of the range (0.5625).
  auto g = StraightCubes();
  vtkDataArray* f = g->GetPointData()->GetArray("f");
  ASSERT_NE(f, nullptr);
  const double range = RangeOf(f, 0);
  EXPECT_NEAR(range, 0.5625, 1e-15);
  const std::vector<std::pair<std::string, Rect>> planes = {
    { "oblique n=(1,2,2)", InPlane(Vec3(1, 2, 2), Vec3(0.05, -0.02, 0.03), 0.95, 73, 69) },
    { "oblique n=(-3,1,7)", InPlane(Vec3(-3, 1, 7), Vec3(0.1, 0.2, -0.15), 0.9, 64, 61) },
    { "z=0.1", AxisRect(2, 0.1, -0.75, 0.75, 61, 61) },
    { "y=-0.3", AxisRect(1, -0.3, -0.7, 0.7, 57, 50) },
    { "x=0 (shared faces)", AxisRect(0, 0.0, -0.75, 0.75, 61, 61) },
  };
  for (const auto& [what, r] : planes)
  {
    const CutResult res = Cut(g, r);
    ExpectCleanCut(res, r);
    vtkDataArray* out = res.Image->GetPointData()->GetArray("f");
    vtkCharArray* mask = MaskOf(res.Image);
    ASSERT_NE(out, nullptr);
    double maxErr = 0;
    int inside = 0, onBoundary = 0, wrongMask = 0, boundaryOut = 0;
    std::string firstWrong;
    for (int j = 0; j < r.Ny; ++j)
    {
      for (int i = 0; i < r.Nx; ++i)
      {
        const vtkIdType id = static_cast<vtkIdType>(j) * r.Nx + i;
        const Vec3 x = r.World(i, j);
        const double d = std::max(std::abs(x.x), std::max(std::abs(x.y), std::abs(x.z))) - 0.5;
        const int m = mask->GetValue(id);
        // Strictly inside (outside) by more than round-off of the sample
        // position: mask 1 (0). Within 1e-12: on the boundary, which the
        // contract counts as inside; reported here, asserted in
        // SamplesExactlyOnTheOuterBoundaryCountAsInside.
        const int expected = d <= 1e-12 ? 1 : 0;
        if (std::abs(d) <= 1e-12)
        {
          ++onBoundary;
          boundaryOut += m == 0;
        }
        else if (m != expected)
        {
          ++wrongMask;
          if (firstWrong.empty())
          {
            std::ostringstream s;
            s << "(" << i << ", " << j << ") at (" << x.x << ", " << x.y << ", " << x.z
              << "): mask " << m;
            firstWrong = s.str();
          }
        }
        const double v = out->GetComponent(id, 0);
        if (m == 1)
        {
          ++inside;
          maxErr = std::max(maxErr, std::abs(v - 0.75 * cq::Dot(x, x)) / range);
        }
        else
        {
          EXPECT_EQ(v, 0.0);
        }
      }
    }
    std::cout << "  [" << what << "] inside " << inside << ", on the boundary " << onBoundary
              << " (" << boundaryOut << " of them mask 0), max error " << maxErr
              << " of the range\n";
    EXPECT_GT(inside, 0) << what;
    EXPECT_EQ(wrongMask, 0) << what << ": " << firstWrong;
    EXPECT_LE(maxErr, 1e-13) << what;
  }
}

//==============================================================================
// 2. Curved meshes: every sample against the converged Newton reference.
//==============================================================================
TEST(Cutter, Figure7TetrahedronMatchesTheNewtonReference)
{
  // Tolerance 1e-10 of the range: the cutter converges its inversion to a
  // Newton step below 1e-13 (parameter units), so the value error is
  // |grad f| * 1e-13 plus round-off, orders of magnitude below 1e-10.
  auto g = Figure7();
  Reference ref(g);
  ASSERT_TRUE(ref.Ok) << ref.Error;
  const double s3 = std::sqrt(3.0);
  const Vec3 centroid(0.5, s3 / 6, std::sqrt(2.0 / 3.0) / 4);
  CheckCut(g, ref, InPlane(Vec3(0.3, -0.5, 1.0), centroid, 0.75, 81, 77), "density",
    "fig7 oblique through the centroid");
  CheckCut(g, ref, InPlane(Vec3(1, 1, 1), centroid + Vec3(0.05, 0.05, 0.05), 0.8, 70, 75),
    "density", "fig7 oblique n=(1,1,1)");
  CheckCut(g, ref, AxisRect(2, 0.3, -0.25, 1.25, 81, 81), "density", "fig7 z=0.3");
  CheckCut(g, ref, AxisRect(0, 0.5, -0.3, 1.2, 76, 80), "density", "fig7 x=0.5");
  CheckCut(g, ref, AxisRect(1, 0.25, -0.3, 1.2, 80, 76), "density", "fig7 y=0.25");
}

TEST(Cutter, TwistedMeshMatchesTheNewtonReference)
{
  auto g = Twisted();
  Reference ref(g);
  ASSERT_TRUE(ref.Ok) << ref.Error;
  ASSERT_EQ(ref.Mesh().NumElements(), 320);
  CheckCut(g, ref, InPlane(Vec3(1, 2, 3), Vec3(0.02, -0.03, 0.05), 0.95, 81, 79), "f",
    "twisted oblique n=(1,2,3)");
  CheckCut(g, ref, InPlane(Vec3(-2, 0.5, 1), Vec3(-0.1, 0.1, -0.1), 0.95, 77, 80), "f",
    "twisted oblique n=(-2,0.5,1)");
  CheckCut(g, ref, AxisRect(2, 0.1, -0.8, 0.8, 81, 81), "f", "twisted z=0.1");
  // Rows 15 and 65 of the axis-aligned rectangles lie in the bottom and top
  // boundary faces (z = -1/2, 1/2): samples there are on the boundary.
  CheckCut(g, ref, AxisRect(0, 0.13, -0.8, 0.8, 81, 81), "f", "twisted x=0.13", 1e-10, -1);
  // Rotation about z keeps horizontal faces horizontal: z = 0 and z = 0.25
  // lie exactly on shared faces between two layers of elements.
  CheckCut(g, ref, AxisRect(2, 0.0, -0.8, 0.8, 81, 81), "f", "twisted z=0 (on shared faces)");
  CheckCut(g, ref, AxisRect(2, 0.25, -0.8, 0.8, 81, 81), "f", "twisted z=0.25 (on shared faces)");
  // x = 0 contains the z axis, a column of shared vertical edges.
  CheckCut(g, ref, AxisRect(0, 0.0, -0.8, 0.8, 81, 81), "f", "twisted x=0 (through shared edges)",
    1e-10, -1);
  // The straight mesh's plane x = y holds the vertical lattice edges at x = y.
  auto straight = StraightCubes();
  Reference sref(straight);
  ASSERT_TRUE(sref.Ok) << sref.Error;
  CheckCut(straight, sref, Centred(Vec3(0, 0, 0), Vec3(1, 1, 0), Vec3(0, 0, 1), 0.8, 0.6, 81, 61),
    "f", "straight x=y (through shared edges)");
  // Seeded random oblique planes through the twisted mesh.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int k = 0; k < 4; ++k)
  {
    const Vec3 n(uni(rng), uni(rng), uni(rng));
    const Vec3 c(0.3 * uni(rng), 0.3 * uni(rng), 0.3 * uni(rng));
    CheckCut(g, ref, InPlane(n, c, 1.0, 53, 49), "f", "twisted random plane " + std::to_string(k));
  }
}

TEST(Cutter, TwistedMeshAgreesWithVtkProbeFilter)
{
  // Within vtkProbeFilter's own accuracy, sample by sample (see CompareToProbe);
  // the plain difference is also below 1e-4 of the range (measured ~1e-5).
  auto g = Twisted();
  Reference ref(g);
  ASSERT_TRUE(ref.Ok);
  const Rect r = InPlane(Vec3(1, 2, 3), Vec3(0.02, -0.03, 0.05), 0.95, 61, 59);
  const CutResult res = Cut(g, r);
  ExpectCleanCut(res, r);
  const ProbeCheck pc = CompareToProbe(ref, g, res.Image, r, "f");
  PrintProbe(pc, "twisted f");
  EXPECT_GT(pc.BothValid, 1000);
  EXPECT_EQ(pc.Outside, 0) << pc.FirstOutside;
  EXPECT_LE(pc.MaxErr, 1e-4);
}

namespace
{
// Planes touching the straight cube [-1/2, 1/2]^3 only at a vertex or along an
// edge, with dyadic corners and axes so that the contract's sample positions
// on the contact are exact (the reference sees them exactly on the boundary).
// x + y + z = 3/2 meets the cube only at (1/2, 1/2, 1/2): sample (15, 15).
Rect VertexTouchingRect()
{
  Rect r;
  r.O = Vec3(0.3125, 0.5625, 0.625);
  r.P1 = r.O + Vec3(0.25, -0.25, 0);      // (1, -1, 0) / 4
  r.P2 = r.O + Vec3(0.125, 0.125, -0.25); // (1, 1, -2) / 8
  r.Nx = r.Ny = 31;
  return r;
}
// x + y = 1 meets the cube only along the edge x = y = 1/2. alongEdge: the
// first axis (the rows) along the edge, row 15 on it; else the rows cross it
// at column 15.
Rect EdgeTouchingRect(bool alongEdge)
{
  Rect r;
  r.O = Vec3(0.25, 0.75, -0.75);
  const Vec3 across(0.5, -0.5, 0), along(0, 0, 1.5);
  r.P1 = r.O + (alongEdge ? along : across);
  r.P2 = r.O + (alongEdge ? across : along);
  r.Nx = alongEdge ? 61 : 31;
  r.Ny = alongEdge ? 31 : 61;
  return r;
}
} // namespace

TEST(Cutter, PlanesTouchingTheMeshAtAVertexOrAnEdge)
{
  // No error; no sample off the contact is valid (a valid sample the reference
  // puts outside by more than 1e-9 would be a disagreement); valid samples are
  // exact. Whether the contact samples themselves are valid is the boundary
  // rule, asserted in SamplesExactlyOnTheOuterBoundaryCountAsInside.
  auto g = StraightCubes();
  Reference ref(g);
  ASSERT_TRUE(ref.Ok) << ref.Error;
  {
    const Check ck = CheckCut(g, ref, VertexTouchingRect(), "f", "touching the vertex", 1e-10, -1);
    EXPECT_LE(ck.Valid, 1);
    EXPECT_EQ(ck.RefInside, 1);
  }
  {
    const Check ck =
      CheckCut(g, ref, EdgeTouchingRect(true), "f", "touching an edge, rows along it", 1e-10, -1);
    EXPECT_LE(ck.Valid, 41);
    EXPECT_EQ(ck.RefInside, 41);
  }
  {
    const Check ck =
      CheckCut(g, ref, EdgeTouchingRect(false), "f", "touching an edge, rows across it", 1e-10, -1);
    EXPECT_LE(ck.Valid, 41);
    EXPECT_EQ(ck.RefInside, 41);
  }
}

TEST(Cutter, SamplesExactlyOnTheOuterBoundaryCountAsInside)
{
  // docs/design.md and the cutter's header: segments are half-open [S0, S1) with the
  // mesh's last exit closed, so a sample exactly on the outer boundary (in
  // the contract's exact arithmetic) is inside, as it is for the reference
  // (Locate accepts barycentric weights >= -1e-12). Cases: samples on the
  // entry and exit faces of straight rows, rows lying in a boundary face,
  // rows crossing a touching edge, a plane touching a vertex.
  struct Case
  {
    std::string What;
    vtkSmartPointer<vtkUnstructuredGrid> Grid;
    Rect R;
  };
  std::vector<Case> cases = {
    { "straight z=0.1, samples on x, y = +-1/2", StraightCubes(),
      AxisRect(2, 0.1, -0.75, 0.75, 61, 61) },
    { "straight x=0, samples on y, z = +-1/2", StraightCubes(),
      AxisRect(0, 0.0, -0.75, 0.75, 61, 61) },
    { "twisted x=0.13, rows in the top and bottom faces", Twisted(),
      AxisRect(0, 0.13, -0.8, 0.8, 81, 81) },
    { "straight, rows crossing a touching edge", StraightCubes(), EdgeTouchingRect(false) },
    { "straight, plane touching a vertex", StraightCubes(), VertexTouchingRect() },
  };
  const std::string ball = cqtest::DataDir() + "/ball.2.vtu";
  if (cqtest::HaveFile(ball))
  {
    // Row y = 0 of the cut through the sphere's centre leaves the sphere at
    // the boundary node (0.05, 0, 0.5), sample (66, 36).
    cases.push_back({ "ball.2.vtu z=0.5, a row's exit through a node", cqtest::ReadGrid(ball),
      AxisRect(2, 0.5, -0.06, 0.06, 73, 73) });
  }
  vtkIdType total = 0;
  std::ostringstream summary;
  for (const Case& c : cases)
  {
    Reference ref(c.Grid);
    ASSERT_TRUE(ref.Ok);
    const CutResult res = Cut(c.Grid, c.R);
    ExpectCleanCut(res, c.R);
    const char* array = c.Grid->GetPointData()->GetArray("f") ? "f" : "U";
    const Check ck = CompareToReference(ref, res.Image, c.R, array);
    ck.Print(c.What);
    EXPECT_EQ(ck.Disagreements, 0) << c.What << ": " << ck.FirstDisagreement;
    EXPECT_LE(ck.MaxErr, 1e-10) << c.What << ": " << ck.Worst;
    total += ck.BoundaryTies;
    if (ck.BoundaryTies > 0)
    {
      summary << "\n  " << c.What << ": " << ck.BoundaryTies << " of " << ck.RefInside
              << " inside samples dropped, first " << ck.FirstDisagreement;
    }
  }
  // The contract: a sample on the outer boundary counts as inside (BuildSegments
  // keeps touching contacts as zero-length segments), so no tie may be dropped.
  EXPECT_EQ(total, 0) << "samples on the mesh's outer boundary dropped:" << summary.str();
}

TEST(Cutter, PlaneMissingTheMeshIsAllOutside)
{
  auto g = Twisted();
  // Entirely above the mesh, and a rectangle beside the mesh in a plane that
  // does cross it (rows' lines run through the mesh, their samples do not).
  for (const Rect& r : { AxisRect(2, 2.0, -1, 1, 40, 30), AxisRect(2, 0.2, 1.0, 2.0, 40, 30) })
  {
    const CutResult res = Cut(g, r);
    ExpectCleanCut(res, r);
    vtkCharArray* mask = MaskOf(res.Image);
    vtkDataArray* f = res.Image->GetPointData()->GetArray("f");
    ASSERT_NE(f, nullptr);
    ASSERT_EQ(mask->GetNumberOfTuples(), 1200);
    for (vtkIdType id = 0; id < 1200; ++id)
    {
      ASSERT_EQ(mask->GetValue(id), 0) << id;
      ASSERT_EQ(f->GetComponent(id, 0), 0.0) << id;
    }
    EXPECT_EQ(res.ElementsTouched, 0);
  }
}

//==============================================================================
// 3. The output contract.
//==============================================================================
TEST(Cutter, OutputGeometryArraysAndMask)
{
  auto base = Twisted();
  vtkNew<vtkUnstructuredGrid> g;
  g->DeepCopy(base);
  const vtkIdType np = g->GetNumberOfPoints();
  // Extra arrays: the node positions (3 components; the isoparametric map
  // interpolates them exactly, so the resampled value is the sample position
  // itself), a float array, and two cell arrays.
  vtkNew<vtkDoubleArray> coords;
  coords->SetName("coords");
  coords->SetNumberOfComponents(3);
  coords->SetNumberOfTuples(np);
  vtkNew<vtkFloatArray> ffloat;
  ffloat->SetName("f_float");
  ffloat->SetNumberOfTuples(np);
  for (vtkIdType i = 0; i < np; ++i)
  {
    double p[3];
    g->GetPoint(i, p);
    coords->SetTuple(i, p);
    ffloat->SetValue(i, static_cast<float>(0.75 * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2])));
  }
  g->GetPointData()->AddArray(coords);
  g->GetPointData()->AddArray(ffloat);
  vtkNew<vtkDoubleArray> cellId;
  cellId->SetName("cellid");
  vtkNew<vtkFloatArray> cell2;
  cell2->SetName("cell2");
  cell2->SetNumberOfComponents(2);
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    cellId->InsertNextValue(static_cast<double>(c));
    cell2->InsertNextTuple2(-static_cast<double>(c), 0.5 * c);
  }
  g->GetCellData()->AddArray(cellId);
  g->GetCellData()->AddArray(cell2);

  const Rect r = InPlane(Vec3(1, -2, 2.5), Vec3(0.03, 0.01, -0.02), 0.9, 57, 43);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  SetRect(cutter, r);
  cutter->Update();
  vtkImageData* img = cutter->GetOutput();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  ExpectCleanCut(CutResult{ img, obs->Errors, 0, "", 0 }, r);
  ASSERT_EQ(img->GetNumberOfPoints(), 57 * 43);

  // Origin, spacing and direction matrix say what the contract says.
  const double* o = img->GetOrigin();
  EXPECT_EQ(o[0], r.O.x);
  EXPECT_EQ(o[1], r.O.y);
  EXPECT_EQ(o[2], r.O.z);
  const double* sp = img->GetSpacing();
  EXPECT_NEAR(sp[0], cq::Norm(r.U()) / 56, 1e-15);
  EXPECT_NEAR(sp[1], cq::Norm(r.V()) / 42, 1e-15);
  vtkMatrix3x3* dir = img->GetDirectionMatrix();
  ASSERT_NE(dir, nullptr);
  const Vec3 eu = cq::Normalized(r.U()), ev = cq::Normalized(r.V());
  for (int k = 0; k < 3; ++k)
  {
    EXPECT_NEAR(dir->GetElement(k, 0), eu[k], 1e-15);
    EXPECT_NEAR(dir->GetElement(k, 1), ev[k], 1e-15);
  }
  EXPECT_NEAR(dir->Determinant(), 1.0, 1e-14);
  // A few (i, j), corners included: TransformIndexToPhysicalPoint equals
  // origin + i/(nx-1) (p1-o) + j/(ny-1) (p2-o) to a few ulps of the size.
  std::mt19937 rng(20240604);
  std::vector<std::pair<int, int>> ij = { { 0, 0 }, { 56, 0 }, { 0, 42 }, { 56, 42 } };
  for (int k = 0; k < 8; ++k)
  {
    ij.emplace_back(static_cast<int>(rng() % 57), static_cast<int>(rng() % 43));
  }
  for (const auto& [i, j] : ij)
  {
    double xyz[3];
    img->TransformIndexToPhysicalPoint(i, j, 0, xyz);
    const Vec3 want = r.World(i, j);
    EXPECT_NEAR(xyz[0], want.x, 1e-14) << i << ", " << j;
    EXPECT_NEAR(xyz[1], want.y, 1e-14) << i << ", " << j;
    EXPECT_NEAR(xyz[2], want.z, 1e-14) << i << ", " << j;
  }

  // Every point array with its name, type and components; cell arrays too; the mask.
  vtkPointData* pd = img->GetPointData();
  EXPECT_EQ(pd->GetNumberOfArrays(), 6); // f, coords, f_float, cellid, cell2, mask
  struct Expect
  {
    const char* Name;
    int Type, Components;
  };
  for (const Expect& e : { Expect{ "f", VTK_DOUBLE, 1 }, Expect{ "coords", VTK_DOUBLE, 3 },
         Expect{ "f_float", VTK_FLOAT, 1 }, Expect{ "cellid", VTK_DOUBLE, 1 },
         Expect{ "cell2", VTK_FLOAT, 2 } })
  {
    vtkDataArray* a = pd->GetArray(e.Name);
    ASSERT_NE(a, nullptr) << e.Name;
    EXPECT_EQ(a->GetDataType(), e.Type) << e.Name;
    EXPECT_EQ(a->GetNumberOfComponents(), e.Components) << e.Name;
    EXPECT_EQ(a->GetNumberOfTuples(), 57 * 43) << e.Name;
  }
  vtkDataArray* mask = pd->GetArray(MaskName);
  ASSERT_NE(vtkCharArray::SafeDownCast(mask), nullptr) << "the mask must be a vtkCharArray";
  EXPECT_EQ(mask->GetNumberOfComponents(), 1);

  // The resampled node positions are the sample positions (isoparametric
  // identity x(uvw) = sum N_i x_i): 1e-12 of the mesh size checks the exact
  // inversion with no reference at all. Cell arrays: the containing element's
  // value, checked away from faces (where either neighbour is right).
  Reference ref(g);
  ASSERT_TRUE(ref.Ok) << ref.Error;
  vtkDataArray* oc = pd->GetArray("coords");
  vtkDataArray* oid = pd->GetArray("cellid");
  vtkDataArray* oc2 = pd->GetArray("cell2");
  double maxPos = 0;
  int interior = 0, valid = 0;
  for (int j = 0; j < r.Ny; ++j)
  {
    for (int i = 0; i < r.Nx; ++i)
    {
      const vtkIdType id = static_cast<vtkIdType>(j) * r.Nx + i;
      if (mask->GetComponent(id, 0) != 1)
      {
        EXPECT_EQ(oid->GetComponent(id, 0), 0.0);
        continue;
      }
      ++valid;
      const Vec3 x = r.World(i, j);
      for (int c = 0; c < 3; ++c)
      {
        maxPos = std::max(maxPos, std::abs(oc->GetComponent(id, c) - x[c]));
      }
      Vec3 uvw;
      const int32_t e = ref.Loc.Locate(ref.Local(r, i, j), uvw);
      if (e >= 0 && cq::MinWeight(uvw) > 1e-6)
      {
        ++interior;
        const double cid = static_cast<double>(ref.Mesh().CellIds[e]);
        EXPECT_EQ(oid->GetComponent(id, 0), cid) << i << ", " << j;
        EXPECT_EQ(oc2->GetComponent(id, 0), -cid) << i << ", " << j;
        EXPECT_EQ(oc2->GetComponent(id, 1), 0.5 * cid) << i << ", " << j;
      }
    }
  }
  std::cout << "  valid " << valid << ", interior " << interior << ", max |coords - position| "
            << maxPos << "\n";
  EXPECT_GT(interior, 500);
  EXPECT_LE(maxPos, 1e-12);
  const Check ck = CompareToReference(ref, img, r, "f_float");
  EXPECT_LE(ck.MaxErr, 1e-10) << ck.Worst;

  // AddArrayName restricts the arrays (point and cell), ClearArrayNames restores them.
  cutter->AddArrayName("coords");
  cutter->AddArrayName("cellid");
  EXPECT_EQ(cutter->GetNumberOfArrayNames(), 2);
  cutter->Update();
  pd = cutter->GetOutput()->GetPointData();
  EXPECT_EQ(pd->GetNumberOfArrays(), 3);
  EXPECT_NE(pd->GetArray("coords"), nullptr);
  EXPECT_NE(pd->GetArray("cellid"), nullptr);
  EXPECT_NE(pd->GetArray(MaskName), nullptr);
  EXPECT_EQ(pd->GetArray("f"), nullptr);
  EXPECT_EQ(pd->GetArray("cell2"), nullptr);
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  cutter->ClearArrayNames();
  cutter->Update();
  EXPECT_EQ(cutter->GetOutput()->GetPointData()->GetNumberOfArrays(), 6);

  // An unknown array name is an error naming it, with empty output.
  vtkNew<cqtest::MessageObserver> executive; // the executive's "returned failure" report
  executive->Watch(cutter->GetExecutive());
  cutter->AddArrayName("no_such_array");
  cutter->Update();
  EXPECT_GE(obs->Errors, 1);
  EXPECT_TRUE(Contains(executive->LastError, "returned failure")) << executive->LastError;
  EXPECT_TRUE(Contains(obs->LastError, "no_such_array")) << obs->LastError;
  EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 0);
}

TEST(Cutter, DefaultRectangleIsTheMidPlaneOfTheBounds)
{
  auto g = Twisted();
  double b[6];
  g->GetBounds(b);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  cutter->Update();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  vtkImageData* img = cutter->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  EXPECT_EQ(dims[0], 256);
  EXPECT_EQ(dims[1], 256);
  EXPECT_EQ(dims[2], 1);
  const double zc = 0.5 * (b[4] + b[5]);
  double p[3];
  img->TransformIndexToPhysicalPoint(0, 0, 0, p);
  EXPECT_NEAR(p[0], b[0], 1e-14);
  EXPECT_NEAR(p[1], b[2], 1e-14);
  EXPECT_NEAR(p[2], zc, 1e-14);
  img->TransformIndexToPhysicalPoint(255, 255, 0, p);
  EXPECT_NEAR(p[0], b[1], 1e-14);
  EXPECT_NEAR(p[1], b[3], 1e-14);
  EXPECT_NEAR(p[2], zc, 1e-14);
  vtkCharArray* mask = MaskOf(img);
  ASSERT_NE(mask, nullptr);
  vtkIdType valid = 0;
  for (vtkIdType id = 0; id < mask->GetNumberOfTuples(); ++id)
  {
    valid += mask->GetValue(id);
  }
  // The mid plane z = 0 crosses the whole twisted column: a large part is inside.
  EXPECT_GT(valid, 256 * 256 / 3);
}

TEST(Cutter, SetPlaneCoversTheProjectionOfTheBounds)
{
  auto g = Twisted();
  double b[6];
  g->GetBounds(b);
  const Vec3 po(0.1, -0.05, 0.07);
  const Vec3 n = cq::Normalized(Vec3(0.4, -1, 2));
  vtkNew<vtkPlane> plane;
  plane->SetOrigin(po.x, po.y, po.z);
  plane->SetNormal(n.x, n.y, n.z);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  cutter->SetPlane(plane);
  cutter->SetResolution(40, 30);
  cutter->Update();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  vtkImageData* img = cutter->GetOutput();
  ASSERT_EQ(img->GetNumberOfPoints(), 1200);
  Vec3 corner[3];
  const int idx[3][2] = { { 0, 0 }, { 39, 0 }, { 0, 29 } };
  for (int k = 0; k < 3; ++k)
  {
    double p[3];
    img->TransformIndexToPhysicalPoint(idx[k][0], idx[k][1], 0, p);
    corner[k] = Vec3(p[0], p[1], p[2]);
    // In the plane.
    EXPECT_NEAR(cq::Dot(corner[k] - po, n), 0.0, 1e-14) << k;
  }
  const Vec3 U = corner[1] - corner[0], V = corner[2] - corner[0];
  const double lu = cq::Norm(U), lv = cq::Norm(V);
  EXPECT_NEAR(cq::Dot(U, V) / (lu * lv), 0.0, 1e-14);
  // Every corner of the bounds projects into the rectangle, and each side is
  // touched by some projected corner (the smallest such rectangle).
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (int c = 0; c < 8; ++c)
  {
    const Vec3 q(b[(c & 1) ? 1 : 0], b[(c & 2) ? 3 : 2], b[(c & 4) ? 5 : 4]);
    const double du = cq::Dot(q - corner[0], U) / lu, dv = cq::Dot(q - corner[0], V) / lv;
    umin = std::min(umin, du);
    umax = std::max(umax, du);
    vmin = std::min(vmin, dv);
    vmax = std::max(vmax, dv);
  }
  EXPECT_NEAR(umin, 0.0, 1e-14);
  EXPECT_NEAR(umax, lu, 1e-14);
  EXPECT_NEAR(vmin, 0.0, 1e-14);
  EXPECT_NEAR(vmax, lv, 1e-14);
  // And the plane's cut is exact like any other.
  Rect r;
  r.O = corner[0];
  r.P1 = corner[0] + U;
  r.P2 = corner[0] + V;
  r.Nx = 40;
  r.Ny = 30;
  Reference ref(g);
  ASSERT_TRUE(ref.Ok);
  const Check ck = CompareToReference(ref, img, r, "f");
  EXPECT_LE(ck.MaxErr, 1e-10) << ck.Worst;
  EXPECT_EQ(ck.Disagreements, 0) << ck.FirstDisagreement;
  EXPECT_GT(ck.Valid, 100);
  // Setting a corner replaces the plane; SetPlane(nullptr) returns to the default.
  cutter->SetPlane(nullptr);
  cutter->SetResolution(256, 256);
  cutter->Update();
  double p[3];
  cutter->GetOutput()->TransformIndexToPhysicalPoint(0, 0, 0, p);
  EXPECT_NEAR(p[2], 0.5 * (b[4] + b[5]), 1e-14);
  EXPECT_NEAR(p[0], b[0], 1e-14);
}

// The pipeline's side of the plane and of the rectangle: the filter follows
// later edits of the vtkPlane it was given (GetMTime), and the geometry it
// publishes in RequestInformation is never a guess from an input that has not
// executed yet (behind a source, the input is empty on the first update: the
// old code published the default box [0, 1]^3's rectangle there).
TEST(Cutter, FollowsItsPlaneAndPublishesOnlyKnownGeometry)
{
  vtkNew<Source> source;
  source->SetScene(Source::TWISTED_CUBES);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputConnection(source->GetOutputPort());
  cutter->SetResolution(24, 20);
  cutter->Update();
  ASSERT_EQ(obs->Errors, 0) << obs->LastError;
  vtkInformation* info = cutter->GetOutputInformation(0);
  double origin[3];
  cutter->GetOutput()->GetOrigin(origin);
  double b[6];
  source->GetOutput()->GetBounds(b);
  EXPECT_EQ(origin[0], b[0]); // the default rectangle: mid-z across the x-y bounds
  EXPECT_EQ(origin[1], b[2]);
  EXPECT_EQ(origin[2], 0.5 * (b[4] + b[5]));
  if (info->Has(vtkDataObject::ORIGIN()))
  {
    const double* published = info->Get(vtkDataObject::ORIGIN());
    for (int k = 0; k < 3; ++k)
    {
      EXPECT_EQ(published[k], origin[k]) << "published origin, component " << k;
    }
  }
  // An explicit rectangle is known before any data: published, and equal.
  cutter->SetOrigin(-0.4, -0.3, 0.1);
  cutter->SetPoint1(0.4, -0.3, 0.1);
  cutter->SetPoint2(-0.4, 0.3, 0.1);
  cutter->UpdateInformation();
  ASSERT_TRUE(info->Has(vtkDataObject::ORIGIN()));
  EXPECT_EQ(info->Get(vtkDataObject::ORIGIN())[1], -0.3);
  EXPECT_NEAR(info->Get(vtkDataObject::SPACING())[0], 0.8 / 23, 1e-15);

  // A plane edited after SetPlane: the next update cuts the new plane.
  vtkNew<vtkPlane> plane;
  plane->SetOrigin(0, 0, 0.1);
  plane->SetNormal(0, 0, 1);
  cutter->SetPlane(plane);
  EXPECT_EQ(cutter->GetPlane(), plane.Get());
  cutter->Update();
  double p[3];
  cutter->GetOutput()->TransformIndexToPhysicalPoint(0, 0, 0, p);
  EXPECT_NEAR(p[2], 0.1, 1e-15);
  plane->SetOrigin(0, 0, -0.2);
  cutter->Update();
  cutter->GetOutput()->TransformIndexToPhysicalPoint(5, 7, 0, p);
  EXPECT_NEAR(p[2], -0.2, 1e-15) << "the cutter did not follow the plane";
  plane->SetNormal(1, 0, 0);
  cutter->Update();
  cutter->GetOutput()->TransformIndexToPhysicalPoint(5, 7, 0, p);
  EXPECT_NEAR(p[0], 0.0, 1e-15) << "the cutter did not follow the plane's normal";
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  // A corner replaces the plane: its edits no longer matter.
  cutter->SetOrigin(-0.4, -0.3, 0.1);
  EXPECT_EQ(cutter->GetPlane(), nullptr);
  cutter->Update();
  const vtkMTimeType t = cutter->GetMTime();
  plane->SetOrigin(0, 0, 0.3);
  EXPECT_EQ(cutter->GetMTime(), t);
}

// The default rectangle covers the points the tetrahedra use: an unused point
// far away changes nothing.
TEST(Cutter, DefaultRectangleIgnoresUnusedPoints)
{
  auto g = Twisted();
  vtkNew<vtkUnstructuredGrid> extra;
  extra->DeepCopy(g);
  extra->GetPoints()->InsertNextPoint(50, -20, 7);
  extra->GetPointData()->GetArray("f")->InsertNextTuple1(0.0);
  double o[2][3];
  vtkImageData* img[2];
  vtkNew<Cutter> a, b;
  a->SetInputData(g);
  b->SetInputData(extra);
  a->SetResolution(16, 16);
  b->SetResolution(16, 16);
  a->Update();
  b->Update();
  img[0] = a->GetOutput();
  img[1] = b->GetOutput();
  for (int k = 0; k < 2; ++k)
  {
    img[k]->GetOrigin(o[k]);
  }
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_EQ(o[0][c], o[1][c]) << c;
    EXPECT_EQ(img[0]->GetSpacing()[c], img[1]->GetSpacing()[c]) << c;
  }
}

namespace
{
/// Requests an abort at the first progress event.
class AbortAtOnce : public vtkCommand
{
public:
  static AbortAtOnce* New() { return new AbortAtOnce; }
  void Execute(vtkObject* caller, unsigned long, void*) override
  {
    static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1);
  }
};
} // namespace

// An abort leaves the rows not cut at zero, marked outside: never memory that
// was not written.
TEST(Cutter, AbortLeavesZerosNotGarbage)
{
  vtkNew<Cutter> cutter;
  cutter->SetInputData(Twisted());
  cutter->SetResolution(8, 8);
  cutter->Update(); // the mesh and BVH, so the abort lands in the row loop
  cutter->SetResolution(300, 300);
  vtkNew<AbortAtOnce> abort;
  cutter->AddObserver(vtkCommand::ProgressEvent, abort);
  cutter->Update();
  vtkImageData* img = cutter->GetOutput();
  ASSERT_EQ(img->GetNumberOfPoints(), 300 * 300);
  vtkCharArray* mask = MaskOf(img);
  ASSERT_NE(mask, nullptr);
  vtkDataArray* f = img->GetPointData()->GetArray("f");
  ASSERT_NE(f, nullptr);
  vtkIdType inside = 0, nonzero = 0;
  for (vtkIdType i = 0; i < mask->GetNumberOfTuples(); ++i)
  {
    inside += mask->GetValue(i) != 0;
    nonzero += mask->GetValue(i) == 0 && f->GetComponent(i, 0) != 0;
  }
  std::printf("[ abort ] %lld of %d samples cut before the abort\n", static_cast<long long>(inside),
    300 * 300);
  EXPECT_LT(inside, 300 * 300 / 2) << "the abort was not honoured";
  EXPECT_EQ(nonzero, 0);
}

//==============================================================================
// 4. A real file: ball.2.vtu (CalculiX), U, S and ERROR.
//==============================================================================
TEST(Cutter, RealFileBallThroughTheSphereCentre)
{
  const std::string path = cqtest::DataDir() + "/ball.2.vtu";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  ASSERT_NE(g, nullptr);
  ASSERT_EQ(g->GetNumberOfCells(), 2259);
  // Bounds first: a plate [-1/8, 1/8]^2 x [0, 0.015] and the ball of radius
  // 0.05 about (0, 0, 0.5) reaching z = 0.55.
  double b[6];
  g->GetBounds(b);
  std::cout << "  ball.2.vtu bounds: " << b[0] << " " << b[1] << " " << b[2] << " " << b[3] << " "
            << b[4] << " " << b[5] << "\n";
  EXPECT_NEAR(b[5], 0.55, 1e-9);
  Reference ref(g);
  ASSERT_TRUE(ref.Ok) << ref.Error;
  {
    Vec3 uvw;
    EXPECT_GE(ref.Loc.Locate(Vec3(0, 0, 0.5) - ref.Mesh().Origin, uvw), 0)
      << "the sphere's centre must be inside the mesh";
  }
  const Rect r = AxisRect(2, 0.5, -0.06, 0.06, 73, 73);
  const CutResult res = Cut(g, r);
  ExpectCleanCut(res, r);
  vtkPointData* pd = res.Image->GetPointData();
  struct Expect
  {
    const char* Name;
    int Components;
  };
  for (const Expect& e : { Expect{ "U", 3 }, Expect{ "S", 10 }, Expect{ "ERROR", 1 } })
  {
    vtkDataArray* a = pd->GetArray(e.Name);
    ASSERT_NE(a, nullptr) << e.Name;
    EXPECT_EQ(a->GetNumberOfComponents(), e.Components) << e.Name;
    EXPECT_EQ(a->GetNumberOfTuples(), 73 * 73) << e.Name;
    // Float32 in the file, Float32 out (vtkProbeFilter's convention): the
    // comparison discounts the half ulp of float rounding and asserts the rest.
    const Check ck = CompareToReference(ref, res.Image, r, e.Name);
    ck.Print(std::string("ball ") + e.Name);
    EXPECT_LE(ck.MaxErr, 1e-10) << e.Name << ": " << ck.Worst;
    EXPECT_EQ(ck.Disagreements, 0) << ck.FirstDisagreement;
    EXPECT_EQ(ck.BadMaskOrZero, 0) << e.Name;
    EXPECT_GT(ck.Valid, 73 * 73 / 2) << e.Name;
    // vtkProbeFilter within its own accuracy (see CompareToProbe).
    const ProbeCheck pc = CompareToProbe(ref, g, res.Image, r, e.Name);
    PrintProbe(pc, std::string("ball ") + e.Name);
    EXPECT_GT(pc.BothValid, 73 * 73 / 2) << e.Name;
    EXPECT_EQ(pc.Outside, 0) << e.Name << ": " << pc.FirstOutside;
  }
}

//==============================================================================
// 5. Bad settings and a bad mesh.
//==============================================================================
TEST(Cutter, BadSettingsAreClearErrorsThenRecover)
{
  auto g = Twisted();
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  vtkNew<cqtest::MessageObserver> executive; // the executive's "returned failure" report
  executive->Watch(cutter->GetExecutive());
  const Rect good = AxisRect(2, 0.1, -0.6, 0.6, 20, 16);
  struct Bad
  {
    const char* What;
    Vec3 O, P1, P2;
    int Nx, Ny;
    vtkIdType Max;
    std::vector<std::string> Words; // the message must name the problem
  };
  const std::vector<Bad> bad = {
    { "Point1 equal to the origin", good.O, good.O, good.P2, 20, 16, 0, { "Point1", "origin" } },
    { "Point2 equal to the origin", good.O, good.P1, good.O, 20, 16, 0, { "Point2", "origin" } },
    { "collinear points", good.O, good.P1, good.O + 2.0 * good.U(), 20, 16, 0, { "collinear" } },
    { "non-orthogonal axes", good.O, good.P1, good.P2 + 0.1 * good.U(), 20, 16, 0,
      { "orthogonal" } },
    { "resolution below 2 (x)", good.O, good.P1, good.P2, 1, 16, 0, { "below 2" } },
    { "resolution below 2 (y)", good.O, good.P1, good.P2, 20, 1, 0, { "below 2" } },
    { "resolution 0", good.O, good.P1, good.P2, 0, 0, 0, { "below 2" } },
    { "above MaximumNumberOfSamples", good.O, good.P1, good.P2, 40, 30, 1000,
      { "MaximumNumberOfSamples" } },
  };
  for (const Bad& t : bad)
  {
    obs->Clear();
    executive->Clear();
    cutter->SetOrigin(t.O.x, t.O.y, t.O.z);
    cutter->SetPoint1(t.P1.x, t.P1.y, t.P1.z);
    cutter->SetPoint2(t.P2.x, t.P2.y, t.P2.z);
    cutter->SetResolution(t.Nx, t.Ny);
    cutter->SetMaximumNumberOfSamples(t.Max > 0 ? t.Max : vtkIdType(1) << 26);
    cutter->Update();
    EXPECT_GE(obs->Errors, 1) << t.What;
    EXPECT_TRUE(Contains(executive->LastError, "returned failure")) << t.What;
    for (const std::string& w : t.Words)
    {
      EXPECT_TRUE(Contains(obs->LastError, w)) << t.What << ": " << obs->LastError;
    }
    EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 0) << t.What;

    // The same filter with good settings works again.
    obs->Clear();
    SetRect(cutter, good);
    cutter->SetMaximumNumberOfSamples(vtkIdType(1) << 26);
    cutter->Update();
    EXPECT_EQ(obs->Errors, 0) << t.What << ": " << obs->LastError;
    EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 20 * 16) << t.What;
    ASSERT_NE(MaskOf(cutter->GetOutput()), nullptr) << t.What;
  }
  // Exactly at the cap is allowed.
  obs->Clear();
  SetRect(cutter, good);
  cutter->SetMaximumNumberOfSamples(20 * 16);
  cutter->Update();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 20 * 16);
}

TEST(Cutter, UnsupportedCellIsAnErrorUnlessSkipped)
{
  auto base = Twisted();
  vtkNew<vtkUnstructuredGrid> mixed;
  mixed->DeepCopy(base);
  const vtkIdType hex[8] = { 0, 1, 2, 3, 4, 5, 6, 7 };
  mixed->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
  const Rect r = AxisRect(2, 0.1, -0.7, 0.7, 33, 33);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  vtkNew<cqtest::MessageObserver> executive; // the executive's "returned failure" report
  executive->Watch(cutter->GetExecutive());
  cutter->SetInputData(mixed);
  SetRect(cutter, r);
  cutter->Update();
  EXPECT_GE(obs->Errors, 1);
  EXPECT_TRUE(Contains(executive->LastError, "returned failure")) << executive->LastError;
  EXPECT_TRUE(Contains(obs->LastError, "VTK_HEXAHEDRON")) << obs->LastError;
  EXPECT_TRUE(Contains(obs->LastError, "SkipUnsupportedCells")) << obs->LastError;
  EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 0);

  obs->Clear();
  cutter->SkipUnsupportedCellsOn();
  cutter->Update();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  EXPECT_GE(obs->Warnings, 1);
  EXPECT_TRUE(Contains(obs->LastWarning, "VTK_HEXAHEDRON")) << obs->LastWarning;
  ASSERT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 33 * 33);
  // The 320 tetrahedra are cut exactly as without the hexahedron.
  Reference ref(base);
  ASSERT_TRUE(ref.Ok);
  const Check ck = CompareToReference(ref, cutter->GetOutput(), r, "f");
  EXPECT_LE(ck.MaxErr, 1e-10) << ck.Worst;
  EXPECT_EQ(ck.Disagreements, 0) << ck.FirstDisagreement;
  EXPECT_GT(ck.Valid, 100);
}

//==============================================================================
// 6. Caching and work avoidance.
//==============================================================================
TEST(Cutter, ChangingThePlaneDoesNotRebuildTheMesh)
{
  auto base = Twisted();
  vtkNew<vtkUnstructuredGrid> g;
  g->DeepCopy(base);
  Reference ref(base);
  ASSERT_TRUE(ref.Ok);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  const Rect a = AxisRect(2, 0.1, -0.7, 0.7, 30, 30);
  const Rect b = InPlane(Vec3(1, 1, 2), Vec3(0, 0, 0.05), 0.9, 35, 25);
  SetRect(cutter, a);
  cutter->Update();
  EXPECT_EQ(cutter->GetNumberOfMeshBuilds(), 1);
  SetRect(cutter, b);
  cutter->Update();
  EXPECT_EQ(cutter->GetNumberOfMeshBuilds(), 1);
  // It did re-execute, and the new plane is right.
  ASSERT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 35 * 25);
  Check ck = CompareToReference(ref, cutter->GetOutput(), b, "f");
  EXPECT_LE(ck.MaxErr, 1e-10) << ck.Worst;
  EXPECT_GT(ck.Valid, 100);
  // Method and resolution changes do not rebuild either.
  cutter->SetResolution(20, 21);
  cutter->SetMethod(Cutter::PAPER);
  cutter->Update();
  cutter->SetMethod(Cutter::EXACT);
  cutter->Update();
  EXPECT_EQ(cutter->GetNumberOfMeshBuilds(), 1);
  EXPECT_EQ(cutter->GetOutput()->GetNumberOfPoints(), 20 * 21);
  // A field change re-executes without a rebuild and shows in the output.
  SetRect(cutter, b);
  cutter->Update();
  vtkDataArray* f = g->GetPointData()->GetArray("f");
  const double before = cutter->GetOutput()->GetPointData()->GetArray("f")->GetRange()[1];
  for (vtkIdType i = 0; i < f->GetNumberOfTuples(); ++i)
  {
    f->SetComponent(i, 0, 2.0 * f->GetComponent(i, 0));
  }
  f->Modified();
  cutter->Update();
  EXPECT_EQ(cutter->GetNumberOfMeshBuilds(), 1);
  const double after = cutter->GetOutput()->GetPointData()->GetArray("f")->GetRange()[1];
  EXPECT_NEAR(after, 2.0 * before, 1e-12);
  // Moving a point does rebuild.
  double p[3];
  g->GetPoints()->GetPoint(0, p);
  g->GetPoints()->SetPoint(0, p[0] + 1e-4, p[1], p[2]);
  g->GetPoints()->Modified();
  cutter->Update();
  EXPECT_EQ(cutter->GetNumberOfMeshBuilds(), 2);
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
}

TEST(Cutter, OnlyElementsMeetingThePlaneAreTouched)
{
  auto g = Twisted(8);
  Reference ref(g);
  ASSERT_TRUE(ref.Ok);
  const int64_t ne = ref.Mesh().NumElements();
  ASSERT_EQ(ne, 2560);
  // z = 0.45 lies in the top layer of cubes (z in [0.375, 0.5]): only the
  // elements whose z range contains it can hold samples.
  const double z = 0.45;
  int64_t meeting = 0;
  for (int64_t e = 0; e < ne; ++e)
  {
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k < 10; ++k)
    {
      const double zk = ref.Mesh().Control[10 * e + k].z + ref.Mesh().Origin.z;
      lo = std::min(lo, zk);
      hi = std::max(hi, zk);
    }
    meeting += lo <= z && z <= hi;
  }
  const Rect r = AxisRect(2, z, -0.75, 0.75, 128, 128);
  vtkNew<Cutter> cutter;
  cutter->SetInputData(g);
  SetRect(cutter, r);
  cutter->Update();
  const vtkIdType touched = cutter->GetLastNumberOfElementsTouched();
  std::cout << "  Resolution 8: " << ne << " elements, " << meeting
            << " whose bounds meet z = 0.45, " << touched << " touched\n";
  EXPECT_LE(meeting, 320);
  EXPECT_GT(touched, 0);
  EXPECT_LE(touched, meeting);
  EXPECT_LT(touched * 5, ne);
}

//==============================================================================
// 7. Precision far from the origin and at small scale.
//==============================================================================
TEST(Cutter, PrecisionOffsetBy1e6AndScaledBy1e6)
{
  auto g = Twisted();
  Reference plainRef(g);
  ASSERT_TRUE(plainRef.Ok);
  // A plane with dyadic corners and axes (U . V = 0 exactly), so that the
  // shifted and scaled rectangles are represented exactly too.
  Rect r;
  r.O = Vec3(-0.75, -0.25, -0.625);
  r.P1 = r.O + Vec3(1.25, 0.75, 0.5);  // U
  r.P2 = r.O + Vec3(-0.375, 0.625, 0); // V, U.V = -0.46875 + 0.46875 = 0
  r.Nx = 71;
  r.Ny = 67;
  const CutResult plain = Cut(g, r);
  ExpectCleanCut(plain, r);
  vtkDataArray* fp = plain.Image->GetPointData()->GetArray("f");
  vtkCharArray* mp = MaskOf(plain.Image);
  const double range = RangeOf(g->GetPointData()->GetArray("f"), 0);

  // Lebesgue constant of the quadratic Lagrange basis on the tetrahedron:
  // max over the element of sum |N_i|, measured on a fine lattice.
  double lebesgue = 0;
  const int L = 60;
  for (int a = 0; a <= L; ++a)
  {
    for (int b = 0; a + b <= L; ++b)
    {
      for (int c = 0; a + b + c <= L; ++c)
      {
        double N[10];
        cq::LagrangeShapeFunctions(Vec3(double(a) / L, double(b) / L, double(c) / L), N);
        double s = 0;
        for (double n : N)
        {
          s += std::abs(n);
        }
        lebesgue = std::max(lebesgue, s);
      }
    }
  }

  const Vec3 shift(1e6, -1e6, 1e6);
  struct Case
  {
    const char* What;
    double Scale;
    Vec3 Shift;
  };
  for (const Case& cs :
    { Case{ "offset by (1e6, -1e6, 1e6)", 1.0, shift }, Case{ "scaled by 1e-6", 1e-6, Vec3() } })
  {
    auto h = Transformed(g, cs.Scale, cs.Shift);
    Rect rh;
    rh.O = cs.Scale * r.O + cs.Shift;
    rh.P1 = cs.Scale * r.P1 + cs.Shift;
    rh.P2 = cs.Scale * r.P2 + cs.Shift;
    rh.Nx = r.Nx;
    rh.Ny = r.Ny;
    // The corners are exact: the transformed rectangle is the same plane.
    EXPECT_EQ((rh.O - cs.Shift).x, cs.Scale * r.O.x);
    const CutResult res = Cut(h, rh);
    ExpectCleanCut(res, rh);
    // (a) The cutter's own precision on the transformed mesh: against the
    // reference built from the same (rounded) input, 1e-10 of the range.
    Reference ref(h);
    ASSERT_TRUE(ref.Ok) << ref.Error;
    const Check ck = CompareToReference(ref, res.Image, rh, "f");
    ck.Print(cs.What);
    EXPECT_LE(ck.MaxErr, 1e-10) << cs.What << ": " << ck.Worst;
    EXPECT_EQ(ck.Disagreements, 0) << cs.What << ": " << ck.FirstDisagreement;

    // (b) Against the untransformed cut. The input itself is rounded when
    // transformed: a node moves by delta_i = fl(s p + t) - (s p + t), which is
    // up to half an ulp of 1e6 (2^-34 ~ 5.8e-11) per coordinate for the offset
    // and ~1e-16 relative for the scale. The field values are unchanged, so at
    // a fixed sample the interpolated value moves by grad f . sum_i N_i delta_i
    // (first order, any isoparametric map), bounded by
    //   |grad f| * Lebesgue * max |delta_i|.
    // With |grad f| <= 1.3, Lebesgue = 2 and |delta| <= sqrt(3) * 5.8e-11 this
    // is ~2.6e-10 absolute, ~4.6e-10 of the range: 1e-10 of the range cannot
    // be promised for the offset mesh (the input itself differs by that much),
    // so the per-sample bound (plus 1e-12 of the range for round-off in both
    // cuts) and 1e-9 of the range are asserted. (Measured: ~9e-11 of the range,
    // about a quarter of the bound.)
    double maxDelta = 0;
    for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
    {
      double p[3], q[3];
      g->GetPoint(i, p);
      h->GetPoint(i, q);
      for (int k = 0; k < 3; ++k)
      {
        // Back in the untransformed units: (q - t) / s exactly represents the
        // rounded node for the offset (Sterbenz), and to 1 ulp for the scale.
        maxDelta = std::max(maxDelta, std::abs((q[k] - cs.Shift[k]) / cs.Scale - p[k]));
      }
    }
    vtkDataArray* fh = res.Image->GetPointData()->GetArray("f");
    vtkCharArray* mh = MaskOf(res.Image);
    std::vector<double> coeffs = plainRef.Field(g->GetPointData()->GetArray("f"), 0);
    double maxDiff = 0, maxRatio = 0;
    vtkIdType both = 0, maskDiff = 0, maskDiffFar = 0;
    for (int j = 0; j < r.Ny; ++j)
    {
      for (int i = 0; i < r.Nx; ++i)
      {
        const vtkIdType id = static_cast<vtkIdType>(j) * r.Nx + i;
        const bool a = mp->GetValue(id) == 1, b = mh->GetValue(id) == 1;
        if (a != b)
        {
          ++maskDiff;
          // A flip is allowed only within the node displacement of the boundary.
          const double w = plainRef.DepthWeight(plainRef.Local(r, i, j));
          maskDiffFar += std::abs(w) > 1e-8;
          continue;
        }
        if (!a)
        {
          continue;
        }
        ++both;
        Vec3 uvw;
        const int32_t e = plainRef.Loc.Locate(plainRef.Local(r, i, j), uvw);
        ASSERT_GE(e, 0);
        const Vec3 grad = cq::EvalScalarGradient(
          plainRef.Mesh().Element(e), coeffs.data() + 10 * static_cast<int64_t>(e), uvw);
        const double bound = cq::Norm(grad) * lebesgue * std::sqrt(3.0) * maxDelta + 1e-12 * range;
        const double diff = std::abs(fh->GetComponent(id, 0) - fp->GetComponent(id, 0));
        maxDiff = std::max(maxDiff, diff / range);
        maxRatio = std::max(maxRatio, diff / bound);
      }
    }
    std::cout << "  [" << cs.What << "] node rounding max " << maxDelta << ", Lebesgue " << lebesgue
              << ", both valid " << both << ", max |difference| " << maxDiff << " of the range ("
              << maxRatio << " of the per-sample bound), mask flips " << maskDiff << "\n";
    EXPECT_GT(both, 1000) << cs.What;
    EXPECT_LE(maxRatio, 1.0) << cs.What;
    EXPECT_EQ(maskDiffFar, 0) << cs.What;
    if (cs.Scale != 1.0)
    {
      // Scaling rounds relatively (1e-16): the full 1e-10 holds.
      EXPECT_LE(maxDiff, 1e-10) << cs.What;
    }
    else
    {
      EXPECT_LE(maxDiff, 1e-9) << cs.What;
    }
  }
}

//==============================================================================
// 8. The paper's method, for comparison.
//==============================================================================
TEST(Cutter, PaperMethodErrorIsReportedAndExactIsFarBetter)
{
  auto g = Figure7();
  Reference ref(g);
  ASSERT_TRUE(ref.Ok);
  const double s3 = std::sqrt(3.0);
  const Vec3 centroid(0.5, s3 / 6, std::sqrt(2.0 / 3.0) / 4);
  const Rect r = InPlane(Vec3(0.3, -0.5, 1.0), centroid, 0.75, 121, 117);
  vtkNew<Cutter> cutter;
  vtkNew<cqtest::MessageObserver> obs;
  obs->Watch(cutter);
  cutter->SetInputData(g);
  SetRect(cutter, r);
  cutter->SetMethod(Cutter::PAPER);
  cutter->SetTessellationLevel(20);
  cutter->Update();
  EXPECT_EQ(obs->Errors, 0) << obs->LastError;
  const Check paper = CompareToReference(ref, cutter->GetOutput(), r, "density");
  paper.Print("PAPER, TessellationLevel 20");
  cutter->SetMethod(Cutter::EXACT);
  cutter->Update();
  const Check exact = CompareToReference(ref, cutter->GetOutput(), r, "density");
  exact.Print("EXACT");
  std::cout << "  Figure 7 cut: PAPER max error " << paper.MaxErr << ", EXACT max error "
            << exact.MaxErr << " (of the range); PAPER mask differs on "
            << paper.BoundaryTies + paper.Disagreements << " samples\n";
  // The nodal range of "density" is [0, 1/2], but the field 1 - sum l_i^2
  // (Bezier coefficients 0 at corners, 1 on edges) reaches 3/4 at the
  // centroid: the paper's error is bounded against the field's true range.
  const double nodalRange = RangeOf(g->GetPointData()->GetArray("density"), 0);
  const double fieldRange = 0.75;
  const double paperOfField = paper.MaxErr * nodalRange / fieldRange;
  std::cout << "  PAPER max error " << paperOfField << " of the field's range [0, 3/4]\n";
  EXPECT_TRUE(std::isfinite(paper.MaxErr));
  EXPECT_LT(paperOfField, 0.05);
  EXPECT_GT(paper.Valid, 1000);
  EXPECT_LE(exact.MaxErr, 1e-10);
  EXPECT_LT(exact.MaxErr, 1e-3 * paper.MaxErr);
}

TEST(Cutter, SameBitsWithOneAndTwoThreads)
{
  if (std::string(vtkSMPTools::GetBackend()) == "Sequential")
  {
    GTEST_SKIP() << "vtkSMPTools' Sequential backend runs one thread: nothing to compare";
  }
  // Rows run in parallel; each sample is computed by one thread from the same
  // inputs, so every array (values and mask) must be bit-identical. Both methods,
  // an oblique plane so rows cross many elements.
  auto g = Twisted();
  for (int method : { vtkCurvedQuadraticCutter::EXACT, vtkCurvedQuadraticCutter::PAPER })
  {
    std::vector<std::vector<char>> bits[2];
    int threads[2] = { 0, 0 };
    for (int t = 0; t < 2; ++t)
    {
      vtkNew<vtkCurvedQuadraticCutter> c;
      c->SetInputData(g);
      c->SetMethod(method);
      c->SetOrigin(-0.6, -0.6, -0.3);
      c->SetPoint1(0.6, -0.6, 0.1);
      // Point2 - Origin must be orthogonal to Point1 - Origin = (1.2, 0, 0.4).
      c->SetPoint2(-0.6 - 0.4 * 0.3, 0.6, -0.3 + 1.2 * 0.3);
      c->SetResolution(97, 83);
      vtkSMPTools::LocalScope(vtkSMPTools::Config{ t + 1 },
        [&]()
        {
          threads[t] = vtkSMPTools::GetEstimatedNumberOfThreads();
          c->Update();
        });
      vtkPointData* pd = c->GetOutput()->GetPointData();
      ASSERT_GE(pd->GetNumberOfArrays(), 2);
      vtkDataArray* mask = pd->GetArray("vtkValidPointMask");
      ASSERT_NE(mask, nullptr);
      EXPECT_GT(mask->GetRange()[1], 0) << "the plane misses the mesh";
      for (int a = 0; a < pd->GetNumberOfArrays(); ++a)
      {
        vtkDataArray* arr = pd->GetArray(a);
        const char* p = static_cast<const char*>(arr->GetVoidPointer(0));
        bits[t].emplace_back(p, p + arr->GetDataSize() * arr->GetDataTypeSize());
      }
    }
    ASSERT_EQ(bits[0].size(), bits[1].size());
    for (size_t a = 0; a < bits[0].size(); ++a)
    {
      EXPECT_TRUE(bits[0][a] == bits[1][a])
        << "method " << method << ", array " << a << ": 1 and 2 threads differ";
    }
    EXPECT_EQ(threads[0], 1);
    EXPECT_EQ(threads[1], 2);
    std::printf("[ threads, cutter method %d ] backend %s: %zu arrays %s\n", method,
      vtkSMPTools::GetBackend(), bits[0].size(), bits[0] == bits[1] ? "identical" : "DIFFER");
  }
}
