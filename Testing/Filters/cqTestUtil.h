// SPDX-License-Identifier: BSD-3-Clause
// Helpers shared by the filter tests: the shared data folder, readers, and an
// observer that captures VTK error and warning messages.
#ifndef cqTestUtil_h
#define cqTestUtil_h

#include "vtkCommand.h"
#include "vtkDataSet.h"
#include "vtkNew.h"
#include "vtkObject.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <cstdlib>
#include <fstream>
#include <string>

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
