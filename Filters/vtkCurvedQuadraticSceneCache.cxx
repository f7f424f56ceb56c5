// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticSceneCache.h"

#include "vtkCurvedQuadraticBuildContext.h"

#include "cqTraceOptions.h"

#include "vtkAbstractArray.h"
#include "vtkAlgorithm.h"
#include "vtkDataArray.h"
#include "vtkDataObject.h"
#include "vtkInformation.h"
#include "vtkUnstructuredGrid.h"

#include <string>

//------------------------------------------------------------------------------
vtkUnstructuredGrid* vtkCurvedQuadraticSceneCache::ResolveInput(
  vtkAlgorithm* alg, vtkDataObject* input)
{
  std::string error;
  vtkUnstructuredGrid* grid = this->Input.Resolve(input, error);
  if (!grid)
  {
    vtkErrorWithObjectMacro(alg, << error);
    this->SceneValid = false;
  }
  return grid;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticSceneCache::UpdateMesh(vtkAlgorithm* alg, vtkUnstructuredGrid* input,
  bool skipUnsupported, bool skipInvalid, const double* origin)
{
  this->ProgressAfterBuild = 0.0;
  if (!input)
  {
    vtkErrorWithObjectMacro(alg, "No input: connect a vtkUnstructuredGrid to port 0");
    this->SceneValid = false;
    return false;
  }
  cq::MeshOptions opt;
  opt.SkipUnsupportedCells = skipUnsupported;
  opt.SkipInvalidCells = skipInvalid;
  if (origin)
  {
    opt.HaveOrigin = true;
    opt.Origin = cq::Vec3(origin[0], origin[1], origin[2]);
  }
  std::string error;
  std::vector<std::string> warnings;
  bool rebuilt = false;
  // Mesh tables, then the BVH: about half of a build each (1.31 M twisted tets).
  cq::BuildContext meshCtx =
    vtkCurvedQuadraticBuildContext::Make(alg, 0.0, 0.5 * kBuildProgressShare);
  const bool ok = this->Intake.UpdateMesh(input, opt, error, warnings, &rebuilt, &meshCtx);
  if (meshCtx.Cancelled)
  {
    this->SceneValid = false;
    return false;
  }
  if (rebuilt)
  {
    this->SceneValid = false;
    for (const std::string& w : warnings)
    {
      vtkWarningWithObjectMacro(alg, "Input mesh: " << w);
    }
  }
  if (!ok)
  {
    vtkErrorWithObjectMacro(alg, "Input mesh: " << error);
    this->SceneValid = false;
    return false;
  }
  if (!this->SceneValid)
  {
    // The field tables belong to the old elements.
    this->Tables = cq::FieldTables();
    this->TablesValid = false;
    cq::BuildContext sceneCtx =
      vtkCurvedQuadraticBuildContext::Make(alg, 0.5 * kBuildProgressShare, kBuildProgressShare);
    if (!cq::BuildTraceScene(this->Intake.GetMesh(), this->Scene, &sceneCtx))
    {
      return false; // aborted; SceneValid stays false
    }
    this->SceneValid = true;
    ++this->MeshBuilds;
    this->ProgressAfterBuild = kBuildProgressShare;
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticSceneCache::UpdateField(vtkAlgorithm* alg, vtkAbstractArray* abstract,
  int association, int vectorMode, int component, bool tables)
{
  if (!abstract)
  {
    vtkInformation* info = alg->GetInputArrayInformation(0);
    const char* name = info && info->Has(vtkDataObject::FIELD_NAME())
      ? info->Get(vtkDataObject::FIELD_NAME())
      : nullptr;
    if (name)
    {
      vtkErrorWithObjectMacro(alg,
        "Scalar array '" << name << "' not found in the input's "
                         << (association == vtkDataObject::FIELD_ASSOCIATION_CELLS ? "cell"
                                                                                   : "point")
                         << " data");
    }
    else
    {
      vtkErrorWithObjectMacro(
        alg, "The input has no active point scalars: choose an array with SetInputArrayToProcess");
    }
    return false;
  }
  vtkDataArray* array = vtkDataArray::SafeDownCast(abstract);
  const std::string name = abstract->GetName() ? abstract->GetName() : "(unnamed)";
  if (!array)
  {
    vtkErrorWithObjectMacro(alg,
      "Scalar array '" << name << "' is a " << abstract->GetClassName() << ", not a numeric array");
    return false;
  }
  if (array->GetNumberOfTuples() == 0 || array->GetNumberOfComponents() == 0)
  {
    vtkErrorWithObjectMacro(alg, "Scalar array '" << name << "' is empty");
    return false;
  }
  const bool cellData = association == vtkDataObject::FIELD_ASSOCIATION_CELLS;
  if (!cellData && association != vtkDataObject::FIELD_ASSOCIATION_POINTS)
  {
    vtkErrorWithObjectMacro(alg,
      "Scalar array '" << name << "' must be point or cell data (association " << association
                       << ")");
    return false;
  }
  std::string error;
  if (!this->Intake.UpdateField(array, cellData, vectorMode, component, error))
  {
    vtkErrorWithObjectMacro(alg, "Scalar field: " << error);
    return false;
  }
  if (tables && (!this->TablesValid || this->TablesFieldTime != this->Intake.GetFieldTime()))
  {
    // Curved elements take up to ~1.5 us each: threaded.
    cq::BuildContext ctx =
      vtkCurvedQuadraticBuildContext::Make(alg, this->ProgressAfterBuild, this->ProgressAfterBuild);
    this->TablesValid = false;
    if (!cq::BuildFieldTables(this->Intake.GetMesh(), this->Intake.GetField(), this->Tables, &ctx))
    {
      return false; // aborted: built again next time
    }
    this->TablesValid = true;
    this->TablesFieldTime = this->Intake.GetFieldTime();
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticSceneCache::PrepareTessellation(vtkAlgorithm* alg, int level)
{
  const size_t bytes = cq::TessellationBytes(this->Scene, level);
  if (bytes > kMaximumTessellationBytes)
  {
    vtkErrorWithObjectMacro(alg,
      "TessellationLevel "
        << level << " needs " << bytes / (1 << 20)
        << " MiB of tessellated faces for this mesh, above the "
        << (kMaximumTessellationBytes >> 20)
        << " MiB limit: lower TessellationLevel (the memory grows as its square)");
    return false;
  }
  cq::PrepareTessellation(this->Scene, level);
  return true;
}

//------------------------------------------------------------------------------
bool vtkCurvedQuadraticSceneCache::CheckTessellationLevel(vtkAlgorithm* alg, int level)
{
  static_assert(kMaximumTessellationLevel <= cq::kMaxTessellationLevel, "the kernel's range");
  if (level < cq::kMinTessellationLevel || level > kMaximumTessellationLevel)
  {
    vtkErrorWithObjectMacro(alg,
      "TessellationLevel " << level << " is outside [" << cq::kMinTessellationLevel << ", "
                           << kMaximumTessellationLevel << "]");
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkCurvedQuadraticSceneCache::GetBounds(double bounds[6]) const
{
  const cq::Box3& b = this->Intake.GetMesh().NodeBounds;
  for (int a = 0; a < 3; ++a)
  {
    bounds[2 * a] = b.Empty() ? 0.0 : b.Min[a];
    bounds[2 * a + 1] = b.Empty() ? 1.0 : b.Max[a];
  }
}

//------------------------------------------------------------------------------
size_t vtkCurvedQuadraticSceneCache::GetMemoryBytes() const
{
  return this->Intake.GetMesh().MemoryBytes() + this->Scene.MemoryBytes() +
    this->Intake.GetField().capacity() * sizeof(double) + this->Tables.MemoryBytes();
}
