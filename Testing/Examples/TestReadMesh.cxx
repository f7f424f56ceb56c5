// SPDX-License-Identifier: BSD-3-Clause
// The files FE codes write, read by cqrender (Examples/cqReadMesh.h): each
// format written here from the paper's twisted mesh with VTK's own writers
// (the .pvtu and .pvd indexes by hand, as MPI codes and Python scripts write
// them), read back as one grid with every cell, point and array; time steps
// chosen by index and by time; and each bad file one error naming it.
#include "cqReadMesh.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkCellData.h"
#include "vtkDoubleArray.h"
#include "vtkExodusIIWriter.h"
#include "vtkIdTypeArray.h"
#include "vtkIntArray.h"
#include "vtkMultiBlockDataSet.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkXMLMultiBlockDataWriter.h"
#include "vtkXMLUnstructuredGridWriter.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace
{
const std::string kDir = CQ_TEST_OUTPUT_DIR;

vtkSmartPointer<vtkUnstructuredGrid> Twisted(double scale = 1.0)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->Update();
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  vtkDataArray* f = g->GetPointData()->GetScalars();
  for (vtkIdType i = 0; i < f->GetNumberOfTuples(); ++i)
  {
    f->SetComponent(i, 0, scale * f->GetComponent(i, 0));
  }
  return g;
}

/// Cells c with c % 2 == k, all points kept (ids unchanged).
vtkSmartPointer<vtkUnstructuredGrid> Half(vtkUnstructuredGrid* g, int k)
{
  auto h = vtkSmartPointer<vtkUnstructuredGrid>::New();
  h->SetPoints(g->GetPoints());
  h->GetPointData()->ShallowCopy(g->GetPointData());
  for (vtkIdType c = k; c < g->GetNumberOfCells(); c += 2)
  {
    vtkIdType n;
    const vtkIdType* ids;
    g->GetCellPoints(c, n, ids);
    h->InsertNextCell(g->GetCellType(c), n, ids);
  }
  return h;
}

void WriteVTU(vtkUnstructuredGrid* g, const std::string& name)
{
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->SetInputData(g);
  w->SetFileName((kDir + "/" + name).c_str());
  ASSERT_EQ(w->Write(), 1) << name;
}

void WriteText(const std::string& name, const std::string& text)
{
  std::ofstream(kDir + "/" + name) << text;
}

/// Same cells, same cell types, and the field's range.
void ExpectTwisted(const cqread::MeshFile& m, double scale, int cells = 320)
{
  ASSERT_TRUE(m.Grid) << m.Error;
  EXPECT_EQ(m.Grid->GetNumberOfCells(), cells);
  for (vtkIdType c = 0; c < m.Grid->GetNumberOfCells(); ++c)
  {
    ASSERT_EQ(m.Grid->GetCellType(c), VTK_QUADRATIC_TETRA) << c;
  }
  vtkDataArray* f = m.Grid->GetPointData()->GetArray("f");
  ASSERT_NE(f, nullptr);
  double r[2], ref[2];
  f->GetRange(r);
  Twisted(scale)->GetPointData()->GetArray("f")->GetRange(ref);
  EXPECT_DOUBLE_EQ(r[0], ref[0]);
  EXPECT_DOUBLE_EQ(r[1], ref[1]);
}

std::string ErrorOf(const std::string& name, cqread::TimeChoice choice = {})
{
  const cqread::MeshFile m = cqread::Read(kDir + "/" + name, choice);
  EXPECT_EQ(m.Grid, nullptr) << name;
  EXPECT_EQ(m.Error.find('\n'), std::string::npos) << "one line: " << m.Error;
  return m.Error;
}
} // namespace

TEST(ReadMesh, VtuVtkAndPvtu)
{
  auto g = Twisted();
  WriteVTU(g, "twisted.vtu");
  ExpectTwisted(cqread::Read(kDir + "/twisted.vtu", {}), 1.0);
  // .pvtu: two pieces (interleaved halves), the index as a rank 0 writes it.
  WriteVTU(Half(g, 0), "twisted_0.vtu");
  WriteVTU(Half(g, 1), "twisted_1.vtu");
  WriteText("twisted.pvtu",
    "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\">\n"
    "<PUnstructuredGrid GhostLevel=\"0\">\n"
    "<PPointData Scalars=\"f\"><PDataArray type=\"Float64\" Name=\"f\"/></PPointData>\n"
    "<PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n"
    "<Piece Source=\"twisted_0.vtu\"/>\n<Piece Source=\"twisted_1.vtu\"/>\n"
    "</PUnstructuredGrid>\n</VTKFile>\n");
  ExpectTwisted(cqread::Read(kDir + "/twisted.pvtu", {}), 1.0);
  // Upper-case extensions too.
  WriteVTU(g, "TWISTED.VTU");
  ExpectTwisted(cqread::Read(kDir + "/TWISTED.VTU", {}), 1.0);
}

TEST(ReadMesh, VtmLeavesAppended)
{
  auto g = Twisted();
  vtkNew<vtkMultiBlockDataSet> mb;
  mb->SetBlock(0, Half(g, 0));
  vtkNew<vtkMultiBlockDataSet> inner;
  inner->SetBlock(0, Half(g, 1));
  mb->SetBlock(1, inner);
  vtkNew<vtkXMLMultiBlockDataWriter> w;
  w->SetInputData(mb);
  w->SetFileName((kDir + "/blocks.vtm").c_str());
  ASSERT_EQ(w->Write(), 1);
  ExpectTwisted(cqread::Read(kDir + "/blocks.vtm", {}), 1.0);
  // A surface block is named.
  vtkNew<vtkMultiBlockDataSet> mixed;
  mixed->SetBlock(0, g);
  vtkNew<vtkPolyData> skin;
  vtkNew<vtkPoints> pts;
  pts->InsertNextPoint(0, 0, 0);
  skin->SetPoints(pts);
  mixed->SetBlock(1, skin);
  w->SetInputData(mixed);
  w->SetFileName((kDir + "/mixed.vtm").c_str());
  ASSERT_EQ(w->Write(), 1);
  const std::string e = ErrorOf("mixed.vtm");
  EXPECT_NE(e.find("leaf 2 is a vtkPolyData, not a vtkUnstructuredGrid"), std::string::npos) << e;
}

TEST(ReadMesh, PvdTimeSteps)
{
  // Steps 0.0, 0.5 and 1.0 with the field scaled by 1, 2, 3; step 0.5 in two parts.
  WriteVTU(Twisted(1), "series_0.vtu");
  WriteVTU(Half(Twisted(2), 0), "series_1a.vtu");
  WriteVTU(Half(Twisted(2), 1), "series_1b.vtu");
  WriteVTU(Twisted(3), "series_2.vtu");
  WriteText("series.pvd",
    "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n"
    "<DataSet timestep=\"0\" part=\"0\" file=\"series_0.vtu\"/>\n"
    "<DataSet timestep=\"0.5\" part=\"0\" file=\"series_1a.vtu\"/>\n"
    "<DataSet timestep=\"0.5\" part=\"1\" file=\"series_1b.vtu\"/>\n"
    "<DataSet timestep=\"1\" part=\"0\" file=\"series_2.vtu\"/>\n"
    "</Collection>\n</VTKFile>\n");
  cqread::MeshFile first = cqread::Read(kDir + "/series.pvd", {});
  ExpectTwisted(first, 1);
  EXPECT_EQ(first.NumberOfTimeSteps, 3);
  EXPECT_EQ(first.TimeStep, 0);
  cqread::TimeChoice byIndex;
  byIndex.TimeStep = 2;
  ExpectTwisted(cqread::Read(kDir + "/series.pvd", byIndex), 3);
  cqread::TimeChoice byTime;
  byTime.Time = 0.6; // nearest: 0.5, two parts
  const cqread::MeshFile mid = cqread::Read(kDir + "/series.pvd", byTime);
  ExpectTwisted(mid, 2);
  EXPECT_EQ(mid.TimeStep, 1);
  EXPECT_DOUBLE_EQ(mid.Time, 0.5);

  cqread::TimeChoice tooFar;
  tooFar.TimeStep = 3;
  EXPECT_NE(ErrorOf("series.pvd", tooFar).find("has 3 time steps (0 to 2)"), std::string::npos);
  WriteText("missing.pvd",
    "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\"><Collection>\n"
    "<DataSet timestep=\"0\" file=\"nowhere.vtu\"/>\n</Collection></VTKFile>\n");
  std::string e = ErrorOf("missing.pvd");
  EXPECT_NE(e.find("cannot open"), std::string::npos) << e;
  EXPECT_NE(e.find("listed in"), std::string::npos) << e;
  WriteText("notxml.pvd", "this is not XML\n");
  e = ErrorOf("notxml.pvd");
  EXPECT_NE(e.find("not a .pvd collection"), std::string::npos) << e;
}

TEST(ReadMesh, ExodusTetra10Blocks)
{
  // Two element blocks (ids 1 and 2), as MOOSE or Cubit write them.
  auto g = Twisted();
  vtkNew<vtkIntArray> block;
  block->SetName("ElementBlockIds");
  vtkNew<vtkIdTypeArray> gid;
  gid->SetName("GlobalElementId");
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    block->InsertNextValue(c < 160 ? 1 : 2);
    gid->InsertNextValue(c + 1);
  }
  g->GetCellData()->AddArray(block);
  g->GetCellData()->AddArray(gid);
  vtkNew<vtkIdTypeArray> nid;
  nid->SetName("GlobalNodeId");
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    nid->InsertNextValue(i + 1);
  }
  g->GetPointData()->AddArray(nid);
  vtkNew<vtkExodusIIWriter> w;
  w->SetInputData(g);
  w->SetFileName((kDir + "/twisted.exo").c_str());
  w->WriteAllTimeStepsOff();
  ASSERT_EQ(w->Write(), 1);
  const cqread::MeshFile m = cqread::Read(kDir + "/twisted.exo", {});
  ExpectTwisted(m, 1.0);
  WriteText("broken.exo", "not an exodus file\n");
  const std::string e = ErrorOf("broken.exo");
  EXPECT_NE(e.find("broken.exo"), std::string::npos) << e;
}

TEST(ReadMesh, BadPathsAndExtensions)
{
  EXPECT_NE(ErrorOf("does-not-exist.vtu").find("cannot open"), std::string::npos);
  WriteText("mesh.stl", "solid x\nendsolid x\n");
  EXPECT_NE(ErrorOf("mesh.stl").find("is not a file cqrender reads"), std::string::npos);
  WriteText("garbage.vtu", "<VTKFile type=\"UnstructuredGrid\"><broken");
  const std::string e = ErrorOf("garbage.vtu");
  EXPECT_NE(e.find("garbage.vtu"), std::string::npos) << e;
  cqread::TimeChoice step;
  step.TimeStep = 1;
  WriteVTU(Twisted(), "plain.vtu");
  EXPECT_NE(ErrorOf("plain.vtu", step).find("has no time steps"), std::string::npos);
}
