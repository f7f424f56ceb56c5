// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    cqMapperFrameRate.h
 * @brief   Frame rate of vtkCurvedQuadraticVolumeMapper in a render window
 *          while the camera moves, as vtkRenderWindowInteractor drives it.
 *
 * Needs an X display (run under xvfb-run) and an executable that brings
 * VTK::RenderingOpenGL2 (vtk_module_autoinit) and links
 * CurvedQuadratic::Rendering.
 */
#ifndef cqMapperFrameRate_h
#define cqMapperFrameRate_h

class vtkCamera;
class vtkUnstructuredGrid;
class vtkVolumeProperty;

struct MapperFrameRate
{
  double StillSeconds = 0;                  ///< one still render (full resolution), tables built
  double InteractiveMedianSeconds = 0;      ///< median Render() time of the interactive frames
  double InteractiveFps = 0;                ///< 1 / InteractiveMedianSeconds
  double MedianImageSampleDistance = 0;     ///< median distance the frames were cast at
  double FinalStillImageSampleDistance = 0; ///< the still render after the frames (1: full)
  long long InteractiveCasts = 0;           ///< frames that ray cast (each should)
  int Frames = 0;                           ///< interactive frames timed; 0 when rendering failed
  int Width = 0, Height = 0;
};

/**
 * Renders `mesh` (its point scalars) with `property` offscreen at width x
 * height with AutoAdjustSampleDistances on: one untimed render that builds
 * the mesh tables, one timed still render (DesiredUpdateRate 0.0001, VTK's
 * StillUpdateRate), then `frames` timed interactive renders at
 * DesiredUpdateRate 15 (vtkRenderWindowInteractor's default while
 * interacting) with the camera turned 2 degrees about the view-up before
 * each, as a trackball drag would, and a last still render. `camera`: the
 * starting view (copied; default: the ray caster's default view, the mesh
 * whole from +z with a 30 degree view angle).
 */
MapperFrameRate MeasureMapperFrameRate(vtkUnstructuredGrid* mesh, vtkVolumeProperty* property,
  int width, int height, int frames, vtkCamera* camera = nullptr);

#endif
