// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticCutter
 * @brief   Exact resampling of a cutting plane through curved quadratic
 *          tetrahedra, by rays that lie in the plane (Wiley et al. 2004, sec. 7-10).
 *
 * Input port 0: a vtkUnstructuredGrid of quadratic tetrahedra (the cell types
 * of vtkCurvedQuadraticRayCaster). Output: a vtkImageData of dimensions
 * (nx, ny, 1) covering the rectangle given, as vtkPlaneSource does, by an
 * origin and two points: sample (i, j) lies at
 *   Origin + i / (nx - 1) (Point1 - Origin) + j / (ny - 1) (Point2 - Origin).
 * The image's origin, spacing and direction matrix say the same; the two
 * axes must be orthogonal (relative tolerance 1e-9), else it is an error.
 *
 * Point data of the output: every numeric point array of the input, resampled
 * with its name and number of components (the element's own interpolant at
 * the sample, through the exact inverse of the curved map), every numeric cell
 * array as the containing element's value, and "vtkValidPointMask" (char: 1
 * inside the mesh, 0 outside where all values are 0), as vtkProbeFilter
 * does. AddArrayName() restricts the arrays.
 *
 * Default rectangle (when none was set): the plane z = centre of the mesh's
 * bounds (those of the points its tetrahedra use), covering the bounds' x-y
 * extent; default resolution 256 x 256.
 * SetPlane() takes a vtkPlane instead: the rectangle is then the smallest one
 * in that plane covering the projection of those bounds (axes from the
 * normal and the coordinate axis least parallel to it), computed per update.
 * Only an explicit rectangle is published in RequestInformation (ORIGIN,
 * SPACING, DIRECTION); the other two depend on the input's bounds, which are
 * known only once the input has executed, and are set on the output data.
 *
 * Method: one ray per row of samples along the first axis; each row's
 * segments through the elements come from the ray caster's intersection code
 * (cqRayTrace.h), so a sample on a shared face or edge belongs to exactly one
 * element (segments are half-open [s0, s1); the mesh's last exit is closed).
 * EXACT (default): values by exact inversion warm-started along the row,
 * equal to the element's interpolant to round-off (<= 1e-10 of the range).
 * PAPER: faces tessellated into TessellationLevel^2 triangles and the
 * parameter curve C(t) of the paper's section 5 per segment (for comparison).
 *
 * Distributed runs (SetController with more than one process; by default the
 * global controller): each rank's input is its own piece of the mesh (any
 * partition of the cells, none on some ranks). The mesh bounds are reduced
 * over the ranks, so the default and plane rectangles are the whole mesh's;
 * each rank samples with its own cells, and the images are reduced on rank 0
 * over a binary tree: a sample found by several ranks (on a face between
 * them) is taken from the one that has it inside a half-open segment, as one
 * process assigns it, else from the lowest rank. Every piece is built in the
 * whole mesh's frame and rows start where they enter the whole mesh's box,
 * so with EXACT the cut equals the one-process cut bit for bit (PAPER: to
 * round-off). Rank 0's output is the cut; the other
 * ranks' outputs are empty. Every non-empty piece must have the same arrays
 * (names, point or cell, components, types); a mismatch is an error naming
 * the rank. Errors are agreed: when a rank fails, every rank reports the same
 * error, naming the failing rank ("rank R of N: ..."), and returns 0.
 *
 * Errors (vtkErrorMacro; returns 0, empty output): bad mesh, Point1 or Point2
 * equal to the origin, collinear or non-orthogonal axes, a resolution below 2
 * or above MaximumNumberOfSamples (default 2^26).
 */
#ifndef vtkCurvedQuadraticCutter_h
#define vtkCurvedQuadraticCutter_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "vtkImageAlgorithm.h"
#include "vtkSmartPointer.h" // for vtkSmartPointer

#include <memory> // for std::unique_ptr
#include <string> // for std::string
#include <vector> // for std::vector

class vtkCharArray;
class vtkImageData;
class vtkMultiProcessController;
class vtkPlane;
class vtkUnstructuredGrid;
namespace cq
{
struct Box3;
struct Vec3;
}

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticCutter : public vtkImageAlgorithm
{
public:
  static vtkCurvedQuadraticCutter* New();
  vtkTypeMacro(vtkCurvedQuadraticCutter, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Methods
  {
    EXACT = 0,
    PAPER = 1,
  };

  ///@{
  /// The rectangle, in the vtkPlaneSource convention. Setting any of them
  /// replaces the default rectangle and a plane given with SetPlane.
  void SetOrigin(double x, double y, double z);
  void SetOrigin(const double p[3]) { this->SetOrigin(p[0], p[1], p[2]); }
  vtkGetVector3Macro(Origin, double);
  void SetPoint1(double x, double y, double z);
  void SetPoint1(const double p[3]) { this->SetPoint1(p[0], p[1], p[2]); }
  vtkGetVector3Macro(Point1, double);
  void SetPoint2(double x, double y, double z);
  void SetPoint2(const double p[3]) { this->SetPoint2(p[0], p[1], p[2]); }
  vtkGetVector3Macro(Point2, double);
  ///@}

  /// The cutting plane from a vtkPlane (origin, normal), covering the bounds.
  /// The filter keeps a reference and reads the plane at each update; its
  /// changes re-execute the filter (GetMTime). Null returns to the default
  /// rectangle; setting a corner replaces the plane.
  void SetPlane(vtkPlane* plane);
  vtkPlane* GetPlane() const;

  /// Also the plane's MTime when one is set.
  vtkMTimeType GetMTime() override;

  ///@{
  /// AbortExecute kept in an atomic: it may be set from another thread while
  /// RequestData runs (vtkAlgorithm's is a plain int in VTK 9.1).
  void SetAbortExecute(vtkTypeBool abort) override;
  vtkTypeBool GetAbortExecute() override;
  ///@}

  ///@{
  /// Samples along the first and second axis (each >= 2; default 256 x 256).
  vtkSetVector2Macro(Resolution, int);
  vtkGetVector2Macro(Resolution, int);
  ///@}

  ///@{
  /// Cap on nx * ny (default 2^26): larger is an error.
  vtkSetMacro(MaximumNumberOfSamples, vtkIdType);
  vtkGetMacro(MaximumNumberOfSamples, vtkIdType);
  ///@}

  ///@{
  /// EXACT (default) or PAPER.
  vtkSetClampMacro(Method, int, EXACT, PAPER);
  vtkGetMacro(Method, int);
  ///@}

  ///@{
  /// PAPER: sub-triangles per face edge (default 20); outside [1, 64]
  /// (vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel) or above its
  /// 2 GiB of tessellated faces, the update is an error.
  vtkSetMacro(TessellationLevel, int);
  vtkGetMacro(TessellationLevel, int);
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
  /// Arrays to resample (point or cell arrays, by name). Empty (default): all
  /// numeric arrays with a value per point (cell); others are skipped with a
  /// warning. A resampled array holding NaN or Inf is an error naming the point
  /// or cell (interpolation would spread it): leave such an array out here.
  void AddArrayName(const char* name);
  void ClearArrayNames();
  int GetNumberOfArrayNames() const;
  ///@}

  /// Bounds of the points the last update's elements use (xmin, xmax, ...):
  /// unused points and the cells it left out (lower-dimensional, unsupported,
  /// invalid) do not count. What the default view and rectangle frame; a unit
  /// box before a successful update.
  void GetMeshBounds(double bounds[6]) const;
  /// How many times the mesh tables and BVH were built (cache test).
  vtkIdType GetNumberOfMeshBuilds() const;
  /// Elements visited by the last update (those whose segments held samples;
  /// this rank's in a distributed run).
  vtkIdType GetLastNumberOfElementsTouched() const;

  ///@{
  /// The processes of a distributed run (see above). The constructor takes
  /// vtkMultiProcessController::GetGlobalController(); nullptr or one process
  /// cuts alone.
  virtual void SetController(vtkMultiProcessController*);
  vtkGetObjectMacro(Controller, vtkMultiProcessController);
  ///@}

protected:
  vtkCurvedQuadraticCutter();
  ~vtkCurvedQuadraticCutter() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  // Distributed runs: asks the input for this rank's piece (rank of N).
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  enum RectangleModes
  {
    DEFAULT_RECTANGLE = 0,
    EXPLICIT_RECTANGLE = 1,
    PLANE_RECTANGLE = 2,
  };
  int RectangleMode = DEFAULT_RECTANGLE;
  double Origin[3] = { 0, 0, 0 };
  double Point1[3] = { 1, 0, 0 };
  double Point2[3] = { 0, 1, 0 };
  vtkSmartPointer<vtkPlane> Plane; // PLANE_RECTANGLE
  int Resolution[2] = { 256, 256 };
  vtkIdType MaximumNumberOfSamples = vtkIdType(1) << 26;
  int Method = EXACT;
  int TessellationLevel; // cq::TraceOptions' default, set by the constructor
  bool SkipUnsupportedCells = false;
  bool SkipInvalidCells = false;
  std::vector<std::string> ArrayNames;
  vtkMultiProcessController* Controller = nullptr;

private:
  vtkCurvedQuadraticCutter(const vtkCurvedQuadraticCutter&) = delete;
  void operator=(const vtkCurvedQuadraticCutter&) = delete;

  /// The rectangle of the current mode; `bounds`: the mesh's (default and
  /// plane modes). False for a zero or non-finite plane normal.
  bool ComputeRectangle(const double bounds[6], double o[3], double p1[3], double p2[3]);

  struct vtkSource;
  // RequestData's steps: the settings, the rectangle (origin o, axes U and V
  // in world coordinates, checked), the arrays to resample, the rows, and the
  // output's geometry and arrays.
  bool CheckSettings();
  bool CheckRectangle(const double bounds[6], double o[3], cq::Vec3& O, cq::Vec3& U, cq::Vec3& V);
  int CutDistributed(vtkMultiProcessController* controller, vtkInformationVector** inputVector,
    vtkImageData* output);
  bool CollectArrays(vtkUnstructuredGrid* input, std::vector<vtkSource>& sources);
  // box: the control points' box in the mesh's frame (null: this mesh's);
  // markClosed: mask 2 for samples inside only by a closed end.
  vtkSmartPointer<vtkCharArray> CutRows(const cq::Vec3& O, const cq::Vec3& U, const cq::Vec3& V,
    std::vector<vtkSource>& sources, const cq::Box3* box = nullptr, bool markClosed = false);
  void SetOutputGeometry(vtkImageData* output, const double o[3], const cq::Vec3& U,
    const cq::Vec3& V, std::vector<vtkSource>& sources, vtkCharArray* mask);

  struct vtkInternals;
  std::unique_ptr<vtkInternals> Internals;
};

#endif
