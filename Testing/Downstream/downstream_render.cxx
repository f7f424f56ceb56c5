// Built against the installed tree only: vtkCurvedQuadraticVolumeMapper draws
// the paper's twisted mesh in an offscreen render window (an X display is
// needed), or, with --no-window, is linked and constructed only.
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkImageData.h"
#include "vtkInteractorStyleTrackballCamera.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkUnsignedCharArray.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"

#include <cstdio>
#include <string>

int main(int argc, char* argv[])
{
  vtkNew<vtkCurvedQuadraticPaperSource> source;
  source->SetSceneToTwistedCubes();
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  mapper->SetInputConnection(source->GetOutputPort());
  vtkNew<vtkInteractorStyleTrackballCamera> style; // what a viewer would use
  if (argc > 1 && std::string(argv[1]) == "--no-window")
  {
    std::printf("downstream_render: %s constructed\n", mapper->GetClassName());
    return 0;
  }

  vtkNew<vtkVolumeProperty> property;
  vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(
    vtkCurvedQuadraticPaperSource::TWISTED_CUBES, property);
  vtkNew<vtkVolume> volume;
  volume->SetMapper(mapper);
  volume->SetProperty(property);
  vtkNew<vtkRenderer> renderer;
  renderer->AddVolume(volume);
  renderer->SetBackground(0, 0, 0);
  renderer->ResetCamera();
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetSize(160, 120);
  window->AddRenderer(renderer);
  window->Render();

  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->Update();
  auto* rgb = vtkUnsignedCharArray::SafeDownCast(grab->GetOutput()->GetPointData()->GetScalars());
  vtkIdType lit = 0;
  const vtkIdType n = rgb ? rgb->GetNumberOfTuples() : 0;
  for (vtkIdType i = 0; i < n; ++i)
  {
    lit +=
      rgb->GetTypedComponent(i, 0) + rgb->GetTypedComponent(i, 1) + rgb->GetTypedComponent(i, 2) >
      0;
  }
  // The mesh fills a good part of the reset view; a broken mapper leaves the
  // window black.
  if (n != 160 * 120 || lit < n / 20)
  {
    std::fprintf(stderr, "downstream_render: %lld of %lld pixels drawn\n",
      static_cast<long long>(lit), static_cast<long long>(n));
    return 1;
  }
  std::printf("downstream_render: %lld of %lld pixels drawn by %s\n", static_cast<long long>(lit),
    static_cast<long long>(n), mapper->GetClassName());
  return 0;
}
