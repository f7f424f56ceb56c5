// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticVolumeMapper
 * @brief   Volume mapper for curved quadratic tetrahedra, rendered exactly on the CPU.
 *
 * Add it to a vtkVolume with a vtkVolumeProperty in any vtkRenderer. Each
 * Render() ray casts the input (a vtkUnstructuredGrid of the cell types of
 * vtkCurvedQuadraticRayCaster) with one vtkCurvedQuadraticRayCaster kept for
 * the mapper's lifetime, so its mesh tables and BVH are built once and reused
 * for every camera; only a changed mesh rebuilds them.
 *
 * The image has the viewport's size in pixels and follows the renderer's
 * active camera: its rays are those of the data-to-clip matrix OpenGL draws
 * the geometry with (the camera's projection and model-view matrices times
 * the vtkVolume's matrix; docs/design.md, "The ray contract"), so every
 * camera setting (perspective or parallel, WindowCenter, ViewShear,
 * UseHorizontalViewAngle, off-axis and explicit projections, model, user and
 * user-view transforms) and any invertible volume matrix (shear, non-uniform
 * scale and mirrors included) place the volume where VTK places the other
 * props. A singular or non-finite matrix is warned about once and the volume
 * is not drawn. Lengths (SampleDistance, the opacity unit distance) are in
 * data units, as the ray caster reads them. As in the ray caster, rays are not clipped by
 * the camera's clipping range (only by opaque geometry).
 *
 * Opaque geometry already drawn in the renderer: with
 * IntermixIntersectingGeometry on (default), the viewport's depth buffer is
 * read, every pixel's depth unprojected to the point it shows, and the
 * pixel's ray stops there (vtkCurvedQuadraticRayCaster::SetRayLengths), as
 * vtkUnstructuredGridVolumeRayCastMapper does. The premultiplied RGBA result
 * is then composited over the viewport's colour buffer on the CPU:
 * out = rgba + (1 - alpha) * framebuffer. Translucent geometry is not sorted
 * with the volume (it is already in the colour buffer and is seen behind it).
 *
 * The ray casting is skipped when nothing it depends on changed (camera,
 * viewport, depth buffer, property, input, settings): the previous image is
 * composited again. A mapper shared by several renderers casts once per
 * renderer and frame; the mesh tables are still built once.
 *
 * Scalars: ScalarMode and SelectScalarArray are honoured
 * (Default: point scalars, else cell scalars; UsePointData, UseCellData;
 * UsePointFieldData / UseCellFieldData with an array name or index). Vector
 * arrays and other settings: GetRayCaster() (SetVectorMode, skip options,
 * statistics). Only COMPOSITE_BLEND is supported; clipping planes and the
 * property's shading are not applied (warned once).
 *
 * Errors (vtkErrorMacro on the mapper; the ray caster's messages are passed
 * on as the mapper's, "Ray caster: ...", and its executive's generic
 * "returned failure" note is dropped): no input, an input that is not a
 * vtkUnstructuredGrid, no scalars, a bad mesh or transfer function, a
 * degenerate camera, a render window that cannot read or write pixels. The
 * volume is then not drawn; nothing else in the window is affected.
 */
#ifndef vtkCurvedQuadraticVolumeMapper_h
#define vtkCurvedQuadraticVolumeMapper_h

#include "CurvedQuadraticRenderingModule.h" // for export macro
#include "vtkNew.h"                         // for vtkNew
#include "vtkUnstructuredGridVolumeMapper.h"

#include <string> // for std::string
#include <vector> // for std::vector

class vtkCallbackCommand;
class vtkCamera;
class vtkCurvedQuadraticRayCaster;
class vtkGarbageCollector;
class vtkObject;
class vtkRenderer;
class vtkUnsignedCharArray;
class vtkUnstructuredGrid;
class vtkVolume;

class CURVEDQUADRATICRENDERING_EXPORT vtkCurvedQuadraticVolumeMapper
  : public vtkUnstructuredGridVolumeMapper
{
public:
  static vtkCurvedQuadraticVolumeMapper* New();
  vtkTypeMacro(vtkCurvedQuadraticVolumeMapper, vtkUnstructuredGridVolumeMapper);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /**
   * WARNING: INTERNAL METHOD - NOT INTENDED FOR GENERAL USE
   * Ray casts the input for the renderer's viewport and composites the image
   * over what the renderer has drawn so far.
   */
  void Render(vtkRenderer* ren, vtkVolume* vol) override;

  /**
   * The ray caster doing the work (never null): its accuracy settings,
   * vector mode, skip options and statistics (GetNumberOfMeshBuilds,
   * GetLastNumberOfHits ...). Its output is the last ray-cast image. Do not
   * change its input, camera, volume property, image size, ray lengths or
   * input array: Render() sets them.
   */
  vtkCurvedQuadraticRayCaster* GetRayCaster();

  ///@{
  /// The ray caster's accuracy settings (see vtkCurvedQuadraticRayCaster).
  void SetMethod(int method);
  int GetMethod();
  void SetMethodToExact();
  void SetMethodToPaper();
  void SetMethodToSampled();
  void SetTessellationLevel(int level);
  int GetTessellationLevel();
  void SetSampleDistance(double distance);
  double GetSampleDistance();
  void SetFieldTolerance(double tolerance);
  double GetFieldTolerance();
  void SetIntegrationTolerance(double tolerance);
  double GetIntegrationTolerance();
  void SetTerminationTransmittance(double transmittance);
  double GetTerminationTransmittance();
  ///@}

  ///@{
  /// Stop rays at the opaque geometry of the depth buffer (default on). Off:
  /// the whole volume is composited over the colour buffer.
  vtkSetMacro(IntermixIntersectingGeometry, bool);
  vtkGetMacro(IntermixIntersectingGeometry, bool);
  vtkBooleanMacro(IntermixIntersectingGeometry, bool);
  ///@}

  /// Number of ray casts done by Render() (a re-composited image is not one).
  vtkGetMacro(NumberOfRayCasts, vtkIdType);

protected:
  vtkCurvedQuadraticVolumeMapper();
  ~vtkCurvedQuadraticVolumeMapper() override;

  void ReportReferences(vtkGarbageCollector* collector) override;

  bool IntermixIntersectingGeometry = true;
  vtkIdType NumberOfRayCasts = 0;

private:
  vtkCurvedQuadraticVolumeMapper(const vtkCurvedQuadraticVolumeMapper&) = delete;
  void operator=(const vtkCurvedQuadraticVolumeMapper&) = delete;

  /// The ray caster's camera: the renderer's data-to-clip matrix for this volume.
  bool UpdateRayCamera(vtkRenderer* ren, vtkVolume* vol);
  /// The rays' lengths to the depth buffer's geometry, handed to the ray caster.
  void UpdateRayLengths(int width, int height);
  bool ForwardScalarSelection(vtkUnstructuredGrid* input);
  void WarnOnce(unsigned int flag, const std::string& text);
  /// vtkErrorMacro(text), unless it is the last error reported and neither
  /// the input, the mapper nor the volume property changed since (a render
  /// loop repeats a failure on every frame; it is said once).
  void ReportError(const std::string& text);
  static void RelayMessage(vtkObject* caller, unsigned long event, void* self, void* text);

  // Shares the mapper's input, so it is in the pipeline's reference loop:
  // a plain pointer reported to the garbage collector (see ReportReferences).
  vtkCurvedQuadraticRayCaster* RayCaster = nullptr;
  vtkNew<vtkCamera> RayCamera;             // the view in data coordinates
  vtkNew<vtkMatrix4x4> RayProjection;      // its explicit projection
  vtkNew<vtkCallbackCommand> MessageRelay; // ray caster messages -> this mapper
  std::vector<float> DepthBuffer;          // viewport depth, window coordinates
  std::vector<float> RayLengths;           // last lengths given to the ray caster
  vtkNew<vtkUnsignedCharArray> Pixels;     // colour buffer, RGBA
  bool RayLengthsSet = false;
  std::string ForwardedArray; // scalar selection last forwarded
  int ForwardedAssociation = -1;
  int ForwardedAttribute = -1;
  unsigned int WarningsGiven = 0; // bits of the warnings given once
  // The MTimes of the input, the mapper and the property at this Render, and
  // at the last error reported (with its text).
  vtkMTimeType RenderKey[3] = { 0, 0, 0 };
  vtkMTimeType LastErrorKey[3] = { 0, 0, 0 };
  std::string LastError;
};

#endif
