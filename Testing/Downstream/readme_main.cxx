// Runs the C++ snippet of the README's "Using the filters" (compiled as written
// into cqReadmeSnippet by RunDownstream.cmake) on what it takes as given: a
// "result.vtu" with a point array "pressure" in the working folder, a camera
// and a volume property. Fails on any VTK error and unless the snippet wrote
// CQ_SNIPPET_PNG, an image of the mesh.
#include "vtkCurvedQuadraticPaperSource.h"

#include "vtkCamera.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkOutputWindow.h"
#include "vtkPNGReader.h"
#include "vtkPointData.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLUnstructuredGridWriter.h"

#include <cstdio>

void cqReadmeSnippet(vtkCamera* camera, vtkVolumeProperty* property);

namespace
{
/// Counts VTK's errors (still printing them): the snippet must raise none.
class CountErrors : public vtkOutputWindow
{
public:
  static CountErrors* New() { VTK_STANDARD_NEW_BODY(CountErrors); }
  vtkTypeMacro(CountErrors, vtkOutputWindow);
  void DisplayErrorText(const char* text) override
  {
    ++this->Errors;
    this->vtkOutputWindow::DisplayErrorText(text);
  }
  int Errors = 0;
};
} // namespace

int main()
{
  vtkNew<CountErrors> errors;
  vtkOutputWindow::SetInstance(errors);
  const int scene = vtkCurvedQuadraticPaperSource::TWISTED_CUBES;
  vtkNew<vtkCurvedQuadraticPaperSource> paper;
  paper->SetScene(scene);
  paper->Update();
  paper->GetOutput()->GetPointData()->GetScalars()->SetName("pressure");
  vtkNew<vtkXMLUnstructuredGridWriter> mesh;
  mesh->SetInputData(paper->GetOutput());
  mesh->SetFileName("result.vtu");
  vtkNew<vtkCamera> camera;
  vtkCurvedQuadraticPaperSource::ConfigureCamera(scene, camera);
  vtkNew<vtkVolumeProperty> property;
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(scene, property);
  if (!mesh->Write())
  {
    std::fprintf(stderr, "readme_snippet: cannot write result.vtu\n");
    return 1;
  }

  cqReadmeSnippet(camera, property);

  vtkNew<vtkPNGReader> png;
  if (!png->CanReadFile(CQ_SNIPPET_PNG))
  {
    std::fprintf(stderr, "readme_snippet: the snippet wrote no PNG '%s'\n", CQ_SNIPPET_PNG);
    return 1;
  }
  png->SetFileName(CQ_SNIPPET_PNG);
  png->Update();
  vtkDataArray* rgb = png->GetOutput()->GetPointData()->GetScalars();
  vtkIdType lit = 0;
  for (vtkIdType i = 0; rgb && i < rgb->GetNumberOfTuples(); ++i)
  {
    lit += rgb->GetComponent(i, 0) + rgb->GetComponent(i, 1) + rgb->GetComponent(i, 2) > 0;
  }
  if (errors->Errors > 0 || !rgb || lit < rgb->GetNumberOfTuples() / 100)
  {
    std::fprintf(stderr, "readme_snippet: %d VTK errors, %lld pixels of the mesh in '%s'\n",
      errors->Errors, static_cast<long long>(lit), CQ_SNIPPET_PNG);
    return 1;
  }
  int dims[3];
  png->GetOutput()->GetDimensions(dims);
  std::printf("readme_snippet: %s, %d x %d, %lld pixels of the mesh\n", CQ_SNIPPET_PNG, dims[0],
    dims[1], static_cast<long long>(lit));
  return 0;
}
