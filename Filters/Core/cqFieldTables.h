// SPDX-License-Identifier: BSD-3-Clause
// Per-element tables of one scalar field that let a trace leave out what the
// transfer function makes invisible: the field's bounds (from the convex hull
// of its Bezier coefficients) and bounds on its derivatives along any line.
// Built once per field, read by every ray.
#ifndef cqFieldTables_h
#define cqFieldTables_h

#include "cqElement.h"
#include "cqMesh.h"
#include "cqTypes.h"

#include <cstddef>
#include <vector>

namespace cq
{

struct FieldTables
{
  /// Per element: the min and max of the field's 10 Bezier coefficients (2
  /// per element; by the convex hull property they bound the field).
  std::vector<double> Bounds;
  /// Per element: bounds on the field's first and second derivatives along a
  /// line (empty: none), for skipping segments whose end values show they
  /// stay where the opacity is 0.
  std::vector<FieldDerivativeBounds> Derivatives;

  size_t MemoryBytes() const
  {
    return this->Bounds.capacity() * sizeof(double) +
      this->Derivatives.capacity() * sizeof(FieldDerivativeBounds);
  }
};

/// FieldTables::Bounds of the Bezier coefficients `coeffs` (10 per element).
void ElementFieldBounds(const std::vector<double>& coeffs, std::vector<double>& bounds);

/// Both tables for `coeffs` on mesh m: the bounds, then ElementDerivativeBounds
/// of every element (~1.5 us for a curved one). ctx (optional) runs the
/// derivative loop, possibly in parallel (elements are independent);
/// cancelled: the derivatives are left empty (none) and false is returned.
bool BuildFieldTables(const Mesh& m, const std::vector<double>& coeffs, FieldTables& tables,
  BuildContext* ctx = nullptr);

} // namespace cq

#endif
