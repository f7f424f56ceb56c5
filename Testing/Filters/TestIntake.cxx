// SPDX-License-Identifier: BSD-3-Clause
// Mesh intake: vtkUnstructuredGrid -> element table and face adjacency, on the
// paper's scenes, constructed bad input and the real files in ../shared/data.
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkCellArray.h"
#include "vtkCellType.h"
#include "vtkDoubleArray.h"
#include "vtkIdList.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkQuadraticTetra.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace
{
vtkSmartPointer<vtkUnstructuredGrid> PaperMesh(
  int scene, int cellType = VTK_QUADRATIC_TETRA, int resolution = 4)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetScene(scene);
  src->SetOutputCellType(cellType);
  src->SetResolution(resolution);
  src->Update();
  vtkSmartPointer<vtkUnstructuredGrid> g = src->GetOutput();
  return g;
}

struct Loaded
{
  bool Ok;
  std::string Error;
  std::vector<std::string> Warnings;
  cq::MeshReport Report;
};

Loaded Load(vtkCurvedQuadraticIntake& intake, vtkUnstructuredGrid* g, bool skipUnsupported = false,
  bool skipInvalid = false)
{
  cq::MeshOptions opt;
  opt.SkipUnsupportedCells = skipUnsupported;
  opt.SkipInvalidCells = skipInvalid;
  Loaded l;
  l.Ok = intake.UpdateMesh(g, opt, l.Error, l.Warnings);
  l.Report = intake.GetReport();
  return l;
}

using cqtest::Contains;
} // namespace

TEST(Intake, TwistedCubesCountsAndAdjacency)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  ASSERT_EQ(g->GetNumberOfCells(), 320);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, g);
  ASSERT_TRUE(l.Ok) << l.Error;
  const cq::Mesh& m = intake.GetMesh();
  EXPECT_EQ(m.NumElements(), 320);
  // 6 sides x 16 squares x 2 triangles on the boundary; every other face shared.
  EXPECT_EQ(l.Report.NumBoundaryFaces, 192);
  EXPECT_EQ(l.Report.NumFaces, (4 * 320 + 192) / 2);
  EXPECT_EQ(l.Report.NumNonConformingFaces, 0);
  EXPECT_GT(l.Report.NumCurved, 0);
  EXPECT_EQ(l.Report.NumCurved + l.Report.NumLinearEdge, 320);
  EXPECT_TRUE(l.Warnings.empty());

  // Both sides of an interior face see the same surface: the other element's
  // own face patch, corner-matched, equals the owner's patch bit for bit.
  // Every element side lies on exactly one face.
  std::vector<int> sideUses(static_cast<size_t>(4 * m.NumElements()), 0);
  int shared = 0;
  for (int64_t f = 0; f < m.NumFaces(); ++f)
  {
    const cq::FaceSide o = m.FaceOwner[f];
    const cq::FaceSide t = m.FaceOther[f];
    ++sideUses[4 * o.Element + o.LocalFace];
    if (t.Element < 0)
    {
      continue;
    }
    ++shared;
    ++sideUses[4 * t.Element + t.LocalFace];
    const cq::BezierTri a = m.FacePatch(f);
    const cq::BezierTri b = cq::FaceOf(m.Element(t.Element), t.LocalFace);
    for (int k = 0; k < 3; ++k)
    {
      const int kb = m.OtherCorner[3 * f + k];
      ASSERT_GE(kb, 0);
      const int ka1 = (k + 1) % 3;
      const int kb1 = m.OtherCorner[3 * f + ka1];
      EXPECT_EQ(a.P[k].x, b.P[kb].x);
      EXPECT_EQ(a.P[k].y, b.P[kb].y);
      EXPECT_EQ(a.P[k].z, b.P[kb].z);
      // Edge slot between corners k, k+1 of a is, in b, between kb, kb1.
      const int edgeB = (kb1 == (kb + 1) % 3) ? kb : kb1;
      EXPECT_EQ(a.P[3 + k].x, b.P[3 + edgeB].x);
      EXPECT_EQ(a.P[3 + k].y, b.P[3 + edgeB].y);
      EXPECT_EQ(a.P[3 + k].z, b.P[3 + edgeB].z);
    }
    // Opposite orientations: the other side is inward for the owner's patch.
    const cq::Vec3 na = cq::Cross(a.P[1] - a.P[0], a.P[2] - a.P[0]);
    const cq::Vec3 nb = cq::Cross(b.P[1] - b.P[0], b.P[2] - b.P[0]);
    EXPECT_LT(cq::Dot(na, nb), 0);
  }
  EXPECT_EQ(shared, (4 * 320 - 192) / 2);
  EXPECT_EQ(std::count(sideUses.begin(), sideUses.end(), 1), 4 * 320);
}

namespace
{
/// Element e's control points converted from the grid's own points, cell by
/// cell, as the intake did before it shared them between elements.
cq::BezierTet ConvertedFromGrid(vtkUnstructuredGrid* g, const cq::Mesh& m, int64_t e)
{
  vtkCell* cell = g->GetCell(m.CellIds[e]);
  const int np = static_cast<int>(cell->GetNumberOfPoints());
  cq::Vec3 p[10];
  for (int k = 0; k < np; ++k)
  {
    double x[3];
    g->GetPoint(cell->GetPointId(k), x);
    p[k] = cq::Vec3(x[0] - m.Origin.x, x[1] - m.Origin.y, x[2] - m.Origin.z);
  }
  if (np == 4)
  {
    return cq::LinearTetToBezier(p);
  }
  if (cell->GetCellType() == VTK_BEZIER_TETRAHEDRON)
  {
    cq::BezierTet t;
    std::copy(p, p + 10, t.P);
    return t;
  }
  return cq::LagrangeToBezier(p);
}

void ExpectControlAsConverted(vtkUnstructuredGrid* g, const cq::Mesh& m)
{
  for (int64_t e = 0; e < m.NumElements(); ++e)
  {
    const cq::BezierTet want = ConvertedFromGrid(g, m, e);
    const cq::BezierTet got = m.Element(e);
    ASSERT_EQ(std::memcmp(want.P, got.P, sizeof(want.P)), 0) << "element " << e;
    for (int k = 0; k < 10; ++k)
    {
      const cq::Vec3 c = m.Control[10 * e + k];
      ASSERT_EQ(std::memcmp(&c, &want.P[k], sizeof(c)), 0) << "element " << e << " point " << k;
    }
  }
  size_t n = 0;
  for (const cq::Vec3& c : m.Control)
  {
    (void)c;
    ++n;
  }
  EXPECT_EQ(n, 10 * static_cast<size_t>(m.NumElements()));
}
} // namespace

TEST(Intake, SharedControlPointsAreEachElementsOwn)
{
  // Conforming quadratic, Lagrange and Bezier meshes share every node's point.
  for (int type : { VTK_QUADRATIC_TETRA, VTK_LAGRANGE_TETRAHEDRON, VTK_BEZIER_TETRAHEDRON })
  {
    auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, type);
    vtkCurvedQuadraticIntake intake;
    ASSERT_TRUE(Load(intake, g).Ok);
    ExpectControlAsConverted(g, intake.GetMesh());
    EXPECT_TRUE(intake.GetMesh().OwnElements.empty());
    EXPECT_LE(intake.GetMesh().MemoryBytes(), 350u * 320);
  }
  // A node that is a corner of one element and an edge node of another, and
  // a linear tet on a curved one's face (non-conforming): cell 0 again, far
  // away, and a linear tet on its face (0, 1, 2) whose fourth corner is its
  // edge node (2, 3). That node's point is the linear tet's (written first);
  // the quadratic cell keeps its own.
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  vtkNew<vtkUnstructuredGrid> mixed;
  vtkNew<vtkPoints> pts;
  pts->DeepCopy(g->GetPoints());
  vtkCell* first = g->GetCell(0);
  const vtkIdType base = pts->GetNumberOfPoints();
  for (int k = 0; k < 10; ++k)
  {
    double x[3];
    g->GetPoint(first->GetPointId(k), x);
    pts->InsertNextPoint(x[0] + 10, x[1], x[2]);
  }
  mixed->SetPoints(pts);
  mixed->Allocate(g->GetNumberOfCells() + 2);
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    vtkCell* cell = g->GetCell(c);
    mixed->InsertNextCell(cell->GetCellType(), cell->GetPointIds());
  }
  vtkIdType linear[4] = { base, base + 1, base + 2, base + 9 };
  mixed->InsertNextCell(VTK_TETRA, 4, linear);
  vtkIdType quad[10];
  for (int k = 0; k < 10; ++k)
  {
    quad[k] = base + k;
  }
  mixed->InsertNextCell(VTK_QUADRATIC_TETRA, 10, quad);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, mixed);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 322);
  EXPECT_EQ(l.Report.NumNonConformingFaces, 1);
  const cq::Mesh& m = intake.GetMesh();
  ASSERT_EQ(m.OwnElements.size(), 1u);
  EXPECT_EQ(m.OwnElements[0], 321);
  ExpectControlAsConverted(mixed, m);
}

TEST(Intake, Figure7IsOneCurvedElement)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, g);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 1);
  EXPECT_EQ(l.Report.NumCurved, 1);
  EXPECT_EQ(l.Report.NumBoundaryFaces, 4);
  const cq::Mesh& m = intake.GetMesh();
  for (int f = 0; f < 4; ++f)
  {
    EXPECT_FALSE(m.IsFaceAffine(0, f));
  }
  // Field: nodal corner 0, edge 0.5 -> Bezier 0 and 1 (the paper's coefficients).
  std::string err;
  ASSERT_TRUE(intake.UpdateField(
    g->GetPointData()->GetScalars(), false, vtkCurvedQuadraticIntake::MAGNITUDE, 0, err))
    << err;
  const std::vector<double>& c = intake.GetField();
  for (int k = 0; k < 4; ++k)
  {
    EXPECT_EQ(c[k], 0.0);
  }
  for (int k = 4; k < 10; ++k)
  {
    EXPECT_EQ(c[k], 1.0);
  }
}

TEST(Intake, LagrangeAndBezierCellTypesGiveTheSameElements)
{
  vtkCurvedQuadraticIntake i24, i71, i78;
  auto g24 = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, VTK_QUADRATIC_TETRA);
  auto g71 = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, VTK_LAGRANGE_TETRAHEDRON);
  auto g78 = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, VTK_BEZIER_TETRAHEDRON);
  ASSERT_TRUE(Load(i24, g24).Ok);
  ASSERT_TRUE(Load(i71, g71).Ok);
  ASSERT_TRUE(Load(i78, g78).Ok);
  std::string err;
  ASSERT_TRUE(i24.UpdateField(g24->GetPointData()->GetScalars(), false, 0, 0, err)) << err;
  ASSERT_TRUE(i71.UpdateField(g71->GetPointData()->GetScalars(), false, 0, 0, err)) << err;
  ASSERT_TRUE(i78.UpdateField(g78->GetPointData()->GetScalars(), false, 0, 0, err)) << err;
  const cq::Mesh& a = i24.GetMesh();
  const cq::Mesh& b = i71.GetMesh();
  const cq::Mesh& c = i78.GetMesh();
  ASSERT_EQ(a.Control.size(), c.Control.size());
  double maxGeom = 0, maxField = 0;
  for (size_t k = 0; k < a.Control.size(); ++k)
  {
    EXPECT_EQ(a.Control[k].x, b.Control[k].x);
    maxGeom = std::max(maxGeom, cq::Norm(a.Control[k] - c.Control[k]));
  }
  for (size_t k = 0; k < i24.GetField().size(); ++k)
  {
    maxField = std::max(maxField, std::abs(i24.GetField()[k] - i78.GetField()[k]));
  }
  // The Bezier file went through one extra conversion in double precision.
  EXPECT_LT(maxGeom, 1e-15);
  EXPECT_LT(maxField, 1e-15);
}

TEST(Intake, CachesUntilTheMeshChanges)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  vtkCurvedQuadraticIntake intake;
  cq::MeshOptions opt;
  std::string err;
  std::vector<std::string> warn;
  bool rebuilt = false;
  ASSERT_TRUE(intake.UpdateMesh(g, opt, err, warn, &rebuilt));
  EXPECT_TRUE(rebuilt);
  ASSERT_TRUE(intake.UpdateMesh(g, opt, err, warn, &rebuilt));
  EXPECT_FALSE(rebuilt);
  // A field change leaves the mesh alone.
  g->GetPointData()->GetScalars()->Modified();
  ASSERT_TRUE(intake.UpdateMesh(g, opt, err, warn, &rebuilt));
  EXPECT_FALSE(rebuilt);
  // Moving a point rebuilds.
  double p[3];
  g->GetPoints()->GetPoint(0, p);
  p[0] += 1e-3;
  g->GetPoints()->SetPoint(0, p);
  g->GetPoints()->Modified();
  ASSERT_TRUE(intake.UpdateMesh(g, opt, err, warn, &rebuilt));
  EXPECT_TRUE(rebuilt);
  // So does a changed option.
  opt.SkipInvalidCells = true;
  ASSERT_TRUE(intake.UpdateMesh(g, opt, err, warn, &rebuilt));
  EXPECT_TRUE(rebuilt);
}

// A BuildContext runs the per-element pass in chunks out of order (as threads
// would): the same tables as the serial build. Cancelled: false, "cancelled",
// nothing cached (the next call builds), no tables left.
TEST(Intake, BuildContextChunksAndCancel)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  cq::MeshOptions opt;
  std::string err;
  std::vector<std::string> warn;
  vtkCurvedQuadraticIntake serial, chunked;
  ASSERT_TRUE(serial.UpdateMesh(g, opt, err, warn)) << err;
  cq::BuildContext ctx;
  int loops = 0, reports = 0;
  ctx.For = [&](int64_t n, const cq::BuildContext::Body& body, double lo, double hi)
  {
    ++loops;
    EXPECT_LE(lo, hi);
    for (int64_t b = ((n - 1) / 7) * 7; b >= 0; b -= 7) // backwards, 7 at a time
    {
      body(b, std::min<int64_t>(n, b + 7));
    }
    return true;
  };
  ctx.Report = [&](double) { return ++reports > 0; };
  bool rebuilt = false;
  ASSERT_TRUE(chunked.UpdateMesh(g, opt, err, warn, &rebuilt, &ctx)) << err;
  EXPECT_TRUE(rebuilt);
  // Conversion, the check of the shared control points, face matching.
  EXPECT_EQ(loops, 3);
  EXPECT_GE(reports, 3);
  const cq::Mesh& a = serial.GetMesh();
  const cq::Mesh& b = chunked.GetMesh();
  ASSERT_EQ(a.NumElements(), b.NumElements());
  EXPECT_EQ(a.CellIds, b.CellIds);
  EXPECT_EQ(a.Flags, b.Flags);
  EXPECT_EQ(a.NodeIds, b.NodeIds);
  EXPECT_EQ(a.OwnElements, b.OwnElements);
  ASSERT_EQ(a.NumFaces(), b.NumFaces());
  for (int64_t f = 0; f < a.NumFaces(); ++f)
  {
    EXPECT_EQ(a.FaceOwner[f].Element, b.FaceOwner[f].Element);
    EXPECT_EQ(a.FaceOwner[f].LocalFace, b.FaceOwner[f].LocalFace);
    EXPECT_EQ(a.FaceOther[f].Element, b.FaceOther[f].Element);
    EXPECT_EQ(a.FaceOther[f].LocalFace, b.FaceOther[f].LocalFace);
  }
  EXPECT_EQ(a.OtherCorner, b.OtherCorner);
  // Bit for bit (memcmp is undefined for the null data() of an empty table).
  auto sameBits = [](const std::vector<cq::Vec3>& x, const std::vector<cq::Vec3>& y)
  {
    return x.size() == y.size() &&
      (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(cq::Vec3)) == 0);
  };
  EXPECT_TRUE(sameBits(a.NodeControl, b.NodeControl));
  EXPECT_TRUE(sameBits(a.OwnControl, b.OwnControl));

  for (int at : { 1, 4, 1000 })
  {
    vtkCurvedQuadraticIntake cancelled;
    int calls = 0;
    cq::BuildContext stop;
    stop.Report = [&](double) { return ++calls < at; };
    stop.For = [&](int64_t n, const cq::BuildContext::Body& body, double, double)
    {
      body(0, n);
      return ++calls < at;
    };
    const bool ok = cancelled.UpdateMesh(g, opt, err, warn, &rebuilt, &stop);
    if (calls >= at)
    {
      EXPECT_FALSE(ok) << at;
      EXPECT_EQ(err, "cancelled") << at;
      EXPECT_EQ(cancelled.GetMesh().NumElements(), 0) << at;
    }
    else
    {
      EXPECT_TRUE(ok) << at; // finished before the at-th check
    }
    ASSERT_TRUE(cancelled.UpdateMesh(g, opt, err, warn, &rebuilt)) << err;
    EXPECT_EQ(rebuilt, calls >= at) << at;
    EXPECT_EQ(cancelled.GetMesh().NumElements(), 320);
  }
}

TEST(Intake, FarFromTheOriginKeepsLocalPrecision)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  vtkCurvedQuadraticIntake near;
  ASSERT_TRUE(Load(near, g).Ok);
  for (double offset : { 1e6, 1e9 })
  {
    vtkNew<vtkUnstructuredGrid> far;
    far->DeepCopy(g);
    for (vtkIdType i = 0; i < far->GetNumberOfPoints(); ++i)
    {
      double p[3];
      far->GetPoints()->GetPoint(i, p);
      p[0] += offset;
      p[1] -= offset;
      p[2] += 0.5 * offset;
      far->GetPoints()->SetPoint(i, p);
    }
    vtkCurvedQuadraticIntake fi;
    const Loaded l = Load(fi, far);
    ASSERT_TRUE(l.Ok) << l.Error;
    EXPECT_EQ(l.Report.NumElements, 320);
    EXPECT_NEAR(fi.GetMesh().Origin.x, offset, 1e-6 * offset);
    // Local coordinates lose only the rounding of the input coordinates
    // themselves (|offset| * 2^-53 per point), nothing from the kernel.
    double maxErr = 0;
    for (size_t k = 0; k < near.GetMesh().Control.size(); ++k)
    {
      maxErr = std::max(maxErr, cq::Norm(near.GetMesh().Control[k] - fi.GetMesh().Control[k]));
    }
    EXPECT_LT(maxErr, 8 * offset * std::numeric_limits<double>::epsilon());
  }
}

TEST(Intake, LowerDimensionalCellsAreLeftOutWithOneWarning)
{
  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  vtkNew<vtkUnstructuredGrid> mixed;
  mixed->DeepCopy(g);
  const vtkIdType tri[3] = { 0, 1, 2 };
  const vtkIdType edge[2] = { 0, 1 };
  const vtkIdType vert[1] = { 3 };
  for (int k = 0; k < 5; ++k)
  {
    mixed->InsertNextCell(VTK_TRIANGLE, 3, tri);
  }
  mixed->InsertNextCell(VTK_LINE, 2, edge);
  mixed->InsertNextCell(VTK_VERTEX, 1, vert);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, mixed);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 320);
  EXPECT_EQ(l.Report.NumLowerDimensional, 7);
  ASSERT_EQ(l.Warnings.size(), 1u);
  EXPECT_TRUE(Contains(l.Warnings[0], "7 lower-dimensional")) << l.Warnings[0];
}

TEST(Intake, BadInputIsNamed)
{
  vtkCurvedQuadraticIntake intake;
  // Empty, and points without cells.
  vtkNew<vtkUnstructuredGrid> empty;
  Loaded l = Load(intake, empty);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "empty")) << l.Error;
  vtkNew<vtkUnstructuredGrid> pointsOnly;
  vtkNew<vtkPoints> pts;
  pts->InsertNextPoint(0, 0, 0);
  pts->InsertNextPoint(1, 0, 0);
  pointsOnly->SetPoints(pts);
  l = Load(intake, pointsOnly);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "2 points but no cells")) << l.Error;

  // Only lower-dimensional cells.
  vtkNew<vtkUnstructuredGrid> flat;
  flat->SetPoints(pts);
  const vtkIdType e[2] = { 0, 1 };
  flat->InsertNextCell(VTK_LINE, 2, e);
  l = Load(intake, flat);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "no tetrahedra")) << l.Error;

  auto g = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES);
  // NaN coordinate: named by point id.
  {
    vtkNew<vtkUnstructuredGrid> bad;
    bad->DeepCopy(g);
    bad->GetPoints()->SetPoint(17, std::nan(""), 0, 0);
    l = Load(intake, bad);
    EXPECT_FALSE(l.Ok);
    EXPECT_TRUE(Contains(l.Error, "point 17")) << l.Error;
    EXPECT_TRUE(Contains(l.Error, "non-finite")) << l.Error;
  }
  // Inf in the field: named by point id.
  {
    vtkNew<vtkUnstructuredGrid> bad;
    bad->DeepCopy(g);
    vtkDataArray* f = bad->GetPointData()->GetScalars();
    f->SetComponent(23, 0, std::numeric_limits<double>::infinity());
    vtkCurvedQuadraticIntake fi;
    ASSERT_TRUE(Load(fi, bad).Ok);
    std::string err;
    EXPECT_FALSE(fi.UpdateField(f, false, 0, 0, err));
    EXPECT_TRUE(Contains(err, "point 23")) << err;
    EXPECT_TRUE(Contains(err, "'f'")) << err;
  }
  // An inverted element (two corners swapped): named by cell id.
  {
    vtkNew<vtkUnstructuredGrid> bad;
    bad->DeepCopy(g);
    cqtest::InvertCell(bad, 41);
    l = Load(intake, bad);
    EXPECT_FALSE(l.Ok);
    EXPECT_TRUE(Contains(l.Error, "1 inverted or folded")) << l.Error;
    EXPECT_TRUE(Contains(l.Error, "41")) << l.Error;
    // Skipping is the user's choice: then one warning and 319 elements.
    l = Load(intake, bad, false, true);
    ASSERT_TRUE(l.Ok) << l.Error;
    EXPECT_EQ(l.Report.NumElements, 319);
    ASSERT_EQ(l.Warnings.size(), 1u);
    EXPECT_TRUE(Contains(l.Warnings[0], "41")) << l.Warnings[0];
  }
  // A third-order Lagrange tetrahedron (20 points).
  {
    vtkNew<vtkUnstructuredGrid> cubic;
    vtkNew<vtkPoints> p20;
    vtkIdType ids[20];
    for (int k = 0; k < 20; ++k)
    {
      p20->InsertNextPoint(k % 3, (k / 3) % 3, k / 9);
      ids[k] = k;
    }
    cubic->SetPoints(p20);
    cubic->InsertNextCell(VTK_LAGRANGE_TETRAHEDRON, 20, ids);
    l = Load(intake, cubic);
    EXPECT_FALSE(l.Ok);
    EXPECT_TRUE(Contains(l.Error, "VTK_LAGRANGE_TETRAHEDRON")) << l.Error;
    EXPECT_TRUE(Contains(l.Error, "20 points")) << l.Error;
  }
  // Rational Bezier weights other than 1.
  {
    auto b = PaperMesh(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, VTK_BEZIER_TETRAHEDRON);
    vtkNew<vtkUnstructuredGrid> bad;
    bad->DeepCopy(b);
    vtkNew<vtkDoubleArray> w;
    w->SetName("RationalWeights");
    w->SetNumberOfTuples(bad->GetNumberOfPoints());
    w->Fill(1.0);
    w->SetValue(5, 2.0);
    bad->GetPointData()->SetRationalWeights(w);
    l = Load(intake, bad);
    EXPECT_FALSE(l.Ok);
    EXPECT_TRUE(Contains(l.Error, "rational weight")) << l.Error;
    // All weights 1 is an ordinary polynomial Bezier mesh. The same intake sees
    // the edit (GetMeshMTime does not cover point data: the weights array's
    // MTime is part of the cache key), and a weight put back to 2 again.
    w->SetValue(5, 1.0);
    w->Modified();
    l = Load(intake, bad);
    EXPECT_TRUE(l.Ok) << l.Error;
    w->SetValue(7, 2.0);
    w->Modified();
    EXPECT_FALSE(Load(intake, bad).Ok);
    vtkNew<vtkDoubleArray> ones; // a new array replacing the old one
    ones->SetName("RationalWeights");
    ones->SetNumberOfTuples(bad->GetNumberOfPoints());
    ones->Fill(1.0);
    bad->GetPointData()->SetRationalWeights(ones);
    EXPECT_TRUE(Load(intake, bad).Ok);
  }
  // A hexahedron among the tetrahedra: refused with type and count.
  {
    vtkNew<vtkUnstructuredGrid> mixed;
    mixed->DeepCopy(g);
    const vtkIdType hex[8] = { 0, 1, 2, 3, 4, 5, 6, 7 };
    mixed->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
    mixed->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
    l = Load(intake, mixed);
    EXPECT_FALSE(l.Ok);
    EXPECT_TRUE(Contains(l.Error, "2 VTK_HEXAHEDRON (12)")) << l.Error;
    l = Load(intake, mixed, true);
    ASSERT_TRUE(l.Ok) << l.Error;
    EXPECT_EQ(l.Report.NumElements, 320);
  }
  // The intake recovers on the next good mesh.
  l = Load(intake, g);
  EXPECT_TRUE(l.Ok) << l.Error;
}

TEST(Intake, RealFileBall)
{
  const std::string path = cqtest::DataDir() + "/ball.2.vtu";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, g);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 2259);
  EXPECT_EQ(l.Report.NumUnsupported, 0);
  // Curved edge nodes lie on the sphere: the boundary elements are curved.
  EXPECT_GT(l.Report.NumCurved, 0);
  std::cout << "ball.2.vtu: " << l.Report.NumCurved << " curved, " << l.Report.NumLinearEdge
            << " linear-edge, " << l.Report.NumBoundaryFaces << " boundary faces\n";
  std::string err;
  vtkDataArray* u = g->GetPointData()->GetArray("U");
  ASSERT_NE(u, nullptr);
  EXPECT_TRUE(intake.UpdateField(u, false, vtkCurvedQuadraticIntake::MAGNITUDE, 0, err)) << err;
}

TEST(Intake, RealFileCylinderIsLinearEdge)
{
  const std::string path = cqtest::DataDir() + "/Quadratic_CylinderQuadratic.vtk";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  vtkCurvedQuadraticIntake intake;
  const Loaded l = Load(intake, g);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 1522);
  EXPECT_EQ(l.Report.NumLinearEdge, 1522);
  EXPECT_EQ(l.Report.NumCurved, 0);
}

TEST(Intake, RealFileMixedCellsRefusedThenSkipped)
{
  const std::string path = cqtest::DataDir() + "/cubef2f1.vtu";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  vtkCurvedQuadraticIntake intake;
  Loaded l = Load(intake, g);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "512 VTK_QUADRATIC_HEXAHEDRON")) << l.Error;
  l = Load(intake, g, true);
  ASSERT_TRUE(l.Ok) << l.Error;
  EXPECT_EQ(l.Report.NumElements, 120);
  ASSERT_FALSE(l.Warnings.empty());
  EXPECT_TRUE(Contains(l.Warnings.back(), "512")) << l.Warnings.back();
}

TEST(Intake, RealFileWithoutTetrahedraRefused)
{
  const std::string path = cqtest::DataDir() + "/notch_disp.vtu";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  vtkCurvedQuadraticIntake intake;
  Loaded l = Load(intake, g);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "VTK_QUADRATIC_HEXAHEDRON")) << l.Error;
  EXPECT_TRUE(Contains(l.Error, "VTK_QUADRATIC_WEDGE")) << l.Error;
  // Skipping leaves nothing: still an error, now saying so.
  l = Load(intake, g, true);
  EXPECT_FALSE(l.Ok);
  EXPECT_TRUE(Contains(l.Error, "no tetrahedra")) << l.Error;
}

TEST(Intake, RealFilesEscherAndKiefer)
{
  for (const char* name : { "escher-p2.vtk", "fea_kiefer_dataset.vtu" })
  {
    const std::string path = cqtest::DataDir() + "/" + name;
    CQ_REQUIRE_DATA(path);
    auto g = cqtest::ReadGrid(path);
    vtkCurvedQuadraticIntake intake;
    const Loaded l = Load(intake, g);
    ASSERT_TRUE(l.Ok) << name << ": " << l.Error;
    EXPECT_EQ(l.Report.NumElements, std::string(name) == "escher-p2.vtk" ? 42 : 56786) << name;
    EXPECT_GT(l.Report.NumCurved, 0) << name;
  }
}
