// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticCutter.h"

#include "vtkCurvedQuadraticDistributed.h"
#include "vtkCurvedQuadraticSceneCache.h"

#include "cqCut.h"
#include "cqTraceOptions.h"

#include "vtkCellData.h"
#include "vtkCharArray.h"
#include "vtkCompositeDataSet.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkMultiProcessController.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnstructuredGrid.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkCurvedQuadraticCutter);

struct vtkCurvedQuadraticCutter::vtkInternals
{
  vtkCurvedQuadraticSceneCache Cache;
  vtkIdType ElementsTouched = 0;
  // AbortExecute: set from any thread while RequestData polls it.
  std::atomic<bool> Abort{ false };
  // Distributed runs: the frame every piece shares (the whole mesh's bounds' centre).
  bool HaveFrameOrigin = false;
  double FrameOrigin[3] = { 0, 0, 0 };
};

// An input array to resample, copied to doubles once, and its output.
struct vtkCurvedQuadraticCutter::vtkSource
{
  vtkDataArray* Array;
  bool Cell;
  std::vector<double> Values;
  vtkSmartPointer<vtkDataArray> Out;
  // The output type's finite range: an interpolant overshoots its nodes (by
  // up to 1/8 of their spread), and a value past the type is clamped, never
  // converted out of range.
  double Lowest = -std::numeric_limits<double>::max();
  double Highest = std::numeric_limits<double>::max();
};

//------------------------------------------------------------------------------
vtkCurvedQuadraticCutter::vtkCurvedQuadraticCutter()
  : TessellationLevel(cq::TraceOptions().TessellationLevel)
  , Internals(new vtkInternals)
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(1);
  this->SetController(vtkMultiProcessController::GetGlobalController());
}

vtkCurvedQuadraticCutter::~vtkCurvedQuadraticCutter()
{
  this->SetController(nullptr);
}

vtkCxxSetObjectMacro(vtkCurvedQuadraticCutter, Controller, vtkMultiProcessController);

//------------------------------------------------------------------------------
void vtkCurvedQuadraticCutter::SetOrigin(double x, double y, double z)
{
  if (this->RectangleMode != EXPLICIT_RECTANGLE || this->Origin[0] != x || this->Origin[1] != y ||
    this->Origin[2] != z)
  {
    if (this->RectangleMode != EXPLICIT_RECTANGLE)
    {
      // The first explicit corner starts from the documented defaults of the others.
      this->RectangleMode = EXPLICIT_RECTANGLE;
    }
    this->Origin[0] = x;
    this->Origin[1] = y;
    this->Origin[2] = z;
    this->Modified();
  }
}

void vtkCurvedQuadraticCutter::SetPoint1(double x, double y, double z)
{
  if (this->RectangleMode != EXPLICIT_RECTANGLE || this->Point1[0] != x || this->Point1[1] != y ||
    this->Point1[2] != z)
  {
    this->RectangleMode = EXPLICIT_RECTANGLE;
    this->Point1[0] = x;
    this->Point1[1] = y;
    this->Point1[2] = z;
    this->Modified();
  }
}

void vtkCurvedQuadraticCutter::SetPoint2(double x, double y, double z)
{
  if (this->RectangleMode != EXPLICIT_RECTANGLE || this->Point2[0] != x || this->Point2[1] != y ||
    this->Point2[2] != z)
  {
    this->RectangleMode = EXPLICIT_RECTANGLE;
    this->Point2[0] = x;
    this->Point2[1] = y;
    this->Point2[2] = z;
    this->Modified();
  }
}

void vtkCurvedQuadraticCutter::SetPlane(vtkPlane* plane)
{
  this->Plane = plane;
  this->RectangleMode = plane ? PLANE_RECTANGLE : DEFAULT_RECTANGLE;
  this->Modified();
}

vtkPlane* vtkCurvedQuadraticCutter::GetPlane() const
{
  return this->RectangleMode == PLANE_RECTANGLE ? this->Plane.Get() : nullptr;
}

vtkMTimeType vtkCurvedQuadraticCutter::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  if (this->RectangleMode == PLANE_RECTANGLE && this->Plane)
  {
    t = std::max(t, this->Plane->GetMTime());
  }
  return t;
}

void vtkCurvedQuadraticCutter::SetAbortExecute(vtkTypeBool abort)
{
  // A flag only (it guards no data): relaxed. Modified() as vtkSetMacro does.
  if (this->Internals->Abort.exchange(abort != 0, std::memory_order_relaxed) != (abort != 0))
  {
    this->Modified();
  }
}

vtkTypeBool vtkCurvedQuadraticCutter::GetAbortExecute()
{
  return this->Internals->Abort.load(std::memory_order_relaxed) ? 1 : 0;
}

void vtkCurvedQuadraticCutter::AddArrayName(const char* name)
{
  if (name)
  {
    this->ArrayNames.emplace_back(name);
    this->Modified();
  }
}

void vtkCurvedQuadraticCutter::ClearArrayNames()
{
  if (!this->ArrayNames.empty())
  {
    this->ArrayNames.clear();
    this->Modified();
  }
}

int vtkCurvedQuadraticCutter::GetNumberOfArrayNames() const
{
  return static_cast<int>(this->ArrayNames.size());
}

void vtkCurvedQuadraticCutter::GetMeshBounds(double bounds[6]) const
{
  this->Internals->Cache.GetBounds(bounds);
}
vtkIdType vtkCurvedQuadraticCutter::GetNumberOfMeshBuilds() const
{
  return this->Internals->Cache.GetNumberOfMeshBuilds();
}

vtkIdType vtkCurvedQuadraticCutter::GetLastNumberOfElementsTouched() const
{
  return this->Internals->ElementsTouched;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticCutter::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkUnstructuredGrid");
  // Composite inputs (the pieces of a .pvtu, a .vtm, Exodus blocks) as one mesh.
  info->Append(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkCompositeDataSet");
  return 1;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticCutter::ComputeRectangle(
  const double b[6], double o[3], double p1[3], double p2[3])
{
  if (this->RectangleMode == EXPLICIT_RECTANGLE)
  {
    std::copy(this->Origin, this->Origin + 3, o);
    std::copy(this->Point1, this->Point1 + 3, p1);
    std::copy(this->Point2, this->Point2 + 3, p2);
    return true;
  }
  if (this->RectangleMode == DEFAULT_RECTANGLE)
  {
    const double z = 0.5 * (b[4] + b[5]);
    o[0] = b[0];
    o[1] = b[2];
    o[2] = z;
    p1[0] = b[1];
    p1[1] = b[2];
    p1[2] = z;
    p2[0] = b[0];
    p2[1] = b[3];
    p2[2] = z;
    return true;
  }
  // From a plane: axes u, v orthonormal in the plane; the rectangle covers the
  // projections of the 8 corners of the bounds.
  double planeOrigin[3], planeNormal[3];
  this->Plane->GetOrigin(planeOrigin);
  this->Plane->GetNormal(planeNormal);
  cq::Vec3 n(planeNormal[0], planeNormal[1], planeNormal[2]);
  if (!(cq::Norm(n) > 0) || !std::isfinite(cq::Norm(n)))
  {
    return false;
  }
  n = cq::Normalized(n);
  int least = 0;
  for (int k = 1; k < 3; ++k)
  {
    if (std::abs(n[k]) < std::abs(n[least]))
    {
      least = k;
    }
  }
  cq::Vec3 axis;
  axis[least] = 1;
  const cq::Vec3 u = cq::Normalized(cq::Cross(axis, n));
  const cq::Vec3 v = cq::Cross(n, u);
  const cq::Vec3 po(planeOrigin[0], planeOrigin[1], planeOrigin[2]);
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (int c = 0; c < 8; ++c)
  {
    const cq::Vec3 q(b[(c & 1) ? 1 : 0], b[(c & 2) ? 3 : 2], b[(c & 4) ? 5 : 4]);
    const double du = cq::Dot(q - po, u), dv = cq::Dot(q - po, v);
    umin = std::min(umin, du);
    umax = std::max(umax, du);
    vmin = std::min(vmin, dv);
    vmax = std::max(vmax, dv);
  }
  if (!(umax > umin))
  {
    umax = umin + 1;
  }
  if (!(vmax > vmin))
  {
    vmax = vmin + 1;
  }
  const cq::Vec3 O = po + umin * u + vmin * v;
  const cq::Vec3 P1 = O + (umax - umin) * u;
  const cq::Vec3 P2 = O + (vmax - vmin) * v;
  for (int k = 0; k < 3; ++k)
  {
    o[k] = O[k];
    p1[k] = P1[k];
    p2[k] = P2[k];
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticCutter::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  const int nx = std::max(this->Resolution[0], 1);
  const int ny = std::max(this->Resolution[1], 1);
  const int extent[6] = { 0, nx - 1, 0, ny - 1, 0, 0 };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  // The geometry only where it does not depend on the input's bounds: here the
  // input has not executed yet (empty on the first update, stale after a change).
  double o[3], p1[3], p2[3];
  const double unused[6] = { 0, 1, 0, 1, 0, 1 };
  if (this->RectangleMode == EXPLICIT_RECTANGLE && this->ComputeRectangle(unused, o, p1, p2))
  {
    const double spacing[3] = { std::sqrt(vtkMath::Distance2BetweenPoints(o, p1)) /
        std::max(nx - 1, 1),
      std::sqrt(vtkMath::Distance2BetweenPoints(o, p2)) / std::max(ny - 1, 1), 1.0 };
    outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), o, 3);
    // The direction matrix too, so that downstream image filters and actors
    // (vtkImageActor's bounds, for one) see the plane where the data will be.
    const cq::Vec3 u = cq::Normalized(cq::Vec3(p1[0] - o[0], p1[1] - o[1], p1[2] - o[2]));
    const cq::Vec3 v = cq::Normalized(cq::Vec3(p2[0] - o[0], p2[1] - o[1], p2[2] - o[2]));
    const cq::Vec3 w = cq::Cross(u, v);
    if (cq::Norm(w) > 0.5)
    {
      const double direction[9] = { u.x, v.x, w.x, u.y, v.y, w.y, u.z, v.z, w.z };
      outInfo->Set(vtkDataObject::DIRECTION(), direction, 9);
    }
  }
  return 1;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticCutter::CheckSettings()
{
  const int nx = this->Resolution[0], ny = this->Resolution[1];
  if (nx < 2 || ny < 2)
  {
    vtkErrorMacro("Resolution " << nx << " x " << ny << " is below 2 samples per axis");
    return false;
  }
  if (static_cast<double>(nx) * ny > static_cast<double>(this->MaximumNumberOfSamples))
  {
    vtkErrorMacro("Resolution " << nx << " x " << ny << " exceeds MaximumNumberOfSamples ("
                                << this->MaximumNumberOfSamples << ")");
    return false;
  }
  if (this->Method == PAPER &&
    !vtkCurvedQuadraticSceneCache::CheckTessellationLevel(this, this->TessellationLevel))
  {
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticCutter::CheckRectangle(
  const double bounds[6], double o[3], cq::Vec3& O, cq::Vec3& U, cq::Vec3& V)
{
  double p1[3], p2[3];
  if (!this->ComputeRectangle(bounds, o, p1, p2))
  {
    const double* n = this->Plane->GetNormal();
    vtkErrorMacro(
      "The plane's normal (" << n[0] << ", " << n[1] << ", " << n[2] << ") is zero or not finite");
    return false;
  }
  O = cq::Vec3(o[0], o[1], o[2]);
  U = cq::Vec3(p1[0] - o[0], p1[1] - o[1], p1[2] - o[2]);
  V = cq::Vec3(p2[0] - o[0], p2[1] - o[1], p2[2] - o[2]);
  const double lu = cq::Norm(U), lv = cq::Norm(V);
  if (!(lu > 0) || !(lv > 0) || !std::isfinite(lu + lv) || !std::isfinite(O.x + O.y + O.z))
  {
    vtkErrorMacro("Degenerate rectangle: Point1 and Point2 must differ from the origin and be "
                  "finite (|Point1 - Origin| = "
      << lu << ", |Point2 - Origin| = " << lv << ")");
    return false;
  }
  const double sinAngle = cq::Norm(cq::Cross(U, V)) / (lu * lv);
  if (!(sinAngle > 1e-9))
  {
    vtkErrorMacro("Degenerate rectangle: Origin, Point1 and Point2 are collinear");
    return false;
  }
  // Orthogonal to 1e-9, or to the rounding of the input points: far from the
  // origin (1e9) U and V carry an absolute error of ~ulp(max |coordinate|)
  // per component, so |dU . V + U . dV| <= 4 eps M (lu + lv).
  double big = 0;
  for (int k = 0; k < 3; ++k)
  {
    big = std::max({ big, std::abs(o[k]), std::abs(p1[k]), std::abs(p2[k]) });
  }
  const double rounding = 4 * std::numeric_limits<double>::epsilon() * big * (lu + lv);
  if (std::abs(cq::Dot(U, V)) > 1e-9 * lu * lv + rounding)
  {
    vtkErrorMacro("The rectangle's axes are not orthogonal (cos = " << cq::Dot(U, V) /
        (lu * lv) << "): vtkImageData needs orthogonal axes");
    return false;
  }

  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticCutter::CollectArrays(
  vtkUnstructuredGrid* input, std::vector<vtkSource>& sources)
{
  sources.clear();
  auto wanted = [&](const char* name)
  {
    if (this->ArrayNames.empty())
    {
      return true;
    }
    return name &&
      std::find(this->ArrayNames.begin(), this->ArrayNames.end(), name) != this->ArrayNames.end();
  };
  const vtkIdType npts = input->GetNumberOfPoints();
  const vtkIdType ncells = input->GetNumberOfCells();
  const vtkIdType nsamples = static_cast<vtkIdType>(this->Resolution[0]) * this->Resolution[1];
  for (int pass = 0; pass < 2; ++pass)
  {
    vtkFieldData* fd = pass == 0 ? static_cast<vtkFieldData*>(input->GetPointData())
                                 : static_cast<vtkFieldData*>(input->GetCellData());
    const vtkIdType need = pass == 0 ? npts : ncells;
    for (int a = 0; a < fd->GetNumberOfArrays(); ++a)
    {
      vtkDataArray* arr = fd->GetArray(a);
      if (!arr || !wanted(arr->GetName()) ||
        (pass == 0 && arr == input->GetPointData()->GetRationalWeights()))
      {
        continue;
      }
      const char* where = pass == 0 ? "point" : "cell";
      // The output holds point arrays by name: an unnamed array, or a cell
      // array named like a point array, has no place there.
      if (!arr->GetName() || !*arr->GetName())
      {
        vtkWarningMacro("Skipping the unnamed " << where << " array " << a
                                                << ": the cut's arrays are found by name");
        continue;
      }
      if (std::any_of(sources.begin(), sources.end(),
            [&](const vtkSource& s) { return !std::strcmp(s.Array->GetName(), arr->GetName()); }))
      {
        vtkWarningMacro("Skipping " << where << " array '" << arr->GetName()
                                    << "': a point array of that name is resampled already");
        continue;
      }
      if (arr->GetNumberOfTuples() < need)
      {
        // Not resamplable; an error only when asked for by name.
        if (!this->ArrayNames.empty())
        {
          vtkErrorMacro("Requested " << where << " array '" << arr->GetName() << "' has "
                                     << arr->GetNumberOfTuples() << " tuples, the mesh has " << need
                                     << " " << where << "s");
          return false;
        }
        vtkWarningMacro("Skipping " << where << " array '" << arr->GetName()
                                    << "': " << arr->GetNumberOfTuples() << " tuples for " << need
                                    << " " << where << "s");
        continue;
      }
      vtkSource s;
      s.Array = arr;
      s.Cell = pass == 1;
      const int nc = arr->GetNumberOfComponents();
      s.Values.resize(static_cast<size_t>(need) * nc);
      for (vtkIdType t = 0; t < need; ++t)
      {
        for (int c = 0; c < nc; ++c)
        {
          const double v = arr->GetComponent(t, c);
          if (!std::isfinite(v))
          {
            // Interpolating it would spread NaN/Inf over whole elements of the cut.
            vtkErrorMacro("The " << where << " array '" << arr->GetName() << "' has a non-finite "
                                 << "value (" << v << ") at " << where << " " << t
                                 << (nc > 1 ? ", component " + std::to_string(c) : std::string())
                                 << "; leave it out with AddArrayName");
            return false;
          }
          s.Values[t * nc + c] = v;
        }
      }
      s.Out.TakeReference(arr->NewInstance());
      s.Out->SetName(arr->GetName());
      s.Out->SetNumberOfComponents(nc);
      s.Out->SetNumberOfTuples(nsamples);
      s.Out->Fill(0.0); // rows an abort leaves undone read as outside
      if (s.Out->GetDataType() == VTK_FLOAT)
      {
        s.Lowest = -std::numeric_limits<float>::max();
        s.Highest = std::numeric_limits<float>::max();
      }
      else if (s.Out->GetDataType() != VTK_DOUBLE)
      {
        // Integers: exact as doubles, but for the largest 64-bit ones, which
        // round up to 2^63 or 2^64 (out of range): the double below them.
        s.Lowest = s.Out->GetDataTypeMin();
        s.Highest = s.Out->GetDataTypeMax();
        if (s.Out->GetDataTypeSize() == 8)
        {
          s.Highest = std::nextafter(s.Highest, 0.0);
        }
      }
      sources.push_back(std::move(s));
    }
  }
  for (const std::string& name : this->ArrayNames)
  {
    if (std::none_of(sources.begin(), sources.end(),
          [&](const vtkSource& s) { return name == s.Array->GetName(); }))
    {
      vtkErrorMacro("Requested array '" << name
                                        << "' is not a numeric point or cell array of "
                                           "the input");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
vtkSmartPointer<vtkCharArray> vtkCurvedQuadraticCutter::CutRows(const cq::Vec3& O,
  const cq::Vec3& U, const cq::Vec3& V, std::vector<vtkSource>& sources, const cq::Box3* meshBox,
  bool markClosed)
{
  const cq::Mesh& mesh = this->Internals->Cache.GetMesh();
  const int nx = this->Resolution[0], ny = this->Resolution[1];
  const vtkIdType nsamples = static_cast<vtkIdType>(nx) * ny;
  const bool paper = this->Method == PAPER;
  auto mask = vtkSmartPointer<vtkCharArray>::New();
  mask->SetName("vtkValidPointMask");
  mask->SetNumberOfTuples(nsamples);
  mask->FillValue(0);

  // One in-plane ray per row, rows in parallel.
  const cq::Vec3 local0 = O - mesh.Origin;
  cq::Box3 box;
  for (const cq::Vec3& p : mesh.Control)
  {
    box.Add(p);
  }
  if (meshBox)
  {
    box = *meshBox;
  }
  vtkSMPThreadLocal<cq::TraceScratch> scratch;
  vtkSMPThreadLocal<std::vector<cq::RowSample>> rowBuf;
  vtkSMPThreadLocal<std::vector<double>> valBuf;
  // Atomic: rows on different threads may mark the same element (relaxed
  // stores of the same value, read after the loop has joined).
  std::vector<std::atomic<unsigned char>> touched(static_cast<size_t>(mesh.NumElements()));
  char* maskPtr = mask->GetPointer(0);
  auto cutRows = [&](vtkIdType j0, vtkIdType j1)
  {
    cq::TraceScratch& s = scratch.Local();
    std::vector<cq::RowSample>& row = rowBuf.Local();
    std::vector<double>& val = valBuf.Local();
    row.resize(static_cast<size_t>(nx));
    for (vtkIdType j = j0; j < j1; ++j)
    {
      const cq::Vec3 start = local0 + (static_cast<double>(j) / (ny - 1)) * V;
      cq::SampleRow(this->Internals->Cache.GetScene(), start, U, nx, paper, box, s, row.data());
      for (int i = 0; i < nx; ++i)
      {
        const vtkIdType id = j * nx + i;
        const cq::RowSample& rs = row[i];
        maskPtr[id] = rs.Element < 0 ? 0 : (markClosed && rs.Closed ? 2 : 1);
        if (rs.Element >= 0)
        {
          touched[rs.Element].store(1, std::memory_order_relaxed);
        }
        for (vtkSource& src : sources)
        {
          const int nc = src.Out->GetNumberOfComponents();
          val.resize(static_cast<size_t>(nc));
          if (rs.Element < 0)
          {
            std::fill(val.begin(), val.end(), 0.0);
          }
          else if (src.Cell)
          {
            const double* v = src.Values.data() + mesh.CellIds[rs.Element] * nc;
            std::copy(v, v + nc, val.begin());
          }
          else
          {
            cq::InterpolatePointArray(mesh, rs.Element, rs.Uvw, src.Values.data(), nc, val.data());
          }
          for (int c = 0; c < nc; ++c)
          {
            src.Out->SetComponent(id, c, std::min(src.Highest, std::max(src.Lowest, val[c])));
          }
        }
      }
    }
  };
  // Rows in chunks so progress is reported and an abort is honoured quickly;
  // inside a chunk the rows run in parallel.
  const vtkIdType chunk = std::max<vtkIdType>(1, (vtkIdType(1) << 16) / nx);
  this->UpdateProgress(this->Internals->Cache.GetProgressAfterBuild());
  for (vtkIdType j = 0; j < ny && !this->GetAbortExecute(); j += chunk)
  {
    vtkSMPTools::For(j, std::min<vtkIdType>(ny, j + chunk), 1, cutRows);
    this->UpdateProgress(this->Internals->Cache.GetProgressAfterBuild() +
      (1 - this->Internals->Cache.GetProgressAfterBuild()) *
        static_cast<double>(std::min<vtkIdType>(ny, j + chunk)) / ny);
  }
  this->Internals->ElementsTouched = std::count(touched.begin(), touched.end(), 1);

  return mask;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticCutter::SetOutputGeometry(vtkImageData* output, const double o[3],
  const cq::Vec3& U, const cq::Vec3& V, std::vector<vtkSource>& sources, vtkCharArray* mask)
{
  // Geometry of the output: origin, spacing and direction matrix.
  const int nx = this->Resolution[0], ny = this->Resolution[1];
  const double lu = cq::Norm(U), lv = cq::Norm(V);
  output->SetExtent(0, nx - 1, 0, ny - 1, 0, 0);
  output->SetOrigin(o);
  output->SetSpacing(lu / (nx - 1), lv / (ny - 1), 1.0);
  const cq::Vec3 eu = (1.0 / lu) * U, ev = (1.0 / lv) * V, ew = cq::Cross(eu, ev);
  vtkNew<vtkMatrix3x3> dir;
  for (int r = 0; r < 3; ++r)
  {
    dir->SetElement(r, 0, eu[r]);
    dir->SetElement(r, 1, ev[r]);
    dir->SetElement(r, 2, ew[r]);
  }
  output->SetDirectionMatrix(dir);
  for (vtkSource& src : sources)
  {
    output->GetPointData()->AddArray(src.Out);
  }
  output->GetPointData()->AddArray(mask);
  if (!sources.empty() && !sources.front().Cell)
  {
    output->GetPointData()->SetActiveScalars(sources.front().Out->GetName());
  }
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticCutter::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  if (!this->Superclass::RequestUpdateExtent(request, inputVector, outputVector))
  {
    return 0;
  }
  vtkCurvedQuadraticDistributed::RequestPiece(
    this->Controller, inputVector[0]->GetInformationObject(0));
  return 1;
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticCutter::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  vtkInternals& in = *this->Internals;
  output->Initialize();
  in.ElementsTouched = 0;
  if (vtkMultiProcessController* controller =
        vtkCurvedQuadraticDistributed::Active(this->Controller))
  {
    return this->CutDistributed(controller, inputVector, output);
  }
  if (!this->CheckSettings())
  {
    return 0;
  }
  // Mesh tables and BVH (cached until the mesh changes); an abort returns an
  // empty output and no error.
  vtkUnstructuredGrid* input =
    in.Cache.ResolveInput(this, vtkDataObject::GetData(inputVector[0], 0));
  if (!input)
  {
    return 0;
  }
  if (!in.Cache.UpdateMesh(this, input, this->SkipUnsupportedCells, this->SkipInvalidCells))
  {
    return this->GetAbortExecute() ? 1 : 0;
  }
  double o[3], bounds[6];
  cq::Vec3 O, U, V;
  in.Cache.GetBounds(bounds);
  if (!this->CheckRectangle(bounds, o, O, U, V))
  {
    return 0;
  }
  if (this->Method == PAPER && !in.Cache.PrepareTessellation(this, this->TessellationLevel))
  {
    return 0;
  }
  std::vector<vtkSource> sources;
  if (!this->CollectArrays(input, sources))
  {
    return 0;
  }
  vtkSmartPointer<vtkCharArray> mask = this->CutRows(O, U, V, sources);
  this->SetOutputGeometry(output, o, U, V, sources, mask);
  return 1;
}

//------------------------------------------------------------------------------
namespace
{
// The arrays a cut resamples, as text: name, point or cell, components and
// type of each (the same on every rank that has cells).
std::string LayoutOf(const std::vector<vtkDataArray*>& arrays, const std::vector<bool>& cell)
{
  std::string t;
  for (size_t k = 0; k < arrays.size(); ++k)
  {
    t += std::string(arrays[k]->GetName()) + (cell[k] ? " (cell, " : " (point, ") +
      std::to_string(arrays[k]->GetNumberOfComponents()) + " x " +
      arrays[k]->GetDataTypeAsString() + ", type " + std::to_string(arrays[k]->GetDataType()) +
      ")\n";
  }
  return t;
}

// The output arrays of a layout, zeroed (ranks without cells).
bool ArraysOf(
  const std::string& layout, vtkIdType n, std::vector<vtkSmartPointer<vtkDataArray>>& out)
{
  size_t at = 0;
  while (at < layout.size())
  {
    const size_t end = layout.find('\n', at);
    const std::string line = layout.substr(at, end - at);
    at = end + 1;
    const size_t open = line.rfind(" (");
    const size_t comma = line.find(", ", open), x = line.find(" x ", comma);
    const size_t type = line.rfind(", type ");
    if (open == std::string::npos || comma == std::string::npos || x == std::string::npos ||
      type == std::string::npos)
    {
      return false;
    }
    const std::string name = line.substr(0, open);
    const int nc = std::stoi(line.substr(comma + 2, x - comma - 2));
    const int code = std::stoi(line.substr(type + 7));
    vtkSmartPointer<vtkDataArray> a;
    a.TakeReference(vtkDataArray::CreateDataArray(code));
    if (!a)
    {
      return false;
    }
    a->SetName(name.c_str());
    a->SetNumberOfComponents(nc);
    a->SetNumberOfTuples(n);
    a->Fill(0.0);
    out.push_back(a);
  }
  return true;
}
}

//------------------------------------------------------------------------------
int vtkCurvedQuadraticCutter::CutDistributed(
  vtkMultiProcessController* controller, vtkInformationVector** inputVector, vtkImageData* output)
{
  namespace D = vtkCurvedQuadraticDistributed;
  vtkInternals& in = *this->Internals;
  const int rank = controller->GetLocalProcessId();
  const int nranks = controller->GetNumberOfProcesses();
  // Every rank takes every step, and the steps that can fail end in an
  // agreement: no rank waits on one that left.
  D::Agreement agree(this, controller);

  // This rank's piece (none is fine) and the arrays it resamples.
  vtkDataObject* data = vtkDataObject::GetData(inputVector[0], 0);
  vtkIdType cells = 0;
  if (auto* ds = vtkDataSet::SafeDownCast(data))
  {
    cells = ds->GetNumberOfCells();
  }
  else if (auto* cd = vtkCompositeDataSet::SafeDownCast(data))
  {
    cells = cd->GetNumberOfCells();
  }
  bool empty = data && cells == 0;
  D::Status status = D::FAILED;
  vtkUnstructuredGrid* input = nullptr;
  std::vector<vtkSource> sources;
  if (this->CheckSettings())
  {
    status = D::OK;
    if (!empty)
    {
      input = in.Cache.ResolveInput(this, data);
      if (!input)
      {
        status = D::FAILED;
      }
      else if (!in.Cache.UpdateMesh(this, input, this->SkipUnsupportedCells, this->SkipInvalidCells,
                 in.HaveFrameOrigin ? in.FrameOrigin : nullptr))
      {
        status = this->GetAbortExecute() ? D::ABORTED : D::FAILED;
        if (!this->GetAbortExecute() && in.Cache.NoTetrahedra())
        {
          // A piece with nothing to cut (only faces, or every cell skipped).
          empty = true;
          status = D::OK;
          agree.Clear();
        }
      }
      else if (!this->CollectArrays(input, sources))
      {
        status = D::FAILED;
      }
    }
  }
  if ((status = agree(status)) != D::OK)
  {
    return status == D::ABORTED ? 1 : 0;
  }

  // The whole mesh's bounds, the rectangle, and the arrays of the lowest rank with cells.
  double bounds[6];
  in.Cache.GetBounds(bounds);
  if (!D::ReduceBounds(controller, bounds, !empty))
  {
    agree.Fail(
      "Input mesh: no rank has cells (all " + std::to_string(nranks) + " pieces are empty)");
    return 0;
  }
  // Every piece in the whole mesh's frame, as one process has it (the centre
  // of its bounds): what the pieces share, they then compute bit for bit alike.
  const cq::Vec3 lo(bounds[0], bounds[2], bounds[4]), hi(bounds[1], bounds[3], bounds[5]);
  const cq::Vec3 frame = 0.5 * (lo + hi);
  in.HaveFrameOrigin = true;
  in.FrameOrigin[0] = frame.x;
  in.FrameOrigin[1] = frame.y;
  in.FrameOrigin[2] = frame.z;
  status = D::OK;
  if (!empty)
  {
    const cq::Vec3& at = in.Cache.GetMesh().Origin;
    if ((at.x != frame.x || at.y != frame.y || at.z != frame.z) &&
      !in.Cache.UpdateMesh(
        this, input, this->SkipUnsupportedCells, this->SkipInvalidCells, in.FrameOrigin))
    {
      status = this->GetAbortExecute() ? D::ABORTED : D::FAILED;
    }
  }
  if ((status = agree(status)) != D::OK)
  {
    return status == D::ABORTED ? 1 : 0;
  }
  // The rows start where they enter the whole mesh's box of control points.
  double control[6] = { 0, 0, 0, 0, 0, 0 };
  if (!empty)
  {
    cq::Box3 box;
    for (const cq::Vec3& p : in.Cache.GetMesh().Control)
    {
      box.Add(p);
    }
    for (int i = 0; i < 3; ++i)
    {
      control[2 * i] = box.Min[i];
      control[2 * i + 1] = box.Max[i];
    }
  }
  D::ReduceBounds(controller, control, !empty);
  cq::Box3 controlBox;
  controlBox.Min = cq::Vec3(control[0], control[2], control[4]);
  controlBox.Max = cq::Vec3(control[1], control[3], control[5]);
  double o[3];
  cq::Vec3 O, U, V;
  status = this->CheckRectangle(bounds, o, O, U, V) ? D::OK : D::FAILED;
  if (status == D::OK && !empty && this->Method == PAPER &&
    !in.Cache.PrepareTessellation(this, this->TessellationLevel))
  {
    status = D::FAILED;
  }
  std::vector<vtkDataArray*> arrays;
  std::vector<bool> cellArrays;
  for (const vtkSource& src : sources)
  {
    arrays.push_back(src.Array);
    cellArrays.push_back(src.Cell);
  }
  std::string layout = LayoutOf(arrays, cellArrays);
  int first = empty ? nranks : rank, lowest = nranks;
  controller->AllReduce(&first, &lowest, 1, vtkCommunicator::MIN_OP);
  std::string theirs = layout;
  D::Broadcast(controller, theirs, lowest);
  if (status == D::OK && !empty && theirs != layout)
  {
    vtkErrorMacro("the piece's arrays differ from rank "
      << lowest << "'s: every piece must have the same point and cell arrays (here:\n"
      << layout << "rank " << lowest << ":\n"
      << theirs << ")");
    status = D::FAILED;
  }
  if (agree(status) != D::OK)
  {
    return 0;
  }

  // This rank's samples.
  const vtkIdType n = static_cast<vtkIdType>(this->Resolution[0]) * this->Resolution[1];
  vtkSmartPointer<vtkCharArray> mask;
  std::vector<vtkSmartPointer<vtkDataArray>> outs;
  if (!empty)
  {
    mask = this->CutRows(O, U, V, sources, &controlBox, true);
    for (vtkSource& src : sources)
    {
      outs.push_back(src.Out);
    }
  }
  else
  {
    mask = vtkSmartPointer<vtkCharArray>::New();
    mask->SetName("vtkValidPointMask");
    mask->SetNumberOfTuples(n);
    mask->FillValue(0);
    ArraysOf(theirs, n, outs);
  }
  if (agree(this->GetAbortExecute() ? D::ABORTED : D::OK) != D::OK)
  {
    return 1;
  }
  agree.Release();

  // Reduced over a binary tree: a rank merges the samples of the ranks above
  // it that it has not found itself, or found only by a closed end (mask 2)
  // where they have it inside a half-open segment (mask 1, as one process
  // picks it); among equals the lowest rank wins.
  std::vector<size_t> bytes;
  size_t total = static_cast<size_t>(n);
  for (const auto& a : outs)
  {
    bytes.push_back(static_cast<size_t>(n) * a->GetNumberOfComponents() * a->GetDataTypeSize());
    total += bytes.back();
  }
  std::vector<char> buffer(total);
  constexpr int kTag = 731209;
  for (int step = 1; step < nranks; step *= 2)
  {
    if (rank % (2 * step) == step)
    {
      size_t at = 0;
      std::memcpy(buffer.data(), mask->GetPointer(0), static_cast<size_t>(n));
      at += static_cast<size_t>(n);
      for (size_t k = 0; k < outs.size(); ++k)
      {
        std::memcpy(buffer.data() + at, outs[k]->GetVoidPointer(0), bytes[k]);
        at += bytes[k];
      }
      controller->Send(buffer.data(), static_cast<vtkIdType>(total), rank - step, kTag);
      break;
    }
    if (rank % (2 * step) == 0 && rank + step < nranks)
    {
      controller->Receive(buffer.data(), static_cast<vtkIdType>(total), rank + step, kTag);
      char* mine = mask->GetPointer(0);
      const char* other = buffer.data();
      size_t at = static_cast<size_t>(n);
      for (size_t k = 0; k < outs.size(); ++k)
      {
        const size_t tuple = bytes[k] / static_cast<size_t>(std::max<vtkIdType>(n, 1));
        char* dst = static_cast<char*>(outs[k]->GetVoidPointer(0));
        for (vtkIdType t = 0; t < n; ++t)
        {
          if ((!mine[t] && other[t]) || (mine[t] == 2 && other[t] == 1))
          {
            std::memcpy(dst + t * tuple, buffer.data() + at + t * tuple, tuple);
          }
        }
        at += bytes[k];
      }
      for (vtkIdType t = 0; t < n; ++t)
      {
        mine[t] = (!mine[t] && other[t]) || (mine[t] == 2 && other[t] == 1) ? other[t] : mine[t];
      }
    }
  }
  if (rank != 0)
  {
    return 1; // the cut is rank 0's
  }
  for (vtkIdType t = 0; t < n; ++t)
  {
    mask->SetValue(t, mask->GetValue(t) ? 1 : 0);
  }
  // The output as one process makes it (the arrays of the layout, in order).
  std::vector<vtkSource> placed(outs.size());
  for (size_t k = 0; k < outs.size(); ++k)
  {
    placed[k].Array = outs[k];
    placed[k].Cell = cellArrays.empty()
      ? theirs.find(std::string(outs[k]->GetName()) + " (cell") != std::string::npos
      : cellArrays[k];
    placed[k].Out = outs[k];
  }
  this->SetOutputGeometry(output, o, U, V, placed, mask);
  return 1;
}
//------------------------------------------------------------------------------
void vtkCurvedQuadraticCutter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  // The superclass prints its own member, which the atomic replaces.
  os << indent << "AbortExecute (this filter's): " << (this->GetAbortExecute() ? "On" : "Off")
     << "\n";
  os << indent << "Controller: " << this->Controller << "\n";
  const char* modes[] = { "DEFAULT_RECTANGLE", "EXPLICIT_RECTANGLE", "PLANE_RECTANGLE" };
  os << indent << "RectangleMode: " << modes[this->RectangleMode] << "\n";
  os << indent << "Origin: " << this->Origin[0] << ", " << this->Origin[1] << ", "
     << this->Origin[2] << "\n";
  os << indent << "Point1: " << this->Point1[0] << ", " << this->Point1[1] << ", "
     << this->Point1[2] << "\n";
  os << indent << "Point2: " << this->Point2[0] << ", " << this->Point2[1] << ", "
     << this->Point2[2] << "\n";
  os << indent << "Plane: " << this->Plane.Get() << "\n";
  if (this->Plane)
  {
    const double* po = this->Plane->GetOrigin();
    const double* pn = this->Plane->GetNormal();
    os << indent << "  Origin: " << po[0] << ", " << po[1] << ", " << po[2] << "\n";
    os << indent << "  Normal: " << pn[0] << ", " << pn[1] << ", " << pn[2] << "\n";
  }
  os << indent << "Resolution: " << this->Resolution[0] << " x " << this->Resolution[1] << "\n";
  os << indent << "MaximumNumberOfSamples: " << this->MaximumNumberOfSamples << "\n";
  os << indent << "Method: " << (this->Method == EXACT ? "EXACT" : "PAPER") << "\n";
  os << indent << "TessellationLevel: " << this->TessellationLevel << "\n";
  os << indent << "SkipUnsupportedCells: " << this->SkipUnsupportedCells << "\n";
  os << indent << "SkipInvalidCells: " << this->SkipInvalidCells << "\n";
  os << indent << "ArrayNames:";
  for (const std::string& n : this->ArrayNames)
  {
    os << " " << n;
  }
  os << "\n";
}
