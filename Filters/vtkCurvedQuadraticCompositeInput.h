// SPDX-License-Identifier: BSD-3-Clause
/**
 * @class   vtkCurvedQuadraticCompositeInput
 * @brief   The one unstructured grid a filter works on, from a
 *          vtkUnstructuredGrid or from a composite dataset (vtkMultiBlockDataSet,
 *          vtkPartitionedDataSet, vtkPartitionedDataSetCollection: the pieces
 *          of a .pvtu, the blocks of a .vtm or an Exodus file).
 *
 * Every non-empty leaf of a composite input must be a vtkUnstructuredGrid;
 * the leaves are appended into one grid (vtkAppendFilter, points not merged:
 * a face shared by two leaves is two coincident boundary faces, which the
 * trace crosses like any pair of boundaries, and a field discontinuous across
 * leaves stays so). Point and cell arrays present in every leaf are kept. The
 * appended grid is cached until the list of leaves or one of them changes
 * (as everywhere in VTK, a pipeline re-executes once the composite itself is
 * marked modified), so the mesh tables built from it are reused as for a grid.
 */
#ifndef vtkCurvedQuadraticCompositeInput_h
#define vtkCurvedQuadraticCompositeInput_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "vtkSmartPointer.h"
#include "vtkType.h"

#include <string>
#include <utility>
#include <vector>

class vtkDataObject;
class vtkUnstructuredGrid;

class CURVEDQUADRATICFILTERS_EXPORT vtkCurvedQuadraticCompositeInput
{
public:
  /**
   * `input` itself when it is a vtkUnstructuredGrid; the appended leaves of a
   * composite dataset; nullptr with `error` naming the offending leaf (its
   * flat index, block name and class) or the input's class otherwise. A
   * composite without any unstructured leaf is an error too.
   */
  vtkUnstructuredGrid* Resolve(vtkDataObject* input, std::string& error);

private:
  vtkSmartPointer<vtkUnstructuredGrid> Appended;
  // What Appended was made from: each leaf (identity only) with its MTime.
  std::vector<std::pair<vtkDataObject*, vtkMTimeType>> Leaves;
};

#endif
