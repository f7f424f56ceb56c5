// SPDX-License-Identifier: BSD-3-Clause
// Bad input to both filters, case by case: each must be a vtkErrorMacro that
// names the class, what is wrong and where (point, cell, array or setting),
// RequestData must return 0 (the executive reports the failure), the output
// must be empty, nothing may crash or hang, and the same filter object must
// give a correct image or cut on the next good update.
#include "cqMesh.h"
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticTransferFunction.h"

#include "vtkCamera.h"
#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkIdList.h"
#include "vtkIdTypeArray.h"
#include "vtkImageData.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkStringArray.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace
{
using cqtest::Clock;
using cqtest::Seconds;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// The good mesh: the twisted cubes at resolution 2 (40 curved tetrahedra),
/// point field "f", plus a cell field "g" (one value per tetrahedron).
vtkSmartPointer<vtkUnstructuredGrid> GoodGrid(int cellType = VTK_QUADRATIC_TETRA)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetScene(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  src->SetResolution(2);
  src->SetOutputCellType(cellType);
  src->Update();
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  vtkNew<vtkDoubleArray> cellField;
  cellField->SetName("g");
  cellField->SetNumberOfTuples(g->GetNumberOfCells());
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    cellField->SetValue(c, 0.1 + 0.01 * static_cast<double>(c));
  }
  g->GetCellData()->AddArray(cellField);
  return g;
}

vtkSmartPointer<vtkUnstructuredGrid> CopyOf(vtkUnstructuredGrid* g)
{
  auto c = vtkSmartPointer<vtkUnstructuredGrid>::New();
  c->DeepCopy(g);
  return c;
}

/// Moves the edge node (0,1) of cell `id` past corner 1 along the edge: the
/// corners keep det J > 0, but the map folds over near the edge (det J < 0
/// there), the case a corner-only check misses.
void FoldCell(vtkUnstructuredGrid* g, vtkIdType id)
{
  vtkNew<vtkIdList> ids;
  g->GetCellPoints(id, ids);
  double p0[3], p1[3];
  g->GetPoint(ids->GetId(0), p0);
  g->GetPoint(ids->GetId(1), p1);
  // Mid-edge node at 0.9 of the edge: the edge parametrisation x(t) has
  // x'(1) = (1 - 2 * 0.9 * 2 + ...) < 0, so det J changes sign inside.
  const double t = 0.9;
  const double q[3] = { p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1]),
    p0[2] + t * (p1[2] - p0[2]) };
  // The node is shared with the neighbour across that edge: give this cell its own copy.
  const vtkIdType fresh = g->GetPoints()->InsertNextPoint(q);
  for (int a = 0; a < g->GetPointData()->GetNumberOfArrays(); ++a)
  {
    vtkDataArray* arr = g->GetPointData()->GetArray(a);
    arr->InsertNextTuple(arr->GetTuple(ids->GetId(4)));
  }
  vtkIdType c[10];
  for (int k = 0; k < 10; ++k)
  {
    c[k] = ids->GetId(k);
  }
  c[4] = fresh;
  g->ReplaceCell(id, 10, c);
}

/// A 20-node third-order Lagrange tetrahedron (not supported) added to the grid.
void AddCubicTet(vtkUnstructuredGrid* g)
{
  vtkIdType ids[20];
  for (int k = 0; k < 20; ++k)
  {
    ids[k] = k;
  }
  g->InsertNextCell(VTK_LAGRANGE_TETRAHEDRON, 20, ids);
}

/// The grid's cells again, with the offsets of its cell array at `index` set
/// to `offset`, pair by pair (the first and the last offset keep their
/// consistent values): what a program building the arrays by hand can hand over.
void SetOffsets(vtkUnstructuredGrid* g, const std::vector<std::pair<vtkIdType, vtkIdType>>& set)
{
  vtkCellArray* cells = g->GetCells();
  vtkNew<vtkIdTypeArray> offsets;
  vtkNew<vtkIdTypeArray> conn;
  offsets->DeepCopy(cells->GetOffsetsArray());
  conn->DeepCopy(cells->GetConnectivityArray());
  for (const auto& p : set)
  {
    offsets->SetValue(p.first, p.second);
  }
  vtkNew<vtkCellArray> bad;
  bad->SetData(offsets, conn);
  vtkNew<vtkUnsignedCharArray> types;
  types->DeepCopy(g->GetCellTypesArray());
  g->SetCells(types, bad);
}

/// Cell 18 (10 points, as every cell) starts far past the end of the
/// connectivity; cells 17 and 19 around it get absurd point counts.
void OffsetPastTheEnd(vtkUnstructuredGrid* g)
{
  SetOffsets(g, { { 18, vtkIdType(1) << 40 }, { 19, (vtkIdType(1) << 40) + 10 } });
}
const std::string kPastTheEndError = "cell 17 ends at offset " +
  std::to_string(vtkIdType(1) << 40) + ", past the end of its 400 point ids";

/// One bad-input case. Apply changes a copy of the good grid and/or the filter
/// (the filter is reset to the good settings before every case).
struct Case
{
  std::string Name;
  std::function<void(vtkUnstructuredGrid*)> Grid; ///< edits the input copy (may be null)
  std::vector<std::string> Words;                 ///< the error must contain all of them
};

/// The checks shared by both filters: error named, failure returned, empty
/// output, bounded time, then recovery on the good input.
template <typename Filter>
void ExpectBadThenGood(Filter* f, vtkUnstructuredGrid* bad, const std::string& what,
  const std::vector<std::string>& words, const std::function<void()>& restore,
  const std::function<void()>& checkGood)
{
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(f);
  vtkNew<cqtest::MessageObserver> exec;
  exec->Watch(f->GetExecutive());
  f->SetInputData(bad);
  const auto t0 = Clock::now();
  f->Update();
  const double seconds = Seconds(t0);
  std::printf("[ bad input ] %s, %s: %s\n", f->GetClassName(), what.c_str(),
    cqtest::MessageText(msg->LastError).c_str());
  EXPECT_LT(seconds, 5.0 * CQ_TIME_GUARD_SCALE) << what; // no hang
  ASSERT_GE(msg->Errors, 1) << what << ": no error reported";
  EXPECT_EQ(msg->Errors, 1) << what << ": more than one error, the last: " << msg->LastError;
  EXPECT_TRUE(cqtest::Contains(msg->LastError, f->GetClassName()))
    << what << ": the error does not name the filter: " << msg->LastError;
  for (const std::string& w : words)
  {
    EXPECT_TRUE(cqtest::Contains(msg->LastError, w))
      << what << ": the error does not say '" << w << "': " << msg->LastError;
  }
  EXPECT_TRUE(cqtest::Contains(exec->LastError, "returned failure"))
    << what << ": RequestData did not return 0 (" << exec->LastError << ")";
  EXPECT_EQ(f->GetOutput()->GetNumberOfPoints(), 0) << what << ": the output is not empty";
  EXPECT_EQ(f->GetOutput()->GetPointData()->GetNumberOfArrays(), 0) << what;

  restore();
  msg->Clear();
  f->Update();
  EXPECT_EQ(msg->Errors, 0) << "after " << what << ": " << msg->LastError;
  checkGood();
}

/// The mesh and field cases, the same for both filters (the wording of the
/// field errors differs: the caster names its scalar, the cutter each array).
std::vector<Case> MeshCases(bool cutter)
{
  std::vector<Case> cases;
  cases.push_back(
    { "an empty mesh", [](vtkUnstructuredGrid* g) { g->Initialize(); }, { "empty" } });
  cases.push_back({ "points but no cells",
    [](vtkUnstructuredGrid* g)
    {
      vtkNew<vtkPoints> pts;
      pts->DeepCopy(g->GetPoints());
      g->Initialize();
      g->SetPoints(pts);
    },
    { "points but no cells" } });
  cases.push_back({ "only lower-dimensional cells",
    [](vtkUnstructuredGrid* g)
    {
      vtkNew<vtkPoints> pts;
      pts->DeepCopy(g->GetPoints());
      vtkNew<vtkDoubleArray> f;
      f->DeepCopy(g->GetPointData()->GetArray("f"));
      g->Initialize();
      g->SetPoints(pts);
      g->GetPointData()->SetScalars(f);
      g->Allocate(2); // Initialize() dropped the cell arrays
      const vtkIdType tri[6] = { 0, 1, 2, 3, 4, 5 };
      g->InsertNextCell(VTK_QUADRATIC_TRIANGLE, 6, tri);
      const vtkIdType line[2] = { 0, 1 };
      g->InsertNextCell(VTK_LINE, 2, line);
    },
    { "no tetrahedra" } });
  cases.push_back({ "an unsupported 3D cell (hexahedron)",
    [](vtkUnstructuredGrid* g)
    {
      const vtkIdType hex[8] = { 0, 1, 2, 3, 4, 5, 6, 7 };
      g->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
      g->GetCellData()->GetArray("g")->InsertNextTuple1(0.5);
    },
    { "VTK_HEXAHEDRON (12)", "SkipUnsupportedCells" } });
  cases.push_back({ "a third-order Lagrange tetrahedron",
    [](vtkUnstructuredGrid* g)
    {
      AddCubicTet(g);
      g->GetCellData()->GetArray("g")->InsertNextTuple1(0.5);
    },
    { "VTK_LAGRANGE_TETRAHEDRON", "20 points" } });
  cases.push_back({ "an inverted element (cell 13)",
    [](vtkUnstructuredGrid* g) { cqtest::InvertCell(g, 13); }, { "inverted or folded", "13" } });
  cases.push_back({ "a folded element (cell 7, corners valid)",
    [](vtkUnstructuredGrid* g) { FoldCell(g, 7); }, { "inverted or folded", "7" } });
  // 10 points per cell: offset 17 is 170, offset 18 is 180.
  cases.push_back({ "offsets out of order (cell 17)",
    [](vtkUnstructuredGrid* g) {
      SetOffsets(g, { { 18, 160 } });
    },
    { "Input mesh", "cell 17's offsets run backwards (offset 160 after 170)" } });
  cases.push_back({ "an offset past the connectivity (cell 18)", &OffsetPastTheEnd,
    { "Input mesh", kPastTheEndError } });
  cases.push_back({ "fewer cell types than cells",
    [](vtkUnstructuredGrid* g)
    {
      vtkNew<vtkUnsignedCharArray> types;
      types->DeepCopy(g->GetCellTypesArray());
      types->SetNumberOfValues(types->GetNumberOfValues() - 1);
      vtkNew<vtkCellArray> cells;
      cells->DeepCopy(g->GetCells());
      g->SetCells(types, cells);
    },
    { "Input mesh", "40 cells but 39 cell types" } });
  cases.push_back({ "NaN in the points (point 17)",
    [](vtkUnstructuredGrid* g) { g->GetPoints()->SetPoint(17, 0.1, kNaN, 0.2); },
    { "point 17", "non-finite" } });
  cases.push_back({ "Inf in the points (point 3)",
    [](vtkUnstructuredGrid* g) { g->GetPoints()->SetPoint(3, kInf, 0, 0); },
    { "point 3", "non-finite" } });
  cases.push_back({ "NaN in the point field (point 23)",
    [](vtkUnstructuredGrid* g) { g->GetPointData()->GetArray("f")->SetComponent(23, 0, kNaN); },
    { "'f'", "point 23" } });
  cases.push_back({ "-Inf in the point field (point 0)",
    [](vtkUnstructuredGrid* g) { g->GetPointData()->GetArray("f")->SetComponent(0, 0, -kInf); },
    { "'f'", "point 0" } });
  if (cutter)
  {
    // The caster reads one array (its own case below); the cutter all of them.
    cases.push_back({ "Inf in a cell field (cell 5)",
      [](vtkUnstructuredGrid* g) { g->GetCellData()->GetArray("g")->SetComponent(5, 0, kInf); },
      { "'g'", "cell 5" } });
  }
  return cases;
}

/// The mesh cases, then a rational Bezier weight other than 1 at point 9, on
/// a fixture (CasterFixture or CutterFixture) that starts from a good update.
template <typename Fixture>
void RunMeshCases(Fixture& fx, bool cutter, double weight)
{
  fx.Filter()->Update();
  fx.CheckGood();
  for (const Case& c : MeshCases(cutter))
  {
    auto bad = CopyOf(fx.Good);
    c.Grid(bad);
    fx.Expect(bad, c.Name, c.Words);
  }
  auto rational = GoodGrid(VTK_BEZIER_TETRAHEDRON);
  vtkNew<vtkDoubleArray> w;
  w->SetName("RationalWeights");
  w->SetNumberOfTuples(rational->GetNumberOfPoints());
  w->Fill(1.0);
  w->SetValue(9, weight);
  rational->GetPointData()->SetRationalWeights(w);
  fx.Expect(
    rational, "a rational Bezier weight of " + std::to_string(weight), { "rational weight" });
  // Fewer weights than points: an error, not weights of 1 for the rest.
  auto shortWeights = GoodGrid(VTK_BEZIER_TETRAHEDRON);
  vtkNew<vtkDoubleArray> sw;
  sw->SetName("RationalWeights");
  sw->SetNumberOfTuples(shortWeights->GetNumberOfPoints() - 1);
  sw->Fill(1.0);
  shortWeights->GetPointData()->SetRationalWeights(sw);
  fx.Expect(shortWeights, "a short RationalWeights array",
    { "RationalWeights array has " + std::to_string(shortWeights->GetNumberOfPoints() - 1) });
  // A cell type VTK does not define: named by its number, not called
  // lower-dimensional.
  auto unknown = CopyOf(fx.Good);
  unknown->GetCellTypesArray()->SetValue(0, 200);
  fx.Expect(unknown, "an unknown cell type (200)", { "cell type 200" });
  // An element given twice would absorb twice; alone, the pair hides its own
  // faces (an empty picture). The copy is named with the cell it copies.
  auto cellIds = [](vtkUnstructuredGrid* g, vtkIdType c)
  {
    vtkIdType n;
    const vtkIdType* ids;
    g->GetCellPoints(c, n, ids);
    return std::vector<vtkIdType>(ids, ids + n);
  };
  auto twice = CopyOf(fx.Good);
  const std::vector<vtkIdType> first = cellIds(twice, 0);
  const vtkIdType copyId = twice->InsertNextCell(
    twice->GetCellType(0), static_cast<vtkIdType>(first.size()), first.data());
  for (int a = 0; a < twice->GetCellData()->GetNumberOfArrays(); ++a)
  {
    vtkDataArray* arr = twice->GetCellData()->GetArray(a);
    arr->InsertNextTuple(arr->GetTuple(0));
  }
  fx.Expect(twice, "cell 0 given twice",
    { "duplicated tetrahedra", std::to_string(copyId) + " (a copy of 0)" });
  vtkNew<vtkUnstructuredGrid> pair;
  pair->SetPoints(fx.Good->GetPoints());
  pair->GetPointData()->ShallowCopy(fx.Good->GetPointData());
  pair->Allocate(2);
  for (int k = 0; k < 2; ++k)
  {
    pair->InsertNextCell(
      fx.Good->GetCellType(0), static_cast<vtkIdType>(first.size()), first.data());
  }
  fx.Expect(pair, "one tetrahedron given twice, alone", { "1 duplicated", "1 (a copy of 0)" });
}

//------------------------------------------------------------------------------
// vtkCurvedQuadraticRayCaster
//------------------------------------------------------------------------------
struct CasterFixture
{
  vtkSmartPointer<vtkUnstructuredGrid> Good = GoodGrid();
  vtkNew<vtkVolumeProperty> Property;
  vtkNew<vtkCamera> Camera;
  vtkNew<vtkCurvedQuadraticRayCaster> Caster;

  vtkAlgorithm* Filter() { return this->Caster; }
  CasterFixture()
  {
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Property);
    vtkCurvedQuadraticPaperSource::ConfigureCamera(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Camera);
    this->Restore();
  }
  void Restore()
  {
    vtkCurvedQuadraticRayCaster* rc = this->Caster;
    rc->SetInputData(this->Good);
    rc->SetInputArrayToProcess(
      0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
    rc->SetCamera(this->Camera);
    rc->SetVolumeProperty(this->Property);
    rc->SetImageSize(24, 20);
    rc->SetMaximumNumberOfPixels(vtkIdType(1) << 26);
  }
  void CheckGood()
  {
    vtkImageData* out = this->Caster->GetOutput();
    ASSERT_EQ(out->GetNumberOfPoints(), 24 * 20);
    const cqtest::Image img = cqtest::Grab(this->Caster);
    EXPECT_GT(cqtest::MaxAlpha(img), 0.05) << "the good image after recovery is blank";
    for (float v : img.RGBA)
    {
      ASSERT_TRUE(std::isfinite(v));
    }
  }
  void Expect(
    vtkUnstructuredGrid* bad, const std::string& what, const std::vector<std::string>& words)
  {
    ExpectBadThenGood<vtkCurvedQuadraticRayCaster>(
      this->Caster, bad, what, words, [this] { this->Restore(); }, [this] { this->CheckGood(); });
  }
};

TEST(BadInput, RayCasterMeshAndField)
{
  CasterFixture fx;
  RunMeshCases(fx, false, 0.5);
  // The cell field with Inf, chosen as the scalar.
  {
    auto bad = CopyOf(fx.Good);
    bad->GetCellData()->GetArray("g")->SetComponent(5, 0, kInf);
    fx.Caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_CELLS, "g");
    fx.Expect(bad, "Inf in the chosen cell field (cell 5)", { "'g'", "cell 5" });
  }
}

TEST(BadInput, RayCasterArrays)
{
  CasterFixture fx;
  auto withArrays = CopyOf(fx.Good);
  vtkNew<vtkStringArray> labels;
  labels->SetName("labels");
  labels->SetNumberOfValues(withArrays->GetNumberOfPoints());
  withArrays->GetPointData()->AddArray(labels);
  vtkNew<vtkDoubleArray> empty;
  empty->SetName("nothing");
  withArrays->GetPointData()->AddArray(empty);
  vtkNew<vtkDoubleArray> shortArray;
  shortArray->SetName("short");
  shortArray->SetNumberOfTuples(10);
  shortArray->Fill(0.3);
  withArrays->GetPointData()->AddArray(shortArray);

  const std::pair<const char*, std::vector<std::string>> arrays[] = {
    { "no-such-array", { "'no-such-array'", "not found" } },
    { "labels", { "'labels'", "numeric" } },
    { "nothing", { "'nothing'", "empty" } },
    { "short", { "'short'", "10 tuples" } },
  };
  for (const auto& a : arrays)
  {
    fx.Caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, a.first);
    fx.Expect(withArrays, std::string("the point array '") + a.first + "'", a.second);
  }
  // No active scalars and none chosen.
  {
    auto bare = CopyOf(fx.Good);
    bare->GetPointData()->SetActiveScalars(nullptr);
    fx.Expect(bare, "no active scalars", { "no active point scalars" });
  }
  // A vector component that does not exist.
  fx.Caster->SetVectorMode(vtkCurvedQuadraticRayCaster::COMPONENT);
  fx.Caster->SetVectorComponent(3);
  ExpectBadThenGood<vtkCurvedQuadraticRayCaster>(
    fx.Caster, fx.Good, "component 3 of a 1-component array", { "'f'", "VectorComponent 3" },
    [&]
    {
      fx.Restore();
      fx.Caster->SetVectorMode(vtkCurvedQuadraticRayCaster::MAGNITUDE);
      fx.Caster->SetVectorComponent(0);
    },
    [&] { fx.CheckGood(); });
}

TEST(BadInput, RayCasterSettings)
{
  CasterFixture fx;
  vtkCurvedQuadraticRayCaster* rc = fx.Caster;
  struct Setting
  {
    const char* What;
    std::function<void()> Apply;
    std::vector<std::string> Words;
  };
  vtkNew<vtkCamera> atFocal;
  atFocal->SetFocalPoint(1, 2, 3);
  atFocal->SetPosition(1, 2, 3);
  vtkNew<vtkCamera> upAlongView;
  upAlongView->SetPosition(0, 0, 3);
  upAlongView->SetFocalPoint(0, 0, 0);
  upAlongView->SetViewUp(0, 0, 1);
  vtkNew<vtkCamera> nanCamera;
  nanCamera->SetPosition(kNaN, 0, 3);
  vtkNew<vtkCamera> zeroScale;
  zeroScale->DeepCopy(fx.Camera);
  zeroScale->ParallelProjectionOn();
  zeroScale->SetParallelScale(0.0);
  vtkNew<vtkVolumeProperty> noOpacity;
  noOpacity->DeepCopy(fx.Property);
  vtkNew<vtkPiecewiseFunction> emptyOpacity;
  noOpacity->SetScalarOpacity(emptyOpacity);
  vtkNew<vtkVolumeProperty> badUnit;
  badUnit->DeepCopy(fx.Property);
  badUnit->SetScalarOpacityUnitDistance(0.0);

  const std::vector<float> lengths(24 * 20, 10.0f);

  const Setting settings[] = {
    { "camera position at the focal point", [&] { rc->SetCamera(atFocal); }, { "focal point" } },
    { "view-up parallel to the view direction", [&] { rc->SetCamera(upAlongView); },
      { "view-up" } },
    { "a NaN camera position", [&] { rc->SetCamera(nanCamera); }, { "Camera", "not finite" } },
    { "a parallel scale of 0", [&] { rc->SetCamera(zeroScale); }, { "parallel scale" } },
    { "image width 0", [&] { rc->SetImageSize(0, 20); }, { "ImageSize 0 x 20" } },
    { "negative image height", [&] { rc->SetImageSize(24, -3); }, { "ImageSize 24 x -3" } },
    { "more pixels than MaximumNumberOfPixels",
      [&]
      {
        rc->SetMaximumNumberOfPixels(1000);
        rc->SetImageSize(40, 30);
      },
      { "ImageSize 40 x 30", "MaximumNumberOfPixels (1000" } },
    { "an image above the default cap (2^26 pixels)", [&] { rc->SetImageSize(8193, 8193); },
      { "MaximumNumberOfPixels (67108864" } },
    { "an opacity function without nodes", [&] { rc->SetVolumeProperty(noOpacity); },
      { "opacity" } },
    { "an opacity unit distance of 0", [&] { rc->SetVolumeProperty(badUnit); },
      { "unit distance" } },
    { "a tessellation level of 0 (paper method)",
      [&]
      {
        rc->SetMethodToPaper();
        rc->SetTessellationLevel(0);
      },
      { "TessellationLevel 0" } },
    { "a negative sample distance",
      [&]
      {
        rc->SetMethodToSampled();
        rc->SetSampleDistance(-1);
      },
      { "SampleDistance -1" } },
    { "a field tolerance below 1e-13", [&] { rc->SetFieldTolerance(1e-14); },
      { "FieldTolerance 1e-14" } },
    { "a maximum error above 0.1", [&] { rc->SetMaximumError(0.5); },
      { "MaximumError 0.5", "outside [1e-08, 0.1]" } },
    { "a negative integration tolerance", [&] { rc->SetIntegrationTolerance(-1e-4); },
      { "IntegrationTolerance -0.0001" } },
    { "a termination transmittance of 1", [&] { rc->SetTerminationTransmittance(1); },
      { "TerminationTransmittance 1" } },
    { "ray lengths for another image size", [&] { rc->SetRayLengths(lengths.data(), 12, 20); },
      { "RayLengths", "12 x 20", "ImageSize is 24 x 20" } },
    { "a negative ray length",
      [&]
      {
        std::vector<float> bad(lengths.begin(), lengths.end());
        bad[5 * 24 + 3] = -1;
        rc->SetRayLengths(bad.data(), 24, 20);
      },
      { "RayLengths", "ray (3, 5)", "-1" } },
    { "a NaN ray length",
      [&]
      {
        std::vector<float> bad(lengths.begin(), lengths.end());
        bad[0] = std::nanf("");
        rc->SetRayLengths(bad.data(), 24, 20);
      },
      { "RayLengths", "ray (0, 0)", "nan" } },
  };
  for (const Setting& s : settings)
  {
    s.Apply();
    ExpectBadThenGood<vtkCurvedQuadraticRayCaster>(
      rc, fx.Good, s.What, s.Words,
      [&]
      {
        fx.Restore();
        rc->SetMethodToExact();
        rc->SetTessellationLevel(20);
        rc->SetSampleDistance(0);
        rc->SetMaximumError(1e-3);
        rc->SetFieldTolerance(0);
        rc->SetIntegrationTolerance(0);
        rc->SetTerminationTransmittance(1e-6);
        rc->SetRayLengths(nullptr, 0, 0);
      },
      [&] { fx.CheckGood(); });
  }
}

/// A fresh copy of the paper's volume property (its own transfer functions).
vtkSmartPointer<vtkVolumeProperty> PaperProperty()
{
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
    vtkCurvedQuadraticPaperSource::TWISTED_CUBES, p);
  return p;
}

/// The paper's property with its RGB node 2 (at 0.3) set to (r, g, b).
vtkSmartPointer<vtkVolumeProperty> WithColorNode2(double r, double g, double b)
{
  auto p = PaperProperty();
  double node[6] = { 0.3, r, g, b, 0.5, 0.0 };
  p->GetRGBTransferFunction(0)->SetNodeValue(2, node);
  return p;
}

/// A one-channel property: gray ramp with node 1 at value `v`.
vtkSmartPointer<vtkVolumeProperty> WithGrayNode1(double v)
{
  auto p = PaperProperty();
  vtkNew<vtkPiecewiseFunction> gray;
  gray->AddPoint(0.0, 0.2);
  gray->AddPoint(0.3, v);
  gray->AddPoint(0.6, 1.0);
  p->SetColor(gray);
  return p;
}

/// The paper's colours with an opacity of these nodes (x, a).
vtkSmartPointer<vtkVolumeProperty> WithOpacity(const std::vector<std::array<double, 2>>& nodes)
{
  auto p = PaperProperty();
  vtkNew<vtkPiecewiseFunction> o;
  for (const auto& n : nodes)
  {
    o->AddPoint(n[0], n[1]);
  }
  p->SetScalarOpacity(o);
  return p;
}

// Every node of the transfer functions must be finite, colours within [0, 1];
// the error names the function, the node and the value. Without the checks
// these gave a transparent image and no error, and colours of 1e16 hung the
// integrator.
TEST(BadInput, RayCasterTransferFunctions)
{
  CasterFixture fx;
  vtkCurvedQuadraticRayCaster* rc = fx.Caster;
  struct Property
  {
    const char* What;
    vtkSmartPointer<vtkVolumeProperty> Value;
    std::vector<std::string> Words;
  };
  auto nanMidpoint = PaperProperty();
  nanMidpoint->GetScalarOpacity(0)->AddPoint(0.5, 0.3, kNaN, 0.0);
  auto infPosition = PaperProperty();
  infPosition->GetRGBTransferFunction(0)->AddRGBPoint(kInf, 1, 1, 1);
  auto nanPosition = PaperProperty();
  nanPosition->GetRGBTransferFunction(0)->AddRGBPoint(kNaN, 1, 1, 1);
  auto infUnit = PaperProperty();
  infUnit->SetScalarOpacityUnitDistance(kInf);
  const Property properties[] = {
    { "a NaN colour value", WithColorNode2(0.5, kNaN, 0.5),
      { "VolumeProperty: RGB node 2 has G = nan", "finite" } },
    { "an Inf colour value", WithColorNode2(kInf, 0.5, 0.5), { "RGB node 2 has R = inf" } },
    { "a colour of 255 (0..255 instead of fractions)", WithColorNode2(1, 255, 0),
      { "RGB node 2 has G = 255, outside [0, 1] (VTK colours are fractions)" } },
    { "a colour of 1e16", WithColorNode2(1e16, 0, 0), { "RGB node 2 has R = 1e+16", "[0, 1]" } },
    { "a negative colour", WithColorNode2(0, 0, -0.5), { "RGB node 2 has B = -0.5", "[0, 1]" } },
    { "an Inf colour node position", infPosition, { "RGB node 5 is at inf", "finite" } },
    { "a NaN colour node position", nanPosition, { "RGB node", "is at nan", "finite" } },
    { "a NaN gray value", WithGrayNode1(kNaN), { "gray node 1 has value = nan", "finite" } },
    { "a gray value of 2", WithGrayNode1(2.0), { "gray node 1 has value = 2", "[0, 1]" } },
    { "a NaN opacity", WithOpacity({ { 0.0, 0.0 }, { 0.3, kNaN }, { 1.0, 0.0 } }),
      { "scalar opacity node 1 has opacity = nan", "finite" } },
    { "an Inf opacity", WithOpacity({ { 0.0, 0.0 }, { 0.3, -kInf }, { 1.0, 0.0 } }),
      { "scalar opacity node 1 has opacity = -inf" } },
    { "a NaN opacity midpoint", nanMidpoint, { "scalar opacity node", "midpoint nan" } },
    { "opacity nodes at +-1e308", WithOpacity({ { -1e308, 0.0 }, { 1e308, 1.0 } }),
      { "scalar opacity node 0 at -1e+308", "scalar opacity node 1 at 1e+308", "too far apart" } },
    { "an Inf opacity unit distance", infUnit, { "unit distance (inf)" } },
  };
  for (const Property& p : properties)
  {
    rc->SetVolumeProperty(p.Value);
    ExpectBadThenGood<vtkCurvedQuadraticRayCaster>(
      rc, fx.Good, p.What, p.Words, [&] { fx.Restore(); }, [&] { fx.CheckGood(); });
  }
}

// Opacities far outside [0, 1] and nodes far apart (but with a finite
// distance) are usable: no error, and the image of the same function clamped
// to [0, 1] (a step at the crossing, a constant 0.5) by ordinary nodes.
TEST(BadInput, RayCasterExtremeOpacityNodes)
{
  CasterFixture fx;
  vtkCurvedQuadraticRayCaster* rc = fx.Caster;
  struct Pair
  {
    const char* What;
    vtkSmartPointer<vtkVolumeProperty> Extreme, Ordinary;
  };
  const Pair pairs[] = {
    { "opacity values -1e308 and 1e308", WithOpacity({ { 0.0, -1e308 }, { 1.0, 1e308 } }),
      WithOpacity({ { 0.0, 0.0 }, { 0.5, 0.0 }, { 0.5 + 1e-12, 1.0 }, { 1.0, 1.0 } }) },
    { "opacity values -1e308 and 1e308, a steep ramp",
      WithOpacity({ { 0.3, -1e308 }, { 0.31, 1e308 } }),
      WithOpacity({ { 0.0, 0.0 }, { 0.305, 0.0 }, { 0.305 + 1e-12, 1.0 }, { 1.0, 1.0 } }) },
    { "opacity nodes at +-1e307", WithOpacity({ { -1e307, 0.0 }, { 1e307, 1.0 } }),
      WithOpacity({ { 0.0, 0.5 }, { 1.0, 0.5 } }) },
  };
  for (const Pair& p : pairs)
  {
    SCOPED_TRACE(p.What);
    vtkNew<cqtest::MessageObserver> msg;
    msg->Watch(rc);
    rc->SetVolumeProperty(p.Ordinary);
    rc->Update();
    const cqtest::Image want = cqtest::Grab(rc);
    rc->SetVolumeProperty(p.Extreme);
    const auto t0 = Clock::now();
    rc->Update();
    EXPECT_LT(Seconds(t0), 5.0 * CQ_TIME_GUARD_SCALE);
    EXPECT_EQ(msg->Errors, 0) << msg->LastError;
    fx.CheckGood();
    const cqtest::Image got = cqtest::Grab(rc);
    ASSERT_EQ(got.RGBA.size(), want.RGBA.size());
    double diff = 0;
    for (size_t i = 0; i < got.RGBA.size(); ++i)
    {
      diff = std::max(diff, std::abs(got.RGBA[i] - want.RGBA[i]));
    }
    EXPECT_LT(diff, 1e-6) << "the image differs from that of the clamped function";
  }
}

// The conversion itself: an ordinary transfer function gives its nodes as they
// are; opacities outside [0, 1] are clamped, with a node where they cross 0
// and 1 (the same function the integrators clamp); a table Finalize refuses is
// an error with the reason.
TEST(BadInput, TransferFunctionConversion)
{
  const double range[2] = { 0.0, 1.0 };
  {
    auto p = PaperProperty();
    cq::TransferFunction tf;
    std::string error;
    ASSERT_TRUE(vtkCurvedQuadraticTransferFunction::Convert(p, range, 1.0, tf, error)) << error;
    vtkPiecewiseFunction* o = p->GetScalarOpacity(0);
    ASSERT_EQ(tf.OpacityX.size(), static_cast<size_t>(o->GetSize()));
    for (int k = 0; k < o->GetSize(); ++k)
    {
      double v[4];
      o->GetNodeValue(k, v);
      EXPECT_EQ(tf.OpacityX[k], v[0]);
      EXPECT_EQ(tf.Opacity[k], v[1]);
    }
    vtkColorTransferFunction* c = p->GetRGBTransferFunction(0);
    ASSERT_EQ(tf.ColorX.size(), static_cast<size_t>(c->GetSize()));
    for (int k = 0; k < c->GetSize(); ++k)
    {
      double v[6];
      c->GetNodeValue(k, v);
      EXPECT_EQ(tf.ColorX[k], v[0]);
      EXPECT_EQ(tf.R[k], v[1]);
      EXPECT_EQ(tf.G[k], v[2]);
      EXPECT_EQ(tf.B[k], v[3]);
    }
    EXPECT_TRUE(tf.IsFinalized());
  }
  {
    auto p = WithOpacity({ { 0.0, -1.0 }, { 0.6, 2.0 }, { 0.9, 0.5 } });
    cq::TransferFunction tf;
    std::string error;
    ASSERT_TRUE(vtkCurvedQuadraticTransferFunction::Convert(p, range, 1.0, tf, error)) << error;
    const std::vector<double> x = { 0.0, 0.2, 0.4, 0.6, 0.8, 0.9 };
    const std::vector<double> a = { 0.0, 0.0, 1.0, 1.0, 1.0, 0.5 };
    ASSERT_EQ(tf.OpacityX.size(), x.size());
    for (size_t k = 0; k < x.size(); ++k)
    {
      EXPECT_NEAR(tf.OpacityX[k], x[k], 1e-15) << k;
      EXPECT_EQ(tf.Opacity[k], a[k]) << k;
    }
    for (double f = -0.1; f < 1.1; f += 0.01)
    {
      const double unclamped = f < 0.6 ? -1.0 + 5.0 * f : 2.0 - 5.0 * (f - 0.6);
      const double want = std::min(1.0, std::max(0.0, f < 0 ? -1.0 : (f > 0.9 ? 0.5 : unclamped)));
      EXPECT_NEAR(tf.OpacityAt(f), want, 1e-12) << f;
    }
  }
  {
    cq::TransferFunction tf;
    tf.OpacityX = { 0.0, 1.0, 0.5 };
    tf.Opacity = { 0.0, 1.0, 0.0 };
    tf.ColorX = { 0.0 };
    tf.R = tf.G = tf.B = { 1.0 };
    std::string why;
    EXPECT_FALSE(tf.Finalize(&why));
    EXPECT_TRUE(cqtest::Contains(why, "opacity position 2 (0.5) is below the one before (1)"))
      << why;
    tf.OpacityX = { -1e308, 1e308 };
    tf.Opacity = { 0.0, 1.0 };
    EXPECT_FALSE(tf.Finalize(&why));
    EXPECT_TRUE(cqtest::Contains(why, "overflows")) << why;
  }
}

// The kernel's own check of the offsets (cq::BuildMesh, for every caller):
// two linear tetrahedra, then offsets that start late, run backwards, run past
// the connectivity or stop short of it.
TEST(BadInput, KernelMeshOffsets)
{
  const double points[] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1 };
  const int64_t conn[] = { 0, 1, 2, 3, 1, 2, 3, 4 };
  const cq::CellKind kinds[] = { cq::CellKind::LinearTet, cq::CellKind::LinearTet };
  const std::pair<std::array<int64_t, 3>, std::string> cases[] = {
    { { 0, 4, 8 }, "" },
    { { 1, 4, 8 }, "first offset is 1, not 0" },
    { { 0, 4, 2 }, "cell 1's offsets run backwards (offset 2 after 4)" },
    { { 0, 9, 8 }, "cell 0 ends at offset 9, past the end of its 8 point ids" },
    { { 0, 4, 7 }, "last offset is 7, but it holds 8 point ids" },
  };
  for (const auto& c : cases)
  {
    cq::MeshInput in;
    in.Points = points;
    in.NumPoints = 5;
    in.CellKinds = kinds;
    in.NumCells = 2;
    in.Offsets = c.first.data();
    in.Connectivity = conn;
    in.ConnectivitySize = 8;
    cq::Mesh mesh;
    const cq::MeshReport rep = cq::BuildMesh(in, cq::MeshOptions(), mesh);
    if (c.second.empty())
    {
      EXPECT_TRUE(rep.Ok) << rep.Error;
      EXPECT_EQ(mesh.NumElements(), 2);
      continue;
    }
    EXPECT_FALSE(rep.Ok) << c.second;
    EXPECT_TRUE(cqtest::Contains(rep.Error, c.second)) << rep.Error;
    EXPECT_EQ(mesh.NumElements(), 0);
  }
}

//------------------------------------------------------------------------------
// vtkCurvedQuadraticCutter
//------------------------------------------------------------------------------
struct CutterFixture
{
  vtkSmartPointer<vtkUnstructuredGrid> Good = GoodGrid();
  vtkNew<vtkCurvedQuadraticCutter> Cutter;

  vtkAlgorithm* Filter() { return this->Cutter; }
  CutterFixture() { this->Restore(); }
  void Restore()
  {
    vtkCurvedQuadraticCutter* c = this->Cutter;
    c->SetInputData(this->Good);
    c->SetOrigin(-0.3, -0.3, 0.1);
    c->SetPoint1(0.3, -0.3, 0.1);
    c->SetPoint2(-0.3, 0.3, 0.1);
    c->SetResolution(33, 33);
    c->SetMaximumNumberOfSamples(vtkIdType(1) << 26);
    c->ClearArrayNames();
  }
  void CheckGood()
  {
    vtkImageData* out = this->Cutter->GetOutput();
    ASSERT_EQ(out->GetNumberOfPoints(), 33 * 33);
    vtkDataArray* f = out->GetPointData()->GetArray("f");
    vtkDataArray* mask = out->GetPointData()->GetArray("vtkValidPointMask");
    ASSERT_NE(f, nullptr);
    ASSERT_NE(mask, nullptr);
    // The rectangle lies inside the mesh: every sample is valid and finite.
    for (vtkIdType i = 0; i < out->GetNumberOfPoints(); ++i)
    {
      ASSERT_EQ(mask->GetComponent(i, 0), 1) << i;
      ASSERT_TRUE(std::isfinite(f->GetComponent(i, 0))) << i;
    }
  }
  void Expect(
    vtkUnstructuredGrid* bad, const std::string& what, const std::vector<std::string>& words)
  {
    ExpectBadThenGood<vtkCurvedQuadraticCutter>(
      this->Cutter, bad, what, words, [this] { this->Restore(); }, [this] { this->CheckGood(); });
  }
};

TEST(BadInput, CutterMeshAndField)
{
  CutterFixture fx;
  RunMeshCases(fx, true, 2.0);
  // A NaN in an array nobody asked for is no error: the arrays are restricted.
  {
    auto marked = CopyOf(fx.Good);
    marked->GetCellData()->GetArray("g")->SetComponent(5, 0, kNaN);
    fx.Cutter->SetInputData(marked);
    fx.Cutter->AddArrayName("f");
    vtkNew<cqtest::MessageObserver> msg;
    msg->Watch(fx.Cutter);
    fx.Cutter->Update();
    EXPECT_EQ(msg->Errors, 0) << msg->LastError;
    EXPECT_EQ(fx.Cutter->GetOutput()->GetPointData()->GetArray("g"), nullptr);
    fx.Restore();
  }
}

// With SkipUnsupportedCells on, the cells around the bad offsets would be
// skipped as unsupported and cell 18 read 2^40 ids past the end of the
// connectivity: the offsets must be refused before any cell is read.
TEST(BadInput, OffsetsWithSkippedCells)
{
  CasterFixture caster;
  caster.Caster->SkipUnsupportedCellsOn();
  caster.Caster->Update();
  caster.CheckGood();
  CutterFixture cutter;
  cutter.Cutter->SkipUnsupportedCellsOn();
  cutter.Cutter->Update();
  cutter.CheckGood();
  for (const char* c : { "past the end", "out of order" })
  {
    auto bad = CopyOf(caster.Good);
    if (c[0] == 'p')
    {
      OffsetPastTheEnd(bad);
    }
    else
    {
      SetOffsets(bad, { { 18, 160 } });
    }
    const std::string words =
      c[0] == 'p' ? kPastTheEndError : "cell 17's offsets run backwards (offset 160 after 170)";
    caster.Expect(bad, std::string("offsets ") + c + ", SkipUnsupportedCells on", { words });
    cutter.Expect(bad, std::string("offsets ") + c + ", SkipUnsupportedCells on", { words });
  }
}

// Arrays the cut cannot hold are left out with a warning that names them: an
// unnamed point array, and a cell array named like a point array (the output
// holds point arrays by name). The cut itself succeeds.
TEST(BadInput, CutterNamesTheArraysItLeavesOut)
{
  CutterFixture fx;
  auto grid = CopyOf(fx.Good);
  vtkNew<vtkDoubleArray> unnamed;
  unnamed->SetNumberOfTuples(grid->GetNumberOfPoints());
  unnamed->Fill(1.0);
  grid->GetPointData()->AddArray(unnamed);
  vtkNew<vtkDoubleArray> twin;
  twin->SetName("f");
  twin->SetNumberOfTuples(grid->GetNumberOfCells());
  twin->Fill(2.0);
  grid->GetCellData()->AddArray(twin);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(fx.Cutter);
  fx.Cutter->SetInputData(grid);
  fx.Cutter->Update();
  EXPECT_EQ(msg->Errors, 0) << msg->LastError;
  EXPECT_EQ(msg->Warnings, 2) << msg->LastWarning;
  EXPECT_TRUE(cqtest::Contains(msg->LastWarning, "cell array 'f'")) << msg->LastWarning;
  fx.CheckGood();
  vtkDataArray* f = fx.Cutter->GetOutput()->GetPointData()->GetArray("f");
  ASSERT_NE(f, nullptr);
  EXPECT_NE(f->GetRange()[1], 2.0) << "the cell array replaced the point array";
}

TEST(BadInput, CutterArraysAndRectangle)
{
  CutterFixture fx;
  vtkCurvedQuadraticCutter* c = fx.Cutter;
  auto withArrays = CopyOf(fx.Good);
  vtkNew<vtkStringArray> labels;
  labels->SetName("labels");
  labels->SetNumberOfValues(withArrays->GetNumberOfPoints());
  withArrays->GetPointData()->AddArray(labels);
  vtkNew<vtkDoubleArray> empty;
  empty->SetName("nothing");
  withArrays->GetPointData()->AddArray(empty);

  struct Setting
  {
    const char* What;
    std::function<void()> Apply;
    std::vector<std::string> Words;
  };
  const Setting settings[] = {
    { "a missing array", [&] { c->AddArrayName("no-such-array"); }, { "'no-such-array'" } },
    { "a string array", [&] { c->AddArrayName("labels"); }, { "'labels'", "numeric" } },
    { "an empty array", [&] { c->AddArrayName("nothing"); }, { "'nothing'", "0 tuples" } },
    { "Point1 at the origin", [&] { c->SetPoint1(-0.3, -0.3, 0.1); }, { "Degenerate rectangle" } },
    { "collinear rectangle points", [&] { c->SetPoint2(1.5, -0.3, 0.1); },
      { "Degenerate rectangle" } },
    { "non-orthogonal axes", [&] { c->SetPoint2(0.0, 0.3, 0.1); }, { "not orthogonal" } },
    { "a NaN corner", [&] { c->SetPoint2(-0.3, kNaN, 0.1); }, { "Degenerate rectangle" } },
    { "a resolution of 1", [&] { c->SetResolution(1, 33); }, { "Resolution 1 x 33" } },
    { "more samples than MaximumNumberOfSamples",
      [&]
      {
        c->SetMaximumNumberOfSamples(100);
        c->SetResolution(11, 11);
      },
      { "MaximumNumberOfSamples (100)" } },
    { "a zero plane normal",
      [&]
      {
        vtkNew<vtkPlane> plane;
        plane->SetNormal(0, 0, 0);
        c->SetPlane(plane);
      },
      { "normal" } },
  };
  for (const Setting& s : settings)
  {
    s.Apply();
    ExpectBadThenGood<vtkCurvedQuadraticCutter>(
      c, withArrays, s.What, s.Words,
      [&]
      {
        fx.Restore();
        c->SetInputData(withArrays);
      },
      [&] { fx.CheckGood(); });
  }
}
} // namespace

//------------------------------------------------------------------------------
// vtkCurvedQuadraticPaperSource: a non-finite twist or curvature is an error
// naming it (not NaN points for the filters downstream to find); the source
// works again with a finite value.
//------------------------------------------------------------------------------
TEST(BadInput, PaperSourceSettings)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(src);
  vtkNew<cqtest::MessageObserver> executive;
  executive->Watch(src->GetExecutive());
  for (int scene : { vtkCurvedQuadraticPaperSource::TWISTED_CUBES,
         vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON })
  {
    src->SetScene(scene);
    for (int which = 0; which < 2; ++which)
    {
      msg->Clear();
      (which == 0 ? src->SetTwistAngle(kNaN) : src->SetCurvature(HUGE_VAL));
      src->Update();
      EXPECT_GE(msg->Errors, 1) << scene << " " << which;
      EXPECT_TRUE(
        cqtest::Contains(msg->LastError, which == 0 ? "TwistAngle (nan)" : "Curvature (inf)"))
        << msg->LastError;
      EXPECT_EQ(src->GetOutput()->GetNumberOfCells(), 0);
      msg->Clear();
      src->SetTwistAngle(M_PI / 2);
      src->SetCurvature(0.12);
      src->Update();
      EXPECT_EQ(msg->Errors, 0) << msg->LastError;
      EXPECT_GT(src->GetOutput()->GetNumberOfCells(), 0);
    }
  }
  // The resolution is clamped to 128 (10.5 M tetrahedra), as documented.
  src->SetResolution(100000);
  EXPECT_EQ(src->GetResolution(), 128);
}
