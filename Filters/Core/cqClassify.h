// SPDX-License-Identifier: BSD-3-Clause
// Shape classification of a quadratic tetrahedron: which edges are straight and
// which faces flat or planar, so the tracer can take the affine paths there.
#ifndef cqClassify_h
#define cqClassify_h

#include "cqTypes.h"

namespace cq
{

struct ElementShape
{
  bool LinearEdge;    ///< all edge control points at their midpoints: T is affine
  bool FaceAffine[4]; ///< face f (kTetFace order) is a flat triangle with straight edges
  bool FacePlanar[4]; ///< all six control points of face f in the plane of its corners
};

/// Classify with tolerance relTol * ElementSize (default 1e-10: far above the round-off
/// of nodes converted from Lagrange form (~1e-16 relative), far below any curvature that
/// changes a rendered image), but never below kClassifyUlps ulps of the largest coordinate:
/// a midpoint of a small element far from the origin cannot be stored more exactly.
/// FaceAffine implies FacePlanar; a face whose corners are collinear (degenerate) is
/// planar only if it is affine.
constexpr double kClassifyUlps = 16.0;

ElementShape Classify(const BezierTet& b, double relTol = 1e-10);

} // namespace cq

#endif
