// SPDX-License-Identifier: BSD-3-Clause
// Bounds over a whole quadratic tetrahedron: its box (ElementBounds) and bounds
// on a field's first and second derivatives along straight lines through it
// (ElementDerivativeBounds), computed once per element.
#ifndef cqElementBounds_h
#define cqElementBounds_h

#include "cqTypes.h"

#include <cmath>

namespace cq
{

/// Bounds of the control points (contain the element by the convex hull
/// property; PatchBounds' twin).
Box3 ElementBounds(const BezierTet& b);

/// Bounds on a field's derivatives along straight lines through an element,
/// per unit length: Slope >= |grad_x f| and Curvature >= |f''| (the second
/// derivative along a unit-speed line), everywhere in the element. +inf where
/// ElementDerivativeBounds gives none (strongly curved elements).
struct FieldDerivativeBounds
{
  double Slope = HUGE_VAL;
  double Curvature = HUGE_VAL;
};

/// FieldDerivativeBounds of element b with field Bezier coefficients c.
/// Slope: over a simplex of the parameter tetrahedron J and grad_u f are
/// convex combinations of their corner values, so |grad_u f| <= its largest
/// corner value and sigma_min(J) >= sigma (Weyl); then |grad_x f| <=
/// max |grad_u f| / sigma. Curvature: along x(t) = x0 + t d the parameters
/// satisfy J u' = d and, differentiated, J u'' = -X(u', u'), so f'' =
/// u'^T (H - grad_x f . X) u' (detail::BoundSubTet bounds it). In
/// barycentric form f = l^T C l (C_ij = c[TetNode(i, j)]), so H_ab = 2 (C_ab -
/// C_a0 - C_0b + C_00), and X alike from the control points; at corner i,
/// dx/dl_j = 2 P_ij (no basis is evaluated).
/// Where J varies by more than an eighth of its smallest singular value
/// (twisted elements: over the whole element the Weyl bound is then near 0
/// or none) the bounds are taken over its 8 sub-simplices (SplitParamTet). Rounding: every computed
/// quantity is relative-accurate to a few ulp; the 1e-12 to 1e-14 terms make the bounds hold over
/// them.
FieldDerivativeBounds ElementDerivativeBounds(const BezierTet& b, const double c[10]);

} // namespace cq

#endif
