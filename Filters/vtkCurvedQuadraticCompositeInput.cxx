// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticCompositeInput.h"

#include "vtkAppendFilter.h"
#include "vtkCompositeDataIterator.h"
#include "vtkCompositeDataSet.h"
#include "vtkDataObjectTreeIterator.h"
#include "vtkInformation.h"
#include "vtkNew.h"
#include "vtkUnstructuredGrid.h"

namespace
{
/// "leaf 3 ('block-2')" or "leaf 3".
std::string LeafName(vtkCompositeDataIterator* it)
{
  std::string name = "leaf " + std::to_string(it->GetCurrentFlatIndex());
  if (it->HasCurrentMetaData())
  {
    vtkInformation* meta = it->GetCurrentMetaData();
    if (meta->Has(vtkCompositeDataSet::NAME()) && meta->Get(vtkCompositeDataSet::NAME()))
    {
      name += std::string(" ('") + meta->Get(vtkCompositeDataSet::NAME()) + "')";
    }
  }
  return name;
}
}

vtkUnstructuredGrid* vtkCurvedQuadraticCompositeInput::Resolve(
  vtkDataObject* input, std::string& error)
{
  if (auto* grid = vtkUnstructuredGrid::SafeDownCast(input))
  {
    return grid;
  }
  auto* composite = vtkCompositeDataSet::SafeDownCast(input);
  if (!composite)
  {
    error = input ? std::string("the input is a ") + input->GetClassName() +
        ", not a vtkUnstructuredGrid or a composite dataset of them"
                  : "No input: connect a vtkUnstructuredGrid (or a composite dataset of them) "
                    "to port 0";
    return nullptr;
  }
  // The leaves, in order; empty ones (a piece with no cells, a null block) are fine.
  std::vector<std::pair<vtkDataObject*, vtkMTimeType>> leaves;
  std::vector<vtkUnstructuredGrid*> grids;
  vtkSmartPointer<vtkCompositeDataIterator> it;
  it.TakeReference(composite->NewIterator());
  if (auto* tree = vtkDataObjectTreeIterator::SafeDownCast(it))
  {
    tree->VisitOnlyLeavesOn();
    tree->TraverseSubTreeOn();
  }
  it->SkipEmptyNodesOn();
  for (it->InitTraversal(); !it->IsDoneWithTraversal(); it->GoToNextItem())
  {
    vtkDataObject* leaf = it->GetCurrentDataObject();
    auto* grid = vtkUnstructuredGrid::SafeDownCast(leaf);
    if (!grid)
    {
      error = "the composite input's " + LeafName(it) + " is a " + leaf->GetClassName() +
        ", not a vtkUnstructuredGrid: every leaf must be one";
      return nullptr;
    }
    leaves.emplace_back(leaf, leaf->GetMTime());
    if (grid->GetNumberOfCells() > 0)
    {
      grids.push_back(grid);
    }
  }
  if (grids.empty())
  {
    error = "the composite input has no unstructured grid with cells (" +
      std::to_string(leaves.size()) + " leaves)";
    return nullptr;
  }
  if (this->Appended && this->Leaves == leaves)
  {
    return this->Appended;
  }
  vtkNew<vtkAppendFilter> append;
  append->MergePointsOff();
  for (vtkUnstructuredGrid* g : grids)
  {
    append->AddInputData(g);
  }
  append->Update();
  this->Appended = vtkSmartPointer<vtkUnstructuredGrid>::New();
  this->Appended->ShallowCopy(append->GetOutput());
  this->Leaves = std::move(leaves);
  return this->Appended;
}
