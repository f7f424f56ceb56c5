// SPDX-License-Identifier: BSD-3-Clause
// A cut shown in a render window: mesh -> exact cutting plane -> colours ->
// vtkImageActor, rendered offscreen and saved as PNG.
//   CutPipeline [mesh.vtu ARRAY] out.png
// Without a file: the paper's twisted mesh and its field "f". Bad input is one
// line on stderr and exit status 1, before any window is opened.
#include "cqExampleErrors.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkImageActor.h"
#include "vtkImageData.h"
#include "vtkImageMapToColors.h"
#include "vtkImageMapper3D.h"
#include "vtkLookupTable.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPointData.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkSmartPointer.h"
#include "vtkWindowToImageFilter.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <iostream>
#include <string>

int main(int argc, char* argv[])
{
  const char* const usage = "usage: CutPipeline [mesh.vtu ARRAY] out.png\n";
  if (cqexample::WantsHelp(argc, argv))
  {
    std::cout
      << usage
      << "  cuts point array ARRAY of mesh.vtu (default: the paper's twisted mesh, \"f\")\n"
         "  with the plane z = centre of its bounds and saves the rendered cut as out.png\n";
    return 0;
  }
  if (argc != 2 && argc != 4)
  {
    std::cerr << usage;
    return 1;
  }
  vtkNew<cqexample::FirstError> errors;
  errors->Install("CutPipeline");

  vtkSmartPointer<vtkAlgorithm> source = vtkSmartPointer<vtkCurvedQuadraticPaperSource>::New();
  const char* array = "f";
  if (argc == 4)
  {
    const std::string unreadable = cqexample::UnreadableVtu(argv[1]); // e.g. a legacy .vtk file
    if (!unreadable.empty())
    {
      return cqexample::Fail("CutPipeline", unreadable);
    }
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
  // The cut is computed before a window is opened: bad input never needs a display.
  colors->Update();
  if (!errors->Message.empty() || !cutter->GetOutput()->GetPointData()->GetArray(array))
  {
    return cqexample::Fail("CutPipeline",
      std::string("cannot cut ") +
        (argc == 4 ? "'" + std::string(argv[1]) + "'" : "the paper's mesh") + " by point array '" +
        array + "'",
      errors->Message);
  }

  errors->PrintErrors = true; // from here on, a failing display is reported as it happens

  vtkNew<vtkImageActor> actor;
  actor->GetMapper()->SetInputConnection(colors->GetOutputPort());
  vtkNew<vtkRenderer> renderer;
  renderer->AddActor(actor);
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetSize(400, 400);
  window->AddRenderer(renderer);
  renderer->ResetCamera();
  window->Render();

  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(grab->GetOutputPort());
  writer->SetFileName(argv[argc - 1]);
  writer->Write();
  if (writer->GetErrorCode() != 0)
  {
    return cqexample::Fail(
      "CutPipeline", std::string("cannot write '") + argv[argc - 1] + "'", errors->Message);
  }
  return 0;
}
