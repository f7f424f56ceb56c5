// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticIntake
 * @brief   Pipeline glue shared by the ray caster and the cutter: a
 *          vtkUnstructuredGrid to the kernel's element table, cached.
 *
 * The table (cq::Mesh: Bezier control points in a local frame, shape flags,
 * face adjacency) is rebuilt only when the grid's geometry or topology
 * (vtkUnstructuredGrid::GetMeshMTime), its rational weights (the point data's
 * RationalWeights array: identity and MTime) or the intake options change, not
 * when a field, a camera or a transfer function does. Field coefficients are cached
 * separately per array and MTime.
 *
 * Not a vtkObject: the owning filter reports errors with its own vtkErrorMacro,
 * so messages name the filter the user called.
 */
#ifndef vtkCurvedQuadraticIntake_h
#define vtkCurvedQuadraticIntake_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "cqMesh.h"

#include "vtkType.h"

#include <string>
#include <vector>

class vtkDataArray;
class vtkUnstructuredGrid;

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticIntake
{
public:
  /// How a multi-component array becomes a scalar (vtkSmartVolumeMapper's VectorMode).
  enum VectorModes
  {
    MAGNITUDE = 0,
    COMPONENT = 1,
  };

  /**
   * Brings the element table up to date with `grid`. Returns false with
   * `error` set when the mesh cannot be used; `warnings` gets what was left out.
   * `rebuilt` says whether the table was (re)built by this call. `ctx`
   * (optional): threads, progress and cancellation of the build (cq::BuildMesh);
   * a cancelled build returns false with error "cancelled" and caches nothing.
   */
  bool UpdateMesh(vtkUnstructuredGrid* grid, const cq::MeshOptions& options, std::string& error,
    std::vector<std::string>& warnings, bool* rebuilt = nullptr, cq::BuildContext* ctx = nullptr);

  /**
   * Bezier coefficients (10 per element) of a scalar derived from `array`
   * (point data when `cellData` is false, else cell data). Returns false with
   * `error` naming the array and the first bad point or cell.
   */
  bool UpdateField(
    vtkDataArray* array, bool cellData, int vectorMode, int component, std::string& error);

  const cq::Mesh& GetMesh() const { return this->Mesh; }
  const cq::MeshReport& GetReport() const { return this->Report; }
  const std::vector<double>& GetField() const { return this->Field; }
  /// Range of the field's values at the control points (bounds the field),
  /// in the kernel's units: the array's values times GetFieldScale().
  const double* GetFieldRange() const { return this->FieldRange; }
  /// The power of two the kernel's field is the array's values times: 1, or
  /// 2^-k that brings the largest magnitude into [1, 2) when it is beyond
  /// 2^+-500. Transfer-function nodes are scaled alike; exact in binary.
  double GetFieldScale() const { return this->FieldScale; }
  /// Changes whenever GetField() is recomputed.
  vtkMTimeType GetFieldTime() const { return this->FieldStamp; }

  /// Drops all cached state (next update rebuilds).
  void Reset();

private:
  cq::Mesh Mesh;
  cq::MeshReport Report;
  vtkUnstructuredGrid* Grid = nullptr; // identity only, never dereferenced when stale
  vtkMTimeType MeshTime = 0;
  // Rational weights decide which Bezier cells are accepted; GetMeshMTime does
  // not cover point data, so the array's identity and MTime are part of the key.
  vtkDataArray* WeightsArray = nullptr; // identity only
  vtkMTimeType WeightsTime = 0;
  cq::MeshOptions Options;
  bool HaveMesh = false;

  std::vector<double> Field;
  double FieldRange[2] = { 0, 0 };
  double FieldScale = 1;
  vtkDataArray* FieldArray = nullptr;
  vtkMTimeType FieldTime = 0;
  vtkMTimeType FieldMeshTime = 0;
  int FieldKey[3] = { -1, -1, -1 }; // cellData, vectorMode, component
  vtkMTimeType FieldStamp = 0;
};

#endif
