// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticIntake.h"

#include "vtkCellArray.h"
#include "vtkCellType.h"
#include "vtkDataArray.h"
#include "vtkDataArrayRange.h"
#include "vtkDoubleArray.h"
#include "vtkGenericCell.h"
#include "vtkIdTypeArray.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkTypeInt32Array.h"
#include "vtkTypeInt64Array.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace
{
/// The cell types VTK 9.1 defines, with their names.
const std::pair<int, const char*> kCellTypeNames[] = { { VTK_EMPTY_CELL, "VTK_EMPTY_CELL" },
  { VTK_VERTEX, "VTK_VERTEX" }, { VTK_POLY_VERTEX, "VTK_POLY_VERTEX" }, { VTK_LINE, "VTK_LINE" },
  { VTK_POLY_LINE, "VTK_POLY_LINE" }, { VTK_TRIANGLE, "VTK_TRIANGLE" },
  { VTK_TRIANGLE_STRIP, "VTK_TRIANGLE_STRIP" }, { VTK_POLYGON, "VTK_POLYGON" },
  { VTK_PIXEL, "VTK_PIXEL" }, { VTK_QUAD, "VTK_QUAD" }, { VTK_TETRA, "VTK_TETRA" },
  { VTK_VOXEL, "VTK_VOXEL" }, { VTK_HEXAHEDRON, "VTK_HEXAHEDRON" }, { VTK_WEDGE, "VTK_WEDGE" },
  { VTK_PYRAMID, "VTK_PYRAMID" }, { VTK_PENTAGONAL_PRISM, "VTK_PENTAGONAL_PRISM" },
  { VTK_HEXAGONAL_PRISM, "VTK_HEXAGONAL_PRISM" }, { VTK_QUADRATIC_EDGE, "VTK_QUADRATIC_EDGE" },
  { VTK_QUADRATIC_TRIANGLE, "VTK_QUADRATIC_TRIANGLE" },
  { VTK_QUADRATIC_QUAD, "VTK_QUADRATIC_QUAD" }, { VTK_QUADRATIC_TETRA, "VTK_QUADRATIC_TETRA" },
  { VTK_QUADRATIC_HEXAHEDRON, "VTK_QUADRATIC_HEXAHEDRON" },
  { VTK_QUADRATIC_WEDGE, "VTK_QUADRATIC_WEDGE" },
  { VTK_QUADRATIC_PYRAMID, "VTK_QUADRATIC_PYRAMID" },
  { VTK_BIQUADRATIC_QUAD, "VTK_BIQUADRATIC_QUAD" },
  { VTK_TRIQUADRATIC_HEXAHEDRON, "VTK_TRIQUADRATIC_HEXAHEDRON" },
  { VTK_QUADRATIC_LINEAR_QUAD, "VTK_QUADRATIC_LINEAR_QUAD" },
  { VTK_QUADRATIC_LINEAR_WEDGE, "VTK_QUADRATIC_LINEAR_WEDGE" },
  { VTK_BIQUADRATIC_QUADRATIC_WEDGE, "VTK_BIQUADRATIC_QUADRATIC_WEDGE" },
  { VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON, "VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON" },
  { VTK_BIQUADRATIC_TRIANGLE, "VTK_BIQUADRATIC_TRIANGLE" }, { VTK_CUBIC_LINE, "VTK_CUBIC_LINE" },
  { VTK_QUADRATIC_POLYGON, "VTK_QUADRATIC_POLYGON" },
  { VTK_TRIQUADRATIC_PYRAMID, "VTK_TRIQUADRATIC_PYRAMID" }, { VTK_POLYHEDRON, "VTK_POLYHEDRON" },
  { VTK_LAGRANGE_CURVE, "VTK_LAGRANGE_CURVE" }, { VTK_LAGRANGE_TRIANGLE, "VTK_LAGRANGE_TRIANGLE" },
  { VTK_LAGRANGE_QUADRILATERAL, "VTK_LAGRANGE_QUADRILATERAL" },
  { VTK_LAGRANGE_TETRAHEDRON, "VTK_LAGRANGE_TETRAHEDRON" },
  { VTK_LAGRANGE_HEXAHEDRON, "VTK_LAGRANGE_HEXAHEDRON" },
  { VTK_LAGRANGE_WEDGE, "VTK_LAGRANGE_WEDGE" }, { VTK_LAGRANGE_PYRAMID, "VTK_LAGRANGE_PYRAMID" },
  { VTK_BEZIER_CURVE, "VTK_BEZIER_CURVE" }, { VTK_BEZIER_TRIANGLE, "VTK_BEZIER_TRIANGLE" },
  { VTK_BEZIER_QUADRILATERAL, "VTK_BEZIER_QUADRILATERAL" },
  { VTK_BEZIER_TETRAHEDRON, "VTK_BEZIER_TETRAHEDRON" },
  { VTK_BEZIER_HEXAHEDRON, "VTK_BEZIER_HEXAHEDRON" }, { VTK_BEZIER_WEDGE, "VTK_BEZIER_WEDGE" },
  { VTK_BEZIER_PYRAMID, "VTK_BEZIER_PYRAMID" } };

/// VTK's name of a cell type, for the kernel's messages.
std::string CellTypeName(int type)
{

  for (const auto& n : kCellTypeNames)
  {
    if (n.first == type)
    {
      return n.second;
    }
  }
  return "cell type " + std::to_string(type);
}

/// The supported cells as the messages name them.
const char* const kSupportedCellTypes = "quadratic tetrahedra (VTK_QUADRATIC_TETRA, 10-point "
                                        "VTK_LAGRANGE_TETRAHEDRON and VTK_BEZIER_TETRAHEDRON) and "
                                        "VTK_TETRA";

/// Whether VTK defines `type`: an unknown code is an unsupported cell, named
/// by its number, not probed (vtkGenericCell would make it an empty cell).
bool KnownCellType(int type)
{
  for (const auto& n : kCellTypeNames)
  {
    if (n.first == type)
    {
      return true;
    }
  }
  return false;
}

/// What a VTK cell is to the kernel, by its type and topological dimension.
cq::CellKind KindOf(unsigned char type, unsigned char dimension)
{
  if (dimension < 3)
  {
    return cq::CellKind::LowerDimensional;
  }
  switch (type)
  {
    case VTK_TETRA:
      return cq::CellKind::LinearTet;
    case VTK_QUADRATIC_TETRA:
      return cq::CellKind::QuadraticTet;
    case VTK_LAGRANGE_TETRAHEDRON:
      return cq::CellKind::LagrangeTet;
    case VTK_BEZIER_TETRAHEDRON:
      return cq::CellKind::BezierTet;
    default:
      return cq::CellKind::Unsupported3D;
  }
}
} // namespace

void vtkCurvedQuadraticIntake::Reset()
{
  // The field stamp keeps counting: a field rebuilt after a reset is new.
  const vtkMTimeType stamp = this->FieldStamp;
  *this = vtkCurvedQuadraticIntake();
  this->FieldStamp = stamp;
}

bool vtkCurvedQuadraticIntake::UpdateMesh(vtkUnstructuredGrid* grid, const cq::MeshOptions& options,
  std::string& error, std::vector<std::string>& warnings, bool* rebuilt, cq::BuildContext* ctx)
{
  if (rebuilt)
  {
    *rebuilt = false;
  }
  if (!grid)
  {
    error = "no input grid";
    return false;
  }
  const vtkMTimeType meshTime = grid->GetMeshMTime();
  vtkDataArray* weightsArray = grid->GetPointData()->GetRationalWeights();
  const vtkMTimeType weightsTime = weightsArray ? weightsArray->GetMTime() : 0;
  if (this->HaveMesh && grid == this->Grid && meshTime == this->MeshTime &&
    weightsArray == this->WeightsArray && weightsTime == this->WeightsTime &&
    options.SkipInvalidCells == this->Options.SkipInvalidCells &&
    options.SkipUnsupportedCells == this->Options.SkipUnsupportedCells &&
    options.LinearTolerance == this->Options.LinearTolerance &&
    options.HaveOrigin == this->Options.HaveOrigin &&
    (!options.HaveOrigin ||
      (options.Origin.x == this->Options.Origin.x && options.Origin.y == this->Options.Origin.y &&
        options.Origin.z == this->Options.Origin.z)))
  {
    warnings = this->Report.Warnings;
    if (!this->Report.Ok)
    {
      error = this->Report.Error;
    }
    return this->Report.Ok;
  }
  this->Reset();
  this->Grid = grid;
  this->MeshTime = meshTime;
  this->WeightsArray = weightsArray;
  this->WeightsTime = weightsTime;
  this->Options = options;
  this->HaveMesh = true;
  if (rebuilt)
  {
    *rebuilt = true;
  }

  const vtkIdType numPoints = grid->GetNumberOfPoints();
  const vtkIdType numCells = grid->GetNumberOfCells();
  // The grid's own arrays are read in place when they already have the
  // kernel's types (double points, 64-bit ids: what VTK makes by default);
  // other types are copied. Copying 1.3 M cells' ids took ~0.2 s, mostly
  // first touching the copies' pages.
  std::vector<double> pointsCopy;
  const double* points = nullptr;
  if (numPoints > 0)
  {
    vtkDataArray* pd = grid->GetPoints()->GetData();
    vtkDoubleArray* dp = vtkDoubleArray::SafeDownCast(pd);
    if (dp && dp->GetNumberOfComponents() == 3)
    {
      points = dp->GetPointer(0);
    }
    else
    {
      pointsCopy.resize(static_cast<size_t>(3 * numPoints));
      const auto range = vtk::DataArrayValueRange<3>(pd);
      std::copy(range.begin(), range.end(), pointsCopy.begin());
      points = pointsCopy.data();
    }
  }
  std::vector<cq::CellKind> kinds(static_cast<size_t>(numCells));
  std::vector<int64_t> offsetsCopy, connCopy;
  const int64_t* offsets = nullptr;
  const int64_t* conn = nullptr;
  vtkIdType numOffsets = 0, numConn = 0;
  const unsigned char* types = nullptr;
  if (numCells > 0)
  {
    // VTK 9's cell array is already offsets + connectivity, stored as 32- or
    // 64-bit ids (ExportLegacyFormat took 0.5 s for 1.3 M cells, a stretch
    // with no chance to abort).
    vtkCellArray* cells = grid->GetCells();
    auto ids = [](vtkDataArray* a, std::vector<int64_t>& copy, vtkIdType& n) -> const int64_t*
    {
      n = a ? a->GetNumberOfValues() : 0;
      if (auto* a64 = vtkTypeInt64Array::SafeDownCast(a))
      {
        // vtkTypeInt64 is long long, int64_t long: the same 64-bit integers.
        static_assert(sizeof(vtkTypeInt64) == sizeof(int64_t), "64-bit ids");
        return reinterpret_cast<const int64_t*>(a64->GetPointer(0));
      }
      copy.resize(static_cast<size_t>(n));
      if (auto* a32 = vtkTypeInt32Array::SafeDownCast(a))
      {
        std::copy(a32->GetPointer(0), a32->GetPointer(0) + n, copy.begin());
      }
      else if (n > 0)
      {
        const auto range = vtk::DataArrayValueRange<1>(a);
        std::copy(range.begin(), range.end(), copy.begin());
      }
      return copy.data();
    };
    offsets = ids(cells->GetOffsetsArray(), offsetsCopy, numOffsets);
    conn = ids(cells->GetConnectivityArray(), connCopy, numConn);
    if (numOffsets != numCells + 1 || offsets[0] != 0 || offsets[numCells] != numConn)
    {
      error = "the grid's cell array is inconsistent (" + std::to_string(numOffsets) +
        " offsets for " + std::to_string(numCells) + " cells, " + std::to_string(numConn) +
        " point ids)";
      this->Report = cq::MeshReport();
      this->Report.Error = error;
      return false;
    }
    // The types are read per cell below: a shorter array (SetCells does not
    // compare them) would be read past its end.
    vtkUnsignedCharArray* typesArray = grid->GetCellTypesArray();
    const vtkIdType numTypes = typesArray ? typesArray->GetNumberOfValues() : 0;
    if (numTypes < numCells)
    {
      error = "the grid has " + std::to_string(numCells) + " cells but " +
        std::to_string(numTypes) + " cell types";
      this->Report = cq::MeshReport();
      this->Report.Error = error;
      return false;
    }
    if (ctx && !ctx->Check(0.0))
    {
      this->Reset();
      error = "cancelled";
      return false;
    }
    types = typesArray->GetPointer(0);
    // The kind of each type code, probed once.
    cq::CellKind kindOf[256];
    bool probed[256] = {};
    vtkNew<vtkGenericCell> probe;
    for (vtkIdType c = 0; c < numCells; ++c)
    {
      const unsigned char t = types[c];
      if (!probed[t])
      {
        probed[t] = true;
        kindOf[t] = cq::CellKind::Unsupported3D;
        if (KnownCellType(t))
        {
          probe->SetCellType(t);
          kindOf[t] = KindOf(t, static_cast<unsigned char>(probe->GetCellDimension()));
        }
      }
      kinds[c] = kindOf[t];
    }
  }
  std::vector<double> weights;
  if (vtkDataArray* w = weightsArray)
  {
    if (w->GetNumberOfTuples() < numPoints)
    {
      // Missing weights are not 1: the rational cells would be drawn wrong.
      this->Reset();
      error = "the RationalWeights array has " + std::to_string(w->GetNumberOfTuples()) +
        " values for " + std::to_string(numPoints) + " points";
      return false;
    }
    weights.resize(static_cast<size_t>(numPoints), 1.0);
    for (vtkIdType i = 0; i < numPoints && i < w->GetNumberOfTuples(); ++i)
    {
      weights[i] = w->GetComponent(i, 0);
    }
  }

  cq::MeshInput in;
  in.Points = points;
  in.NumPoints = numPoints;
  in.CellKinds = kinds.data();
  in.CellTypes = types;
  in.CellTypeName = &CellTypeName;
  in.SupportedCellTypes = kSupportedCellTypes;
  in.NumCells = numCells;
  in.Offsets = offsets;
  in.Connectivity = conn;
  in.ConnectivitySize = static_cast<int64_t>(numConn);
  in.RationalWeights = weights.empty() ? nullptr : weights.data();
  this->Report = cq::BuildMesh(in, options, this->Mesh, ctx);
  if (this->Report.Cancelled)
  {
    this->Reset(); // nothing cached: the next update builds again
    error = "cancelled";
    return false;
  }
  warnings = this->Report.Warnings;
  if (!this->Report.Ok)
  {
    error = this->Report.Error;
  }
  return this->Report.Ok;
}

bool vtkCurvedQuadraticIntake::UpdateField(
  vtkDataArray* array, bool cellData, int vectorMode, int component, std::string& error)
{
  if (!this->HaveMesh || !this->Report.Ok)
  {
    error = "no valid mesh";
    return false;
  }
  if (!array)
  {
    error = "no scalar array";
    return false;
  }
  const int key[3] = { cellData ? 1 : 0, vectorMode, component };
  if (array == this->FieldArray && array->GetMTime() == this->FieldTime &&
    this->FieldMeshTime == this->MeshTime && key[0] == this->FieldKey[0] &&
    key[1] == this->FieldKey[1] && key[2] == this->FieldKey[2])
  {
    return true;
  }
  const std::string name = array->GetName() ? array->GetName() : "(unnamed)";
  const int nc = array->GetNumberOfComponents();
  const vtkIdType need =
    cellData ? this->Grid->GetNumberOfCells() : this->Grid->GetNumberOfPoints();
  if (array->GetNumberOfTuples() < need)
  {
    error = "array '" + name + "' has " + std::to_string(array->GetNumberOfTuples()) +
      " tuples, the mesh needs " + std::to_string(need);
    return false;
  }
  if (vectorMode == COMPONENT && (component < 0 || component >= nc))
  {
    error = "array '" + name + "' has " + std::to_string(nc) + " components; VectorComponent " +
      std::to_string(component) + " does not exist";
    return false;
  }
  // Values beyond 2^500 are scaled by a power of two (exact): the Bezier
  // conversion (2 f_mid - (f_a + f_b) / 2) and the kernel's tables then stay
  // finite up to the largest double. Magnitudes are summed relative to the
  // largest component, so that squares neither overflow nor underflow.
  const bool magnitude = nc > 1 && vectorMode != COMPONENT;
  const int first = nc > 1 && vectorMode == COMPONENT ? component : 0;
  const int last = magnitude ? nc : first + 1;
  double largest = 0;
  for (vtkIdType i = 0; i < need; ++i)
  {
    for (int c = first; c < last; ++c)
    {
      largest = std::max(largest, std::abs(array->GetComponent(i, c)));
    }
  }
  const int exponent =
    std::isfinite(largest) && largest > std::ldexp(1.0, 500) ? -std::ilogb(largest) : 0;
  std::vector<double> values(static_cast<size_t>(need));
  for (vtkIdType i = 0; i < need; ++i)
  {
    if (!magnitude)
    {
      values[i] = std::ldexp(array->GetComponent(i, first), exponent);
      continue;
    }
    double m = 0;
    bool finite = true;
    for (int c = 0; c < nc; ++c)
    {
      const double v = array->GetComponent(i, c);
      finite = finite && std::isfinite(v);
      m = std::max(m, std::abs(v));
    }
    if (!finite)
    {
      values[i] = std::numeric_limits<double>::quiet_NaN(); // reported below
      continue;
    }
    // Relative to the largest component only where squares would leave the
    // normal range, so ordinary magnitudes round as the plain sum does.
    const bool plain = exponent == 0 && m > std::ldexp(1.0, -500);
    const double unit = plain || m == 0 ? 1.0 : m;
    double s = 0;
    for (int c = 0; c < nc; ++c)
    {
      const double v = array->GetComponent(i, c) / unit;
      s += v * v;
    }
    values[i] = plain ? std::sqrt(s) : std::ldexp(unit, exponent) * std::sqrt(s);
  }
  std::string why;
  if (!cq::BuildBezierField(this->Mesh, values.data(), cellData, this->Field, why))
  {
    error = "array '" + name + "': " + why;
    this->FieldArray = nullptr;
    return false;
  }
  this->FieldRange[0] = 1e300;
  this->FieldRange[1] = -1e300;
  for (double v : this->Field)
  {
    this->FieldRange[0] = std::min(this->FieldRange[0], v);
    this->FieldRange[1] = std::max(this->FieldRange[1], v);
  }
  this->FieldScale = std::ldexp(1.0, exponent);
  this->FieldArray = array;
  this->FieldTime = array->GetMTime();
  this->FieldMeshTime = this->MeshTime;
  std::copy(key, key + 3, this->FieldKey);
  ++this->FieldStamp;
  return true;
}
