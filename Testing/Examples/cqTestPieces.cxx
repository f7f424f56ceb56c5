// SPDX-License-Identifier: BSD-3-Clause
// Helper of cqrender's tests under mpirun (RunCliMpi.cmake), independent of
// cqrender itself:
//   cqTestPieces pvtu MESH OUT.pvtu N [BAD]
//     writes MESH (a .vtu, or "twisted": the paper's twisted mesh) as a .pvtu
//     of N pieces, partitioned by vtkExtractUnstructuredGridPiece as an MPI
//     code's writer would; with BAD, cell 0 of piece BAD is then inverted.
//   cqTestPieces compare A.png B.png LEVELS
//     compares the decoded pixels of two PNGs: exit 0 when they have the same
//     size and channels and no channel differs by more than LEVELS of 255.
#include "vtkCurvedQuadraticPaperSource.h"

#include "cqTestUtil.h"

#include "vtkExtractUnstructuredGridPiece.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPNGReader.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkXMLDataElement.h"
#include "vtkXMLPUnstructuredGridWriter.h"
#include "vtkXMLUnstructuredGridReader.h"
#include "vtkXMLUnstructuredGridWriter.h"
#include "vtkXMLUtilities.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace
{
int Fail(const std::string& what)
{
  std::fprintf(stderr, "cqTestPieces: %s\n", what.c_str());
  return 1;
}

/// The piece files a .pvtu lists, relative to its folder.
std::vector<std::string> PieceFiles(const std::string& pvtu)
{
  std::vector<std::string> files;
  vtkSmartPointer<vtkXMLDataElement> root;
  root.TakeReference(vtkXMLUtilities::ReadElementFromFile(pvtu.c_str()));
  vtkXMLDataElement* grid = root ? root->FindNestedElementWithName("PUnstructuredGrid") : nullptr;
  for (int k = 0; grid && k < grid->GetNumberOfNestedElements(); ++k)
  {
    vtkXMLDataElement* e = grid->GetNestedElement(k);
    if (std::string(e->GetName()) == "Piece" && e->GetAttribute("Source"))
    {
      files.push_back(e->GetAttribute("Source"));
    }
  }
  return files;
}

int WritePieces(const std::string& mesh, const std::string& out, int n, int bad)
{
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  if (mesh == "twisted")
  {
    vtkNew<vtkCurvedQuadraticPaperSource> src;
    src->SetSceneToTwistedCubes();
    src->Update();
    grid = src->GetOutput();
  }
  else
  {
    vtkNew<vtkXMLUnstructuredGridReader> r;
    r->SetFileName(mesh.c_str());
    r->Update();
    grid = r->GetOutput();
  }
  if (!grid || grid->GetNumberOfCells() == 0)
  {
    return Fail("no cells in '" + mesh + "'");
  }
  // Without the extractor every piece would hold the whole grid.
  vtkNew<vtkExtractUnstructuredGridPiece> pieces;
  pieces->SetInputData(grid);
  vtkNew<vtkXMLPUnstructuredGridWriter> w;
  w->SetInputConnection(pieces->GetOutputPort());
  w->SetFileName(out.c_str());
  w->SetNumberOfPieces(n);
  w->SetStartPiece(0);
  w->SetEndPiece(n - 1);
  if (!w->Write())
  {
    return Fail("cannot write '" + out + "'");
  }
  const std::vector<std::string> files = PieceFiles(out);
  if (static_cast<int>(files.size()) != n)
  {
    return Fail(
      "'" + out + "' lists " + std::to_string(files.size()) + " pieces, not " + std::to_string(n));
  }
  if (bad >= 0)
  {
    const std::string file =
      (std::filesystem::path(out).parent_path() / files.at(static_cast<size_t>(bad))).string();
    vtkNew<vtkXMLUnstructuredGridReader> r;
    r->SetFileName(file.c_str());
    r->Update();
    vtkNew<vtkUnstructuredGrid> piece;
    piece->DeepCopy(r->GetOutput());
    if (piece->GetNumberOfCells() == 0)
    {
      return Fail("piece " + std::to_string(bad) + " has no cell to invert");
    }
    cqtest::InvertCell(piece, 0);
    vtkNew<vtkXMLUnstructuredGridWriter> pw;
    pw->SetInputData(piece);
    pw->SetFileName(file.c_str());
    if (!pw->Write())
    {
      return Fail("cannot write '" + file + "'");
    }
  }
  std::printf("wrote %s: %lld cells in %d pieces\n", out.c_str(),
    static_cast<long long>(grid->GetNumberOfCells()), n);
  return 0;
}

int Compare(const std::string& a, const std::string& b, int levels)
{
  vtkSmartPointer<vtkImageData> images[2];
  const std::string names[2] = { a, b };
  for (int k = 0; k < 2; ++k)
  {
    vtkNew<vtkPNGReader> r;
    if (!r->CanReadFile(names[k].c_str()))
    {
      return Fail("'" + names[k] + "' is not a PNG file");
    }
    r->SetFileName(names[k].c_str());
    r->Update();
    images[k] = r->GetOutput();
  }
  int da[3], db[3];
  images[0]->GetDimensions(da);
  images[1]->GetDimensions(db);
  vtkDataArray* pa = images[0]->GetPointData()->GetScalars();
  vtkDataArray* pb = images[1]->GetPointData()->GetScalars();
  if (!std::equal(da, da + 3, db) || !pa || !pb ||
    pa->GetNumberOfComponents() != pb->GetNumberOfComponents())
  {
    return Fail("the images differ in size or channels");
  }
  double worst = 0;
  long long differ = 0;
  for (vtkIdType i = 0; i < pa->GetNumberOfTuples(); ++i)
  {
    double d = 0;
    for (int c = 0; c < pa->GetNumberOfComponents(); ++c)
    {
      d = std::max(d, std::abs(pa->GetComponent(i, c) - pb->GetComponent(i, c)));
    }
    worst = std::max(worst, d);
    differ += d > 0 ? 1 : 0;
  }
  std::printf("%d x %d pixels, %lld differ, by at most %g of 255\n", da[0], da[1], differ, worst);
  return worst <= levels ? 0 : Fail("the images differ by more than " + std::to_string(levels));
}
} // namespace

int main(int argc, char* argv[])
{
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "pvtu" && (argc == 5 || argc == 6))
  {
    return WritePieces(argv[2], argv[3], std::atoi(argv[4]), argc == 6 ? std::atoi(argv[5]) : -1);
  }
  if (what == "compare" && argc == 5)
  {
    return Compare(argv[2], argv[3], std::atoi(argv[4]));
  }
  return Fail("usage: cqTestPieces pvtu MESH OUT.pvtu N [BAD] | compare A.png B.png LEVELS");
}
