// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticTransferFunction.h
 * @brief   A vtkVolumeProperty's transfer functions as the kernel's
 *          piecewise-linear tables (docs/design.md, "The compositing contract").
 */
#ifndef vtkCurvedQuadraticTransferFunction_h
#define vtkCurvedQuadraticTransferFunction_h

#include "CurvedQuadraticFiltersModule.h" // for export macro
#include "cqIntegrate.h"

#include <string>

class vtkVolumeProperty;

namespace vtkCurvedQuadraticTransferFunction
{
/**
 * Component 0 of `property` as piecewise-linear tables: node intervals that
 * are not linear (midpoint other than 0.5, sharpness other than 0, a colour
 * space other than RGB) resampled at 64 points each, and each of those 64
 * pieces halved (up to 2^10 times) while its midpoint misses VTK's curve by
 * more than `resampleTolerance` (colours; opacities: that times
 * min(1, unit distance / diagonal), as an opacity error acts over the ray's
 * length in unit distances). Colour points from resampling are marked smooth
 * (cq::TransferFunction::ColorSmooth). Without a property: a
 * gray ramp over `range`, opacity 0 to 1, unit distance diagonal / 10.
 * Opacities outside [0, 1] are clamped (with a node where a piece crosses 0
 * or 1, so the function is the clamped one). False with `error` naming the
 * function (scalar opacity, RGB or gray), the node and the value for: an
 * opacity function without nodes, a unit distance that is not positive and
 * finite, a node position, value, midpoint or sharpness that is not finite, a
 * colour or gray value outside [0, 1] (VTK colours are fractions), nodes whose
 * distance overflows a double, or tables cq::TransferFunction::Finalize refuses.
 * `range` is in the kernel's field units; the property's node positions are
 * multiplied by `fieldScale` (the power of two of
 * vtkCurvedQuadraticIntake::GetFieldScale) to match them.
 */
CURVEDQUADRATICFILTERS_EXPORT bool Convert(vtkVolumeProperty* property, const double range[2],
  double diagonal, cq::TransferFunction& tf, std::string& error, double fieldScale = 1.0,
  double resampleTolerance = 1e-6);
}

#endif
