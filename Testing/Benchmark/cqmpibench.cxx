// SPDX-License-Identifier: BSD-3-Clause
// cqmpibench: vtkCurvedQuadraticRayCaster in distributed runs. One invocation
// measures one number of ranks (mpirun sets it) and appends its rows to a CSV
// file; a second form turns the rows of every rank count into the report.
//
//   mpirun -np N cqmpibench --csv FILE [--meshes DIR] [--repeats K] [--threads T]
//                           [--size WxH] [--smoke]
//   cqmpibench --report FILE --out FILE.md [--commit TEXT] [--command TEXT]
//
// Scenes, each rendered at 766x717 (cqbench's sizes and looks):
// - strong scaling, the same mesh at every rank count: the paper's twisted
//   mesh (vtkCurvedQuadraticPaperSource, TWISTED_CUBES, Resolution 4: 320
//   tetrahedra) with the paper's camera and cqbench's ramp, and cqbench's
//   cad-4k scene, the gmsh mesh cad-4k.vtk of --meshes (left out, with a
//   message, when --meshes is not given or the file is absent);
// - weak scaling, about 2560 tetrahedra per rank: the twisted mesh at
//   Resolution round(8 N^(1/3)) (it has 5 Resolution^3 tetrahedra).
// Partitions of the cells over the N ranks (one process: the whole mesh):
// - x-slabs: contiguous blocks of the cells sorted by centroid x (a good
//   partition: each piece is one block);
// - kd: recursive bisection at the median centroid along the longest extent,
//   the decomposition whose pieces a ray crosses about N^(1/3) of;
// - interleaved: cell c on rank c mod N, the worst case (every ray meets
//   every rank many times).
//
// Each run: a Barrier, then rank 0's wall time from before Update to after it
// (rank 0 finishes last: the bands end there); the first render (intake, BVH)
// apart, then the median of --repeats warm ones (default 3; 1 when the first
// took over 12 s, to keep the run within ~15 min on 2 cores). Each rank also
// times its tracing, wall and CPU seconds up to the ray caster's progress 1
// after its last tile: CPU time does not count the machine's other load, and
// rank 0's time after the slowest rank's tracing is the compositing. After
// the last render the ranks' statistics are gathered to rank 0 (segments,
// fragments, bytes sent, acceleration memory, input size) and rank 0's image
// is compared with the one-process image of the whole mesh rendered on rank 0
// alone (SetController(nullptr)); the run fails when they differ by more than
// 2 MaximumError (both are within MaximumError of the exact integral).
//
// Threads per rank: --threads, by default the cores divided by the ranks
// (at least 1), so the ranks together use the machine once; a rank that
// mpirun bound to fewer cores runs fewer (and says so).
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqTestUtil.h"

#include "vtkCallbackCommand.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkMPIController.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVersion.h"
#include "vtkVolumeProperty.h"

#include <mpi.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <time.h>
#include <vector>

namespace
{
using Clock = std::chrono::steady_clock;
const double NaN = std::numeric_limits<double>::quiet_NaN();

double Seconds(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

int Cores()
{
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// The cores this process may run on: mpirun binds each rank to one core
/// by default with 1 or 2 ranks, and TBB then runs one thread whatever it is
/// asked for (run with --bind-to none).
int AllowedCores()
{
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0)
  {
    return Cores();
  }
  return std::max(1, CPU_COUNT(&set));
}

std::string Fmt(double v, const char* f = "%.3g")
{
  if (std::isnan(v))
  {
    return "-";
  }
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// Bytes in B, kB, MB, GB (powers of 1000, 3 digits).
std::string Bytes(double v)
{
  if (std::isnan(v))
  {
    return "-";
  }
  const char* units[] = { "B", "kB", "MB", "GB", "TB" };
  int u = 0;
  while (std::fabs(v) >= 1000 && u < 4)
  {
    v /= 1000;
    ++u;
  }
  return Fmt(v, "%.3g") + " " + units[u];
}

/// Seconds as s or ms.
std::string Time(double s)
{
  if (std::isnan(s))
  {
    return "-";
  }
  return s < 0.1 ? Fmt(1e3 * s, "%.3g") + " ms" : Fmt(s, "%.3g") + " s";
}

//------------------------------------------------------------------------------
// Options
//------------------------------------------------------------------------------
struct Options
{
  std::string Csv;     // rows are appended here
  std::string Meshes;  // folder of cqbench's gmsh meshes cad-*.vtk
  std::string Report;  // a CSV to write the report from
  std::string Out;     // the report's markdown file
  std::string Commit;  // as the driver read it when the run started
  std::string Command; // the command line of the whole run, for the report
  int Repeats = 3;
  double SlowFirst = 12; // seconds: a slower first render is followed by one warm render
  int Threads = 0;       // per rank; 0: the cores divided by the ranks
  int W = 766, H = 717;
  bool Smoke = false;
};

//------------------------------------------------------------------------------
// Rows: one per (rank count, scene, partition); the CSV columns are the
// fields' names, so the report reads whatever a run wrote.
//------------------------------------------------------------------------------
struct Row
{
  std::string Scene, Scaling, Partition;
  std::string SameAs; // the partition whose cells per rank these are (its figures), or ""
  double Ranks = NaN, Threads = NaN, Cores = NaN, Resolution = NaN;
  double Elements = NaN, ElementsMax = NaN, W = NaN, H = NaN;
  double First = NaN, Median = NaN, Runs = NaN;
  // Medians over the warm renders: the busiest rank's tracing (wall and CPU
  // seconds from before Update to the last tile), all ranks' tracing CPU,
  // and rank 0's time after the slowest rank's tracing (exchange, compositing
  // and the bands' gather, waiting included).
  double TraceWallMax = NaN, TraceCpuMax = NaN, TraceCpuSum = NaN, AfterTrace = NaN;
  double Load = NaN;          // the 1-minute load average when the row started
  double SegmentsAlone = NaN; // the one-process render of the whole mesh
  double SegmentsMax = NaN, SegmentsSum = NaN, HitsSum = NaN, FieldEvaluationsSum = NaN;
  double FragmentsMax = NaN, FragmentsSum = NaN, CoveredPixels = NaN;
  double BytesSum = NaN, BytesMax = NaN;
  double AccelMax = NaN, AccelSum = NaN, AccelPerElementMax = NaN;
  double InputMax = NaN, InputSum = NaN;
  double MergedPixels = NaN, MaximumError = NaN, MaxFragments = NaN, ErrorVsOne = NaN;
  double Ok = NaN;
};

const std::vector<std::pair<const char*, std::string Row::*>>& TextColumns()
{
  static const std::vector<std::pair<const char*, std::string Row::*>> c = {
    { "scene", &Row::Scene },
    { "scaling", &Row::Scaling },
    { "partition", &Row::Partition },
    { "same_cells_as", &Row::SameAs },
  };
  return c;
}

const std::vector<std::pair<const char*, double Row::*>>& NumberColumns()
{
  static const std::vector<std::pair<const char*, double Row::*>> c = {
    { "ranks", &Row::Ranks },
    { "threads_per_rank", &Row::Threads },
    { "cores_used", &Row::Cores },
    { "resolution", &Row::Resolution },
    { "elements", &Row::Elements },
    { "elements_max_rank", &Row::ElementsMax },
    { "width", &Row::W },
    { "height", &Row::H },
    { "first_s", &Row::First },
    { "median_s", &Row::Median },
    { "runs", &Row::Runs },
    { "trace_wall_max_s", &Row::TraceWallMax },
    { "trace_cpu_max_s", &Row::TraceCpuMax },
    { "trace_cpu_sum_s", &Row::TraceCpuSum },
    { "after_trace_s", &Row::AfterTrace },
    { "load_1min", &Row::Load },
    { "segments_one_process", &Row::SegmentsAlone },
    { "segments_max", &Row::SegmentsMax },
    { "segments_sum", &Row::SegmentsSum },
    { "hits_sum", &Row::HitsSum },
    { "field_evaluations_sum", &Row::FieldEvaluationsSum },
    { "fragments_max", &Row::FragmentsMax },
    { "fragments_sum", &Row::FragmentsSum },
    { "covered_pixels", &Row::CoveredPixels },
    { "bytes_sent_sum", &Row::BytesSum },
    { "bytes_sent_max", &Row::BytesMax },
    { "accel_bytes_max", &Row::AccelMax },
    { "accel_bytes_sum", &Row::AccelSum },
    { "accel_bytes_per_element_max", &Row::AccelPerElementMax },
    { "input_bytes_max", &Row::InputMax },
    { "input_bytes_sum", &Row::InputSum },
    { "merged_pixels", &Row::MergedPixels },
    { "maximum_error", &Row::MaximumError },
    { "maximum_fragments", &Row::MaxFragments },
    { "max_abs_rgba_vs_one_process", &Row::ErrorVsOne },
    { "within_2e", &Row::Ok },
  };
  return c;
}

std::string CsvHeader()
{
  std::string h;
  for (const auto& c : TextColumns())
  {
    h += std::string(h.empty() ? "" : ",") + c.first;
  }
  for (const auto& c : NumberColumns())
  {
    h += std::string(",") + c.first;
  }
  return h;
}

std::string CsvLine(const Row& r)
{
  std::string l;
  for (const auto& c : TextColumns())
  {
    l += (l.empty() ? "" : ",") + r.*(c.second);
  }
  for (const auto& c : NumberColumns())
  {
    // %.17g: the report recomputes ratios from these, so nothing is rounded twice.
    l += "," + (std::isnan(r.*(c.second)) ? std::string("nan") : Fmt(r.*(c.second), "%.17g"));
  }
  return l;
}

std::vector<std::string> SplitCsv(const std::string& line)
{
  std::vector<std::string> v;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ','))
  {
    v.push_back(f);
  }
  return v;
}

/// Appends `rows` to `path`, with the header when the file is new; a file
/// whose header differs (another version's columns) is an error, not mixed.
bool AppendCsv(const std::string& path, const std::vector<Row>& rows)
{
  std::string first;
  {
    std::ifstream in(path);
    std::getline(in, first);
  }
  if (!first.empty() && first != CsvHeader())
  {
    std::fprintf(
      stderr, "cqmpibench: %s has other columns than this version writes\n", path.c_str());
    return false;
  }
  std::ofstream out(path, std::ios::app);
  if (!out)
  {
    std::fprintf(stderr, "cqmpibench: cannot write %s\n", path.c_str());
    return false;
  }
  if (first.empty())
  {
    out << CsvHeader() << '\n';
  }
  for (const Row& r : rows)
  {
    out << CsvLine(r) << '\n';
  }
  return static_cast<bool>(out);
}

bool ReadCsv(const std::string& path, std::vector<Row>& rows)
{
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line))
  {
    return false;
  }
  const std::vector<std::string> names = SplitCsv(line);
  while (std::getline(in, line))
  {
    if (line.empty() || line == CsvHeader())
    {
      continue;
    }
    const std::vector<std::string> v = SplitCsv(line);
    Row r;
    for (size_t k = 0; k < names.size() && k < v.size(); ++k)
    {
      for (const auto& c : TextColumns())
      {
        if (names[k] == c.first)
        {
          r.*(c.second) = v[k];
        }
      }
      for (const auto& c : NumberColumns())
      {
        if (names[k] == c.first)
        {
          r.*(c.second) = v[k] == "nan" ? NaN : std::atof(v[k].c_str());
        }
      }
    }
    rows.push_back(r);
  }
  return !rows.empty();
}

//------------------------------------------------------------------------------
// Scenes: cqbench's looks
//------------------------------------------------------------------------------
struct Scene
{
  std::string Name, Scaling;
  int Resolution = 0; // the twisted mesh's; 0 for a file
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  vtkSmartPointer<vtkVolumeProperty> Property;
  vtkSmartPointer<vtkCamera> Camera;
};

double Diagonal(vtkDataSet* g)
{
  double b[6];
  g->GetBounds(b);
  return std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
}

/// cqbench's RampProperty: the cool-to-warm map and an opacity ramp from 0.2
/// to 0.8 over the active scalars' range, unit distance diagonal / 20.
/// Nothing is transparent, so no element is culled on any rank.
vtkSmartPointer<vtkVolumeProperty> RampProperty(vtkUnstructuredGrid* g)
{
  double range[2];
  g->GetPointData()->GetScalars()->GetRange(range);
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToDiverging();
  ctf->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> pwf;
  pwf->AddPoint(range[0], 0.2);
  pwf->AddPoint(range[1], 0.8);
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  p->SetColor(ctf);
  p->SetScalarOpacity(pwf);
  p->SetScalarOpacityUnitDistance(Diagonal(g) / 20);
  return p;
}

/// The twisted mesh with the paper's camera and the ramp (cqbench's twisted-ramp).
Scene Twisted(const std::string& name, const std::string& scaling, int resolution)
{
  Scene s;
  s.Name = name;
  s.Scaling = scaling;
  s.Resolution = resolution;
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(resolution);
  src->Update();
  s.Grid = src->GetOutput();
  s.Property = RampProperty(s.Grid);
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(
    vtkCurvedQuadraticPaperSource::TWISTED_CUBES, s.Camera);
  return s;
}

/// cqbench's harmonic field exp(k x') cos(k y') as the active point scalars.
void AddHarmonicField(vtkUnstructuredGrid* g)
{
  double b[6];
  g->GetBounds(b);
  const double k = M_PI / std::max({ b[1] - b[0], b[3] - b[2], b[5] - b[4] });
  vtkNew<vtkDoubleArray> f;
  f->SetName("harmonic");
  f->SetNumberOfTuples(g->GetNumberOfPoints());
  for (vtkIdType p = 0; p < g->GetNumberOfPoints(); ++p)
  {
    double x[3];
    g->GetPoint(p, x);
    f->SetValue(p, std::exp(k * (x[0] - b[0])) * std::cos(k * (x[1] - b[2])));
  }
  g->GetPointData()->AddArray(f);
  g->GetPointData()->SetActiveScalars("harmonic");
}

/// cqbench's cad-4k scene: the gmsh mesh of --meshes, the harmonic field, the
/// ramp and its oblique 30 degree camera; false (with the reason) without it.
bool Cad(const Options& opt, Scene& s, std::string& why)
{
  const std::string file = opt.Meshes + "/cad-4k.vtk";
  if (opt.Meshes.empty())
  {
    why = "no --meshes folder given";
    return false;
  }
  if (!std::filesystem::exists(file))
  {
    why = file + " does not exist (scripts/benchmark.sh meshes it)";
    return false;
  }
  vtkSmartPointer<vtkUnstructuredGrid> g = cqtest::ReadGrid(file);
  if (!g || g->GetNumberOfCells() == 0)
  {
    why = file + " holds no cells";
    return false;
  }
  AddHarmonicField(g);
  s.Name = "cad-4k";
  s.Scaling = "strong";
  s.Grid = g;
  s.Property = RampProperty(g);
  double b[6];
  g->GetBounds(b);
  const double c[3] = { 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]) };
  const double dist = 0.5 * Diagonal(g) / std::sin(15 * M_PI / 180);
  const double dir[3] = { 0.5, -0.75, 0.433 };
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  s.Camera->SetFocalPoint(c);
  s.Camera->SetPosition(c[0] + dist * dir[0], c[1] + dist * dir[1], c[2] + dist * dir[2]);
  s.Camera->SetViewUp(0, 0, 1);
  s.Camera->SetViewAngle(30);
  return true;
}

//------------------------------------------------------------------------------
// Partitions
//------------------------------------------------------------------------------
const char* const kWhole = "one process";
const char* const kSlabs = "x-slabs";
const char* const kKd = "kd";
const char* const kInterleaved = "interleaved";

/// The owner of every cell of `g` over `n` ranks.
std::vector<int> Owners(vtkUnstructuredGrid* g, const std::string& partition, int n)
{
  const vtkIdType nc = g->GetNumberOfCells();
  std::vector<int> owner(static_cast<size_t>(nc), 0);
  if (n <= 1)
  {
    return owner;
  }
  if (partition == kInterleaved)
  {
    for (vtkIdType c = 0; c < nc; ++c)
    {
      owner[c] = static_cast<int>(c % n);
    }
    return owner;
  }
  // Node averages: inside the element, cheaper than its bounds, and the same
  // on every rank (every rank builds the same whole mesh).
  std::vector<double> centre(static_cast<size_t>(3 * nc), 0);
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < nc; ++c)
  {
    g->GetCellPoints(c, ids);
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      double x[3];
      g->GetPoint(ids->GetId(k), x);
      for (int i = 0; i < 3; ++i)
      {
        centre[3 * c + i] += x[i] / ids->GetNumberOfIds();
      }
    }
  }
  std::vector<vtkIdType> order(static_cast<size_t>(nc));
  std::iota(order.begin(), order.end(), 0);
  // Ties broken by id, so every rank computes the same partition.
  auto less = [&](int axis)
  {
    return [&centre, axis](vtkIdType a, vtkIdType b)
    {
      const double xa = centre[3 * a + axis], xb = centre[3 * b + axis];
      return xa < xb || (xa == xb && a < b);
    };
  };
  if (partition == kSlabs)
  {
    std::sort(order.begin(), order.end(), less(0));
    for (vtkIdType k = 0; k < nc; ++k)
    {
      owner[order[k]] = static_cast<int>(k * n / nc);
    }
    return owner;
  }
  // kd: ranks [r0, r0 + m) share order[b, e); the longest extent of their
  // centres is cut so that each side's cells match its ranks (x wins ties).
  std::function<void(vtkIdType, vtkIdType, int, int)> split =
    [&](vtkIdType b, vtkIdType e, int r0, int m)
  {
    if (m == 1)
    {
      for (vtkIdType k = b; k < e; ++k)
      {
        owner[order[k]] = r0;
      }
      return;
    }
    int axis = 0;
    double widest = -1;
    for (int i = 0; i < 3; ++i)
    {
      double lo = HUGE_VAL, hi = -HUGE_VAL;
      for (vtkIdType k = b; k < e; ++k)
      {
        lo = std::min(lo, centre[3 * order[k] + i]);
        hi = std::max(hi, centre[3 * order[k] + i]);
      }
      if (hi - lo > widest * (1 + 1e-9))
      {
        widest = hi - lo;
        axis = i;
      }
    }
    const int m0 = m / 2;
    const vtkIdType cut = b + (e - b) * m0 / m;
    std::nth_element(order.begin() + b, order.begin() + cut, order.begin() + e, less(axis));
    split(b, cut, r0, m0);
    split(cut, e, r0 + m0, m - m0);
  };
  split(0, nc, 0, n);
  return owner;
}

/// The cells of `g` that `owner` gives to `rank`, with only the points they
/// use (as a distributed reader would hold them: the acceleration memory and
/// input size per rank are then the piece's own).
vtkSmartPointer<vtkUnstructuredGrid> Piece(
  vtkUnstructuredGrid* g, const std::vector<int>& owner, int rank)
{
  auto p = vtkSmartPointer<vtkUnstructuredGrid>::New();
  std::vector<vtkIdType> map(static_cast<size_t>(g->GetNumberOfPoints()), -1);
  std::vector<vtkIdType> used, kept;
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    if (owner[c] != rank)
    {
      continue;
    }
    kept.push_back(c);
    g->GetCellPoints(c, ids);
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      vtkIdType& m = map[ids->GetId(k)];
      if (m < 0)
      {
        m = static_cast<vtkIdType>(used.size());
        used.push_back(ids->GetId(k));
      }
    }
  }
  vtkNew<vtkPoints> pts;
  pts->SetDataType(g->GetPoints()->GetDataType());
  pts->SetNumberOfPoints(static_cast<vtkIdType>(used.size()));
  vtkPointData* pin = g->GetPointData();
  vtkPointData* pout = p->GetPointData();
  pout->CopyAllocate(pin, static_cast<vtkIdType>(used.size()));
  for (size_t k = 0; k < used.size(); ++k)
  {
    pts->SetPoint(static_cast<vtkIdType>(k), g->GetPoint(used[k]));
    pout->CopyData(pin, used[k], static_cast<vtkIdType>(k));
  }
  p->SetPoints(pts);
  p->Allocate(static_cast<vtkIdType>(kept.size()));
  vtkNew<vtkIdList> mapped;
  for (vtkIdType c : kept)
  {
    g->GetCellPoints(c, ids);
    mapped->SetNumberOfIds(ids->GetNumberOfIds());
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      mapped->SetId(k, map[ids->GetId(k)]);
    }
    p->InsertNextCell(g->GetCellType(c), mapped);
  }
  vtkCellData* cin = g->GetCellData();
  vtkCellData* cout = p->GetCellData();
  cout->CopyAllocate(cin, static_cast<vtkIdType>(kept.size()));
  for (size_t k = 0; k < kept.size(); ++k)
  {
    cout->CopyData(cin, kept[k], static_cast<vtkIdType>(k));
  }
  return p;
}

//------------------------------------------------------------------------------
// Runs
//------------------------------------------------------------------------------
vtkSmartPointer<vtkCurvedQuadraticRayCaster> MakeCaster(
  const Scene& s, vtkDataObject* input, vtkMultiProcessController* controller, const Options& opt)
{
  auto rc = vtkSmartPointer<vtkCurvedQuadraticRayCaster>::New();
  rc->SetController(controller);
  rc->SetInputData(input);
  rc->SetCamera(s.Camera);
  rc->SetVolumeProperty(s.Property);
  rc->SetImageSize(opt.W, opt.H);
  return rc;
}

std::vector<float> RGBA(vtkImageData* img)
{
  std::vector<float> v;
  vtkDataArray* a = img ? img->GetPointData()->GetArray("RGBA") : nullptr;
  if (!a)
  {
    return v;
  }
  v.resize(static_cast<size_t>(4 * a->GetNumberOfTuples()));
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    for (int c = 0; c < 4; ++c)
    {
      v[4 * t + c] = static_cast<float>(a->GetComponent(t, c));
    }
  }
  return v;
}

/// The one-process image of the whole mesh on rank 0 (the other ranks wait);
/// its segment count is the work a single process does. It runs on rank 0's
/// threads: it is an image and a count, not a timing.
struct Reference
{
  std::vector<float> RGBA;
  double Segments = NaN;
};

Reference RenderReference(vtkMultiProcessController* controller, const Scene& s, const Options& opt)
{
  Reference ref;
  if (controller->GetLocalProcessId() == 0)
  {
    auto rc = MakeCaster(s, s.Grid, nullptr, opt);
    if (rc->GetExecutive()->Update())
    {
      ref.RGBA = RGBA(rc->GetOutput());
      ref.Segments = static_cast<double>(rc->GetLastNumberOfSegments());
    }
  }
  controller->Barrier();
  return ref;
}

double ProcessCpuSeconds()
{
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double Load()
{
  std::ifstream la("/proc/loadavg");
  double v = NaN;
  la >> v;
  return v;
}

double Median(std::vector<double> v)
{
  if (v.empty())
  {
    return NaN;
  }
  std::sort(v.begin(), v.end());
  const size_t m = v.size();
  return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
}

/// When this rank's tracing ended: the ray caster reports progress 1 after
/// its last tile, before the fragments are exchanged (the pipeline's own
/// progress 1 comes later, at the end of the update; the first one counts).
struct TraceWatch
{
  Clock::time_point T0;
  double Cpu0 = 0, Wall = NaN, Cpu = NaN;
  void Start()
  {
    this->Wall = this->Cpu = NaN;
    this->Cpu0 = ProcessCpuSeconds();
    this->T0 = Clock::now();
  }
  static void Progress(vtkObject*, unsigned long, void* self, void* data)
  {
    auto* w = static_cast<TraceWatch*>(self);
    if (*static_cast<double*>(data) >= 1 - 1e-9 && std::isnan(w->Wall))
    {
      w->Wall = Seconds(w->T0);
      w->Cpu = ProcessCpuSeconds() - w->Cpu0;
    }
  }
};

/// What each rank reports after the last render, gathered on rank 0.
enum Stat
{
  kElements,
  kSegments,
  kHits,
  kFieldEvaluations,
  kFragments,
  kBytesSent,
  kAccel,
  kAccelPerElement,
  kInput,
  kMerged,
  kStats
};

/// Renders `s` partitioned by `owners` over the controller's ranks: the
/// timings on rank 0, the statistics of every rank, and rank 0's image
/// against `ref`. Every rank returns; rank 0's row is the one that counts.
Row Run(vtkMultiProcessController* controller, const Scene& s, const std::string& partition,
  const std::vector<int>& owners, const Reference& ref, const Options& opt, int threads)
{
  const int rank = controller->GetLocalProcessId();
  const int n = controller->GetNumberOfProcesses();
  Row r;
  r.Scene = s.Name;
  r.Scaling = s.Scaling;
  r.Partition = partition;
  r.Ranks = n;
  r.Threads = threads;
  r.Cores = std::min(n * threads, Cores());
  r.Resolution = s.Resolution;
  r.Elements = static_cast<double>(s.Grid->GetNumberOfCells());
  r.W = opt.W;
  r.H = opt.H;
  r.SegmentsAlone = ref.Segments;

  vtkSmartPointer<vtkUnstructuredGrid> piece = n == 1 ? s.Grid : Piece(s.Grid, owners, rank);
  auto rc = MakeCaster(s, piece, controller, opt);
  r.MaximumError = rc->GetMaximumError();
  r.MaxFragments = rc->GetMaximumNumberOfFragments();
  TraceWatch watch;
  vtkNew<vtkCallbackCommand> progress;
  progress->SetCallback(&TraceWatch::Progress);
  progress->SetClientData(&watch);
  rc->AddObserver(vtkCommand::ProgressEvent, progress);
  r.Load = Load();

  // Every rank renders the same number of times (the renders are collective),
  // so a failure is agreed on before the next one starts.
  std::vector<double> times, traceWall, traceCpuMax, traceCpuSum, after;
  bool ok = true;
  int repeats = opt.Repeats;
  for (int k = 0; k <= repeats && ok; ++k)
  {
    controller->Barrier();
    watch.Start();
    rc->Modified();
    int status = rc->GetExecutive()->Update();
    const double t = Seconds(watch.T0);
    int all = 0;
    controller->AllReduce(&status, &all, 1, vtkCommunicator::MIN_OP);
    ok = all == 1;
    // A rank with no cells traces nothing.
    const double mine[2] = { std::isnan(watch.Wall) ? 0 : watch.Wall,
      std::isnan(watch.Cpu) ? 0 : watch.Cpu };
    std::vector<double> ranks(static_cast<size_t>(2 * n));
    controller->Gather(mine, ranks.data(), 2, 0);
    double wall = 0, cpuMax = 0, cpuSum = 0;
    for (int q = 0; q < n; ++q)
    {
      wall = std::max(wall, ranks[2 * q]);
      cpuMax = std::max(cpuMax, ranks[2 * q + 1]);
      cpuSum += ranks[2 * q + 1];
    }
    if (k == 0)
    {
      // Rank 0's clock decides for all: one warm render after a slow first
      // one keeps the whole run within its budget.
      double first = t;
      controller->Broadcast(&first, 1, 0);
      r.First = first;
      repeats = first > opt.SlowFirst ? std::min(repeats, 1) : repeats;
      continue;
    }
    times.push_back(t);
    traceWall.push_back(wall);
    traceCpuMax.push_back(cpuMax);
    traceCpuSum.push_back(cpuSum);
    after.push_back(t - wall);
  }
  if (ok && !times.empty())
  {
    r.Median = Median(times);
    r.Runs = static_cast<double>(times.size());
    r.TraceWallMax = Median(traceWall);
    r.TraceCpuMax = Median(traceCpuMax);
    r.TraceCpuSum = Median(traceCpuSum);
    r.AfterTrace = Median(after);
  }

  double local[kStats];
  local[kElements] = static_cast<double>(piece->GetNumberOfCells());
  local[kSegments] = static_cast<double>(rc->GetLastNumberOfSegments());
  local[kHits] = static_cast<double>(rc->GetLastNumberOfHits());
  local[kFieldEvaluations] = static_cast<double>(rc->GetLastNumberOfFieldEvaluations());
  local[kFragments] = static_cast<double>(rc->GetLastNumberOfFragments());
  local[kBytesSent] = static_cast<double>(rc->GetLastNumberOfBytesSent());
  local[kAccel] = static_cast<double>(rc->GetAccelerationMemory());
  local[kAccelPerElement] = local[kElements] > 0 ? local[kAccel] / local[kElements] : 0;
  local[kInput] = 1024.0 * piece->GetActualMemorySize();
  local[kMerged] = static_cast<double>(rc->GetLastNumberOfMergedPixels());
  std::vector<double> all(static_cast<size_t>(kStats * n));
  controller->Gather(local, all.data(), kStats, 0);
  if (rank != 0)
  {
    return r;
  }
  auto over = [&](int stat, bool max)
  {
    double v = max ? -HUGE_VAL : 0;
    for (int q = 0; q < n; ++q)
    {
      const double x = all[static_cast<size_t>(kStats * q + stat)];
      v = max ? std::max(v, x) : v + x;
    }
    return v;
  };
  r.ElementsMax = over(kElements, true);
  r.SegmentsMax = over(kSegments, true);
  r.SegmentsSum = over(kSegments, false);
  r.HitsSum = over(kHits, false);
  r.FieldEvaluationsSum = over(kFieldEvaluations, false);
  r.FragmentsMax = over(kFragments, true);
  r.FragmentsSum = over(kFragments, false);
  r.BytesSum = over(kBytesSent, false);
  r.BytesMax = over(kBytesSent, true);
  r.AccelMax = over(kAccel, true);
  r.AccelSum = over(kAccel, false);
  r.AccelPerElementMax = over(kAccelPerElement, true);
  r.InputMax = over(kInput, true);
  r.InputSum = over(kInput, false);
  r.MergedPixels = over(kMerged, false);

  const std::vector<float> img = ok ? RGBA(rc->GetOutput()) : std::vector<float>();
  const std::vector<float>& one = n > 1 ? ref.RGBA : img;
  if (n == 1)
  {
    r.SegmentsAlone = r.SegmentsSum;
  }
  if (!img.empty() && img.size() == one.size())
  {
    double d = 0, covered = 0;
    for (size_t k = 0; k < img.size(); ++k)
    {
      const double e = std::fabs(static_cast<double>(img[k]) - one[k]);
      d = std::isnan(e) ? HUGE_VAL : std::max(d, e);
      covered += k % 4 == 3 && img[k] > 0;
    }
    r.ErrorVsOne = d;
    r.CoveredPixels = covered;
  }
  r.Ok = !std::isnan(r.Median) && r.ErrorVsOne <= 2 * r.MaximumError ? 1 : 0;
  std::printf(
    "cqmpibench: %d ranks x %d threads, %-13s %-11s %8.0f elements (max %6.0f per "
    "rank): first %7.3f s, median %7.3f s (%d), tracing %.3g s (CPU %.3g s), after %.3g s; "
    "segments max %.4g sum %.4g (alone "
    "%.4g); fragments sum %.4g (%.3g per covered pixel); bytes %s; accel max %s; "
    "merged %g; max |RGBA - one process| %.3g%s\n",
    n, threads, r.Scene.c_str(), r.Partition.c_str(), r.Elements, r.ElementsMax, r.First, r.Median,
    static_cast<int>(r.Runs), r.TraceWallMax, r.TraceCpuMax, r.AfterTrace, r.SegmentsMax,
    r.SegmentsSum, r.SegmentsAlone, r.FragmentsSum, r.FragmentsSum / r.CoveredPixels,
    Bytes(r.BytesSum).c_str(), Bytes(r.AccelMax).c_str(), r.MergedPixels, r.ErrorVsOne,
    r.Ok == 1 ? "" : "  FAILED (above 2 MaximumError or no image)");
  std::fflush(stdout);
  return r;
}

int RunAll(const Options& opt)
{
  vtkMultiProcessController* controller = vtkMultiProcessController::GetGlobalController();
  const int rank = controller->GetLocalProcessId();
  const int n = controller->GetNumberOfProcesses();
  int threads = opt.Threads > 0 ? opt.Threads : std::max(1, Cores() / n);
  if (AllowedCores() < threads)
  {
    std::printf("cqmpibench: rank %d may run on %d of %d cores only, so it runs %d thread(s), "
                "not %d: run mpirun with --bind-to none\n",
      rank, AllowedCores(), Cores(), AllowedCores(), threads);
    threads = AllowedCores();
  }
  vtkSMPTools::Initialize(threads);
  const Clock::time_point start = Clock::now();

  std::vector<Scene> scenes;
  const int strongRes = opt.Smoke ? 2 : 4, weakBase = opt.Smoke ? 3 : 8;
  scenes.push_back(Twisted("twisted-ramp", "strong", strongRes));
  Scene cad;
  std::string why;
  if (Cad(opt, cad, why))
  {
    scenes.push_back(cad);
  }
  else if (rank == 0)
  {
    std::printf("cqmpibench: cad-4k left out: %s\n", why.c_str());
  }
  // Weak scaling: 5 r^3 tetrahedra, r^3 proportional to the ranks.
  const int weakRes = static_cast<int>(std::lround(weakBase * std::cbrt(static_cast<double>(n))));
  scenes.push_back(Twisted("twisted-weak", "weak", weakRes));

  std::vector<std::string> partitions = { kWhole };
  if (n > 1)
  {
    partitions = { kSlabs, kKd, kInterleaved };
  }
  std::vector<Row> rows;
  bool ok = true;
  for (const Scene& s : scenes)
  {
    // One process: the row's own render is the one-process image.
    const Reference ref = n > 1 ? RenderReference(controller, s, opt) : Reference();
    // Partitions that come out the same (kd is x-slabs at 2 ranks when x is
    // the longest extent) are run once: the same cells on the same ranks.
    std::vector<std::pair<std::vector<int>, size_t>> done;
    for (const std::string& p : partitions)
    {
      std::vector<int> owners = Owners(s.Grid, p, n);
      auto same = std::find_if(done.begin(), done.end(),
        [&](const std::pair<std::vector<int>, size_t>& d) { return d.first == owners; });
      if (same != done.end())
      {
        Row r = rows[same->second];
        if (rank == 0)
        {
          std::printf("cqmpibench: %s %s: the same cells per rank as %s (its figures)\n",
            s.Name.c_str(), p.c_str(), r.Partition.c_str());
        }
        r.SameAs = r.Partition;
        r.Partition = p;
        rows.push_back(r);
        continue;
      }
      const Row r = Run(controller, s, p, owners, ref, opt, threads);
      ok = ok && (rank != 0 || r.Ok == 1);
      done.emplace_back(std::move(owners), rows.size());
      rows.push_back(r);
    }
  }
  if (rank != 0)
  {
    return 0;
  }
  std::printf("cqmpibench: %d ranks done in %.0f s\n", n, Seconds(start));
  if (!AppendCsv(opt.Csv, rows))
  {
    return 1;
  }
  return ok ? 0 : 1;
}

//------------------------------------------------------------------------------
// The report
//------------------------------------------------------------------------------
std::string Trim(const std::string& s)
{
  const size_t a = s.find_first_not_of(" \t");
  const size_t b = s.find_last_not_of(" \t\n");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

/// The machine: CPU model and cores from /proc/cpuinfo, memory, VTK, MPI.
std::string Machine()
{
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  int processors = 0;
  while (std::getline(cpu, line))
  {
    if (line.compare(0, 10, "model name") == 0)
    {
      model = Trim(line.substr(line.find(':') + 1));
    }
    else if (line.compare(0, 9, "processor") == 0)
    {
      ++processors;
    }
  }
  std::ifstream mem("/proc/meminfo");
  std::getline(mem, line);
  const size_t digit = line.find_first_of("0123456789");
  const double gib = digit == std::string::npos ? NaN : std::atof(line.c_str() + digit) / 1048576.0;
  // Callable before MPI_Init: the report needs no MPI run.
  char mpi[MPI_MAX_LIBRARY_VERSION_STRING] = "";
  int len = 0;
  MPI_Get_library_version(mpi, &len);
  std::string lib = Trim(std::string(mpi, static_cast<size_t>(std::max(0, len))));
  lib = lib.substr(0, lib.find_first_of(",\n"));
  return model + ", " + std::to_string(processors) + " cores (/proc/cpuinfo), " + Fmt(gib, "%.0f") +
    " GiB, VTK " + vtkVersion::GetVTKVersion() + ", vtkSMPTools " + vtkSMPTools::GetBackend() +
    ", " + lib;
}

/// The rows of one scene and partition (the one-process row first), by ranks.
std::vector<const Row*> Series(
  const std::vector<Row>& rows, const std::string& scene, const std::string& partition)
{
  std::vector<const Row*> out;
  for (const std::string& p : { std::string(kWhole), partition })
  {
    for (const Row& r : rows)
    {
      if (r.Scene == scene && r.Partition == p)
      {
        out.push_back(&r);
      }
    }
  }
  std::stable_sort(
    out.begin(), out.end(), [](const Row* a, const Row* b) { return a->Ranks < b->Ranks; });
  return out;
}

const Row* Find(const std::vector<Row>& rows, const std::string& scene,
  const std::string& partition, double ranks)
{
  for (const Row& r : rows)
  {
    if (r.Scene == scene && r.Partition == partition && r.Ranks == ranks)
    {
      return &r;
    }
  }
  return nullptr;
}

double FragmentsPerPixel(const Row& r)
{
  return r.Ranks > 1 && r.CoveredPixels > 0 ? r.FragmentsSum / r.CoveredPixels : NaN;
}

void ScalingTable(std::ostream& f, const std::vector<Row>& rows, const std::string& scene)
{
  const Row* one = Find(rows, scene, kWhole, 1);
  for (const char* p : { kSlabs, kKd, kInterleaved })
  {
    const std::vector<const Row*> series = Series(rows, scene, p);
    if (series.size() <= (one ? 1u : 0u))
    {
      continue;
    }
    f << "\n" << p << ":\n\n";
    f << "| ranks | elements (max per rank) | first | median (runs) | speed-up | tracing: busiest "
         "rank's wall, CPU; all ranks' CPU (x one process) | after tracing | segments: max rank / "
         "sum (x one process) | fragments: max rank / sum | fragments per covered pixel | bytes "
         "sent | acceleration memory, max rank | merged pixels | max abs(RGBA - one process) | "
         "load |\n";
    f << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Row* r : series)
    {
      // Weak scaling: the ideal is a constant time, so the same ratio is its efficiency.
      const double speed = one && r->Median > 0 ? one->Median / r->Median : NaN;
      const bool many = r->Ranks > 1;
      f << "| " << Fmt(r->Ranks, "%.0f") << " x " << Fmt(r->Threads, "%.0f") << " thr"
        << (r->SameAs.empty() ? "" : " (the same cells per rank as " + r->SameAs + ")") << " | "
        << Fmt(r->Elements, "%.0f") << " (" << Fmt(r->ElementsMax, "%.0f") << ") | "
        << Time(r->First) << " | " << Time(r->Median) << " (" << Fmt(r->Runs, "%.0f") << ") | "
        << Fmt(speed, "%.2f") << " | " << Time(r->TraceWallMax) << ", " << Time(r->TraceCpuMax)
        << "; " << Time(r->TraceCpuSum) << " ("
        << Fmt(one ? r->TraceCpuSum / one->TraceCpuSum : NaN, "%.2f") << ") | "
        << Time(r->AfterTrace) << " | " << Fmt(r->SegmentsMax, "%.4g") << " / "
        << Fmt(r->SegmentsSum, "%.4g") << " (" << Fmt(r->SegmentsSum / r->SegmentsAlone, "%.2f")
        << ") | "
        << (many ? Fmt(r->FragmentsMax, "%.4g") + " / " + Fmt(r->FragmentsSum, "%.4g") : "-")
        << " | " << Fmt(FragmentsPerPixel(*r), "%.3g") << " | " << (many ? Bytes(r->BytesSum) : "-")
        << " | " << Bytes(r->AccelMax) << " (" << Fmt(r->AccelPerElementMax, "%.0f") << " B/el) | "
        << Fmt(r->MergedPixels, "%.0f") << " | " << Fmt(r->ErrorVsOne, "%.3g")
        << (r->Ok == 1 ? "" : " FAILED") << " | " << Fmt(r->Load, "%.2f") << " |\n";
    }
  }
}

/// The compositing traffic of one frame as the ray caster sends it: every
/// rank sends each other rank a 2-byte fragment count for every pixel of that
/// rank's band, and 28 bytes per fragment whose pixel is there (the start as
/// a double; depth, RGB and transmittance as floats); then ranks 1.. send
/// their finished bands to rank 0 at 28 bytes per pixel (RGBA floats, Colors
/// bytes, Depth, SegmentCount). Fragments are taken as spread evenly over
/// the bands, so (P - 1) / P of them leave their rank.
struct Traffic
{
  double Exchange = 0, Gather = 0;
  double Total() const { return this->Exchange + this->Gather; }
};
constexpr double kFragmentBytes = 28, kCountBytes = 2, kBandBytes = 28;

Traffic ModelTraffic(double pixels, double fragments, double p)
{
  Traffic t;
  t.Exchange = kFragmentBytes * fragments * (p - 1) / p + kCountBytes * pixels * (p - 1);
  t.Gather = kBandBytes * pixels * (p - 1) / p;
  return t;
}

void Projection(std::ostream& f, const std::vector<Row>& rows)
{
  // The twisted mesh's weak-scaling family: one mesh shape at several sizes,
  // the same view and image.
  const Row* base = Find(rows, "twisted-weak", kWhole, 1);
  const Row* small = Find(rows, "twisted-ramp", kWhole, 1);
  f << "\n## Projection on paper: 256 ranks, 10^9 elements\n\n";
  if (!base || !(base->TraceCpuSum > 0) || !(base->SegmentsSum > 0))
  {
    f << "Not computed: the one-process twisted-weak row is missing.\n";
    return;
  }
  double maxRanks = 1, cores = 1;
  for (const Row& r : rows)
  {
    maxRanks = std::max(maxRanks, r.Ranks);
    cores = std::max(cores, r.Cores);
  }
  const Row* kd = Find(rows, "twisted-weak", kKd, maxRanks);
  // Compositing is timed where the ranks do not share cores.
  const Row* unshared = nullptr;
  for (const Row& r : rows)
  {
    if (r.Scene == "twisted-weak" && r.Partition == kKd && r.Ranks > 1 && r.Ranks <= cores &&
      (!unshared || r.Ranks > unshared->Ranks))
    {
      unshared = &r;
    }
  }
  const double P = 256, n = 1e9, alpha = 2e-6, bandwidth = 10e9;
  const double n0 = base->Elements, pix0 = base->W * base->H;
  const double coverage = base->CoveredPixels / pix0;
  const double cseg = base->TraceCpuSum / base->SegmentsSum;

  f << "Computed by `cqmpibench --report` from the rows above (nothing here is typed by hand): "
       "a model, not a measurement. Every assumption is listed, and each model is checked "
       "against what was measured at 1 to "
    << Fmt(maxRanks, "%.0f") << " ranks.\n\n";
  f << "Assumptions:\n\n";
  f << "- The mesh is the twisted mesh grown to 10^9 elements (Resolution "
    << Fmt(std::cbrt(n / 5), "%.0f")
    << "), seen as in the twisted-weak rows (same camera, transfer function, MaximumError "
    << Fmt(base->MaximumError, "%g") << ", " << Fmt(coverage * 100, "%.0f")
    << "% of the pixels covered), split by a kd decomposition into 256 pieces of "
    << Fmt(n / P, "%.3g") << " elements; one core per rank.\n";
  f << "- A ray through a mesh of n similar elements crosses ~n^(1/3) of them: the segments of a "
       "frame grow as n^(1/3) and as the pixels.\n";
  f << "- Tracing: the CPU seconds per segment measured in the one-process " << Fmt(n0, "%.0f")
    << "-element run (tracing only: from before Update to the last tile, all threads; BVH "
       "descent, face intersections, field and integral included; CPU time, so the other load "
       "on the machine does not count). Two variants: linear (a constant cost per segment) and "
       "log (the cost per segment grows as log2(elements per rank) / log2("
    << Fmt(n0, "%.0f") << "), the BVH's depth).\n";
  f << "- The work lost to per-rank early termination and the imbalance between the pieces are "
       "those measured on the kd partition at "
    << Fmt(maxRanks, "%.0f")
    << " ranks, not extrapolated (with more pieces along a ray more work can be lost, up to "
       "tracing every element a ray crosses).\n";
  f << "- Fragments per covered pixel: a ray crosses ~P^(1/3) pieces of a kd decomposition of P "
       "ranks, one fragment each, times the ratio measured / model on the kd partition at "
    << Fmt(maxRanks, "%.0f") << " ranks.\n";
  f << "- Traffic, the ray caster's wire format: 28 B per fragment (its start as a double; "
       "depth, RGB and transmittance as floats) to the rank of the pixel's band, (P - 1) / P of "
       "them leaving their rank; a 2 B fragment count per pixel from every rank to each band's "
       "rank; 28 B per pixel of each band gathered on rank 0 (RGBA floats, Colors bytes, Depth, "
       "SegmentCount). Checked against the bytes measured. (This is 28 B per fragment, not 22.)\n";
  f << "- Network: 10 GB/s per link, 2 us per message. The direct send is P rooted gathers one "
       "after another (one per band), so each gather's bytes funnel into one receiver: the "
       "exchange takes its total bytes / 10 GB/s plus P x ceil(log2 P) latencies, the bands' "
       "gather its bytes / 10 GB/s. The bound a concurrent all-to-all would reach (the busiest "
       "rank's bytes / 10 GB/s) is given too.\n";
  f << "- Compositing on each band's rank (unpacking, sorting and compositing its fragments): "
    << (unshared ? "the time after tracing measured on the kd partition at " +
             Fmt(unshared->Ranks, "%.0f") +
             " ranks (not sharing cores) per fragment of a band, which also holds the local "
             "transfers and the per-pixel work, so it overestimates"
                 : std::string("not measured (no unshared multi-rank run): left out"))
    << ".\n";

  // Checks.
  f << "\nChecks against the measurements:\n\n";
  f << "- Cost per segment, one process, " << Fmt(n0, "%.0f")
    << " elements: " << Fmt(cseg * 1e6, "%.3g")
    << " CPU us (wall: " << Fmt(base->Median * base->Cores / base->SegmentsSum * 1e6, "%.3g")
    << " core-us, " << Fmt(pix0 / base->Median / base->Cores, "%.3g") << " rays/s/core at load "
    << Fmt(base->Load, "%.2f") << "; " << Fmt(pix0 / base->TraceCpuSum, "%.3g")
    << " rays per CPU second).";
  bool logCloser = false;
  if (small && small->TraceCpuSum > 0 && small->SegmentsSum > 0)
  {
    const double measured = small->TraceCpuSum / small->SegmentsSum;
    const double logPred = cseg * std::log2(small->Elements) / std::log2(n0);
    logCloser = std::fabs(std::log(logPred / measured)) < std::fabs(std::log(cseg / measured));
    f << " At " << Fmt(small->Elements, "%.0f") << " elements: " << Fmt(measured * 1e6, "%.3g")
      << " measured, " << Fmt(cseg * 1e6, "%.3g") << " linear, " << Fmt(logPred * 1e6, "%.3g")
      << " log: the " << (logCloser ? "log" : "linear")
      << " model is the closer; the frame time below uses it.";
  }
  f << "\n";
  f << "- Segments of the one-process render vs elements (measured, n^(1/3) model):";
  {
    std::map<double, const Row*> sizes;
    for (const Row& r : rows)
    {
      if (r.Scene.compare(0, 7, "twisted") == 0 && r.SegmentsAlone > 0)
      {
        sizes[r.Elements] = &r;
      }
    }
    std::string sep = " ";
    for (const auto& e : sizes)
    {
      f << sep << Fmt(e.first, "%.0f") << ": " << Fmt(e.second->SegmentsAlone, "%.4g") << " ("
        << Fmt(base->SegmentsAlone * std::cbrt(e.first / n0), "%.4g") << ")";
      sep = "; ";
    }
    f << ".\n";
  }
  f << "- Fragments per covered pixel, measured (kd model P^(1/3)):";
  for (const char* scene : { "twisted-ramp", "twisted-weak", "cad-4k" })
  {
    for (const char* p : { kKd, kSlabs })
    {
      std::string line;
      for (const Row* r : Series(rows, scene, p))
      {
        line += (line.empty() ? "" : ", ") + Fmt(r->Ranks, "%.0f") + " ranks " +
          (r->Ranks == 1 ? std::string("1") : Fmt(FragmentsPerPixel(*r), "%.3g")) + " (" +
          Fmt(std::cbrt(r->Ranks), "%.3g") + ")";
      }
      if (!line.empty())
      {
        f << " " << scene << " " << p << ": " << line << ";";
      }
    }
  }
  f << " at one process a ray is one fragment by definition (one process sends none). The slabs' "
       "model, 1 + (P - 1) s (a ray's travel along x crosses a share s of the slabs, s from 2 "
       "ranks), grows linearly in P:";
  {
    std::string line;
    for (const char* scene : { "twisted-ramp", "twisted-weak", "cad-4k" })
    {
      const Row* two = Find(rows, scene, kSlabs, 2);
      const Row* last = Find(rows, scene, kSlabs, maxRanks);
      if (two && last && last != two)
      {
        const double share = FragmentsPerPixel(*two) - 1;
        line += (line.empty() ? " " : "; ") + std::string(scene) + ": s = " + Fmt(share, "%.2f") +
          " predicts " + Fmt(1 + (maxRanks - 1) * share, "%.3g") + " at " + Fmt(maxRanks, "%.0f") +
          ", measured " + Fmt(FragmentsPerPixel(*last), "%.3g");
      }
    }
    f << line << ". Interleaved, for scale:";
    std::string sep = " ";
    for (const Row& r : rows)
    {
      if (r.Scene == "twisted-weak" && r.Partition == kInterleaved)
      {
        f << sep << Fmt(r.Ranks, "%.0f") << " ranks " << Fmt(FragmentsPerPixel(r), "%.3g");
        sep = ", ";
      }
    }
    f << ".\n";
  }
  f << "- Bytes sent, measured / modelled from the measured fragments:";
  {
    std::string sep = " ";
    for (const Row& r : rows)
    {
      if (r.Ranks > 1 && r.BytesSum > 0)
      {
        const Traffic t = ModelTraffic(r.W * r.H, r.FragmentsSum, r.Ranks);
        f << sep << r.Scene << " " << r.Partition << " " << Fmt(r.Ranks, "%.0f") << ": "
          << Fmt(r.BytesSum / t.Total(), "%.3f");
        sep = "; ";
      }
    }
    f << ".\n";
  }

  // The projection.
  double lost = 1, imbalance = 1, fragmentScale = 1, kdRanks = 1;
  if (kd && kd->SegmentsSum > 0 && kd->SegmentsAlone > 0)
  {
    kdRanks = kd->Ranks;
    lost = kd->SegmentsSum / kd->SegmentsAlone;
    imbalance = kd->SegmentsMax * kd->Ranks / kd->SegmentsSum;
    fragmentScale = FragmentsPerPixel(*kd) / std::cbrt(kd->Ranks);
  }
  const double perFragment =
    unshared ? unshared->AfterTrace / (unshared->FragmentsSum / unshared->Ranks) : 0;
  const double accelPerElement = kd ? kd->AccelPerElementMax : base->AccelPerElementMax;
  const double inputPerElement = kd ? kd->InputMax / kd->ElementsMax : base->InputMax / n0;
  const double fpp = fragmentScale * std::cbrt(P);
  f << "\nMeasured inputs: on the kd partition at " << Fmt(kdRanks, "%.0f")
    << " ranks, the work lost to early termination x" << Fmt(lost, "%.2f")
    << ", the imbalance (busiest rank / mean) x" << Fmt(imbalance, "%.2f")
    << ", fragments per pixel " << Fmt(fragmentScale, "%.2f") << " x P^(1/3), acceleration "
    << "memory " << Fmt(accelPerElement, "%.0f") << " B per element (the largest rank's), input "
    << "piece " << Fmt(inputPerElement, "%.0f") << " B per element; compositing "
    << (unshared ? Fmt(perFragment * 1e9, "%.3g") + " ns per fragment of a band"
                 : std::string("not measured"))
    << ".\n\n";

  struct Column
  {
    double Pixels = 0, Memory = 0, Input = 0, Fragments = 0, SegmentsPerRank = 0;
    double TraceLinear = 0, TraceLog = 0, Composite = 0, NetSerial = 0, NetConcurrent = 0;
    Traffic Bytes;
  };
  std::vector<Column> cols;
  for (double pixels : { pix0, 1920.0 * 1080.0 })
  {
    Column c;
    c.Pixels = pixels;
    c.Memory = accelPerElement * n / P;
    c.Input = inputPerElement * n / P;
    c.Fragments = pixels * coverage * fpp;
    c.Bytes = ModelTraffic(pixels, c.Fragments, P);
    const double segments = base->SegmentsAlone * (pixels / pix0) * std::cbrt(n / n0) * lost;
    c.SegmentsPerRank = segments / P * imbalance;
    c.TraceLinear = cseg * c.SegmentsPerRank;
    c.TraceLog = c.TraceLinear * std::log2(n / P) / std::log2(n0);
    c.Composite = perFragment * c.Fragments / P;
    const double latency = P * std::ceil(std::log2(P)) * alpha;
    c.NetSerial = c.Bytes.Exchange / bandwidth + latency + c.Bytes.Gather / bandwidth;
    c.NetConcurrent = c.Bytes.Exchange / P / bandwidth + latency + c.Bytes.Gather / bandwidth;
    cols.push_back(c);
  }
  f << "| per frame, 256 ranks, 10^9 elements | " << Fmt(base->W, "%.0f") << "x"
    << Fmt(base->H, "%.0f") << " | 1920x1080 |\n|---|---|---|\n";
  auto line = [&](const std::string& what, const std::function<std::string(const Column&)>& v)
  {
    f << "| " << what;
    for (const Column& c : cols)
    {
      f << " | " << v(c);
    }
    f << " |\n";
  };
  line("acceleration memory per rank (tables and BVH)",
    [](const Column& c) { return Bytes(c.Memory); });
  line(
    "input piece per rank (vtkUnstructuredGrid)", [](const Column& c) { return Bytes(c.Input); });
  line("fragments per covered pixel", [&](const Column&) { return Fmt(fpp, "%.3g"); });
  line("fragments per frame", [](const Column& c) { return Fmt(c.Fragments, "%.3g"); });
  line("bytes exchanged (fragments and counts), all ranks",
    [](const Column& c) { return Bytes(c.Bytes.Exchange); });
  line("  of which the 2 B counts (P x pixels)",
    [&](const Column& c) { return Bytes(kCountBytes * c.Pixels * (P - 1)); });
  line(
    "bytes of the bands' gather on rank 0", [](const Column& c) { return Bytes(c.Bytes.Gather); });
  line(
    "segments per rank (busiest)", [](const Column& c) { return Fmt(c.SegmentsPerRank, "%.3g"); });
  line("tracing per rank, linear", [](const Column& c) { return Time(c.TraceLinear); });
  line("tracing per rank, log", [](const Column& c) { return Time(c.TraceLog); });
  line("compositing per rank", [](const Column& c) { return Time(c.Composite); });
  line(
    "network, as implemented (gathers in turn)", [](const Column& c) { return Time(c.NetSerial); });
  line("network, concurrent all-to-all (bound)",
    [](const Column& c) { return Time(c.NetConcurrent); });
  line(std::string("**frame** (") + (logCloser ? "log" : "linear") +
      " tracing + compositing + network as implemented)",
    [&](const Column& c)
    {
      return "**" + Time((logCloser ? c.TraceLog : c.TraceLinear) + c.Composite + c.NetSerial) +
        "**";
    });
  const Column& c = cols.front();
  const double trace = logCloser ? c.TraceLog : c.TraceLinear;
  const double parts[3] = { trace, c.Composite, c.NetSerial };
  const char* names[3] = { "tracing", "compositing", "the network" };
  const int top = static_cast<int>(std::max_element(parts, parts + 3) - parts);
  f << "\nAt " << Fmt(base->W, "%.0f") << "x" << Fmt(base->H, "%.0f") << " the frame is "
    << Fmt(100 * parts[top] / (parts[0] + parts[1] + parts[2]), "%.0f") << "% " << names[top]
    << ". The 2-byte counts are sent for every pixel of every band, covered or not, so they "
       "grow as ranks x pixels: at 256 ranks they are "
    << Fmt(100 * kCountBytes * c.Pixels * (P - 1) / c.Bytes.Exchange, "%.0f")
    << "% of the exchange.\n";
}

int WriteReport(const Options& opt)
{
  std::vector<Row> rows;
  if (!ReadCsv(opt.Report, rows))
  {
    std::fprintf(stderr, "cqmpibench: %s holds no rows\n", opt.Report.c_str());
    return 1;
  }
  std::ofstream f(opt.Out);
  if (!f)
  {
    std::fprintf(stderr, "cqmpibench: cannot write %s\n", opt.Out.c_str());
    return 1;
  }
  char date[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  double maxRanks = 1, cores = Cores();
  const Row* any = &rows.front();
  bool allOk = true;
  for (const Row& r : rows)
  {
    maxRanks = std::max(maxRanks, r.Ranks);
    allOk = allOk && r.Ok == 1;
  }
  f << "# Distributed ray casting: benchmark\n\n";
  f << "Generated by `" << (opt.Command.empty() ? std::string("cqmpibench --report") : opt.Command)
    << "` (Testing/Benchmark/cqmpibench.cxx, one `mpirun -np N cqmpibench` per rank count, then "
       "`cqmpibench --report`); every number below comes from that run.\n\n";
  f << "- Commit: " << (opt.Commit.empty() ? std::string("unknown") : opt.Commit) << "\n";
  f << "- Machine: " << Machine() << "\n";
  f << "- Finished: " << date << "\n";
  f << "- Image " << Fmt(any->W, "%.0f") << "x" << Fmt(any->H, "%.0f")
    << ", EXACT at the default MaximumError E = " << Fmt(any->MaximumError, "%g")
    << ", MaximumNumberOfFragments " << Fmt(any->MaxFragments, "%.0f")
    << "; threads per rank = cores / ranks (at least 1); times are rank 0's wall time from "
       "before Update to after it, after a Barrier: the first render (intake and BVH "
       "included) and the median of the warm ones (3, or 1 when the first took over 12 s).\n";
  f << "- Every row's image on rank 0 is compared with the one-process image of the whole mesh "
       "(rendered on rank 0 with SetController(nullptr)): "
    << (allOk ? "all within 2 E." : "NOT all within 2 E (see FAILED).") << "\n";
  // The benchmark's own threads count in the load: other work shows as more.
  double loadMin = HUGE_VAL, loadMax = 0;
  bool shared = false;
  for (const Row& r : rows)
  {
    loadMin = std::min(loadMin, r.Load);
    loadMax = std::max(loadMax, r.Load);
    shared = shared || r.Load > std::max(r.Ranks * r.Threads, 1.0) + 0.5;
  }
  f << "- Load average (1 min) as the rows started: " << Fmt(loadMin, "%.2f") << " to "
    << Fmt(loadMax, "%.2f") << " on " << Fmt(cores, "%.0f") << " cores, the benchmark's own "
    << "ranks x threads included"
    << (shared ? ": the machine was shared with other work on some rows (see the load column), "
                 "whose wall times are inflated; the tracing CPU seconds are not, and the "
                 "projection uses them."
               : ": no other work to speak of (the projection uses the tracing CPU seconds "
                 "anyway).")
    << "\n\n";
  if (maxRanks > cores)
  {
    f << "**This machine has " << Fmt(cores, "%.0f") << " cores, so " << Fmt(maxRanks, "%.0f")
      << " ranks are oversubscribed** (mpirun --oversubscribe, OMPI_MCA_mpi_yield_when_idle=1): "
         "times at "
      << Fmt(maxRanks, "%.0f")
      << " ranks measure the overhead of sharing cores, not a speed-up; the per-rank work "
         "(segments, fragments), the traffic and the memory are the meaningful figures there.\n";
  }
  f << "\nColumns: ranks x threads per rank; elements (the largest rank's share); speed-up = the "
       "one-process median / this median (weak scaling: the efficiency, ideal 1); tracing: "
       "medians of the busiest rank's wall and CPU seconds up to its last tile, and of all ranks' "
       "CPU seconds (x the one-process run's); after tracing: rank 0's time after the slowest "
       "rank's last tile (exchange, compositing, the bands' gather); segments traced "
       "by the busiest rank and by all (x the one-process render of the whole mesh: work lost "
       "to per-rank early termination); fragments sent (after merging) by the busiest rank and "
       "by all; fragments per covered pixel = all fragments / pixels with alpha > 0; bytes sent "
       "to other ranks, all ranks; the largest rank's acceleration memory (mesh tables and BVH) "
       "and its bytes per element; pixels whose fragments were merged (over "
       "MaximumNumberOfFragments on a rank); the largest |RGBA - one process| over all pixels "
       "and channels; the 1-minute load average as the row started.\n";

  f << "\n## Strong scaling\n";
  for (const char* scene : { "twisted-ramp", "cad-4k" })
  {
    const Row* r = nullptr;
    for (const Row& q : rows)
    {
      r = q.Scene == scene ? &q : r;
    }
    if (!r)
    {
      f << "\n### " << scene << "\n\nNot run (no gmsh mesh: give --meshes).\n";
      continue;
    }
    f << "\n### " << scene << ", " << Fmt(r->Elements, "%.0f") << " elements\n";
    ScalingTable(f, rows, scene);
  }
  f << "\n## Weak scaling\n\nThe twisted mesh at Resolution round(8 N^(1/3)), 5 Resolution^3 "
       "tetrahedra: about 2560 per rank.\n";
  ScalingTable(f, rows, "twisted-weak");
  Projection(f, rows);
  std::printf("cqmpibench: wrote %s from %zu rows\n", opt.Out.c_str(), rows.size());
  return 0;
}

int Usage(const char* msg)
{
  std::fprintf(stderr,
    "cqmpibench: %s\nusage: mpirun -np N cqmpibench --csv FILE [--meshes DIR] [--repeats K] "
    "[--threads T] [--size WxH] [--smoke]\n"
    "       cqmpibench --report FILE --out FILE.md [--commit TEXT] [--command TEXT]\n",
    msg);
  return 2;
}
} // namespace

int main(int argc, char** argv)
{
  Options opt;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--csv")
    {
      opt.Csv = value();
    }
    else if (a == "--meshes")
    {
      opt.Meshes = value();
    }
    else if (a == "--repeats")
    {
      opt.Repeats = std::atoi(value().c_str());
    }
    else if (a == "--threads")
    {
      opt.Threads = std::atoi(value().c_str());
    }
    else if (a == "--size")
    {
      const std::string v = value();
      if (std::sscanf(v.c_str(), "%dx%d", &opt.W, &opt.H) != 2 || opt.W < 1 || opt.H < 1)
      {
        return Usage(("--size needs WxH, not '" + v + "'").c_str());
      }
    }
    else if (a == "--smoke")
    {
      opt.Smoke = true;
    }
    else if (a == "--report")
    {
      opt.Report = value();
    }
    else if (a == "--out")
    {
      opt.Out = value();
    }
    else if (a == "--commit")
    {
      opt.Commit = value();
    }
    else if (a == "--command")
    {
      opt.Command = value();
    }
    else
    {
      return Usage(("unknown argument '" + a + "'").c_str());
    }
  }
  if (!opt.Report.empty())
  {
    if (opt.Out.empty())
    {
      return Usage("--report needs --out FILE.md");
    }
    return WriteReport(opt);
  }
  if (opt.Csv.empty())
  {
    return Usage("give --csv FILE (a run) or --report FILE --out FILE.md");
  }
  if (opt.Repeats < 1)
  {
    return Usage("--repeats needs a whole number >= 1");
  }
  if (opt.Smoke)
  {
    opt.Repeats = 1;
    opt.W = 48;
    opt.H = 45;
  }
  vtkNew<vtkMPIController> controller;
  controller->Initialize(&argc, &argv);
  vtkMultiProcessController::SetGlobalController(controller);
  int status = RunAll(opt);
  int worst = 0;
  controller->AllReduce(&status, &worst, 1, vtkCommunicator::MAX_OP);
  vtkMultiProcessController::SetGlobalController(nullptr);
  controller->Finalize();
  return worst;
}
