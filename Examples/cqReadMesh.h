// SPDX-License-Identifier: BSD-3-Clause
// Reading the files finite-element codes write, as one vtkUnstructuredGrid:
// .vtu and legacy .vtk; .pvtu (the pieces of an MPI run, every piece read);
// .vtm (every unstructured leaf appended; another leaf type is an error);
// .pvd collections (VTK 9.1 has no reader: the small XML index is parsed with
// VTK's own parser, one time step chosen, its parts read by the rules here);
// and Exodus II (.e, .exo, .ex2, .exii, .g, .gen: every element block, every
// nodal and element result, the chosen time step; displacements applied as
// VTK's reader does by default). Composite results are appended without
// merging points, as the filters do with a composite input.
// A process of an MPI run reads its own piece (PieceChoice): its share of the
// pieces of a .pvtu, or, from any other file, read whole, a block of the cells.
#ifndef cqReadMesh_h
#define cqReadMesh_h

#include "vtkCellData.h"
#include "vtkCommand.h"
#include "vtkCurvedQuadraticCompositeInput.h"
#include "vtkExodusIIReader.h"
#include "vtkIdList.h"
#include "vtkInformation.h"
#include "vtkMultiBlockDataSet.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkXMLDataElement.h"
#include "vtkXMLMultiBlockDataReader.h"
#include "vtkXMLPUnstructuredGridReader.h"
#include "vtkXMLUnstructuredGridReader.h"
#include "vtkXMLUtilities.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace cqread
{
/// Which time step of a file with several (.pvd, Exodus): the index
/// (TimeStep >= 0), else the step nearest Time (finite), else the first.
struct TimeChoice
{
  int TimeStep = -1;
  double Time = std::numeric_limits<double>::quiet_NaN();
};

/// Which part of the file a process keeps: piece Piece of NumberOfPieces (an
/// MPI run's rank and size). A .pvtu's pieces are shared out by VTK's piece
/// request (some processes get none when there are more of them than pieces);
/// any other file is read whole by every process, which keeps the cells
/// [Piece * n / NumberOfPieces, (Piece + 1) * n / NumberOfPieces) with every
/// point, or, with FirstTakesAll, piece 0 keeps the whole mesh and the others
/// nothing (so that counts summed over the processes are the file's).
struct PieceChoice
{
  int Piece = 0;
  int NumberOfPieces = 1;
  bool FirstTakesAll = false;
};

/// What was read: the grid (null on failure, with Error set: one line, naming
/// the file and what is wrong) and, for files with time steps, which one.
struct MeshFile
{
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  std::string Error;
  int NumberOfTimeSteps = 0; ///< 0: the file has no time steps
  int TimeStep = -1;
  double Time = 0;
};

/// The first error a reader reports (its pipeline's too).
class ErrorCatcher : public vtkCommand
{
public:
  static ErrorCatcher* New() { return new ErrorCatcher; }
  void Execute(vtkObject*, unsigned long, void* data) override
  {
    if (this->Message.empty() && data)
    {
      std::string m = static_cast<const char*>(data);
      // VTK's messages end in a newline and sometimes start with a location.
      while (!m.empty() && std::isspace(static_cast<unsigned char>(m.back())))
      {
        m.pop_back();
      }
      const size_t colon = m.rfind("): ");
      this->Message = colon == std::string::npos ? m : m.substr(colon + 3);
    }
  }
  void Watch(vtkAlgorithm* a)
  {
    a->AddObserver(vtkCommand::ErrorEvent, this);
    if (a->GetExecutive())
    {
      a->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, this);
    }
  }
  std::string Message;
};

inline std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(),
    [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

inline bool EndsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() &&
    s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

inline bool IsExodus(const std::string& path)
{
  const std::string p = Lower(path);
  for (const char* ext : { ".e", ".exo", ".ex2", ".exii", ".g", ".gen" })
  {
    if (EndsWith(p, ext))
    {
      return true;
    }
  }
  return false;
}

/// The index of the step chosen among `times` (sorted), or -1 with `error`.
inline int ChooseStep(
  const std::vector<double>& times, const TimeChoice& choice, std::string& error)
{
  const int n = static_cast<int>(times.size());
  if (choice.TimeStep >= 0)
  {
    if (choice.TimeStep >= n)
    {
      error = "has " + std::to_string(n) + " time steps (0 to " + std::to_string(n - 1) +
        "); --time-step " + std::to_string(choice.TimeStep) + " does not exist";
      return -1;
    }
    return choice.TimeStep;
  }
  if (std::isfinite(choice.Time))
  {
    int best = 0;
    for (int k = 1; k < n; ++k)
    {
      if (std::abs(times[k] - choice.Time) < std::abs(times[best] - choice.Time))
      {
        best = k;
      }
    }
    return best;
  }
  return 0;
}

/// The unstructured leaves of `data` appended into one grid, as the filters
/// append a composite input (a leaf of another type is an error naming it).
inline vtkSmartPointer<vtkUnstructuredGrid> Flatten(
  vtkDataObject* data, const std::string& path, std::string& error)
{
  vtkCurvedQuadraticCompositeInput composite;
  vtkSmartPointer<vtkUnstructuredGrid> grid = composite.Resolve(data, error);
  if (!grid)
  {
    error = "'" + path + "': " + error;
  }
  return grid;
}

inline MeshFile Read(
  const std::string& path, const TimeChoice& choice, const PieceChoice& piece = PieceChoice());

/// The cells [first, last) of `grid` with all of its points and point data
/// (shared, not copied: point ids stay the file's) and the cell data of those
/// cells. A cell array without one tuple per cell is kept whole, so that the
/// filters report it as they do for the file.
inline vtkSmartPointer<vtkUnstructuredGrid> KeepCells(
  vtkUnstructuredGrid* grid, vtkIdType first, vtkIdType last)
{
  auto piece = vtkSmartPointer<vtkUnstructuredGrid>::New();
  piece->SetPoints(grid->GetPoints());
  piece->GetPointData()->ShallowCopy(grid->GetPointData());
  piece->GetFieldData()->ShallowCopy(grid->GetFieldData());
  piece->Allocate(std::max<vtkIdType>(1, last - first));
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = first; c < last; ++c)
  {
    // A polyhedron is inserted from its face stream, the others from their points.
    const int type = grid->GetCellType(c);
    if (type == VTK_POLYHEDRON)
    {
      grid->GetFaceStream(c, ids);
    }
    else
    {
      grid->GetCellPoints(c, ids);
    }
    piece->InsertNextCell(type, ids);
  }
  vtkCellData* in = grid->GetCellData();
  vtkCellData* out = piece->GetCellData();
  for (int k = 0; k < in->GetNumberOfArrays(); ++k)
  {
    vtkAbstractArray* a = in->GetAbstractArray(k);
    vtkSmartPointer<vtkAbstractArray> kept = a;
    if (a->GetNumberOfTuples() == grid->GetNumberOfCells())
    {
      kept.TakeReference(a->NewInstance());
      kept->SetName(a->GetName());
      kept->SetNumberOfComponents(a->GetNumberOfComponents());
      kept->InsertTuples(0, last - first, first, a);
    }
    const int at = out->AddArray(kept);
    for (int attribute = 0; attribute < vtkDataSetAttributes::NUM_ATTRIBUTES; ++attribute)
    {
      if (in->GetAbstractAttribute(attribute) == a)
      {
        out->SetActiveAttribute(at, attribute);
      }
    }
  }
  return piece;
}

/// This process's piece of a grid read whole (see PieceChoice).
inline vtkSmartPointer<vtkUnstructuredGrid> Share(vtkUnstructuredGrid* grid, const PieceChoice& p)
{
  if (p.NumberOfPieces <= 1)
  {
    return grid;
  }
  if (p.FirstTakesAll)
  {
    return p.Piece == 0 ? vtkSmartPointer<vtkUnstructuredGrid>(grid)
                        : vtkSmartPointer<vtkUnstructuredGrid>::New();
  }
  const vtkIdType n = grid->GetNumberOfCells();
  return KeepCells(grid, p.Piece * n / p.NumberOfPieces, (p.Piece + 1) * n / p.NumberOfPieces);
}

/// A .pvd collection: DataSet entries with timestep, part and file.
inline MeshFile ReadPVD(const std::string& path, const TimeChoice& choice)
{
  MeshFile res;
  vtkSmartPointer<vtkXMLDataElement> root;
  root.TakeReference(vtkXMLUtilities::ReadElementFromFile(path.c_str()));
  vtkXMLDataElement* collection = root ? root->FindNestedElementWithName("Collection") : nullptr;
  if (!collection)
  {
    res.Error = "'" + path + "' is not a .pvd collection (no <Collection> element)";
    return res;
  }
  struct Entry
  {
    double Time;
    std::string File;
  };
  std::vector<Entry> entries;
  for (int k = 0; k < collection->GetNumberOfNestedElements(); ++k)
  {
    vtkXMLDataElement* e = collection->GetNestedElement(k);
    if (std::string(e->GetName()) != "DataSet" || !e->GetAttribute("file"))
    {
      continue;
    }
    double t = 0;
    if (e->GetAttribute("timestep") && !e->GetScalarAttribute("timestep", t))
    {
      res.Error = "'" + path + "': DataSet " + std::to_string(k) + " has timestep \"" +
        e->GetAttribute("timestep") + "\", not a number";
      return res;
    }
    entries.push_back({ t, e->GetAttribute("file") });
  }
  if (entries.empty())
  {
    res.Error = "'" + path + "' lists no DataSet with a file";
    return res;
  }
  std::vector<double> times;
  for (const Entry& e : entries)
  {
    times.push_back(e.Time);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  std::string why;
  const int step = ChooseStep(times, choice, why);
  if (step < 0)
  {
    res.Error = "'" + path + "' " + why;
    return res;
  }
  // Every part of the chosen step, relative to the collection's folder.
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  vtkNew<vtkMultiBlockDataSet> parts;
  for (const Entry& e : entries)
  {
    if (e.Time != times[step])
    {
      continue;
    }
    const std::filesystem::path file =
      std::filesystem::path(e.File).is_absolute() ? std::filesystem::path(e.File) : folder / e.File;
    if (IsExodus(file.string()) || EndsWith(Lower(file.string()), ".pvd"))
    {
      res.Error = "'" + path + "' lists '" + e.File + "': only .vtu, .pvtu, .vtm and .vtk " +
        "files are read from a collection";
      return res;
    }
    MeshFile part = Read(file.string(), TimeChoice());
    if (!part.Grid)
    {
      res.Error = part.Error + " (listed in '" + path + "')";
      return res;
    }
    parts->SetBlock(parts->GetNumberOfBlocks(), part.Grid);
  }
  // One part as it is, several appended as any composite is.
  res.Grid = parts->GetNumberOfBlocks() == 1
    ? vtkSmartPointer<vtkUnstructuredGrid>(vtkUnstructuredGrid::SafeDownCast(parts->GetBlock(0)))
    : Flatten(parts, path, res.Error);
  if (!res.Grid)
  {
    return res;
  }
  res.NumberOfTimeSteps = static_cast<int>(times.size());
  res.TimeStep = step;
  res.Time = times[step];
  return res;
}

inline MeshFile ReadExodus(const std::string& path, const TimeChoice& choice)
{
  MeshFile res;
  // Exodus II is NetCDF (classic "CDF\1", "CDF\2", "CDF\5") or HDF5: checked
  // first, because the Exodus library prints its own messages on stderr.
  char magic[8] = { 0 };
  std::ifstream(path, std::ios::binary).read(magic, sizeof(magic));
  const bool netcdf = magic[0] == 'C' && magic[1] == 'D' && magic[2] == 'F';
  const bool hdf5 = std::string(magic, 8) == std::string("\x89HDF\r\n\x1a\n", 8);
  if (!netcdf && !hdf5)
  {
    res.Error = "'" + path + "' is not an Exodus II file (neither NetCDF nor HDF5)";
    return res;
  }
  vtkNew<vtkExodusIIReader> r;
  vtkNew<ErrorCatcher> catcher;
  catcher->Watch(r);
  if (!r->CanReadFile(path.c_str()))
  {
    res.Error = "'" + path + "' is not an Exodus II file VTK can read";
    return res;
  }
  r->SetFileName(path.c_str());
  r->UpdateInformation();
  if (!catcher->Message.empty())
  {
    res.Error = "cannot read '" + path + "': " + catcher->Message;
    return res;
  }
  r->SetAllArrayStatus(vtkExodusIIReader::ELEM_BLOCK, 1);
  r->SetAllArrayStatus(vtkExodusIIReader::NODAL, 1);
  r->SetAllArrayStatus(vtkExodusIIReader::ELEM_BLOCK_ELEM_CONN, 1);
  std::vector<double> times;
  vtkInformation* info = r->GetOutputInformation(0);
  if (info->Has(vtkStreamingDemandDrivenPipeline::TIME_STEPS()))
  {
    const double* t = info->Get(vtkStreamingDemandDrivenPipeline::TIME_STEPS());
    times.assign(t, t + info->Length(vtkStreamingDemandDrivenPipeline::TIME_STEPS()));
  }
  if (!times.empty())
  {
    std::string why;
    const int step = ChooseStep(times, choice, why);
    if (step < 0)
    {
      res.Error = "'" + path + "' " + why;
      return res;
    }
    r->SetTimeStep(step);
    res.NumberOfTimeSteps = static_cast<int>(times.size());
    res.TimeStep = step;
    res.Time = times[step];
  }
  else if (choice.TimeStep > 0)
  {
    res.Error = "'" + path + "' has no time steps; --time-step " + std::to_string(choice.TimeStep) +
      " does not exist";
    return res;
  }
  r->Update();
  if (!catcher->Message.empty())
  {
    res.Error = "cannot read '" + path + "': " + catcher->Message;
    return res;
  }
  res.Grid = Flatten(r->GetOutput(), path, res.Error);
  return res;
}

/// A reader of type R for `path`.
template <class R>
vtkSmartPointer<vtkAlgorithm> NamedReader(const std::string& path)
{
  auto r = vtkSmartPointer<R>::New();
  r->SetFileName(path.c_str());
  return r;
}

/// Reads `path` by its extension (case-insensitive); see the file comment.
/// A .pvtu read by pieces may give this process an empty grid: whether the
/// whole mesh is empty is then for the caller to find out.
inline MeshFile Read(const std::string& path, const TimeChoice& choice, const PieceChoice& piece)
{
  MeshFile res;
  if (std::error_code ec; !std::filesystem::is_regular_file(path, ec) || !std::ifstream(path))
  {
    res.Error = "cannot open '" + path + "'";
    return res;
  }
  const std::string p = Lower(path);
  if (EndsWith(p, ".pvd") || IsExodus(path))
  {
    res = EndsWith(p, ".pvd") ? ReadPVD(path, choice) : ReadExodus(path, choice);
    if (res.Grid)
    {
      res.Grid = Share(res.Grid, piece);
    }
    return res;
  }
  const bool steps = choice.TimeStep > 0 || std::isfinite(choice.Time);
  vtkSmartPointer<vtkAlgorithm> reader = EndsWith(p, ".vtu")
    ? NamedReader<vtkXMLUnstructuredGridReader>(path)
    : EndsWith(p, ".pvtu") ? NamedReader<vtkXMLPUnstructuredGridReader>(path)
    : EndsWith(p, ".vtm")  ? NamedReader<vtkXMLMultiBlockDataReader>(path)
    : EndsWith(p, ".vtk")  ? NamedReader<vtkUnstructuredGridReader>(path)
                           : nullptr;
  if (!reader)
  {
    res.Error = "'" + path + "' is not a file cqrender reads (.vtu, .pvtu, .vtm, .pvd, .vtk, " +
      "Exodus .e/.exo/.ex2)";
    return res;
  }
  if (steps)
  {
    res.Error =
      "'" + path + "' has no time steps; --time and --time-step are for .pvd and " + "Exodus files";
    return res;
  }
  vtkNew<ErrorCatcher> catcher;
  catcher->Watch(reader);
  // A .pvtu's pieces are shared out by the reader itself: each process reads
  // only its own files.
  const bool byPieces = piece.NumberOfPieces > 1 && EndsWith(p, ".pvtu");
  if (byPieces)
  {
    reader->UpdatePiece(piece.Piece, piece.NumberOfPieces, 0);
  }
  else
  {
    reader->Update();
  }
  if (!catcher->Message.empty())
  {
    res.Error = "cannot read '" + path + "': " + catcher->Message;
    return res;
  }
  vtkDataObject* data = reader->GetOutputDataObject(0);
  res.Grid = Flatten(data, path, res.Error);
  if (res.Grid && !byPieces && res.Grid->GetNumberOfPoints() == 0)
  {
    res.Grid = nullptr;
    res.Error = "'" + path + "' holds an empty mesh (no points)";
  }
  if (res.Grid && !byPieces)
  {
    res.Grid = Share(res.Grid, piece);
  }
  return res;
}
} // namespace cqread

#endif
