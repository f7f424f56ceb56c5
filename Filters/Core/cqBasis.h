// SPDX-License-Identifier: BSD-3-Clause
// The quadratic tetrahedron as a map T: (u, v, w) -> x in Bernstein-Bezier form:
// conversions from nodal (Lagrange) form, barycentric weights, the Bernstein and
// Lagrange shape functions, and the evaluation of positions and scalar fields.
//
// Pure C++17, no VTK includes. Conventions are those of cqTypes.h.
//
// Precision: every evaluation is done relative to control point 0
// (T = P0 + sum_i B_i (P_i - P0)), so an element far from the origin keeps the
// relative precision of its own size; the element code's tolerances (cqJacobian.h,
// cqValidity.h, cqClassify.h, cqInvert.h) are relative to the element's size
// (ElementSize) or to its own round-off estimate, never absolute.
#ifndef cqBasis_h
#define cqBasis_h

#include "cqTypes.h"

#include <algorithm>

namespace cq
{

//------------------------------------------------------------------------------
// Index helpers
//------------------------------------------------------------------------------

/// kTetPairSlot[i][j]: slot of the degree-2 multi-index e_i + e_j in the ten-slot
/// order (corner k for i == j == k, 4 + edge index otherwise). Symmetric.
constexpr int kTetPairSlot[4][4] = { { 0, 4, 6, 7 }, { 4, 1, 5, 8 }, { 6, 5, 2, 9 },
  { 7, 8, 9, 3 } };

/// d l_k / d(u, v, w): l0 = 1 - u - v - w, l1 = u, l2 = v, l3 = w.
constexpr double kTetBaryGradient[4][3] = { { -1, -1, -1 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };

//------------------------------------------------------------------------------
// Conversions
//------------------------------------------------------------------------------

/// Nodal quadratic tet (edge nodes on the element) to Bezier control points:
/// b_ij = 2 x_ij - (x_i + x_j) / 2, written as x_ij + ((x_ij - x_i) + (x_ij - x_j)) / 2
/// so that only differences of nearby points are rounded (far-from-origin meshes).
inline BezierTet LagrangeToBezier(const Vec3 nodal[10])
{
  BezierTet b;
  for (int k = 0; k < 4; ++k)
  {
    b.P[k] = nodal[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& xi = nodal[kTetEdge[e][0]];
    const Vec3& xj = nodal[kTetEdge[e][1]];
    const Vec3& xe = nodal[4 + e];
    b.P[4 + e] = xe + 0.5 * ((xe - xi) + (xe - xj));
  }
  return b;
}

/// Inverse of LagrangeToBezier: x_ij = (b_ij + (x_i + x_j) / 2) / 2.
inline void BezierToLagrange(const BezierTet& b, Vec3 nodal[10])
{
  for (int k = 0; k < 4; ++k)
  {
    nodal[k] = b.P[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& xi = b.P[kTetEdge[e][0]];
    const Vec3& xj = b.P[kTetEdge[e][1]];
    const Vec3& be = b.P[4 + e];
    nodal[4 + e] = be + 0.25 * ((xi - be) + (xj - be));
  }
}

/// Field version of LagrangeToBezier; value of node n, component c at
/// [n * numComponents + c] (10 nodes) in both arrays. In-place is not supported.
inline void LagrangeToBezierField(const double* nodal, int numComponents, double* bezier)
{
  const int nc = numComponents;
  for (int i = 0; i < 4 * nc; ++i)
  {
    bezier[i] = nodal[i];
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < nc; ++c)
    {
      const double fi = nodal[kTetEdge[e][0] * nc + c];
      const double fj = nodal[kTetEdge[e][1] * nc + c];
      const double fe = nodal[(4 + e) * nc + c];
      bezier[(4 + e) * nc + c] = fe + 0.5 * ((fe - fi) + (fe - fj));
    }
  }
}

/// Straight (VTK_TETRA) element: edge control points at the edge midpoints.
inline BezierTet LinearTetToBezier(const Vec3 corners[4])
{
  BezierTet b;
  for (int k = 0; k < 4; ++k)
  {
    b.P[k] = corners[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& xi = corners[kTetEdge[e][0]];
    const Vec3& xj = corners[kTetEdge[e][1]];
    b.P[4 + e] = xi + 0.5 * (xj - xi);
  }
  return b;
}

/// Linear field on a straight element (4 corner values, layout [k * numComponents + c])
/// to the 10 Bezier coefficients of the same (linear) function.
inline void LinearTetFieldToBezier(const double* corners, int numComponents, double* bezier)
{
  const int nc = numComponents;
  for (int i = 0; i < 4 * nc; ++i)
  {
    bezier[i] = corners[i];
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < nc; ++c)
    {
      const double fi = corners[kTetEdge[e][0] * nc + c];
      const double fj = corners[kTetEdge[e][1] * nc + c];
      bezier[(4 + e) * nc + c] = fi + 0.5 * (fj - fi);
    }
  }
}

//------------------------------------------------------------------------------
// Evaluation
//------------------------------------------------------------------------------

inline void BarycentricWeights(const Vec3& uvw, double l[4])
{
  l[0] = 1.0 - uvw.x - uvw.y - uvw.z;
  l[1] = uvw.x;
  l[2] = uvw.y;
  l[3] = uvw.z;
}

/// The smallest barycentric weight: >= 0 inside the standard tetrahedron,
/// minus the distance (in weight) outside it.
inline double MinWeight(const Vec3& uvw)
{
  double l[4];
  BarycentricWeights(uvw, l);
  return std::min(std::min(l[0], l[1]), std::min(l[2], l[3]));
}

/// The point of the parameter segment from `inside` (in the standard
/// tetrahedron) to p where it leaves the tetrahedron, or p itself if p is in
/// it: the weights are affine along the segment, so the first to reach 0 ends
/// it. For end parameters found outside the element (the paper's tessellated
/// faces disagreeing with the true element): on its boundary, never beyond.
inline Vec3 ClipToElement(const Vec3& inside, const Vec3& p)
{
  double li[4], lp[4];
  BarycentricWeights(inside, li);
  BarycentricWeights(p, lp);
  double a = 1;
  for (int k = 0; k < 4; ++k)
  {
    if (lp[k] < 0 && li[k] > lp[k])
    {
      a = std::min(a, std::max(0.0, li[k]) / (li[k] - lp[k]));
    }
  }
  return a < 1 ? inside + a * (p - inside) : p;
}

/// Quadratic Bernstein basis: corner k: l_k^2, edge (i, j): 2 l_i l_j.
inline void BernsteinBasis(const Vec3& uvw, double B[10])
{
  double l[4];
  BarycentricWeights(uvw, l);
  for (int k = 0; k < 4; ++k)
  {
    B[k] = l[k] * l[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    B[4 + e] = 2.0 * l[kTetEdge[e][0]] * l[kTetEdge[e][1]];
  }
}

/// dB[a][i] = d B_i / d(u, v, w)[a].
inline void BernsteinDerivatives(const Vec3& uvw, double dB[3][10])
{
  double l[4];
  BarycentricWeights(uvw, l);
  for (int a = 0; a < 3; ++a)
  {
    for (int k = 0; k < 4; ++k)
    {
      dB[a][k] = 2.0 * l[k] * kTetBaryGradient[k][a];
    }
    for (int e = 0; e < 6; ++e)
    {
      const int i = kTetEdge[e][0];
      const int j = kTetEdge[e][1];
      dB[a][4 + e] = 2.0 * (kTetBaryGradient[i][a] * l[j] + l[i] * kTetBaryGradient[j][a]);
    }
  }
}

/// Nodal quadratic shape functions (== vtkQuadraticTetra::InterpolationFunctions
/// with pcoords = uvw): corners l_k (2 l_k - 1), edges 4 l_i l_j.
inline void LagrangeShapeFunctions(const Vec3& uvw, double N[10])
{
  double l[4];
  BarycentricWeights(uvw, l);
  for (int k = 0; k < 4; ++k)
  {
    N[k] = l[k] * (2.0 * l[k] - 1.0);
  }
  for (int e = 0; e < 6; ++e)
  {
    N[4 + e] = 4.0 * l[kTetEdge[e][0]] * l[kTetEdge[e][1]];
  }
}

/// T(uvw) = P0 + sum_i B_i (P_i - P0) (relative to P0 for precision).
inline Vec3 EvalPosition(const BezierTet& b, const Vec3& uvw)
{
  double B[10];
  BernsteinBasis(uvw, B);
  Vec3 s;
  for (int i = 1; i < 10; ++i)
  {
    s += B[i] * (b.P[i] - b.P[0]);
  }
  return b.P[0] + s;
}

/// Scalar Bezier field (10 coefficients) at uvw, relative to coefficient 0.
inline double EvalScalar(const double bezier[10], const Vec3& uvw)
{
  double B[10];
  BernsteinBasis(uvw, B);
  double s = 0.0;
  for (int i = 1; i < 10; ++i)
  {
    s += B[i] * (bezier[i] - bezier[0]);
  }
  return bezier[0] + s;
}

} // namespace cq

#endif
