// SPDX-License-Identifier: BSD-3-Clause
// cqbench: error against run time for vtkCurvedQuadraticRayCaster and
// vtkCurvedQuadraticCutter, and for what a VTK user would use instead, on the
// same scenes in the same run (issue 5).
//
//   cqbench [--smoke | --full] [--out DIR] [--report FILE] [--only NAME[,NAME]]
//           [--peer-budget SECONDS] [--time-budget MINUTES] [--images DIR]
//   cqbench --replot DIR/results.csv --out DIR   (the plots again, from a run's CSV)
//
// Every row is printed as it finishes; --out writes DIR/results.csv, the
// plots DIR/error-vs-time*.png and the Markdown report (DIR/BENCHMARKS.md or
// --report FILE). Groups for --only: figure7, figure8, figure12, twisted-cut,
// scale, pixels, kiefer, ball. The plots and the mapper peers need an X
// display: run under xvfb-run. --smoke (tiny sizes, one run per row, every
// code path) exits 1 when an error figure is NaN or a peer fails.
//
// Budgets: a row whose cold run took over 2 s is the median of 3 timed runs
// instead of 5; in the scale series a peer whose time, extrapolated linearly
// in elements from the previous mesh, exceeds --peer-budget (default 90 s) is
// a "skipped" row; after --time-budget every further row is a "skipped" row.
// --images DIR writes every compared image as PNG (over black).
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticPipelineUtil.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqReference.h"

#include "vtkAxis.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkChartLegend.h"
#include "vtkChartXY.h"
#include "vtkColorTransferFunction.h"
#include "vtkContextScene.h"
#include "vtkContextView.h"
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
#include "vtkStaticCellLocator.h"
#include "vtkTable.h"
#include "vtkTessellatorFilter.h"
#include "vtkTextProperty.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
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
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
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
  std::string Report;
  std::string Images; // when set, every row's image is written there as PNG
  std::string Replot; // a results.csv to draw the plots from, without running
  std::vector<std::string> Only;
  double PeerBudget = 90; // seconds per peer row (all its runs)
  double TimeBudget = 0;  // seconds for the whole run; rows after it are skipped (0: none)
  int Runs = 5;           // timed runs after one warm-up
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
  double RaysPerSecond = NaN, SamplesPerSecond = NaN;
  double ErrMax = NaN, ErrRms = NaN;
  long long MaskErrors = -1;
  std::string ErrorSize;
  bool Skipped = false, Failed = false;
};
std::vector<Row> Rows;
const Clock::time_point Start = Clock::now();
std::string CommandLine;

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

void PrintRow(const Row& r)
{
  std::printf("%-13s %-6s %-22s %-26s thr %d %5dx%-5d el %8lld | first %8s s  median %9s s (%d) "
              "| peak %7s MB accel %6s B/el | rays/s %8s samples/s %8s | err max %8s rms %8s "
              "mask %3s [%s] %s\n",
    r.Scene.c_str(), r.Kind.c_str(), r.Method.c_str(), r.Setting.c_str(), r.Threads, r.W, r.H,
    r.Elements, Fmt(r.First).c_str(), Fmt(r.Median, "%.4g").c_str(), r.Runs, Fmt(r.PeakMB).c_str(),
    Fmt(r.AccelBytesPerElement, "%.0f").c_str(), Fmt(r.RaysPerSecond).c_str(),
    Fmt(r.SamplesPerSecond).c_str(), Fmt(r.ErrMax).c_str(), Fmt(r.ErrRms).c_str(),
    r.MaskErrors < 0 ? "-" : std::to_string(r.MaskErrors).c_str(), r.ErrorSize.c_str(),
    r.Note.c_str());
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

/// Runs `f` once cold, then `runs` more times (3 when the cold run took more
/// than 2 s, to keep the whole benchmark within its budget); `f` returns false
/// on failure.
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
  if (t.First > 2 && runs > 3)
  {
    runs = 3;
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
  std::string Name, Group;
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

/// A real file: the paper's colour map and an opacity ramp to 0.5 over the
/// range (cqrender's default for files), seen from an oblique 30 degree camera
/// that frames the bounds. A vector array becomes its magnitude, stored as a
/// scalar array so every peer reads the same field.
bool FileScene(const std::string& name, const std::string& file, const std::string& array,
  bool cellData, int w, int h, int ew, int eh, Scene& s)
{
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(file.c_str());
  reader->Update();
  s.Grid = reader->GetOutput();
  vtkDataSetAttributes* attrs = cellData
    ? static_cast<vtkDataSetAttributes*>(s.Grid->GetCellData())
    : static_cast<vtkDataSetAttributes*>(s.Grid->GetPointData());
  vtkDataArray* a = attrs ? attrs->GetArray(array.c_str()) : nullptr;
  if (!a)
  {
    std::fprintf(stderr, "cqbench: %s: no array '%s'\n", file.c_str(), array.c_str());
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
  double range[2];
  s.Scalars()->GetRange(range);
  vtkNew<vtkColorTransferFunction> ctf;
  vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(ctf, range[0], range[1]);
  vtkNew<vtkPiecewiseFunction> pwf;
  pwf->AddPoint(range[0], 0.0);
  pwf->AddPoint(range[1], 0.5);
  s.Property = vtkSmartPointer<vtkVolumeProperty>::New();
  s.Property->SetColor(ctf);
  s.Property->SetScalarOpacity(pwf);
  s.Property->SetScalarOpacityUnitDistance(s.Diagonal() / 20);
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
  s.W = w;
  s.H = h;
  s.EW = ew;
  s.EH = eh;
  return true;
}

//------------------------------------------------------------------------------
// Images: premultiplied RGBA in doubles, i fastest, j = 0 the bottom row
//------------------------------------------------------------------------------
struct Image
{
  int W = 0, H = 0;
  std::vector<double> RGBA;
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

/// Max and RMS of |a - b| over the pixels listed (all when empty) and RGBA;
/// a NaN makes both NaN.
void Compare(
  const Image& a, const Image& ref, const std::vector<int>& pixels, double& mx, double& rms)
{
  mx = NaN;
  rms = NaN;
  if (a.RGBA.empty() || a.W != ref.W || a.H != ref.H)
  {
    return;
  }
  double m = 0, s = 0;
  size_t n = 0;
  auto add = [&](size_t p)
  {
    for (int c = 0; c < 4; ++c)
    {
      const double d = std::fabs(a.RGBA[4 * p + c] - ref.RGBA[4 * p + c]);
      m = d > m || std::isnan(d) ? d : m;
      s += d * d;
      ++n;
    }
  };
  if (pixels.empty())
  {
    for (size_t p = 0; p < a.RGBA.size() / 4; ++p)
    {
      add(p);
    }
  }
  else
  {
    for (int p : pixels)
    {
      add(static_cast<size_t>(p));
    }
  }
  mx = m;
  rms = std::sqrt(s / n);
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
// Our ray caster
//------------------------------------------------------------------------------
/// The filter's defaults, read once from a default-constructed caster, so the
/// rows labelled "default" always run (and name) what the filter does.
struct FilterDefaults
{
  int N;
  double Step, FieldTol, IntTol, Termination;
  FilterDefaults()
  {
    vtkNew<vtkCurvedQuadraticRayCaster> c;
    this->N = c->GetTessellationLevel();
    this->Step = c->GetSampleDistance();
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

/// The row label of our EXACT default (FieldTolerance, IntegrationTolerance).
const std::string& DefaultSetting()
{
  static const std::string label =
    "default (" + ShortSci(Defaults().FieldTol) + ", " + ShortSci(Defaults().IntTol) + ")";
  return label;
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

/// The converged reference of the tests: EXACT at 1e-11, no early termination.
Image Reference(const Scene& s, int w, int h)
{
  CasterSettings cs;
  cs.FieldTol = cs.IntTol = 1e-11;
  cs.Termination = 0;
  vtkSMPTools::Initialize(2);
  Image img;
  const auto t0 = Clock::now();
  if (!RenderOnce(s, cs, w, h, img))
  {
    std::fprintf(stderr, "cqbench: %s: the reference failed\n", s.Name.c_str());
  }
  std::printf("%-13s reference %dx%d (EXACT 1e-11, no termination): %.2f s\n", s.Name.c_str(), w, h,
    Seconds(t0));
  std::fflush(stdout);
  return img;
}

std::string Size(int w, int h)
{
  return std::to_string(w) + "x" + std::to_string(h);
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

/// One row of our ray caster: timed at the scene's size, error at its error size.
void OursImage(const Options& opt, const Scene& s, const Image& ref, const std::string& method,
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
  r.RaysPerSecond = double(s.W) * s.H / t.Median;
  r.SamplesPerSecond = rc->GetLastNumberOfFieldEvaluations() / t.Median;
  Image img;
  if (s.EW == s.W && s.EH == s.H)
  {
    Grab(rc->GetOutput(), "RGBA", 1, img);
  }
  else
  {
    RenderOnce(s, cs, s.EW, s.EH, img);
  }
  Compare(img, ref, {}, r.ErrMax, r.ErrRms);
  SaveImage(opt, img, r.Scene + "-" + r.Method + "-" + r.Setting + "-" + std::to_string(threads));
  r.ErrorSize = Size(s.EW, s.EH);
  AddRow(r);
}

//------------------------------------------------------------------------------
// Peer (a): probe-based ray marching. vtkProbeFilter (vtkStaticCellLocator)
// at midpoint samples every `step` along our rays (DESIGN.md's camera model,
// clipped to the mesh's bounding box), composited front to back with VTK's
// opacity correction 1 - (1 - a)^(step / u), on a regular subset of the
// pixels; the time is extrapolated to the whole image.
//------------------------------------------------------------------------------
struct ProbeMarch
{
  const Scene* S = nullptr;
  int W = 0, H = 0;
  double Step = 0;
  std::vector<int> Pixels;
  cq::TransferFunction TF;
  long long NumSamples = 0;

  bool Setup(const Scene& s, int w, int h, double step, int maxPixels)
  {
    this->S = &s;
    this->W = w;
    this->H = h;
    this->Step = step;
    double range[2];
    s.Scalars()->GetRange(range);
    std::string err;
    if (!vtkCurvedQuadraticPipelineUtil::ConvertTransferFunction(
          s.Property, range, s.Diagonal(), this->TF, err))
    {
      std::fprintf(stderr, "cqbench: transfer function: %s\n", err.c_str());
      return false;
    }
    const int stride =
      std::max(1, static_cast<int>(std::ceil(std::sqrt(double(w) * h / maxPixels))));
    for (int j = stride / 2; j < h; j += stride)
    {
      for (int i = stride / 2; i < w; i += stride)
      {
        this->Pixels.push_back(j * w + i);
      }
    }
    return true;
  }

  /// Marches the subset; `img` (W x H) gets the subset's pixels.
  bool Run(Image& img)
  {
    double b[6];
    this->S->Grid->GetBounds(b);
    vtkCurvedQuadraticPipelineUtil::CameraRays rays;
    std::string err;
    if (!vtkCurvedQuadraticPipelineUtil::SetupCamera(
          this->S->Camera, b, this->W, this->H, cq::Vec3(0, 0, 0), rays, err))
    {
      return false;
    }
    vtkNew<vtkPoints> pts;
    pts->SetDataTypeToDouble();
    std::vector<vtkIdType> first(this->Pixels.size() + 1, 0);
    for (size_t k = 0; k < this->Pixels.size(); ++k)
    {
      const cq::Ray r = rays.PixelRay(this->Pixels[k] % this->W, this->Pixels[k] / this->W);
      // Slab test against the bounding box (unit direction: s in world units).
      double s0 = 0, s1 = HUGE_VAL;
      for (int a = 0; a < 3; ++a)
      {
        const double o = r.Origin[a], d = r.Direction[a];
        if (std::fabs(d) < 1e-300)
        {
          if (o < b[2 * a] || o > b[2 * a + 1])
          {
            s1 = -1;
          }
          continue;
        }
        double ta = (b[2 * a] - o) / d, tb = (b[2 * a + 1] - o) / d;
        if (ta > tb)
        {
          std::swap(ta, tb);
        }
        s0 = std::max(s0, ta);
        s1 = std::min(s1, tb);
      }
      for (double s = s0 + 0.5 * this->Step; s < s1; s += this->Step)
      {
        const cq::Vec3 x = r.Origin + s * r.Direction;
        pts->InsertNextPoint(x[0], x[1], x[2]);
      }
      first[k + 1] = pts->GetNumberOfPoints();
    }
    vtkNew<vtkPolyData> samples;
    samples->SetPoints(pts);
    vtkNew<vtkStaticCellLocator> locator;
    vtkNew<vtkProbeFilter> probe;
    probe->SetInputData(samples);
    probe->SetSourceData(this->S->Grid);
    probe->SetCellLocatorPrototype(locator);
    probe->Update();
    vtkDataArray* f = probe->GetOutput()->GetPointData()->GetArray(this->S->Array.c_str());
    vtkDataArray* mask = probe->GetOutput()->GetPointData()->GetArray("vtkValidPointMask");
    if (!f || !mask)
    {
      return false;
    }
    this->NumSamples = pts->GetNumberOfPoints();
    img.W = this->W;
    img.H = this->H;
    img.RGBA.assign(static_cast<size_t>(4) * this->W * this->H, 0.0);
    const double expo = this->Step / this->TF.UnitDistance;
    for (size_t k = 0; k < this->Pixels.size(); ++k)
    {
      double rgba[4] = { 0, 0, 0, 0 }, T = 1;
      for (vtkIdType p = first[k]; p < first[k + 1]; ++p)
      {
        if (mask->GetComponent(p, 0) == 0)
        {
          continue;
        }
        const double v = f->GetComponent(p, 0);
        const double a = std::min(1.0, std::max(0.0, this->TF.OpacityAt(v)));
        double c[3];
        this->TF.ColorAt(v, c);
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
        img.RGBA[4 * static_cast<size_t>(this->Pixels[k]) + q] = rgba[q];
      }
    }
    return true;
  }
};

Row PeerRow(const Scene& s, const std::string& method, const std::string& setting)
{
  return ImageRow(s, method, setting, true, 2);
}

void PeerProbeMarch(const Options& opt, const Scene& s, const Image& ref, double step)
{
  Row r = PeerRow(s, "vtkProbeFilter march", "step " + Fmt(step));
  if (OutOfTime(opt, r))
  {
    return;
  }
  ProbeMarch pm;
  if (!pm.Setup(s, s.EW, s.EH, step, opt.Smoke ? 1 << 30 : 1024))
  {
    r.Failed = true;
    AddRow(r);
    return;
  }
  Image img;
  const Timing t = TimeIt([&] { return pm.Run(img); }, opt.Runs);
  const double scale = double(s.W) * s.H / pm.Pixels.size();
  r.First = t.First * scale;
  r.Median = t.Median * scale;
  r.Runs = t.Runs;
  r.PeakMB = t.PeakMB;
  r.Failed = std::isnan(t.Median);
  r.RaysPerSecond = pm.Pixels.size() / t.Median;
  r.SamplesPerSecond = pm.NumSamples / t.Median;
  Compare(img, ref, pm.Pixels, r.ErrMax, r.ErrRms);
  SaveImage(opt, img, r.Scene + "-probe-march");
  r.ErrorSize = std::to_string(pm.Pixels.size()) + " px of " + Size(s.EW, s.EH);
  if (scale != 1)
  {
    r.Note = "time extrapolated from " + std::to_string(pm.Pixels.size()) + " rays";
  }
  AddRow(r);
}

//------------------------------------------------------------------------------
// Peers (b) and (c): VTK's CPU volume mappers in an offscreen window, the
// framebuffer read back as RGBA over black (8 bits, so 1/510 is their floor).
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
  Tessellator, // vtkTessellatorFilter + vtkUnstructuredGridVolumeRayCastMapper
  Triangle,    // vtkDataSetTriangleFilter + the same mapper
  Projected,   // vtkTessellatorFilter + vtkProjectedTetrahedraMapper (OpenGL)
  Resample     // vtkResampleToImage + vtkFixedPointVolumeRayCastMapper
};

/// The mapper's input, prepared once per row (counted in First, not Median).
vtkSmartPointer<vtkDataSet> PeerInput(const Scene& s, MapperPeer kind, int resample)
{
  if (kind == MapperPeer::Tessellator || kind == MapperPeer::Projected)
  {
    vtkNew<vtkTessellatorFilter> tess;
    tess->SetInputData(s.Grid);
    tess->SetOutputDimension(3);
    vtkNew<vtkDataSetTriangleFilter> tri;
    tri->SetInputConnection(tess->GetOutputPort());
    tri->Update();
    return tri->GetOutput();
  }
  if (kind == MapperPeer::Triangle)
  {
    vtkNew<vtkDataSetTriangleFilter> tri;
    tri->SetInputData(s.Grid);
    tri->Update();
    return tri->GetOutput();
  }
  vtkNew<vtkResampleToImage> rs;
  rs->SetInputDataObject(s.Grid);
  rs->SetSamplingDimensions(resample, resample, resample);
  rs->UseInputBoundsOn();
  rs->Update();
  vtkSmartPointer<vtkDataSet> out = vtkDataSet::SafeDownCast(rs->GetOutputDataObject(0));
  return out;
}

vtkSmartPointer<vtkAbstractVolumeMapper> PeerMapper(
  const Scene& s, MapperPeer kind, vtkDataSet* input)
{
  if (kind == MapperPeer::Resample)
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
  if (kind == MapperPeer::Projected)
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

/// Predicted seconds of a peer row from the same peer on a smaller mesh of
/// the same series (linear in elements, times the runs), or 0 if unknown.
std::map<std::string, std::pair<double, double>> PeerCost; // name -> (seconds, elements)

bool OverBudget(const Options& opt, Row& r, const std::string& key)
{
  auto it = PeerCost.find(key);
  if (it == PeerCost.end())
  {
    return false;
  }
  const double predicted = it->second.first * r.Elements / it->second.second;
  if (predicted <= opt.PeerBudget)
  {
    return false;
  }
  r.Skipped = true;
  r.Note = "skipped: predicted " + Fmt(predicted, "%.0f") + " s > budget " +
    Fmt(opt.PeerBudget, "%.0f") + " s";
  AddRow(r);
  return true;
}

void PeerMapperRow(const Options& opt, const Scene& s, const Image& ref, MapperPeer kind,
  const std::string& seriesKey)
{
  const int resample = opt.Smoke ? 16 : 128;
  const std::string name = kind == MapperPeer::Tessellator ? "Tessellator+UGVolumeRayCast"
    : kind == MapperPeer::Triangle                         ? "TriangleFilter+UGVolumeRayCast"
    : kind == MapperPeer::Projected                        ? "Tessellator+ProjectedTetra"
                                                           : "ResampleToImage+FixedPoint";
  const std::string setting = kind == MapperPeer::Resample
    ? std::to_string(resample) + "^3, step diag/500"
    : (kind == MapperPeer::Triangle ? "8 linear tets/cell" : "default subdivision");
  Row r = PeerRow(s, name, setting);
  const std::string key = seriesKey + name;
  if (OutOfTime(opt, r) || (!seriesKey.empty() && OverBudget(opt, r, key)))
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
        input = PeerInput(s, kind, resample);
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
  const double total = Seconds(t0);
  r.First = t.First;
  r.Median = t.Median;
  r.Runs = t.Runs;
  r.PeakMB = t.PeakMB;
  r.RaysPerSecond = double(s.W) * s.H / t.Median;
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
  Compare(img, ref, {}, r.ErrMax, r.ErrRms);
  SaveImage(opt, img, r.Scene + "-" + name);
  r.ErrorSize = Size(s.EW, s.EH);
  r.Note = (kind == MapperPeer::Resample ? std::to_string(linearCells) + " voxels"
                                         : std::to_string(linearCells) + " linear tets") +
    "; first includes the conversion";
  if (!seriesKey.empty())
  {
    PeerCost[key] = { total, double(r.Elements) };
  }
  AddRow(r);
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

/// The exact field at the cut's samples: point location and Newton inversion
/// (cqReference.h), independent of the cutter's in-plane rays.
struct CutReference
{
  vtkCurvedQuadraticIntake Intake;
  cq::PointLocator Locator;
  double Range = 1;
  bool Build(const CutScene& c)
  {
    cq::MeshOptions mo;
    std::string err;
    std::vector<std::string> warn;
    vtkDataArray* a = c.Grid->GetPointData()->GetArray(c.Array.c_str());
    if (!this->Intake.UpdateMesh(c.Grid, mo, err, warn) ||
      !this->Intake.UpdateField(a, false, 0, 0, err))
    {
      std::fprintf(stderr, "cqbench: intake: %s\n", err.c_str());
      return false;
    }
    this->Locator.Build(this->Intake.GetMesh());
    double r[2];
    a->GetRange(r);
    this->Range = r[1] - r[0];
    return true;
  }
  /// The exact value at world point x; false outside the mesh.
  bool At(const double x[3], double& v) const
  {
    const cq::Vec3 local = cq::Vec3(x[0], x[1], x[2]) - this->Intake.GetMesh().Origin;
    cq::Vec3 uvw;
    const int32_t e = this->Locator.Locate(local, uvw);
    if (e < 0)
    {
      return false;
    }
    v = cq::EvalScalar(this->Intake.GetField().data() + 10 * static_cast<int64_t>(e), uvw);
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
  std::printf("%-13s reference %dx%d (point location + Newton inversion): %.2f s\n", c.Name.c_str(),
    c.NX, c.NY, Seconds(t0));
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
    r.SamplesPerSecond = double(c.NX) * c.NY / t.Median;
    r.RaysPerSecond = c.NY / t.Median;
    vtkPointData* pd = cutter->GetOutput()->GetPointData();
    CompareCut(truth, ref, pd->GetArray(c.Array.c_str()), pd->GetArray("vtkValidPointMask"), r);
    AddRow(r);
  }

  // vtkProbeFilter with vtkStaticCellLocator on the same points.
  {
    Row r = CutRow(c, "vtkProbeFilter", "vtkStaticCellLocator", true);
    vtkNew<vtkImageData> grid;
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
    vtkNew<vtkStaticCellLocator> locator;
    vtkNew<vtkProbeFilter> probe;
    probe->SetInputData(samples);
    probe->SetSourceData(c.Grid);
    probe->SetCellLocatorPrototype(locator);
    const Timing t = TimeUpdates(probe, opt.Runs);
    StoreTiming(t, r);
    r.SamplesPerSecond = double(c.NX) * c.NY / t.Median;
    vtkPointData* pd = probe->GetOutput()->GetPointData();
    CompareCut(truth, ref, pd->GetArray(c.Array.c_str()), pd->GetArray("vtkValidPointMask"), r);
    AddRow(r);
  }

  // vtkCutter (linearised cells): error at its own output vertices; a vertex
  // outside the true curved mesh counts as a mask disagreement.
  {
    Row r = CutRow(c, "vtkCutter", "linearised", true);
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
    vtkNew<vtkCutter> cutter;
    cutter->SetInputData(c.Grid);
    cutter->SetCutFunction(plane);
    const Timing t = TimeUpdates(cutter, opt.Runs);
    StoreTiming(t, r);
    vtkPolyData* out = cutter->GetOutput();
    vtkDataArray* v = out->GetPointData()->GetArray(c.Array.c_str());
    r.SamplesPerSecond = out->GetNumberOfPoints() / t.Median;
    r.W = static_cast<int>(out->GetNumberOfPoints());
    r.H = 1;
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
    r.Note = "W = output vertices; mask = vertices outside the curved mesh";
    AddRow(r);
  }
}

//------------------------------------------------------------------------------
// Image scenes: our settings and the peers
//------------------------------------------------------------------------------
/// Our settings swept on a scene (multipliers of the default step diagonal / 500).
struct Sweep
{
  bool OneThread = false;
  std::vector<double> Tolerances; // FieldTolerance = IntegrationTolerance
  std::vector<int> Tessellations; // PAPER at the default step
  std::vector<double> PaperSteps; // PAPER N=20
  std::vector<double> SampledSteps;
  std::vector<double> IntTolerances; // IntegrationTolerance alone, the default FieldTolerance
};

void RunImageScene(
  const Options& opt, const Scene& s, const Sweep& sweep, const std::string& seriesKey)
{
  Row all = ImageRow(s, "all", "", false, 2);
  if (OutOfTime(opt, all))
  {
    return;
  }
  const Image ref = Reference(s, s.EW, s.EH);
  SaveImage(opt, ref, s.Name + "-reference");
  if (ref.RGBA.empty())
  {
    all.Failed = true;
    Rows.push_back(all);
    return;
  }
  const double d = s.Diagonal() / 500; // the filters' default step
  OursImage(opt, s, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 2);

  // The peers before our sweep, so a spent time budget cuts our sweep first.
  Row probeRow = PeerRow(s, "vtkProbeFilter march", "step " + Fmt(d));
  if (seriesKey.empty() || !OverBudget(opt, probeRow, seriesKey + "probe"))
  {
    const auto t0 = Clock::now();
    PeerProbeMarch(opt, s, ref, d);
    if (!seriesKey.empty())
    {
      PeerCost[seriesKey + "probe"] = { Seconds(t0), double(s.Grid->GetNumberOfCells()) };
    }
  }
  PeerMapperRow(opt, s, ref, MapperPeer::Tessellator, seriesKey);
  PeerMapperRow(opt, s, ref, MapperPeer::Triangle, seriesKey);
  PeerMapperRow(opt, s, ref, MapperPeer::Projected, seriesKey);
  PeerMapperRow(opt, s, ref, MapperPeer::Resample, seriesKey);

  if (sweep.OneThread)
  {
    OursImage(opt, s, ref, "ours EXACT", DefaultSetting(), CasterSettings(), 1);
  }
  for (double tol : sweep.Tolerances)
  {
    CasterSettings cs;
    cs.FieldTol = cs.IntTol = tol;
    OursImage(opt, s, ref, "ours EXACT", "tolerance " + Fmt(tol), cs, 2);
  }
  for (double tol : sweep.IntTolerances)
  {
    CasterSettings cs;
    cs.IntTol = tol;
    OursImage(opt, s, ref, "ours EXACT",
      "integration " + Fmt(tol) + ", field " + ShortSci(cs.FieldTol), cs, 2);
  }
  for (int n : sweep.Tessellations)
  {
    CasterSettings cs;
    cs.Method = vtkCurvedQuadraticRayCaster::PAPER;
    cs.N = n;
    OursImage(opt, s, ref, "ours PAPER", "N=" + std::to_string(n) + " step diag/500", cs, 2);
  }
  for (double k : sweep.PaperSteps)
  {
    CasterSettings cs;
    cs.Method = vtkCurvedQuadraticRayCaster::PAPER;
    cs.Step = k * d;
    OursImage(opt, s, ref, "ours PAPER", "N=20 step diag/" + Fmt(500 / k), cs, 2);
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
/// threads); its 1024 x 1024 point is the scale series' first row.
void RunPixelSeries(const Options& opt)
{
  const std::vector<int> sizes =
    opt.Smoke ? std::vector<int>{ 16, 32 } : std::vector<int>{ 128, 256, 512 };
  for (int n : sizes)
  {
    Scene s = PaperScene("pixels", vtkCurvedQuadraticPaperSource::TWISTED_CUBES, 4, n, n,
      std::min(n, 256), std::min(n, 256));
    const Row r = ImageRow(s, "ours EXACT", DefaultSetting(), false, 2);
    if (OutOfTime(opt, r))
    {
      return;
    }
    const Image ref = Reference(s, s.EW, s.EH);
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

struct Fit
{
  std::string What;
  double Exponent = NaN;
  std::string Points;
};

std::vector<Fit> Fits()
{
  std::vector<Fit> fits;
  auto series = [&](const std::vector<std::string>& prefixes, const std::string& method,
                  bool byPixels, const std::string& what)
  {
    std::vector<double> x, y;
    Fit f;
    f.What = what;
    for (const Row& r : Rows)
    {
      const bool scene = std::any_of(prefixes.begin(), prefixes.end(),
        [&](const std::string& p) { return r.Scene.compare(0, p.size(), p) == 0; });
      if (scene && r.Method == method && r.Threads == 2 && r.Kind == "image" &&
        !std::isnan(r.Median) && (method != "ours EXACT" || r.Setting == DefaultSetting()))
      {
        x.push_back(byPixels ? double(r.W) * r.H : double(r.Elements));
        y.push_back(r.Median);
        f.Points += (f.Points.empty() ? "" : ", ") +
          (byPixels ? Size(r.W, r.H) : std::to_string(r.Elements)) + ": " + Fmt(r.Median) + " s";
      }
    }
    f.Exponent = Slope(x, y);
    if (x.size() >= 2)
    {
      fits.push_back(f);
    }
  };
  series({ "scale" }, "ours EXACT", false, "ours EXACT, time vs elements (fixed image size)");
  for (const char* peer :
    { "vtkProbeFilter march", "Tessellator+UGVolumeRayCast", "TriangleFilter+UGVolumeRayCast",
      "Tessellator+ProjectedTetra", "ResampleToImage+FixedPoint" })
  {
    series({ "scale" }, peer, false, std::string(peer) + ", time vs elements (fixed image size)");
  }
  series(
    { "pixels", "scale-320" }, "ours EXACT", true, "ours EXACT, time vs pixels (320 elements)");
  return fits;
}

std::string Trim(const std::string& s)
{
  const size_t a = s.find_first_not_of(" \t");
  const size_t b = s.find_last_not_of(" \t\n");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

std::string Machine(const std::string& loadStart)
{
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
      model += " at " + Trim(line.substr(line.find(':') + 1)) + " MHz";
      break;
    }
  }
  std::ifstream la("/proc/loadavg");
  std::string loadEnd;
  std::getline(la, loadEnd);
  loadEnd = loadEnd.substr(0, loadEnd.find(' ', loadEnd.find(' ', loadEnd.find(' ') + 1) + 1));
  char date[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::ostringstream os;
  os << "Machine: " << model << ", " << std::thread::hardware_concurrency()
     << " logical cores; VTK " << vtkVersion::GetVTKVersion() << ", vtkSMPTools backend "
     << vtkSMPTools::GetBackend() << ". Finished " << date << ". Load average (1, 5, 15 min) at "
     << "the start: " << loadStart << "; at the end: " << Trim(loadEnd)
     << " (the machine was shared).";
  return os.str();
}

bool WriteCsv(const std::string& path)
{
  std::ofstream f(path);
  if (!f)
  {
    std::fprintf(stderr, "cqbench: cannot write %s\n", path.c_str());
    return false;
  }
  f << "scene,kind,method,peer,setting,threads,width,height,elements,first_s,median_s,runs,"
       "peak_mb,accel_bytes_per_element,rays_per_s,samples_per_s,err_max,err_rms,mask_errors,"
       "error_measured_on,status,note\n";
  for (const Row& r : Rows)
  {
    auto num = [](double v) { return std::isnan(v) ? std::string() : Fmt(v, "%.6g"); };
    f << r.Scene << ',' << r.Kind << ',' << r.Method << ',' << (r.Peer ? 1 : 0) << ",\""
      << r.Setting << "\"," << r.Threads << ',' << r.W << ',' << r.H << ',' << r.Elements << ','
      << num(r.First) << ',' << num(r.Median) << ',' << r.Runs << ',' << num(r.PeakMB) << ','
      << num(r.AccelBytesPerElement) << ',' << num(r.RaysPerSecond) << ','
      << num(r.SamplesPerSecond) << ',' << num(r.ErrMax) << ',' << num(r.ErrRms) << ','
      << (r.MaskErrors < 0 ? "" : std::to_string(r.MaskErrors)) << ",\"" << r.ErrorSize << "\","
      << (r.Skipped     ? "skipped"
             : r.Failed ? "failed"
                        : "ok")
      << ",\"" << r.Note << "\"\n";
  }
  return static_cast<bool>(f);
}

const Row* Find(const std::string& scene, const std::string& method, int threads = 2)
{
  for (const Row& r : Rows)
  {
    if (r.Scene == scene && r.Method == method && r.Threads == threads &&
      (r.Kind != "image" || method != "ours EXACT" || r.Setting == DefaultSetting()) && !r.Skipped)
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
  return value <= target ? "met" : "NOT met, " + Fmt(value / target, "%.3g") + "x the target";
}

void WriteMarkdown(const std::string& path, const std::string& machine,
  const std::vector<std::string>& plots, const std::string& plotDir)
{
  std::ofstream f(path);
  f << "# Benchmark: error against run time\n\n"
    << "Written by `" << CommandLine
    << "` (Testing/Benchmark/cqbench.cxx), all rows from one run of one executable.\n\n"
    << machine << "\n\n";
  for (const std::string& p : plots)
  {
    f << "![" << p << "](" << plotDir << "/" << p << ")\n\n";
  }
  f << "## Targets of ../shared/DESIGN.md\n\n| target | measured | verdict |\n|---|---|---|\n";
  auto target = [&](const std::string& what, const Row* r, double tTarget, double eTarget)
  {
    if (!r)
    {
      f << "| " << what << " | not run | - |\n";
      return;
    }
    f << "| " << what << ", " << Size(r->W, r->H) << ": time <= " << Fmt(tTarget) << " s | "
      << Fmt(r->Median, "%.4g") << " s | " << Verdict(r->Median, tTarget) << " |\n";
    if (eTarget > 0)
    {
      f << "| " << what << ", " << Size(r->W, r->H) << ": "
        << (r->Kind == "cut" ? "max relative error" : "RGBA max error") << " <= " << Fmt(eTarget)
        << " | " << Fmt(r->ErrMax) << " | " << Verdict(r->ErrMax, eTarget) << " |\n";
    }
  };
  target("Figure 7", Find("figure7", "ours EXACT"), 0.05, 1e-3);
  target("Figure 8", Find("figure8", "ours EXACT"), 0.5, 1e-3);
  target("twisted-mesh cut", Find("twisted-cut", "ours EXACT"), 0.02, 1e-10);
  const Row* big = nullptr;
  for (const Row& r : Rows)
  {
    if (r.Scene.compare(0, 5, "scale") == 0 && r.Method == "ours EXACT" &&
      (!big || r.Elements > big->Elements))
    {
      big = &r;
    }
  }
  if (big)
  {
    target("largest twisted mesh (" + std::to_string(big->Elements) + " elements)", big, 10, 0);
    f << "| acceleration memory <= 600 B/element | " << Fmt(big->AccelBytesPerElement, "%.0f")
      << " B/element | " << Verdict(big->AccelBytesPerElement, 600) << " |\n";
  }
  f << "\n## Cost growth (least-squares slope of log time)\n\n| series | exponent | points |\n"
       "|---|---|---|\n";
  for (const Fit& fit : Fits())
  {
    f << "| " << fit.What << " | " << Fmt(fit.Exponent, "%.2f") << " | " << fit.Points << " |\n";
  }
  f << "\n## Every row\n\n"
    << "Times are medians of the timed runs after one cold run (`first` includes the mesh "
       "intake and BVH, or the peer's tessellation / resampling / locator build). `peak MB`: "
       "the peak resident memory during the row (cold run included) above what the process "
       "held before it. Image error: max and RMS of |RGBA - reference| over pixels and "
       "channels, premultiplied, against our EXACT path at 1e-11 with no early termination, on "
       "the size in `error on`. Cut error: max and RMS of |value - exact| / range over samples "
       "inside both, `mask` = samples whose inside flag disagrees with exact point location.\n\n"
    << "| scene | method | setting | thr | size | elements | first s | median s | runs | peak "
       "MB | accel B/el | rays/s | samples/s | err max | err rms | mask | error on | note |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : Rows)
  {
    f << "| " << r.Scene << " | " << r.Method << (r.Peer ? " (peer)" : "") << " | " << r.Setting
      << " | " << r.Threads << " | " << Size(r.W, r.H) << " | " << r.Elements << " | "
      << Fmt(r.First) << " | " << Fmt(r.Median, "%.4g") << " | " << r.Runs << " | " << Fmt(r.PeakMB)
      << " | " << Fmt(r.AccelBytesPerElement, "%.0f") << " | " << Fmt(r.RaysPerSecond) << " | "
      << Fmt(r.SamplesPerSecond) << " | " << Fmt(r.ErrMax) << " | " << Fmt(r.ErrRms) << " | "
      << (r.MaskErrors < 0 ? "-" : std::to_string(r.MaskErrors)) << " | " << r.ErrorSize << " | "
      << (r.Failed && !r.Skipped ? "FAILED " : "") << r.Note << " |\n";
  }
}

/// Error against time (log-log) for one scene: a point series per method,
/// and the Pareto front (no other row both faster and more accurate).
bool Plot(const std::string& scene, const std::string& path, const std::string& title, bool rms)
{
  std::map<std::string, std::vector<const Row*>> byMethod;
  std::vector<const Row*> all;
  for (const Row& r : Rows)
  {
    if (r.Scene == scene && !std::isnan(r.Median) && !std::isnan(r.ErrMax) && !r.Skipped)
    {
      byMethod[r.Method + (r.Threads == 1 ? " (1 thread)" : "")].push_back(&r);
      all.push_back(&r);
    }
  }
  if (all.empty())
  {
    return false;
  }
  // Errors of 0 (exact to the last bit) sit at the plot's floor.
  const double floor = 1e-17;
  auto err = [&](const Row* r) { return std::max(rms ? r->ErrRms : r->ErrMax, floor); };
  vtkNew<vtkContextView> view;
  view->GetRenderWindow()->SetOffScreenRendering(1);
  view->GetRenderWindow()->SetSize(1000, 700);
  view->GetRenderer()->SetBackground(1, 1, 1);
  vtkNew<vtkChartXY> chart;
  view->GetScene()->AddItem(chart);
  chart->SetTitle(title.c_str());
  chart->GetTitleProperties()->SetFontSize(18);
  chart->SetShowLegend(true);
  // Bottom left: slow, inaccurate rows (the peers) sit top right.
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::LEFT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::BOTTOM);
  chart->GetLegend()->GetLabelProperties()->SetFontSize(13);
  vtkAxis* x = chart->GetAxis(vtkAxis::BOTTOM);
  vtkAxis* y = chart->GetAxis(vtkAxis::LEFT);
  x->SetTitle(
    all.front()->Kind == "cut" ? "median wall time per cut (s)" : "median wall time per image (s)");
  y->SetTitle(rms ? "RMS error against the converged reference"
                  : "max error against the converged reference");
  x->SetLogScale(true);
  y->SetLogScale(true);
  // Fixed ranges with a margin, so points at the extremes are not clipped.
  double t0 = HUGE_VAL, t1 = 0, e0 = HUGE_VAL, e1 = 0;
  for (const Row* r : all)
  {
    t0 = std::min(t0, r->Median);
    t1 = std::max(t1, r->Median);
    e0 = std::min(e0, err(r));
    e1 = std::max(e1, err(r));
  }
  x->SetBehavior(vtkAxis::FIXED);
  y->SetBehavior(vtkAxis::FIXED);
  x->SetUnscaledRange(t0 / 2, t1 * 2);
  y->SetUnscaledRange(e0 / 5, e1 * 5);
  x->GetTitleProperties()->SetFontSize(15);
  y->GetTitleProperties()->SetFontSize(15);
  static const unsigned char colors[][3] = { { 31, 119, 180 }, { 255, 127, 14 }, { 44, 160, 44 },
    { 214, 39, 40 }, { 148, 103, 189 }, { 140, 86, 75 }, { 227, 119, 194 }, { 127, 127, 127 },
    { 188, 189, 34 }, { 23, 190, 207 } };
  std::vector<vtkSmartPointer<vtkTable>> tables;
  auto table = [&](const std::vector<const Row*>& rows)
  {
    auto t = vtkSmartPointer<vtkTable>::New();
    vtkNew<vtkDoubleArray> tx, ty;
    tx->SetName("time");
    ty->SetName("error");
    for (const Row* r : rows)
    {
      tx->InsertNextValue(r->Median);
      ty->InsertNextValue(err(r));
    }
    t->AddColumn(tx);
    t->AddColumn(ty);
    tables.push_back(t);
    return t;
  };
  int k = 0;
  for (const auto& m : byMethod)
  {
    vtkPlot* p = chart->AddPlot(vtkChart::POINTS);
    p->SetInputData(table(m.second), 0, 1);
    const unsigned char* c = colors[k % 10];
    p->SetColor(c[0], c[1], c[2], 255);
    p->SetWidth(1);
    p->SetLabel(m.first.c_str());
    vtkPlotPoints::SafeDownCast(p)->SetMarkerSize(12);
    vtkPlotPoints::SafeDownCast(p)->SetMarkerStyle(
      k < 5 ? vtkPlotPoints::CIRCLE : vtkPlotPoints::DIAMOND);
    ++k;
  }
  std::sort(
    all.begin(), all.end(), [](const Row* a, const Row* b) { return a->Median < b->Median; });
  std::vector<const Row*> front;
  double best = HUGE_VAL;
  for (const Row* r : all)
  {
    if (err(r) < best)
    {
      front.push_back(r);
      best = err(r);
    }
  }
  vtkPlot* line = chart->AddPlot(vtkChart::LINE);
  line->SetInputData(table(front), 0, 1);
  line->SetColor(0, 0, 0, 255);
  line->SetWidth(1.5);
  line->GetPen()->SetLineType(vtkPen::DASH_LINE);
  line->SetLabel("Pareto front");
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

/// The plots of the report into `dir`; returns the files written.
std::vector<std::string> DrawPlots(const std::string& dir)
{
  struct Figure
  {
    const char* Scene;
    const char* File;
    bool Rms;
  };
  const Figure figures[] = { { "figure8", "error-vs-time.png", false },
    { "figure8", "error-vs-time-figure8-rms.png", true },
    { "figure7", "error-vs-time-figure7.png", false },
    { "twisted-cut", "error-vs-time-twisted-cut.png", false },
    { "kiefer", "error-vs-time-kiefer.png", false } };
  std::vector<std::string> plots;
  for (const Figure& p : figures)
  {
    const std::string title =
      std::string(p.Scene) + (p.Rms ? ": RMS" : ": max") + " error against time (log-log)";
    if (Plot(p.Scene, dir + "/" + p.File, title, p.Rms))
    {
      plots.push_back(p.File);
    }
  }
  return plots;
}

/// Rows back from a results.csv of WriteCsv (for --replot).
bool ReadCsv(const std::string& path)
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
    if (v.size() < 22)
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
    r.RaysPerSecond = num(v[14]);
    r.SamplesPerSecond = num(v[15]);
    r.ErrMax = num(v[16]);
    r.ErrRms = num(v[17]);
    r.MaskErrors = v[18].empty() ? -1 : std::atoll(v[18].c_str());
    r.ErrorSize = v[19];
    r.Skipped = v[20] == "skipped";
    r.Failed = v[20] == "failed";
    r.Note = v[21];
    Rows.push_back(r);
  }
  return true;
}

int Usage(const char* msg)
{
  std::fprintf(stderr,
    "cqbench: %s\nusage: cqbench [--smoke | --full] [--out DIR] [--report FILE] "
    "[--only figure7,figure8,figure12,twisted-cut,scale,pixels,kiefer,ball] "
    "[--peer-budget SECONDS] [--time-budget MINUTES] [--images DIR] [--replot CSV]\n",
    msg);
  return 2;
}
} // namespace

int main(int argc, char** argv)
{
  Options opt;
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
      opt.Smoke = false;
    }
    else if (a == "--out")
    {
      opt.Out = value();
    }
    else if (a == "--replot")
    {
      opt.Replot = value();
    }
    else if (a == "--images")
    {
      opt.Images = value();
    }
    else if (a == "--report")
    {
      opt.Report = value();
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
  if (!opt.Out.empty())
  {
    // Before the run, not after it: a missing directory lost a whole run's CSV.
    std::error_code ec;
    std::filesystem::create_directories(opt.Out, ec);
    if (ec)
    {
      std::fprintf(stderr, "cqbench: cannot create the --out directory '%s': %s\n", opt.Out.c_str(),
        ec.message().c_str());
      return 1;
    }
  }
  if (!opt.Replot.empty())
  {
    if (opt.Out.empty() || !ReadCsv(opt.Replot))
    {
      return Usage("--replot needs a results.csv written by cqbench and --out DIR");
    }
    std::printf("wrote %zu plots to %s\n", DrawPlots(opt.Out).size(), opt.Out.c_str());
    return 0;
  }
  if (opt.Smoke)
  {
    opt.Runs = 1;
  }
  std::string loadStart;
  {
    std::ifstream la("/proc/loadavg");
    std::getline(la, loadStart);
    // The 1, 5 and 15 minute averages.
    loadStart =
      loadStart.substr(0, loadStart.find(' ', loadStart.find(' ', loadStart.find(' ') + 1) + 1));
  }
  const bool sm = opt.Smoke;
  using PS = vtkCurvedQuadraticPaperSource;

  // Most important first: a spent time budget (--time-budget) skips the tail.
  Sweep full, medium, shortSweep, minimal;
  full.OneThread = medium.OneThread = true;
  if (sm)
  {
    full = { true, { 1e-3 }, { 2, 20 }, { 2 }, { 1 }, { 1e-3 } };
    medium = full;
  }
  else
  {
    // IntegrationTolerance alone: 1e-5 was the default until 2026-12-17.
    full = { true, { 1e-3, 1e-5, 1e-9 }, { 2, 4, 8, 20, 40 }, { 4, 2, 0.5 }, { 4, 2, 1, 0.5 },
      { 1e-5, 1e-3 } };
    medium = { true, { 1e-3, 1e-9 }, { 2, 8, 20, 40 }, { 2 }, { 4, 1 }, { 1e-5, 1e-3 } };
  }
  shortSweep.Tessellations = { 20 };
  shortSweep.SampledSteps = { 1 };
  const int cx = sm ? 40 : 652, cy = sm ? 38 : 621;
  if (opt.Want("twisted-cut"))
  {
    CutScene c{ "twisted-cut", PaperMesh(PS::TWISTED_CUBES, 4), "f", { -0.75, -0.75, 0.1 },
      { 0.75, -0.75, 0.1 }, { -0.75, 0.75, 0.1 }, cx, cy };
    RunCut(opt, c);
  }
  if (opt.Want("figure7"))
  {
    const int w = sm ? 40 : 487, h = sm ? 39 : 473;
    RunImageScene(opt, PaperScene("figure7", PS::FIGURE7_TETRAHEDRON, 1, w, h, w, h), full, "");
  }
  if (opt.Want("figure8"))
  {
    const int w = sm ? 40 : 766, h = sm ? 37 : 717;
    RunImageScene(opt, PaperScene("figure8", PS::TWISTED_CUBES, 4, w, h, w, h), medium, "");
  }
  if (opt.Want("scale"))
  {
    const int n = sm ? 32 : 1024, e = sm ? 32 : 256;
    for (int res : sm ? std::vector<int>{ 1, 2 } : std::vector<int>{ 4, 8, 16, 32, 64 })
    {
      Scene s = PaperScene("scale", PS::TWISTED_CUBES, res, n, n, e, e);
      s.Name = "scale-" + std::to_string(s.Grid->GetNumberOfCells());
      RunImageScene(opt, s, minimal, "scale");
    }
  }
  if (opt.Want("pixels"))
  {
    RunPixelSeries(opt);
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
  const std::string data = CQ_DATA_DIR;
  if (opt.Want("ball"))
  {
    Scene s;
    const int w = sm ? 40 : 512, e = sm ? 40 : 256;
    if (FileScene("ball", data + "/ball.2.vtu", "U", false, w, w, e, e, s))
    {
      RunImageScene(opt, s, shortSweep, "");
    }
  }
  if (opt.Want("kiefer") && !sm)
  {
    Scene s;
    if (FileScene("kiefer", data + "/fea_kiefer_dataset.vtu", "Equivalent (von-Mises) Stress (psi)",
          true, 512, 512, 256, 256, s))
    {
      RunImageScene(opt, s, shortSweep, "");
    }
  }

  bool ok = !Rows.empty();
  for (const Row& r : Rows)
  {
    if (r.Skipped)
    {
      continue;
    }
    if (r.Failed || std::isnan(r.ErrMax) || std::isnan(r.ErrRms) || std::isnan(r.Median))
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
  if (!opt.Out.empty())
  {
    const bool csv = WriteCsv(opt.Out + "/results.csv");
    const std::vector<std::string> plots = DrawPlots(opt.Out);
    WriteMarkdown(opt.Report.empty() ? opt.Out + "/BENCHMARKS.md" : opt.Report, Machine(loadStart),
      plots, opt.Out);
    std::printf("wrote %s, %zu plots and the report\n",
      csv ? (opt.Out + "/results.csv").c_str() : "no CSV (see above)", plots.size());
    ok = ok && csv;
  }
  return ok ? 0 : 1;
}
