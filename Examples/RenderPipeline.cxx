// SPDX-License-Identifier: BSD-3-Clause
// The shortest pipeline: a .vtu file -> exact volume rendering -> PNG.
//   RenderPipeline mesh.vtu ARRAY out.png
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLUnstructuredGridReader.h"

int main(int argc, char* argv[])
{
  if (argc != 4)
  {
    std::cerr << "usage: RenderPipeline mesh.vtu ARRAY out.png\n";
    return 1;
  }
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(argv[1]);
  reader->Update();
  double range[2];
  reader->GetOutput()->GetPointData()->GetArray(argv[2])->GetRange(range, -1);

  vtkNew<vtkColorTransferFunction> color; // blue to red over the range
  color->AddRGBPoint(range[0], 0, 0, 1);
  color->AddRGBPoint(range[1], 1, 0, 0);
  vtkNew<vtkPiecewiseFunction> opacity; // a ramp
  opacity->AddPoint(range[0], 0.0);
  opacity->AddPoint(range[1], 0.6);
  vtkNew<vtkVolumeProperty> property;
  property->SetColor(color);
  property->SetScalarOpacity(opacity);
  property->SetScalarOpacityUnitDistance(0.02 * reader->GetOutput()->GetLength());

  vtkNew<vtkCurvedQuadraticRayCaster> caster; // no camera: the whole mesh seen from +z
  caster->SetInputConnection(reader->GetOutputPort());
  caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, argv[2]);
  caster->SetVolumeProperty(property);
  caster->SetImageSize(640, 480);
  caster->Update();
  caster->GetOutput()->GetPointData()->SetActiveScalars("Colors");

  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(caster->GetOutputPort());
  writer->SetFileName(argv[3]);
  writer->Write();
  return caster->GetOutput()->GetNumberOfPoints() > 0 ? 0 : 1;
}
