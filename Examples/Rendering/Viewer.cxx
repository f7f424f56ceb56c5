// SPDX-License-Identifier: BSD-3-Clause
// An interactive viewer: a .vtu file (or, without one, the paper's Figure 8
// mesh) drawn by vtkCurvedQuadraticVolumeMapper beside an outline, with
// trackball interaction. Rotating re-casts the rays with the same mesh tables:
// while the mouse drags, the mapper casts fewer rays (AutoAdjustSampleDistances)
// to keep up with the interactor's DesiredUpdateRate, and the still frame
// drawn when the button is released is full resolution.
//   Viewer [mesh.vtu [ARRAY]] [--screenshot out.png]
// --screenshot renders one frame offscreen, writes it and exits (for tests).
// Bad input is one line on stderr and exit status 1, before any window opens.
#include "cqExampleErrors.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkInteractorStyleTrackballCamera.h"
#include "vtkNew.h"
#include "vtkOutlineFilter.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPolyDataMapper.h"
#include "vtkRenderWindow.h"
#include "vtkRenderWindowInteractor.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <iostream>
#include <string>

int main(int argc, char* argv[])
{
  const char* const usage = "usage: Viewer [mesh.vtu [ARRAY]] [--screenshot out.png]\n";
  std::string file, array, screenshot;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h")
    {
      std::cout << usage
                << "  shows point array ARRAY of mesh.vtu (default: its scalars, or the paper's\n"
                   "  Figure 8 mesh without a file); --screenshot writes one offscreen frame\n";
      return 0;
    }
    if (a == "--screenshot" && i + 1 < argc)
    {
      screenshot = argv[++i];
    }
    else if (a.compare(0, 1, "-") == 0 || !array.empty())
    {
      std::cerr << usage;
      return 1;
    }
    else if (file.empty())
    {
      file = a;
    }
    else
    {
      array = a;
    }
  }
  vtkNew<cqexample::FirstError> errors;
  errors->Install("Viewer");
  vtkSmartPointer<vtkAlgorithm> source;
  vtkNew<vtkVolumeProperty> property;
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  // The ray spacing follows the render time allowed, between one ray per
  // pixel (still frames) and one per 10 x 10 pixels (the defaults).
  mapper->AutoAdjustSampleDistancesOn();
  if (file.empty())
  {
    auto paper = vtkSmartPointer<vtkCurvedQuadraticPaperSource>::New();
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, property);
    source = paper;
  }
  else
  {
    const std::string unreadable = cqexample::UnreadableVtu(file); // e.g. a legacy .vtk file
    if (!unreadable.empty())
    {
      return cqexample::Fail("Viewer", unreadable);
    }
    auto reader = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    reader->SetFileName(file.c_str());
    reader->Update();
    vtkUnstructuredGrid* grid = reader->GetOutput();
    if (!errors->Message.empty() || grid->GetNumberOfPoints() == 0)
    {
      return cqexample::Fail("Viewer", "cannot read '" + file + "'", errors->Message);
    }
    vtkDataArray* a = array.empty() ? grid->GetPointData()->GetScalars()
                                    : grid->GetPointData()->GetArray(array.c_str());
    if (!a && array.empty() && grid->GetPointData()->GetNumberOfArrays() > 0)
    {
      a = grid->GetPointData()->GetArray(0);
    }
    if (!a)
    {
      return cqexample::Fail("Viewer",
        (array.empty() ? std::string("no point array") : "no point array '" + array + "'") +
          " to show in '" + file + "'");
    }
    double range[2];
    a->GetRange(range, -1);
    vtkNew<vtkColorTransferFunction> color;
    color->AddRGBPoint(range[0], 0, 0, 1);
    color->AddRGBPoint(range[1], 1, 0, 0);
    vtkNew<vtkPiecewiseFunction> opacity;
    opacity->AddPoint(range[0], 0.0);
    opacity->AddPoint(range[1], 0.6);
    property->SetColor(color);
    property->SetScalarOpacity(opacity);
    property->SetScalarOpacityUnitDistance(0.02 * grid->GetLength());
    mapper->SetScalarModeToUsePointFieldData();
    mapper->SelectScalarArray(a->GetName());
    source = reader;
  }
  mapper->SetInputConnection(source->GetOutputPort());
  vtkNew<vtkVolume> volume;
  volume->SetMapper(mapper);
  volume->SetProperty(property);

  vtkNew<vtkOutlineFilter> outline; // opaque geometry the volume composites with
  outline->SetInputConnection(source->GetOutputPort());
  vtkNew<vtkPolyDataMapper> outlineMapper;
  outlineMapper->SetInputConnection(outline->GetOutputPort());
  vtkNew<vtkActor> outlineActor;
  outlineActor->SetMapper(outlineMapper);

  errors->PrintErrors = true; // from here on, a failing display is reported as it happens

  vtkNew<vtkRenderer> renderer;
  renderer->AddVolume(volume);
  renderer->AddActor(outlineActor);
  renderer->ResetCamera();
  renderer->GetActiveCamera()->Elevation(25);
  renderer->GetActiveCamera()->Azimuth(30);
  vtkNew<vtkRenderWindow> window;
  window->SetSize(500, 400);
  window->AddRenderer(renderer);
  if (!screenshot.empty())
  {
    window->SetOffScreenRendering(1);
    window->SetDesiredUpdateRate(0.0001); // a still frame: full resolution
    window->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    vtkNew<vtkPNGWriter> writer;
    writer->SetInputConnection(grab->GetOutputPort());
    writer->SetFileName(screenshot.c_str());
    writer->Write();
    if (!errors->Message.empty() || writer->GetErrorCode() != 0)
    {
      return cqexample::Fail(
        "Viewer", "cannot save a frame to '" + screenshot + "'", errors->Message);
    }
    return 0;
  }
  vtkNew<vtkRenderWindowInteractor> interactor;
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  interactor->SetInteractorStyle(style);
  // VTK's defaults, said here because the mapper lives by them: 15 frames per
  // second while dragging, and 0.0001 (10000 s per frame, so full
  // resolution) when the interaction ends.
  interactor->SetDesiredUpdateRate(15.0);
  interactor->SetStillUpdateRate(0.0001);
  interactor->SetRenderWindow(window);
  window->Render();
  interactor->Start();
  return 0;
}
