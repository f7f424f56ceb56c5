// SPDX-License-Identifier: BSD-3-Clause
// The README's comparison pictures: one second-order mesh drawn four ways by
// this module's exact filters, each beside the linearised picture of
// ParaView's usual pipeline, with the measured difference.
//   CompareLinearised MESH.vtu [--array NAME] [--component K] [--size WxH]
//                     [--out DIR] [--commit SHA]
// Writes DIR/{surface-edges,isosurface,volume,volume-lit,cut}.png (exact on
// the left, linearised on the right) and DIR/results.md (the measures).
// Bad arguments and unreadable input are one line on stderr and exit 1,
// before any window is opened; --help needs no display.
#include "cqExampleErrors.h"
#include "cqLegend.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkCellTypes.h"
#include "vtkColorTransferFunction.h"
#include "vtkContourFilter.h"
#include "vtkContourValues.h"
#include "vtkCutter.h"
#include "vtkDataSetSurfaceFilter.h"
#include "vtkDataSetTriangleFilter.h"
#include "vtkDoubleArray.h"
#include "vtkFloatArray.h"
#include "vtkImageAppend.h"
#include "vtkImageData.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkPolyDataMapper.h"
#include "vtkProbeFilter.h"
#include "vtkProjectedTetrahedraMapper.h"
#include "vtkProperty.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkTextProperty.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace
{
const char* const kProgram = "CompareLinearised";

const char* const kUsage =
  "usage: CompareLinearised MESH.vtu [--array NAME] [--component K] [--size WxH]\n"
  "                         [--out DIR] [--commit SHA]\n";

const char* const kHelp =
  "  Draws MESH.vtu (second-order tetrahedra) with this module's exact filters,\n"
  "  each picture beside the linearised one of ParaView's usual pipeline (same\n"
  "  camera, image size, colour map and material), and measures the difference:\n"
  "    surface-edges.png  ray caster SURFACE + edges | vtkDataSetSurfaceFilter\n"
  "                       (subdivision 1) + vtkPolyDataMapper, edges: depth, silhouette\n"
  "    isosurface.png     ISOSURFACE_BLEND at mid-range | vtkContourFilter: depth\n"
  "    volume.png         COMPOSITE_BLEND | vtkProjectedTetrahedraMapper: colour\n"
  "    volume-lit.png     the same with ShadeOn | the same (it does not shade)\n"
  "    cut.png            vtkCurvedQuadraticCutter | vtkCutter + vtkProbeFilter: field\n"
  "  and writes the measures to DIR/results.md. Needs an X display (xvfb-run).\n"
  "  --array NAME     point array (default S with --component 6: Mises stress)\n"
  "  --component K    its component K (default with --array: a vector's magnitude)\n"
  "  --size WxH       each picture's size, W and H in [64, 4096] (default 480x360)\n"
  "  --out DIR        output folder, created when missing (default comparison)\n"
  "  --commit SHA     the revision recorded in results.md (default unknown)\n";

// The view of the surface, iso surface and volume scenes: from the front,
// right and well above, so that bodies stacked along z stay apart on screen.
constexpr double kAzimuth = 35;
constexpr double kElevation = 60;
constexpr double kViewAngle = 30;
// The mesh fills this share of the picture's limiting side.
constexpr double kFill = 0.9;
// ParaView's default background; the exact images are composited over it too.
constexpr double kBackground[3] = { 0.32, 0.34, 0.43 };
// Both pipelines get vtkVolumeProperty's default material, so that the two
// pictures differ by geometry, not by lighting.
constexpr double kAmbient = 0.1, kDiffuse = 0.7, kSpecular = 0.2, kSpecularPower = 10;
// The measure cut's resolution (the picture's cut samples the picture's pixels).
constexpr int kCutResolution = 256;

// What each picture compares, for results.md.
const char* const kScenes =
  "Scenes (exact | linearised):\n\n"
  "- surface with edges: vtkCurvedQuadraticRayCaster, SetRepresentation(SURFACE), "
  "EdgeVisibilityOn, ComputeDepthOn | vtkDataSetSurfaceFilter (NonlinearSubdivisionLevel 1, "
  "ParaView's default) + vtkPolyDataMapper, vtkProperty EdgeVisibilityOn. Depths of the "
  "linearised side come from a render without the edges (their lines write depth past the "
  "silhouette); the picture has them.\n"
  "- iso surface: ISOSURFACE_BLEND, one value at the middle of the range, opacity 1, "
  "ComputeDepthOn | vtkContourFilter on the vtkUnstructuredGrid (what ParaView's Contour does "
  "on quadratic cells), lit.\n"
  "- volume, volume lit: COMPOSITE_BLEND, without and with ShadeOn | "
  "vtkProjectedTetrahedraMapper on vtkDataSetTriangleFilter (ParaView's unstructured volume; "
  "it does not shade), both over the same background.\n"
  "- cut: vtkCurvedQuadraticCutter::SetPlane at 256 x 256 samples | vtkCutter with the same "
  "vtkPlane, probed (vtkProbeFilter) at the exact cut's samples inside the mesh; the picture "
  "samples the plane at its pixel centres and draws vtkCutter's polygons unlit.\n";

int Error(const std::string& what)
{
  std::cerr << kProgram << ": error: " << what << "\n";
  return 1;
}

struct Options
{
  std::string Mesh;
  std::string Array = "S";
  int Component = 6; // -1: the magnitude (vectors) or the only component
  int Width = 480, Height = 360;
  std::string Out = "comparison";
  std::string Commit = "unknown";
};

/// A whole number in [lo, hi] written with digits only.
bool ParseWhole(const std::string& s, long lo, long hi, long& out)
{
  if (s.empty() || s.size() > 9 ||
    !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
  {
    return false;
  }
  out = std::stol(s);
  return out >= lo && out <= hi;
}

/// "" on success, else the error message.
std::string Parse(int argc, char* argv[], Options& o, bool& help)
{
  bool arrayGiven = false, componentGiven = false;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h")
    {
      help = true;
      return "";
    }
    const bool flag = a.size() > 1 && a[0] == '-';
    if (!flag)
    {
      if (!o.Mesh.empty())
      {
        return "one mesh only: '" + o.Mesh + "' and '" + a + "' given";
      }
      o.Mesh = a;
      continue;
    }
    if (a != "--array" && a != "--component" && a != "--size" && a != "--out" && a != "--commit")
    {
      return "unknown option '" + a + "' (see --help)";
    }
    if (i + 1 >= argc)
    {
      return a + " needs a value";
    }
    const std::string v = argv[++i];
    if (v.empty())
    {
      return a + " needs a value, not an empty one";
    }
    if (a == "--array")
    {
      o.Array = v;
      arrayGiven = true;
    }
    else if (a == "--component")
    {
      long k = 0;
      if (!ParseWhole(v, 0, 1000000, k))
      {
        return "--component needs a whole number >= 0, not '" + v + "'";
      }
      o.Component = static_cast<int>(k);
      componentGiven = true;
    }
    else if (a == "--size")
    {
      const size_t x = v.find('x');
      long w = 0, h = 0;
      if (x == std::string::npos || !ParseWhole(v.substr(0, x), 64, 4096, w) ||
        !ParseWhole(v.substr(x + 1), 64, 4096, h))
      {
        return "--size needs WxH with W and H whole numbers in [64, 4096], not '" + v + "'";
      }
      o.Width = static_cast<int>(w);
      o.Height = static_cast<int>(h);
    }
    else if (a == "--out")
    {
      o.Out = v;
    }
    else
    {
      // It goes into a Markdown table: one line, no column separator.
      if (v.find_first_of("|\n\r") != std::string::npos)
      {
        return "--commit must be one line without '|', not '" + v + "'";
      }
      o.Commit = v;
    }
  }
  if (o.Mesh.empty())
  {
    return "no mesh given (see --help)";
  }
  if (arrayGiven && !componentGiven)
  {
    o.Component = -1;
  }
  return "";
}

std::string Format(const char* fmt, double v)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

/// The host name, the cores this process may run on (as nproc counts them).
std::string Machine()
{
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0)
  {
    std::snprintf(host, sizeof(host), "unknown");
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  const int cores = sched_getaffinity(0, sizeof(set), &set) == 0
    ? CPU_COUNT(&set)
    : static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  return std::string(host) + ", " + std::to_string(cores) + " cores";
}

std::string Now()
{
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M:%S %Z", std::localtime(&t));
  return buf;
}

double Seconds(std::chrono::steady_clock::time_point since)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

/// One picture: W x H RGB bytes, row 0 at the bottom (VTK's order).
struct Picture
{
  int W = 0, H = 0;
  vtkSmartPointer<vtkUnsignedCharArray> RGB;
  Picture() = default;
  Picture(int w, int h)
    : W(w)
    , H(h)
    , RGB(vtkSmartPointer<vtkUnsignedCharArray>::New())
  {
    this->RGB->SetNumberOfComponents(3);
    this->RGB->SetNumberOfTuples(static_cast<vtkIdType>(w) * h);
  }
  unsigned char* At(vtkIdType p) { return this->RGB->GetPointer(3 * p); }
  vtkSmartPointer<vtkImageData> Image() const
  {
    auto image = vtkSmartPointer<vtkImageData>::New();
    image->SetDimensions(this->W, this->H, 1);
    image->GetPointData()->SetScalars(this->RGB);
    return image;
  }
};

unsigned char Byte(double c)
{
  return static_cast<unsigned char>(std::lround(255 * std::min(1.0, std::max(0.0, c))));
}

/// The exact filter's "Colors" (RGBA over the background) as a picture.
Picture FromColors(vtkImageData* image, int w, int h)
{
  Picture p(w, h);
  vtkDataArray* colors = image->GetPointData()->GetArray("Colors");
  for (vtkIdType i = 0; i < static_cast<vtkIdType>(w) * h; ++i)
  {
    for (int c = 0; c < 3; ++c)
    {
      p.At(i)[c] = static_cast<unsigned char>(colors->GetComponent(i, c));
    }
  }
  return p;
}

/// White text with a one-pixel black outline (legible on any colour), its
/// top left corner at (x, top) in image rows counted from the top.
bool Caption(Picture& p, const std::string& text, int x, int top, int size)
{
  vtkNew<vtkTextProperty> white;
  white->SetFontFamilyToArial();
  white->SetFontSize(size);
  white->SetColor(1, 1, 1);
  white->SetJustificationToLeft();
  white->SetVerticalJustificationToBottom();
  vtkNew<vtkTextProperty> black;
  black->ShallowCopy(white);
  black->SetColor(0, 0, 0);
  int tw = 0, th = 0;
  if (!cqlegend::Text(white, text, p.RGB, p.W, p.H, 0, 0, &tw, &th, true))
  {
    return false;
  }
  const int y = p.H - top - th;
  for (int dy = -1; dy <= 1; ++dy)
  {
    for (int dx = -1; dx <= 1; ++dx)
    {
      if ((dx || dy) && !cqlegend::Text(black, text, p.RGB, p.W, p.H, x + dx, y + dy))
      {
        return false;
      }
    }
  }
  return cqlegend::Text(white, text, p.RGB, p.W, p.H, x, y);
}

/// The offscreen window that draws the linearised pictures, one at a time.
struct LinearWindow
{
  vtkNew<vtkRenderWindow> Window;
  vtkNew<vtkRenderer> Renderer;
  int W, H;

  LinearWindow(int w, int h)
    : W(w)
    , H(h)
  {
    this->Window->SetOffScreenRendering(1);
    // No multisampling: one sample per pixel centre, as the rays are, so the
    // depth buffer and the silhouettes compare pixel by pixel.
    this->Window->SetMultiSamples(0);
    this->Window->SetSize(w, h);
    this->Window->AddRenderer(this->Renderer);
    this->Renderer->SetBackground(kBackground[0], kBackground[1], kBackground[2]);
  }

  /// Draws `prop` alone through `camera` (a default headlight).
  void Render(vtkProp* prop, vtkCamera* camera)
  {
    this->Renderer->RemoveAllViewProps();
    this->Renderer->AddViewProp(prop);
    this->Renderer->SetActiveCamera(camera);
    this->Window->Render();
  }

  Picture Colors()
  {
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(this->Window);
    grab->SetInputBufferTypeToRGB();
    grab->ReadFrontBufferOff();
    grab->ShouldRerenderOff();
    grab->Update();
    Picture p(this->W, this->H);
    p.RGB->DeepCopy(grab->GetOutput()->GetPointData()->GetScalars());
    return p;
  }

  /// The depth buffer, in [0, 1] (1: nothing drawn).
  std::vector<float> Depth()
  {
    vtkNew<vtkFloatArray> z;
    this->Window->GetZbufferData(0, 0, this->W - 1, this->H - 1, z);
    return std::vector<float>(z->GetPointer(0), z->GetPointer(0) + z->GetNumberOfValues());
  }
};

/// Depth-buffer values turned into distances along each pixel's ray, from the
/// ray's origin (the camera position; the camera plane when parallel), -1
/// where nothing was drawn: pixel (i, j)'s window point at its centre is
/// unprojected through the inverse of the composite projection matrix VTK
/// drew with (the matrix the exact filter's rays are made from).
std::vector<double> RayDistances(const std::vector<float>& z, vtkCamera* camera, int w, int h)
{
  vtkNew<vtkMatrix4x4> inverse;
  inverse->DeepCopy(camera->GetCompositeProjectionTransformMatrix(double(w) / h, -1, 1));
  inverse->Invert();
  double position[3], dop[3];
  camera->GetPosition(position);
  camera->GetDirectionOfProjection(dop);
  std::vector<double> d(z.size(), -1.0);
  for (int j = 0; j < h; ++j)
  {
    for (int i = 0; i < w; ++i)
    {
      const size_t p = static_cast<size_t>(j) * w + i;
      if (z[p] >= 1.0f)
      {
        continue;
      }
      double ndc[4] = { 2 * (i + 0.5) / w - 1, 2 * (j + 0.5) / h - 1, 2.0 * z[p] - 1, 1 };
      double x[4];
      inverse->MultiplyPoint(ndc, x);
      double r[3];
      for (int k = 0; k < 3; ++k)
      {
        r[k] = x[k] / x[3] - position[k];
      }
      d[p] = camera->GetParallelProjection() ? r[0] * dop[0] + r[1] * dop[1] + r[2] * dop[2]
                                             : std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    }
  }
  return d;
}

/// max, mean, median and 99th percentile of a sample (all 0 when empty).
struct Stats
{
  size_t N = 0;
  double Max = 0, Mean = 0, Median = 0, P99 = 0;
};

Stats Summarise(std::vector<double> v)
{
  Stats s;
  s.N = v.size();
  if (v.empty())
  {
    return s;
  }
  double sum = 0;
  for (double x : v)
  {
    sum += x;
    s.Max = std::max(s.Max, x);
  }
  s.Mean = sum / v.size();
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.99 * v.size())) - 1);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  s.P99 = v[k];
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  s.Median = v[v.size() / 2];
  return s;
}

/// Rows of results.md: scene, measure, value.
struct Table
{
  std::vector<std::array<std::string, 3>> Rows;
  void Add(const std::string& scene, const std::string& measure, const std::string& value)
  {
    this->Rows.push_back({ scene, measure, value });
    std::cout << "  " << scene << ": " << measure << " = " << value << "\n";
  }
};

std::string Percent(double v)
{
  return Format("%.3g %%", 100 * v);
}

/// Exact depth against the linearised depth (both distances along the ray,
/// -1 for a miss), relative to the diagonal; adds the rows, returns the
/// caption lines for the picture.
std::vector<std::string> CompareDepth(Table& table, const std::string& scene, vtkDataArray* exact,
  const std::vector<double>& linear, double diag)
{
  std::vector<double> diff;
  size_t exactOnly = 0, linearOnly = 0;
  for (size_t p = 0; p < linear.size(); ++p)
  {
    const double e = exact->GetComponent(static_cast<vtkIdType>(p), 0);
    const bool he = e >= 0, hl = linear[p] >= 0;
    if (he && hl)
    {
      diff.push_back(std::abs(e - linear[p]) / diag);
    }
    exactOnly += he && !hl;
    linearOnly += hl && !he;
  }
  const Stats s = Summarise(diff);
  table.Add(scene, "pixels hit by both", std::to_string(s.N));
  table.Add(scene, "max |depth difference| / diagonal", Percent(s.Max));
  table.Add(scene, "mean |depth difference| / diagonal", Percent(s.Mean));
  table.Add(scene, "median |depth difference| / diagonal", Percent(s.Median));
  table.Add(scene, "99th percentile |depth difference| / diagonal", Percent(s.P99));
  table.Add(scene, "pixels hit by the exact picture only", std::to_string(exactOnly));
  table.Add(scene, "pixels hit by the linearised picture only", std::to_string(linearOnly));
  return { "depth difference where both hit (" + std::to_string(s.N) + " pixels): mean " +
      Percent(s.Mean) + ", max " + Percent(s.Max) + " of the diagonal",
    "pixels hit by one side only (silhouette): " + std::to_string(exactOnly) + " exact, " +
      std::to_string(linearOnly) + " linearised" };
}

/// Colour difference per pixel: the largest of |R|, |G|, |B| differences in
/// [0, 1] (bytes / 255), over the pixels where either picture shows the mesh
/// (the exact one's alpha > 0, or the linearised one off the background).
std::string CompareColours(
  Table& table, const std::string& scene, vtkImageData* exactImage, Picture& exact, Picture& linear)
{
  vtkDataArray* rgba = exactImage->GetPointData()->GetArray("RGBA");
  unsigned char bg[3];
  for (int c = 0; c < 3; ++c)
  {
    bg[c] = Byte(kBackground[c]);
  }
  std::vector<double> diff;
  for (vtkIdType p = 0; p < static_cast<vtkIdType>(exact.W) * exact.H; ++p)
  {
    const unsigned char* l = linear.At(p);
    const bool covered =
      rgba->GetComponent(p, 3) > 0 || l[0] != bg[0] || l[1] != bg[1] || l[2] != bg[2];
    if (!covered)
    {
      continue;
    }
    int d = 0;
    for (int c = 0; c < 3; ++c)
    {
      d = std::max(d, std::abs(int(exact.At(p)[c]) - int(l[c])));
    }
    diff.push_back(d / 255.0);
  }
  const Stats s = Summarise(diff);
  table.Add(scene, "pixels covered by either", std::to_string(s.N));
  table.Add(
    scene, "max colour difference (max of |dR|, |dG|, |dB|, in [0, 1])", Format("%.3f", s.Max));
  table.Add(scene, "mean colour difference", Format("%.4f", s.Mean));
  table.Add(scene, "median colour difference", Format("%.4f", s.Median));
  table.Add(scene, "99th percentile colour difference", Format("%.3f", s.P99));
  return "colour difference (largest of R, G, B; 1 = black vs white) over " + std::to_string(s.N) +
    " pixels: mean " + Format("%.3f", s.Mean) + ", max " + Format("%.3f", s.Max);
}

/// A picture of one colour.
Picture Filled(int w, int h, unsigned char v)
{
  Picture p(w, h);
  std::fill(p.At(0), p.At(0) + 3 * static_cast<size_t>(w) * h, v);
  return p;
}

/// One scene's PNG: a band above saying what drew each side, the exact picture
/// | a 4-pixel white bar | the linearised one, and a band below saying what
/// was measured; the pictures themselves stay as rendered (but for the
/// legend). "" on success, else the error.
std::string WriteRow(Picture& ours, Picture& linear, const std::vector<std::string>& left,
  const std::vector<std::string>& right, const std::vector<std::string>& measured,
  const std::string& path)
{
  const int w = ours.W, h = ours.H, gap = 4, size = std::max(11, std::min(h / 24, w / 32));
  const int step = size + size / 3;
  const int lines = static_cast<int>(std::max(left.size(), right.size()));
  Picture header = Filled(2 * w + gap, size / 2 + lines * step + size / 4, 30);
  Picture footer = Filled(2 * w + gap, static_cast<int>(measured.size()) * step + size / 2, 30);
  for (int side = 0; side < 2; ++side)
  {
    const std::vector<std::string>& text = side ? right : left;
    for (size_t k = 0; k < text.size(); ++k)
    {
      if (!Caption(header, text[k], side * (w + gap) + size / 2,
            size / 2 + static_cast<int>(k) * step, size))
      {
        return "the captions cannot be rendered (FreeType)";
      }
    }
  }
  for (size_t k = 0; k < measured.size(); ++k)
  {
    if (!Caption(footer, measured[k], size / 2, size / 3 + static_cast<int>(k) * step, size))
    {
      return "the captions cannot be rendered (FreeType)";
    }
  }
  Picture bar = Filled(gap, h, 255);
  vtkNew<vtkImageAppend> pictures;
  pictures->SetAppendAxis(0);
  pictures->AddInputData(ours.Image());
  pictures->AddInputData(bar.Image());
  pictures->AddInputData(linear.Image());
  vtkNew<vtkImageAppend> row; // bottom to top
  row->SetAppendAxis(1);
  row->AddInputData(footer.Image());
  row->AddInputConnection(pictures->GetOutputPort());
  row->AddInputData(header.Image());
  vtkNew<vtkPNGWriter> png;
  png->SetInputConnection(row->GetOutputPort());
  png->SetFileName(path.c_str());
  png->Write();
  return png->GetErrorCode() == 0 ? "" : "cannot write '" + path + "'";
}

void SetMaterial(vtkProperty* p)
{
  p->SetAmbient(kAmbient);
  p->SetDiffuse(kDiffuse);
  p->SetSpecular(kSpecular);
  p->SetSpecularPower(kSpecularPower);
}

/// Fits a perspective camera to the mesh's points seen from (azimuth,
/// elevation): every point within kFill of the picture and the picture's
/// centre on the middle of their extent, the clipping range just around them.
/// The points, not the bounding box: a mesh of separate bodies leaves much of
/// its box empty.
void FitCamera(vtkCamera* camera, vtkPoints* points, const double b[6], double aspect)
{
  const double pi = std::acos(-1.0);
  const double az = kAzimuth * pi / 180, el = kElevation * pi / 180;
  // z up; azimuth 0 looks along +y.
  const double toCamera[3] = { std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el),
    std::sin(el) };
  double up[3] = { 0, 0, 1 };
  double right[3];
  vtkMath::Cross(up, toCamera, right); // screen right = view up x (towards the camera)
  vtkMath::Normalize(right);
  vtkMath::Cross(toCamera, right, up);
  double centre[3] = { (b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2 };
  const double tanY = std::tan(kViewAngle / 2 * pi / 180) * kFill, tanX = tanY * aspect;
  double distance = 0, nearest = 0, farthest = 0;
  // The distance that fits the points about the centre, then the centre moved
  // to the middle of their angular extent: twice is within a pixel here.
  for (int pass = 0; pass < 3; ++pass)
  {
    double fit = 0;
    nearest = 1e300;
    farthest = -1e300;
    for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i)
    {
      double q[3];
      points->GetPoint(i, q);
      for (int k = 0; k < 3; ++k)
      {
        q[k] -= centre[k];
      }
      const double x = vtkMath::Dot(q, right), y = vtkMath::Dot(q, up),
                   z = vtkMath::Dot(q, toCamera);
      fit = std::max({ fit, z + std::abs(x) / tanX, z + std::abs(y) / tanY });
      nearest = std::min(nearest, -z);
      farthest = std::max(farthest, -z);
    }
    distance = fit;
    if (pass == 2)
    {
      break;
    }
    double lo[2] = { 1e300, 1e300 }, hi[2] = { -1e300, -1e300 };
    for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i)
    {
      double q[3];
      points->GetPoint(i, q);
      for (int k = 0; k < 3; ++k)
      {
        q[k] -= centre[k];
      }
      const double depth = distance - vtkMath::Dot(q, toCamera);
      const double t[2] = { vtkMath::Dot(q, right) / depth, vtkMath::Dot(q, up) / depth };
      for (int k = 0; k < 2; ++k)
      {
        lo[k] = std::min(lo[k], t[k]);
        hi[k] = std::max(hi[k], t[k]);
      }
    }
    for (int k = 0; k < 3; ++k)
    {
      centre[k] += distance * (0.5 * (lo[0] + hi[0]) * right[k] + 0.5 * (lo[1] + hi[1]) * up[k]);
    }
  }
  camera->SetFocalPoint(centre);
  camera->SetPosition(centre[0] + distance * toCamera[0], centre[1] + distance * toCamera[1],
    centre[2] + distance * toCamera[2]);
  camera->SetViewUp(up);
  camera->SetViewAngle(kViewAngle);
  const double span = farthest - nearest;
  camera->SetClippingRange(distance + nearest - 0.05 * span, distance + farthest + 0.05 * span);
}

/// What "field" is made of, for the captions and results.md.
std::string FieldLabel(vtkDataArray* a, int component)
{
  const std::string name = a->GetName() ? a->GetName() : "?";
  if (a->GetNumberOfComponents() == 1)
  {
    return name;
  }
  if (component < 0)
  {
    return name + " magnitude";
  }
  const char* cname = a->GetComponentName(component);
  return name + " component " + std::to_string(component) +
    (cname ? " (" + std::string(cname) + ")" : "");
}

std::string Vec3(const double v[3])
{
  std::ostringstream s;
  s << "(" << v[0] << ", " << v[1] << ", " << v[2] << ")";
  return s.str();
}
} // namespace

int main(int argc, char* argv[])
{
  const auto start = std::chrono::steady_clock::now();
  Options o;
  bool help = false;
  const std::string bad = Parse(argc, argv, o, help);
  if (help)
  {
    std::cout << kUsage << kHelp;
    return 0;
  }
  if (!bad.empty())
  {
    return Error(bad);
  }
  vtkNew<cqexample::FirstError> errors;
  errors->Install(kProgram);

  // Input: the mesh and its field, all checked before a window opens.
  const std::string unreadable = cqexample::UnreadableVtu(o.Mesh);
  if (!unreadable.empty())
  {
    return Error(unreadable);
  }
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(o.Mesh.c_str());
  reader->Update();
  vtkUnstructuredGrid* input = reader->GetOutput();
  if (!errors->Message.empty() || !input || input->GetNumberOfCells() == 0)
  {
    return Error("cannot read '" + o.Mesh + "'" +
      (errors->Message.empty() ? ": it has no cells" : ": " + errors->Message));
  }
  vtkDataArray* source = input->GetPointData()->GetArray(o.Array.c_str());
  if (!source)
  {
    std::string names;
    for (int k = 0; k < input->GetPointData()->GetNumberOfArrays(); ++k)
    {
      const char* n = input->GetPointData()->GetArrayName(k);
      names += (k ? ", " : "") + std::string(n ? n : "?");
    }
    return Error("no point array '" + o.Array + "' in '" + o.Mesh + "'" +
      (names.empty() ? ": it has none" : ": it has " + names));
  }
  const int nc = source->GetNumberOfComponents();
  if (o.Component >= nc)
  {
    return Error("--component " + std::to_string(o.Component) + ": '" + o.Array + "' has " +
      std::to_string(nc) + " component" + (nc == 1 ? "" : "s"));
  }
  const int component = nc == 1 ? 0 : o.Component;
  const std::string fieldLabel = FieldLabel(source, component);

  // One scalar array "field" on the mesh's cells, read by every pipeline, so
  // both sides see the same nodal values.
  vtkNew<vtkUnstructuredGrid> grid;
  grid->CopyStructure(input);
  vtkNew<vtkDoubleArray> field;
  field->SetName("field");
  field->SetNumberOfTuples(source->GetNumberOfTuples());
  for (vtkIdType i = 0; i < source->GetNumberOfTuples(); ++i)
  {
    double v = 0;
    if (component >= 0)
    {
      v = source->GetComponent(i, component);
    }
    else
    {
      for (int k = 0; k < nc; ++k)
      {
        v += source->GetComponent(i, k) * source->GetComponent(i, k);
      }
      v = std::sqrt(v);
    }
    if (!std::isfinite(v))
    {
      return Error(fieldLabel + " is not finite at point " + std::to_string(i));
    }
    field->SetValue(i, v);
  }
  grid->GetPointData()->SetScalars(field);
  // The range, the bounds and the view come from the points the cells use,
  // as the exact filters take them: a stray point must not move them.
  std::vector<char> used(grid->GetNumberOfPoints(), 0);
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
  {
    vtkIdType n = 0;
    const vtkIdType* ids = nullptr;
    grid->GetCellPoints(c, n, ids);
    for (vtkIdType k = 0; k < n; ++k)
    {
      used[ids[k]] = 1;
    }
  }
  vtkNew<vtkPoints> usedPoints;
  double range[2] = { 1e300, -1e300 }, bounds[6] = { 1e300, -1e300, 1e300, -1e300, 1e300, -1e300 };
  for (vtkIdType i = 0; i < grid->GetNumberOfPoints(); ++i)
  {
    if (!used[i])
    {
      continue;
    }
    double x[3];
    grid->GetPoint(i, x);
    usedPoints->InsertNextPoint(x);
    for (int k = 0; k < 3; ++k)
    {
      bounds[2 * k] = std::min(bounds[2 * k], x[k]);
      bounds[2 * k + 1] = std::max(bounds[2 * k + 1], x[k]);
    }
    range[0] = std::min(range[0], field->GetValue(i));
    range[1] = std::max(range[1], field->GetValue(i));
  }
  if (!(range[1] > range[0]))
  {
    return Error(
      fieldLabel + " is constant (" + std::to_string(range[0]) + "): nothing to compare");
  }
  const double iso = 0.5 * (range[0] + range[1]);
  const double diag = std::sqrt((bounds[1] - bounds[0]) * (bounds[1] - bounds[0]) +
    (bounds[3] - bounds[2]) * (bounds[3] - bounds[2]) +
    (bounds[5] - bounds[4]) * (bounds[5] - bounds[4]));
  std::map<std::string, vtkIdType> cellTypes;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
  {
    ++cellTypes[vtkCellTypes::GetClassNameFromTypeId(grid->GetCellType(c))];
  }
  std::string cellText;
  for (const auto& t : cellTypes)
  {
    cellText += (cellText.empty() ? "" : ", ") + std::to_string(t.second) + " " + t.first;
  }
  // Debian's VTK draws through GLX only, and aborts the process when it
  // cannot reach an X server: say so in one line instead.
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
  {
    return Error(
      "no X display (DISPLAY is not set): run under xvfb-run, as scripts/comparison.sh does");
  }
  std::error_code ec;
  std::filesystem::create_directories(o.Out, ec);
  if (!std::filesystem::is_directory(o.Out))
  {
    return Error("cannot create the folder '" + o.Out + "'");
  }
  const std::string meshName = std::filesystem::path(o.Mesh).filename().string();
  std::cout << meshName << ": " << cellText << "; " << fieldLabel << " over [" << range[0] << ", "
            << range[1] << "], iso value " << iso << " (the middle)\n";

  const int W = o.Width, H = o.Height;
  vtkNew<vtkCamera> camera;
  FitCamera(camera, usedPoints, bounds, double(W) / H);

  // The look cqrender gives a file: ParaView's cool-to-warm map, an opacity
  // ramp 0.2 -> 0.8 over the range, unit distance 1/20 of the diagonal.
  const double unitDistance = diag / 20;
  vtkNew<vtkColorTransferFunction> ctf;
  ctf->SetColorSpaceToDiverging();
  ctf->AddRGBPoint(range[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(range[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> ramp;
  ramp->AddPoint(range[0], 0.2);
  ramp->AddPoint(range[1], 0.8);
  auto makeProperty = [&](vtkPiecewiseFunction* opacity)
  {
    auto p = vtkSmartPointer<vtkVolumeProperty>::New();
    p->SetColor(ctf);
    p->SetScalarOpacity(opacity);
    p->SetScalarOpacityUnitDistance(unitDistance);
    p->SetInterpolationTypeToLinear();
    p->SetAmbient(kAmbient);
    p->SetDiffuse(kDiffuse);
    p->SetSpecular(kSpecular);
    p->SetSpecularPower(kSpecularPower);
    return p;
  };
  auto volumeProperty = makeProperty(ramp);
  auto litProperty = makeProperty(ramp);
  litProperty->ShadeOn();
  vtkNew<vtkPiecewiseFunction> opaque;
  opaque->AddPoint(range[0], 1);
  opaque->AddPoint(range[1], 1);
  auto isoProperty = makeProperty(opaque);
  isoProperty->GetIsoSurfaceValues()->SetValue(0, iso);

  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->SetInputData(grid);
  caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "field");
  caster->SetCamera(camera);
  caster->SetImageSize(W, H);
  caster->SetBackground(kBackground[0], kBackground[1], kBackground[2]);
  Table table;
  std::vector<std::string> written;
  // True, after reporting VTK's first error in one line, when there was one.
  auto failed = [&](const std::string& scene)
  {
    if (errors->Message.empty())
    {
      return false;
    }
    Error(scene + ": " + errors->Message);
    return true;
  };
  // Renders the exact picture; null (after reporting) on an error.
  auto castExact = [&](const std::string& scene) -> vtkImageData*
  {
    const auto t0 = std::chrono::steady_clock::now();
    caster->Update();
    if (failed(scene))
    {
      return nullptr;
    }
    table.Add(scene, "exact picture's time (s)", Format("%.2f", Seconds(t0)));
    return caster->GetOutput();
  };
  // Writes one scene's PNG: false (after reporting) on an error.
  auto finish = [&](Picture& ours, Picture& linear, const std::vector<std::string>& left,
                  const std::vector<std::string>& right, const std::vector<std::string>& measured,
                  const std::string& file) -> bool
  {
    std::string why;
    if (!cqlegend::Draw(linear.RGB, linear.W, linear.H, ctf, range[0], range[1], fieldLabel, why))
    {
      Error(why);
      return false;
    }
    const std::string path = (std::filesystem::path(o.Out) / file).string();
    why = WriteRow(ours, linear, left, right, measured, path);
    if (!why.empty())
    {
      Error(why);
      return false;
    }
    written.push_back(file);
    return true;
  };

  LinearWindow linear(W, H);
  linear.Window->Render(); // opens the window: not part of the first scene's time
  if (failed("opening an offscreen render window"))
  {
    return 1;
  }
  // What the depth buffer can tell apart: one step of it at the far clipping
  // plane, where its steps are widest (d(window depth)/dd = f n / ((f - n) d^2)).
  // It is read back as floats: at most 24 bits near 1, whatever its own size.
  const int depthBits = std::min(24, std::max(1, linear.Window->GetDepthBufferSize()));
  auto depthStep = [&]()
  {
    const int bits = depthBits;
    const double n = camera->GetClippingRange()[0], f = camera->GetClippingRange()[1];
    return (f - n) * f / n * std::ldexp(1.0, -bits) / diag;
  };

  // 1. The surface with the element edges.
  {
    const std::string scene = "surface with edges";
    caster->SetRepresentationToSurface();
    caster->EdgeVisibilityOn();
    caster->ComputeDepthOn();
    caster->SetVolumeProperty(volumeProperty);
    vtkImageData* exact = castExact(scene);
    if (!exact)
    {
      return 1;
    }
    vtkNew<vtkDataSetSurfaceFilter> surface;
    surface->SetInputData(grid);
    surface->SetNonlinearSubdivisionLevel(1); // ParaView's default
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(surface->GetOutputPort());
    mapper->SetLookupTable(ctf);
    mapper->SetScalarModeToUsePointData();
    mapper->SetScalarRange(range);
    mapper->InterpolateScalarsBeforeMappingOn(); // ParaView's default
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    SetMaterial(actor->GetProperty());
    actor->GetProperty()->SetEdgeColor(0, 0, 0);
    // The depths are the surface's own: the edges, drawn as lines, write
    // their depth over the triangles and past the silhouette (the exact
    // edges only tint the surface's pixels).
    actor->GetProperty()->EdgeVisibilityOff();
    linear.Render(actor, camera);
    if (failed(scene))
    {
      return 1;
    }
    const std::vector<float> surfaceDepth = linear.Depth();
    actor->GetProperty()->EdgeVisibilityOn();
    const auto t0 = std::chrono::steady_clock::now();
    linear.Render(actor, camera);
    if (failed(scene))
    {
      return 1;
    }
    table.Add(scene, "linearised picture's time (s)", Format("%.2f", Seconds(t0)));
    table.Add(scene, "one depth-buffer step at the far clipping plane / diagonal",
      Percent(depthStep()) + " (" + std::to_string(depthBits) + " bits)");
    const std::vector<std::string> measured = CompareDepth(table, scene,
      exact->GetPointData()->GetArray("Depth"), RayDistances(surfaceDepth, camera, W, H), diag);
    size_t lines = 0;
    const std::vector<float> edgeDepth = linear.Depth();
    for (size_t p = 0; p < edgeDepth.size(); ++p)
    {
      lines += edgeDepth[p] < 1 && surfaceDepth[p] >= 1;
    }
    table.Add(scene, "pixels outside the linearised surface covered by its edge lines",
      std::to_string(lines));
    Picture ours = FromColors(exact, W, H), lin = linear.Colors();
    if (!finish(ours, lin, { "exact: vtkCurvedQuadraticRayCaster", "SURFACE, EdgeVisibilityOn" },
          { "linearised: vtkDataSetSurfaceFilter (subdivision level 1)",
            "+ vtkPolyDataMapper, vtkProperty EdgeVisibilityOn" },
          measured, "surface-edges.png"))
    {
      return 1;
    }
    caster->EdgeVisibilityOff();
    caster->SetRepresentationToVolume();
  }

  // 2. The iso surface at the middle of the range, opaque.
  {
    const std::string scene = "iso surface";
    table.Add(scene, "iso value (middle of the range)", Format("%.6g", iso));
    caster->SetBlendModeToIsoSurface();
    caster->SetVolumeProperty(isoProperty);
    vtkImageData* exact = castExact(scene);
    if (!exact)
    {
      return 1;
    }
    vtkNew<vtkContourFilter> contour;
    contour->SetInputData(grid);
    contour->SetValue(0, iso);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(contour->GetOutputPort());
    mapper->ScalarVisibilityOff();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    SetMaterial(actor->GetProperty());
    double rgb[3];
    ctf->GetColor(iso, rgb);
    actor->GetProperty()->SetColor(rgb);
    const auto t0 = std::chrono::steady_clock::now();
    linear.Render(actor, camera);
    if (failed(scene))
    {
      return 1;
    }
    table.Add(scene, "linearised picture's time (s)", Format("%.2f", Seconds(t0)));
    table.Add(
      scene, "linearised triangles", std::to_string(contour->GetOutput()->GetNumberOfCells()));
    table.Add(scene, "one depth-buffer step at the far clipping plane / diagonal",
      Percent(depthStep()) + " (" + std::to_string(depthBits) + " bits)");
    const std::vector<std::string> measured = CompareDepth(table, scene,
      exact->GetPointData()->GetArray("Depth"), RayDistances(linear.Depth(), camera, W, H), diag);
    Picture ours = FromColors(exact, W, H), lin = linear.Colors();
    const std::string value = fieldLabel + " = " + Format("%.4g", iso);
    if (!finish(ours, lin, { "exact: vtkCurvedQuadraticRayCaster", "ISOSURFACE_BLEND, " + value },
          { "linearised: vtkContourFilter + vtkPolyDataMapper", value }, measured,
          "isosurface.png"))
    {
      return 1;
    }
    caster->ComputeDepthOff();
  }

  // 3. The volume, unlit and lit, against projected tetrahedra (unlit: the
  // mapper has no shading).
  {
    caster->SetBlendModeToComposite();
    vtkNew<vtkDataSetTriangleFilter> tetrahedra;
    tetrahedra->SetInputData(grid);
    vtkNew<vtkProjectedTetrahedraMapper> mapper;
    mapper->SetInputConnection(tetrahedra->GetOutputPort());
    mapper->SetScalarModeToUsePointFieldData();
    mapper->SelectScalarArray("field");
    vtkNew<vtkVolume> volume;
    volume->SetMapper(mapper);
    volume->SetProperty(volumeProperty);
    if (!mapper->IsSupported(linear.Window))
    {
      return Error("this OpenGL cannot draw vtkProjectedTetrahedraMapper");
    }
    const auto t0 = std::chrono::steady_clock::now();
    linear.Render(volume, camera);
    if (failed("volume"))
    {
      return 1;
    }
    const double linearTime = Seconds(t0);
    Picture projected = linear.Colors();
    for (int lit = 0; lit < 2; ++lit)
    {
      const std::string scene = lit ? "volume, lit" : "volume";
      caster->SetVolumeProperty(lit ? litProperty : volumeProperty);
      vtkImageData* exact = castExact(scene);
      if (!exact)
      {
        return 1;
      }
      table.Add(scene, "linearised picture's time (s)", Format("%.2f", linearTime));
      Picture ours = FromColors(exact, W, H), lin = projected;
      lin.RGB = vtkSmartPointer<vtkUnsignedCharArray>::New();
      lin.RGB->DeepCopy(projected.RGB);
      const std::vector<std::string> measured = { CompareColours(table, scene, exact, ours, lin) };
      if (!finish(ours, lin,
            { "exact: vtkCurvedQuadraticRayCaster",
              std::string("COMPOSITE_BLEND") + (lit ? ", ShadeOn (lit)" : "") },
            { "linearised: vtkProjectedTetrahedraMapper",
              std::string("on vtkDataSetTriangleFilter") + (lit ? " (it does not shade)" : "") },
            measured, lit ? "volume-lit.png" : "volume.png"))
      {
        return 1;
      }
    }
  }

  // 4. A cut through the middle, normal to the bounding box's shortest side
  // (the largest section).
  {
    const std::string scene = "cut";
    int axis = 0;
    for (int k = 1; k < 3; ++k)
    {
      if (bounds[2 * k + 1] - bounds[2 * k] < bounds[2 * axis + 1] - bounds[2 * axis])
      {
        axis = k;
      }
    }
    double centre[3] = { (bounds[0] + bounds[1]) / 2, (bounds[2] + bounds[3]) / 2,
      (bounds[4] + bounds[5]) / 2 };
    double normal[3] = { 0, 0, 0 };
    normal[axis] = 1;
    vtkNew<vtkPlane> plane;
    plane->SetOrigin(centre);
    plane->SetNormal(normal);
    table.Add(scene, "plane", "through " + Vec3(centre) + " normal to " + Vec3(normal));

    // The measure: the exact cut at its own resolution, probed in the linear cut.
    vtkNew<vtkCurvedQuadraticCutter> cutter;
    cutter->SetInputData(grid);
    cutter->AddArrayName("field");
    cutter->SetPlane(plane);
    cutter->SetResolution(kCutResolution, kCutResolution);
    const auto t0 = std::chrono::steady_clock::now();
    cutter->Update();
    if (failed(scene))
    {
      return 1;
    }
    table.Add(scene, "exact cut's time (s)", Format("%.2f", Seconds(t0)));
    vtkImageData* cut = cutter->GetOutput();
    vtkDataArray* exactValues = cut->GetPointData()->GetArray("field");
    vtkDataArray* mask = cut->GetPointData()->GetArray("vtkValidPointMask");
    vtkNew<vtkPoints> samples;
    std::vector<double> sampleValues;
    int dims[3];
    cut->GetDimensions(dims);
    for (int j = 0; j < dims[1]; ++j)
    {
      for (int i = 0; i < dims[0]; ++i)
      {
        const vtkIdType p = static_cast<vtkIdType>(j) * dims[0] + i;
        if (mask->GetComponent(p, 0) == 0)
        {
          continue;
        }
        double x[3];
        cut->TransformIndexToPhysicalPoint(i, j, 0, x);
        samples->InsertNextPoint(x);
        sampleValues.push_back(exactValues->GetComponent(p, 0));
      }
    }
    vtkNew<vtkCutter> linearCut;
    linearCut->SetInputData(grid);
    linearCut->SetCutFunction(plane);
    linearCut->Update();
    vtkNew<vtkPolyData> points;
    points->SetPoints(samples);
    vtkNew<vtkProbeFilter> probe;
    probe->SetInputData(points);
    probe->SetSourceConnection(linearCut->GetOutputPort());
    probe->Update();
    vtkDataArray* probed = probe->GetOutput()->GetPointData()->GetArray("field");
    vtkDataArray* found =
      probe->GetOutput()->GetPointData()->GetArray(probe->GetValidPointMaskArrayName());
    if (!probed || !found)
    {
      return Error(scene + ": vtkProbeFilter gave no values");
    }
    std::vector<double> diff;
    for (size_t k = 0; k < sampleValues.size(); ++k)
    {
      if (found->GetComponent(static_cast<vtkIdType>(k), 0) != 0)
      {
        diff.push_back(
          std::abs(sampleValues[k] - probed->GetComponent(static_cast<vtkIdType>(k), 0)) /
          (range[1] - range[0]));
      }
    }
    const Stats s = Summarise(diff);
    table.Add(scene, "exact samples inside the mesh",
      std::to_string(sampleValues.size()) + " of " + std::to_string(dims[0]) + " x " +
        std::to_string(dims[1]));
    table.Add(scene, "of them inside the linear cut (probed)", std::to_string(s.N));
    table.Add(scene, "max |field difference| / range", Percent(s.Max));
    table.Add(scene, "mean |field difference| / range", Percent(s.Mean));
    table.Add(scene, "median |field difference| / range", Percent(s.Median));
    table.Add(scene, "99th percentile |field difference| / range", Percent(s.P99));

    table.Add(
      scene, "exact samples outside the linear cut", std::to_string(sampleValues.size() - s.N));

    // The picture: the plane seen face on from the 3D views' side, the
    // rectangle's axis nearer to their up (+z) pointing up; the exact side
    // samples the plane at the pixel centres themselves.
    double axes[2][3], lengths[2];
    for (int k = 0; k < 2; ++k)
    {
      for (int c = 0; c < 3; ++c)
      {
        axes[k][c] = cut->GetDirectionMatrix()->GetElement(c, k);
      }
      lengths[k] = (dims[k] - 1) * cut->GetSpacing()[k];
    }
    double rectCentre[3];
    for (int c = 0; c < 3; ++c)
    {
      rectCentre[c] =
        cut->GetOrigin()[c] + 0.5 * (lengths[0] * axes[0][c] + lengths[1] * axes[1][c]);
    }
    double up[3] = { 0, 0, 1 }, right[3];
    if (std::max(std::abs(axes[0][2]), std::abs(axes[1][2])) < 1e-9)
    {
      camera->GetViewUp(up); // a horizontal plane: up as on screen
    }
    double dop[3];
    camera->GetDirectionOfProjection(dop);
    vtkMath::Cross(dop, up, right);
    const int ey =
      std::abs(vtkMath::Dot(axes[1], up)) >= std::abs(vtkMath::Dot(axes[0], up)) ? 1 : 0;
    const int ex = 1 - ey;
    const double sx = vtkMath::Dot(axes[ex], right) < 0 ? -1 : 1;
    const double sy = vtkMath::Dot(axes[ey], up) < 0 ? -1 : 1;
    for (int c = 0; c < 3; ++c)
    {
      axes[ex][c] *= sx;
      axes[ey][c] *= sy;
    }
    const double pixel = std::max(lengths[ex] / (kFill * W), lengths[ey] / (kFill * H));
    double corner[3], p1[3], p2[3];
    for (int c = 0; c < 3; ++c)
    {
      corner[c] =
        rectCentre[c] - 0.5 * (W - 1) * pixel * axes[ex][c] - 0.5 * (H - 1) * pixel * axes[ey][c];
      p1[c] = corner[c] + (W - 1) * pixel * axes[ex][c];
      p2[c] = corner[c] + (H - 1) * pixel * axes[ey][c];
    }
    vtkNew<vtkCurvedQuadraticCutter> pictureCutter;
    pictureCutter->SetInputData(grid);
    pictureCutter->AddArrayName("field");
    pictureCutter->SetOrigin(corner);
    pictureCutter->SetPoint1(p1);
    pictureCutter->SetPoint2(p2);
    pictureCutter->SetResolution(W, H);
    pictureCutter->Update();
    if (failed(scene))
    {
      return 1;
    }
    Picture ours(W, H);
    {
      vtkImageData* img = pictureCutter->GetOutput();
      vtkDataArray* v = img->GetPointData()->GetArray("field");
      vtkDataArray* m = img->GetPointData()->GetArray("vtkValidPointMask");
      for (vtkIdType p = 0; p < static_cast<vtkIdType>(W) * H; ++p)
      {
        double rgb[3] = { kBackground[0], kBackground[1], kBackground[2] };
        if (m->GetComponent(p, 0) != 0)
        {
          ctf->GetColor(v->GetComponent(p, 0), rgb);
        }
        for (int c = 0; c < 3; ++c)
        {
          ours.At(p)[c] = Byte(rgb[c]);
        }
      }
    }
    // A parallel camera whose pixel centres are those samples: the window's
    // centre lies half a pixel off a sample when W or H is even.
    double toCamera[3];
    vtkMath::Cross(axes[ex], axes[ey], toCamera);
    vtkNew<vtkCamera> flat;
    flat->ParallelProjectionOn();
    double focal[3], position[3];
    for (int c = 0; c < 3; ++c)
    {
      focal[c] =
        corner[c] + 0.5 * (W - 1) * pixel * axes[ex][c] + 0.5 * (H - 1) * pixel * axes[ey][c];
      position[c] = focal[c] + diag * toCamera[c];
    }
    flat->SetFocalPoint(focal);
    flat->SetPosition(position);
    flat->SetViewUp(axes[ey]);
    flat->SetParallelScale(0.5 * H * pixel);
    flat->SetClippingRange(0.5 * diag, 1.5 * diag);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(linearCut->GetOutputPort());
    mapper->SetLookupTable(ctf);
    mapper->SetScalarModeToUsePointData();
    mapper->SetScalarRange(range);
    mapper->InterpolateScalarsBeforeMappingOn();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->LightingOff(); // a cut shows values, not shape
    linear.Render(actor, flat);
    if (failed(scene))
    {
      return 1;
    }
    Picture lin = linear.Colors();
    const std::string measured = "field difference at " + std::to_string(s.N) +
      " exact samples probed in the linear cut: " + "mean " + Percent(s.Mean) + ", max " +
      Percent(s.Max) + " of the range";
    const std::string outside = std::to_string(sampleValues.size() - s.N) +
      " exact samples inside the mesh fall outside the linear cut";
    const std::string planeText = "plane through " + Vec3(centre) + " normal to " + Vec3(normal);
    if (!finish(ours, lin, { "exact: vtkCurvedQuadraticCutter", planeText },
          { "linearised: vtkCutter + vtkPolyDataMapper", planeText }, { measured, outside },
          "cut.png"))
    {
      return 1;
    }
  }

  // results.md: the run, the mesh, the table, the pictures.
  const std::string resultsPath = (std::filesystem::path(o.Out) / "results.md").string();
  std::ofstream md(resultsPath);
  md << "# Exact and linearised pictures of one mesh\n\n"
     << "Written by `Examples/Rendering/CompareLinearised.cxx` (run by `scripts/comparison.sh`). "
        "Left in each picture: this module's filters; right: ParaView's usual pipeline, with "
        "the same camera, image size, colour map and material. Depths are distances along each "
        "pixel's ray (the linearised ones unprojected from the depth buffer), relative to the "
        "mesh's diagonal; colours are bytes / 255; field values are relative to the range.\n\n"
     << "| run | |\n|---|---|\n"
     << "| machine | " << Machine() << " |\n"
     << "| date | " << Now() << " |\n"
     << "| commit | " << o.Commit << " |\n"
     << "| mesh | " << meshName << ": " << cellText << ", " << grid->GetNumberOfPoints()
     << " points, diagonal " << Format("%.6g", diag) << " |\n"
     << "| array | " << fieldLabel << ", range [" << Format("%.6g", range[0]) << ", "
     << Format("%.6g", range[1]) << "] |\n"
     << "| pictures | " << W << " x " << H << " each |\n"
     << "| view | perspective, view angle " << kViewAngle << " degrees, azimuth " << kAzimuth
     << ", elevation " << kElevation << " (z up), fitted to the points; the cut seen face on |\n"
     << "| colours | ParaView's cool-to-warm map over the range (diverging), background ("
     << kBackground[0] << ", " << kBackground[1] << ", " << kBackground[2] << ") |\n"
     << "| volume | opacity ramp 0.2 -> 0.8 over the range, unit distance diagonal / 20 = "
     << Format("%.4g", unitDistance) << " (cqrender's look for a file) |\n"
     << "| material | ambient " << kAmbient << ", diffuse " << kDiffuse << ", specular "
     << kSpecular << ", specular power " << kSpecularPower << ", one headlight |\n"
     << "| total time | " << Format("%.1f", Seconds(start)) << " s |\n\n"
     << "| scene | measure | value |\n|---|---|---|\n";
  // A '|' inside a cell must be escaped, or it splits the cell.
  auto cell = [](std::string text)
  {
    for (size_t at = text.find('|'); at != std::string::npos; at = text.find('|', at + 2))
    {
      text.insert(at, "\\");
    }
    return text;
  };
  for (const auto& row : table.Rows)
  {
    md << "| " << cell(row[0]) << " | " << cell(row[1]) << " | " << cell(row[2]) << " |\n";
  }
  md << "\n" << kScenes << "\n";
  for (const std::string& file : written)
  {
    md << "![" << file << "](" << file << ")\n\n";
  }
  md.close();
  if (!md)
  {
    return Error("cannot write '" + resultsPath + "'");
  }
  std::cout << "wrote " << written.size() << " pictures and results.md to " << o.Out << " in "
            << Format("%.1f", Seconds(start)) << " s\n";
  return 0;
}
