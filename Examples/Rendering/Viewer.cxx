// SPDX-License-Identifier: BSD-3-Clause
// An interactive viewer: a .vtu file (or, without one, the paper's Figure 8
// mesh) drawn by vtkCurvedQuadraticVolumeMapper beside an outline, with
// trackball interaction. Rotating re-casts the rays with the same mesh tables.
//   Viewer [mesh.vtu [ARRAY]] [--screenshot out.png]
// --screenshot renders one frame offscreen, writes it and exits (for tests).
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

#include <string>

int main(int argc, char* argv[])
{
  std::string file, array, screenshot;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--screenshot" && i + 1 < argc)
    {
      screenshot = argv[++i];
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
  vtkSmartPointer<vtkAlgorithm> source;
  vtkNew<vtkVolumeProperty> property;
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  if (file.empty())
  {
    auto paper = vtkSmartPointer<vtkCurvedQuadraticPaperSource>::New();
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
      vtkCurvedQuadraticPaperSource::TWISTED_CUBES, property);
    source = paper;
  }
  else
  {
    auto reader = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    reader->SetFileName(file.c_str());
    reader->Update();
    vtkUnstructuredGrid* grid = reader->GetOutput();
    vtkDataArray* a = array.empty() ? grid->GetPointData()->GetScalars()
                                    : grid->GetPointData()->GetArray(array.c_str());
    if (!a && grid->GetPointData()->GetNumberOfArrays() > 0)
    {
      a = grid->GetPointData()->GetArray(0);
    }
    if (!a)
    {
      std::cerr << "Viewer: no point array to show in " << file << "\n";
      return 1;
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
    window->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    vtkNew<vtkPNGWriter> writer;
    writer->SetInputConnection(grab->GetOutputPort());
    writer->SetFileName(screenshot.c_str());
    writer->Write();
    return 0;
  }
  vtkNew<vtkRenderWindowInteractor> interactor;
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  interactor->SetInteractorStyle(style);
  interactor->SetRenderWindow(window);
  window->Render();
  interactor->Start();
  return 0;
}
