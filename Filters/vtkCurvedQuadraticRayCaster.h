// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticRayCaster
 * @brief   Direct volume rendering of curved quadratic tetrahedra into a vtkImageData.
 *
 * Input port 0: a vtkUnstructuredGrid of VTK_QUADRATIC_TETRA, 10-point
 * VTK_LAGRANGE_TETRAHEDRON or VTK_BEZIER_TETRAHEDRON cells (curved), or
 * VTK_TETRA (straight, linear field). Lower-dimensional cells are left out
 * with a warning; other 3D cells are an error unless SkipUnsupportedCells.
 *
 * Output: a vtkImageData of dimensions (W, H, 1) with point arrays
 * - "RGBA" (float, 4 components): the premultiplied emission-absorption
 *   integral along each pixel's ray, unclamped, alpha = 1 - transmittance;
 * - "Colors" (unsigned char, 4 components): RGBA over Background, for PNG;
 * - "Depth" (float, distance from the ray origin to the first mesh hit, the
 *   first iso crossing with ISOSURFACE_BLEND or the surface with SURFACE,
 *   -1 on a miss) when ComputeDepth is on; "SegmentCount" (int, element segments
 *   along the ray) when ComputeSegmentCounts is on.
 *
 * Rays and compositing follow docs/design.md exactly: pixel (i, j) has NDC
 * ((i + 0.5) / W * 2 - 1, (j + 0.5) / H * 2 - 1), and its ray is the line
 * of points the camera's projection times model-view matrix (the matrices
 * VTK draws geometry with, aspect W / H) maps there, so every camera setting
 * applies: WindowCenter, ViewShear, UseHorizontalViewAngle, off-axis and
 * explicit projections, user, user-view and model transforms. Perspective
 * rays start at the camera position, parallel rays on the camera plane; rays
 * are not clipped by the clipping range. Opacity a of the scalar opacity function is
 * the opacity of a slab of the property's unit distance u: extinction
 * sigma = -ln(1 - a) / u; colour c * sigma is emitted.
 *
 * Methods (SetMethod):
 * - EXACT (default): ray/face intersections refined to round-off on the true
 *   quadratic patches, the exact field along each segment (the Taylor series
 *   of the segment's curve in parameter space, or a polynomial fit through
 *   exact inversions where the series converges too slowly), and the
 *   integral split at every opacity node and colour corner, so narrow peaks
 *   are never missed; every pixel's RGBA error is within MaximumError.
 * - PAPER: Wiley et al. 2004: curved faces tessellated into
 *   TessellationLevel^2 triangles, the parameter curve from ray tangents, the
 *   quadratic functional fit (eq. 13), uniform samples every SampleDistance.
 * - SAMPLED: exact segments and field, uniform samples every SampleDistance.
 *
 * What is left out: flat faces are intersected as triangles; elements whose
 * field range maps to zero opacity are treated as empty space, their faces
 * never intersected (the image is the same bit for bit; with ComputeDepth or
 * ComputeSegmentCounts every element is traced, as those report them all, and
 * so it is with PAPER, as published: its tessellated faces can disagree with
 * the true elements, and leaving some out could then move a segment);
 * segments whose fitted field stays where the opacity is 0 are skipped without
 * integration; a ray stops once its
 * transmittance is below TerminationTransmittance (see there); Depth and SegmentCount cost
 * nothing unless asked for; the mesh tables and the face BVH are rebuilt only when the mesh
 * changes.
 *
 * Transfer functions: component 0 of the volume property, RGB colour
 * (GetRGBTransferFunction) or gray, and the scalar opacity. Nodes with a
 * midpoint other than 0.5 or a sharpness other than 0, and colour spaces
 * other than RGB, are not piecewise linear: they are resampled at 64 points
 * per node interval, refined until linear interpolation is within 0.05 x
 * MaximumError of VTK's curve.
 *
 * Light: iso surfaces and the surface representation are always lit, and
 * COMPOSITE_BLEND volumes when the property's Shade is on (EXACT only; with
 * PAPER or SAMPLED ShadeOn is an error): one headlight (a directional light
 * along the view direction, the central pixel's ray), two-sided Blinn-Phong
 * with the property's Ambient, Diffuse, Specular and SpecularPower
 * (vtkVolumeProperty's defaults 0.1, 0.7, 0.2 and 10 without one) and the
 * exact normal: the patch's for surfaces, grad f = J^-T grad_xi f for iso
 * surfaces and volumes. A lit volume emits c(f) D + S instead of c(f), with
 * D = Ambient + Diffuse max(0, n.l) and S = Specular max(0, n.h)^power (white),
 * within MaximumError: the gradient along each segment piece is fitted
 * through exact inversions, and the shading evaluated from it at every
 * quadrature node. The gradient opacity (when the property has one and it is
 * not disabled) multiplies the opacity by its value at |grad f|, lit or not.
 *
 * Errors (vtkErrorMacro, the filter returns 0 and the output is empty):
 * bad mesh (see vtkCurvedQuadraticIntake), a missing, non-numeric or empty
 * scalar array, a degenerate camera (position at the focal point, view-up
 * parallel to the view direction, view angle outside (0, 180), parallel scale
 * <= 0, a singular projection), an image size <= 0 or above MaximumNumberOfPixels, bad accuracy
 * settings. The next update with good settings succeeds.
 *
 * Threads: vtkSMPTools over 8 x 8 pixel tiles; every pixel is computed alone, so
 * the image is bit-for-bit the same for any number of threads.
 *
 * Distributed runs (SetController with more than one process; by default the
 * global controller, as vtkPProbeFilter has it): each rank's input is its own
 * piece of the mesh, any partition of the cells (interleaved, non-convex, or
 * none at all on some ranks). The mesh bounds and the field's range are
 * reduced over the ranks, so the default view and transfer function are the
 * whole mesh's. Each rank casts every pixel through its own cells and keeps
 * each ray's runs of consecutive segments as fragments (where the run starts,
 * its premultiplied colour and transmittance); the fragments of one ray from
 * different ranks are disjoint, so sorted and composited "over" they give the
 * one-process integral. A ray's share of MaximumError is taken from its chord
 * through the whole mesh's bounds (every rank knows it), so the contract holds
 * for the assembled image; the result is within 2 MaximumError of the
 * one-process image (both are within MaximumError of the exact integral).
 * Fragments go by direct send to the rank owning their band of image rows
 * (H / N rows each), which composites them; the bands are gathered on rank 0.
 * Rank 0's output is the finished image; the others' outputs are empty. Each
 * rank sends at most MaximumNumberOfFragments per pixel: beyond that its
 * farther runs are composited into one (exact unless another rank's cells lie
 * between them; such pixels are counted and warned about). Early ray
 * termination is per rank: a rank keeps tracing behind another rank's opaque
 * fragments (work lost, not accuracy). The intensity projections send their
 * running extreme or mean per pixel instead; the surface representation the
 * nearest hit, after the ranks have matched the faces between their pieces
 * (the same three corner points) and left them out, so the surface is the
 * whole mesh's from any camera, inside the mesh too.
 * Errors are agreed: when a rank fails, every rank reports the same error,
 * naming the failing rank ("rank R of N: ..."), and returns 0; an abort on
 * any rank ends the render on all.
 */
#ifndef vtkCurvedQuadraticRayCaster_h
#define vtkCurvedQuadraticRayCaster_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "vtkImageAlgorithm.h"

#include <memory> // for std::unique_ptr

class vtkCamera;
class vtkImageData;
class vtkMultiProcessController;
class vtkVolumeProperty;

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticRayCaster : public vtkImageAlgorithm
{
public:
  static vtkCurvedQuadraticRayCaster* New();
  vtkTypeMacro(vtkCurvedQuadraticRayCaster, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Methods
  {
    EXACT = 0,
    PAPER = 1,
    SAMPLED = 2,
  };
  enum VectorModes
  {
    MAGNITUDE = 0,
    COMPONENT = 1,
  };
  /// vtkVolumeMapper's BlendModes values (the ones this filter supports).
  enum BlendModes
  {
    COMPOSITE_BLEND = 0,
    MAXIMUM_INTENSITY_BLEND = 1,
    MINIMUM_INTENSITY_BLEND = 2,
    AVERAGE_INTENSITY_BLEND = 3,
    ISOSURFACE_BLEND = 5,
  };
  /// What is drawn: the volume (BlendMode says how) or the mesh's surface.
  enum Representations
  {
    VOLUME = 0,
    SURFACE = 1,
  };

  /// The smallest FieldTolerance and IntegrationTolerance overrides accepted.
  static constexpr double kMinimumTolerance = 1e-13;
  /// The range of MaximumError.
  static constexpr double kMinimumMaximumError = 1e-8;
  static constexpr double kMaximumMaximumError = 1e-1;
  /// The smallest SampleDistance accepted (PAPER, SAMPLED), as a fraction of
  /// the mesh's diagonal: at most 5000 samples along it (10x the default's),
  /// so a 64 x 64 image takes at most ~0.3 s (2 threads).
  static constexpr double kMinimumSampleFraction = 2e-4;
  /// The largest TessellationLevel (both filters; the PAPER method): a ray
  /// tests up to its square of triangles per curved face it meets.
  static constexpr int kMaximumTessellationLevel = 64;

  ///@{
  /// The view. Without a camera the mesh is seen whole from +z (a 30 degree
  /// perspective camera fitted to the bounds, like vtkRenderer::ResetCamera).
  void SetCamera(vtkCamera* camera);
  vtkGetObjectMacro(Camera, vtkCamera);
  ///@}

  ///@{
  /// Transfer functions. Without one: a gray ramp over the field's range with
  /// opacity rising from 0 to 1 and a unit distance of 1/10 of the diagonal.
  void SetVolumeProperty(vtkVolumeProperty* property);
  vtkGetObjectMacro(VolumeProperty, vtkVolumeProperty);
  ///@}

  ///@{
  /// Image width and height in pixels (default 256 x 256).
  vtkSetVector2Macro(ImageSize, int);
  vtkGetVector2Macro(ImageSize, int);
  ///@}

  ///@{
  /// Cap on W x H (default 2^26, i.e. 1 GiB of RGBA floats): larger is an error.
  vtkSetMacro(MaximumNumberOfPixels, vtkIdType);
  vtkGetMacro(MaximumNumberOfPixels, vtkIdType);
  ///@}

  ///@{
  /// Background under "Colors", RGB in [0, 1] (default black; values outside
  /// are clamped when the bytes are written).
  vtkSetVector3Macro(Background, double);
  vtkGetVector3Macro(Background, double);
  ///@}

  ///@{
  /// EXACT (default), PAPER or SAMPLED; see the class description.
  vtkSetClampMacro(Method, int, EXACT, SAMPLED);
  vtkGetMacro(Method, int);
  void SetMethodToExact() { this->SetMethod(EXACT); }
  void SetMethodToPaper() { this->SetMethod(PAPER); }
  void SetMethodToSampled() { this->SetMethod(SAMPLED); }
  ///@}

  ///@{
  /// PAPER: sub-triangles per face edge (default 20, the paper's 400 per face);
  /// outside [1, 64] (vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel:
  /// a ray's work grows as the level's square), or when the tessellated faces
  /// would take more than vtkCurvedQuadraticSceneCache's 2 GiB (the memory
  /// grows as the level's square times the curved faces), the render is an error.
  vtkSetMacro(TessellationLevel, int);
  vtkGetMacro(TessellationLevel, int);
  ///@}

  ///@{
  /// PAPER, SAMPLED: distance between samples in world units; 0 (default)
  /// means 1/500 of the mesh diagonal. Below kMinimumSampleFraction (2e-4) of
  /// the diagonal the render is an error (a ray's work stays bounded).
  vtkSetMacro(SampleDistance, double);
  vtkGetMacro(SampleDistance, double);
  ///@}

  ///@{
  /// EXACT: the bound on every pixel's premultiplied RGBA error against the
  /// exact emission-absorption integral (docs/design.md, "The accuracy
  /// contract"), in [1e-8, 1e-1] (else the render is an error); default
  /// 1e-3, a quarter of an 8-bit level. The work falls as it loosens: it is
  /// shared out into the integration's tolerance (half), the field fit's
  /// (0.4, through the transfer function's slopes and each ray's length in
  /// the mesh), the resampling of transfer functions that are not piecewise
  /// linear and the light left behind where a ray stops early. PAPER and
  /// SAMPLED have no error bound (their accuracy is set by TessellationLevel
  /// and SampleDistance).
  vtkSetMacro(MaximumError, double);
  vtkGetMacro(MaximumError, double);
  ///@}

  ///@{
  /// EXACT, expert overrides of what MaximumError derives (0, the default:
  /// derived; the bound then no longer holds as stated): the accuracy of the
  /// field along a segment relative to the field's range, and the absolute
  /// tolerance of each ray's RGBA integral, shared out among the ray's
  /// segments by length. Non-zero values must be >= kMinimumTolerance (1e-13;
  /// else the render is an error): below it neither can be met in double
  /// precision and the work to try grows without end. The field is fitted no
  /// closer than its own rounding, 64 ulps of its largest magnitude (a field
  /// whose range is a few ulps, like solver noise on a constant, to its range).
  vtkSetMacro(FieldTolerance, double);
  vtkGetMacro(FieldTolerance, double);
  vtkSetMacro(IntegrationTolerance, double);
  vtkGetMacro(IntegrationTolerance, double);
  ///@}

  ///@{
  /// Rays stop once their transmittance is below this (default 1e-6) and,
  /// with EXACT, below 0.05 x MaximumError / the brightest colour (so the
  /// light left behind stays within its share); outside [0, 1) the render is
  /// an error. 0 stops only where the rest of the ray cannot matter: below
  /// 1e-3 x the integration tolerance (EXACT, as each segment already stops)
  /// or where the transmittance underflows (PAPER, SAMPLED).
  vtkSetMacro(TerminationTransmittance, double);
  vtkGetMacro(TerminationTransmittance, double);
  ///@}

  ///@{
  /// How a ray becomes a pixel, vtkVolumeMapper's values (default
  /// COMPOSITE_BLEND). Other values (ADDITIVE_BLEND, SLICE_BLEND) make the
  /// render an error; all but COMPOSITE_BLEND need Method EXACT.
  /// - COMPOSITE_BLEND: the emission-absorption integral.
  /// - MAXIMUM_INTENSITY_BLEND, MINIMUM_INTENSITY_BLEND,
  ///   AVERAGE_INTENSITY_BLEND: the exact largest, smallest or mean (by
  ///   length) field value f* along the ray's path through the mesh, through
  ///   the transfer functions: premultiplied RGBA = (a c(f*), a) with a the
  ///   scalar opacity at f* (not per unit distance). Within MaximumError.
  /// - ISOSURFACE_BLEND: the values of the volume property's
  ///   GetIsoSurfaceValues() (none is an error; one outside the field's range
  ///   a warning). Every crossing of the exact field through a value c is a
  ///   layer of opacity a(c) and colour c(c), lit with the exact gradient
  ///   normal; layers are composited front to back, so with a(c) = 1 the
  ///   first is opaque and the ray stops there, with less nested shells show
  ///   through one another. Crossings are polished on the exact field to
  ///   1e-12 of the mesh's diagonal; "Depth" is the first one's distance.
  vtkSetMacro(BlendMode, int);
  vtkGetMacro(BlendMode, int);
  void SetBlendModeToComposite() { this->SetBlendMode(COMPOSITE_BLEND); }
  void SetBlendModeToMaximumIntensity() { this->SetBlendMode(MAXIMUM_INTENSITY_BLEND); }
  void SetBlendModeToMinimumIntensity() { this->SetBlendMode(MINIMUM_INTENSITY_BLEND); }
  void SetBlendModeToAverageIntensity() { this->SetBlendMode(AVERAGE_INTENSITY_BLEND); }
  void SetBlendModeToIsoSurface() { this->SetBlendMode(ISOSURFACE_BLEND); }
  ///@}

  ///@{
  /// VOLUME (default) or SURFACE: the exact curved boundary of the mesh (the
  /// faces used by one element), first hit per pixel, opaque, lit with the
  /// patch's exact normal; coloured by the scalar field through the colour
  /// transfer function, or in SurfaceColor when there is no scalar array (a
  /// mesh without data renders this way). BlendMode is then not used.
  vtkSetClampMacro(Representation, int, VOLUME, SURFACE);
  vtkGetMacro(Representation, int);
  void SetRepresentationToVolume() { this->SetRepresentation(VOLUME); }
  void SetRepresentationToSurface() { this->SetRepresentation(SURFACE); }
  ///@}

  ///@{
  /// SURFACE: the colour without a scalar array (default white).
  vtkSetVector3Macro(SurfaceColor, double);
  vtkGetVector3Macro(SurfaceColor, double);
  ///@}

  ///@{
  /// SURFACE: draw the element edges on the surface (the quadratic edge
  /// curves of its faces, default off), EdgeWidth pixels wide (default 1;
  /// <= 0 with EdgeVisibility on is an error), anti-aliased over one pixel
  /// from the distance to the edge in the face's own parameters, in
  /// EdgeColor (default black).
  vtkSetMacro(EdgeVisibility, bool);
  vtkGetMacro(EdgeVisibility, bool);
  vtkBooleanMacro(EdgeVisibility, bool);
  vtkSetMacro(EdgeWidth, double);
  vtkGetMacro(EdgeWidth, double);
  vtkSetVector3Macro(EdgeColor, double);
  vtkGetVector3Macro(EdgeColor, double);
  ///@}

  ///@{
  /// Vector arrays: MAGNITUDE (default) or COMPONENT VectorComponent (default
  /// 0; a component the array does not have is an error).
  vtkSetClampMacro(VectorMode, int, MAGNITUDE, COMPONENT);
  vtkGetMacro(VectorMode, int);
  vtkSetMacro(VectorComponent, int);
  vtkGetMacro(VectorComponent, int);
  ///@}

  ///@{
  /// Leave out unsupported 3D cells / inverted elements with a warning
  /// instead of failing (default off).
  vtkSetMacro(SkipUnsupportedCells, bool);
  vtkGetMacro(SkipUnsupportedCells, bool);
  vtkBooleanMacro(SkipUnsupportedCells, bool);
  vtkSetMacro(SkipInvalidCells, bool);
  vtkGetMacro(SkipInvalidCells, bool);
  vtkBooleanMacro(SkipInvalidCells, bool);
  ///@}

  ///@{
  /// Extra output arrays "Depth" and "SegmentCount" (default off).
  vtkSetMacro(ComputeDepth, bool);
  vtkGetMacro(ComputeDepth, bool);
  vtkBooleanMacro(ComputeDepth, bool);
  vtkSetMacro(ComputeSegmentCounts, bool);
  vtkGetMacro(ComputeSegmentCounts, bool);
  vtkBooleanMacro(ComputeSegmentCounts, bool);
  ///@}

  ///@{
  /// Per-ray depth limit in world units along each ray (default: none). Used by
  /// the volume mapper to stop rays at opaque geometry: when set, a W x H
  /// buffer of distances (row-major, j = 0 the bottom row) is read each render.
  /// Lengths must be >= 0 (+inf: no limit), and w x h must equal ImageSize;
  /// otherwise the render is an error. A null buffer (or w, h <= 0) clears them.
  void SetRayLengths(const float* lengths, int w, int h);
  ///@}

  /// Statistics of the last render: hits, segments, skipped segments, field
  /// evaluations, and the rays the exact method's face walk left to
  /// intersecting every face (edges, vertices, grazing rays, a camera inside
  /// the mesh). Handy for the benchmark and the "leave out" tests.
  vtkIdType GetLastNumberOfHits() const;
  vtkIdType GetLastNumberOfSegments() const;
  vtkIdType GetLastNumberOfSkippedSegments() const;
  vtkIdType GetLastNumberOfFieldEvaluations() const;
  vtkIdType GetLastNumberOfWalkFallbacks() const;
  /// Bounds of the points the last update's elements use (xmin, xmax, ...):
  /// unused points and the cells it left out (lower-dimensional, unsupported,
  /// invalid) do not count. What the default view and rectangle frame; a unit
  /// box before a successful update.
  void GetMeshBounds(double bounds[6]) const;
  /// How many times the mesh tables and BVH were built (cache test).
  vtkIdType GetNumberOfMeshBuilds() const;
  /// Bytes held by the mesh tables plus the acceleration structure.
  size_t GetAccelerationMemory() const;

  ///@{
  /// The processes of a distributed run (see above). The constructor takes
  /// vtkMultiProcessController::GetGlobalController(); nullptr or one process
  /// renders alone.
  virtual void SetController(vtkMultiProcessController*);
  vtkGetObjectMacro(Controller, vtkMultiProcessController);
  ///@}

  ///@{
  /// Distributed runs: the most fragments a rank sends for one pixel
  /// (default 16, in [1, 65535]); see above for what happens beyond.
  vtkSetClampMacro(MaximumNumberOfFragments, int, 1, 65535);
  vtkGetMacro(MaximumNumberOfFragments, int);
  ///@}

  /// Distributed runs, this rank's part of the last render: fragments sent
  /// (after merging), bytes sent to other ranks (fragments and image bands),
  /// pixels whose fragments were merged. 0 for one process.
  vtkIdType GetLastNumberOfFragments() const;
  vtkIdType GetLastNumberOfBytesSent() const;
  vtkIdType GetLastNumberOfMergedPixels() const;

  /// The output follows the camera and the volume property (and its transfer functions).
  vtkMTimeType GetMTime() override;

  ///@{
  /// AbortExecute kept in an atomic: it may be set from another thread while
  /// RequestData runs (vtkAlgorithm's is a plain int in VTK 9.1).
  void SetAbortExecute(vtkTypeBool abort) override;
  vtkTypeBool GetAbortExecute() override;
  ///@}

protected:
  vtkCurvedQuadraticRayCaster();
  ~vtkCurvedQuadraticRayCaster() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  // Distributed runs: asks the input for this rank's piece (rank of N).
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  vtkCamera* Camera = nullptr;
  vtkVolumeProperty* VolumeProperty = nullptr;
  int ImageSize[2] = { 256, 256 };
  vtkIdType MaximumNumberOfPixels = vtkIdType(1) << 26;
  double Background[3] = { 0, 0, 0 };
  int Method = EXACT;
  // The kernel's defaults (cq::TraceOptions), set by the constructor.
  int TessellationLevel;
  double SampleDistance = 0;
  double MaximumError;
  double FieldTolerance;
  double IntegrationTolerance;
  double TerminationTransmittance;
  int VectorMode = MAGNITUDE;
  int VectorComponent = 0;
  bool SkipUnsupportedCells = false;
  bool SkipInvalidCells = false;
  bool ComputeDepth = false;
  bool ComputeSegmentCounts = false;
  int BlendMode = COMPOSITE_BLEND;
  int Representation = VOLUME;
  double SurfaceColor[3] = { 1, 1, 1 };
  bool EdgeVisibility = false;
  double EdgeWidth = 1;
  double EdgeColor[3] = { 0, 0, 0 };
  vtkMultiProcessController* Controller = nullptr;
  int MaximumNumberOfFragments = 16;

private:
  vtkCurvedQuadraticRayCaster(const vtkCurvedQuadraticRayCaster&) = delete;
  // RequestData's steps.
  bool CheckSettings();
  bool CheckRayLengths();
  bool GatherIsoValues(const double range[2]);
  struct vtkFrame;
  // The mesh and field of this rank's input (none when `empty`); 0: ok,
  // 1: aborted, 2: failed (as vtkCurvedQuadraticDistributed::Status).
  int PrepareMesh(vtkInformationVector** inputVector, bool allowEmpty, bool& empty);
  // What every ray reads, from the (whole mesh's) bounds and field range.
  bool PrepareFrame(
    vtkFrame& frame, const double bounds[6], const double range[2], double diagonal, bool empty);
  int RenderDistributed(vtkMultiProcessController* controller, vtkInformationVector** inputVector,
    vtkImageData* output);
  template <typename Functor>
  void RenderTiles(Functor& tiles, vtkIdType tilesY, double progress0);

  void operator=(const vtkCurvedQuadraticRayCaster&) = delete;

  struct vtkInternals;
  std::unique_ptr<vtkInternals> Internals;
};

#endif
