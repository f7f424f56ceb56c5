// SPDX-License-Identifier: BSD-3-Clause
// cqrender: render or cut a mesh of curved quadratic tetrahedra from the
// command line. With no input file it renders the built-in default scene, the
// paper's Figure 8 (320 twisted curved tetrahedra), to out/default.png.
// `cqrender --help` lists the options.
#include "cqExampleUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkCommand.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkIdList.h"
#include "vtkImageData.h"
#include "vtkLogger.h"
#include "vtkMath.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkOutputWindow.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkUnstructuredGridReader.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLImageDataWriter.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

namespace
{
const char* kUsage = R"(usage: cqrender [options] [mesh.vtu | mesh.vtk]

Renders a mesh of curved quadratic tetrahedra (VTK_QUADRATIC_TETRA, 10-point
VTK_LAGRANGE_TETRAHEDRON / VTK_BEZIER_TETRAHEDRON, VTK_TETRA) exactly, or
cuts it with a plane. Without a file: the paper's Figure 8 twisted mesh.

input
  --array NAME           point array to render (default: the active scalars)
  --cell-array NAME      cell array to render (a constant per element)
  --component K          component K of a vector array (default: magnitude)
  --skip-unsupported     leave out unsupported 3D cells instead of failing
  --skip-invalid         leave out inverted elements instead of failing
camera (default: the whole mesh in view from +z, 30 degree perspective)
  --azimuth DEG --elevation DEG --zoom F
  --position X,Y,Z --focal X,Y,Z --view-up X,Y,Z
  --parallel             parallel projection
transfer function
  --tf ramp|peaks|paper  ramp: opacity 0 -> --opacity over the range (default
                         for files); peaks: narrow peaks at --peaks values of
                         --width; paper: the paper's peaks (default scene)
  --peaks V1,V2,...      peak values (default: 5 evenly over the range)
  --width W              peak half width (default: 1% of the range)
  --opacity A            peak / ramp-top opacity (default 0.8 / 0.5)
  --range LO,HI          field range of the colour map (default: data range)
  --unit-distance U      opacity unit distance (default: diagonal / 20)
image and accuracy
  --size WxH             image size (default 766x717)
  --method exact|paper|sampled   (default exact)
  --tessellation N       paper method: N x N triangles per face (default {tessellation})
  --step D               paper/sampled: sample distance (default diagonal/500)
  --field-tol T          exact: field accuracy relative to the range ({field-tol})
  --integration-tol T    exact: integral tolerance per ray ({integration-tol})
  --threads N            worker threads (default: all cores)
output
  --output FILE.png      image (default out/default.png or out/<mesh>.png)
  --vti FILE.vti         also write the image data (RGBA, Colors)
  --cut OX,OY,OZ,P1X,P1Y,P1Z,P2X,P2Y,P2Z   cut instead of render: the plane
                         rectangle (vtkPlaneSource convention); writes a
                         colour-mapped PNG (--output) and .vti (--vti)
  --resolution NXxNY     cut samples (default 512x512)
  --quiet                no progress bar
  --help                 this text
)";

struct Options
{
  std::string Input, Array, CellArray, Output, Vti, Tf, Cut;
  int Component = -1;
  bool SkipUnsupported = false, SkipInvalid = false, Parallel = false, Quiet = false;
  double Azimuth = 0, Elevation = 0, Zoom = 1;
  std::vector<double> Position, Focal, ViewUp, Peaks, Range;
  double Width = -1, Opacity = -1, UnitDistance = -1;
  int W = 766, H = 717, NX = 512, NY = 512;
  std::string Method = "exact";
  int Tessellation, Threads = 0;
  double Step = 0, FieldTol, IntegrationTol;

  Options()
  {
    // The filter's own defaults, so the options and --help cannot drift from them.
    vtkNew<vtkCurvedQuadraticRayCaster> defaults;
    this->Tessellation = defaults->GetTessellationLevel();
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
  fill("{field-tol}", o.FieldTol);
  fill("{integration-tol}", o.IntegrationTol);
  return u;
}

[[noreturn]] void Fail(const std::string& msg)
{
  std::fprintf(stderr, "cqrender: error: %s\n", msg.c_str());
  std::exit(1);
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

Options Parse(int argc, char** argv)
{
  Options o;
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
      std::fputs(Usage(o).c_str(), stdout);
      std::exit(0);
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
      o.Tessellation = ParseInt(value(), "--tessellation", 1, 1000);
    else if (a == "--step")
      o.Step = ParseNumber(value(), "--step");
    else if (a == "--field-tol")
      o.FieldTol = ParseNumber(value(), "--field-tol");
    else if (a == "--integration-tol")
      o.IntegrationTol = ParseNumber(value(), "--integration-tol");
    else if (a == "--threads")
      o.Threads = ParseInt(value(), "--threads", 1, 4096);
    else if (a == "--output")
      o.Output = value();
    else if (a == "--vti")
      o.Vti = value();
    else if (a == "--cut")
      o.Cut = value();
    else if (a == "--resolution")
      ParseSize(value(), o.NX, o.NY, "--resolution");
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

/// Turns VTK error events into one line and remembers them.
class ErrorCatcher : public vtkCommand
{
public:
  static ErrorCatcher* New() { return new ErrorCatcher; }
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
    if (event == vtkCommand::ErrorEvent)
    {
      this->Message = text;
    }
    else if (!this->Quiet)
    {
      std::fprintf(stderr, "cqrender: warning: %s\n", text.c_str());
    }
  }
  std::string Message;
  bool Quiet = false;
};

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
    if (p >= 1.0)
    {
      std::fputc('\n', stderr);
    }
  }
  std::chrono::steady_clock::time_point Start = std::chrono::steady_clock::now();
  bool Shown = false;
  int Last = -1;
  std::string What;
};

bool EndsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() &&
    s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

vtkSmartPointer<vtkUnstructuredGrid> ReadMesh(const std::string& path)
{
  if (!std::ifstream(path).good())
  {
    Fail("cannot open '" + path + "'");
  }
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  vtkNew<ErrorCatcher> catcher;
  if (EndsWith(path, ".vtu"))
  {
    vtkNew<vtkXMLUnstructuredGridReader> r;
    r->AddObserver(vtkCommand::ErrorEvent, catcher);
    r->SetFileName(path.c_str());
    r->Update();
    grid = r->GetOutput();
  }
  else if (EndsWith(path, ".vtk"))
  {
    vtkNew<vtkUnstructuredGridReader> r;
    r->AddObserver(vtkCommand::ErrorEvent, catcher);
    r->SetFileName(path.c_str());
    r->Update();
    grid = r->GetOutput();
  }
  else
  {
    Fail("'" + path + "' is neither a .vtu nor a legacy .vtk file");
  }
  if (!catcher->Message.empty() || !grid || grid->GetNumberOfPoints() == 0)
  {
    Fail("cannot read an unstructured grid from '" + path + "'" +
      (catcher->Message.empty() ? "" : ": " + catcher->Message));
  }
  return grid;
}

/// The scalar range of the chosen array (magnitude or component).
void ArrayRange(vtkDataArray* a, int component, double range[2])
{
  a->GetRange(range, a->GetNumberOfComponents() == 1 ? 0 : (component < 0 ? -1 : component));
  if (!(range[1] > range[0]))
  {
    // A constant field (one material id, say) sits in the middle of the map.
    const double w = std::max(1.0, std::abs(range[0]));
    range[0] -= 0.5 * w;
    range[1] += 0.5 * w;
  }
}

/// Writes `png` (its active scalars) as PNG and, if `vti` is not empty, `data`
/// as .vti; any failure is the tool's one-line error.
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

/// The bounds of the points the cells use: an unused point far away (FE files
/// can keep the nodes of dropped elements) must not move the view or the unit
/// distance, as it does not move the ray caster's own default view.
void UsedPointBounds(vtkUnstructuredGrid* grid, double bounds[6])
{
  std::vector<char> used(static_cast<size_t>(grid->GetNumberOfPoints()), 0);
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
  {
    grid->GetCellPoints(c, ids);
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k)
    {
      const vtkIdType id = ids->GetId(k);
      if (id >= 0 && id < grid->GetNumberOfPoints())
      {
        used[id] = 1;
      }
    }
  }
  bounds[0] = bounds[2] = bounds[4] = 1e300;
  bounds[1] = bounds[3] = bounds[5] = -1e300;
  for (vtkIdType i = 0; i < grid->GetNumberOfPoints(); ++i)
  {
    double p[3];
    grid->GetPoint(i, p);
    if (!used[i] || !std::isfinite(p[0] + p[1] + p[2]))
    {
      continue;
    }
    for (int a = 0; a < 3; ++a)
    {
      bounds[2 * a] = std::min(bounds[2 * a], p[a]);
      bounds[2 * a + 1] = std::max(bounds[2 * a + 1], p[a]);
    }
  }
  if (bounds[0] > bounds[1])
  {
    grid->GetBounds(bounds); // no used finite point: the intake will say why
  }
}

std::string Basename(const std::string& path)
{
  std::string b = path.substr(path.find_last_of('/') + 1);
  return b.substr(0, b.find_last_of('.'));
}
} // namespace

int Run(int argc, char** argv)
{
  // One line on stderr per failure: the objects cqrender watches hand their
  // messages to it (ErrorCatcher); VTK's own log of the others (readers'
  // arrays, writers, executives) would come first, with colour escapes and
  // an information dump, and say the same thing worse.
  vtkNew<QuietOutputWindow> quiet;
  vtkOutputWindow::SetInstance(quiet);
  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
  const Options o = Parse(argc, argv);
  // libpng refuses wider or taller images (its user limit), after the work.
  constexpr int kPngMax = 1000000;
  const int pw = o.Cut.empty() ? o.W : o.NX, ph = o.Cut.empty() ? o.H : o.NY;
  if (pw > kPngMax || ph > kPngMax)
  {
    Fail("a PNG image is at most " + std::to_string(kPngMax) + " pixels a side (libpng's limit); " +
      std::to_string(pw) + " x " + std::to_string(ph) + " was asked for");
  }
  if (o.Threads > 0)
  {
    vtkSMPTools::Initialize(o.Threads);
  }
  const bool defaultScene = o.Input.empty();
  vtkSmartPointer<vtkUnstructuredGrid> grid;
  if (defaultScene)
  {
    vtkNew<vtkCurvedQuadraticPaperSource> src;
    src->SetSceneToTwistedCubes();
    src->Update();
    grid = src->GetOutput();
  }
  else
  {
    grid = ReadMesh(o.Input);
  }
  const std::string output = !o.Output.empty()
    ? o.Output
    : (defaultScene ? "out/default.png" : "out/" + Basename(o.Input) + ".png");

  // The array to show.
  vtkDataArray* array = nullptr;
  bool cellData = false;
  if (!o.CellArray.empty())
  {
    array = grid->GetCellData()->GetArray(o.CellArray.c_str());
    cellData = true;
    if (!array)
    {
      Fail("no numeric cell array '" + o.CellArray + "' in the mesh");
    }
  }
  else if (!o.Array.empty())
  {
    array = grid->GetPointData()->GetArray(o.Array.c_str());
    if (!array)
    {
      Fail("no numeric point array '" + o.Array + "' in the mesh");
    }
  }
  else
  {
    array = grid->GetPointData()->GetScalars();
    if (!array && grid->GetPointData()->GetNumberOfArrays() > 0)
    {
      array = grid->GetPointData()->GetArray(0);
    }
    if (!array && grid->GetCellData()->GetNumberOfArrays() > 0)
    {
      array = grid->GetCellData()->GetArray(0);
      cellData = array != nullptr;
    }
    if (!array)
    {
      Fail("the mesh has no numeric point or cell array to show");
    }
  }
  if (o.Component >= array->GetNumberOfComponents())
  {
    Fail("array '" + std::string(array->GetName() ? array->GetName() : "") + "' has " +
      std::to_string(array->GetNumberOfComponents()) + " components");
  }
  double range[2];
  ArrayRange(array, o.Component, range);
  if (o.Range.size() == 2)
  {
    range[0] = o.Range[0];
    range[1] = o.Range[1];
  }
  double bounds[6];
  UsedPointBounds(grid, bounds);
  const double diag = std::sqrt((bounds[1] - bounds[0]) * (bounds[1] - bounds[0]) +
    (bounds[3] - bounds[2]) * (bounds[3] - bounds[2]) +
    (bounds[5] - bounds[4]) * (bounds[5] - bounds[4]));

  vtkNew<ErrorCatcher> catcher;
  catcher->Quiet = o.Quiet;
  vtkNew<ProgressBar> bar;

  if (!o.Cut.empty())
  {
    const std::vector<double> c = ParseList(o.Cut, 9, "--cut");
    vtkNew<vtkCurvedQuadraticCutter> cutter;
    cutter->AddObserver(vtkCommand::ErrorEvent, catcher);
    cutter->AddObserver(vtkCommand::WarningEvent, catcher);
    vtkNew<ErrorCatcher> executiveErrors;
    cutter->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, executiveErrors);
    cutter->SetInputData(grid);
    cutter->SetOrigin(c[0], c[1], c[2]);
    cutter->SetPoint1(c[3], c[4], c[5]);
    cutter->SetPoint2(c[6], c[7], c[8]);
    cutter->SetResolution(o.NX, o.NY);
    cutter->SetMethod(
      o.Method == "paper" ? vtkCurvedQuadraticCutter::PAPER : vtkCurvedQuadraticCutter::EXACT);
    cutter->SetTessellationLevel(o.Tessellation);
    cutter->SetSkipUnsupportedCells(o.SkipUnsupported);
    cutter->SetSkipInvalidCells(o.SkipInvalid);
    cutter->AddArrayName(array->GetName());
    cutter->Update();
    if (!catcher->Message.empty())
    {
      Fail(catcher->Message);
    }
    vtkImageData* cut = cutter->GetOutput();
    vtkSmartPointer<vtkImageData> png =
      cqexample::PaperColors(cut, array->GetName(), o.Component, range[0], range[1]);
    if (!png)
    {
      Fail("the cut has no array '" + std::string(array->GetName()) + "'");
    }
    WriteOutputs(png, cut, output, o.Vti);
    std::printf("cqrender: cut %d x %d of '%s' -> %s\n", o.NX, o.NY,
      array->GetName() ? array->GetName() : "", output.c_str());
    return 0;
  }

  // Transfer function.
  vtkNew<vtkVolumeProperty> property;
  const std::string tf = !o.Tf.empty() ? o.Tf : (defaultScene ? "paper" : "ramp");
  if (tf == "paper")
  {
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(defaultScene
        ? vtkCurvedQuadraticPaperSource::TWISTED_CUBES
        : vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON,
      property);
  }
  else
  {
    vtkNew<vtkColorTransferFunction> ctf;
    vtkCurvedQuadraticPaperSource::ConfigurePaperColorMap(ctf, range[0], range[1]);
    vtkNew<vtkPiecewiseFunction> pwf;
    const double span = range[1] - range[0];
    if (tf == "ramp")
    {
      pwf->AddPoint(range[0], 0.0);
      pwf->AddPoint(range[1], o.Opacity >= 0 ? o.Opacity : 0.5);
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
    }
    property->SetColor(ctf);
    property->SetScalarOpacity(pwf);
    property->SetScalarOpacityUnitDistance(o.UnitDistance > 0 ? o.UnitDistance : diag / 20);
  }
  if (o.UnitDistance > 0)
  {
    property->SetScalarOpacityUnitDistance(o.UnitDistance);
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

  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->AddObserver(vtkCommand::ErrorEvent, catcher);
  caster->AddObserver(vtkCommand::WarningEvent, catcher);
  // The executive's own "returned failure" message adds nothing to ours.
  vtkNew<ErrorCatcher> executiveErrors;
  caster->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, executiveErrors);
  if (!o.Quiet)
  {
    bar->What = "cqrender: rendering";
    caster->AddObserver(vtkCommand::ProgressEvent, bar);
  }
  caster->SetInputData(grid);
  caster->SetInputArrayToProcess(0, 0, 0,
    cellData ? vtkDataObject::FIELD_ASSOCIATION_CELLS : vtkDataObject::FIELD_ASSOCIATION_POINTS,
    array->GetName());
  if (o.Component >= 0)
  {
    caster->SetVectorMode(vtkCurvedQuadraticRayCaster::COMPONENT);
    caster->SetVectorComponent(o.Component);
  }
  caster->SetCamera(camera);
  caster->SetVolumeProperty(property);
  caster->SetImageSize(o.W, o.H);
  caster->SetMethod(o.Method == "paper" ? vtkCurvedQuadraticRayCaster::PAPER
      : o.Method == "sampled"           ? vtkCurvedQuadraticRayCaster::SAMPLED
                                        : vtkCurvedQuadraticRayCaster::EXACT);
  caster->SetTessellationLevel(o.Tessellation);
  caster->SetSampleDistance(o.Step);
  caster->SetFieldTolerance(o.FieldTol);
  caster->SetIntegrationTolerance(o.IntegrationTol);
  caster->SetSkipUnsupportedCells(o.SkipUnsupported);
  caster->SetSkipInvalidCells(o.SkipInvalid);
  const auto t0 = std::chrono::steady_clock::now();
  caster->Update();
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!catcher->Message.empty())
  {
    Fail(catcher->Message);
  }
  vtkImageData* image = caster->GetOutput();
  image->GetPointData()->SetActiveScalars("Colors");
  WriteOutputs(image, image, output, o.Vti);
  // How much of the image shows the volume (alpha above 1e-3): a quick check
  // that the view and the transfer function show something.
  vtkDataArray* rgba = image->GetPointData()->GetArray("RGBA");
  vtkIdType covered = 0;
  for (vtkIdType i = 0; i < rgba->GetNumberOfTuples(); ++i)
  {
    covered += rgba->GetComponent(i, 3) > 1e-3 ? 1 : 0;
  }
  std::printf("cqrender: %s, %d x %d, %s method, %.3f s, %.1f%% of pixels covered -> %s\n",
    defaultScene ? "default scene (paper Figure 8, 320 curved tetrahedra)" : o.Input.c_str(), o.W,
    o.H, o.Method.c_str(), dt, 100.0 * covered / std::max<vtkIdType>(1, rgba->GetNumberOfTuples()),
    output.c_str());
  return 0;
}

int main(int argc, char** argv)
{
  try
  {
    return Run(argc, argv);
  }
  catch (const std::bad_alloc&)
  {
    // A file whose header claims more points or cells than memory holds.
    Fail("out of memory (a corrupt file claiming too many points or cells, or too large a mesh "
         "or image for this machine)");
  }
}
