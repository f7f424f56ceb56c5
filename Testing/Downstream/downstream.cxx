// Built against the installed tree only: proves the headers, the library and
// the package configuration are complete.
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkCellType.h"
#include "vtkNew.h"
#include "vtkUnstructuredGrid.h"

#include <cstdio>

int main()
{
  vtkNew<vtkCurvedQuadraticPaperSource> source;
  source->SetSceneToTwistedCubes();
  source->Update();
  vtkUnstructuredGrid* grid = source->GetOutput();
  if (grid->GetNumberOfCells() != 320 || grid->GetCellType(0) != VTK_QUADRATIC_TETRA)
  {
    std::fprintf(stderr, "downstream: expected 320 quadratic tetrahedra, got %lld\n",
      static_cast<long long>(grid->GetNumberOfCells()));
    return 1;
  }
  std::printf("downstream: CurvedQuadratic found, %lld cells\n",
    static_cast<long long>(grid->GetNumberOfCells()));
  return 0;
}
