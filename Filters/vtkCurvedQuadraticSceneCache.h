// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticSceneCache
 * @brief   Everything a filter keeps between updates: the mesh tables, the
 *          trace scene (face BVH), the scalar field and its tables, and the
 *          build counter.
 *
 * Each part is rebuilt only when what it depends on changed: the mesh tables
 * and the BVH when the mesh (or the skip options) did, the field when its
 * array or the mesh did, the field tables when the field did. Builds run their
 * per-element loops through vtkSMPTools, report progress on the filter and
 * stop soon after its AbortExecute flag is set; an aborted build caches
 * nothing. Errors and the intake's warnings go to the filter with
 * vtkErrorWithObjectMacro / vtkWarningWithObjectMacro.
 */
#ifndef vtkCurvedQuadraticSceneCache_h
#define vtkCurvedQuadraticSceneCache_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "vtkCurvedQuadraticCompositeInput.h"
#include "vtkCurvedQuadraticIntake.h"

#include "cqFieldTables.h"
#include "cqTraceScene.h"
#include "cqTypes.h"

#include "vtkType.h"

#include <cstddef>
#include <vector>

class vtkAbstractArray;
class vtkAlgorithm;
class vtkDataObject;
class vtkUnstructuredGrid;

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticSceneCache
{
public:
  /// Share of a filter's progress that a mesh and BVH build reports, when one
  /// happens in the update ([0, kBuildProgressShare]); the work after it then
  /// reports in [GetProgressAfterBuild(), 1].
  static constexpr double kBuildProgressShare = 0.25;

  /**
   * The grid the filter works on: `input` itself, or the appended leaves of a
   * composite input (vtkCurvedQuadraticCompositeInput, cached). nullptr, with
   * an error on `alg`, for no input, another data type or a leaf that is not
   * a vtkUnstructuredGrid.
   */
  vtkUnstructuredGrid* ResolveInput(vtkAlgorithm* alg, vtkDataObject* input);

  /**
   * Mesh tables and trace scene up to date with `input` (in the local frame
   * at `origin`, world coordinates, when given: cq::MeshOptions::Origin;
   * else at the centre of its bounds). False when the mesh
   * cannot be used (an error was reported on `alg`) or the build was aborted
   * (no message: the filter returns 1 with an empty output).
   */
  bool UpdateMesh(vtkAlgorithm* alg, vtkUnstructuredGrid* input, bool skipUnsupported,
    bool skipInvalid, const double* origin = nullptr);

  /**
   * The scalar field from `array` (input array 0 of `alg`, found with
   * GetInputAbstractArrayToProcess, with its association) as Bezier
   * coefficients; with `tables`, also its FieldTables. A missing,
   * non-numeric or empty array is an error; an abort during the tables
   * returns false without one.
   */
  bool UpdateField(vtkAlgorithm* alg, vtkAbstractArray* array, int association, int vectorMode,
    int component, bool tables);

  /// Most memory the paper's method may spend on tessellated faces (2 GiB):
  /// its cost grows as TessellationLevel^2 per curved face.
  static constexpr size_t kMaximumTessellationBytes = size_t(2) << 30;

  /// Tessellates the curved faces for the paper's method (cached per level).
  /// False, with an error on `alg` naming the memory it would take, when that
  /// is above kMaximumTessellationBytes.
  bool PrepareTessellation(vtkAlgorithm* alg, int level);
  /// The largest TessellationLevel the filters accept (the kernel's is 1000):
  /// a ray tests up to level^2 triangles per curved face it meets, so a
  /// 64 x 64 image of 10 elements at 64 takes ~0.2 s, at 1000 minutes.
  static constexpr int kMaximumTessellationLevel = 64;

  /// Whether `level` is a TessellationLevel the paper's method accepts
  /// ([cq::kMinTessellationLevel, kMaximumTessellationLevel]); if not, the
  /// error is reported on `alg`.
  static bool CheckTessellationLevel(vtkAlgorithm* alg, int level);

  const cq::Mesh& GetMesh() const { return this->Intake.GetMesh(); }
  const cq::TraceScene& GetScene() const { return this->Scene; }
  const std::vector<double>& GetField() const { return this->Intake.GetField(); }
  /// The last UpdateMesh failed only because no tetrahedron is left to draw
  /// (none in the input, or all skipped): an empty piece of a distributed mesh.
  bool NoTetrahedra() const { return this->Intake.GetReport().NoTetrahedra; }
  /// Range of the field's Bezier coefficients (it bounds the field).
  const double* GetFieldRange() const { return this->Intake.GetFieldRange(); }
  double GetFieldScale() const { return this->Intake.GetFieldScale(); }
  const cq::FieldTables& GetFieldTables() const { return this->Tables; }
  /// The mesh's node bounds as VTK bounds (xmin, xmax, ...); a unit box when empty.
  void GetBounds(double bounds[6]) const;
  /// Where the filter's progress goes on after this update's builds.
  double GetProgressAfterBuild() const { return this->ProgressAfterBuild; }
  vtkIdType GetNumberOfMeshBuilds() const { return this->MeshBuilds; }
  /// Bytes held by the mesh tables, the scene, the field's coefficients and
  /// its tables.
  size_t GetMemoryBytes() const;

private:
  vtkCurvedQuadraticCompositeInput Input;
  vtkCurvedQuadraticIntake Intake;
  cq::TraceScene Scene;
  bool SceneValid = false;
  vtkIdType MeshBuilds = 0;
  cq::FieldTables Tables;
  bool TablesValid = false;
  vtkMTimeType TablesFieldTime = 0;
  double ProgressAfterBuild = 0;
};

#endif
