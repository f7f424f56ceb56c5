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
 * Interaction: as vtkUnstructuredGridVolumeRayCastMapper, rays are cast every
 * ImageSampleDistance viewport pixels, and with AutoAdjustSampleDistances
 * (default on) that distance follows the volume's allocated render time,
 * which the render window derives from its DesiredUpdateRate: while the
 * interactor drives the camera (DesiredUpdateRate 15 by default) fewer rays
 * are cast; a still render (StillUpdateRate, 0.0001 by default: 10000 s) is
 * cast at MinimumImageSampleDistance, one ray per pixel by default. Each ray
 * is still exact and follows the ray contract: the cast image is a w x h
 * image whose pixel (i, j) is the ray through viewport position (i d, j d) in
 * pixel-centre units (pixel (0, 0) is the centre of the bottom-left viewport
 * pixel, d = ImageSampleDistance), w = floor((W - 1) / d) + 1 (ceil(W / d)
 * for an integer d), likewise h. For an integer d the cast rays are the
 * full-resolution rays of every d-th viewport pixel, so those pixels are
 * exactly the full-resolution ones. The premultiplied image is resampled
 * bilinearly to the viewport (clamped at the top and right, where up to
 * d - 1 pixels lie beyond the last ray) before it is composited. Below
 * d = 1 the rays sit inside the pixels (position (i + 1/2) d - 1/2) and each
 * pixel is the mean of the rays in it: supersampling.
 *
 * With IntermixIntersectingGeometry, each cast ray's length comes from the
 * depth buffer at its own position (the nearest viewport pixel: the ray's own
 * pixel for an integer d), so opaque geometry cuts every ray. Geometry itself
 * is drawn at full resolution; only the volume's contribution is resampled.
 * Within d pixels of the silhouette of opaque geometry a pixel blends rays
 * that stopped at the geometry with rays that went past it: the volume
 * beside the geometry bleeds up to d - 1 pixels onto it, and just beside the
 * edge the volume is lighter by the same blend. Pixels more than d pixels
 * inside the silhouette show only the volume in front of the geometry, as at
 * full resolution. A still render has none of this.
 *
 * The ray casting is skipped when nothing it depends on changed (camera,
 * viewport, depth buffer, property, input, settings, the image sample
 * distance): the previous image is composited again. While the distance is
 * auto-adjusted it changes with every measured render time, so each
 * interactive frame casts; still renders stay at the minimum and reuse their
 * image. A mapper shared by several renderers casts once per renderer and
 * frame; the mesh tables are still built once.
 *
 * Scalars: ScalarMode and SelectScalarArray are honoured
 * (Default: point scalars, else cell scalars; UsePointData, UseCellData;
 * UsePointFieldData / UseCellFieldData with an array name or index). Vector
 * arrays and other settings: GetRayCaster() (SetVectorMode, skip options,
 * statistics). Clipping planes are not applied (warned once).
 *
 * What is drawn (forwarded to the ray caster, see vtkCurvedQuadraticRayCaster):
 * - Representation VOLUME (default), BlendMode with vtkVolumeMapper's values:
 *   COMPOSITE_BLEND (0, the emission-absorption integral; the property's
 *   shading is not applied to it, warned once), MAXIMUM_INTENSITY_BLEND (1),
 *   MINIMUM_INTENSITY_BLEND (2), AVERAGE_INTENSITY_BLEND (3) and
 *   ISOSURFACE_BLEND (5, the values of the property's GetIsoSurfaceValues(),
 *   lit by a headlight). Other values (ADDITIVE_BLEND 4, SLICE_BLEND 6) are
 *   an error, reported once; the volume is not drawn.
 * - Representation SURFACE: the mesh's exact curved boundary, opaque, lit by
 *   a headlight, coloured by the scalars through the colour transfer
 *   function or in SurfaceColor without scalars (a mesh without arrays draws),
 *   with the element edges when EdgeVisibility is on (EdgeWidth pixels of the
 *   cast image, EdgeColor). BlendMode is not used.
 * Opaque results (SURFACE, iso surfaces of opacity 1) hide what the renderer
 * drew behind them and are hidden by opaque geometry in front of them, as the
 * depth buffer stops every ray.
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
   * GetLastNumberOfHits ...). Its output is the last ray-cast image, one
   * pixel per ray of the sample grid (ImageSampleDistance). Do not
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
  void SetMaximumError(double error);
  double GetMaximumError();
  void SetFieldTolerance(double tolerance);
  double GetFieldTolerance();
  void SetIntegrationTolerance(double tolerance);
  double GetIntegrationTolerance();
  void SetTerminationTransmittance(double transmittance);
  double GetTerminationTransmittance();
  ///@}

  ///@{
  /// The blend modes of vtkVolumeMapper this mapper draws besides the two
  /// its superclass names (SetBlendMode takes vtkVolumeMapper's values).
  void SetBlendModeToMinimumIntensity();
  void SetBlendModeToAverageIntensity();
  void SetBlendModeToIsoSurface();
  ///@}

  /// The ray caster's values.
  enum Representations
  {
    VOLUME = 0,
    SURFACE = 1,
  };

  ///@{
  /// VOLUME (default; BlendMode says how it becomes a pixel) or SURFACE: the
  /// exact curved boundary of the mesh, opaque and lit.
  vtkSetClampMacro(Representation, int, VOLUME, SURFACE);
  vtkGetMacro(Representation, int);
  void SetRepresentationToVolume() { this->SetRepresentation(VOLUME); }
  void SetRepresentationToSurface() { this->SetRepresentation(SURFACE); }
  ///@}

  ///@{
  /// SURFACE: the colour where the input has no scalars (default white).
  vtkSetVector3Macro(SurfaceColor, double);
  vtkGetVector3Macro(SurfaceColor, double);
  ///@}

  ///@{
  /// SURFACE: the element edges (default off), EdgeWidth pixels of the cast
  /// image wide (default 1; outside (0, 1000] with the edges on is an error),
  /// in EdgeColor (default black).
  vtkSetMacro(EdgeVisibility, bool);
  vtkGetMacro(EdgeVisibility, bool);
  vtkBooleanMacro(EdgeVisibility, bool);
  vtkSetMacro(EdgeWidth, double);
  vtkGetMacro(EdgeWidth, double);
  vtkSetVector3Macro(EdgeColor, double);
  vtkGetVector3Macro(EdgeColor, double);
  ///@}

  ///@{
  /// Stop rays at the opaque geometry of the depth buffer (default on). Off:
  /// the whole volume is composited over the colour buffer.
  vtkSetMacro(IntermixIntersectingGeometry, bool);
  vtkGetMacro(IntermixIntersectingGeometry, bool);
  vtkBooleanMacro(IntermixIntersectingGeometry, bool);
  ///@}

  ///@{
  /**
   * Sampling distance in the XY image dimensions, in viewport pixels. Default
   * value of 1 meaning 1 ray cast per pixel. If set to 0.5, 4 rays will be cast
   * per pixel (averaged). If set to 2.0, 1 ray will be cast for every 4 (2 by 2)
   * pixels and the image is interpolated in between. With
   * AutoAdjustSampleDistances on, Render() replaces it with the distance it
   * chooses; read it back after a render for the distance used.
   */
  vtkSetClampMacro(ImageSampleDistance, float, 0.1f, 100.0f);
  vtkGetMacro(ImageSampleDistance, float);
  ///@}

  ///@{
  /**
   * This is the minimum image sample distance allowed when the image sample
   * distance is being automatically adjusted (default 1: still renders are
   * full resolution).
   */
  vtkSetClampMacro(MinimumImageSampleDistance, float, 0.1f, 100.0f);
  vtkGetMacro(MinimumImageSampleDistance, float);
  ///@}

  ///@{
  /**
   * This is the maximum image sample distance allowed when the image sample
   * distance is being automatically adjusted (default 10).
   */
  vtkSetClampMacro(MaximumImageSampleDistance, float, 0.1f, 100.0f);
  vtkGetMacro(MaximumImageSampleDistance, float);
  ///@}

  ///@{
  /**
   * If AutoAdjustSampleDistances is on (default), the ImageSampleDistance
   * will be varied to achieve the allocated render time of this prop
   * (controlled by the desired update rate and any culling in use): each
   * Render() scales the distance of the previous render of this renderer and
   * volume by sqrt(its render time / vol->GetAllocatedRenderTime()), clamped
   * to [MinimumImageSampleDistance, MaximumImageSampleDistance]; the first
   * render uses the minimum. A render that reuses the previous image
   * measures nothing and keeps the time of the cast.
   */
  vtkSetClampMacro(AutoAdjustSampleDistances, vtkTypeBool, 0, 1);
  vtkGetMacro(AutoAdjustSampleDistances, vtkTypeBool);
  vtkBooleanMacro(AutoAdjustSampleDistances, vtkTypeBool);
  ///@}

  /// Number of ray casts done by Render() (a re-composited image is not one).
  vtkGetMacro(NumberOfRayCasts, vtkIdType);

protected:
  vtkCurvedQuadraticVolumeMapper();
  ~vtkCurvedQuadraticVolumeMapper() override;

  void ReportReferences(vtkGarbageCollector* collector) override;

  bool IntermixIntersectingGeometry = true;
  float ImageSampleDistance = 1.0f;
  float MinimumImageSampleDistance = 1.0f;
  float MaximumImageSampleDistance = 10.0f;
  vtkTypeBool AutoAdjustSampleDistances = 1;
  vtkIdType NumberOfRayCasts = 0;
  int Representation = VOLUME;
  double SurfaceColor[3] = { 1, 1, 1 };
  bool EdgeVisibility = false;
  double EdgeWidth = 1;
  double EdgeColor[3] = { 0, 0, 0 };

private:
  vtkCurvedQuadraticVolumeMapper(const vtkCurvedQuadraticVolumeMapper&) = delete;
  void operator=(const vtkCurvedQuadraticVolumeMapper&) = delete;

  /// The ray caster's camera: the renderer's data-to-clip matrix for this
  /// volume, mapped so the cast image's pixel centres are the sample grid's.
  bool UpdateRayCamera(vtkRenderer* ren, vtkVolume* vol);
  /// The sample grid of a width x height viewport at ImageSampleDistance.
  void UpdateSampleGrid(int width, int height);
  /// The rays' lengths to the depth buffer's geometry, handed to the ray caster.
  void UpdateRayLengths(int width, int height);
  /// Upsamples (or averages) the cast image to the viewport and composites
  /// it over `dst`, the viewport's colour buffer (RGBA bytes).
  void CompositeImage(const float* rgba, unsigned char* dst, int width, int height);
  /// The render time of the last cast of (ren, vol); 0 if none.
  double RetrieveRenderTime(vtkRenderer* ren, vtkVolume* vol) const;
  void StoreRenderTime(vtkRenderer* ren, vtkVolume* vol, double seconds);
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
  // The sample grid: ray (i, j) at viewport position (Origin + i Step, ...)
  // in pixel-centre units, GridSize rays; ViewportSize is what it covers.
  int GridSize[2] = { 0, 0 };
  int ViewportSize[2] = { 0, 0 };
  double GridOrigin = 0;
  double GridStep = 1;
  // Resampling taps of every viewport column and row: the cast columns (rows)
  // and weights of viewport column k are those in [TapStart[k], TapStart[k + 1]).
  std::vector<int> TapStart[2];
  std::vector<int> TapIndex[2];
  std::vector<float> TapWeight[2];
  std::vector<float> GridDepth; // the depth buffer at the rays' positions
  std::vector<float> WideRows;  // the cast rows resampled to the viewport's width
  // Render times of the last cast per renderer and volume (compared, never
  // dereferenced).
  struct RenderTime
  {
    const vtkRenderer* Renderer;
    const vtkVolume* Volume;
    double Seconds;
  };
  std::vector<RenderTime> RenderTimes;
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
