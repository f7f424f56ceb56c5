// SPDX-License-Identifier: BSD-3-Clause
// cqbench: error against run time for vtkCurvedQuadraticRayCaster and
// vtkCurvedQuadraticCutter, and for what a VTK user would use instead, on the
// same scenes in the same run, every image scored against an independent
// reference (Testing/Reference/cqMarchReference.h) that shares no code with
// the filters.
//
//   cqbench --full  [--out DIR] [--meshes DIR] [--only NAME[,NAME]] [--peer-budget S]
//                   [--time-budget MIN] [--images DIR]
//   cqbench --smoke --out DIR [--meshes DIR] [--only ...]
//   cqbench --replot DIR/results.csv --out DIR   (the plots and results.md again)
//
// --full writes DIR/results.csv (every row), DIR/reference.csv (the
// reference's convergence per scene), DIR/results.md and the plots DIR/*.png
// (DIR defaults to docs/benchmark); it never writes anywhere else. --meshes names
// the folder holding the gmsh meshes cad-*.vtk that scripts/benchmark.sh
// makes from Testing/Benchmark/cad.geo (without it those scenes are left
// out, and the report says so). Groups for --only: twisted-cut, figure12,
// figure7, figure8, twisted-ramp, twisted-stiff, cad, scale, cad-scale,
// pixels, ball, kiefer, mapper.
// The mapper peers and the plots need an X display: run under xvfb-run.
// --smoke (tiny sizes, one timed run per row, every code path) exits 1 when
// an error figure is NaN or one of our rows fails.
//
// Budgets: a row's timed runs are 5 after the cold run, 3 when the cold run
// took over 2 s, 1 over 20 s. A peer whose time, predicted from its previous
// setting or the previous mesh of a series, exceeds --peer-budget (seconds,
// default 90) is a "skipped" row; after --time-budget every further row is.
#include "cqMapperFrameRate.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqMarchReference.h"
#include "cqTestUtil.h"

#include "vtkAxis.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkCellLocatorStrategy.h"
#include "vtkChartLegend.h"
#include "vtkChartXY.h"
#include "vtkColorTransferFunction.h"
#include "vtkContextScene.h"
#include "vtkContextView.h"
#include "vtkContourValues.h"
#include "vtkCutter.h"
#include "vtkDataSetTriangleFilter.h"
#include "vtkDoubleArray.h"
#include "vtkFixedPointVolumeRayCastMapper.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPen.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPlotLine.h"
#include "vtkPlotPoints.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkProbeFilter.h"
#include "vtkProjectedTetrahedraMapper.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkResampleToImage.h"
#include "vtkSMPTools.h"
#include "vtkSmartVolumeMapper.h"
#include "vtkStaticCellLocator.h"
#include "vtkTable.h"
#include "vtkTessellatorFilter.h"
#include "vtkTextProperty.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkUnstructuredGridVolumeRayCastMapper.h"
#include "vtkVersion.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace
{
using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
const double NaN = std::numeric_limits<double>::quiet_NaN();

//------------------------------------------------------------------------------
// Options and rows
//------------------------------------------------------------------------------
struct Options
{
  bool Smoke = false;
  std::string Out;
  std::string Meshes; // folder of the gmsh meshes cad-*.vtk
  std::string Images; // when set, every row's image is written there as PNG
  std::string Replot; // a results.csv to draw the plots from, without running
  std::vector<std::string> Only;
  double PeerBudget = 90; // seconds per peer row (all its runs)
  double TimeBudget = 0;  // seconds for the whole run; rows after it are skipped (0: none)
  int Runs = 5;           // timed runs after the cold one
  bool Want(const std::string& group) const
  {
    return this->Only.empty() ||
      std::find(this->Only.begin(), this->Only.end(), group) != this->Only.end();
  }
};

struct Row
{
  std::string Scene, Kind, Method, Setting, Note;
  bool Peer = false;
  int Threads = 2, W = 0, H = 0;
  long long Elements = 0;
  double First = NaN;  // first update: intake / BVH / tessellation / resampling included
  double Median = NaN; // median of the timed runs (warm caches)
  int Runs = 0;
  double PeakMB = NaN; // peak resident memory during the row above the memory before it
  double AccelBytesPerElement = NaN;
  double RaysPerSecondPerCore = NaN, SamplesPerSecondPerCore = NaN;
  double ErrMax = NaN, ErrRms = NaN;     // against the independent reference
  double TightMax = NaN, TightRms = NaN; // against our EXACT at kTight (images only)
  long long MaskErrors = -1;
  std::string ErrorSize;
  bool Skipped = false, Failed = false;
  bool Empty = false; // renders nothing: its error is the image's own
};
std::vector<Row> Rows;
const Clock::time_point Start = Clock::now();
std::string CommandLine;

/// Per scene: what the reference cost and how well it converged.
struct RefReport
{
  std::string Scene, Kind;
  int W = 0, H = 0;
  long long Pixels = 0, Uniform = 0, Samples = 0, NotConverged = 0;
  double Seconds = NaN, SelfMax = NaN, SelfRms = NaN;
  double TightMax = NaN; // our EXACT at kTight against it, on the same pixels
};
std::vector<RefReport> RefReports;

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

std::string Size(int w, int h)
{
  return std::to_string(w) + "x" + std::to_string(h);
}

void PrintRow(const Row& r)
{
  std::printf("%-13s %-5s %-28s %-30s thr %d %5dx%-5d el %8lld | first %8s s  median %9s s (%d) "
              "| peak %7s MB accel %6s B/el | rays/s/core %8s samples/s/core %8s | err max %8s "
              "rms %8s | tight %8s | mask %3s [%s] %s%s\n",
    r.Scene.c_str(), r.Kind.c_str(), r.Method.c_str(), r.Setting.c_str(), r.Threads, r.W, r.H,
    r.Elements, Fmt(r.First).c_str(), Fmt(r.Median, "%.4g").c_str(), r.Runs, Fmt(r.PeakMB).c_str(),
    Fmt(r.AccelBytesPerElement, "%.0f").c_str(), Fmt(r.RaysPerSecondPerCore).c_str(),
    Fmt(r.SamplesPerSecondPerCore).c_str(), Fmt(r.ErrMax).c_str(), Fmt(r.ErrRms).c_str(),
    Fmt(r.TightMax).c_str(), r.MaskErrors < 0 ? "-" : std::to_string(r.MaskErrors).c_str(),
    r.ErrorSize.c_str(), r.Empty ? "RENDERS NOTHING; " : "", r.Note.c_str());
  std::fflush(stdout);
}

void AddRow(const Row& r)
{
  Rows.push_back(r);
  PrintRow(r);
}

/// True (and a "skipped" row is added) once the whole run's time budget is spent.
bool OutOfTime(const Options& opt, Row r)
{
  if (opt.TimeBudget <= 0 || Seconds(Start) < opt.TimeBudget)
  {
    return false;
  }
  r.Skipped = true;
  r.Note = "skipped: the run's time budget (" + std::to_string(int(opt.TimeBudget / 60)) +
    " min) was spent";
  AddRow(r);
  return true;
}

//------------------------------------------------------------------------------
// Memory: the peak is reset per row (/proc/self/clear_refs, value 5), so each
// row reports its own peak above the resident size it started from.
//------------------------------------------------------------------------------
double StatusMB(const char* key)
{
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
  {
    if (line.compare(0, std::string(key).size(), key) == 0)
    {
      return std::atof(line.c_str() + std::string(key).size() + 1) / 1024.0;
    }
  }
  return NaN;
}
void ResetPeak()
{
  std::ofstream("/proc/self/clear_refs") << "5";
}

struct Timing
{
  double First = NaN, Median = NaN, PeakMB = NaN;
  int Runs = 0;
};

/// Runs `f` once cold, then `runs` more times (3 when the cold run took over
/// 2 s, 1 over 20 s, to keep the whole benchmark within its budget); `f`
/// returns false on failure.
Timing TimeIt(const std::function<bool()>& f, int runs)
{
  Timing t;
  ResetPeak();
  const double rss0 = StatusMB("VmRSS:");
  auto t0 = Clock::now();
  if (!f())
  {
    return t;
  }
  t.First = Seconds(t0);
  if (t.First > 20)
  {
    runs = std::min(runs, 1);
  }
  else if (t.First > 2)
  {
    runs = std::min(runs, 3);
  }
  std::vector<double> times;
  for (int k = 0; k < runs; ++k)
  {
    t0 = Clock::now();
    if (!f())
    {
      return t;
    }
    times.push_back(Seconds(t0));
  }
  if (times.empty())
  {
    times.push_back(t.First);
  }
  std::sort(times.begin(), times.end());
  const size_t n = times.size();
  t.Median = n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2]);
  t.Runs = static_cast<int>(n);
  t.PeakMB = StatusMB("VmHWM:") - rss0;
  return t;
}

/// A row's timing columns from one TimeIt; a NaN median marks the row failed.
void StoreTiming(const Timing& t, Row& r)
{
  r.First = t.First;
  r.Median = t.Median;
  r.Runs = t.Runs;
  r.PeakMB = t.PeakMB;
  r.Failed = std::isnan(t.Median);
}

/// TimeIt over re-executions of a pipeline stage (Modified + Update); a run
/// fails when the stage's output is empty.
Timing TimeUpdates(vtkAlgorithm* a, int runs)
{
  return TimeIt(
    [a]
    {
      a->Modified();
      a->Update();
      auto* out = vtkDataSet::SafeDownCast(a->GetOutputDataObject(0));
      return out && out->GetNumberOfPoints() > 0;
    },
    runs);
}

//------------------------------------------------------------------------------
// Scenes
//------------------------------------------------------------------------------
struct Scene
{
  std::string Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  std::string Array;
  bool CellData = false;
  vtkSmartPointer<vtkVolumeProperty> Property;
  vtkSmartPointer<vtkCamera> Camera;
  int W = 0, H = 0;   // timed size
  int EW = 0, EH = 0; // size of the error measurement (same camera)
  double Diagonal() const
  {
    double b[6];
    this->Grid->GetBounds(b);
    return std::sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) +
      (b[5] - b[4]) * (b[5] - b[4]));
  }
  int Association() const
  {
    return this->CellData ? vtkDataObject::FIELD_ASSOCIATION_CELLS
                          : vtkDataObject::FIELD_ASSOCIATION_POINTS;
  }
  vtkDataArray* Scalars() const
  {
    return this->CellData ? this->Grid->GetCellData()->GetArray(this->Array.c_str())
                          : this->Grid->GetPointData()->GetArray(this->Array.c_str());
  }
};

vtkSmartPointer<vtkUnstructuredGrid> PaperMesh(int scene, int resolution)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetScene(scene);
  src->SetResolution(resolution);
  src->Update();
  vtkSmartPointer<vtkUnstructuredGrid> g = src->GetOutput();
  return g;
}

Scene PaperScene(const std::string& name, int scene, int resolution, int w, int h, int ew, int eh)
{
  Scene s;
  s.Name = name;
  s.Grid = PaperMesh(scene, resolution);
  s.Array = s.Grid->GetPointData()->GetScalars()->GetName();
  s.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(scene, s.Property);
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  vtkCurvedQuadraticPaperSource::ConfigureCamera(scene, s.Camera);
  s.W = w;
  s.H = h;
  s.EW = ew;
  s.EH = eh;
  return s;
}

/// cqrender's default transfer function for a file (its --tf ramp): the
/// cool-to-warm map in VTK's diverging colour space and an opacity ramp from
/// `low` to `high` over the range, unit distance diagonal / `unitDivisor`.
/// Nothing is transparent, so nothing can be culled. The stiff scene raises
/// the opacity to 0.999 over a unit distance of diagonal / 2000.
void RampProperty(Scene& s, double low = 0.2, double high = 0.8, double unitDivisor = 20)
{
  double range[2];
  s.Scalars()->GetRange(range);
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToDiverging();
  ctf->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> pwf;
  pwf->AddPoint(range[0], low);
  pwf->AddPoint(range[1], high);
  s.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  s.Property->SetColor(ctf);
  s.Property->SetScalarOpacity(pwf);
  s.Property->SetScalarOpacityUnitDistance(s.Diagonal() / unitDivisor);
}

/// An oblique 30 degree camera that frames the bounds.
void ObliqueCamera(Scene& s)
{
  double b[6];
  s.Grid->GetBounds(b);
  const double c[3] = { 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]) };
  const double dist = 0.5 * s.Diagonal() / std::sin(15 * M_PI / 180);
  const double dir[3] = { 0.5, -0.75, 0.433 }; // unit: 60 degrees from the view-up axis z
  s.Camera = vtkSmartPointer<vtkCamera>::New();
  s.Camera->SetFocalPoint(c);
  s.Camera->SetPosition(c[0] + dist * dir[0], c[1] + dist * dir[1], c[2] + dist * dir[2]);
  s.Camera->SetViewUp(0, 0, 1);
  s.Camera->SetViewAngle(30);
}

/// A .vtu or legacy .vtk file, or nullptr (with a message).
vtkSmartPointer<vtkUnstructuredGrid> ReadGrid(const std::string& file)
{
  if (!std::filesystem::exists(file))
  {
    std::fprintf(stderr, "cqbench: %s does not exist\n", file.c_str());
    return nullptr;
  }
  vtkSmartPointer<vtkUnstructuredGrid> g = cqtest::ReadGrid(file);
  if (!g || g->GetNumberOfCells() == 0)
  {
    std::fprintf(stderr, "cqbench: %s holds no cells\n", file.c_str());
    return nullptr;
  }
  return g;
}

/// The harmonic function exp(k x') cos(k y') (x', y' from the bounds' low
/// corner, k = pi / the largest extent) as the point array "harmonic": smooth,
/// not a polynomial, so no quadratic element holds it exactly.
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

/// A real file with cqrender's default look (RampProperty, ObliqueCamera). A
/// vector array becomes its magnitude, stored as a scalar array so every peer
/// reads the same field.
bool FileScene(const std::string& name, vtkUnstructuredGrid* grid, const std::string& array,
  bool cellData, int w, int h, int ew, int eh, Scene& s)
{
  s.Grid = grid;
  vtkDataSetAttributes* attrs = cellData
    ? static_cast<vtkDataSetAttributes*>(s.Grid->GetCellData())
    : static_cast<vtkDataSetAttributes*>(s.Grid->GetPointData());
  vtkDataArray* a = attrs ? attrs->GetArray(array.c_str()) : nullptr;
  if (!a)
  {
    std::fprintf(stderr, "cqbench: %s: no array '%s'\n", name.c_str(), array.c_str());
    return false;
  }
  s.Name = name;
  s.CellData = cellData;
  s.Array = array;
  if (a->GetNumberOfComponents() > 1)
  {
    vtkNew<vtkDoubleArray> mag;
    s.Array = "|" + array + "|";
    mag->SetName(s.Array.c_str());
    mag->SetNumberOfTuples(a->GetNumberOfTuples());
    for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
    {
      double m = 0;
      for (int c = 0; c < a->GetNumberOfComponents(); ++c)
      {
        m += a->GetComponent(t, c) * a->GetComponent(t, c);
      }
      mag->SetValue(t, std::sqrt(m));
    }
    attrs->AddArray(mag);
  }
  attrs->SetActiveScalars(s.Array.c_str());
  RampProperty(s);
  ObliqueCamera(s);
  s.W = w;
  s.H = h;
  s.EW = ew;
  s.EH = eh;
  return true;
}

/// Set when an input the run was given cannot be read: the run then fails.
bool MissingInput = false;

/// The gmsh mesh `cad-<size>.vtk` of --meshes with the harmonic field, or
/// false (without --meshes, quietly: those scenes are left out).
bool CadScene(const Options& opt, const std::string& size, int w, int h, int ew, int eh, Scene& s)
{
  if (opt.Meshes.empty())
  {
    return false;
  }
  vtkSmartPointer<vtkUnstructuredGrid> g = ReadGrid(opt.Meshes + "/cad-" + size + ".vtk");
  if (!g)
  {
    MissingInput = true;
    return false;
  }
  AddHarmonicField(g);
  return FileScene("cad-" + size, g, "harmonic", false, w, h, ew, eh, s);
}

//------------------------------------------------------------------------------
// Images: premultiplied RGBA in doubles, i fastest, j = 0 the bottom row
//------------------------------------------------------------------------------
struct Image
{
  int W = 0, H = 0;
  std::vector<double> RGBA;
  bool SubsetOnly = false; // only the reference's pixels were computed
};

bool Grab(vtkImageData* out, const char* name, double scale, Image& img)
{
  vtkDataArray* a = out ? out->GetPointData()->GetArray(name) : nullptr;
  if (!a || a->GetNumberOfComponents() != 4)
  {
    return false;
  }
  int dims[3];
  out->GetDimensions(dims);
  img.W = dims[0];
  img.H = dims[1];
  img.RGBA.resize(static_cast<size_t>(4 * a->GetNumberOfTuples()));
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    for (int c = 0; c < 4; ++c)
    {
      img.RGBA[4 * t + c] = a->GetComponent(t, c) * scale;
    }
  }
  return true;
}

/// The image over black as an 8-bit PNG, for looking at what was compared.
void SaveImage(const Options& opt, const Image& img, const std::string& name)
{
  if (opt.Images.empty() || img.RGBA.empty())
  {
    return;
  }
  vtkNew<vtkImageData> out;
  out->SetDimensions(img.W, img.H, 1);
  vtkNew<vtkUnsignedCharArray> c;
  c->SetNumberOfComponents(4);
  c->SetNumberOfTuples(static_cast<vtkIdType>(img.W) * img.H);
  for (size_t k = 0; k < img.RGBA.size(); ++k)
  {
    const double v = k % 4 == 3 ? 1.0 : img.RGBA[k];
    c->SetValue(static_cast<vtkIdType>(k),
      static_cast<unsigned char>(std::lround(255 * std::min(1.0, std::max(0.0, v)))));
  }
  out->GetPointData()->SetScalars(c);
  std::string file = name;
  for (char& ch : file)
  {
    ch = std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '.' ? ch : '_';
  }
  vtkNew<vtkPNGWriter> png;
  png->SetFileName((opt.Images + "/" + file + ".png").c_str());
  png->SetInputData(out);
  png->Write();
}

//------------------------------------------------------------------------------
// The reference: the independent marcher on a seeded subset of the pixels
//------------------------------------------------------------------------------
/// Our own tight setting (MaximumError, no early termination), the second
/// error column: the contract's tightest, 1e-8.
constexpr double kTight = 1e-8;

struct Reference
{
  int W = 0, H = 0;
  std::vector<int> Pixels; // the first Uniform drawn uniformly, then our worst
  size_t Uniform = 0;
  std::vector<double> RGBA; // 4 per entry of Pixels
  Image Tight;              // our EXACT at kTight without early termination, every pixel
  double MaxValue = 0;      // the largest RGBA component of the reference
  bool Ok = false;
};

/// A stable seed from a scene's name (FNV-1a), so every run draws the same pixels.
uint64_t SeedOf(const std::string& name)
{
  uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : name)
  {
    h = (h ^ ch) * 1099511628211ull;
  }
  return h;
}

/// `uniform` distinct pixels drawn with std::mt19937_64 (its sequence is fixed
/// by the standard; the modulo's bias is below 1e-12), then the `worst` pixels
/// where our default image differs most from our tight one (the best estimate
/// of our worst pixels before the reference exists). All pixels when the image
/// has no more than that.
std::vector<int> ChoosePixels(const std::string& scene, int w, int h, int uniform, int worst,
  const Image& ours, const Image& tight, size_t& nUniform)
{
  const int n = w * h;
  std::vector<int> pixels;
  if (n <= uniform + worst)
  {
    for (int p = 0; p < n; ++p)
    {
      pixels.push_back(p);
    }
    nUniform = pixels.size();
    return pixels;
  }
  std::mt19937_64 rng(SeedOf(scene));
  std::set<int> chosen;
  while (static_cast<int>(chosen.size()) < uniform)
  {
    const int p = static_cast<int>(rng() % static_cast<uint64_t>(n));
    if (chosen.insert(p).second)
    {
      pixels.push_back(p);
    }
  }
  nUniform = pixels.size();
  if (ours.RGBA.size() == tight.RGBA.size() && !ours.RGBA.empty())
  {
    std::vector<std::pair<double, int>> diff;
    for (int p = 0; p < n; ++p)
    {
      double d = 0;
      for (int c = 0; c < 4; ++c)
      {
        d = std::max(d, std::fabs(ours.RGBA[4 * p + c] - tight.RGBA[4 * p + c]));
      }
      if (d > 0 && !chosen.count(p))
      {
        diff.emplace_back(d, p);
      }
    }
    const size_t k = std::min(diff.size(), static_cast<size_t>(worst));
    std::partial_sort(diff.begin(), diff.begin() + k, diff.end(),
      [](const std::pair<double, int>& a, const std::pair<double, int>& b)
      { return a.first > b.first; });
    for (size_t q = 0; q < k; ++q)
    {
      pixels.push_back(diff[q].second);
    }
  }
  return pixels;
}

/// Scores an image against the reference: max over every reference pixel,
/// RMS over the uniformly drawn ones (an unbiased estimate of the image's), and
/// the same against our tight image (every pixel, or the subset for a subset
/// image). A row whose pixels are all below 1/255 where the reference is not
/// renders nothing.
void Score(const Image& img, const Reference& ref, Row& r)
{
  r.ErrMax = r.ErrRms = r.TightMax = r.TightRms = NaN;
  if (img.RGBA.empty() || img.W != ref.W || img.H != ref.H || !ref.Ok)
  {
    return;
  }
  double m = 0, s = 0, top = 0;
  for (size_t k = 0; k < ref.Pixels.size(); ++k)
  {
    for (int c = 0; c < 4; ++c)
    {
      const double v = img.RGBA[4 * static_cast<size_t>(ref.Pixels[k]) + c];
      const double d = std::fabs(v - ref.RGBA[4 * k + c]);
      m = d > m || std::isnan(d) ? d : m;
      top = std::max(top, std::fabs(v));
      if (k < ref.Uniform)
      {
        s += d * d;
      }
    }
  }
  r.ErrMax = m;
  r.ErrRms = std::sqrt(s / (4.0 * ref.Uniform));
  r.Empty = top < 1.0 / 255 && ref.MaxValue > 0.05;
  r.ErrorSize = std::to_string(ref.Pixels.size()) + " px of " + Size(ref.W, ref.H);
  if (ref.Tight.RGBA.size() != img.RGBA.size())
  {
    return;
  }
  m = s = 0;
  size_t n = 0;
  auto add = [&](size_t p)
  {
    for (int c = 0; c < 4; ++c)
    {
      const double d = std::fabs(img.RGBA[4 * p + c] - ref.Tight.RGBA[4 * p + c]);
      m = d > m || std::isnan(d) ? d : m;
      s += d * d;
      ++n;
    }
  };
  if (img.SubsetOnly)
  {
    for (int p : ref.Pixels)
    {
      add(static_cast<size_t>(p));
    }
  }
  else
  {
    for (size_t p = 0; p < img.RGBA.size() / 4; ++p)
    {
      add(p);
    }
  }
  r.TightMax = m;
  r.TightRms = std::sqrt(s / n);
}

//------------------------------------------------------------------------------
// Our ray caster
//------------------------------------------------------------------------------
/// The filter's defaults, read once from a default-constructed caster, so the
/// rows labelled "default" always run (and name) what the filter does.
struct FilterDefaults
{
  int N;
  double Step, MaxError, FieldTol, IntTol, Termination;
  FilterDefaults()
  {
    vtkNew<vtkCurvedQuadraticRayCaster> c;
    this->N = c->GetTessellationLevel();
    this->Step = c->GetSampleDistance();
    this->MaxError = c->GetMaximumError();
    this->FieldTol = c->GetFieldTolerance();
    this->IntTol = c->GetIntegrationTolerance();
    this->Termination = c->GetTerminationTransmittance();
  }
};

const FilterDefaults& Defaults()
{
  static const FilterDefaults d;
  return d;
}

struct CasterSettings
{
  int Method = vtkCurvedQuadraticRayCaster::EXACT;
  int N = Defaults().N;
  double Step = Defaults().Step; // world units, 0: diagonal / 500
  double MaxError = Defaults().MaxError;
  double FieldTol = Defaults().FieldTol, IntTol = Defaults().IntTol;
  double Termination = Defaults().Termination;
};

/// A tolerance as it is written by hand: 1e-7, 2.5e-5 (not 1e-07, 0.0001).
std::string ShortSci(double v)
{
  char b[64];
  std::snprintf(b, sizeof b, "%.2e", v);
  std::string m(b), e;
  const size_t ep = m.find('e');
  if (ep != std::string::npos)
  {
    e = m.substr(ep + 1);
    m = m.substr(0, ep);
  }
  while (m.find('.') != std::string::npos && (m.back() == '0' || m.back() == '.'))
  {
    m.pop_back();
  }
  const bool negative = !e.empty() && e[0] == '-';
  size_t k = (!e.empty() && (e[0] == '-' || e[0] == '+')) ? 1 : 0;
  while (k + 1 < e.size() && e[k] == '0')
  {
    ++k;
  }
  const std::string digits = e.substr(k);
  return digits == "0" ? m : m + "e" + (negative ? "-" : "") + digits;
}

/// The row label of our EXACT default (its MaximumError).
const std::string& DefaultSetting()
{
  static const std::string label = "default (max error " + ShortSci(Defaults().MaxError) + ")";
  return label;
}

/// The row label of a MaximumError sweep row, and its E back from a label.
std::string MaxErrorSetting(double e)
{
  return "max error " + ShortSci(e);
}

vtkSmartPointer<vtkCurvedQuadraticRayCaster> MakeCaster(
  const Scene& s, const CasterSettings& cs, int w, int h)
{
  auto rc = vtkSmartPointer<vtkCurvedQuadraticRayCaster>::New();
  rc->SetInputData(s.Grid);
  rc->SetInputArrayToProcess(0, 0, 0, s.Association(), s.Array.c_str());
  rc->SetCamera(s.Camera);
  rc->SetVolumeProperty(s.Property);
  rc->SetImageSize(w, h);
  rc->SetMethod(cs.Method);
  rc->SetTessellationLevel(cs.N);
  rc->SetSampleDistance(cs.Step);
  rc->SetMaximumError(cs.MaxError);
  rc->SetFieldTolerance(cs.FieldTol);
  rc->SetIntegrationTolerance(cs.IntTol);
  rc->SetTerminationTransmittance(cs.Termination);
  return rc;
}

bool RenderOnce(const Scene& s, const CasterSettings& cs, int w, int h, Image& img)
{
  auto rc = MakeCaster(s, cs, w, h);
  rc->Update();
  return Grab(rc->GetOutput(), "RGBA", 1, img);
}

/// Samples per ray of the marcher: enough to see every element of the mesh
/// (16 per element size along the mesh's diagonal), at least 256.
int MarchSamples(const Scene& s)
{
  return std::max(256, static_cast<int>(16 * std::cbrt(double(s.Grid->GetNumberOfCells()))));
}

/// Our tight image, the pixel subset and the independent reference on it.
Reference MakeReference(const Options& opt, const Scene& s)
{
  Reference ref;
  ref.W = s.EW;
  ref.H = s.EH;
  vtkSMPTools::Initialize(2);
  CasterSettings tight;
  tight.MaxError = kTight;
  tight.Termination = 0;
  auto t0 = Clock::now();
  Image ours;
  if (!RenderOnce(s, tight, s.EW, s.EH, ref.Tight) ||
    !RenderOnce(s, CasterSettings(), s.EW, s.EH, ours))
  {
    std::fprintf(stderr, "cqbench: %s: our tight image failed\n", s.Name.c_str());
  }
  const double tightSeconds = Seconds(t0);
  const int uniform = opt.Smoke ? 256 : 4096, worst = opt.Smoke ? 16 : 64;
  ref.Pixels = ChoosePixels(s.Name, s.EW, s.EH, uniform, worst, ours, ref.Tight, ref.Uniform);

  RefReport rep;
  rep.Scene = s.Name;
  rep.Kind = "image";
  rep.W = s.EW;
  rep.H = s.EH;
  rep.Pixels = static_cast<long long>(ref.Pixels.size());
  rep.Uniform = static_cast<long long>(ref.Uniform);
  cqref::Options o;
  o.Samples = MarchSamples(s);
  cqref::MarchReference::Headlight(s.Camera, s.EW, s.EH, o.ToLight); // lit scenes
  rep.Samples = o.Samples;
  cqref::MarchReference march;
  std::string err;
  t0 = Clock::now();
  if (!march.Build(s.Grid, s.Scalars(), s.CellData, s.Property, o, err))
  {
    std::fprintf(
      stderr, "cqbench: %s: the reference refused the scene: %s\n", s.Name.c_str(), err.c_str());
    RefReports.push_back(rep);
    return ref;
  }
  const std::vector<cqref::PixelResult> px = march.Pixels(s.Camera, s.EW, s.EH, ref.Pixels);
  rep.Seconds = Seconds(t0);
  ref.RGBA.resize(4 * px.size());
  double selfMax = 0, selfSq = 0, tightMax = 0;
  for (size_t k = 0; k < px.size(); ++k)
  {
    for (int c = 0; c < 4; ++c)
    {
      ref.RGBA[4 * k + c] = px[k].RGBA[c];
      ref.MaxValue = std::max(ref.MaxValue, std::fabs(px[k].RGBA[c]));
      if (!ref.Tight.RGBA.empty())
      {
        tightMax = std::max(tightMax,
          std::fabs(ref.Tight.RGBA[4 * static_cast<size_t>(ref.Pixels[k]) + c] - px[k].RGBA[c]));
      }
    }
    selfMax = std::max(selfMax, px[k].SelfDifference);
    selfSq += px[k].SelfDifference * px[k].SelfDifference;
    rep.NotConverged += px[k].Converged ? 0 : 1;
  }
  rep.SelfMax = selfMax;
  rep.SelfRms = px.empty() ? NaN : std::sqrt(selfSq / px.size());
  rep.TightMax = ref.Tight.RGBA.empty() ? NaN : tightMax;
  ref.Ok = !px.empty();
  RefReports.push_back(rep);
  std::printf("%-13s reference: %zu of %dx%d pixels (%zu seeded, %zu our worst), %d samples per "
              "ray: %.2f s; self-convergence (N vs 2N) max %.3g rms %.3g, %lld not converged; "
              "our EXACT %g (%.2f s) differs by at most %.3g\n",
    s.Name.c_str(), ref.Pixels.size(), s.EW, s.EH, ref.Uniform, ref.Pixels.size() - ref.Uniform,
    o.Samples, rep.Seconds, rep.SelfMax, rep.SelfRms, rep.NotConverged, kTight, tightSeconds,
    rep.TightMax);
  std::fflush(stdout);
  return ref;
}

/// An image row of the scene, at its size (ours or a peer's).
Row ImageRow(
  const Scene& s, const std::string& method, const std::string& setting, bool peer, int threads)
{
  Row r;
  r.Scene = s.Name;
  r.Kind = "image";
  r.Method = method;
  r.Setting = setting;
  r.Peer = peer;
  r.Threads = threads;
  r.W = s.W;
  r.H = s.H;
  r.Elements = s.Grid->GetNumberOfCells();
  return r;
}

/// One row of our ray caster: timed at the scene's size, scored at its error size.
void OursImage(const Options& opt, const Scene& s, const Reference& ref, const std::string& method,
  const std::string& setting, const CasterSettings& cs, int threads)
{
  Row r = ImageRow(s, method, setting, false, threads);
  if (OutOfTime(opt, r))
  {
    return;
  }
  vtkSMPTools::Initialize(threads);
  auto rc = MakeCaster(s, cs, s.W, s.H);
  const Timing t = TimeUpdates(rc, opt.Runs);
  vtkSMPTools::Initialize(2);
  StoreTiming(t, r);
  r.AccelBytesPerElement = static_cast<double>(rc->GetAccelerationMemory()) / r.Elements;
  r.RaysPerSecondPerCore = double(s.W) * s.H / t.Median / threads;
  r.SamplesPerSecondPerCore = rc->GetLastNumberOfFieldEvaluations() / t.Median / threads;
  Image img;
  if (s.EW == s.W && s.EH == s.H)
  {
    Grab(rc->GetOutput(), "RGBA", 1, img);
  }
  else
  {
    RenderOnce(s, cs, s.EW, s.EH, img);
  }
  Score(img, ref, r);
  SaveImage(opt, img, r.Scene + "-" + r.Method + "-" + r.Setting + "-" + std::to_string(threads));
  r.Note = "samples/s = field evaluations";
  AddRow(r);
}

//------------------------------------------------------------------------------
// Peer: ray marching with vtkProbeFilter. The reference's pixels are marched
// at midpoint samples every `step` along the rays of the ray contract
// (clipped to the mesh's bounding box), probed by one vtkProbeFilter whose
// vtkStaticCellLocator is built once before the timed runs, and composited
// front to back with VTK's transfer functions and opacity correction
// 1 - (1 - a)^(step / u). vtkProbeFilter on an unstructured source is serial
// in VTK 9.1: one thread. The time is extrapolated to the whole image.
//------------------------------------------------------------------------------
struct ProbeMarch
{
  const Scene* S = nullptr;
  const Reference* Ref = nullptr;
  double Step = 0;
  long long NumSamples = 0;
  vtkNew<vtkStaticCellLocator> Locator;
  vtkNew<vtkCellLocatorStrategy> Strategy;

  void Setup(const Scene& s, const Reference& ref)
  {
    this->S = &s;
    this->Ref = &ref;
    this->Locator->SetDataSet(s.Grid);
    this->Locator->BuildLocator();
    this->Strategy->SetCellLocator(this->Locator);
  }

  /// Marches the reference's pixels; `img` gets them (SubsetOnly).
  bool Run(double step, Image& img)
  {
    this->Step = step;
    double b[6];
    this->S->Grid->GetBounds(b);
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToDouble();
    const std::vector<int>& pixels = this->Ref->Pixels;
    std::vector<vtkIdType> first(pixels.size() + 1, 0);
    for (size_t k = 0; k < pixels.size(); ++k)
    {
      double o[3], d[3];
      cqref::MarchReference::PixelRay(this->S->Camera, this->Ref->W, this->Ref->H,
        pixels[k] % this->Ref->W, pixels[k] / this->Ref->W, o, d);
      // Slab test against the bounding box (unit direction: s in world units).
      double s0 = 0, s1 = HUGE_VAL;
      for (int a = 0; a < 3; ++a)
      {
        if (std::fabs(d[a]) < 1e-300)
        {
          if (o[a] < b[2 * a] || o[a] > b[2 * a + 1])
          {
            s1 = -1;
          }
          continue;
        }
        double ta = (b[2 * a] - o[a]) / d[a], tb = (b[2 * a + 1] - o[a]) / d[a];
        if (ta > tb)
        {
          std::swap(ta, tb);
        }
        s0 = std::max(s0, ta);
        s1 = std::min(s1, tb);
      }
      for (double s = s0 + 0.5 * step; s < s1; s += step)
      {
        pts->InsertNextPoint(o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]);
      }
      first[k + 1] = pts->GetNumberOfPoints();
    }
    vtkNew<vtkPolyData> samples;
    samples->SetPoints(pts);
    vtkNew<vtkProbeFilter> probe;
    probe->SetInputData(samples);
    probe->SetSourceData(this->S->Grid);
    probe->SetFindCellStrategy(this->Strategy);
    probe->Update();
    // A cell array of the source comes out as a point array of the samples.
    vtkDataArray* f = probe->GetOutput()->GetPointData()->GetArray(this->S->Array.c_str());
    vtkDataArray* mask = probe->GetOutput()->GetPointData()->GetArray("vtkValidPointMask");
    if (!f || !mask)
    {
      return false;
    }
    this->NumSamples = pts->GetNumberOfPoints();
    img.W = this->Ref->W;
    img.H = this->Ref->H;
    img.SubsetOnly = true;
    img.RGBA.assign(static_cast<size_t>(4) * img.W * img.H, 0.0);
    vtkColorTransferFunction* ctf = this->S->Property->GetRGBTransferFunction(0);
    vtkPiecewiseFunction* pwf = this->S->Property->GetScalarOpacity(0);
    const double expo = step / this->S->Property->GetScalarOpacityUnitDistance(0);
    for (size_t k = 0; k < pixels.size(); ++k)
    {
      double rgba[4] = { 0, 0, 0, 0 }, T = 1;
      for (vtkIdType p = first[k]; p < first[k + 1]; ++p)
      {
        if (mask->GetComponent(p, 0) == 0)
        {
          continue;
        }
        const double v = f->GetComponent(p, 0);
        const double a = std::min(1.0, std::max(0.0, pwf->GetValue(v)));
        double c[3];
        ctf->GetColor(v, c);
        const double alpha = a >= 1 ? 1.0 : 1.0 - std::pow(1.0 - a, expo);
        for (int q = 0; q < 3; ++q)
        {
          rgba[q] += T * alpha * c[q];
        }
        T *= 1.0 - alpha;
      }
      rgba[3] = 1 - T;
      for (int q = 0; q < 4; ++q)
      {
        img.RGBA[4 * static_cast<size_t>(pixels[k]) + q] = rgba[q];
      }
    }
    return true;
  }
};

Row PeerRow(const Scene& s, const std::string& method, const std::string& setting, int threads)
{
  return ImageRow(s, method, setting, true, threads);
}

/// What a peer row cost on the previous mesh of a series: the part that
/// grows with the mesh (linear in elements), the part that does not (a voxel
/// peer's renders: its grid is fixed), and the elements.
struct Cost
{
  double Scaled = 0, Fixed = 0, Elements = 1;
};
std::map<std::string, Cost> PeerCost;

bool OverBudget(const Options& opt, Row& r, double predicted, const std::string& why)
{
  if (predicted <= opt.PeerBudget)
  {
    return false;
  }
  r.Skipped = true;
  r.Note = "skipped: predicted " + Fmt(predicted, "%.0f") + " s (" + why + ") > budget " +
    Fmt(opt.PeerBudget, "%.0f") + " s";
  AddRow(r);
  return true;
}

/// True (and a skipped row) when a series predicts the row over budget.
bool SeriesOverBudget(const Options& opt, Row& r, const std::string& key)
{
  auto it = PeerCost.find(key);
  if (it == PeerCost.end())
  {
    return false;
  }
  const Cost& c = it->second;
  return OverBudget(opt, r, c.Scaled * r.Elements / c.Elements + c.Fixed,
    c.Fixed > 0 ? "conversion linear in elements from the last mesh, renders the same"
                : "linear in elements from the last mesh");
}

/// The probe march at each step (coarse to fine); returns false once over budget.
void PeerProbeMarch(const Options& opt, const Scene& s, const Reference& ref,
  const std::vector<double>& steps, const std::string& seriesKey)
{
  ProbeMarch pm;
  bool built = false;
  double buildSeconds = 0;
  double previous = 0, previousStep = 0;
  for (double step : steps)
  {
    Row r = PeerRow(s, "vtkProbeFilter march", "step diag/" + Fmt(s.Diagonal() / step, "%.0f"), 1);
    const std::string key = seriesKey + r.Method + r.Setting;
    if (OutOfTime(opt, r) || (!seriesKey.empty() && SeriesOverBudget(opt, r, key)) ||
      (previous > 0 && OverBudget(opt, r, previous * previousStep / step, "from the coarser step")))
    {
      return;
    }
    if (!built)
    {
      const auto tb = Clock::now();
      pm.Setup(s, ref);
      buildSeconds = Seconds(tb);
      built = true;
    }
    Image img;
    const auto t0 = Clock::now();
    const Timing t = TimeIt([&] { return pm.Run(step, img); }, opt.Runs);
    previous = Seconds(t0);
    previousStep = step;
    const double scale = double(s.W) * s.H / ref.Pixels.size();
    r.First = t.First * scale + buildSeconds;
    r.Median = t.Median * scale;
    r.Runs = t.Runs;
    r.PeakMB = t.PeakMB;
    r.Failed = std::isnan(t.Median);
    r.RaysPerSecondPerCore = ref.Pixels.size() / t.Median;
    r.SamplesPerSecondPerCore = pm.NumSamples / t.Median;
    Score(img, ref, r);
    SaveImage(opt, img, r.Scene + "-probe-" + r.Setting);
    r.Note = "time extrapolated from the " + std::to_string(ref.Pixels.size()) +
      " reference rays; the locator (" + Fmt(buildSeconds) +
      " s) is built once, outside the timed runs (in first); samples/s = probed points";
    if (!seriesKey.empty())
    {
      PeerCost[key] = { previous + buildSeconds, 0, double(s.Grid->GetNumberOfCells()) };
    }
    AddRow(r);
  }
}

//------------------------------------------------------------------------------
// Peers: VTK's volume mappers in an offscreen window, the framebuffer read
// back as RGBA over black (8 bits, so 1/510 is their floor).
//------------------------------------------------------------------------------
struct MapperRender
{
  vtkNew<vtkRenderWindow> Window;
  vtkNew<vtkRenderer> Renderer;
  vtkNew<vtkVolume> Volume;
  vtkNew<vtkCamera> Camera;

  MapperRender(const Scene& s, vtkAbstractVolumeMapper* mapper, int w, int h)
  {
    this->Window->SetOffScreenRendering(1);
    this->Window->SetAlphaBitPlanes(1);
    this->Window->SetMultiSamples(0);
    this->Window->SetSize(w, h);
    this->Window->AddRenderer(this->Renderer);
    this->Renderer->SetBackground(0, 0, 0);
    this->Renderer->SetBackgroundAlpha(0);
    this->Camera->DeepCopy(s.Camera);
    this->Renderer->SetActiveCamera(this->Camera);
    this->Volume->SetMapper(mapper);
    this->Volume->SetProperty(s.Property);
    this->Renderer->AddVolume(this->Volume);
  }
  bool Render()
  {
    this->Renderer->ResetCameraClippingRange();
    this->Window->Render();
    return true;
  }
  bool Read(Image& img)
  {
    vtkNew<vtkWindowToImageFilter> w2i;
    w2i->SetInput(this->Window);
    w2i->SetInputBufferTypeToRGBA();
    w2i->ReadFrontBufferOff();
    w2i->Update();
    return Grab(w2i->GetOutput(), "ImageScalars", 1.0 / 255, img) ||
      Grab(w2i->GetOutput(), w2i->GetOutput()->GetPointData()->GetScalars()->GetName(), 1.0 / 255,
        img);
  }
};

enum class MapperPeer
{
  TessellatorUG, // vtkTessellatorFilter + vtkUnstructuredGridVolumeRayCastMapper
  TriangleUG,    // vtkDataSetTriangleFilter + the same mapper
  TessellatorPT, // vtkTessellatorFilter + vtkProjectedTetrahedraMapper (OpenGL)
  ResampleFP,    // vtkResampleToImage + vtkFixedPointVolumeRayCastMapper
  ResampleSmart  // vtkResampleToImage + vtkSmartVolumeMapper (OpenGL ray casting)
};

/// One setting of a peer: the tessellator's subdivisions and chord error
/// (relative to the diagonal), or the resampling grid.
struct PeerSetting
{
  int Subdivisions = 3;
  double Chord = 1e-3;
  int Resample = 128;
};

std::string PeerName(MapperPeer kind)
{
  switch (kind)
  {
    case MapperPeer::TessellatorUG:
      return "Tessellator+UGVolumeRayCast";
    case MapperPeer::TriangleUG:
      return "TriangleFilter+UGVolumeRayCast";
    case MapperPeer::TessellatorPT:
      return "Tessellator+ProjectedTetra";
    case MapperPeer::ResampleFP:
      return "ResampleToImage+FixedPoint";
    default:
      return "ResampleToImage+SmartVolume";
  }
}

std::string PeerSettingLabel(MapperPeer kind, const PeerSetting& ps)
{
  if (kind == MapperPeer::ResampleFP || kind == MapperPeer::ResampleSmart)
  {
    return std::to_string(ps.Resample) + "^3";
  }
  if (kind == MapperPeer::TriangleUG)
  {
    return "corners only";
  }
  return "subdivisions " + std::to_string(ps.Subdivisions) + ", chord " + ShortSci(ps.Chord) +
    " diag";
}

/// vtkTessellatorFilter as a careful user sets it: at most `Subdivisions`
/// levels, an edge split while its midpoint is farther than Chord x the
/// diagonal from the chord or the field there differs from the linear
/// interpolant by more than Chord x the field's range.
void ConfigureTessellator(vtkTessellatorFilter* tess, vtkUnstructuredGrid* grid,
  const std::string& array, const PeerSetting& ps)
{
  double b[6];
  grid->GetBounds(b);
  const double diag = std::sqrt(
    (b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
  tess->SetInputData(grid);
  tess->SetOutputDimension(3);
  tess->SetMaximumNumberOfSubdivisions(ps.Subdivisions);
  tess->SetChordError(ps.Chord * diag);
  int index = -1;
  if (vtkDataArray* a = grid->GetPointData()->GetArray(array.c_str(), index))
  {
    double r[2];
    a->GetRange(r);
    tess->SetFieldCriterion(index, ps.Chord * std::max(r[1] - r[0], 1e-300));
  }
}

/// The mapper's input, prepared once per row (counted in First, not Median).
vtkSmartPointer<vtkDataSet> PeerInput(const Scene& s, MapperPeer kind, const PeerSetting& ps)
{
  if (kind == MapperPeer::TessellatorUG || kind == MapperPeer::TessellatorPT)
  {
    vtkNew<vtkTessellatorFilter> tess;
    ConfigureTessellator(tess, s.Grid, s.Array, ps);
    vtkNew<vtkDataSetTriangleFilter> tri;
    tri->SetInputConnection(tess->GetOutputPort());
    tri->Update();
    return tri->GetOutput();
  }
  if (kind == MapperPeer::TriangleUG)
  {
    vtkNew<vtkDataSetTriangleFilter> tri;
    tri->SetInputData(s.Grid);
    tri->Update();
    return tri->GetOutput();
  }
  vtkNew<vtkResampleToImage> rs;
  rs->SetInputDataObject(s.Grid);
  rs->SetSamplingDimensions(ps.Resample, ps.Resample, ps.Resample);
  rs->UseInputBoundsOn();
  rs->Update();
  vtkSmartPointer<vtkDataSet> out = vtkDataSet::SafeDownCast(rs->GetOutputDataObject(0));
  return out;
}

vtkSmartPointer<vtkAbstractVolumeMapper> PeerMapper(
  const Scene& s, MapperPeer kind, vtkDataSet* input)
{
  if (kind == MapperPeer::ResampleFP)
  {
    auto m = vtkSmartPointer<vtkFixedPointVolumeRayCastMapper>::New();
    m->SetInputData(input);
    m->SetScalarModeToUsePointFieldData();
    m->SelectScalarArray(s.Array.c_str());
    m->AutoAdjustSampleDistancesOff();
    m->SetImageSampleDistance(1);
    m->SetSampleDistance(s.Diagonal() / 500);
    m->SetNumberOfThreads(2);
    return m;
  }
  if (kind == MapperPeer::ResampleSmart)
  {
    auto m = vtkSmartPointer<vtkSmartVolumeMapper>::New();
    m->SetInputData(input);
    m->SetScalarModeToUsePointFieldData();
    m->SelectScalarArray(s.Array.c_str());
    m->AutoAdjustSampleDistancesOff();
    m->SetSampleDistance(s.Diagonal() / 500);
    m->SetRequestedRenderModeToGPU();
    return m;
  }
  if (kind == MapperPeer::TessellatorPT)
  {
    auto m = vtkSmartPointer<vtkProjectedTetrahedraMapper>::New();
    m->SetInputData(input);
    m->SetScalarMode(
      s.CellData ? VTK_SCALAR_MODE_USE_CELL_FIELD_DATA : VTK_SCALAR_MODE_USE_POINT_FIELD_DATA);
    m->SelectScalarArray(s.Array.c_str());
    return m;
  }
  auto m = vtkSmartPointer<vtkUnstructuredGridVolumeRayCastMapper>::New();
  m->SetInputData(input);
  m->SetScalarMode(
    s.CellData ? VTK_SCALAR_MODE_USE_CELL_FIELD_DATA : VTK_SCALAR_MODE_USE_POINT_FIELD_DATA);
  m->SelectScalarArray(s.Array.c_str());
  m->AutoAdjustSampleDistancesOff();
  m->SetImageSampleDistance(1);
  m->SetNumberOfThreads(2);
  return m;
}

/// The peer at each setting (coarse to fine); the next setting is skipped
/// when the last one's time times `growth` exceeds the peer budget.
void PeerMapperCurve(const Options& opt, const Scene& s, const Reference& ref, MapperPeer kind,
  const std::vector<PeerSetting>& settings, double growth, const std::string& seriesKey)
{
  const std::string name = PeerName(kind);
  // OpenGL peers run in Mesa's llvmpipe, which uses every core of the machine.
  const int threads = (kind == MapperPeer::TessellatorPT || kind == MapperPeer::ResampleSmart)
    ? static_cast<int>(std::thread::hardware_concurrency())
    : 2;
  double previous = 0;
  for (const PeerSetting& ps : settings)
  {
    Row r = PeerRow(s, name, PeerSettingLabel(kind, ps), threads);
    const std::string key = seriesKey + name + r.Setting;
    if (OutOfTime(opt, r) || (!seriesKey.empty() && SeriesOverBudget(opt, r, key)) ||
      (previous > 0 && OverBudget(opt, r, previous * growth, "from the previous setting")))
    {
      return;
    }
    vtkSmartPointer<vtkDataSet> input;
    vtkSmartPointer<vtkAbstractVolumeMapper> mapper;
    std::unique_ptr<MapperRender> mr;
    bool ok = true;
    long long linearCells = 0;
    const auto t0 = Clock::now();
    const Timing t = TimeIt(
      [&]
      {
        if (!mr)
        {
          input = PeerInput(s, kind, ps);
          if (!input || input->GetNumberOfPoints() == 0)
          {
            ok = false;
            return false;
          }
          linearCells = input->GetNumberOfCells();
          mapper = PeerMapper(s, kind, input);
          mr.reset(new MapperRender(s, mapper, s.W, s.H));
        }
        mr->Camera->Modified();
        mr->Volume->Modified();
        return mr->Render();
      },
      opt.Runs);
    previous = Seconds(t0);
    r.First = t.First;
    r.Median = t.Median;
    r.Runs = t.Runs;
    r.PeakMB = t.PeakMB;
    r.RaysPerSecondPerCore = double(s.W) * s.H / t.Median / threads;
    r.Failed = !ok || std::isnan(t.Median);
    Image img;
    if (!r.Failed)
    {
      if (s.EW != s.W || s.EH != s.H)
      {
        mr->Window->SetSize(s.EW, s.EH);
        mr->Render();
      }
      if (!mr->Read(img))
      {
        r.Failed = true;
      }
    }
    Score(img, ref, r);
    SaveImage(opt, img, r.Scene + "-" + name + "-" + r.Setting);
    const bool voxels = kind == MapperPeer::ResampleFP || kind == MapperPeer::ResampleSmart;
    r.Note = std::to_string(linearCells) + (voxels ? " voxels" : " linear tets") +
      "; first includes the conversion" +
      (kind == MapperPeer::ResampleFP ? "; sample distance diag/500" : "") +
      (threads != 2 ? "; OpenGL in Mesa llvmpipe (all cores)" : "");
    if (!seriesKey.empty())
    {
      // The cold run's excess over a warm render is the conversion.
      const double conversion = std::isnan(t.Median) ? previous : std::max(0.0, t.First - t.Median);
      const double renders = previous - conversion;
      PeerCost[key] = voxels ? Cost{ conversion, renders, double(r.Elements) }
                             : Cost{ previous, 0, double(r.Elements) };
    }
    AddRow(r);
  }
}

//------------------------------------------------------------------------------
// Cuts
//------------------------------------------------------------------------------
struct CutScene
{
  std::string Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  std::string Array;
  double O[3], P1[3], P2[3];
  int NX = 652, NY = 621;
};

/// The exact field at a point: the independent marcher's point location and
/// inversion (no code shared with the cutter's in-plane rays).
struct CutReference
{
  cqref::MarchReference March;
  vtkNew<vtkVolumeProperty> Property; // unused by location; Build wants one
  double Range = 1;
  bool Build(const CutScene& c)
  {
    vtkDataArray* a = c.Grid->GetPointData()->GetArray(c.Array.c_str());
    std::string err;
    if (!a || !this->March.Build(c.Grid, a, false, this->Property, cqref::Options(), err))
    {
      std::fprintf(stderr, "cqbench: %s: the reference refused the cut: %s\n", c.Name.c_str(),
        a ? err.c_str() : "no such array");
      return false;
    }
    double r[2];
    a->GetRange(r);
    this->Range = r[1] - r[0];
    return true;
  }
  /// The exact value at world point x; false outside the mesh.
  bool At(const double x[3], double& v) const
  {
    long long cell = -1;
    double xi[3];
    if (!this->March.Locate(x, cell, xi))
    {
      return false;
    }
    v = this->March.Field(cell, xi);
    return true;
  }
};

struct CutTruth
{
  std::vector<double> Value;
  std::vector<char> Inside;
};

void SamplePoint(const CutScene& c, int i, int j, double x[3])
{
  for (int a = 0; a < 3; ++a)
  {
    x[a] = c.O[a] + double(i) / (c.NX - 1) * (c.P1[a] - c.O[a]) +
      double(j) / (c.NY - 1) * (c.P2[a] - c.O[a]);
  }
}

/// Max |value - exact| / range over samples inside both, and mask disagreements.
void CompareCut(
  const CutTruth& truth, const CutReference& ref, vtkDataArray* v, vtkDataArray* mask, Row& r)
{
  if (!v || !mask || v->GetNumberOfTuples() != static_cast<vtkIdType>(truth.Value.size()))
  {
    r.Failed = true;
    return;
  }
  double m = 0, s = 0;
  long long n = 0, bad = 0;
  for (vtkIdType p = 0; p < v->GetNumberOfTuples(); ++p)
  {
    const bool in = mask->GetComponent(p, 0) != 0;
    if (in != (truth.Inside[p] != 0))
    {
      ++bad;
      continue;
    }
    if (!in)
    {
      continue;
    }
    const double d = std::fabs(v->GetComponent(p, 0) - truth.Value[p]) / ref.Range;
    m = d > m || std::isnan(d) ? d : m;
    s += d * d;
    ++n;
  }
  r.ErrMax = m;
  r.ErrRms = n ? std::sqrt(s / n) : 0;
  r.MaskErrors = bad;
}

/// The error of a linearised cut at its own output vertices; a vertex outside
/// the true curved mesh counts as a mask disagreement.
void CompareCutVertices(vtkPolyData* out, const std::string& array, const CutReference& ref, Row& r)
{
  vtkDataArray* v = out->GetPointData()->GetArray(array.c_str());
  double m = 0, s = 0;
  long long cnt = 0, outside = 0;
  for (vtkIdType p = 0; v && p < out->GetNumberOfPoints(); ++p)
  {
    double x[3], exact = 0;
    out->GetPoint(p, x);
    if (!ref.At(x, exact))
    {
      ++outside;
      continue;
    }
    const double d = std::fabs(v->GetComponent(p, 0) - exact) / ref.Range;
    m = std::max(m, d);
    s += d * d;
    ++cnt;
  }
  r.Failed = r.Failed || !v;
  r.ErrMax = v ? m : NaN;
  r.ErrRms = cnt ? std::sqrt(s / cnt) : NaN;
  r.MaskErrors = outside;
  r.ErrorSize = std::to_string(out->GetNumberOfPoints()) + " vertices";
}

Row CutRow(const CutScene& c, const std::string& method, const std::string& setting, bool peer)
{
  Row r;
  r.Scene = c.Name;
  r.Kind = "cut";
  r.Method = method;
  r.Setting = setting;
  r.Peer = peer;
  r.W = c.NX;
  r.H = c.NY;
  r.Elements = c.Grid->GetNumberOfCells();
  r.ErrorSize = Size(c.NX, c.NY);
  return r;
}

void RunCut(const Options& opt, const CutScene& c)
{
  if (OutOfTime(opt, CutRow(c, "all", "", false)))
  {
    return;
  }
  CutReference ref;
  if (!ref.Build(c))
  {
    return;
  }
  CutTruth truth;
  truth.Value.assign(static_cast<size_t>(c.NX) * c.NY, 0.0);
  truth.Inside.assign(truth.Value.size(), 0);
  const auto t0 = Clock::now();
  vtkSMPTools::For(0, c.NY,
    [&](vtkIdType j0, vtkIdType j1)
    {
      for (vtkIdType j = j0; j < j1; ++j)
      {
        for (int i = 0; i < c.NX; ++i)
        {
          double x[3], v = 0;
          SamplePoint(c, i, static_cast<int>(j), x);
          const size_t p = static_cast<size_t>(j) * c.NX + i;
          truth.Inside[p] = ref.At(x, v);
          truth.Value[p] = v;
        }
      }
    });
  RefReport rep;
  rep.Scene = c.Name;
  rep.Kind = "cut";
  rep.W = c.NX;
  rep.H = c.NY;
  rep.Pixels = rep.Uniform = static_cast<long long>(c.NX) * c.NY;
  rep.Seconds = Seconds(t0);
  RefReports.push_back(rep);
  std::printf("%-13s reference %dx%d (the marcher's point location and inversion): %.2f s\n",
    c.Name.c_str(), c.NX, c.NY, rep.Seconds);
  std::fflush(stdout);

  // Ours: EXACT (1 and 2 threads) and PAPER at several tessellations.
  struct Setting
  {
    int Method, N, Threads;
  };
  std::vector<Setting> settings = { { vtkCurvedQuadraticCutter::EXACT, 0, 2 },
    { vtkCurvedQuadraticCutter::EXACT, 0, 1 } };
  for (int n : opt.Smoke ? std::vector<int>{ 2, 20 } : std::vector<int>{ 2, 4, 8, 20, 40 })
  {
    settings.push_back({ vtkCurvedQuadraticCutter::PAPER, n, 2 });
  }
  for (const Setting& st : settings)
  {
    const bool exact = st.Method == vtkCurvedQuadraticCutter::EXACT;
    Row r = CutRow(
      c, exact ? "ours EXACT" : "ours PAPER", exact ? "" : "N=" + std::to_string(st.N), false);
    r.Threads = st.Threads;
    if (OutOfTime(opt, r))
    {
      continue;
    }
    vtkSMPTools::Initialize(st.Threads);
    vtkNew<vtkCurvedQuadraticCutter> cutter;
    cutter->SetInputData(c.Grid);
    cutter->SetOrigin(c.O);
    cutter->SetPoint1(c.P1);
    cutter->SetPoint2(c.P2);
    cutter->SetResolution(c.NX, c.NY);
    cutter->SetMethod(st.Method);
    cutter->SetTessellationLevel(std::max(1, st.N));
    const Timing t = TimeUpdates(cutter, opt.Runs);
    vtkSMPTools::Initialize(2);
    StoreTiming(t, r);
    r.SamplesPerSecondPerCore = double(c.NX) * c.NY / t.Median / st.Threads;
    r.RaysPerSecondPerCore = c.NY / t.Median / st.Threads;
    vtkPointData* pd = cutter->GetOutput()->GetPointData();
    CompareCut(truth, ref, pd->GetArray(c.Array.c_str()), pd->GetArray("vtkValidPointMask"), r);
    r.Note = "rays = in-plane rays (one per row)";
    AddRow(r);
  }

  // vtkProbeFilter on the same points, its locator built once outside the timed runs.
  {
    Row r = CutRow(c, "vtkProbeFilter", "vtkStaticCellLocator", true);
    r.Threads = 1;
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToDouble();
    for (int j = 0; j < c.NY; ++j)
    {
      for (int i = 0; i < c.NX; ++i)
      {
        double x[3];
        SamplePoint(c, i, j, x);
        pts->InsertNextPoint(x);
      }
    }
    vtkNew<vtkPolyData> samples;
    samples->SetPoints(pts);
    const auto tb = Clock::now();
    vtkNew<vtkStaticCellLocator> locator;
    locator->SetDataSet(c.Grid);
    locator->BuildLocator();
    vtkNew<vtkCellLocatorStrategy> strategy;
    strategy->SetCellLocator(locator);
    const double build = Seconds(tb);
    vtkNew<vtkProbeFilter> probe;
    probe->SetInputData(samples);
    probe->SetSourceData(c.Grid);
    probe->SetFindCellStrategy(strategy);
    const Timing t = TimeUpdates(probe, opt.Runs);
    StoreTiming(t, r);
    r.First += build;
    r.SamplesPerSecondPerCore = double(c.NX) * c.NY / t.Median;
    vtkPointData* pd = probe->GetOutput()->GetPointData();
    CompareCut(truth, ref, pd->GetArray(c.Array.c_str()), pd->GetArray("vtkValidPointMask"), r);
    r.Note = "serial in VTK 9.1; the locator (" + Fmt(build) +
      " s) is built once, outside the timed runs (in first)";
    AddRow(r);
  }

  // vtkCutter: on the quadratic cells (VTK linearises them), and on
  // vtkTessellatorFilter's output at growing subdivision.
  vtkNew<vtkPlane> plane;
  plane->SetOrigin(c.O);
  double u[3], w[3], n[3];
  for (int a = 0; a < 3; ++a)
  {
    u[a] = c.P1[a] - c.O[a];
    w[a] = c.P2[a] - c.O[a];
  }
  n[0] = u[1] * w[2] - u[2] * w[1];
  n[1] = u[2] * w[0] - u[0] * w[2];
  n[2] = u[0] * w[1] - u[1] * w[0];
  plane->SetNormal(n);
  for (int level : opt.Smoke ? std::vector<int>{ 0, 1 } : std::vector<int>{ 0, 1, 2, 3 })
  {
    Row r = CutRow(c, "vtkCutter",
      level == 0 ? "quadratic cells"
                 : "tessellated, subdivisions " + std::to_string(level) + ", chord and field " +
          ShortSci(std::pow(10.0, -2 - level)),
      true);
    r.Threads = 1;
    if (OutOfTime(opt, r))
    {
      continue;
    }
    vtkSmartPointer<vtkUnstructuredGrid> input = c.Grid;
    long long linear = 0;
    double prep = 0;
    if (level > 0)
    {
      const auto tp = Clock::now();
      vtkNew<vtkTessellatorFilter> tess;
      ConfigureTessellator(tess, c.Grid, c.Array, { level, std::pow(10.0, -2 - level), 0 });
      tess->Update();
      input = tess->GetOutput();
      linear = input->GetNumberOfCells();
      prep = Seconds(tp);
    }
    vtkNew<vtkCutter> cutter;
    cutter->SetInputData(input);
    cutter->SetCutFunction(plane);
    const Timing t = TimeUpdates(cutter, opt.Runs);
    StoreTiming(t, r);
    r.First += prep;
    vtkPolyData* out = cutter->GetOutput();
    r.SamplesPerSecondPerCore = out->GetNumberOfPoints() / t.Median;
    r.W = static_cast<int>(out->GetNumberOfPoints());
    r.H = 1;
    CompareCutVertices(out, c.Array, ref, r);
    r.Note = "W = output vertices; mask = vertices outside the curved mesh" +
      (level > 0 ? "; " + std::to_string(linear) + " linear tets, tessellation (" + Fmt(prep) +
            " s) in first only"
                 : std::string());
    AddRow(r);
  }
}

//------------------------------------------------------------------------------
// The volume mapper in a render window while the camera moves
//------------------------------------------------------------------------------
/// The twisted mesh with the ramp in an offscreen window, as a user drags it
/// (cqMapperFrameRate.h): the row's median is the interactive frame's time.
void RunMapperFrameRate(const Options& opt)
{
  const bool sm = opt.Smoke;
  const int w = sm ? 64 : 766, h = sm ? 60 : 717;
  Scene s = PaperScene("mapper", vtkCurvedQuadraticPaperSource::TWISTED_CUBES, 4, w, h, w, h);
  RampProperty(s);
  Row r = ImageRow(s, "ours mapper, interacting", "DesiredUpdateRate 15", false, 2);
  r.Kind = "mapper";
  if (OutOfTime(opt, r))
  {
    return;
  }
  vtkSMPTools::Initialize(2);
  const MapperFrameRate m = MeasureMapperFrameRate(s.Grid, s.Property, w, h, sm ? 4 : 40, s.Camera);
  if (m.Frames == 0)
  {
    r.Failed = true;
    r.Note = "the render window failed";
    AddRow(r);
    return;
  }
  r.First = m.StillSeconds;
  r.Median = m.InteractiveMedianSeconds;
  r.Runs = m.Frames;
  r.RaysPerSecondPerCore = w * h / (m.MedianImageSampleDistance * m.MedianImageSampleDistance) /
    m.InteractiveMedianSeconds / 2;
  r.Note = "AutoAdjustSampleDistances: median ImageSampleDistance " +
    Fmt(m.MedianImageSampleDistance) + ", " + Fmt(m.InteractiveFps) + " frames/s; first = one " +
    "still render at full resolution; the still render after them at distance " +
    Fmt(m.FinalStillImageSampleDistance);
  AddRow(r);
}

//------------------------------------------------------------------------------
// The looks besides the emission-absorption volume: a lit volume (scored
// against the reference, which lights the same way), and the surface, the
// surface with edges, an opaque iso surface and the maximum intensity
// projection, timed (their exactness is tested against closed forms and the
// reference's own root solves: Testing/Filters/TestSurfaceView, TestIsoSurface,
// TestIntensityProjection).
//------------------------------------------------------------------------------
/// One timed row of a look: configure sets it on the caster.
void OursLook(const Options& opt, const Scene& s, const std::string& look,
  const std::function<void(vtkCurvedQuadraticRayCaster*)>& configure)
{
  Row r = ImageRow(s, "ours " + look, DefaultSetting(), false, 2);
  r.Kind = "look";
  if (OutOfTime(opt, r))
  {
    return;
  }
  vtkSMPTools::Initialize(2);
  auto rc = MakeCaster(s, CasterSettings(), s.W, s.H);
  configure(rc);
  const Timing t = TimeUpdates(rc, opt.Runs);
  StoreTiming(t, r);
  r.RaysPerSecondPerCore = double(s.W) * s.H / t.Median / 2;
  r.SamplesPerSecondPerCore = rc->GetLastNumberOfFieldEvaluations() / t.Median / 2;
  Image img;
  if (Grab(rc->GetOutput(), "RGBA", 1, img))
  {
    SaveImage(opt, img, r.Scene + "-" + look);
  }
  r.Note = "segments visited " + std::to_string(rc->GetLastNumberOfSegments()) + ", skipped " +
    std::to_string(rc->GetLastNumberOfSkippedSegments());
  AddRow(r);
}

void RunLooks(const Options& opt, const Scene& base)
{
  double range[2];
  base.Scalars()->GetRange(range);
  const double mid = 0.5 * (range[0] + range[1]);
  Scene lit = base;
  lit.Name = base.Name + "-lit";
  lit.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  lit.Property->DeepCopy(base.Property);
  lit.Property->ShadeOn();
  Row all = ImageRow(lit, "all", "", false, 2);
  if (OutOfTime(opt, all))
  {
    return;
  }
  const Reference ref = MakeReference(opt, lit);
  if (ref.Ok)
  {
    OursImage(opt, lit, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 2);
    for (double e : { 1e-2, 1e-5 })
    {
      CasterSettings cs;
      cs.MaxError = e;
      OursImage(opt, lit, ref, "ours EXACT", MaxErrorSetting(e), cs, 2);
    }
  }
  OursLook(opt, base, "surface",
    [](vtkCurvedQuadraticRayCaster* rc) { rc->SetRepresentationToSurface(); });
  OursLook(opt, base, "surface with edges",
    [](vtkCurvedQuadraticRayCaster* rc)
    {
      rc->SetRepresentationToSurface();
      rc->EdgeVisibilityOn();
    });
  Scene iso = base;
  iso.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  iso.Property->DeepCopy(base.Property);
  iso.Property->GetIsoSurfaceValues()->SetValue(0, mid);
  vtkNew<vtkPiecewiseFunction> opaque;
  opaque->AddPoint(range[0], 1);
  opaque->AddPoint(range[1], 1);
  iso.Property->SetScalarOpacity(opaque);
  OursLook(opt, iso, "iso surface (opaque, mid-range)",
    [](vtkCurvedQuadraticRayCaster* rc) { rc->SetBlendModeToIsoSurface(); });
  OursLook(opt, base, "maximum intensity",
    [](vtkCurvedQuadraticRayCaster* rc) { rc->SetBlendModeToMaximumIntensity(); });
}

//------------------------------------------------------------------------------
// Image scenes: our settings and the peers
//------------------------------------------------------------------------------
/// What runs on a scene. Ours: the default, then each sweep (a curve each);
/// the peers: each at its settings, coarse to fine (a curve each).
struct Sweep
{
  bool OneThread = false;
  std::vector<double> MaxErrors;    // MaximumError, the contract's sweep
  std::vector<int> Tessellations;   // PAPER at the default step
  std::vector<double> PaperSteps;   // PAPER N=20, multipliers of diagonal / 500
  std::vector<double> SampledSteps; // SAMPLED, multipliers of diagonal / 500
  std::vector<double> ProbeSteps;   // the probe march, multipliers of diagonal / 500
  std::vector<PeerSetting> Tessellator;
  bool Triangle = true;
  std::vector<int> Resample; // FixedPoint and SmartVolume
};

void RunImageScene(
  const Options& opt, const Scene& s, const Sweep& sweep, const std::string& seriesKey)
{
  Row all = ImageRow(s, "all", "", false, 2);
  if (OutOfTime(opt, all))
  {
    return;
  }
  const Reference ref = MakeReference(opt, s);
  if (!ref.Ok)
  {
    all.Failed = true;
    all.Note = "the reference failed";
    AddRow(all);
    return;
  }
  const double d = s.Diagonal() / 500; // the filters' default step
  OursImage(opt, s, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 2);

  // The peers before our sweep, so a spent time budget cuts our sweep first.
  std::vector<double> steps;
  for (double k : sweep.ProbeSteps)
  {
    steps.push_back(k * d);
  }
  PeerProbeMarch(opt, s, ref, steps, seriesKey);
  PeerMapperCurve(opt, s, ref, MapperPeer::TessellatorUG, sweep.Tessellator, 8, seriesKey);
  PeerMapperCurve(opt, s, ref, MapperPeer::TessellatorPT, sweep.Tessellator, 8, seriesKey);
  if (sweep.Triangle)
  {
    PeerMapperCurve(opt, s, ref, MapperPeer::TriangleUG, { PeerSetting() }, 1, seriesKey);
  }
  std::vector<PeerSetting> grids;
  for (int n : sweep.Resample)
  {
    PeerSetting ps;
    ps.Resample = n;
    grids.push_back(ps);
  }
  PeerMapperCurve(opt, s, ref, MapperPeer::ResampleFP, grids, 8, seriesKey);
  PeerMapperCurve(opt, s, ref, MapperPeer::ResampleSmart, grids, 8, seriesKey);

  if (sweep.OneThread)
  {
    OursImage(opt, s, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 1);
  }
  for (double e : sweep.MaxErrors)
  {
    CasterSettings cs;
    cs.MaxError = e;
    OursImage(opt, s, ref, "ours EXACT", MaxErrorSetting(e), cs, 2);
  }
  for (int n : sweep.Tessellations)
  {
    CasterSettings cs;
    cs.Method = vtkCurvedQuadraticRayCaster::PAPER;
    cs.N = n;
    OursImage(opt, s, ref, "ours PAPER, N", "N=" + std::to_string(n) + " step diag/500", cs, 2);
  }
  for (double k : sweep.PaperSteps)
  {
    CasterSettings cs;
    cs.Method = vtkCurvedQuadraticRayCaster::PAPER;
    cs.Step = k * d;
    OursImage(opt, s, ref, "ours PAPER, step", "N=20 step diag/" + Fmt(500 / k), cs, 2);
  }
  for (double k : sweep.SampledSteps)
  {
    CasterSettings cs;
    cs.Method = vtkCurvedQuadraticRayCaster::SAMPLED;
    cs.Step = k * d;
    OursImage(opt, s, ref, "ours SAMPLED", "step diag/" + Fmt(500 / k), cs, 2);
  }
}

/// Time against pixels: the Figure 8 mesh at growing square sizes (EXACT, 2
/// threads, ours only).
void RunPixelSeries(const Options& opt)
{
  const std::vector<int> sizes =
    opt.Smoke ? std::vector<int>{ 16, 32 } : std::vector<int>{ 128, 256, 512, 1024 };
  for (int n : sizes)
  {
    Scene s = PaperScene("pixels-" + std::to_string(n),
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, 4, n, n, std::min(n, 256), std::min(n, 256));
    const Row r = ImageRow(s, "ours EXACT", DefaultSetting(), false, 2);
    if (OutOfTime(opt, r))
    {
      return;
    }
    const Reference ref = MakeReference(opt, s);
    OursImage(opt, s, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 2);
  }
}

//------------------------------------------------------------------------------
// Fits, report, plots
//------------------------------------------------------------------------------
/// Least-squares slope of log(y) against log(x).
double Slope(const std::vector<double>& x, const std::vector<double>& y)
{
  const size_t n = x.size();
  if (n < 2)
  {
    return NaN;
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t k = 0; k < n; ++k)
  {
    const double lx = std::log(x[k]), ly = std::log(y[k]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

bool IsDefault(const Row& r)
{
  return r.Method == "ours EXACT" && r.Setting == DefaultSetting() && r.Threads == 2;
}

bool Usable(const Row& r)
{
  return !r.Skipped && !r.Failed && !std::isnan(r.Median);
}

bool StartsWith(const std::string& s, const std::string& prefix)
{
  return s.compare(0, prefix.size(), prefix) == 0;
}

/// The MaximumError a row of ours ran at (the default's or a sweep's), NaN
/// for any other row.
double RowMaxError(const Row& r)
{
  if (r.Method != "ours EXACT" || r.Peer)
  {
    return NaN;
  }
  if (r.Setting == DefaultSetting())
  {
    return Defaults().MaxError;
  }
  const std::string prefix = MaxErrorSetting(1).substr(0, MaxErrorSetting(1).size() - 1);
  return StartsWith(r.Setting, prefix) ? std::atof(r.Setting.c_str() + prefix.size()) : NaN;
}

/// The row of a scene, method, setting and thread count, if any.
const Row* FindRow(
  const std::string& scene, const std::string& method, const std::string& setting, int threads)
{
  for (const Row& r : Rows)
  {
    if (r.Scene == scene && r.Method == method && r.Setting == setting && r.Threads == threads)
    {
      return &r;
    }
  }
  return nullptr;
}

/// The rows of one curve of a series: (x, seconds) for the scenes starting with
/// `prefix`, x the elements or the pixels.
std::vector<std::pair<double, double>> SeriesPoints(
  const std::string& prefix, const std::string& method, const std::string& setting, bool byPixels)
{
  std::vector<std::pair<double, double>> pts;
  for (const Row& r : Rows)
  {
    if (StartsWith(r.Scene, prefix) && r.Kind == "image" && r.Method == method &&
      (setting.empty() || r.Setting == setting) && (r.Peer || r.Threads == 2) && Usable(r))
    {
      pts.emplace_back(byPixels ? double(r.W) * r.H : double(r.Elements), r.Median);
    }
  }
  std::sort(pts.begin(), pts.end());
  return pts;
}

struct Fit
{
  std::string What;
  double Exponent = NaN;
  std::string Points;
};

/// Every curve of the series whose scenes start with `prefix`.
std::vector<std::pair<std::string, std::string>> SeriesCurves(const std::string& prefix)
{
  std::vector<std::pair<std::string, std::string>> curves;
  for (const Row& r : Rows)
  {
    if (StartsWith(r.Scene, prefix) && r.Kind == "image" && Usable(r) && (r.Peer || IsDefault(r)))
    {
      const std::pair<std::string, std::string> c(r.Method, r.Setting);
      if (std::find(curves.begin(), curves.end(), c) == curves.end())
      {
        curves.push_back(c);
      }
    }
  }
  return curves;
}

std::vector<Fit> Fits()
{
  std::vector<Fit> fits;
  auto add = [&](const std::string& prefix, const std::string& method, const std::string& setting,
               bool byPixels, const std::string& what)
  {
    const auto pts = SeriesPoints(prefix, method, setting, byPixels);
    if (pts.size() < 2)
    {
      return;
    }
    Fit f;
    f.What = what;
    std::vector<double> x, y;
    for (const auto& p : pts)
    {
      x.push_back(p.first);
      y.push_back(p.second);
      f.Points +=
        (f.Points.empty() ? "" : ", ") + Fmt(p.first, "%.0f") + ": " + Fmt(p.second) + " s";
    }
    f.Exponent = Slope(x, y);
    fits.push_back(f);
  };
  for (const char* prefix : { "scale-", "cad-scale-" })
  {
    for (const auto& c : SeriesCurves(prefix))
    {
      add(prefix, c.first, c.second, false,
        std::string(prefix) + " series: " + c.first + " " + c.second + ", time vs elements");
    }
  }
  add("pixels-", "ours EXACT", DefaultSetting(), true,
    "ours EXACT default, time vs pixels (320 elements)");
  return fits;
}

std::string Trim(const std::string& s)
{
  const size_t a = s.find_first_not_of(" \t");
  const size_t b = s.find_last_not_of(" \t\n");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

std::string LoadAverage()
{
  std::ifstream la("/proc/loadavg");
  std::string l;
  std::getline(la, l);
  // The 1, 5 and 15 minute averages.
  return l.substr(0, l.find(' ', l.find(' ', l.find(' ') + 1) + 1));
}

/// The output of a shell command's first line, or "".
std::string Command(const std::string& cmd)
{
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r"))
  {
    char b[256];
    if (std::fgets(b, sizeof b, p))
    {
      out = Trim(b);
    }
    pclose(p);
  }
  return out;
}

struct RunInfo
{
  std::string Commit, Machine, Date, LoadStart, LoadEnd;
};

/// The checkout's commit, read when the run starts (edits during a long run
/// must not relabel it).
std::string SourceCommit()
{
  const std::string src = CQ_SOURCE_DIR;
  std::string commit = Command("git -C '" + src + "' rev-parse --short=12 HEAD 2>/dev/null");
  if (commit.empty())
  {
    return "unknown";
  }
  if (!Command("git -C '" + src + "' status --porcelain --untracked-files=no 2>/dev/null").empty())
  {
    commit += " with uncommitted changes";
  }
  return commit;
}

RunInfo Describe(const std::string& loadStart, const std::string& commit)
{
  RunInfo info;
  info.Commit = commit;
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpu, line))
  {
    if (line.compare(0, 10, "model name") == 0)
    {
      model = Trim(line.substr(line.find(':') + 1));
    }
    else if (line.compare(0, 7, "cpu MHz") == 0)
    {
      model += " at " + Fmt(std::atof(line.c_str() + line.find(':') + 1), "%.0f") + " MHz";
      break;
    }
  }
  std::ifstream mem("/proc/meminfo");
  std::getline(mem, line);
  const double gib = std::atof(line.c_str() + line.find_first_of("0123456789")) / 1048576.0;
  info.Machine = model + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores, " +
    Fmt(gib, "%.0f") + " GiB, VTK " + vtkVersion::GetVTKVersion() + ", vtkSMPTools " +
    vtkSMPTools::GetBackend();
  char date[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  info.Date = date;
  info.LoadStart = loadStart;
  info.LoadEnd = LoadAverage();
  return info;
}

const char* kCsvHeader =
  "scene,kind,method,peer,setting,threads,width,height,elements,first_s,median_s,runs,peak_mb,"
  "accel_bytes_per_element,rays_per_s_per_core,samples_per_s_per_core,err_max,err_rms,tight_max,"
  "tight_rms,mask_errors,error_measured_on,status,note";

bool WriteCsv(const std::string& path, const RunInfo& info)
{
  std::ofstream f(path);
  if (!f)
  {
    std::fprintf(stderr, "cqbench: cannot write %s\n", path.c_str());
    return false;
  }
  f << "# " << CommandLine << "; commit " << info.Commit << "; " << info.Machine << "; "
    << info.Date << "; load " << info.LoadStart << " -> " << info.LoadEnd << "\n";
  f << kCsvHeader << "\n";
  for (const Row& r : Rows)
  {
    auto num = [](double v) { return std::isnan(v) ? std::string() : Fmt(v, "%.6g"); };
    f << r.Scene << ',' << r.Kind << ",\"" << r.Method << "\"," << (r.Peer ? 1 : 0) << ",\""
      << r.Setting << "\"," << r.Threads << ',' << r.W << ',' << r.H << ',' << r.Elements << ','
      << num(r.First) << ',' << num(r.Median) << ',' << r.Runs << ',' << num(r.PeakMB) << ','
      << num(r.AccelBytesPerElement) << ',' << num(r.RaysPerSecondPerCore) << ','
      << num(r.SamplesPerSecondPerCore) << ',' << num(r.ErrMax) << ',' << num(r.ErrRms) << ','
      << num(r.TightMax) << ',' << num(r.TightRms) << ','
      << (r.MaskErrors < 0 ? "" : std::to_string(r.MaskErrors)) << ",\"" << r.ErrorSize << "\","
      << (r.Skipped     ? "skipped"
             : r.Failed ? "failed"
             : r.Empty  ? "empty"
                        : "ok")
      << ",\"" << r.Note << "\"\n";
  }
  return static_cast<bool>(f);
}

/// The reference's report per scene, beside results.csv (for --replot).
bool WriteReferenceCsv(const std::string& path)
{
  std::ofstream f(path);
  f << "scene,kind,width,height,pixels,uniform,samples,not_converged,seconds,self_max,self_rms,"
       "tight_max\n";
  for (const RefReport& r : RefReports)
  {
    auto num = [](double v) { return std::isnan(v) ? std::string() : Fmt(v, "%.6g"); };
    f << r.Scene << ',' << r.Kind << ',' << r.W << ',' << r.H << ',' << r.Pixels << ',' << r.Uniform
      << ',' << r.Samples << ',' << r.NotConverged << ',' << num(r.Seconds) << ',' << num(r.SelfMax)
      << ',' << num(r.SelfRms) << ',' << num(r.TightMax) << "\n";
  }
  return static_cast<bool>(f);
}

bool ReadReferenceCsv(const std::string& path)
{
  std::ifstream f(path);
  std::string line;
  if (!std::getline(f, line))
  {
    return false;
  }
  while (std::getline(f, line))
  {
    std::vector<std::string> v;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');)
    {
      v.push_back(x);
    }
    while (v.size() < 12)
    {
      v.emplace_back();
    }
    auto num = [](const std::string& x) { return x.empty() ? NaN : std::atof(x.c_str()); };
    RefReport r;
    r.Scene = v[0];
    r.Kind = v[1];
    r.W = std::atoi(v[2].c_str());
    r.H = std::atoi(v[3].c_str());
    r.Pixels = std::atoll(v[4].c_str());
    r.Uniform = std::atoll(v[5].c_str());
    r.Samples = std::atoll(v[6].c_str());
    r.NotConverged = std::atoll(v[7].c_str());
    r.Seconds = num(v[8]);
    r.SelfMax = num(v[9]);
    r.SelfRms = num(v[10]);
    r.TightMax = num(v[11]);
    RefReports.push_back(r);
  }
  return true;
}

const Row* FindDefault(const std::string& scene)
{
  for (const Row& r : Rows)
  {
    if (r.Scene == scene && Usable(r) &&
      (r.Kind == "cut" ? r.Method == "ours EXACT" && r.Threads == 2 : IsDefault(r)))
    {
      return &r;
    }
  }
  return nullptr;
}

std::string Verdict(double value, double target)
{
  if (std::isnan(value))
  {
    return "not measured";
  }
  return value <= target ? "met" : "NOT met (" + Fmt(value / target, "%.3g") + "x)";
}

/// The peers of a scene that render something: the most accurate one and the
/// fastest one.
void BestPeers(const std::string& scene, const Row*& accurate, const Row*& fastest)
{
  accurate = fastest = nullptr;
  for (const Row& r : Rows)
  {
    if (r.Scene != scene || !r.Peer || !Usable(r) || r.Empty || std::isnan(r.ErrMax))
    {
      continue;
    }
    if (!accurate || r.ErrMax < accurate->ErrMax)
    {
      accurate = &r;
    }
    if (!fastest || r.Median < fastest->Median)
    {
      fastest = &r;
    }
  }
}

std::string PeerCell(const Row* r)
{
  if (!r)
  {
    return "-";
  }
  return r->Method + " (" + r->Setting + "): " + Fmt(r->Median, "%.3g") + " s, " + Fmt(r->ErrMax);
}

struct Target
{
  std::string What, Scene;
  double Seconds, Error;
};

/// The largest scene of a series (by elements) with a default row.
std::string Largest(const std::string& prefix)
{
  const Row* big = nullptr;
  for (const Row& r : Rows)
  {
    if (StartsWith(r.Scene, prefix) && IsDefault(r) && Usable(r) &&
      (!big || r.Elements > big->Elements))
    {
      big = &r;
    }
  }
  return big ? big->Scene : "";
}

void WriteTargets(std::ostream& f)
{
  f << "| target | measured | verdict |\n|---|---|---|\n";
  auto time = [&](const std::string& what, const std::string& scene, double target, bool first)
  {
    const Row* r = scene.empty() ? nullptr : FindDefault(scene);
    const double v = r ? (first ? r->First : r->Median) : NaN;
    f << "| " << what << (r ? " (" + scene + ", " + Size(r->W, r->H) + ")" : "") << ": "
      << (first ? "first render" : "median") << " <= " << Fmt(target) << " s | "
      << (r ? Fmt(v, "%.3g") + " s" : "not run") << " | " << Verdict(v, target) << " |\n";
  };
  time("Figure 7", "figure7", 0.05, false);
  time("Figure 8 (the paper's peaks)", "figure8", 0.4, false);
  time("twisted mesh, ramp", "twisted-ramp", 0.8, false);
  time("gmsh CAD mesh of about 4 k tetrahedra, ramp", "cad-4k", 0.8, false);
  const std::string big = Largest("scale-");
  const Row* b = big.empty() ? nullptr : FindDefault(big);
  const bool million = b && b->Elements > 1000000;
  time("1.31 M tetrahedra", million ? big : "", 3, false);
  time("1.31 M tetrahedra", million ? big : "", 6, true);
  f << "| 1.31 M tetrahedra: acceleration memory <= 400 B/element | "
    << (million ? Fmt(b->AccelBytesPerElement, "%.0f") + " B/element" : "not run") << " | "
    << Verdict(million ? b->AccelBytesPerElement : NaN, 400) << " |\n";
  if (const Row* c = FindDefault("twisted-cut"))
  {
    f << "| twisted-mesh cut, 652x621: median <= 0.02 s | " << Fmt(c->Median, "%.3g") << " s | "
      << Verdict(c->Median, 0.02) << " |\n"
      << "| twisted-mesh cut: max relative error <= 1e-10 | " << Fmt(c->ErrMax) << " | "
      << Verdict(c->ErrMax, 1e-10) << " |\n";
  }
  double worst = NaN;
  std::string where;
  for (const Row& r : Rows)
  {
    if (r.Kind == "image" && IsDefault(r) && Usable(r) && !std::isnan(r.ErrMax) &&
      (std::isnan(worst) || r.ErrMax > worst))
    {
      worst = r.ErrMax;
      where = r.Scene;
    }
  }
  f << "| the default's max RGBA error <= 1e-3 on every scene | " << Fmt(worst)
    << (where.empty() ? "" : " (" + where + ")") << " | " << Verdict(worst, 1e-3) << " |\n";
  // The contract: every row of ours at a MaximumError E (the default's
  // included) has max error <= E, and E = 1e-2 costs at most a third of 1e-6.
  int rows = 0, broken = 0;
  double worstRatio = NaN, worstCost = NaN;
  std::string worstAt, costAt;
  for (const Row& r : Rows)
  {
    const double e = RowMaxError(r);
    if (r.Kind != "image" || std::isnan(e) || !Usable(r) || std::isnan(r.ErrMax))
    {
      continue;
    }
    ++rows;
    // The bound is on the computed value; the float RGBA output adds its
    // rounding, at most 2^-24 for values up to 1 (the larger term at 1e-8).
    const double allowed = e + std::ldexp(1.0, -24);
    broken += r.ErrMax > allowed ? 1 : 0;
    if (std::isnan(worstRatio) || r.ErrMax / allowed > worstRatio)
    {
      worstRatio = r.ErrMax / allowed;
      worstAt = r.Scene + " at " + ShortSci(e);
    }
    if (r.Setting == MaxErrorSetting(1e-2))
    {
      const Row* tight = FindRow(r.Scene, "ours EXACT", MaxErrorSetting(1e-6), 2);
      if (tight && Usable(*tight) && tight->Median > 0)
      {
        const double ratio = r.Median / tight->Median;
        if (std::isnan(worstCost) || ratio > worstCost)
        {
          worstCost = ratio;
          costAt = r.Scene;
        }
      }
    }
  }
  f << "| MaximumError E holds: max error <= E + 2^-24 (the float output's rounding) on every "
       "row of ours at an E (1e-1 .. 1e-8, every image scene) | "
    << rows - broken << " of " << rows << " rows; worst error / (E + 2^-24) "
    << Fmt(worstRatio, "%.2f") << (worstAt.empty() ? "" : " (" + worstAt + ")") << " | "
    << (rows == 0 ? "-" : (broken == 0 ? "met" : "NOT met")) << " |\n"
    << "| cost falls as E loosens: median at 1e-2 <= 1/3 of 1e-6 on every scene | worst "
    << Fmt(worstCost, "%.2f") << (costAt.empty() ? "" : " (" + costAt + ")") << " | "
    << Verdict(worstCost, 1.0 / 3) << " |\n";
  const Row* m = FindRow("mapper", "ours mapper, interacting", "DesiredUpdateRate 15", 2);
  f << "| the mapper while interacting >= 10 frames/s (twisted mesh, ramp"
    << (m ? ", " + Size(m->W, m->H) : "") << ") | "
    << (m && Usable(*m) ? Fmt(1 / m->Median, "%.3g") + " frames/s" : "not run") << " | "
    << (m && Usable(*m) ? (1 / m->Median >= 10 ? "met" : "NOT met") : "-") << " |\n";
}

/// The looks besides the composite volume, at the default accuracy: the lit
/// volume scored against the reference, the others timed.
void WriteLooks(std::ostream& f)
{
  std::vector<const Row*> looks;
  for (const Row& r : Rows)
  {
    // The lit scenes are named <scene>-lit (RunLooks).
    const bool lit = r.Kind == "image" && IsDefault(r) && r.Scene.size() > 4 &&
      r.Scene.compare(r.Scene.size() - 4, 4, "-lit") == 0;
    if (Usable(r) && (r.Kind == "look" || lit))
    {
      looks.push_back(&r);
    }
  }
  if (looks.empty())
  {
    return;
  }
  f << "\nLooks (ours, default accuracy, 2 threads; the lit volume against the reference, which "
       "lights the same way; the others are exact by construction and tested against closed "
       "forms):\n\n| scene | look | size | median s | max error | rays/s/core |\n"
       "|---|---|---|---|---|---|\n";
  for (const Row* r : looks)
  {
    const bool lit = r->Kind == "image";
    f << "| " << r->Scene << " | " << (lit ? "lit volume (ShadeOn)" : r->Method.substr(5)) << " | "
      << Size(r->W, r->H) << " | " << Fmt(r->Median, "%.3g") << " | "
      << (lit ? Fmt(r->ErrMax) : "-") << " | " << Fmt(r->RaysPerSecondPerCore, "%.3g") << " |\n";
  }
}

void WriteSummary(std::ostream& f, const RunInfo& info)
{
  f << "<!-- benchmark-summary:begin -->\n"
    << "From one run of `" << CommandLine << "` on commit " << info.Commit << ", " << info.Date
    << "; " << info.Machine << "; load average " << info.LoadStart << " before, " << info.LoadEnd
    << " after. Times are medians of warm runs; errors are max "
    << "|RGBA| against the independent reference (cuts: max |value - exact| / range); rays/s/core "
    << "is ours at 2 threads.\n\n"
    << "| scene | size | elements | ours EXACT default: median s | max error | RMS error | "
       "rays/s/core "
       "(cuts: samples) | most accurate peer: median s, max error | fastest peer: median s, max "
       "error |\n"
    << "|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::string> scenes = { "figure7", "figure8", "twisted-ramp", "twisted-stiff",
    "cad-4k" };
  for (const std::string& big : { Largest("scale-"), Largest("cad-scale-") })
  {
    if (!big.empty())
    {
      scenes.push_back(big);
    }
  }
  for (const char* s : { "ball", "kiefer", "twisted-cut", "figure12a", "figure12b" })
  {
    scenes.push_back(s);
  }
  for (const std::string& scene : scenes)
  {
    const Row* r = FindDefault(scene);
    if (!r)
    {
      continue;
    }
    const Row *acc = nullptr, *fast = nullptr;
    BestPeers(scene, acc, fast);
    f << "| " << scene << " | " << Size(r->W, r->H) << " | " << r->Elements << " | "
      << Fmt(r->Median, "%.3g") << " | " << Fmt(r->ErrMax) << " | " << Fmt(r->ErrRms) << " | "
      << Fmt(r->Kind == "cut" ? r->SamplesPerSecondPerCore : r->RaysPerSecondPerCore, "%.3g")
      << " | " << PeerCell(acc) << " | " << PeerCell(fast) << " |\n";
  }
  WriteLooks(f);
  f << "\nTargets (ours, EXACT at its defaults, 2 threads):\n\n";
  WriteTargets(f);
  f << "<!-- benchmark-summary:end -->\n";
}

void WriteMarkdown(const std::string& path, const RunInfo& info,
  const std::vector<std::pair<std::string, std::string>>& plots)
{
  std::ofstream f(path);
  f << "# Benchmark results\n\nGenerated by one run of `" << CommandLine
    << "` (Testing/Benchmark/cqbench.cxx); every number below comes from that run. How it "
       "measures is in BENCHMARKS.md.\n\n"
    << "- Commit: " << info.Commit << "\n- Machine: " << info.Machine
    << "\n- Finished: " << info.Date << "\n- Load average (1, 5, 15 min): " << info.LoadStart
    << " at the start, " << info.LoadEnd << " at the end\n\n## Summary\n\n";
  WriteSummary(f, info);
  f << "\n## The reference\n\nThe independent marcher (Testing/Reference) on each scene: the "
       "pixels it computed (seeded uniform ones, then the ones where our default differs most "
       "from our EXACT at "
    << ShortSci(kTight)
    << "), its samples per ray N, its self-convergence (max and RMS "
       "|RGBA(N) - RGBA(2N)|), pixels whose integration did not converge, and our EXACT at "
    << ShortSci(kTight)
    << " against it.\n\n| scene | image | pixels (seeded) | N | seconds | self max | self RMS "
       "| "
       "not converged | our "
    << ShortSci(kTight) << " vs it |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const RefReport& r : RefReports)
  {
    f << "| " << r.Scene << " | " << Size(r.W, r.H) << " | " << r.Pixels << " (" << r.Uniform
      << ") | " << (r.Kind == "cut" ? "-" : std::to_string(r.Samples)) << " | "
      << Fmt(r.Seconds, "%.3g") << " | " << Fmt(r.SelfMax) << " | " << Fmt(r.SelfRms) << " | "
      << (r.Kind == "cut" ? "-" : std::to_string(r.NotConverged)) << " | " << Fmt(r.TightMax)
      << " |\n";
  }
  f << "\n## Plots\n\n";
  for (const auto& p : plots)
  {
    f << "![" << p.second << "](" << p.first << ")\n\n";
  }
  f << "## Cost growth (least-squares slope of log time)\n\n| series | exponent | points |\n"
       "|---|---|---|\n";
  for (const Fit& fit : Fits())
  {
    f << "| " << fit.What << " | " << Fmt(fit.Exponent, "%.2f") << " | " << fit.Points << " |\n";
  }
  f << "\n## Every row\n\n`thr`: threads the row used (OpenGL peers: Mesa's llvmpipe, every "
       "core). `first`: the cold update (intake and BVH, or the peer's tessellation, resampling "
       "or locator). `err`: against the independent reference on the pixels in `error on` (max "
       "over them, RMS over the seeded uniform ones); `tight`: against our EXACT at "
    << ShortSci(kTight)
    << " (both tolerances, no early termination) over "
       "the whole image. Cuts: |value - exact| / range, `mask` = samples whose inside flag "
       "disagrees with exact point location. `empty`: renders nothing (every pixel below 1/255 "
       "where the reference is not); not plotted.\n\n"
    << "| scene | method | setting | thr | size | elements | first s | median s | runs | peak MB | "
       "accel B/el | rays/s/core | samples/s/core | err max | err rms | tight max | mask | error "
       "on | note "
       "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : Rows)
  {
    f << "| " << r.Scene << " | " << r.Method << (r.Peer ? " (peer)" : "") << " | " << r.Setting
      << " | " << r.Threads << " | " << Size(r.W, r.H) << " | " << r.Elements << " | "
      << Fmt(r.First) << " | " << Fmt(r.Median, "%.4g") << " | " << r.Runs << " | " << Fmt(r.PeakMB)
      << " | " << Fmt(r.AccelBytesPerElement, "%.0f") << " | " << Fmt(r.RaysPerSecondPerCore)
      << " | " << Fmt(r.SamplesPerSecondPerCore) << " | " << Fmt(r.ErrMax) << " | " << Fmt(r.ErrRms)
      << " | " << Fmt(r.TightMax) << " | "
      << (r.MaskErrors < 0 ? "-" : std::to_string(r.MaskErrors)) << " | " << r.ErrorSize << " | "
      << (r.Skipped     ? ""
             : r.Failed ? "FAILED "
             : r.Empty  ? "empty: renders nothing; "
                        : "")
      << r.Note << " |\n";
  }
}

struct Curve
{
  std::string Label;
  std::vector<std::pair<double, double>> Points; // (x, y), drawn in x order
  bool Ours = false;
};

/// A log-log chart of curves (lines with markers) into a PNG.
bool DrawChart(const std::string& path, const std::string& title, const std::string& xTitle,
  const std::string& yTitle, std::vector<Curve> curves)
{
  curves.erase(
    std::remove_if(curves.begin(), curves.end(), [](const Curve& c) { return c.Points.empty(); }),
    curves.end());
  if (curves.empty())
  {
    return false;
  }
  // Errors of 0 (exact to the last bit) sit at the plot's floor.
  const double floor = 1e-17;
  double x0 = HUGE_VAL, x1 = 0, y0 = HUGE_VAL, y1 = 0;
  for (Curve& c : curves)
  {
    std::sort(c.Points.begin(), c.Points.end());
    for (auto& p : c.Points)
    {
      p.second = std::max(p.second, floor);
      x0 = std::min(x0, p.first);
      x1 = std::max(x1, p.first);
      y0 = std::min(y0, p.second);
      y1 = std::max(y1, p.second);
    }
  }
  vtkNew<vtkContextView> view;
  view->GetRenderWindow()->SetOffScreenRendering(1);
  view->GetRenderWindow()->SetSize(1100, 760);
  view->GetRenderer()->SetBackground(1, 1, 1);
  vtkNew<vtkChartXY> chart;
  view->GetScene()->AddItem(chart);
  chart->SetTitle(title.c_str());
  chart->GetTitleProperties()->SetFontSize(18);
  chart->SetShowLegend(true);
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  chart->GetLegend()->GetLabelProperties()->SetFontSize(12);
  vtkAxis* x = chart->GetAxis(vtkAxis::BOTTOM);
  vtkAxis* y = chart->GetAxis(vtkAxis::LEFT);
  x->SetTitle(xTitle);
  y->SetTitle(yTitle);
  x->SetLogScale(true);
  y->SetLogScale(true);
  x->SetBehavior(vtkAxis::FIXED);
  y->SetBehavior(vtkAxis::FIXED);
  x->SetUnscaledRange(x0 / 2, x1 * 2);
  // Five decades of headroom: the legend (top right) sits above the data.
  y->SetUnscaledRange(y0 / 5, y1 * 1e5);
  x->GetTitleProperties()->SetFontSize(15);
  y->GetTitleProperties()->SetFontSize(15);
  static const unsigned char colors[][3] = { { 31, 119, 180 }, { 255, 127, 14 }, { 44, 160, 44 },
    { 214, 39, 40 }, { 148, 103, 189 }, { 140, 86, 75 }, { 227, 119, 194 }, { 127, 127, 127 },
    { 188, 189, 34 }, { 23, 190, 207 } };
  std::vector<vtkSmartPointer<vtkTable>> tables;
  int k = 0;
  for (const Curve& c : curves)
  {
    auto t = vtkSmartPointer<vtkTable>::New();
    vtkNew<vtkDoubleArray> tx, ty;
    tx->SetName("x");
    ty->SetName("y");
    for (const auto& p : c.Points)
    {
      tx->InsertNextValue(p.first);
      ty->InsertNextValue(p.second);
    }
    t->AddColumn(tx);
    t->AddColumn(ty);
    tables.push_back(t);
    // A curve of one point is a marker (a line needs two).
    auto* line = vtkPlotPoints::SafeDownCast(
      chart->AddPlot(c.Points.size() > 1 ? vtkChart::LINE : vtkChart::POINTS));
    line->SetInputData(t, 0, 1);
    const unsigned char* col = colors[k % 10];
    line->SetColor(col[0], col[1], col[2], 255);
    line->SetWidth(c.Ours ? 2.5f : 1.5f);
    if (!c.Ours)
    {
      line->GetPen()->SetLineType(vtkPen::DASH_LINE);
    }
    line->SetMarkerStyle(
      c.Ours ? vtkPlotPoints::CIRCLE : (k % 2 ? vtkPlotPoints::DIAMOND : vtkPlotPoints::SQUARE));
    line->SetMarkerSize(9);
    line->SetLabel(c.Label.c_str());
    ++k;
  }
  view->GetRenderWindow()->Render();
  vtkNew<vtkWindowToImageFilter> w2i;
  w2i->SetInput(view->GetRenderWindow());
  w2i->ReadFrontBufferOff();
  vtkNew<vtkPNGWriter> png;
  png->SetFileName(path.c_str());
  png->SetInputConnection(w2i->GetOutputPort());
  png->Write();
  return png->GetErrorCode() == 0;
}

/// Error against time for one scene: a curve per method (its settings), rows
/// that render nothing left out.
std::vector<Curve> ErrorCurves(const std::string& scene, bool rms)
{
  std::map<std::string, Curve> byMethod;
  std::vector<std::string> order;
  for (const Row& r : Rows)
  {
    const double e = rms ? r.ErrRms : r.ErrMax;
    if (r.Scene != scene || !Usable(r) || r.Empty || std::isnan(e))
    {
      continue;
    }
    const std::string label = r.Method + (r.Threads == 1 && !r.Peer ? " (1 thread)" : "");
    if (!byMethod.count(label))
    {
      order.push_back(label);
      byMethod[label].Label = label;
      byMethod[label].Ours = !r.Peer;
    }
    byMethod[label].Points.emplace_back(r.Median, e);
  }
  std::vector<Curve> curves;
  for (const std::string& l : order)
  {
    curves.push_back(byMethod[l]);
  }
  return curves;
}

/// Time against elements or pixels for a series: a curve per (method, setting).
std::vector<Curve> CostCurves(const std::string& prefix, bool byPixels)
{
  std::vector<Curve> curves;
  for (const auto& c : SeriesCurves(prefix))
  {
    Curve curve;
    curve.Label = c.first + (c.first == "ours EXACT" ? " default" : " (" + c.second + ")");
    curve.Ours = c.first == "ours EXACT";
    curve.Points = SeriesPoints(prefix, c.first, c.second, byPixels);
    curves.push_back(curve);
  }
  return curves;
}

/// The plots of the report into `dir`: (file, caption) of those written.
std::vector<std::pair<std::string, std::string>> DrawPlots(const std::string& dir)
{
  std::vector<std::pair<std::string, std::string>> plots;
  for (const char* scene : { "figure8", "twisted-ramp", "twisted-stiff", "cad-4k", "figure7",
         "twisted-cut", "figure12a", "ball", "kiefer" })
  {
    for (bool rms : { false, true })
    {
      const std::string file =
        std::string("error-vs-time-") + scene + (rms ? "-rms" : "-max") + ".png";
      const std::vector<Curve> curves = ErrorCurves(scene, rms);
      const bool cut = std::any_of(Rows.begin(), Rows.end(),
        [&](const Row& r) { return r.Scene == scene && r.Kind == "cut"; });
      const std::string caption =
        std::string(scene) + ": " + (rms ? "RMS" : "max") + " error against median time (log-log)";
      if (DrawChart(dir + "/" + file, caption,
            cut ? "median wall time per cut (s)" : "median wall time per image (s)",
            std::string(rms ? "RMS" : "max") +
              (cut ? " |value - exact| / range" : " |RGBA - reference|"),
            curves))
      {
        plots.emplace_back(file, caption);
      }
    }
  }
  const struct
  {
    const char* Prefix;
    const char* File;
    const char* Caption;
    bool ByPixels;
  } series[] = { { "scale-", "cost-vs-elements-twisted.png",
                   "time against elements: twisted-cube refinements, 1024x1024", false },
    { "cad-scale-", "cost-vs-elements-cad.png", "time against elements: gmsh CAD meshes, ramp",
      false },
    { "pixels-", "cost-vs-pixels.png", "time against pixels: Figure 8 mesh", true } };
  for (const auto& s : series)
  {
    if (DrawChart(dir + "/" + s.File, s.Caption, s.ByPixels ? "pixels" : "elements",
          "median wall time (s)", CostCurves(s.Prefix, s.ByPixels)))
    {
      plots.emplace_back(s.File, s.Caption);
    }
  }
  return plots;
}

/// Rows back from a results.csv of WriteCsv (for --replot).
bool ReadCsv(const std::string& path, RunInfo& info)
{
  std::ifstream f(path);
  std::string first, line;
  if (!std::getline(f, first) || first.compare(0, 2, "# ") != 0 || !std::getline(f, line) ||
    line != kCsvHeader)
  {
    return false;
  }
  while (std::getline(f, line))
  {
    std::vector<std::string> v;
    std::string cur;
    bool quoted = false;
    for (char ch : line)
    {
      if (ch == '"')
      {
        quoted = !quoted;
      }
      else if (ch == ',' && !quoted)
      {
        v.push_back(cur);
        cur.clear();
      }
      else
      {
        cur += ch;
      }
    }
    v.push_back(cur);
    if (v.size() < 24)
    {
      return false;
    }
    auto num = [](const std::string& x) { return x.empty() ? NaN : std::atof(x.c_str()); };
    Row r;
    r.Scene = v[0];
    r.Kind = v[1];
    r.Method = v[2];
    r.Peer = v[3] == "1";
    r.Setting = v[4];
    r.Threads = std::atoi(v[5].c_str());
    r.W = std::atoi(v[6].c_str());
    r.H = std::atoi(v[7].c_str());
    r.Elements = std::atoll(v[8].c_str());
    r.First = num(v[9]);
    r.Median = num(v[10]);
    r.Runs = std::atoi(v[11].c_str());
    r.PeakMB = num(v[12]);
    r.AccelBytesPerElement = num(v[13]);
    r.RaysPerSecondPerCore = num(v[14]);
    r.SamplesPerSecondPerCore = num(v[15]);
    r.ErrMax = num(v[16]);
    r.ErrRms = num(v[17]);
    r.TightMax = num(v[18]);
    r.TightRms = num(v[19]);
    r.MaskErrors = v[20].empty() ? -1 : std::atoll(v[20].c_str());
    r.ErrorSize = v[21];
    r.Skipped = v[22] == "skipped";
    r.Failed = v[22] == "failed";
    r.Empty = v[22] == "empty";
    r.Note = v[23];
    Rows.push_back(r);
  }
  // The first line: "# command; commit C; machine; date; load A -> B".
  std::vector<std::string> parts;
  std::string head = first.substr(2);
  for (size_t p; (p = head.find("; ")) != std::string::npos; head = head.substr(p + 2))
  {
    parts.push_back(head.substr(0, p));
  }
  parts.push_back(head);
  if (parts.size() == 5)
  {
    CommandLine = parts[0];
    info.Commit = parts[1].substr(parts[1].find(' ') + 1);
    info.Machine = parts[2];
    info.Date = parts[3];
    const size_t arrow = parts[4].find(" -> ");
    info.LoadStart = parts[4].substr(5, arrow == std::string::npos ? 0 : arrow - 5);
    info.LoadEnd = arrow == std::string::npos ? "" : parts[4].substr(arrow + 4);
  }
  return true;
}

int Usage(const char* msg)
{
  std::fprintf(stderr,
    "cqbench: %s\nusage: cqbench (--full | --smoke) [--out DIR] [--meshes DIR] [--only "
    "twisted-cut,figure12,figure7,figure8,twisted-ramp,twisted-stiff,cad,scale,cad-scale,pixels,"
    "ball,kiefer,mapper,looks] "
    "[--peer-budget SECONDS] [--time-budget MINUTES] [--images DIR]\n"
    "       cqbench --replot DIR/results.csv --out DIR\n",
    msg);
  return 2;
}
} // namespace

int main(int argc, char** argv)
{
  Options opt;
  bool full = false;
  CommandLine = "cqbench";
  for (int i = 1; i < argc; ++i)
  {
    CommandLine += std::string(" ") + argv[i];
  }
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto value = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--smoke")
    {
      opt.Smoke = true;
    }
    else if (a == "--full")
    {
      full = true;
    }
    else if (a == "--out")
    {
      opt.Out = value();
    }
    else if (a == "--meshes")
    {
      opt.Meshes = value();
    }
    else if (a == "--replot")
    {
      opt.Replot = value();
    }
    else if (a == "--images")
    {
      opt.Images = value();
    }
    else if (a == "--time-budget")
    {
      opt.TimeBudget = 60 * std::atof(value().c_str());
    }
    else if (a == "--peer-budget")
    {
      opt.PeerBudget = std::atof(value().c_str());
    }
    else if (a == "--only")
    {
      std::stringstream ss(value());
      std::string g;
      while (std::getline(ss, g, ','))
      {
        opt.Only.push_back(g);
      }
    }
    else
    {
      return Usage(("unknown argument '" + a + "'").c_str());
    }
  }
  if (opt.Replot.empty() && full == opt.Smoke)
  {
    return Usage("give exactly one of --full and --smoke");
  }
  if (full && opt.Out.empty())
  {
    opt.Out = "docs/benchmark";
  }
  if (opt.Out.empty())
  {
    return Usage("--smoke and --replot need --out DIR");
  }
  // Before the run, not after it: a missing directory would lose the run.
  std::error_code ec;
  std::filesystem::create_directories(opt.Out, ec);
  if (ec)
  {
    std::fprintf(stderr, "cqbench: cannot create the --out directory '%s': %s\n", opt.Out.c_str(),
      ec.message().c_str());
    return 1;
  }
  if (!opt.Replot.empty())
  {
    RunInfo info;
    if (!ReadCsv(opt.Replot, info))
    {
      return Usage("--replot needs a results.csv written by cqbench");
    }
    const std::string dir = std::filesystem::path(opt.Replot).parent_path().string();
    ReadReferenceCsv((dir.empty() ? std::string(".") : dir) + "/reference.csv");
    const auto plots = DrawPlots(opt.Out);
    WriteMarkdown(opt.Out + "/results.md", info, plots);
    std::printf("wrote %zu plots and %s/results.md\n", plots.size(), opt.Out.c_str());
    return 0;
  }
  if (opt.Smoke)
  {
    opt.Runs = 1;
  }
  const std::string loadStart = LoadAverage();
  const std::string commit = SourceCommit();
  const bool sm = opt.Smoke;
  using PS = vtkCurvedQuadraticPaperSource;

  // The sweeps; most important first: a spent --time-budget skips the tail.
  const std::vector<PeerSetting> tess = { { 1, 1e-2, 0 }, { 2, 1e-3, 0 }, { 3, 1e-4, 0 } };
  Sweep full7, medium, series, shortSweep;
  if (sm)
  {
    full7.OneThread = true;
    full7.MaxErrors = { 1e-2 };
    full7.Tessellations = { 2, 20 };
    full7.PaperSteps = { 2 };
    full7.SampledSteps = { 1 };
    full7.ProbeSteps = { 4, 2 };
    full7.Tessellator = { tess[0], tess[1] };
    full7.Resample = { 16, 32 };
    medium = series = shortSweep = full7;
  }
  else
  {
    full7.OneThread = true;
    full7.MaxErrors = { 1e-1, 1e-2, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8 };
    full7.Tessellations = { 2, 4, 8, 20, 40 };
    full7.PaperSteps = { 4, 2, 0.5 };
    full7.SampledSteps = { 4, 2, 1, 0.5 };
    full7.ProbeSteps = { 4, 2, 1 };
    full7.Tessellator = tess;
    full7.Resample = { 64, 128, 256 };
    medium = full7;
    medium.MaxErrors = { 1e-1, 1e-2, 1e-4, 1e-6, 1e-8 };
    medium.Tessellations = { 2, 8, 20 };
    medium.PaperSteps = { 2 };
    medium.SampledSteps = { 4, 1 };
    // The scale series: 1e-8 at a million elements would take most of the
    // run's budget by itself.
    series.MaxErrors = { 1e-2, 1e-6 };
    series.ProbeSteps = { 1 };
    series.Tessellator = { tess[1] };
    series.Resample = { 128 };
    shortSweep = series;
    shortSweep.MaxErrors = medium.MaxErrors;
    shortSweep.ProbeSteps = { 2, 1 };
    shortSweep.Tessellator = tess;
    shortSweep.Resample = { 64, 128, 256 };
    shortSweep.SampledSteps = { 1 };
    shortSweep.Tessellations = { 20 };
  }
  const int cx = sm ? 40 : 652, cy = sm ? 38 : 621;
  if (opt.Want("twisted-cut"))
  {
    CutScene c{ "twisted-cut", PaperMesh(PS::TWISTED_CUBES, 4), "f", { -0.75, -0.75, 0.1 },
      { 0.75, -0.75, 0.1 }, { -0.75, 0.75, 0.1 }, cx, cy };
    RunCut(opt, c);
  }
  if (opt.Want("figure12"))
  {
    // The cuts of PaperFigures: a third of the way up and through the centroid.
    CutScene a{ "figure12a", PaperMesh(PS::FIGURE7_TETRAHEDRON, 1), "density", { -0.1, -0.1, 0.25 },
      { 1.1, -0.1, 0.25 }, { -0.1, 1.0, 0.25 }, cx, cy };
    RunCut(opt, a);
    CutScene b{ "figure12b", a.Grid, "density", { -0.1, 0.2887, -0.1 }, { 1.1, 0.2887, -0.1 },
      { -0.1, 0.2887, 1.0 }, cx, cy };
    RunCut(opt, b);
  }
  if (opt.Want("figure7"))
  {
    const int w = sm ? 40 : 487, h = sm ? 39 : 473;
    RunImageScene(opt, PaperScene("figure7", PS::FIGURE7_TETRAHEDRON, 1, w, h, w, h), full7, "");
  }
  if (opt.Want("figure8"))
  {
    const int w = sm ? 40 : 766, h = sm ? 37 : 717;
    RunImageScene(opt, PaperScene("figure8", PS::TWISTED_CUBES, 4, w, h, w, h), medium, "");
  }
  if (opt.Want("twisted-ramp"))
  {
    const int w = sm ? 40 : 766, h = sm ? 37 : 717;
    Scene s = PaperScene("twisted-ramp", PS::TWISTED_CUBES, 4, w, h, w, h);
    RampProperty(s);
    RunImageScene(opt, s, medium, "");
  }
  if (opt.Want("looks"))
  {
    const int w = sm ? 40 : 766, h = sm ? 37 : 717;
    Scene s = PaperScene("twisted-ramp", PS::TWISTED_CUBES, 4, w, h, w, h);
    RampProperty(s);
    RunLooks(opt, s);
  }
  if (opt.Want("twisted-stiff"))
  {
    // Stiff extinction: optical depths of thousands across the mesh. Ours
    // only: the contract's sweep, no peers.
    const int w = sm ? 40 : 766, h = sm ? 37 : 717;
    Scene s = PaperScene("twisted-stiff", PS::TWISTED_CUBES, 4, w, h, w, h);
    RampProperty(s, 0.5, 0.999, 2000);
    Sweep stiff;
    stiff.MaxErrors = sm ? std::vector<double>{ 1e-2 } : medium.MaxErrors;
    stiff.Triangle = false;
    RunImageScene(opt, s, stiff, "");
  }
  if (opt.Want("mapper"))
  {
    RunMapperFrameRate(opt);
  }
  Scene cad;
  const int cw = sm ? 40 : 766, ch = sm ? 37 : 717;
  if (opt.Want("cad") && CadScene(opt, "4k", cw, ch, cw, ch, cad))
  {
    RunImageScene(opt, cad, medium, "");
    if (opt.Want("looks"))
    {
      RunLooks(opt, cad);
    }
  }
  if (opt.Want("scale"))
  {
    const int n = sm ? 32 : 1024, e = sm ? 32 : 256;
    for (int res : sm ? std::vector<int>{ 1, 2 } : std::vector<int>{ 4, 8, 16, 32, 64 })
    {
      Scene s = PaperScene("scale", PS::TWISTED_CUBES, res, n, n, e, e);
      s.Name = "scale-" + std::to_string(s.Grid->GetNumberOfCells());
      RunImageScene(opt, s, series, "scale");
    }
  }
  if (opt.Want("cad-scale"))
  {
    const int e = sm ? 32 : 256, eh = sm ? 30 : 240;
    for (const char* size :
      sm ? std::vector<const char*>{ "2k" } : std::vector<const char*>{ "2k", "4k", "70k", "1m" })
    {
      Scene s;
      if (CadScene(opt, size, cw, ch, e, eh, s))
      {
        s.Name = "cad-scale-" + std::to_string(s.Grid->GetNumberOfCells());
        RunImageScene(opt, s, series, "cad-scale");
      }
    }
  }
  if (opt.Want("pixels"))
  {
    RunPixelSeries(opt);
  }

  const std::string data = CQ_DATA_DIR;
  if (opt.Want("ball"))
  {
    Scene s;
    const int w = sm ? 40 : 512, e = sm ? 40 : 256;
    vtkSmartPointer<vtkUnstructuredGrid> g = ReadGrid(data + "/ball.2.vtu");
    if (g && FileScene("ball", g, "U", false, w, w, e, e, s))
    {
      RunImageScene(opt, s, shortSweep, "");
    }
  }
  if (opt.Want("kiefer") && !sm)
  {
    Scene s;
    vtkSmartPointer<vtkUnstructuredGrid> g = ReadGrid(data + "/fea_kiefer_dataset.vtu");
    if (g &&
      FileScene("kiefer", g, "Equivalent (von-Mises) Stress (psi)", true, 512, 512, 256, 256, s))
    {
      RunImageScene(opt, s, shortSweep, "");
    }
  }

  // Our rows must work; a peer may fail (it is reported, not fatal).
  bool ok = !Rows.empty();
  for (const Row& r : Rows)
  {
    if (r.Skipped || r.Peer)
    {
      continue;
    }
    // A frame rate, or a look timed only: no image to score.
    const bool scored = r.Kind != "mapper" && r.Kind != "look";
    if (r.Failed || (scored && (std::isnan(r.ErrMax) || std::isnan(r.ErrRms))) ||
      std::isnan(r.Median))
    {
      std::fprintf(stderr, "cqbench: FAILED: %s %s %s\n", r.Scene.c_str(), r.Method.c_str(),
        r.Setting.c_str());
      ok = false;
    }
  }
  for (const Fit& fit : Fits())
  {
    std::printf(
      "fit: %s: exponent %.2f (%s)\n", fit.What.c_str(), fit.Exponent, fit.Points.c_str());
  }
  if (MissingInput)
  {
    std::fprintf(stderr, "cqbench: FAILED: an input of --meshes could not be read (see above)\n");
    ok = false;
  }
  const RunInfo info = Describe(loadStart, commit);
  const bool csv =
    WriteCsv(opt.Out + "/results.csv", info) && WriteReferenceCsv(opt.Out + "/reference.csv");
  const auto plots = DrawPlots(opt.Out);
  WriteMarkdown(opt.Out + "/results.md", info, plots);
  std::printf("wrote %s/results.csv, %s/results.md and %zu plots\n", opt.Out.c_str(),
    opt.Out.c_str(), plots.size());
  return ok && csv ? 0 : 1;
}
