// SPDX-License-Identifier: BSD-3-Clause
// The shortest pipeline: a .vtu file -> exact volume rendering -> PNG.
//   RenderPipeline mesh.vtu ARRAY out.png
// Bad input (a missing or non-.vtu file, an unknown point array, a mesh the
// ray caster refuses) is one line on stderr and exit status 1.
#include "cqExampleErrors.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "vtkAssignAttribute.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkDataSetAttributes.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLUnstructuredGridReader.h"

#include <iostream>
#include <string>

int main(int argc, char* argv[])
{
  if (cqexample::WantsHelp(argc, argv))
  {
    std::cout << "usage: RenderPipeline mesh.vtu ARRAY out.png\n"
                 "  renders point array ARRAY of mesh.vtu (640 x 480, seen from +z) into out.png\n";
    return 0;
  }
  if (argc != 4)
  {
    std::cerr << "usage: RenderPipeline mesh.vtu ARRAY out.png\n";
    return 1;
  }
  vtkNew<cqexample::FirstError> errors;
  errors->Install("RenderPipeline");

  const std::string unreadable = cqexample::UnreadableVtu(argv[1]); // e.g. a legacy .vtk file
  if (!unreadable.empty())
  {
    return cqexample::Fail("RenderPipeline", unreadable);
  }
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(argv[1]);
  reader->Update();
  vtkUnstructuredGrid* mesh = reader->GetOutput();
  if (!errors->Message.empty() || mesh->GetNumberOfPoints() == 0)
  {
    return cqexample::Fail(
      "RenderPipeline", std::string("cannot read '") + argv[1] + "'", errors->Message);
  }
  vtkDataArray* field = mesh->GetPointData()->GetArray(argv[2]);
  if (!field)
  {
    std::string names;
    for (int i = 0; i < mesh->GetPointData()->GetNumberOfArrays(); ++i)
    {
      const char* name = mesh->GetPointData()->GetArrayName(i);
      names += std::string(i ? ", " : "") + (name ? name : "(unnamed)");
    }
    return cqexample::Fail("RenderPipeline",
      std::string("no point array '") + argv[2] + "' in '" + argv[1] + "'",
      names.empty() ? "it has none" : "it has " + names);
  }
  double range[2];
  field->GetRange(range, -1);

  vtkNew<vtkColorTransferFunction> color; // blue to red over the range
  color->AddRGBPoint(range[0], 0, 0, 1);
  color->AddRGBPoint(range[1], 1, 0, 0);
  vtkNew<vtkPiecewiseFunction> opacity; // a ramp
  opacity->AddPoint(range[0], 0.0);
  opacity->AddPoint(range[1], 0.6);
  vtkNew<vtkVolumeProperty> property;
  property->SetColor(color);
  property->SetScalarOpacity(opacity);
  property->SetScalarOpacityUnitDistance(0.02 * mesh->GetLength());

  vtkNew<vtkCurvedQuadraticRayCaster> caster; // no camera: the whole mesh seen from +z
  caster->SetInputConnection(reader->GetOutputPort());
  caster->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, argv[2]);
  caster->SetVolumeProperty(property);
  caster->SetImageSize(640, 480);

  caster->Update();
  if (!errors->Message.empty() || caster->GetOutput()->GetNumberOfPoints() == 0)
  {
    return cqexample::Fail(
      "RenderPipeline", std::string("cannot render '") + argv[1] + "'", errors->Message);
  }

  // The PNG writer takes the active scalars: the 8-bit "Colors", not the float "RGBA".
  vtkNew<vtkAssignAttribute> colors;
  colors->SetInputConnection(caster->GetOutputPort());
  colors->Assign("Colors", vtkDataSetAttributes::SCALARS, vtkAssignAttribute::POINT_DATA);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(colors->GetOutputPort());
  writer->SetFileName(argv[3]);
  writer->Write();
  if (!errors->Message.empty() || writer->GetErrorCode() != 0)
  {
    return cqexample::Fail(
      "RenderPipeline", std::string("cannot write '") + argv[3] + "'", errors->Message);
  }
  return 0;
}
