// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticBuildContext.h
 * @brief   The kernel's cq::BuildContext for a VTK algorithm: its threads
 *          (vtkSMPTools), its progress and its AbortExecute flag.
 */
#ifndef vtkCurvedQuadraticBuildContext_h
#define vtkCurvedQuadraticBuildContext_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "cqTypes.h"

class vtkAlgorithm;

namespace vtkCurvedQuadraticBuildContext
{
/// Per-element loops in chunks of 16384 through vtkSMPTools, `alg`'s progress
/// between chunks (the loop's fractions mapped to [lo, hi]) and its
/// AbortExecute flag checked there.
CURVEDQUADRATICFILTERS_EXPORT cq::BuildContext Make(vtkAlgorithm* alg, double lo, double hi);
}

#endif
