// SPDX-License-Identifier: BSD-3-Clause
#include "cqMapperFrameRate.h"

#include "vtkCurvedQuadraticVolumeMapper.h"

#include "vtkCamera.h"
#include "vtkMath.h"
#include "vtkNew.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace
{
double Median(std::vector<double> values)
{
  if (values.empty())
  {
    return 0;
  }
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

/// Seconds one Render() of the window takes.
double TimeRender(vtkRenderWindow* window)
{
  const auto start = std::chrono::steady_clock::now();
  window->Render();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}

//------------------------------------------------------------------------------
MapperFrameRate MeasureMapperFrameRate(vtkUnstructuredGrid* mesh, vtkVolumeProperty* property,
  int width, int height, int frames, vtkCamera* camera)
{
  MapperFrameRate result;
  result.Width = width;
  result.Height = height;
  if (!mesh || !property || width < 1 || height < 1 || frames < 1)
  {
    return result;
  }
  vtkNew<vtkCurvedQuadraticVolumeMapper> mapper;
  mapper->SetInputData(mesh);
  mapper->AutoAdjustSampleDistancesOn();
  vtkNew<vtkVolume> volume;
  volume->SetMapper(mapper);
  volume->SetProperty(property);
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(0, 0, 0);
  renderer->AddVolume(volume);
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(0);
  window->SetSize(width, height);
  window->AddRenderer(renderer);

  vtkCamera* view = renderer->GetActiveCamera();
  if (camera)
  {
    view->DeepCopy(camera);
  }
  else
  {
    // The ray caster's default view (docs/design.md, "The ray contract").
    double b[6];
    mesh->GetBounds(b);
    const double c[3] = { 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]) };
    const double r = std::max(0.5 *
        std::sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) +
          (b[5] - b[4]) * (b[5] - b[4])),
      1e-300);
    view->SetFocalPoint(c);
    view->SetPosition(c[0], c[1], c[2] + r / std::sin(vtkMath::RadiansFromDegrees(15.0)));
    view->SetViewUp(0, 1, 0);
    view->SetViewAngle(30);
  }

  // Untimed: builds the mesh tables and the BVH.
  const double stillRate = 0.0001, interactiveRate = 15;
  window->SetDesiredUpdateRate(stillRate);
  renderer->ResetCameraClippingRange();
  window->Render();
  if (mapper->GetNumberOfRayCasts() < 1)
  {
    return result; // the mapper's error was reported
  }
  // A new view, or the still render would reuse the image.
  view->Azimuth(2);
  renderer->ResetCameraClippingRange();
  result.StillSeconds = TimeRender(window);

  window->SetDesiredUpdateRate(interactiveRate);
  std::vector<double> seconds, distances;
  const vtkIdType castsBefore = mapper->GetNumberOfRayCasts();
  for (int frame = 0; frame < frames; ++frame)
  {
    view->Azimuth(2);
    renderer->ResetCameraClippingRange(); // as the interactor styles do
    seconds.push_back(TimeRender(window));
    distances.push_back(mapper->GetImageSampleDistance());
  }
  result.InteractiveCasts = mapper->GetNumberOfRayCasts() - castsBefore;
  window->SetDesiredUpdateRate(stillRate);
  window->Render();
  result.FinalStillImageSampleDistance = mapper->GetImageSampleDistance();

  result.Frames = frames;
  result.InteractiveMedianSeconds = Median(seconds);
  result.InteractiveFps =
    result.InteractiveMedianSeconds > 0 ? 1 / result.InteractiveMedianSeconds : 0;
  result.MedianImageSampleDistance = Median(distances);
  return result;
}
