// SPDX-License-Identifier: BSD-3-Clause
// Composite input: the pieces of a partitioned mesh (interleaved on purpose,
// one piece empty) as vtkMultiBlockDataSet, vtkPartitionedDataSet and
// vtkPartitionedDataSetCollection, and through the files FE codes write
// (.vtm, and a .pvtu written as MPI codes do: one .vtu per piece and the
// XML index), render and cut as the whole mesh does. The pieces' shared faces
// are two coincident boundaries, so the segments split there: at the
// reference accuracy (1e-9) the images agree to 1e-6 (float output plus the
// two integrations' tolerances); the cut values are the same interpolant
// through the same inversion (1e-12 of the range).
#include "cqRayCasterTestUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkMultiBlockDataSet.h"
#include "vtkNew.h"
#include "vtkPartitionedDataSet.h"
#include "vtkPartitionedDataSetCollection.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLMultiBlockDataReader.h"
#include "vtkXMLMultiBlockDataWriter.h"
#include "vtkXMLPUnstructuredGridReader.h"
#include "vtkXMLUnstructuredGridWriter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace
{
constexpr int kW = 48, kH = 44;
constexpr int kPieces = 3; // piece 2 gets no cells

struct Twisted
{
  vtkNew<vtkCurvedQuadraticPaperSource> Source;
  vtkNew<vtkVolumeProperty> Property;
  vtkNew<vtkCamera> Camera;
  Twisted()
  {
    this->Source->SetSceneToTwistedCubes();
    this->Source->Update();
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Property);
    vtkCurvedQuadraticPaperSource::ConfigureCamera(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, this->Camera);
  }
  vtkUnstructuredGrid* Grid() { return this->Source->GetOutput(); }
};

/// Cells c with c % 2 == k for k = 0, 1 (interleaved, not convex); piece 2
/// empty. Each piece holds only its own points, renumbered, as a rank writes.
vtkSmartPointer<vtkUnstructuredGrid> Piece(vtkUnstructuredGrid* g, int k)
{
  auto piece = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkDataArray* f = g->GetPointData()->GetScalars();
  vtkSmartPointer<vtkDataArray> pf;
  pf.TakeReference(f->NewInstance());
  pf->SetName(f->GetName());
  std::vector<vtkIdType> map(static_cast<size_t>(g->GetNumberOfPoints()), -1);
  for (vtkIdType c = k; k < 2 && c < g->GetNumberOfCells(); c += 2)
  {
    vtkIdType n;
    const vtkIdType* ids;
    g->GetCellPoints(c, n, ids);
    std::vector<vtkIdType> local(static_cast<size_t>(n));
    for (vtkIdType a = 0; a < n; ++a)
    {
      vtkIdType& m = map[static_cast<size_t>(ids[a])];
      if (m < 0)
      {
        m = points->InsertNextPoint(g->GetPoint(ids[a]));
        pf->InsertNextTuple(f->GetTuple(ids[a]));
      }
      local[static_cast<size_t>(a)] = m;
    }
    piece->InsertNextCell(g->GetCellType(c), n, local.data());
  }
  piece->SetPoints(points);
  piece->GetPointData()->SetScalars(pf);
  return piece;
}

vtkSmartPointer<vtkMultiBlockDataSet> MultiBlock(vtkUnstructuredGrid* g)
{
  auto mb = vtkSmartPointer<vtkMultiBlockDataSet>::New();
  mb->SetNumberOfBlocks(kPieces);
  for (int k = 0; k < kPieces; ++k)
  {
    mb->SetBlock(k, Piece(g, k));
  }
  return mb;
}

cqtest::Image Render(Twisted& t, vtkDataObject* input)
{
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputData(input);
  rc->SetCamera(t.Camera);
  rc->SetVolumeProperty(t.Property);
  rc->SetImageSize(kW, kH);
  cqtest::SetReferenceAccuracy(rc, 1e-9);
  vtkNew<cqtest::MessageObserver> messages;
  messages->Watch(rc);
  rc->Update();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  return cqtest::Grab(rc);
}

vtkSmartPointer<vtkImageData> Cut(vtkDataObject* input)
{
  vtkNew<vtkCurvedQuadraticCutter> cut;
  cut->SetInputData(input);
  cut->SetOrigin(-0.6, -0.6, 0.07);
  cut->SetPoint1(0.6, -0.6, 0.07);
  cut->SetPoint2(-0.6, 0.6, 0.07);
  cut->SetResolution(61, 61);
  vtkNew<cqtest::MessageObserver> messages;
  messages->Watch(cut);
  cut->Update();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  auto out = vtkSmartPointer<vtkImageData>::New();
  out->DeepCopy(cut->GetOutput());
  return out;
}

/// Max |a - b| / range of the cut's scalars over samples valid in both, and
/// the number of samples whose mask differs.
void CompareCuts(vtkImageData* a, vtkImageData* b, double& worst, int& maskDiffs, int& valid)
{
  vtkDataArray* fa = a->GetPointData()->GetScalars();
  vtkDataArray* fb = b->GetPointData()->GetScalars();
  vtkDataArray* ma = a->GetPointData()->GetArray("vtkValidPointMask");
  vtkDataArray* mb = b->GetPointData()->GetArray("vtkValidPointMask");
  ASSERT_TRUE(fa && fb && ma && mb);
  ASSERT_EQ(fa->GetNumberOfTuples(), fb->GetNumberOfTuples());
  double range[2];
  fa->GetRange(range);
  worst = 0;
  maskDiffs = valid = 0;
  for (vtkIdType i = 0; i < fa->GetNumberOfTuples(); ++i)
  {
    const bool va = ma->GetComponent(i, 0) != 0, vb = mb->GetComponent(i, 0) != 0;
    maskDiffs += va != vb;
    if (va && vb)
    {
      ++valid;
      worst = std::max(
        worst, std::abs(fa->GetComponent(i, 0) - fb->GetComponent(i, 0)) / (range[1] - range[0]));
    }
  }
}

void ExpectSameAsWhole(Twisted& t, vtkDataObject* input, const std::string& what)
{
  static const cqtest::Image whole = Render(t, t.Grid());
  const cqtest::Image img = Render(t, input);
  const cqtest::ErrorStats e = cqtest::Compare(img, whole);
  EXPECT_LE(e.Max, 1e-6) << what << ": " << cqtest::Where(img, e);
  EXPECT_GT(cqtest::MaxAlpha(img), 0.05) << what;
  double worst = 0;
  int maskDiffs = 0, valid = 0;
  CompareCuts(Cut(input), Cut(t.Grid()), worst, maskDiffs, valid);
  EXPECT_EQ(maskDiffs, 0) << what;
  EXPECT_GT(valid, 61 * 61 / 3) << what;
  EXPECT_LE(worst, 1e-12) << what;
  std::printf("  %s: image %.2e, cut %.2e over %d samples\n", what.c_str(), e.Max, worst, valid);
}

/// The first error an update of `f` with `input` reports ("" for none).
template <class Filter>
std::string ErrorOf(vtkDataObject* input)
{
  vtkNew<Filter> f;
  f->SetInputData(input);
  vtkNew<cqtest::MessageObserver> messages;
  messages->Watch(f);
  f->Update();
  EXPECT_LE(messages->Errors, 1);
  return messages->LastError;
}
} // namespace

TEST(CompositeInput, InMemoryCompositesRenderAndCutAsTheWholeMesh)
{
  Twisted t;
  auto mb = MultiBlock(t.Grid());
  ExpectSameAsWhole(t, mb, "vtkMultiBlockDataSet");
  vtkNew<vtkPartitionedDataSet> pds;
  for (int k = 0; k < kPieces; ++k)
  {
    pds->SetPartition(k, mb->GetBlock(k));
  }
  ExpectSameAsWhole(t, pds, "vtkPartitionedDataSet");
  vtkNew<vtkPartitionedDataSetCollection> pdc;
  pdc->SetPartitionedDataSet(0, pds);
  ExpectSameAsWhole(t, pdc, "vtkPartitionedDataSetCollection");
  // Nested multiblocks: leaves at any depth.
  vtkNew<vtkMultiBlockDataSet> outer;
  outer->SetBlock(0, mb);
  ExpectSameAsWhole(t, outer, "nested vtkMultiBlockDataSet");
}

TEST(CompositeInput, FilesFromFECodes)
{
  Twisted t;
  const std::string dir = CQ_TEST_OUTPUT_DIR;
  // .vtm through VTK's own writer and reader.
  {
    vtkNew<vtkXMLMultiBlockDataWriter> w;
    w->SetInputData(MultiBlock(t.Grid()));
    w->SetFileName((dir + "/pieces.vtm").c_str());
    ASSERT_EQ(w->Write(), 1);
    vtkNew<vtkXMLMultiBlockDataReader> r;
    r->SetFileName((dir + "/pieces.vtm").c_str());
    r->Update();
    ExpectSameAsWhole(t, r->GetOutput(), ".vtm");
  }
  // .pvtu as an MPI code writes it: one .vtu per rank, the index by hand.
  {
    std::ofstream index(dir + "/pieces.pvtu");
    index << "<?xml version=\"1.0\"?>\n"
          << "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
          << "<PUnstructuredGrid GhostLevel=\"0\">\n"
          << "<PPointData Scalars=\"f\"><PDataArray type=\"Float64\" Name=\"f\"/></PPointData>\n"
          << "<PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n";
    auto mb = MultiBlock(t.Grid());
    for (int k = 0; k < kPieces; ++k)
    {
      const std::string name = "pieces_" + std::to_string(k) + ".vtu";
      vtkNew<vtkXMLUnstructuredGridWriter> w;
      w->SetInputData(mb->GetBlock(k));
      w->SetFileName((dir + "/" + name).c_str());
      ASSERT_EQ(w->Write(), 1);
      index << "<Piece Source=\"" << name << "\"/>\n";
    }
    index << "</PUnstructuredGrid>\n</VTKFile>\n";
    index.close();
    vtkNew<vtkXMLPUnstructuredGridReader> r;
    r->SetFileName((dir + "/pieces.pvtu").c_str());
    r->Update();
    ASSERT_GT(r->GetOutput()->GetNumberOfCells(), 0);
    ExpectSameAsWhole(t, r->GetOutput(), ".pvtu (read as one grid)");
  }
}

TEST(CompositeInput, LeavesThatAreNotUnstructuredAreNamed)
{
  Twisted t;
  auto mb = MultiBlock(t.Grid());
  vtkNew<vtkPolyData> surface;
  mb->SetBlock(1, surface);
  mb->GetMetaData(1u)->Set(vtkCompositeDataSet::NAME(), "skin");
  for (const std::string& e :
    { ErrorOf<vtkCurvedQuadraticRayCaster>(mb), ErrorOf<vtkCurvedQuadraticCutter>(mb) })
  {
    EXPECT_TRUE(cqtest::Contains(e, "leaf 2 ('skin') is a vtkPolyData")) << e;
  }
  // No cells anywhere.
  vtkNew<vtkMultiBlockDataSet> empty;
  empty->SetNumberOfBlocks(2);
  empty->SetBlock(0, vtkSmartPointer<vtkUnstructuredGrid>::New());
  const std::string e = ErrorOf<vtkCurvedQuadraticRayCaster>(empty);
  EXPECT_TRUE(cqtest::Contains(e, "no unstructured grid with cells")) << e;
}

TEST(CompositeInput, AnUnchangedCompositeReusesTheMeshTables)
{
  Twisted t;
  auto mb = MultiBlock(t.Grid());
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputData(mb);
  rc->SetCamera(t.Camera);
  rc->SetVolumeProperty(t.Property);
  rc->SetImageSize(16, 16);
  rc->Update();
  t.Camera->Azimuth(10);
  rc->Update();
  mb->Modified(); // the composite marked, no leaf changed
  rc->Update();
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 1);
  // A changed leaf is a new mesh (the composite marked, as VTK's pipeline needs).
  vtkUnstructuredGrid::SafeDownCast(mb->GetBlock(0))->GetPoints()->Modified();
  mb->Modified();
  rc->Update();
  EXPECT_EQ(rc->GetNumberOfMeshBuilds(), 2);
}
