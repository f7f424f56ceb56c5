// SPDX-License-Identifier: BSD-3-Clause
// Helpers shared by the filter tests: the shared data folder, readers, and an
// observer that captures VTK error and warning messages.
#ifndef cqTestUtil_h
#define cqTestUtil_h

#include "vtkCommand.h"
#include "vtkDataSet.h"
#include "vtkIdList.h"
#include "vtkNew.h"
#include "vtkObject.h"
#include "vtkPoints.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>
#include <utility>

namespace cqtest
{
/// ../shared/data beside the checkout (CMake's CQ_DATA_DIR), or $CQ_DATA_DIR.
inline std::string DataDir()
{
  if (const char* env = std::getenv("CQ_DATA_DIR"))
  {
    return env;
  }
  return CQ_DATA_DIR;
}

inline bool HaveFile(const std::string& path)
{
  std::ifstream f(path);
  return f.good();
}

/// Reads a .vtu or legacy .vtk file; null when it cannot be read.
inline vtkSmartPointer<vtkUnstructuredGrid> ReadGrid(const std::string& path)
{
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  if (path.size() > 4 && path.substr(path.size() - 4) == ".vtu")
  {
    vtkNew<vtkXMLUnstructuredGridReader> r;
    r->SetFileName(path.c_str());
    r->Update();
    grid = r->GetOutput();
  }
  else
  {
    vtkNew<vtkUnstructuredGridReader> r;
    r->SetFileName(path.c_str());
    r->Update();
    grid = r->GetOutput();
  }
  return grid;
}

/// A deep copy of `g` with every point mapped by `map(in, out)` (double
/// points; cells and arrays unchanged). Quadratic maps are reproduced exactly
/// by quadratic elements whose nodes are mapped.
inline vtkSmartPointer<vtkUnstructuredGrid> MapPoints(
  vtkUnstructuredGrid* g, const std::function<void(const double*, double*)>& map)
{
  auto out = vtkSmartPointer<vtkUnstructuredGrid>::New();
  out->DeepCopy(g);
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(g->GetNumberOfPoints());
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i)
  {
    double p[3], q[3];
    g->GetPoint(i, p);
    map(p, q);
    pts->SetPoint(i, q);
  }
  out->SetPoints(pts);
  return out;
}

/// True when `part` occurs in `s` (for checking what a message says).
inline bool Contains(const std::string& s, const std::string& part)
{
  return s.find(part) != std::string::npos;
}

/// The text of a VTK error or warning event without its "ERROR: In file, line
/// N / vtkClass (0x...): " prefix, for printing.
inline std::string MessageText(const std::string& m)
{
  const size_t k = m.find("): ");
  std::string t = k == std::string::npos ? m : m.substr(k + 3);
  while (!t.empty() && (t.back() == '\n' || t.back() == ' '))
  {
    t.pop_back();
  }
  return t;
}

/// Swaps corners 1 and 2 of the 10-node cell `id` and the edge nodes with them
/// ((0,1) <-> (2,0), (1,3) <-> (2,3); (1,2) stays): det J < 0 everywhere.
inline void InvertCell(vtkUnstructuredGrid* g, vtkIdType id)
{
  vtkNew<vtkIdList> ids;
  g->GetCellPoints(id, ids);
  vtkIdType c[10];
  for (int k = 0; k < 10; ++k)
  {
    c[k] = ids->GetId(k);
  }
  std::swap(c[1], c[2]);
  std::swap(c[4], c[6]);
  std::swap(c[8], c[9]);
  g->ReplaceCell(id, 10, c);
}

/// Records the last error and warning an object emits (and how many), so a
/// test can assert that bad input is reported, not just survived.
class MessageObserver : public vtkCommand
{
public:
  static MessageObserver* New() { return new MessageObserver; }
  void Execute(vtkObject*, unsigned long event, void* data) override
  {
    const std::string text = data ? static_cast<const char*>(data) : "";
    if (event == vtkCommand::ErrorEvent)
    {
      ++this->Errors;
      this->LastError = text;
    }
    else if (event == vtkCommand::WarningEvent)
    {
      ++this->Warnings;
      this->LastWarning = text;
    }
  }
  void Watch(vtkObject* o)
  {
    o->AddObserver(vtkCommand::ErrorEvent, this);
    o->AddObserver(vtkCommand::WarningEvent, this);
  }
  void Clear()
  {
    this->Errors = this->Warnings = 0;
    this->LastError.clear();
    this->LastWarning.clear();
  }
  int Errors = 0;
  int Warnings = 0;
  std::string LastError;
  std::string LastWarning;
};
} // namespace cqtest

#define CQ_REQUIRE_DATA(path)                                                                      \
  if (!cqtest::HaveFile(path))                                                                     \
  {                                                                                                \
    GTEST_SKIP() << "shared data file not found: " << (path)                                       \
                 << " (set CQ_DATA_DIR or place ../shared/data beside the checkout)";              \
  }

#endif
