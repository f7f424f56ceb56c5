// SPDX-License-Identifier: BSD-3-Clause
// A cut shown in a render window: mesh -> exact cutting plane -> colours ->
// vtkImageActor, rendered offscreen and saved as PNG.
//   CutPipeline [mesh.vtu ARRAY] out.png
// Without a file: the paper's twisted mesh and its field "f".
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkImageActor.h"
#include "vtkImageMapToColors.h"
#include "vtkImageMapper3D.h"
#include "vtkLookupTable.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkWindowToImageFilter.h"
#include "vtkXMLUnstructuredGridReader.h"

int main(int argc, char* argv[])
{
  if (argc != 2 && argc != 4)
  {
    std::cerr << "usage: CutPipeline [mesh.vtu ARRAY] out.png\n";
    return 1;
  }
  vtkSmartPointer<vtkAlgorithm> source = vtkSmartPointer<vtkCurvedQuadraticPaperSource>::New();
  const char* array = "f";
  if (argc == 4)
  {
    auto reader = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    reader->SetFileName(argv[1]);
    source = reader;
    array = argv[2];
  }
  vtkNew<vtkCurvedQuadraticCutter> cutter; // default: the plane z = centre of the bounds
  cutter->SetInputConnection(source->GetOutputPort());
  cutter->AddArrayName(array);
  cutter->SetResolution(400, 400);

  vtkNew<vtkLookupTable> lut;
  lut->SetTableRange(0, 0.6);
  lut->SetHueRange(0.667, 0.0); // blue to red
  vtkNew<vtkImageMapToColors> colors;
  colors->SetInputConnection(cutter->GetOutputPort());
  colors->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, array);
  colors->SetLookupTable(lut);
  colors->SetOutputFormatToRGB();

  vtkNew<vtkImageActor> actor;
  actor->GetMapper()->SetInputConnection(colors->GetOutputPort());
  vtkNew<vtkRenderer> renderer;
  renderer->AddActor(actor);
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetSize(400, 400);
  window->AddRenderer(renderer);
  colors->Update();
  renderer->ResetCamera();
  window->Render();

  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(grab->GetOutputPort());
  writer->SetFileName(argv[argc - 1]);
  writer->Write();
  return 0;
}
