// SPDX-License-Identifier: BSD-3-Clause
// cqrender: render or cut a mesh of curved quadratic tetrahedra from the
// command line, or describe it (--info). With no input file it uses the
// built-in default scene, the paper's Figure 8 (320 twisted curved
// tetrahedra). `cqrender --help` lists the options. Under an MPI launcher
// (mpirun) the processes share the mesh out and render it together.
#include "cqExampleUtil.h"
#include "cqLegend.h"
#include "cqReadMesh.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkCellTypes.h"
#include "vtkColorTransferFunction.h"
#include "vtkCommand.h"
#include "vtkCommunicator.h"
#include "vtkContourValues.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkGenericCell.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkLogger.h"
#include "vtkMPIController.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkOutputWindow.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLImageDataWriter.h"
#include "vtkXMLUnstructuredGridReader.h"
#include "vtk_mpi.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#ifdef _WIN32
#include <io.h>
#else
#include <unistd.h>
#endif
#ifdef __linux__
#include <sched.h>
#endif

namespace
{
const char* kUsage = R"(usage: cqrender [options] [mesh file]

Renders a mesh of curved quadratic tetrahedra (VTK_QUADRATIC_TETRA, 10-point
VTK_LAGRANGE_TETRAHEDRON / VTK_BEZIER_TETRAHEDRON, VTK_TETRA) exactly, cuts it
with a plane, or describes it (--info). Without a file: the paper's Figure 8
twisted mesh. Files: .vtu, .pvtu (every piece), .vtm (every unstructured
block), .pvd (one time step, every part), legacy .vtk, Exodus II (.e, .exo,
.ex2, .exii, .g, .gen: every element block and result).

input
  --array NAME           point array to show (default: the active scalars)
  --cell-array NAME      cell array to show (a constant per element)
  --component K          component K of a vector array (default: magnitude)
  --skip-unsupported     leave out unsupported 3D cells instead of failing
  --skip-invalid         leave out inverted elements instead of failing
  --info                 print the cell types, bounds, arrays (association,
                         components, ranges) and validity (inverted elements
                         and where they are); renders nothing
  --time-step N          .pvd and Exodus: time step N (from 0; default 0)
  --time T               .pvd and Exodus: the time step nearest time T
camera (default: the tetrahedra in view from +z, 30 degree perspective; faces,
edges and the cells --skip-unsupported and --skip-invalid leave out are not
framed)
  --azimuth DEG --elevation DEG --zoom F
  --position X,Y,Z --focal X,Y,Z --view-up X,Y,Z
  --parallel             parallel projection
look (default: a file's exact curved surface, lit and coloured by the array,
with the legend, or, without any array, in light gray with the element edges;
the default scene: its volume)
  --surface              the surface: the mesh's exact curved boundary, lit
                         by a headlight, coloured by the array
  --edges                the surface with the element edges drawn on it
                         (black; implies --surface)
  --edge-width W         their width in pixels, in (0, 1000] (default 1;
                         implies --edges)
  --volume               the emission-absorption volume (--tf, --opacity)
  --shade                the volume lit by a headlight with the exact gradient
                         normals (implies --volume; the exact method only)
  --blend composite|mip|minip|average
                         how the volume becomes a pixel: the emission-
                         absorption integral (default), or the exact largest,
                         smallest or mean (by length) value along the ray
                         through the transfer function (its opacity as a
                         plain opacity)
  --iso V1,V2,...        iso surfaces of the volume at these values (in the
                         array's units), lit, coloured by the colour map
  --iso-opacity A        their opacity, in (0, 1] (default 1 for one value,
                         0.4 for several, so nested shells show through)
transfer function (its colour map colours every look; its opacity is the
volume's: the surface has none, --iso has --iso-opacity, and --unit-distance
is the emission-absorption volume's alone)
  --tf ramp|peaks|paper  ramp: opacity 0.2 -> --opacity over the range and
                         the cool-to-warm colour map (default for files);
                         peaks: narrow peaks at --peaks values of --width,
                         cool to warm; paper: the paper's peaks and colour
                         map (default scene)
  --peaks V1,V2,...      peak values (default: 5 evenly over the range)
  --width W              peak half width (default: 1% of the range)
  --opacity A            peak / ramp-top opacity (default 0.8)
  --range LO,HI          field range of the colour map (default: data range)
  --unit-distance U      opacity unit distance (default: diagonal / 20)
image and accuracy
  --size WxH             image size (default 766x717)
  --method exact|paper|sampled   (default exact; paper and sampled draw only
                         the emission-absorption volume)
  --tessellation N       paper method: N x N triangles per face (default {tessellation})
  --step D               paper/sampled: sample distance (default diagonal/500)
  --max-error E          exact: bound on every pixel's RGBA error, in
                         [1e-8, 0.1] ({max-error}; 1/255 is one 8-bit level)
  --field-tol T          exact, expert: field accuracy relative to the range
                         instead of the one --max-error derives
  --integration-tol T    exact, expert: integral tolerance per ray instead of
                         the one --max-error derives
  --threads N            worker threads (default: all cores)
cut instead of render: a PNG of the array through the paper's colour map
(--range), black outside the mesh; a plane that misses the mesh is an error;
the summary line says where the image's x and y axes point; the look flags
above do not apply
  --slice x=V            the plane x = V (also y=V, z=V), the smallest
                         rectangle in it that covers the tetrahedra's bounds
  --slice normal=NX,NY,NZ[,origin=X,Y,Z]
                         the plane through origin (default: the centre of
                         those bounds), the rectangle likewise
  --cut OX,OY,OZ,P1X,P1Y,P1Z,P2X,P2Y,P2Z
                         the rectangle from origin O to corners P1 and P2
                         (vtkPlaneSource convention)
  --resolution NXxNY     cut samples (default {cut-samples} along the rectangle's
                         longer side, square samples)
output
  --output FILE.png, -o FILE.png
                         image (default out/default.png or out/<mesh>.png;
                         a cut: out/default-cut.png or out/<mesh>-cut.png)
  --vti FILE.vti         also write the image data (render: RGBA, Colors;
                         cut: the array and vtkValidPointMask)
  --legend, --no-legend  a colour legend in the PNG, at its right edge (on by
                         default for files; images under 200 x 120 get none)
  --quiet                no progress bar (drawn only when stderr is a
                         terminal; warnings are always shown)
  --help                 this text
under mpirun (MPI starts only under a launcher: mpirun, mpiexec, srun)
  mpirun -np N cqrender [options] [mesh file]
                         the N ranks render or cut the mesh together, with
                         every option above. Each rank reads its own pieces
                         of a .pvtu (with more ranks than pieces some read
                         none); any other file (and the default scene) every
                         rank reads whole, keeping a block of consecutive
                         cells (--info: rank 0 keeps them all). Framing, the
                         array, its range and --info are the whole mesh's;
                         the image is one process's to within 2 x
                         --max-error. Rank 0 alone prints, draws the
                         progress bar and writes the files. A failure on any
                         rank ends every rank with status 1 and one error;
                         one naming "rank R of N" is about that rank's piece
                         (cell ids are the piece's). --threads defaults to
                         the cores of a node shared among its ranks.
)";

/// Samples along the longer side of a cut's rectangle unless --resolution.
constexpr int kCutSamples = 512;

struct Options
{
  std::string Input, Array, CellArray, Output, Vti, Tf;
  int Component = -1;
  bool SkipUnsupported = false, SkipInvalid = false, Parallel = false, Quiet = false;
  bool Info = false;
  int Legend = -1; // -1: on for files
  cqread::TimeChoice Time;
  double Azimuth = 0, Elevation = 0, Zoom = 1;
  std::vector<double> Position, Focal, ViewUp, Peaks, Range;
  double Width = -1, Opacity = -1, UnitDistance = -1;
  int W = 766, H = 717, NX = 0, NY = 0; // NX = 0: the cut's default resolution
  std::string Method = "exact";
  int Tessellation, Threads = 0;
  double Step = 0, MaxError, FieldTol, IntegrationTol;
  // A cut: Cut (nine numbers), or a plane (--slice): normal and, optionally, origin.
  std::vector<double> Cut, SliceNormal, SliceOrigin;
  int SliceAxis = -1; // --slice x=V (0), y=V (1), z=V (2): SliceOrigin[SliceAxis] = V
  bool Cutting() const { return !this->Cut.empty() || !this->SliceNormal.empty(); }
  // The look: --surface (or --edges, --edge-width, which imply it), --volume,
  // --blend, --iso. Empty / -1: not given.
  bool Surface = false, Edges = false, Volume = false, Shade = false;
  double EdgeWidth = -1, IsoOpacity = -1;
  std::vector<double> Iso;
  std::string Blend;
  // The flags as typed, for the conflicts' messages: the first one that asked
  // for the surface, the first look flag of any kind, the cut's.
  std::string SurfaceFlag, LookFlag, CutFlag;

  Options()
  {
    // The filter's own defaults, so the options and --help cannot drift from them.
    vtkNew<vtkCurvedQuadraticRayCaster> defaults;
    this->Tessellation = defaults->GetTessellationLevel();
    this->MaxError = defaults->GetMaximumError();
    this->FieldTol = defaults->GetFieldTolerance();
    this->IntegrationTol = defaults->GetIntegrationTolerance();
  }
};

/// kUsage with the {placeholders} filled from the defaults in o.
std::string Usage(const Options& o)
{
  std::string u = kUsage;
  auto fill = [&u](const std::string& key, double v)
  {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    const size_t at = u.find(key);
    if (at != std::string::npos)
    {
      u.replace(at, key.size(), b);
    }
  };
  fill("{tessellation}", o.Tessellation);
  fill("{max-error}", o.MaxError);
  fill("{cut-samples}", kCutSamples);
  return u;
}

/// The processes of a run under an MPI launcher. MPI starts only when the
/// launcher's environment says so, so a plain run never initialises it; with
/// one process (no launcher, or -np 1) everything below is a no-op.
struct Processes
{
  vtkSmartPointer<vtkMPIController> Controller; // null without a launcher
  int Rank = 0;
  int Size = 1;
  // How many processes hold cells (taken as many until the mesh is read).
  // With one, its cell ids are the whole mesh's, and messages need not name
  // its rank.
  int Holders = 1 << 30;
  // The mesh's cells when each process keeps a block of a file's cells (the
  // block of rank R starts at R * BlockCells / Size), else -1.
  long long BlockCells = -1;
  bool Solo = false; // rank 0 is writing the outputs while the others wait (EndSolo)
  bool Many() const { return this->Size > 1; }
  bool Root() const { return this->Rank == 0; }
};
Processes Procs;

/// Open MPI's mpirun, PMIx launchers (srun --mpi=pmix) and PMI ones (MPICH's
/// hydra, srun) each set one of these in every process they start.
bool UnderLauncher()
{
  for (const char* v : { "OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE" })
  {
    if (std::getenv(v))
    {
      return true;
    }
  }
  return false;
}

void StartProcesses(int* argc, char*** argv)
{
  if (!UnderLauncher())
  {
    return;
  }
  Procs.Controller = vtkSmartPointer<vtkMPIController>::New();
  Procs.Controller->Initialize(argc, argv);
  // The filters take the global controller when they are made.
  vtkMultiProcessController::SetGlobalController(Procs.Controller);
  Procs.Rank = Procs.Controller->GetLocalProcessId();
  Procs.Size = Procs.Controller->GetNumberOfProcesses();
}

void StopProcesses()
{
  std::fflush(stdout);
  std::fflush(stderr);
  if (Procs.Controller)
  {
    vtkMultiProcessController::SetGlobalController(nullptr);
    Procs.Controller->Finalize();
    Procs.Controller = nullptr;
  }
}

/// Every exit goes through here: a process that left without finalising MPI
/// would make mpirun print a page about it (and kill the others).
[[noreturn]] void Exit(int status)
{
  StopProcesses();
  std::exit(status);
}

/// Rank 0 alone writes the outputs; the others wait here for its outcome, so
/// that a failure to write still ends every process with status 1. Rank 0
/// passes `ok`; Fail passes false for it.
void EndSolo(bool ok = true)
{
  if (!Procs.Many())
  {
    return;
  }
  Procs.Solo = false;
  int status = ok ? 1 : 0;
  Procs.Controller->Broadcast(&status, 1, 0);
  if (!status && !Procs.Root())
  {
    Exit(1); // rank 0 says why
  }
}

/// A progress bar line that has not ended yet: a failure ends it first, so
/// the error stays a line of its own.
bool ProgressLineOpen = false;

/// A message naming cell ids of rank R's piece, with where that piece starts
/// in the file when the processes keep blocks of the file's cells.
std::string WithFileIds(const std::string& text)
{
  int r = -1;
  if (Procs.BlockCells < 0 || text.find("cell id") == std::string::npos ||
    std::sscanf(text.c_str(), "rank %d of", &r) != 1 || r <= 0 || r >= Procs.Size)
  {
    return text;
  }
  return text + " (rank " + std::to_string(r) + "'s cell ids count from the file's cell " +
    std::to_string(r * Procs.BlockCells / Procs.Size) + ")";
}

/// Ends the run with one error line (rank 0's). Under MPI every process must
/// call it at the same point (the failures that only some processes see are
/// agreed first, AgreeError), or rank 0 alone while writing (EndSolo).
[[noreturn]] void Fail(const std::string& msg)
{
  if (Procs.Solo)
  {
    EndSolo(false);
  }
  if (Procs.Root())
  {
    if (ProgressLineOpen)
    {
      std::fputc('\n', stderr);
    }
    std::fprintf(stderr, "cqrender: error: %s\n", WithFileIds(msg).c_str());
  }
  Exit(1);
}

// Collective steps over the processes: every process calls each of them at
// the same point of the run, whatever its piece (an empty one included).

/// `text` of process `root` on every process.
void BroadcastText(std::string& text, int root)
{
  if (!Procs.Many())
  {
    return;
  }
  vtkIdType n = static_cast<vtkIdType>(text.size());
  Procs.Controller->Broadcast(&n, 1, root);
  text.resize(static_cast<size_t>(n));
  if (n > 0)
  {
    Procs.Controller->Broadcast(&text[0], n, root);
  }
}

/// Every process's `text`, in rank order, on rank 0 (elsewhere: empty).
std::vector<std::string> GatherText(const std::string& text)
{
  if (!Procs.Many())
  {
    return { text };
  }
  const int n = Procs.Size;
  vtkIdType size = static_cast<vtkIdType>(text.size());
  std::vector<vtkIdType> sizes(static_cast<size_t>(n), 0), offsets(static_cast<size_t>(n), 0);
  Procs.Controller->Gather(&size, sizes.data(), 1, 0);
  vtkIdType total = 0;
  for (int r = 0; r < n; ++r)
  {
    offsets[r] = total;
    total += sizes[r];
  }
  std::vector<char> all(static_cast<size_t>(std::max<vtkIdType>(total, 1)));
  std::vector<char> mine(text.begin(), text.end());
  mine.push_back('\0'); // a valid pointer for an empty text
  Procs.Controller->GatherV(mine.data(), all.data(), size, sizes.data(), offsets.data(), 0);
  std::vector<std::string> texts;
  for (int r = 0; Procs.Root() && r < n; ++r)
  {
    texts.emplace_back(all.data() + offsets[r], static_cast<size_t>(sizes[r]));
  }
  return texts;
}

/// Sums over the processes, in place.
void SumOverRanks(long long* v, int n)
{
  if (Procs.Many())
  {
    std::vector<long long> sums(static_cast<size_t>(n));
    Procs.Controller->AllReduce(v, sums.data(), n, vtkCommunicator::SUM_OP);
    std::copy(sums.begin(), sums.end(), v);
  }
}

long long SumOverRanks(long long v)
{
  SumOverRanks(&v, 1);
  return v;
}

/// The lowest rank for which `mine` holds (Size when none).
int LowestRank(bool mine)
{
  int r = mine ? Procs.Rank : Procs.Size, lowest = r;
  if (Procs.Many())
  {
    Procs.Controller->AllReduce(&r, &lowest, 1, vtkCommunicator::MIN_OP);
  }
  return lowest;
}

/// The union of n intervals [lo[k], hi[k]] over the processes that `have`
/// them, in place; false (left as they are) when none has. An empty interval
/// (lo > hi, as VTK's ranges of no value are) changes nothing.
bool UnionOverRanks(double* lo, double* hi, int n, bool have)
{
  if (!Procs.Many())
  {
    return have;
  }
  // Maxima of -lo and hi: one reduction for both, and a count of the holders.
  std::vector<double> send(static_cast<size_t>(2 * n + 1)), recv(send.size());
  for (int k = 0; k < n; ++k)
  {
    send[k] = have ? -lo[k] : -std::numeric_limits<double>::infinity();
    send[n + k] = have ? hi[k] : -std::numeric_limits<double>::infinity();
  }
  send[2 * n] = have ? 1 : 0;
  Procs.Controller->AllReduce(send.data(), recv.data(), 2 * n + 1, vtkCommunicator::MAX_OP);
  if (recv[2 * n] == 0)
  {
    return false;
  }
  for (int k = 0; k < n; ++k)
  {
    lo[k] = -recv[k];
    hi[k] = recv[n + k];
  }
  return true;
}

/// VTK bounds (xmin, xmax, ...) united over the processes that have them.
bool UnionBounds(double b[6], bool have)
{
  double lo[3] = { b[0], b[2], b[4] }, hi[3] = { b[1], b[3], b[5] };
  if (!UnionOverRanks(lo, hi, 3, have))
  {
    return false;
  }
  for (int a = 0; a < 3; ++a)
  {
    b[2 * a] = lo[a];
    b[2 * a + 1] = hi[a];
  }
  return true;
}

/// `text` without a leading "rank R of N: " when one process holds every
/// cell: the ids in it are then the whole mesh's, as one process says them.
std::string Unranked(const std::string& text)
{
  if (Procs.Holders > 1 || text.compare(0, 5, "rank ") != 0)
  {
    return text;
  }
  size_t at = 5;
  for (const char* part : { "0123456789", " of ", "0123456789", ": " })
  {
    const std::string p = part;
    const size_t end = p[0] == '0' ? text.find_first_not_of(p, at) : at + p.size();
    if (end == std::string::npos || end == at ||
      (p[0] != '0' && text.compare(at, p.size(), p) != 0))
    {
      return text;
    }
    at = end;
  }
  return text.substr(at);
}

/// The run's error from each process's own ("" for none): "" when no process
/// failed; else the text of the lowest failing rank R, as it is when every
/// process that `checked` failed with that same text (the file's or the
/// flags' fault, which one process would report alike) or when R holds every
/// cell, else as "rank R of N: text" (a fault of R's piece).
std::string AgreeError(const std::string& local, bool checked = true)
{
  if (!Procs.Many())
  {
    return local;
  }
  const bool failed = !local.empty();
  const int lowest = LowestRank(failed);
  if (lowest == Procs.Size)
  {
    return "";
  }
  std::string text = local;
  BroadcastText(text, lowest);
  long long counts[3] = { checked ? 1 : 0, failed ? 1 : 0, failed && local != text ? 1 : 0 };
  SumOverRanks(counts, 3);
  if ((counts[0] == counts[1] && counts[2] == 0) || Procs.Holders <= 1)
  {
    return Unranked(text);
  }
  return "rank " + std::to_string(lowest) + " of " + std::to_string(Procs.Size) + ": " + text;
}

/// Fails every process with the agreed error, if there is one.
void FailIfAny(const std::string& local, bool checked = true)
{
  const std::string error = AgreeError(local, checked);
  if (!error.empty())
  {
    Fail(error);
  }
}

/// The texts of every process merged for rank 0 to print: one that every
/// process has is printed once as it is; the others once per rank that has
/// them, as "rank R of N: text" (they are about its piece), unless one
/// process holds every cell. One process: its texts.
std::vector<std::string> MergeTexts(const std::vector<std::string>& mine)
{
  if (!Procs.Many())
  {
    return mine;
  }
  std::string joined;
  for (const std::string& t : mine)
  {
    joined += t + '\n';
  }
  std::vector<std::vector<std::string>> byRank;
  for (const std::string& all : GatherText(joined))
  {
    byRank.emplace_back();
    std::stringstream ss(all);
    for (std::string t; std::getline(ss, t);)
    {
      byRank.back().push_back(t);
    }
  }
  auto everywhere = [&byRank](const std::string& t)
  {
    return std::all_of(byRank.begin(), byRank.end(),
      [&t](const std::vector<std::string>& v)
      { return std::find(v.begin(), v.end(), t) != v.end(); });
  };
  std::vector<std::string> merged;
  for (size_t r = 0; r < byRank.size(); ++r)
  {
    const std::string rank =
      "rank " + std::to_string(r) + " of " + std::to_string(Procs.Size) + ": ";
    for (const std::string& t : byRank[r])
    {
      // The filters name the rank in some messages already.
      const bool named = t.compare(0, rank.size(), rank) == 0;
      const std::string line = Procs.Holders <= 1 ? Unranked(t)
        : everywhere(t) || named                  ? t
                                                  : rank + t;
      if (std::find(merged.begin(), merged.end(), line) == merged.end())
      {
        merged.push_back(line);
      }
    }
  }
  return merged;
}

std::vector<double> ParseList(const std::string& s, size_t n, const char* what)
{
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x))
    {
      Fail(std::string("bad number '") + item + "' in " + what);
    }
    v.push_back(x);
  }
  if (n && v.size() != n)
  {
    Fail(std::string(what) + " needs " + std::to_string(n) + " comma-separated numbers");
  }
  return v;
}

/// A whole number in [lo, hi]: "2.7", "1e300", "-3" or "12abc" are errors
/// naming the flag and its range (never a cast out of range).
int ParseInt(const std::string& s, const char* what, long long lo, long long hi)
{
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno == ERANGE || v < lo || v > hi)
  {
    Fail(std::string(what) + " needs a whole number in [" + std::to_string(lo) + ", " +
      std::to_string(hi) + "], not '" + s + "'");
  }
  return static_cast<int>(v);
}

/// WxH with both in [1, 2^26] (the ray caster's pixel limit bounds the product).
void ParseSize(const std::string& s, int& w, int& h, const char* what)
{
  const size_t x = s.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= s.size())
  {
    Fail(std::string(what) + " needs WxH, e.g. 800x600, not '" + s + "'");
  }
  w = ParseInt(s.substr(0, x), what, 1, 1 << 26);
  h = ParseInt(s.substr(x + 1), what, 1, 1 << 26);
}

double ParseNumber(const std::string& s, const char* what)
{
  return ParseList(s, 1, what)[0];
}

/// A number > 0 (unit distance, zoom, peak width).
double ParsePositive(const std::string& s, const char* what)
{
  const double v = ParseNumber(s, what);
  if (!(v > 0))
  {
    Fail(std::string(what) + " needs a number > 0, not '" + s + "'");
  }
  return v;
}

/// --slice x=V (y=, z=) or normal=NX,NY,NZ[,origin=X,Y,Z].
void ParseSlice(const std::string& s, Options& o)
{
  const std::string form =
    "--slice needs x=V, y=V, z=V or normal=NX,NY,NZ[,origin=X,Y,Z], not '" + s + "'";
  if (s.size() > 2 && s[1] == '=' && (s[0] == 'x' || s[0] == 'y' || s[0] == 'z'))
  {
    o.SliceAxis = s[0] - 'x';
    o.SliceNormal = { 0, 0, 0 };
    o.SliceNormal[o.SliceAxis] = 1;
    o.SliceOrigin = { 0, 0, 0 };
    o.SliceOrigin[o.SliceAxis] = ParseNumber(s.substr(2), "--slice");
    return;
  }
  if (s.compare(0, 7, "normal=") != 0)
  {
    Fail(form);
  }
  std::string normal = s.substr(7);
  const size_t at = normal.find(",origin=");
  if (at != std::string::npos)
  {
    o.SliceOrigin = ParseList(normal.substr(at + 8), 3, "--slice origin=");
    normal.erase(at);
  }
  else if (normal.find('=') != std::string::npos)
  {
    Fail(form);
  }
  o.SliceNormal = ParseList(normal, 3, "--slice normal=");
  if (o.SliceNormal[0] == 0 && o.SliceNormal[1] == 0 && o.SliceNormal[2] == 0)
  {
    Fail("--slice normal=0,0,0 is no direction");
  }
}

/// --edge-width: pixels in (0, 1000] (the ray caster's range).
double ParseEdgeWidth(const std::string& s)
{
  const double w = ParseNumber(s, "--edge-width");
  if (!(w > 0 && w <= 1000))
  {
    Fail("--edge-width needs a width in pixels in (0, 1000], not '" + s + "'");
  }
  return w;
}

/// --iso: one or more values.
std::vector<double> ParseIsoValues(const std::string& s)
{
  std::vector<double> v = ParseList(s, 0, "--iso");
  if (v.empty())
  {
    Fail("--iso needs one or more comma-separated values, e.g. --iso 0.2,0.5");
  }
  return v;
}

/// --iso-opacity: in (0, 1] (0 would draw nothing).
double ParseIsoOpacity(const std::string& s)
{
  const double a = ParseNumber(s, "--iso-opacity");
  if (!(a > 0 && a <= 1))
  {
    Fail("--iso-opacity needs a number in (0, 1], not '" + s + "'");
  }
  return a;
}

/// The look flags that cannot go together, whatever the mesh: one look per
/// run, and a cut is drawn as a cut.
void CheckLookFlags(const Options& o)
{
  if (!o.Blend.empty() && o.Blend != "composite" && o.Blend != "mip" && o.Blend != "minip" &&
    o.Blend != "average")
  {
    Fail("--blend must be composite, mip, minip or average, not '" + o.Blend + "'");
  }
  if (o.Cutting() && !o.LookFlag.empty())
  {
    Fail(o.CutFlag + " and " + o.LookFlag +
      " both given: a cut is drawn as a cut (the look flags are for renders)");
  }
  if (o.IsoOpacity >= 0 && o.Iso.empty())
  {
    Fail("--iso-opacity is the opacity of the --iso surfaces: give --iso V1,V2,... too");
  }
  if (o.Surface && o.Volume)
  {
    Fail("--volume and " + o.SurfaceFlag + " both given: one look per run (" + o.SurfaceFlag +
      " draws the surface)");
  }
  if (o.Surface && !o.Iso.empty())
  {
    Fail(o.SurfaceFlag +
      " and --iso both given: one look per run (--iso draws iso surfaces inside "
      "the volume, " +
      o.SurfaceFlag + " the mesh's boundary)");
  }
  if (o.Surface && !o.Blend.empty() && o.Blend != "composite")
  {
    Fail(o.SurfaceFlag + " and --blend " + o.Blend +
      " both given: one look per run (--blend says how the volume is drawn)");
  }
  if (!o.Iso.empty() && !o.Blend.empty())
  {
    Fail("--iso and --blend both given: --iso is a way of drawing the volume of its own");
  }
}

Options Parse(int argc, char** argv)
{
  Options o;
  bool sliceGiven = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string
    {
      if (i + 1 >= argc)
      {
        Fail(a + " needs a value");
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h")
    {
      if (Procs.Root())
      {
        std::fputs(Usage(o).c_str(), stdout);
      }
      Exit(0);
    }
    else if (a == "--array")
      o.Array = value();
    else if (a == "--cell-array")
      o.CellArray = value();
    else if (a == "--component")
      o.Component = ParseInt(value(), "--component", 0, 1 << 20);
    else if (a == "--skip-unsupported")
      o.SkipUnsupported = true;
    else if (a == "--skip-invalid")
      o.SkipInvalid = true;
    else if (a == "--info")
      o.Info = true;
    else if (a == "--time-step")
      o.Time.TimeStep = ParseInt(value(), "--time-step", 0, 1 << 30);
    else if (a == "--time")
      o.Time.Time = ParseNumber(value(), "--time");
    else if (a == "--legend")
      o.Legend = 1;
    else if (a == "--no-legend")
      o.Legend = 0;
    else if (a == "--azimuth")
      o.Azimuth = ParseNumber(value(), "--azimuth");
    else if (a == "--elevation")
      o.Elevation = ParseNumber(value(), "--elevation");
    else if (a == "--zoom")
      o.Zoom = ParsePositive(value(), "--zoom");
    else if (a == "--position")
      o.Position = ParseList(value(), 3, "--position");
    else if (a == "--focal")
      o.Focal = ParseList(value(), 3, "--focal");
    else if (a == "--view-up")
      o.ViewUp = ParseList(value(), 3, "--view-up");
    else if (a == "--parallel")
      o.Parallel = true;
    else if (a == "--tf")
      o.Tf = value();
    else if (a == "--peaks")
      o.Peaks = ParseList(value(), 0, "--peaks");
    else if (a == "--width")
      o.Width = ParsePositive(value(), "--width");
    else if (a == "--opacity")
      o.Opacity = ParseNumber(value(), "--opacity");
    else if (a == "--range")
      o.Range = ParseList(value(), 2, "--range");
    else if (a == "--unit-distance")
      o.UnitDistance = ParsePositive(value(), "--unit-distance");
    else if (a == "--size")
      ParseSize(value(), o.W, o.H, "--size");
    else if (a == "--method")
      o.Method = value();
    else if (a == "--tessellation")
      o.Tessellation = ParseInt(
        value(), "--tessellation", 1, vtkCurvedQuadraticRayCaster::kMaximumTessellationLevel);
    else if (a == "--step")
      o.Step = ParseNumber(value(), "--step");
    else if (a == "--max-error")
      o.MaxError = ParseNumber(value(), "--max-error");
    else if (a == "--field-tol")
      o.FieldTol = ParseNumber(value(), "--field-tol");
    else if (a == "--integration-tol")
      o.IntegrationTol = ParseNumber(value(), "--integration-tol");
    else if (a == "--threads")
      o.Threads = ParseInt(value(), "--threads", 1, 4096);
    else if (a == "--output" || a == "-o")
      o.Output = value();
    else if (a == "--vti")
      o.Vti = value();
    else if (a == "--cut")
    {
      o.Cut = ParseList(value(), 9, "--cut");
      o.CutFlag = o.CutFlag.empty() ? a : o.CutFlag;
    }
    else if (a == "--slice")
    {
      if (sliceGiven)
      {
        Fail("--slice given twice: one cut per run");
      }
      sliceGiven = true;
      ParseSlice(value(), o);
      o.CutFlag = o.CutFlag.empty() ? a : o.CutFlag;
    }
    else if (a == "--resolution")
      ParseSize(value(), o.NX, o.NY, "--resolution");
    else if (a == "--surface" || a == "--edges" || a == "--edge-width")
    {
      if (a == "--edge-width")
      {
        o.EdgeWidth = ParseEdgeWidth(value());
      }
      o.Surface = true;
      o.Edges = o.Edges || a != "--surface";
      o.SurfaceFlag = o.SurfaceFlag.empty() ? a : o.SurfaceFlag;
      o.LookFlag = o.LookFlag.empty() ? a : o.LookFlag;
    }
    else if (a == "--volume" || a == "--shade" || a == "--blend" || a == "--iso" ||
      a == "--iso-opacity")
    {
      if (a == "--volume" || a == "--shade")
      {
        o.Volume = true;
        o.Shade = o.Shade || a == "--shade";
      }
      else if (a == "--blend")
        o.Blend = value();
      else if (a == "--iso")
        o.Iso = ParseIsoValues(value());
      else
        o.IsoOpacity = ParseIsoOpacity(value());
      o.LookFlag = o.LookFlag.empty() ? a : o.LookFlag;
    }
    else if (a == "--quiet")
      o.Quiet = true;
    else if (!a.empty() && a[0] == '-')
      Fail("unknown option " + a + " (see --help)");
    else if (a.empty())
      Fail("an empty file name was given");
    else if (o.Input.empty())
      o.Input = a;
    else
      Fail("more than one input file given");
  }
  if (o.Opacity != -1 && !(o.Opacity >= 0 && o.Opacity <= 1))
  {
    Fail("--opacity needs a number in [0, 1]");
  }
  if (o.Step < 0)
  {
    Fail("--step needs a distance >= 0 (0: diagonal / 500)");
  }
  if (o.Method != "exact" && o.Method != "paper" && o.Method != "sampled")
  {
    Fail("--method must be exact, paper or sampled");
  }
  if (!o.Tf.empty() && o.Tf != "ramp" && o.Tf != "peaks" && o.Tf != "paper")
  {
    Fail("--tf must be ramp, peaks or paper");
  }
  if (!o.Cut.empty() && sliceGiven)
  {
    Fail("--cut and --slice both given: one cut per run");
  }
  if (!o.Array.empty() && !o.CellArray.empty())
  {
    Fail("--array and --cell-array both given: one array is shown");
  }
  if (o.Time.TimeStep >= 0 && std::isfinite(o.Time.Time))
  {
    Fail("--time and --time-step both given: one time step is shown");
  }
  if (o.Input.empty() && (o.Time.TimeStep >= 0 || std::isfinite(o.Time.Time)))
  {
    Fail("--time and --time-step need a .pvd or Exodus file");
  }
  if (o.Info && (!o.Output.empty() || !o.Vti.empty() || o.Cutting()))
  {
    Fail("--info writes no image: drop --output, --vti, --cut and --slice");
  }
  CheckLookFlags(o);
  return o;
}

/// VTK's output window, silenced: messages of objects nobody observes are
/// not printed (cqrender reports every failure itself, in one line).
class QuietOutputWindow : public vtkOutputWindow
{
public:
  static QuietOutputWindow* New();
  vtkTypeMacro(QuietOutputWindow, vtkOutputWindow);
  void DisplayText(const char*) override {}
  void DisplayErrorText(const char*) override {}
  void DisplayWarningText(const char*) override {}
  void DisplayGenericWarningText(const char*) override {}
  void DisplayDebugText(const char*) override {}
};
vtkStandardNewMacro(QuietOutputWindow);

/// The filters' messages name their C++ settings; cqrender's user types
/// flags, so the flags are named instead.
std::string ForTheCommandLine(std::string text, bool error)
{
  auto replaceAll = [&text](const std::string& from, const std::string& to)
  {
    for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    {
      text.replace(at, from.size(), to);
    }
  };
  static const char* const kSettings[][2] = { { "SkipInvalidCells", "--skip-invalid" },
    { "SkipUnsupportedCells", "--skip-unsupported" }, { "SampleDistance", "--step" },
    { "MaximumError", "--max-error" }, { "FieldTolerance", "--field-tol" },
    { "IntegrationTolerance", "--integration-tol" }, { "TessellationLevel", "--tessellation" },
    { "ImageSize", "--size" }, { "VectorComponent", "--component" },
    { "MaximumNumberOfPixels", "the ray caster's limit" }, { "Iso value", "--iso value" },
    { "EdgeWidth", "--edge-width" }, { "MaximumNumberOfSamples", "the cutter's limit" },
    { "leave it out with AddArrayName", "show another array (--array, --cell-array)" },
    { "SetInputArrayToProcess", "--array or --cell-array" } };
  for (const auto& s : kSettings)
  {
    replaceAll(s[0], s[1]);
  }
  replaceAll("turn --skip-invalid on", "pass --skip-invalid");
  replaceAll("turn --skip-unsupported on", "pass --skip-unsupported");
  if (text.compare(0, 11, "Resolution ") == 0)
  {
    text.replace(0, 10, "--resolution");
  }
  // Where inverted elements come from, and the cure besides leaving them out.
  if (error && text.find("inverted or folded") != std::string::npos &&
    text.find("-optimize_ho") == std::string::npos)
  {
    const std::string hint = "gmsh's default -order 2 output on CAD geometry often has them: "
                             "re-mesh with gmsh's high-order optimisation (-optimize_ho)";
    const std::string skip = "pass --skip-invalid to leave them out";
    const size_t at = text.find(skip);
    if (at != std::string::npos)
    {
      text.insert(at, hint + ", or ");
    }
    else
    {
      text += "; " + hint + ", or " + skip;
    }
  }
  return text;
}

/// Keeps a filter's error (for the tool's one line) and its warnings, which
/// are printed only when the step succeeds: a failing run says one thing.
class MessageCatcher : public vtkCommand
{
public:
  static MessageCatcher* New() { return new MessageCatcher; }
  void Execute(vtkObject*, unsigned long event, void* data) override
  {
    std::string text = data ? static_cast<const char*>(data) : "";
    // VTK's text: "ERROR: In file, line N\nvtkClass (0x...): message\n\n".
    const size_t p = text.find("): ");
    if (p != std::string::npos)
    {
      text = text.substr(p + 3);
    }
    while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
    {
      text.pop_back();
    }
    const bool error = event == vtkCommand::ErrorEvent;
    text = ForTheCommandLine(text, error);
    if (error)
    {
      if (this->Message.empty())
      {
        this->Message = text;
      }
    }
    else if (std::find(this->Printed.begin(), this->Printed.end(), text) == this->Printed.end() &&
      std::find(this->Warnings.begin(), this->Warnings.end(), text) == this->Warnings.end())
    {
      this->Warnings.push_back(text); // once, though a filter updates twice (a cut's probe)
    }
  }
  /// The error on every process when any process has one (the filters agree
  /// on theirs; this also covers one that only some processes saw).
  void Agree() { this->Message = AgreeError(this->Message); }
  /// Fails with the error, if any; else prints and forgets the warnings
  /// (rank 0 prints every process's, MergeTexts).
  void Report()
  {
    this->Agree();
    if (!this->Message.empty())
    {
      Fail(this->Message);
    }
    for (const std::string& w : MergeTexts(this->Warnings))
    {
      if (Procs.Root())
      {
        std::fprintf(stderr, "cqrender: warning: %s\n", WithFileIds(w).c_str());
      }
    }
    this->Printed.insert(this->Printed.end(), this->Warnings.begin(), this->Warnings.end());
    this->Warnings.clear();
  }
  std::string Message;
  std::vector<std::string> Warnings, Printed;
};

bool StderrIsTerminal()
{
#ifdef _WIN32
  return _isatty(_fileno(stderr)) != 0;
#else
  return isatty(fileno(stderr)) != 0;
#endif
}

/// The cores this process may run on (its affinity, which launchers set when
/// they bind processes to cores; the threading back-end uses as many).
int AvailableCores()
{
#ifdef __linux__
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) == 0)
  {
    return CPU_COUNT(&set);
  }
#endif
  return static_cast<int>(std::thread::hardware_concurrency());
}

/// Whether the launcher that started this process writes to a terminal: Open
/// MPI gives its processes a pipe for stderr whatever mpirun's is, and mpirun
/// (the parent of the processes it starts on its own machine) keeps the
/// user's. Linux only; false elsewhere and on other machines of the run.
bool LauncherStderrIsTerminal()
{
#ifdef __linux__
  const std::string fd = "/proc/" + std::to_string(getppid()) + "/fd/2";
  char target[256] = { 0 };
  const ssize_t n = readlink(fd.c_str(), target, sizeof(target) - 1);
  const std::string t(target, n > 0 ? static_cast<size_t>(n) : 0);
  return t.compare(0, 9, "/dev/pts/") == 0 || t.compare(0, 8, "/dev/tty") == 0;
#else
  return false;
#endif
}

/// A progress bar on stderr, shown only once the work has taken a second.
class ProgressBar : public vtkCommand
{
public:
  static ProgressBar* New() { return new ProgressBar; }
  void Execute(vtkObject*, unsigned long, void* data) override
  {
    const double p = *static_cast<double*>(data);
    const double dt =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - this->Start).count();
    if (dt < 1.0 && !this->Shown)
    {
      return;
    }
    this->Shown = true;
    const int percent = static_cast<int>(p * 100);
    if (percent == this->Last)
    {
      return;
    }
    this->Last = percent;
    const int n = static_cast<int>(p * 40);
    std::fprintf(stderr, "\r%s [%-40s] %3d%%", this->What.c_str(), std::string(n, '#').c_str(),
      static_cast<int>(p * 100));
    ProgressLineOpen = p < 1.0;
    if (p >= 1.0)
    {
      std::fputc('\n', stderr);
    }
  }
  /// Ends a line left open (an update that stopped short of 100%).
  void Finish()
  {
    if (ProgressLineOpen)
    {
      std::fputc('\n', stderr);
      ProgressLineOpen = false;
    }
  }
  std::chrono::steady_clock::time_point Start = std::chrono::steady_clock::now();
  bool Shown = false;
  int Last = -1;
  std::string What;
};

/// The file as one grid, this process's piece of it (cqReadMesh.h), or the
/// tool's one-line error (a piece that only some processes fail to read is
/// named by its rank).
cqread::MeshFile ReadMesh(
  const std::string& path, const cqread::TimeChoice& time, const cqread::PieceChoice& piece)
{
  cqread::MeshFile m = cqread::Read(path, time, piece);
  FailIfAny(m.Grid ? std::string() : m.Error);
  return m;
}

std::string Components(int n)
{
  return std::to_string(n) + (n == 1 ? " component" : " components");
}

/// A name as the user would type it after a flag (quoted when it has spaces).
std::string Typed(const std::string& name)
{
  return name.find_first_of(" \t()'") == std::string::npos ? name : "'" + name + "'";
}

/// Every array of the mesh with its association and components, for the
/// messages on a name that is not there.
std::string ArrayList(vtkUnstructuredGrid* grid)
{
  std::string list;
  for (int cell = 0; cell < 2; ++cell)
  {
    vtkFieldData* fd = cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                            : static_cast<vtkFieldData*>(grid->GetPointData());
    for (int k = 0; k < fd->GetNumberOfArrays(); ++k)
    {
      vtkAbstractArray* a = fd->GetAbstractArray(k);
      if (!a || !a->GetName())
      {
        continue;
      }
      list += (list.empty() ? "" : ", ") + std::string("'") + a->GetName() + "' (" +
        (cell ? "cell, " : "point, ") +
        (vtkDataArray::SafeDownCast(a) ? Components(a->GetNumberOfComponents())
                                       : std::string("not numeric")) +
        ")";
    }
  }
  return list.empty() ? "" : "its arrays: " + list;
}

/// The numeric array `name` of the association the flag asks for; a name of
/// the other association says which flag shows it. Null with `error` when
/// there is none.
vtkDataArray* FindArray(
  vtkUnstructuredGrid* grid, const std::string& name, bool cell, std::string& error)
{
  vtkFieldData* want = cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                            : static_cast<vtkFieldData*>(grid->GetPointData());
  vtkFieldData* other = cell ? static_cast<vtkFieldData*>(grid->GetPointData())
                             : static_cast<vtkFieldData*>(grid->GetCellData());
  const std::string assoc = cell ? "cell" : "point", otherAssoc = cell ? "point" : "cell";
  if (vtkDataArray* a = want->GetArray(name.c_str()))
  {
    return a;
  }
  if (vtkAbstractArray* a = want->GetAbstractArray(name.c_str()))
  {
    error = assoc + " array '" + name + "' is not numeric (" + a->GetClassName() + "); " +
      ArrayList(grid);
  }
  else if (vtkDataArray* b = other->GetArray(name.c_str()))
  {
    error = "'" + name + "' is a " + otherAssoc + " array (" +
      Components(b->GetNumberOfComponents()) + "), not a " + assoc + " array: use " +
      (cell ? "--array " : "--cell-array ") + Typed(name);
  }
  else
  {
    const std::string list = ArrayList(grid);
    error = "no " + assoc + " array '" + name + "' in the mesh; " +
      (list.empty() ? "it has no named arrays" : list);
  }
  return nullptr;
}

/// The array a run shows, as every process agrees on it (from the piece of
/// the lowest rank that has cells: an empty piece may have no arrays at all).
struct ShownArray
{
  bool Have = false;  ///< false: no array (the surface in gray)
  bool Cell = false;  ///< a cell array, else a point array
  bool Named = false; ///< false: an unnamed array, shown by its place
  std::string Name;
  int Components = 0;
  const char* NameOrNull() const { return this->Named ? this->Name.c_str() : nullptr; }

  static ShownArray Of(vtkDataArray* a, bool cell)
  {
    ShownArray s;
    s.Have = a != nullptr;
    s.Cell = cell;
    s.Named = a && a->GetName();
    s.Name = s.Named ? a->GetName() : "";
    s.Components = a ? a->GetNumberOfComponents() : 0;
    return s;
  }
  /// This description on every process, from rank `root`'s.
  void Broadcast(int root)
  {
    std::string text = std::string(this->Have ? "1" : "0") + (this->Cell ? "1" : "0") +
      (this->Named ? "1" : "0") + std::to_string(this->Components) + ":" + this->Name;
    BroadcastText(text, root);
    this->Have = text[0] == '1';
    this->Cell = text[1] == '1';
    this->Named = text[2] == '1';
    const size_t colon = text.find(':');
    this->Components = std::atoi(text.substr(3, colon - 3).c_str());
    this->Name = text.substr(colon + 1);
  }
};

/// "point array 'U' (magnitude)", for the summaries.
std::string DescribeArray(const ShownArray& a, int component)
{
  std::string d = std::string(a.Cell ? "cell" : "point") + " array '" + a.Name + "'";
  if (a.Components > 1)
  {
    d += component < 0 ? " (magnitude)" : " (component " + std::to_string(component) + ")";
  }
  return d;
}

std::string Number(double v)
{
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

std::string Interval(double lo, double hi)
{
  return "[" + Number(lo) + ", " + Number(hi) + "]";
}

std::string Vector(const double v[3])
{
  return "(" + Number(v[0]) + ", " + Number(v[1]) + ", " + Number(v[2]) + ")";
}

std::string BoundsText(const double b[6])
{
  return "x " + Interval(b[0], b[1]) + ", y " + Interval(b[2], b[3]) + ", z " +
    Interval(b[4], b[5]);
}

/// The scalar range of the chosen array (magnitude or component), over the
/// whole mesh (`a`: this process's, null when its piece has none).
void ArrayRange(vtkDataArray* a, int component, double range[2])
{
  if (a)
  {
    a->GetRange(range, a->GetNumberOfComponents() == 1 ? 0 : (component < 0 ? -1 : component));
  }
  UnionOverRanks(range, range + 1, 1, a != nullptr);
  if (!(range[1] > range[0]))
  {
    // A constant field (one material id, say) sits in the middle of the map.
    const double w = std::max(1.0, std::abs(range[0]));
    range[0] -= 0.5 * w;
    range[1] += 0.5 * w;
  }
}

/// Removes a file a failed run wrote: a regular file only (a device such as
/// /dev/full stays).
void RemoveOutput(const std::string& path)
{
  std::error_code ec;
  if (!path.empty() && std::filesystem::is_regular_file(path, ec))
  {
    std::filesystem::remove(path, ec);
  }
}

/// The PNG's picture: `image`'s "Colors" (or its active scalars) copied, with
/// the legend of `colors` over [lo, hi] titled `title` drawn in when asked.
vtkSmartPointer<vtkImageData> WithLegend(vtkImageData* image, const char* colorsName, bool legend,
  vtkScalarsToColors* colors, double lo, double hi, const std::string& title)
{
  vtkDataArray* src =
    colorsName ? image->GetPointData()->GetArray(colorsName) : image->GetPointData()->GetScalars();
  auto pixels = vtkSmartPointer<vtkUnsignedCharArray>::New();
  pixels->DeepCopy(src);
  pixels->SetName("Colors");
  auto png = vtkSmartPointer<vtkImageData>::New();
  png->CopyStructure(image);
  png->GetPointData()->SetScalars(pixels);
  int dims[3];
  image->GetDimensions(dims);
  std::string error;
  if (legend && !cqlegend::Draw(pixels, dims[0], dims[1], colors, lo, hi, title, error))
  {
    Fail(error + "; --no-legend leaves it out");
  }
  return png;
}

/// The .vti (if asked for), then the PNG. A failure leaves neither behind, so
/// a failed run never leaves one output without the other.
void WriteOutputs(
  vtkImageData* png, vtkImageData* data, const std::string& output, const std::string& vti)
{
  const char* why = " (does its folder exist, is the disk full?)";
  if (!vti.empty())
  {
    vtkNew<vtkXMLImageDataWriter> vw;
    vw->SetFileName(vti.c_str());
    vw->SetInputData(data);
    if (!vw->Write() || vw->GetErrorCode())
    {
      RemoveOutput(vti);
      Fail("cannot write '" + vti + "'" + why);
    }
  }
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(output.c_str());
  writer->SetInputData(png);
  writer->Write();
  if (writer->GetErrorCode())
  {
    RemoveOutput(output);
    RemoveOutput(vti);
    Fail("cannot write '" + output + "'" + why);
  }
}

/// Whether the filters support cell c, by its type and size: VTK_TETRA, and
/// 10-point quadratic, Lagrange or (weights 1) Bezier tetrahedra. The others
/// are left out (lower-dimensional cells always, other 3D cells with
/// --skip-unsupported) or make the render fail. Validity is not looked at.
bool SupportedCell(vtkUnstructuredGrid* grid, vtkIdType c, vtkIdList* ids, vtkDataArray* weights)
{
  const int type = grid->GetCellType(c);
  grid->GetCellPoints(c, ids);
  const vtkIdType n = ids->GetNumberOfIds();
  switch (type)
  {
    case VTK_TETRA:
      return n == 4;
    case VTK_QUADRATIC_TETRA:
    case VTK_LAGRANGE_TETRAHEDRON:
      return n == 10;
    case VTK_BEZIER_TETRAHEDRON:
      if (n != 10)
      {
        return false;
      }
      for (vtkIdType k = 0; weights && k < n; ++k)
      {
        const vtkIdType id = ids->GetId(k);
        if (id >= 0 && id < weights->GetNumberOfTuples() && weights->GetComponent(id, 0) != 1.0)
        {
          return false;
        }
      }
      return true;
    default:
      return false;
  }
}

/// The bounds of the points the supported cells use: an unused point far away
/// (FE files can keep the nodes of dropped elements), a face or edge written
/// beside the tetrahedra or a cell --skip-unsupported leaves out must not move
/// the view or the unit distance, as they do not move the filters' own
/// default view. Cells --skip-invalid leaves out are taken off afterwards,
/// from the filter's own bounds (GetMeshBounds). `supported` (optional) gets
/// their number. Both are the whole mesh's, over every process's piece.
void FramingBounds(vtkUnstructuredGrid* grid, double bounds[6], vtkIdType* supported = nullptr)
{
  const vtkIdType np = grid->GetNumberOfPoints();
  // 2: used by a supported cell, 1: by other cells only.
  std::vector<char> used(static_cast<size_t>(np), 0);
  vtkNew<vtkIdList> ids;
  vtkDataArray* weights = grid->GetPointData()->GetRationalWeights();
  vtkIdType count = 0;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
  {
    const char mark = SupportedCell(grid, c, ids, weights) ? 2 : 1; // SupportedCell reads the ids
    count += mark == 2 ? 1 : 0;
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      const vtkIdType id = ids->GetId(k);
      if (id >= 0 && id < np)
      {
        used[id] = std::max(used[id], mark);
      }
    }
  }
  count = static_cast<vtkIdType>(SumOverRanks(count));
  if (supported)
  {
    *supported = count;
  }
  // The points of all cells only when no cell is supported: the render fails
  // then and says why, but a view must exist until it does.
  const char least = count > 0 ? 2 : 1;
  bounds[0] = bounds[2] = bounds[4] = 1e300;
  bounds[1] = bounds[3] = bounds[5] = -1e300;
  for (vtkIdType i = 0; i < np; ++i)
  {
    double p[3];
    grid->GetPoint(i, p);
    if (used[i] < least || !std::isfinite(p[0] + p[1] + p[2]))
    {
      continue;
    }
    for (int a = 0; a < 3; ++a)
    {
      bounds[2 * a] = std::min(bounds[2 * a], p[a]);
      bounds[2 * a + 1] = std::max(bounds[2 * a + 1], p[a]);
    }
  }
  if (!UnionBounds(bounds, bounds[0] <= bounds[1]))
  {
    grid->GetBounds(bounds); // no used finite point: the intake will say why
    UnionBounds(bounds, np > 0);
  }
}

/// A filter's GetMeshBounds (this process's elements) over every process's.
void MeshBoundsOverRanks(double bounds[6], vtkUnstructuredGrid* grid)
{
  UnionBounds(bounds, grid->GetNumberOfCells() > 0);
}

/// The length of the diagonal of VTK bounds.
double Diagonal(const double b[6])
{
  return std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
}

std::string Basename(const std::string& path)
{
  std::string b = path.substr(path.find_last_of('/') + 1);
  return b.substr(0, b.find_last_of('.'));
}

/// The ids in a message's "cell ids 4, 17 and 3 more" (the listed ones).
std::vector<vtkIdType> ListedCellIds(const std::string& text)
{
  std::vector<vtkIdType> ids;
  const size_t at = text.find("cell ids ");
  if (at == std::string::npos)
  {
    return ids;
  }
  const char* p = text.c_str() + at + 9;
  while (*p >= '0' && *p <= '9')
  {
    char* end = nullptr;
    ids.push_back(static_cast<vtkIdType>(std::strtoll(p, &end, 10)));
    p = end;
    if (p[0] != ',' || p[1] != ' ')
    {
      break;
    }
    p += 2;
  }
  return ids;
}

/// The light gray of a mesh without arrays.
constexpr double kGray = 0.85;

/// What a render draws, from the look flags, the input and its arrays.
struct Look
{
  int Representation = vtkCurvedQuadraticRayCaster::VOLUME;
  int Blend = vtkCurvedQuadraticRayCaster::COMPOSITE_BLEND;
  bool Edges = false;
  bool Shade = false;     // the lit volume
  bool Gray = false;      // no array: the surface in kGray
  bool ByDefault = false; // no look flag chose it
  double EdgeWidth = 1;
  std::vector<double> Iso; // ascending, distinct
  double IsoOpacity = 1;
};

/// The array shown without --array or --cell-array: the active point
/// scalars, else the first numeric point array, else the first numeric cell
/// array (`cellData` says which); null when the mesh has none.
vtkDataArray* DefaultArray(vtkUnstructuredGrid* grid, bool& cellData)
{
  cellData = false;
  if (vtkDataArray* a = grid->GetPointData()->GetScalars())
  {
    return a;
  }
  for (int cell = 0; cell < 2; ++cell)
  {
    vtkFieldData* fd = cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                            : static_cast<vtkFieldData*>(grid->GetPointData());
    for (int k = 0; k < fd->GetNumberOfArrays(); ++k)
    {
      if (vtkDataArray* a = fd->GetArray(k))
      {
        cellData = cell == 1;
        return a;
      }
    }
  }
  return nullptr;
}

/// The look: what the flags ask for, else a file's lit surface (in gray with
/// the element edges when it has no array) and the default scene's volume
/// (the paper's figure).
Look ResolveLook(const Options& o, bool defaultScene, bool haveArray)
{
  Look l;
  l.ByDefault = !o.Surface && !o.Volume && o.Blend.empty() && o.Iso.empty();
  l.EdgeWidth = o.EdgeWidth > 0 ? o.EdgeWidth : 1;
  l.Shade = o.Shade;
  if (o.Surface || (l.ByDefault && !defaultScene))
  {
    l.Representation = vtkCurvedQuadraticRayCaster::SURFACE;
    l.Gray = !haveArray;
    l.Edges = o.Edges || (l.ByDefault && !haveArray);
    return l;
  }
  if (!o.Iso.empty())
  {
    l.Blend = vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND;
    l.Iso = o.Iso;
    std::sort(l.Iso.begin(), l.Iso.end());
    l.Iso.erase(std::unique(l.Iso.begin(), l.Iso.end()), l.Iso.end());
    l.IsoOpacity = o.IsoOpacity > 0 ? o.IsoOpacity : (l.Iso.size() == 1 ? 1.0 : 0.4);
  }
  else if (o.Blend == "mip")
    l.Blend = vtkCurvedQuadraticRayCaster::MAXIMUM_INTENSITY_BLEND;
  else if (o.Blend == "minip")
    l.Blend = vtkCurvedQuadraticRayCaster::MINIMUM_INTENSITY_BLEND;
  else if (o.Blend == "average")
    l.Blend = vtkCurvedQuadraticRayCaster::AVERAGE_INTENSITY_BLEND;
  return l;
}

/// "surface with element edges (1 px)", "iso surfaces at 0.2, 0.5 (opacity
/// 0.4)": the look, for the summary line and --info.
std::string LookText(const Look& l)
{
  if (l.Representation == vtkCurvedQuadraticRayCaster::SURFACE)
  {
    return std::string("surface") + (l.Gray ? " in light gray" : "") +
      (l.Edges ? " with element edges (" + Number(l.EdgeWidth) + " px)" : "");
  }
  switch (l.Blend)
  {
    case vtkCurvedQuadraticRayCaster::MAXIMUM_INTENSITY_BLEND:
      return "maximum intensity projection";
    case vtkCurvedQuadraticRayCaster::MINIMUM_INTENSITY_BLEND:
      return "minimum intensity projection";
    case vtkCurvedQuadraticRayCaster::AVERAGE_INTENSITY_BLEND:
      return "average intensity projection";
    case vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND:
    {
      std::string t = l.Iso.size() == 1 ? "iso surface at " : "iso surfaces at ";
      for (size_t k = 0; k < l.Iso.size(); ++k)
      {
        t += (k ? ", " : "") + Number(l.Iso[k]);
      }
      return t + " (opacity " + Number(l.IsoOpacity) + ")";
    }
    default:
      return l.Shade ? "lit volume (emission-absorption, headlight)"
                     : "volume (emission-absorption)";
  }
}

/// The settings that do nothing in the chosen look are errors, not silently
/// ignored: the opacity flags off the volume, the unit distance and the
/// sampled methods off the emission-absorption volume, the colour map
/// without an array, iso surfaces of a field constant in each element.
void CheckLookSettings(const Options& o, const Look& look, const ShownArray& array)
{
  const bool surface = look.Representation == vtkCurvedQuadraticRayCaster::SURFACE;
  const bool iso = !surface && look.Blend == vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND;
  const bool composite = !surface && look.Blend == vtkCurvedQuadraticRayCaster::COMPOSITE_BLEND;
  const std::string name = surface ? "surface" : iso ? "iso surfaces" : LookText(look);
  const std::string why = surface && !array.Have
    ? " (the mesh has no array: only its surface is drawn)"
    : surface && look.ByDefault
    ? "; add --volume (a file is drawn as its surface unless --volume, --blend or --iso)"
    : surface ? "; give --volume instead of " + o.SurfaceFlag
              : "";
  const char* opacityFlag = o.Opacity >= 0 ? "--opacity"
    : !o.Peaks.empty()                     ? "--peaks"
    : o.Width > 0                          ? "--width"
    : o.Tf == "peaks"                      ? "--tf peaks"
                                           : nullptr;
  if (!array.Have)
  {
    // Only a surface renders without an array (Run failed otherwise).
    const char* arrayFlag = !o.Tf.empty() ? "--tf"
      : opacityFlag                       ? opacityFlag
      : !o.Range.empty()                  ? "--range"
      : o.UnitDistance > 0                ? "--unit-distance"
      : o.Component >= 0                  ? "--component"
      : o.Legend == 1                     ? "--legend"
                                          : nullptr;
    if (arrayFlag)
    {
      Fail(std::string(arrayFlag) +
        " needs an array to show, and the mesh has none (its surface is drawn in light gray)");
    }
  }
  if (opacityFlag && surface)
  {
    Fail(std::string(opacityFlag) + " shapes the volume's opacity, and the surface has none" + why);
  }
  if (opacityFlag && iso)
  {
    Fail(std::string(opacityFlag) +
      " shapes the volume's opacity: the iso surfaces' opacity is --iso-opacity");
  }
  if (o.UnitDistance > 0 && !composite)
  {
    Fail("--unit-distance is the emission-absorption volume's opacity unit distance: it does "
         "nothing to the " +
      name + why);
  }
  if (o.Shade && !composite)
  {
    Fail("--shade lights the emission-absorption volume, not the " + name +
      " (iso surfaces and the surface are always lit)");
  }
  if (o.Shade && o.Method != "exact")
  {
    Fail("--shade needs --method exact: the lit volume is integrated exactly");
  }
  if (o.Method != "exact" && !composite)
  {
    Fail("--method " + o.Method + " draws the emission-absorption volume only, not the " + name +
      (surface ? why : " (drawn exactly)"));
  }
  if (iso && array.Cell)
  {
    Fail("--iso needs a point array: cell array '" + array.Name +
      "' is constant in each element, which holds no iso surface; --array NAME picks a point "
      "array");
  }
}

/// --info: what the file holds and whether the filters take it, on stdout
/// (by rank 0; every count, bound and range is the whole mesh's, summed or
/// united over the processes' pieces). The validity comes from the cutter's
/// intake, the code every render runs (on the geometry alone, so that an
/// array with NaN does not stop it). `look`: what a render would draw; `ref`:
/// the rank whose piece lists the arrays.
void PrintInfo(vtkUnstructuredGrid* grid, const std::string& name, const std::string& look, int ref)
{
  const bool root = Procs.Root();
  if (root)
  {
    std::printf("cqrender: %s\n", name.c_str());
  }
  double bounds[6];
  vtkIdType supported = 0;
  FramingBounds(grid, bounds, &supported);

  // Cell types: cells and supported cells of each (a type is below 256).
  std::vector<long long> byType(512, 0);
  vtkNew<vtkIdList> ids;
  vtkDataArray* weights = grid->GetPointData()->GetRationalWeights();
  std::vector<char> used(static_cast<size_t>(grid->GetNumberOfPoints()), 0);
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
  {
    const int type = grid->GetCellType(c) & 255;
    ++byType[2 * type];
    byType[2 * type + 1] += SupportedCell(grid, c, ids, weights) ? 1 : 0; // and reads the ids
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      const vtkIdType id = ids->GetId(k);
      if (id >= 0 && id < grid->GetNumberOfPoints())
      {
        used[id] = 1;
      }
    }
  }
  long long counts[3] = { grid->GetNumberOfPoints(), std::count(used.begin(), used.end(), 1),
    grid->GetNumberOfCells() };
  SumOverRanks(counts, 3);
  SumOverRanks(byType.data(), static_cast<int>(byType.size()));
  if (root)
  {
    std::printf("points      %lld (%lld used by the cells)\n", counts[0], counts[1]);
    std::printf("cells       %lld\n", counts[2]);
  }
  bool unsupported = false;
  vtkNew<vtkGenericCell> probe;
  for (int type = 0; type < 256; ++type)
  {
    const long long cells = byType[2 * type], kept = byType[2 * type + 1];
    if (cells == 0)
    {
      continue;
    }
    const char* cls = vtkCellTypes::GetClassNameFromTypeId(type);
    const bool known = std::string(cls) != "UnknownClass";
    int dimension = 3;
    if (known)
    {
      probe->SetCellType(type);
      dimension = probe->GetCellDimension();
    }
    std::string what;
    if (kept == cells)
    {
      what = "supported";
    }
    else if (dimension < 3)
    {
      what = "lower-dimensional, left out";
    }
    else
    {
      unsupported = true;
      what = (kept ? std::to_string(kept) + " supported, the others " : "") +
        std::string("unsupported (--skip-unsupported leaves them out)");
    }
    if (root)
    {
      std::printf("            %lld %s (type %d): %s\n", cells, known ? cls : "unknown cell type",
        type, what.c_str());
    }
  }
  double all[6];
  grid->GetBounds(all);
  UnionBounds(all, grid->GetNumberOfPoints() > 0);
  if (root)
  {
    std::printf("bounds      %s (%s)\n", BoundsText(bounds).c_str(),
      supported ? "the points the supported cells use: the default view"
                : "the points the cells use");
    if (!std::equal(all, all + 6, bounds))
    {
      std::printf("            %s (all points)\n", BoundsText(all).c_str());
    }
  }

  // Arrays: those of rank ref's piece, each described there, its numbers
  // from every piece that has it. One record per array: point or cell, its
  // place, named or not, components (-1: not numeric), whether it holds the
  // rational weights, its name and the start of its line.
  const char field = '\x1f', record = '\x1e';
  std::string list;
  for (int cell = 0; cell < 2 && Procs.Rank == ref; ++cell)
  {
    vtkFieldData* fd = cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                            : static_cast<vtkFieldData*>(grid->GetPointData());
    for (int k = 0; k < fd->GetNumberOfArrays(); ++k)
    {
      vtkAbstractArray* aa = fd->GetAbstractArray(k);
      if (!aa)
      {
        continue;
      }
      vtkDataArray* a = vtkDataArray::SafeDownCast(aa);
      std::string line = std::string(cell ? "cell" : "point") + " '" +
        (aa->GetName() ? aa->GetName() : "(unnamed)") + "': ";
      line += a ? Components(a->GetNumberOfComponents()) + ", " + a->GetDataTypeAsString()
                : std::string(aa->GetClassName()) + ", not numeric";
      const bool isWeights = !cell && a && a == grid->GetPointData()->GetRationalWeights();
      list += std::to_string(cell) + field + std::to_string(k) + field +
        (aa->GetName() ? "1" : "0") + field + std::to_string(a ? a->GetNumberOfComponents() : -1) +
        field + (isWeights ? "1" : "0") + field + (aa->GetName() ? aa->GetName() : "") + field +
        line + record;
    }
  }
  BroadcastText(list, ref);
  bool anyArray = false;
  std::stringstream records(list);
  for (std::string r; std::getline(records, r, record);)
  {
    std::vector<std::string> f;
    std::stringstream fields(r);
    for (std::string x; std::getline(fields, x, field);)
    {
      f.push_back(x);
    }
    f.resize(7);
    const bool cell = f[0] == "1", named = f[2] == "1", isWeights = f[4] == "1";
    const int k = std::atoi(f[1].c_str()), nc = std::atoi(f[3].c_str());
    std::string line = f[6];
    if (nc >= 1)
    {
      // This piece's array of that name (or, unnamed, place) and components.
      vtkFieldData* fd = cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                              : static_cast<vtkFieldData*>(grid->GetPointData());
      vtkDataArray* a = named
        ? fd->GetArray(f[5].c_str())
        : (k < fd->GetNumberOfArrays() && !fd->GetArrayName(k) ? fd->GetArray(k) : nullptr);
      if (a && a->GetNumberOfComponents() != nc)
      {
        a = nullptr;
      }
      // Not finite values, tuples, tuples needed; then the range (nc == 1)
      // or the magnitude's and each component's.
      long long numbers[3] = { 0, 0, 0 };
      const int m = nc == 1 ? 1 : nc + 1;
      std::vector<double> lo(static_cast<size_t>(m), 0), hi(static_cast<size_t>(m), 0);
      if (a)
      {
        for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i)
        {
          for (int c = 0; c < nc; ++c)
          {
            numbers[0] += std::isfinite(a->GetComponent(i, c)) ? 0 : 1;
          }
        }
        numbers[1] = a->GetNumberOfTuples();
        numbers[2] = cell ? grid->GetNumberOfCells() : grid->GetNumberOfPoints();
        for (int j = 0; j < m; ++j)
        {
          double range[2];
          a->GetRange(range, j == 0 ? (nc == 1 ? 0 : -1) : j - 1);
          lo[j] = range[0];
          hi[j] = range[1];
        }
      }
      SumOverRanks(numbers, 3);
      UnionOverRanks(lo.data(), hi.data(), m, a != nullptr);
      line +=
        nc == 1 ? ", range " + Interval(lo[0], hi[0]) : ", magnitude " + Interval(lo[0], hi[0]);
      for (int c = 0; nc > 1 && c < nc; ++c)
      {
        line += (c ? ", " : "; components ") + Interval(lo[c + 1], hi[c + 1]);
      }
      if (numbers[0])
      {
        line += "; " + std::to_string(numbers[0]) + " values not finite (NaN or Inf)";
      }
      if (numbers[1] != numbers[2])
      {
        line += "; " + std::to_string(numbers[1]) + " tuples for " + std::to_string(numbers[2]) +
          (cell ? " cells" : " points");
      }
      if (isWeights)
      {
        line += " (the rational weights)";
      }
    }
    if (root)
    {
      std::printf("%s%s\n", anyArray ? "            " : "arrays      ", line.c_str());
    }
    anyArray = true;
  }
  if (root)
  {
    if (!anyArray)
    {
      std::printf("arrays      none\n");
    }
    std::printf("look        %s\n", look.c_str());
  }

  // Validity: the intake with both skips on, so that it reports every kind.
  vtkNew<vtkUnstructuredGrid> geometry;
  geometry->ShallowCopy(grid);
  geometry->GetPointData()->Initialize();
  geometry->GetCellData()->Initialize();
  if (weights)
  {
    geometry->GetPointData()->SetRationalWeights(weights);
  }
  vtkNew<vtkCurvedQuadraticCutter> intake;
  vtkNew<MessageCatcher> catcher, executiveErrors;
  intake->AddObserver(vtkCommand::ErrorEvent, catcher);
  intake->AddObserver(vtkCommand::WarningEvent, catcher);
  intake->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, executiveErrors);
  intake->SetInputData(geometry);
  intake->SetResolution(2, 2);
  intake->SkipUnsupportedCellsOn();
  intake->SkipInvalidCellsOn();
  intake->Update();
  catcher->Agree();
  auto strip = [](std::string s)
  {
    const std::string prefix = "Input mesh: ";
    return s.compare(0, prefix.size(), prefix) == 0 ? s.substr(prefix.size()) : s;
  };
  std::string inverted;
  std::vector<std::string> intakeLines;
  for (const std::string& w : catcher->Warnings)
  {
    if (w.find("inverted or folded") != std::string::npos)
    {
      inverted = strip(w);
    }
    else if (w.find("lower-dimensional cells") == std::string::npos &&
      w.find("unsupported 3D cells") == std::string::npos)
    {
      intakeLines.push_back(strip(w));
    }
  }
  for (const std::string& line : MergeTexts(intakeLines))
  {
    if (root)
    {
      std::printf("intake      %s\n", line.c_str());
    }
  }
  if (!catcher->Message.empty())
  {
    if (root)
    {
      std::printf(
        "validity    not checked\nrender      fails: %s\n", strip(catcher->Message).c_str());
    }
    return;
  }
  // This piece's inverted elements: the intake's count and ids (it says
  // "skipped" as --info ran it with --skip-invalid), then where each listed
  // one is; the lines of every piece on rank 0.
  std::string invalid;
  if (!inverted.empty())
  {
    const std::string skipped = "skipped ";
    if (inverted.compare(0, skipped.size(), skipped) == 0)
    {
      inverted = inverted.substr(skipped.size());
    }
    invalid = inverted + "\n";
    for (vtkIdType c : ListedCellIds(inverted))
    {
      if (c < 0 || c >= grid->GetNumberOfCells())
      {
        continue;
      }
      grid->GetCellPoints(c, ids);
      double centre[3] = { 0, 0, 0 }, b[6] = { 1e300, -1e300, 1e300, -1e300, 1e300, -1e300 };
      for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
      {
        double p[3];
        grid->GetPoint(ids->GetId(k), p);
        for (int a = 0; a < 3; ++a)
        {
          centre[a] += p[a] / ids->GetNumberOfIds();
          b[2 * a] = std::min(b[2 * a], p[a]);
          b[2 * a + 1] = std::max(b[2 * a + 1], p[a]);
        }
      }
      invalid += "            cell " + std::to_string(c) + ": centre " + Vector(centre) + ", " +
        BoundsText(b) + "\n";
    }
  }
  const std::vector<std::string> invalidByRank = GatherText(invalid);
  if (!root)
  {
    return;
  }
  bool anyInvalid = false;
  for (size_t r = 0; r < invalidByRank.size(); ++r)
  {
    if (invalidByRank[r].empty())
    {
      continue;
    }
    const std::string rank = Procs.Many() && Procs.Holders > 1
      ? "rank " + std::to_string(r) + " of " + std::to_string(Procs.Size) + ": "
      : std::string();
    std::printf("%s%s%s", anyInvalid ? "            " : "validity    ", rank.c_str(),
      invalidByRank[r].c_str());
    anyInvalid = true;
  }
  if (!anyInvalid)
  {
    std::printf("validity    %lld tetrahedra, all valid (det J proven positive over each)\n",
      static_cast<long long>(supported));
  }
  std::string render = "as it is";
  if (unsupported || anyInvalid)
  {
    render = std::string("needs") + (unsupported ? " --skip-unsupported" : "") +
      (anyInvalid ? " --skip-invalid" : "") + " (then leaves those cells out)";
  }
  if (anyInvalid)
  {
    render += "; gmsh's default -order 2 output on CAD geometry often has inverted elements: "
              "re-mesh with its high-order optimisation (-optimize_ho) to draw every cell";
  }
  std::printf("render      %s\n", render.c_str());
}
} // namespace

int Run(int argc, char** argv)
{
  // One line on stderr per failure: the objects cqrender watches hand their
  // messages to it (MessageCatcher); VTK's own log of the others (readers'
  // arrays, writers, executives) would come first, with colour escapes and
  // an information dump, and say the same thing worse. Under MPI every
  // process keeps it so: rank 0 prints for all of them.
  vtkNew<QuietOutputWindow> quiet;
  vtkOutputWindow::SetInstance(quiet);
  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
  const Options o = Parse(argc, argv);
  const bool cutting = o.Cutting();
  // libpng refuses wider or taller images (its user limit), after the work.
  constexpr int kPngMax = 1000000;
  const int pw = cutting ? o.NX : o.W, ph = cutting ? o.NY : o.H;
  if (pw > kPngMax || ph > kPngMax)
  {
    Fail("a PNG image is at most " + std::to_string(kPngMax) + " pixels a side (libpng's limit); " +
      std::to_string(pw) + " x " + std::to_string(ph) + " was asked for");
  }
  if (o.Threads > 0)
  {
    vtkSMPTools::Initialize(o.Threads);
  }
  else if (Procs.Controller)
  {
    // The ranks on one machine share its cores (Open MPI's and MPICH's count
    // of them), and never more than the launcher bound this one to.
    const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
    local = local ? local : std::getenv("MPI_LOCALNRANKS");
    const int ranks = local ? std::max(1, std::atoi(local)) : 1;
    const int cores = static_cast<int>(std::thread::hardware_concurrency());
    const int threads = std::max(1, cores / ranks);
    if (threads < AvailableCores())
    {
      vtkSMPTools::Initialize(threads);
    }
  }
  // This process's piece of the mesh (the whole mesh for one process).
  cqread::PieceChoice piece;
  piece.Piece = Procs.Rank;
  piece.NumberOfPieces = Procs.Size;
  piece.FirstTakesAll = o.Info;
  const bool defaultScene = o.Input.empty();
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  std::string what =
    defaultScene ? "default scene (paper Figure 8, 320 curved tetrahedra)" : o.Input;
  if (defaultScene)
  {
    vtkNew<vtkCurvedQuadraticPaperSource> src;
    src->SetSceneToTwistedCubes();
    src->Update();
    grid = cqread::Share(src->GetOutput(), piece);
  }
  else
  {
    const cqread::MeshFile m = ReadMesh(o.Input, o.Time, piece);
    grid = m.Grid;
    if (m.NumberOfTimeSteps > 0)
    {
      what += " at time step " + std::to_string(m.TimeStep) + " of " +
        std::to_string(m.NumberOfTimeSteps) + " (t = " + Number(m.Time) + ")";
    }
    // A .pvtu read by pieces: only the sum tells whether the mesh is empty.
    if (Procs.Many() && SumOverRanks(grid->GetNumberOfPoints()) == 0)
    {
      Fail("'" + o.Input + "' holds an empty mesh (no points)");
    }
  }
  Procs.Holders = static_cast<int>(SumOverRanks(grid->GetNumberOfCells() > 0 ? 1 : 0));
  if (Procs.Many() && !o.Info && !cqread::EndsWith(cqread::Lower(o.Input), ".pvtu"))
  {
    Procs.BlockCells = SumOverRanks(grid->GetNumberOfCells());
  }
  // The piece that speaks for the mesh where one must (the arrays, their
  // names in messages): the lowest rank's with cells, else with points.
  int ref = LowestRank(grid->GetNumberOfCells() > 0);
  ref = ref < Procs.Size ? ref : LowestRank(grid->GetNumberOfPoints() > 0);
  ref = ref < Procs.Size ? ref : 0;
  const bool checks = grid->GetNumberOfCells() > 0 || Procs.Rank == ref;

  // The array to show: the one asked for, else the active point scalars, the
  // first point array, the first cell array; none: the surface in gray. Each
  // piece with cells must have it; `array` is this piece's (null in an empty
  // piece), `chosen` says which it is on every process.
  vtkDataArray* array = nullptr;
  bool cellData = false;
  std::string error;
  if (checks && !o.CellArray.empty())
  {
    array = FindArray(grid, o.CellArray, true, error);
    cellData = true;
  }
  else if (checks && !o.Array.empty())
  {
    array = FindArray(grid, o.Array, false, error);
  }
  else if (Procs.Rank == ref)
  {
    array = DefaultArray(grid, cellData);
  }
  FailIfAny(error, checks);
  ShownArray chosen = ShownArray::Of(array, cellData);
  chosen.Broadcast(ref);
  if (checks && Procs.Rank != ref && chosen.Have)
  {
    // The default array by rank ref's choice; every array by its components.
    cellData = chosen.Cell;
    vtkFieldData* fd = chosen.Cell ? static_cast<vtkFieldData*>(grid->GetCellData())
                                   : static_cast<vtkFieldData*>(grid->GetPointData());
    array = array    ? array
      : chosen.Named ? fd->GetArray(chosen.Name.c_str())
                     : DefaultArray(grid, cellData);
    const std::string which =
      std::string(chosen.Cell ? "cell" : "point") + " array '" + chosen.Name + "'";
    if (!array || cellData != chosen.Cell)
    {
      error = "its piece has no " + which + ", which rank " + std::to_string(ref) + "'s has";
    }
    else if (array->GetNumberOfComponents() != chosen.Components)
    {
      error = which + " has " + Components(array->GetNumberOfComponents()) + " in its piece, " +
        std::to_string(chosen.Components) + " in rank " + std::to_string(ref) + "'s";
    }
  }
  FailIfAny(error, checks);
  const Look look = ResolveLook(o, defaultScene, chosen.Have);
  if (!chosen.Have && (cutting || look.Representation == vtkCurvedQuadraticRayCaster::VOLUME))
  {
    std::string list = ArrayList(grid);
    BroadcastText(list, ref);
    Fail("the mesh has no numeric point or cell array to show" +
      (list.empty() ? std::string() : "; " + list) +
      (cutting ? std::string()
               : "; without --volume, --blend and --iso its surface is drawn, in light gray"));
  }
  CheckLookSettings(o, look, chosen);
  std::string shown = "no array";
  std::string title;
  if (chosen.Have)
  {
    if (o.Component >= chosen.Components)
    {
      Fail("array '" + chosen.Name + "' has " + Components(chosen.Components) + ": --component " +
        std::to_string(o.Component) + " does not exist");
    }
    shown = DescribeArray(chosen, o.Component);
    title = (chosen.Named ? chosen.Name : std::string("(unnamed)")) +
      (chosen.Components == 1 ? std::string()
          : o.Component >= 0  ? " [" + std::to_string(o.Component) + "]"
                              : " (magnitude)");
  }
  // A gray surface has no colour map, so no legend.
  const bool legend = chosen.Have && (o.Legend == 1 || (o.Legend == -1 && !defaultScene));
  if (o.Info)
  {
    std::string line = LookText(look) + (chosen.Have ? ", " + shown : ": the mesh has no array");
    if (look.ByDefault && !look.Gray)
    {
      line += defaultScene ? " (the default scene's look)"
                           : " (a file's default look; --volume, --blend or --iso draw its volume)";
    }
    PrintInfo(grid, what, line, ref);
    return 0;
  }
  // A cut has a name of its own: it never replaces the render of the same mesh.
  std::string output = o.Output;
  if (output.empty())
  {
    output = "out/" + (defaultScene ? std::string("default") : Basename(o.Input)) +
      (cutting ? "-cut.png" : ".png");
    std::error_code ec;
    if (Procs.Root())
    {
      std::filesystem::create_directories("out", ec); // else the writer says why
    }
  }
  double range[2] = { 0, 1 };
  if (chosen.Have)
  {
    ArrayRange(array, o.Component, range);
  }
  if (o.Range.size() == 2)
  {
    range[0] = o.Range[0];
    range[1] = o.Range[1];
  }
  double bounds[6];
  FramingBounds(grid, bounds);
  double diag = Diagonal(bounds);

  vtkNew<MessageCatcher> catcher;
  vtkNew<ProgressBar> bar;
  // A bar only for a person watching: in a log or a pipe it is noise. Under
  // MPI, rank 0's, if the launcher writes to a terminal.
  const bool showProgress = Procs.Root() && !o.Quiet &&
    (StderrIsTerminal() || (Procs.Controller && LauncherStderrIsTerminal()));

  if (cutting)
  {
    vtkNew<vtkCurvedQuadraticCutter> cutter;
    cutter->AddObserver(vtkCommand::ErrorEvent, catcher);
    cutter->AddObserver(vtkCommand::WarningEvent, catcher);
    vtkNew<MessageCatcher> executiveErrors;
    cutter->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, executiveErrors);
    cutter->SetInputData(grid);
    if (o.SkipInvalid)
    {
      // The plane is fitted to the elements kept: the cutter says which after
      // building its tables (kept for the cut itself).
      cutter->SetSkipUnsupportedCells(o.SkipUnsupported);
      cutter->SetSkipInvalidCells(true);
      cutter->AddArrayName(chosen.NameOrNull());
      cutter->SetResolution(2, 2);
      cutter->Update();
      catcher->Report();
      cutter->GetMeshBounds(bounds);
      MeshBoundsOverRanks(bounds, grid);
    }
    std::string plane;
    vtkNew<vtkPlane> slice;
    if (!o.Cut.empty())
    {
      cutter->SetOrigin(o.Cut[0], o.Cut[1], o.Cut[2]);
      cutter->SetPoint1(o.Cut[3], o.Cut[4], o.Cut[5]);
      cutter->SetPoint2(o.Cut[6], o.Cut[7], o.Cut[8]);
      plane = "--cut rectangle";
    }
    else
    {
      // The cutter fits the rectangle in the plane to the mesh's bounds.
      double origin[3] = { 0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
        0.5 * (bounds[4] + bounds[5]) };
      if (o.SliceAxis >= 0)
      {
        origin[o.SliceAxis] = o.SliceOrigin[o.SliceAxis];
        plane = std::string("plane ") + static_cast<char>('x' + o.SliceAxis) + " = " +
          Number(origin[o.SliceAxis]);
      }
      else
      {
        if (o.SliceOrigin.size() == 3)
        {
          std::copy(o.SliceOrigin.begin(), o.SliceOrigin.end(), origin);
        }
        plane = "plane through " + Vector(origin) + " normal to " + Vector(o.SliceNormal.data());
      }
      slice->SetOrigin(origin);
      slice->SetNormal(o.SliceNormal.data());
      cutter->SetPlane(slice);
    }
    cutter->SetMethod(
      o.Method == "paper" ? vtkCurvedQuadraticCutter::PAPER : vtkCurvedQuadraticCutter::EXACT);
    cutter->SetTessellationLevel(o.Tessellation);
    cutter->SetSkipUnsupportedCells(o.SkipUnsupported);
    cutter->SetSkipInvalidCells(o.SkipInvalid);
    cutter->AddArrayName(chosen.NameOrNull());
    int nx = o.NX, ny = o.NY;
    if (nx == 0)
    {
      // Square samples, kCutSamples along the longer side: the rectangle's
      // sides from an update at 2 x 2 (the mesh tables it builds are kept).
      cutter->SetResolution(2, 2);
      cutter->Update();
      catcher->Report();
      // Under MPI rank 0 alone has the output.
      double s[3];
      cutter->GetOutput()->GetSpacing(s);
      if (Procs.Many())
      {
        Procs.Controller->Broadcast(s, 3, 0);
      }
      const double lu = s[0], lv = s[1];
      nx = ny = kCutSamples;
      if (lu > lv)
      {
        ny = 1 + std::max(1, static_cast<int>(std::lround((kCutSamples - 1) * lv / lu)));
      }
      else if (lv > lu)
      {
        nx = 1 + std::max(1, static_cast<int>(std::lround((kCutSamples - 1) * lu / lv)));
      }
    }
    cutter->SetResolution(nx, ny);
    if (showProgress)
    {
      bar->What = "cqrender: cutting";
      cutter->AddObserver(vtkCommand::ProgressEvent, bar);
    }
    cutter->Update();
    bar->Finish();
    vtkImageData* cut = cutter->GetOutput();
    // A plane beside the mesh would make an all-black image that looks like
    // a result: it is an error, with the bounds to aim at. The cut is rank
    // 0's; every process must know whether it failed.
    catcher->Agree();
    vtkDataArray* mask = cut->GetPointData()->GetArray("vtkValidPointMask");
    long long inside = 0;
    for (vtkIdType i = 0; mask && catcher->Message.empty() && i < mask->GetNumberOfTuples(); ++i)
    {
      inside += mask->GetComponent(i, 0) != 0 ? 1 : 0;
    }
    if (Procs.Many())
    {
      Procs.Controller->Broadcast(&inside, 1, 0);
    }
    if (catcher->Message.empty() && inside == 0)
    {
      Fail("the " + plane + " misses the mesh: none of its " + std::to_string(nx) + " x " +
        std::to_string(ny) + " samples lies inside; the tetrahedra span " + BoundsText(bounds));
    }
    catcher->Report();
    if (!Procs.Root())
    {
      EndSolo(); // rank 0 writes
      return 0;
    }
    Procs.Solo = Procs.Many();
    vtkSmartPointer<vtkImageData> colours =
      cqexample::PaperColors(cut, chosen.NameOrNull(), o.Component, range[0], range[1]);
    if (!colours)
    {
      Fail("the cut has no array '" + chosen.Name + "'");
    }
    vtkNew<vtkColorTransferFunction> paperMap;
    vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(paperMap, range[0], range[1]);
    WriteOutputs(WithLegend(colours, nullptr, legend, paperMap, range[0], range[1], title), cut,
      output, o.Vti);
    EndSolo();
    // Which way is up: the image axes of a fitted plane are the cutter's choice.
    vtkMatrix3x3* d = cut->GetDirectionMatrix();
    const double ax[3] = { d->GetElement(0, 0), d->GetElement(1, 0), d->GetElement(2, 0) };
    const double ay[3] = { d->GetElement(0, 1), d->GetElement(1, 1), d->GetElement(2, 1) };
    std::printf("cqrender: %s, cut %d x %d by the %s, %s, paper colour map over %s, image x along "
                "%s, y along %s, %.1f%% of pixels covered -> %s\n",
      what.c_str(), nx, ny, plane.c_str(), shown.c_str(), Interval(range[0], range[1]).c_str(),
      Vector(ax).c_str(), Vector(ay).c_str(),
      100.0 * inside / std::max<vtkIdType>(1, static_cast<vtkIdType>(nx) * ny), output.c_str());
    return 0;
  }

  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->AddObserver(vtkCommand::ErrorEvent, catcher);
  caster->AddObserver(vtkCommand::WarningEvent, catcher);
  // The executive's own "returned failure" message adds nothing to ours.
  vtkNew<MessageCatcher> executiveErrors;
  caster->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, executiveErrors);
  if (showProgress)
  {
    bar->What = "cqrender: rendering";
    caster->AddObserver(vtkCommand::ProgressEvent, bar);
  }
  caster->SetInputData(grid);
  if (chosen.Have)
  {
    caster->SetInputArrayToProcess(0, 0, 0,
      chosen.Cell ? vtkDataObject::FIELD_ASSOCIATION_CELLS
                  : vtkDataObject::FIELD_ASSOCIATION_POINTS,
      chosen.NameOrNull());
  }
  // Set before the --skip-invalid pass below: a mesh without arrays renders
  // only as a surface. The blend mode comes with the volume property.
  caster->SetRepresentation(look.Representation);
  if (look.Representation == vtkCurvedQuadraticRayCaster::SURFACE)
  {
    caster->SetEdgeVisibility(look.Edges);
    caster->SetEdgeWidth(look.EdgeWidth);
    if (look.Gray)
    {
      caster->SetSurfaceColor(kGray, kGray, kGray);
    }
  }
  if (o.Component >= 0)
  {
    caster->SetVectorMode(vtkCurvedQuadraticRayCaster::COMPONENT);
    caster->SetVectorComponent(o.Component);
  }
  caster->SetMethod(o.Method == "paper" ? vtkCurvedQuadraticRayCaster::PAPER
      : o.Method == "sampled"           ? vtkCurvedQuadraticRayCaster::SAMPLED
                                        : vtkCurvedQuadraticRayCaster::EXACT);
  caster->SetTessellationLevel(o.Tessellation);
  caster->SetSampleDistance(o.Step);
  caster->SetMaximumError(o.MaxError);
  caster->SetFieldTolerance(o.FieldTol);
  caster->SetIntegrationTolerance(o.IntegrationTol);
  caster->SetSkipUnsupportedCells(o.SkipUnsupported);
  caster->SetSkipInvalidCells(o.SkipInvalid);
  // With --skip-invalid, the view frames the elements kept: the caster says
  // which after building its tables at 1 x 1 (kept for the render itself).
  if (o.SkipInvalid)
  {
    caster->SetImageSize(1, 1);
    caster->Update();
    catcher->Report();
    caster->GetMeshBounds(bounds);
    MeshBoundsOverRanks(bounds, grid);
    diag = Diagonal(bounds);
  }

  // Transfer function.
  vtkNew<vtkVolumeProperty> property;
  const std::string tf = !o.Tf.empty() ? o.Tf : (defaultScene ? "paper" : "ramp");
  std::string opacityText;
  if (tf == "paper")
  {
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(defaultScene
        ? vtkCurvedQuadraticPaperSource::TWISTED_CUBES
        : vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON,
      property);
    opacityText = "the paper's opacity peaks";
  }
  else
  {
    // ParaView's default map, bright at both ends: on black, the dark low end
    // of other maps leaves most of a typical field (low stress, say) unseen.
    vtkNew<vtkColorTransferFunction> ctf;
    ctf->SetColorSpaceToDiverging();
    ctf->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
    ctf->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
    vtkNew<vtkPiecewiseFunction> pwf;
    const double span = range[1] - range[0];
    if (tf == "ramp")
    {
      // A floor of 0.2: the whole body shows, the high values stand out.
      const double top = o.Opacity >= 0 ? o.Opacity : 0.8;
      const double floor = std::min(0.2, top);
      pwf->AddPoint(range[0], floor);
      pwf->AddPoint(range[1], top);
      opacityText = "opacity ramp " + Number(floor) + " -> " + Number(top);
    }
    else
    {
      std::vector<double> peaks = o.Peaks;
      if (peaks.empty())
      {
        for (int k = 0; k < 5; ++k)
        {
          peaks.push_back(range[0] + span * (0.1 + 0.2 * k));
        }
      }
      const double w = o.Width > 0 ? o.Width : 0.01 * span;
      pwf->AddPoint(range[0] - span, 0.0);
      for (double p : peaks)
      {
        pwf->AddPoint(p - w, 0.0);
        pwf->AddPoint(p, o.Opacity >= 0 ? o.Opacity : 0.8);
        pwf->AddPoint(p + w, 0.0);
      }
      pwf->AddPoint(range[1] + span, 0.0);
      opacityText = std::to_string(peaks.size()) + " opacity peaks";
    }
    property->SetColor(ctf);
    property->SetScalarOpacity(pwf);
    property->SetScalarOpacityUnitDistance(o.UnitDistance > 0 ? o.UnitDistance : diag / 20);
  }
  if (o.UnitDistance > 0)
  {
    property->SetScalarOpacityUnitDistance(o.UnitDistance);
  }
  property->SetShade(o.Shade ? 1 : 0);
  if (look.Blend == vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND)
  {
    // The layers' opacity is one constant: the colour map alone tells the
    // values apart, and below 1 nested shells show through one another.
    vtkNew<vtkPiecewiseFunction> flat;
    flat->AddPoint(range[0], look.IsoOpacity);
    flat->AddPoint(range[1], look.IsoOpacity);
    property->SetScalarOpacity(flat);
    vtkContourValues* values = property->GetIsoSurfaceValues();
    values->SetNumberOfContours(static_cast<int>(o.Iso.size()));
    for (size_t k = 0; k < o.Iso.size(); ++k)
    {
      values->SetValue(static_cast<int>(k), o.Iso[k]);
    }
  }
  caster->SetBlendMode(look.Blend);
  // The colour map's own range: --tf paper brings the paper's, not the data's.
  double colourRange[2] = { range[0], range[1] };
  if (vtkColorTransferFunction* ctf = property->GetRGBTransferFunction(0))
  {
    ctf->GetRange(colourRange);
  }

  // Camera.
  vtkNew<vtkCamera> camera;
  if (defaultScene && o.Position.empty() && o.Focal.empty())
  {
    vtkCurvedQuadraticPaperSource::ConfigureCamera(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, camera);
  }
  else
  {
    const double c[3] = { 0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
      0.5 * (bounds[4] + bounds[5]) };
    const double r = std::max(0.5 * diag, 1e-300);
    const double d = r / std::sin(vtkMath::RadiansFromDegrees(15.0));
    camera->SetFocalPoint(c);
    camera->SetPosition(c[0], c[1], c[2] + d);
    camera->SetViewUp(0, 1, 0);
    camera->SetParallelScale(r);
  }
  if (o.Focal.size() == 3)
  {
    camera->SetFocalPoint(o.Focal.data());
  }
  if (o.Position.size() == 3)
  {
    camera->SetPosition(o.Position.data());
  }
  if (o.ViewUp.size() == 3)
  {
    camera->SetViewUp(o.ViewUp.data());
  }
  camera->SetParallelProjection(o.Parallel);
  camera->Azimuth(o.Azimuth);
  camera->Elevation(o.Elevation);
  camera->OrthogonalizeViewUp();
  if (o.Zoom > 0 && o.Zoom != 1)
  {
    camera->Zoom(o.Zoom);
  }

  caster->SetCamera(camera);
  caster->SetVolumeProperty(property);
  caster->SetImageSize(o.W, o.H);
  const auto t0 = std::chrono::steady_clock::now();
  caster->Update();
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bar->Finish();
  catcher->Report();
  if (!Procs.Root())
  {
    EndSolo(); // rank 0 has the image and writes it
    return 0;
  }
  Procs.Solo = Procs.Many();
  vtkImageData* image = caster->GetOutput();
  image->GetPointData()->SetActiveScalars("Colors");
  WriteOutputs(WithLegend(image, "Colors", legend, property->GetRGBTransferFunction(0),
                 colourRange[0], colourRange[1], title),
    image, output, o.Vti);
  EndSolo();
  // How much of the image shows the volume (alpha above 1e-3): a quick check
  // that the view and the transfer function show something.
  vtkDataArray* rgba = image->GetPointData()->GetArray("RGBA");
  vtkIdType covered = 0;
  for (vtkIdType i = 0; i < rgba->GetNumberOfTuples(); ++i)
  {
    covered += rgba->GetComponent(i, 3) > 1e-3 ? 1 : 0;
  }
  std::string method = o.Method + " method";
  if (look.Representation == vtkCurvedQuadraticRayCaster::SURFACE)
  {
    method = "exact boundary";
  }
  else if (o.Method == "exact")
  {
    char b[64];
    std::snprintf(b, sizeof b, " (max error %g)", caster->GetMaximumError());
    method += b;
  }
  // The colour map and the opacity, where they apply.
  std::string colouring;
  if (chosen.Have)
  {
    colouring = std::string(", ") + (tf == "paper" ? "paper" : "cool-to-warm") +
      " colour map over " + Interval(colourRange[0], colourRange[1]);
  }
  const bool opacityShown = look.Representation == vtkCurvedQuadraticRayCaster::VOLUME &&
    look.Blend != vtkCurvedQuadraticRayCaster::ISOSURFACE_BLEND;
  if (opacityShown)
  {
    colouring += ", " + opacityText;
  }
  std::printf("cqrender: %s, %s%s, %s, %d x %d, %s, %.3f s, %.1f%% of pixels covered -> %s\n",
    what.c_str(), shown.c_str(), colouring.c_str(), LookText(look).c_str(), o.W, o.H,
    method.c_str(), dt, 100.0 * covered / std::max<vtkIdType>(1, rgba->GetNumberOfTuples()),
    output.c_str());
  return 0;
}

int main(int argc, char** argv)
{
  StartProcesses(&argc, &argv);
  try
  {
    const int status = Run(argc, argv);
    StopProcesses();
    return status;
  }
  catch (const std::bad_alloc&)
  {
    // A file whose header claims more points or cells than memory holds.
    const std::string what = "out of memory (a corrupt file claiming too many points or cells, "
                             "or too large a mesh or image for this machine)";
    if (Procs.Many())
    {
      // One process ran out, the others may be waiting for it anywhere: it
      // says so itself and ends them all.
      std::fprintf(
        stderr, "cqrender: error: rank %d of %d: %s\n", Procs.Rank, Procs.Size, what.c_str());
      std::fflush(stderr);
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
    Fail(what);
  }
}
