// SPDX-License-Identifier: BSD-3-Clause
// The paper's figures: `PaperFigures [output folder] [figure7|figure8|figure12|twisted-cut]`
// writes all of them, or the one named:
//   figure7.png    one curved tetrahedron, 487 x 473, peaks near 0.2, 0.575, 0.725
//   figure8.png    320 twisted tetrahedra, 766 x 717, peaks near 0.2, 0.43, 0.5
//   figure12a.png, figure12b.png (+ .vti)  two cuts through Figure 7's tetrahedron, 652 x 621
//   twisted-cut.png (+ .vti)               a cut of the twisted mesh, 652 x 621
// with the paper's colour map (red, orange, yellow, green, blue over [0, 1]),
// and prints the time of each.
#include "cqExampleErrors.h"
#include "cqExampleUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkCamera.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPointData.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLImageDataWriter.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace
{
double Seconds(std::chrono::steady_clock::time_point t0)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool WritePNG(vtkImageData* image, const std::string& path)
{
  vtkNew<vtkPNGWriter> w;
  w->SetFileName(path.c_str());
  w->SetInputData(image);
  w->Write();
  return w->GetErrorCode() == 0;
}

bool Render(int scene, int w, int h, const std::string& path)
{
  vtkNew<vtkCurvedQuadraticPaperSource> source;
  source->SetScene(scene);
  vtkNew<vtkVolumeProperty> property;
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(scene, property);
  vtkNew<vtkCamera> camera;
  vtkCurvedQuadraticPaperSource::ConfigureCamera(scene, camera);
  vtkNew<vtkCurvedQuadraticRayCaster> caster;
  caster->SetInputConnection(source->GetOutputPort());
  caster->SetCamera(camera);
  caster->SetVolumeProperty(property);
  caster->SetImageSize(w, h);
  const auto t0 = std::chrono::steady_clock::now();
  caster->Update();
  const double dt = Seconds(t0);
  vtkImageData* image = caster->GetOutput();
  if (image->GetNumberOfPoints() == 0)
  {
    return false;
  }
  image->GetPointData()->SetActiveScalars("Colors");
  std::printf("%-18s %4d x %-4d  %.3f s (mesh, BVH and render)\n", path.c_str(), w, h, dt);
  return WritePNG(image, path);
}

/// Cuts the scene with the rectangle (o, p1, p2), writes the paper's colour
/// map of the scalar as PNG (outside: black) and the raw cut as .vti.
bool Cut(int scene, const double o[3], const double p1[3], const double p2[3], double lo, double hi,
  const std::string& base)
{
  vtkNew<vtkCurvedQuadraticPaperSource> source;
  source->SetScene(scene);
  source->Update();
  const char* name = source->GetOutput()->GetPointData()->GetScalars()->GetName();
  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputConnection(source->GetOutputPort());
  cutter->SetOrigin(o);
  cutter->SetPoint1(p1);
  cutter->SetPoint2(p2);
  cutter->SetResolution(652, 621);
  const auto t0 = std::chrono::steady_clock::now();
  cutter->Update();
  const double dt = Seconds(t0);
  vtkImageData* cut = cutter->GetOutput();
  vtkSmartPointer<vtkImageData> png = cqexample::PaperColors(cut, name, 0, lo, hi);
  if (!png)
  {
    return false;
  }
  vtkNew<vtkXMLImageDataWriter> vti;
  vti->SetFileName((base + ".vti").c_str());
  vti->SetInputData(cut);
  std::printf("%-18s  652 x 621   %.4f s (mesh, BVH and cut)\n", (base + ".png").c_str(), dt);
  return WritePNG(png, base + ".png") && vti->Write();
}
} // namespace

int main(int argc, char** argv)
{
  if (cqexample::WantsHelp(argc, argv))
  {
    std::printf("usage: PaperFigures [output folder (default: out)] "
                "[figure7|figure8|figure12|twisted-cut]\n"
                "  writes the paper's figures (all, or the one named) into the folder\n");
    return 0;
  }
  const std::string dir = argc > 1 ? argv[1] : "out";
  const std::string only = argc > 2 ? argv[2] : "";
  auto want = [&](const char* name) { return only.empty() || only == name; };
  if (!only.empty() && !want("figure7") && !want("figure8") && !want("figure12") &&
    !want("twisted-cut"))
  {
    std::fprintf(stderr,
      "PaperFigures: unknown figure '%s' (figure7, figure8, figure12, twisted-cut)\n",
      only.c_str());
    return 1;
  }
  bool ok = true;
  if (want("figure7"))
  {
    ok &=
      Render(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON, 487, 473, dir + "/figure7.png");
  }
  if (want("figure8"))
  {
    ok &= Render(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, 766, 717, dir + "/figure8.png");
  }
  if (want("figure12"))
  {
    // Figure 12: a horizontal cut a third of the way up and a vertical cut
    // through the centroid of Figure 7's tetrahedron (field in [0, 1]).
    const double a0[3] = { -0.1, -0.1, 0.25 }, a1[3] = { 1.1, -0.1, 0.25 },
                 a2[3] = { -0.1, 1.0, 0.25 };
    ok &=
      Cut(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON, a0, a1, a2, 0, 1, dir + "/figure12a");
    const double b0[3] = { -0.1, 0.2887, -0.1 }, b1[3] = { 1.1, 0.2887, -0.1 },
                 b2[3] = { -0.1, 0.2887, 1.0 };
    ok &=
      Cut(vtkCurvedQuadraticPaperSource::FIGURE7_TETRAHEDRON, b0, b1, b2, 0, 1, dir + "/figure12b");
  }
  if (want("twisted-cut"))
  {
    // The twisted mesh at z = 0.1 (field in [0, 0.5625]).
    const double c0[3] = { -0.75, -0.75, 0.1 }, c1[3] = { 0.75, -0.75, 0.1 },
                 c2[3] = { -0.75, 0.75, 0.1 };
    ok &=
      Cut(vtkCurvedQuadraticPaperSource::TWISTED_CUBES, c0, c1, c2, 0, 0.6, dir + "/twisted-cut");
  }
  if (!ok)
  {
    std::fprintf(
      stderr, "PaperFigures: a figure failed (is '%s' a writable folder?)\n", dir.c_str());
    return 1;
  }
  return 0;
}
