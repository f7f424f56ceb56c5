// SPDX-License-Identifier: BSD-3-Clause
// The quadratic tetrahedron as a map T: (u, v, w) -> x in Bernstein-Bezier form:
// conversions from nodal (Lagrange) form, evaluation of positions, fields,
// Jacobians and gradients, boundary faces, a proof of validity (det J > 0 over
// the whole element), shape classification and the inverse map x -> (u, v, w).
//
// Pure C++17, header-only, no VTK includes. Conventions are those of cqTypes.h.
//
// Precision: every evaluation is done relative to control point 0
// (T = P0 + sum_i B_i (P_i - P0)), so an element far from the origin keeps the
// relative precision of its own size; every tolerance below is relative to the
// element's size (ElementSize) or to its own round-off estimate, never absolute.
#ifndef cqElement_h
#define cqElement_h

#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace cq
{

//------------------------------------------------------------------------------
// Index helpers
//------------------------------------------------------------------------------

/// kTetPairSlot[i][j]: slot of the degree-2 multi-index e_i + e_j in the ten-slot
/// order (corner k for i == j == k, 4 + edge index otherwise). Symmetric.
constexpr int kTetPairSlot[4][4] = { { 0, 4, 6, 7 }, { 4, 1, 5, 8 }, { 6, 5, 2, 9 },
  { 7, 8, 9, 3 } };

/// Triangle analogue: slot of e_i + e_j in the six-slot triangle order.
constexpr int kTriPairSlot[3][3] = { { 0, 3, 5 }, { 3, 1, 4 }, { 5, 4, 2 } };

/// d l_k / d(u, v, w): l0 = 1 - u - v - w, l1 = u, l2 = v, l3 = w.
constexpr double kTetBaryGradient[4][3] = { { -1, -1, -1 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };

//------------------------------------------------------------------------------
// 1. Conversions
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

/// Field version of BezierToLagrange (same layout as LagrangeToBezierField).
inline void BezierToLagrangeField(const double* bezier, int numComponents, double* nodal)
{
  const int nc = numComponents;
  for (int i = 0; i < 4 * nc; ++i)
  {
    nodal[i] = bezier[i];
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < nc; ++c)
    {
      const double fi = bezier[kTetEdge[e][0] * nc + c];
      const double fj = bezier[kTetEdge[e][1] * nc + c];
      const double be = bezier[(4 + e) * nc + c];
      nodal[(4 + e) * nc + c] = be + 0.25 * ((fi - be) + (fj - be));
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
// 2. Evaluation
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

/// Multi-component Bezier field, layout [i * numComponents + c]; out has numComponents.
inline void EvalField(const double* bezier, int numComponents, const Vec3& uvw, double* out)
{
  double B[10];
  BernsteinBasis(uvw, B);
  const int nc = numComponents;
  for (int c = 0; c < nc; ++c)
  {
    double s = 0.0;
    for (int i = 1; i < 10; ++i)
    {
      s += B[i] * (bezier[i * nc + c] - bezier[c]);
    }
    out[c] = bezier[c] + s;
  }
}

/// Columns dX/du, dX/dv, dX/dw.
struct Jacobian
{
  Vec3 Col[3];
};

inline Jacobian EvalJacobian(const BezierTet& b, const Vec3& uvw)
{
  double dB[3][10];
  BernsteinDerivatives(uvw, dB);
  Jacobian J;
  for (int i = 1; i < 10; ++i)
  {
    const Vec3 d = b.P[i] - b.P[0]; // sum_i dB_i = 0, so P0 drops out exactly
    for (int a = 0; a < 3; ++a)
    {
      J.Col[a] += dB[a][i] * d;
    }
  }
  return J;
}

inline double Det(const Jacobian& J)
{
  return Det3(J.Col[0], J.Col[1], J.Col[2]);
}

/// Relative singularity threshold of SolveJacobian: |det| <= kSingularRel * |c0||c1||c2|
/// (Hadamard ratio, 1 for orthogonal columns). Below 1e-14 the relative error of the
/// solution, about eps / ratio, exceeds a few percent: no usable digits are left.
constexpr double kSingularRel = 1e-14;

/// Solve J x = rhs by Cramer's rule: for predictors (ray tangents carried into
/// parameter space, warm starts), where a few ulp more than SolveJacobian's
/// pivoted elimination do not matter and its normalisations (three square
/// roots, four divisions) would dominate. Same singularity test as SolveJacobian,
/// on squares: false (x untouched) when |det| <= kSingularRel |c0| |c1| |c2|
/// or the result is not finite.
inline bool SolveJacobianCramer(const Jacobian& J, const Vec3& rhs, Vec3& x)
{
  const Vec3& c0 = J.Col[0];
  const Vec3& c1 = J.Col[1];
  const Vec3& c2 = J.Col[2];
  const Vec3 r0 = Cross(c1, c2);
  const double det = Dot(c0, r0);
  const double n2 = Dot(c0, c0) * Dot(c1, c1) * Dot(c2, c2);
  if (!(det * det > kSingularRel * kSingularRel * n2))
  {
    return false;
  }
  const double inv = 1.0 / det;
  const Vec3 y(Dot(rhs, r0) * inv, Dot(c0, Cross(rhs, c2)) * inv, Dot(c0, Cross(c1, rhs)) * inv);
  if (!(std::isfinite(y.x) && std::isfinite(y.y) && std::isfinite(y.z)))
  {
    return false;
  }
  x = y;
  return true;
}

/// Solve J x = rhs by Gaussian elimination with partial pivoting. Returns false (x
/// untouched) when J is singular relative to the size of its columns (kSingularRel)
/// or contains non-finite values.
inline bool SolveJacobian(const Jacobian& J, const Vec3& rhs, Vec3& x)
{
  // Scale by the largest entry first (the solution is unchanged) so that column norms
  // neither under- nor overflow for tiny or huge elements.
  double big = 0.0;
  for (int c = 0; c < 3; ++c)
  {
    for (int r = 0; r < 3; ++r)
    {
      big = std::max(big, std::fabs(J.Col[c][r]));
    }
  }
  if (!(big > 0.0) || !std::isfinite(big))
  {
    return false;
  }
  const double inv = 1.0 / big;
  Vec3 col[3];
  double n[3];
  for (int c = 0; c < 3; ++c)
  {
    col[c] = inv * J.Col[c];
    n[c] = Norm(col[c]);
    if (!(n[c] > 0.0))
    {
      return false;
    }
  }
  // Hadamard ratio |det| / (|c0| |c1| |c2|) from unit columns.
  const double ratio = Det3((1.0 / n[0]) * col[0], (1.0 / n[1]) * col[1], (1.0 / n[2]) * col[2]);
  if (!(std::fabs(ratio) > kSingularRel))
  {
    return false;
  }
  double A[3][4];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      A[r][c] = col[c][r];
    }
    A[r][3] = inv * rhs[r];
  }
  for (int c = 0; c < 3; ++c)
  {
    int p = c;
    for (int r = c + 1; r < 3; ++r)
    {
      if (std::fabs(A[r][c]) > std::fabs(A[p][c]))
      {
        p = r;
      }
    }
    if (p != c)
    {
      for (int k = 0; k < 4; ++k)
      {
        std::swap(A[p][k], A[c][k]);
      }
    }
    if (A[c][c] == 0.0)
    {
      return false;
    }
    for (int r = c + 1; r < 3; ++r)
    {
      const double m = A[r][c] / A[c][c];
      for (int k = c; k < 4; ++k)
      {
        A[r][k] -= m * A[c][k];
      }
    }
  }
  Vec3 y;
  for (int r = 2; r >= 0; --r)
  {
    double s = A[r][3];
    for (int k = r + 1; k < 3; ++k)
    {
      s -= A[r][k] * y[k];
    }
    y[r] = s / A[r][r];
  }
  if (!std::isfinite(y.x) || !std::isfinite(y.y) || !std::isfinite(y.z))
  {
    return false;
  }
  x = y;
  return true;
}

/// (df/du, df/dv, df/dw) of a scalar Bezier field.
inline Vec3 EvalScalarGradientParam(const double bezier[10], const Vec3& uvw)
{
  double dB[3][10];
  BernsteinDerivatives(uvw, dB);
  Vec3 g;
  for (int i = 1; i < 10; ++i)
  {
    const double d = bezier[i] - bezier[0];
    for (int a = 0; a < 3; ++a)
    {
      g[a] += dB[a][i] * d;
    }
  }
  return g;
}

/// Physical gradient grad_x f = J^{-T} (df/du, df/dv, df/dw). Returns (0, 0, 0)
/// where J is singular (SolveJacobian fails): a benign value for shading.
inline Vec3 EvalScalarGradient(const BezierTet& b, const double bezier[10], const Vec3& uvw)
{
  const Jacobian J = EvalJacobian(b, uvw);
  Jacobian JT;
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      JT.Col[c][r] = J.Col[r][c];
    }
  }
  Vec3 grad;
  if (!SolveJacobian(JT, EvalScalarGradientParam(bezier, uvw), grad))
  {
    return Vec3();
  }
  return grad;
}

/// Size of an element: the longest corner-to-corner distance (the diameter of
/// its corner tetrahedron). Falls back to the largest |P_i - P0| over all control
/// points when the corners coincide. 0 only for a fully collapsed element.
inline double ElementSize(const BezierTet& b)
{
  double L = 0.0;
  for (int e = 0; e < 6; ++e)
  {
    L = std::max(L, Norm(b.P[kTetEdge[e][1]] - b.P[kTetEdge[e][0]]));
  }
  if (!(L > 0.0))
  {
    for (int i = 1; i < 10; ++i)
    {
      L = std::max(L, Norm(b.P[i] - b.P[0]));
    }
  }
  return L;
}

//------------------------------------------------------------------------------
// 3. Faces
//------------------------------------------------------------------------------

/// Quadratic Bezier triangle at (s, t): corners m_k^2, edges 2 m_i m_j with
/// m0 = 1 - s - t, m1 = s, m2 = t; relative to P0.
inline Vec3 EvalTri(const BezierTri& tri, double s, double t)
{
  const double m[3] = { 1.0 - s - t, s, t };
  Vec3 r;
  for (int k = 1; k < 3; ++k)
  {
    r += (m[k] * m[k]) * (tri.P[k] - tri.P[0]);
  }
  r += (2.0 * m[0] * m[1]) * (tri.P[3] - tri.P[0]);
  r += (2.0 * m[1] * m[2]) * (tri.P[4] - tri.P[0]);
  r += (2.0 * m[2] * m[0]) * (tri.P[5] - tri.P[0]);
  return tri.P[0] + r;
}

/// Partial derivatives dX/ds and dX/dt of EvalTri.
inline void EvalTriDerivs(const BezierTri& tri, double s, double t, Vec3& dS, Vec3& dT)
{
  const double m[3] = { 1.0 - s - t, s, t };
  // dX/dm_k = sum_i 2 m_i (P_slot(k,i) - P0) for the homogeneous form; P0 drops out.
  Vec3 dm[3];
  for (int k = 0; k < 3; ++k)
  {
    for (int i = 0; i < 3; ++i)
    {
      dm[k] += (2.0 * m[i]) * (tri.P[kTriPairSlot[k][i]] - tri.P[0]);
    }
  }
  dS = dm[1] - dm[0];
  dT = dm[2] - dm[0];
}

/// Boundary face f as a Bezier triangle: corners kTetFace[f][0..2], edge slots
/// (0,1), (1,2), (2,0) the matching tet edge control points. The right-hand normal
/// dS x dT points outward when det J > 0.
inline BezierTri FaceOf(const BezierTet& b, int f)
{
  const int* c = kTetFace[f];
  BezierTri tri;
  for (int k = 0; k < 3; ++k)
  {
    tri.P[k] = b.P[c[k]];
    tri.P[3 + k] = b.P[kTetPairSlot[c[k]][c[(k + 1) % 3]]];
  }
  return tri;
}

/// Tet parameters of the point (s, t) of face f: EvalPosition(tet, FaceParamToTet(f, s, t))
/// == EvalTri(FaceOf(tet, f), s, t).
inline Vec3 FaceParamToTet(int f, double s, double t)
{
  double l[4] = { 0, 0, 0, 0 };
  l[kTetFace[f][0]] = 1.0 - s - t;
  l[kTetFace[f][1]] = s;
  l[kTetFace[f][2]] = t;
  return { l[1], l[2], l[3] };
}

//------------------------------------------------------------------------------
// 4. Validity: det J as a cubic in Bernstein-Bezier form
//------------------------------------------------------------------------------

/// Multi-indices gamma (exponents of l0..l3, |gamma| = 3) of the 20 coefficients of
/// DetJBezier, in this order:
///   0..3    corners: 3 e_k (these coefficients are the values det J(corner k));
///   4..15   per edge e = (i, j) of kTetEdge: slot 4 + 2e is 2 e_i + e_j, slot 5 + 2e is
///           e_i + 2 e_j;
///   16..19  per face f of kTetFace: e_a + e_b + e_c.
/// Basis: B_gamma = 3! / gamma! l^gamma.
constexpr int kDetJMultiIndex[20][4] = {
  { 3, 0, 0, 0 }, { 0, 3, 0, 0 }, { 0, 0, 3, 0 }, { 0, 0, 0, 3 }, // corners
  { 2, 1, 0, 0 }, { 1, 2, 0, 0 }, { 0, 2, 1, 0 }, { 0, 1, 2, 0 }, // edges 0, 1
  { 1, 0, 2, 0 }, { 2, 0, 1, 0 }, { 2, 0, 0, 1 }, { 1, 0, 0, 2 }, // edges 2, 3
  { 0, 2, 0, 1 }, { 0, 1, 0, 2 }, { 0, 0, 2, 1 }, { 0, 0, 1, 2 }, // edges 4, 5
  { 1, 1, 0, 1 }, { 0, 1, 1, 1 }, { 1, 0, 1, 1 }, { 1, 1, 1, 0 }, // faces 0..3
};

/// Exact Bernstein-Bezier coefficients of det J (degree 3), order kDetJMultiIndex.
struct DetJBezier
{
  double C[20];
};

namespace elementdetail
{
struct DetJTables
{
  int Triple[4][4][4]; // index of the multi-index e_i + e_j + e_k
  int Args[20][3];     // gamma expanded into three corner indices (blossom arguments)
  double Weight[20];   // 3! / gamma!
};

constexpr DetJTables MakeDetJTables()
{
  DetJTables t{};
  for (int g = 0; g < 20; ++g)
  {
    int n = 0;
    int fact = 1;
    for (int k = 0; k < 4; ++k)
    {
      for (int r = 0; r < kDetJMultiIndex[g][k]; ++r)
      {
        t.Args[g][n++] = k;
        fact *= (r + 1);
      }
    }
    t.Weight[g] = 6.0 / fact;
  }
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      for (int k = 0; k < 4; ++k)
      {
        int cnt[4] = { 0, 0, 0, 0 };
        ++cnt[i];
        ++cnt[j];
        ++cnt[k];
        for (int g = 0; g < 20; ++g)
        {
          if (cnt[0] == kDetJMultiIndex[g][0] && cnt[1] == kDetJMultiIndex[g][1] &&
            cnt[2] == kDetJMultiIndex[g][2] && cnt[3] == kDetJMultiIndex[g][3])
          {
            t.Triple[i][j][k] = g;
          }
        }
      }
    }
  }
  return t;
}

inline constexpr DetJTables kDetJ = MakeDetJTables();
} // namespace elementdetail

/// det J(uvw) = sum_gamma C_gamma B_gamma. Each column of J is linear in the
/// barycentric weights, col_a = sum_i l_i a_i (a, b, c for u, v, w), so
/// det = sum_{i,j,k} l_i l_j l_k det(a_i, b_j, c_k) and
/// C_gamma = gamma!/3! * sum over ordered (i, j, k) with multiset gamma of det(a_i, b_j, c_k).
inline DetJBezier DetJacobianBezier(const BezierTet& b)
{
  // dX/dl_m = sum_i l_i D[m][i], D[m][i] = 2 (P_slot(m,i) - P0); col_u = dX/dl1 - dX/dl0...
  Vec3 D[4][4];
  for (int m = 0; m < 4; ++m)
  {
    for (int i = 0; i < 4; ++i)
    {
      D[m][i] = 2.0 * (b.P[kTetPairSlot[m][i]] - b.P[0]);
    }
  }
  Vec3 col[3][4];
  for (int a = 0; a < 3; ++a)
  {
    for (int i = 0; i < 4; ++i)
    {
      col[a][i] = D[a + 1][i] - D[0][i];
    }
  }
  DetJBezier r;
  for (double& c : r.C)
  {
    c = 0.0;
  }
  for (int j = 0; j < 4; ++j)
  {
    for (int k = 0; k < 4; ++k)
    {
      const Vec3 bc = Cross(col[1][j], col[2][k]);
      for (int i = 0; i < 4; ++i)
      {
        r.C[elementdetail::kDetJ.Triple[i][j][k]] += Dot(col[0][i], bc);
      }
    }
  }
  for (int g = 0; g < 20; ++g)
  {
    r.C[g] /= elementdetail::kDetJ.Weight[g]; // times gamma!/3!
  }
  return r;
}

/// Value of the cubic at barycentric weights l (need not sum to 1: homogeneous form).
inline double EvalDetJBezierBary(const DetJBezier& c, const double l[4])
{
  double s = 0.0;
  for (int g = 0; g < 20; ++g)
  {
    const int* a = elementdetail::kDetJ.Args[g];
    s += c.C[g] * elementdetail::kDetJ.Weight[g] * l[a[0]] * l[a[1]] * l[a[2]];
  }
  return s;
}

inline double EvalDetJBezier(const DetJBezier& c, const Vec3& uvw)
{
  double l[4];
  BarycentricWeights(uvw, l);
  return EvalDetJBezierBary(c, l);
}

/// Blossom (polar form) F(x, y, z) of the cubic, x, y, z barycentric 4-vectors:
/// three de Casteljau steps with different points. F(x, x, x) = det J(x); the
/// coefficients over a sub-tetrahedron with corners q_k are F(q_a, q_b, q_c) for
/// the expanded multi-index (a, b, c). All weights are >= 0 inside the element,
/// so no cancellation is introduced.
inline double BlossomDetJ(
  const DetJBezier& c, const double x[4], const double y[4], const double z[4])
{
  double c2[10];
  for (int i = 0; i < 4; ++i)
  {
    for (int j = i; j < 4; ++j)
    {
      const int* t = elementdetail::kDetJ.Triple[i][j];
      c2[kTetPairSlot[i][j]] =
        x[0] * c.C[t[0]] + x[1] * c.C[t[1]] + x[2] * c.C[t[2]] + x[3] * c.C[t[3]];
    }
  }
  double r = 0.0;
  for (int m = 0; m < 4; ++m)
  {
    const int* s = kTetPairSlot[m];
    r += z[m] * (y[0] * c2[s[0]] + y[1] * c2[s[1]] + y[2] * c2[s[2]] + y[3] * c2[s[3]]);
  }
  return r;
}

struct ValidityResult
{
  bool Valid;              ///< det J > 0 proven over the whole element
  double MinDetLowerBound; ///< certified lower bound of min det J (det J units)
  double MinDetUpperBound; ///< smallest det J actually evaluated (an upper bound of the min)
  int Subdivisions;        ///< number of pieces that were subdivided (0: proven at once)
  bool Inconclusive;       ///< neither proven valid nor shown invalid; Valid is false then
};

/// Relative round-off threshold of CheckValidity (det J normalised by ElementSize^3):
/// coefficients are computed with an error of a few ulps of their largest magnitude,
/// so a coefficient below kDetRoundoff * max(1, max |C|) cannot certify positivity and
/// a corner value below it cannot be told from a degenerate (zero) Jacobian.
constexpr double kDetRoundoff = 1e-12;

/// Default subdivision depth of CheckValidity. Pieces shrink by 2 per level and the gap
/// between Bernstein coefficients and values by 4. Measured on a minimum with zero
/// tangential derivative at a non-dyadic point (Validity.NearEdgeOfValidityOffGrid):
/// min det J / size^3 = 6e-7 needs depth 7, 8e-8 depth 10, 6e-9 depth 11, 9e-10 depth 13.
/// 12 thus proves the 1e-6 target with a wide margin and keeps the worst case bounded.
constexpr int kValidityMaxDepth = 12;

/// Default budget of subdivided pieces (each creates 8 children). A smooth isolated
/// minimum needs one to a few subdivisions per level (about 10 in total for min det J /
/// size^3 ~ 5e-8 in the tests); the budget stops pathological cases (det J ~ 0 along a
/// whole curve or surface) after 4096 * 8 piece evaluations, about 25 ms on one core
/// (a subdivision costs ~6 us; an element proven at once ~0.4 us).
constexpr int kValidityMaxSubdivisions = 4096;

namespace elementdetail
{
/// Red refinement of a tetrahedron given by 4 corner points with 4 coordinates each
/// (here barycentric weights): the 4 corner children and the central octahedron split
/// along its shortest diagonal (measured on coordinates 1..3, i.e. in uvw), which keeps
/// the children's shapes from degenerating over many levels. Children tile the parent.
inline void SplitParamTet(const double Q[4][4], double kids[8][4][4])
{
  // Corners 0..3 and edge midpoints 4..9 (kTetEdge order).
  double V[10][4];
  for (int k = 0; k < 4; ++k)
  {
    for (int c = 0; c < 4; ++c)
    {
      V[k][c] = Q[k][c];
    }
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < 4; ++c)
    {
      V[4 + e][c] = 0.5 * (Q[kTetEdge[e][0]][c] + Q[kTetEdge[e][1]][c]);
    }
  }
  // Octahedron diagonals as slot pairs (m01, m23), (m20, m13), (m03, m12), each with its
  // equator cycle (consecutive equator vertices share a corner of the parent).
  static constexpr int kDiag[3][2] = { { 4, 9 }, { 6, 8 }, { 7, 5 } };
  static constexpr int kEquator[3][4] = { { 6, 7, 8, 5 }, { 4, 5, 9, 7 }, { 4, 6, 9, 8 } };
  int best = 0;
  double bestLen = std::numeric_limits<double>::infinity();
  for (int d = 0; d < 3; ++d)
  {
    double len = 0.0;
    for (int c = 1; c < 4; ++c)
    {
      const double t = V[kDiag[d][0]][c] - V[kDiag[d][1]][c];
      len += t * t;
    }
    if (len < bestLen)
    {
      bestLen = len;
      best = d;
    }
  }
  int child[8][4] = { { 0, 4, 6, 7 }, { 4, 1, 5, 8 }, { 6, 5, 2, 9 }, { 7, 8, 9, 3 } };
  for (int k = 0; k < 4; ++k)
  {
    child[4 + k][0] = kDiag[best][0];
    child[4 + k][1] = kDiag[best][1];
    child[4 + k][2] = kEquator[best][k];
    child[4 + k][3] = kEquator[best][(k + 1) % 4];
  }
  for (int ch = 0; ch < 8; ++ch)
  {
    for (int k = 0; k < 4; ++k)
    {
      for (int c = 0; c < 4; ++c)
      {
        kids[ch][k][c] = V[child[ch][k]][c];
      }
    }
  }
}
} // namespace elementdetail

/// Prove det J > 0 over the whole element.
/// - Work in normalised local coordinates ((P_i - P0) / ElementSize), so thresholds are
///   relative: scale = ElementSize^3; bounds are reported in det J units.
/// - A piece (sub-tetrahedron of the parameter tet) whose 20 coefficients all exceed the
///   threshold is proven; a piece with a corner value (= a coefficient) <= 0 makes the
///   element invalid (corner value in (0, threshold]: invalid and Inconclusive); otherwise
///   it is split into 8 by its edge midpoints (SplitParamTet) and only inconclusive
///   children are kept, breadth first.
/// - Degenerate (ElementSize 0) or non-finite input: Valid = false, Inconclusive = false,
///   bounds 0.
/// - Sub-piece coefficients come from the blossom of the root cubic (exact, no
///   re-interpolation, orientation-free).
/// - Pieces still inconclusive at maxDepth, or when maxSubdivisions pieces have been
///   subdivided: Valid = false, Inconclusive = true. Callers treat "not proven valid" as
///   invalid.
/// Cost: at most min(maxSubdivisions, sum_{d<maxDepth} 8^d) subdivisions, 8 piece
/// evaluations (20 blossoms of ~60 flops) each; a typical curved element is proven with
/// 0 subdivisions.
inline ValidityResult CheckValidity(const BezierTet& b, int maxDepth = kValidityMaxDepth,
  int maxSubdivisions = kValidityMaxSubdivisions)
{
  ValidityResult res{ false, 0.0, 0.0, 0, false };
  const double L = ElementSize(b);
  for (const Vec3& p : b.P)
  {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    {
      return res;
    }
  }
  if (!(L > 0.0) || !std::isfinite(L))
  {
    return res;
  }
  BezierTet local;
  for (int i = 0; i < 10; ++i)
  {
    local.P[i] = (1.0 / L) * (b.P[i] - b.P[0]);
  }
  const DetJBezier root = DetJacobianBezier(local);
  const double scale = L * L * L;
  double maxAbs = 1.0;
  for (double c : root.C)
  {
    maxAbs = std::max(maxAbs, std::fabs(c));
  }
  const double thr = kDetRoundoff * maxAbs;

  struct Piece
  {
    double Q[4][4]; // barycentric corners (root weights l0..l3)
    double MinCoef;
  };
  double provenMin = std::numeric_limits<double>::infinity();
  double valueMin = std::numeric_limits<double>::infinity();

  // Classify a piece: -1 invalid (stop), 0 inconclusive, 1 proven.
  auto classify = [&](const double C[20], double& minCoef) -> int
  {
    double cornerMin = C[0];
    for (int k = 1; k < 4; ++k)
    {
      cornerMin = std::min(cornerMin, C[k]);
    }
    valueMin = std::min(valueMin, cornerMin);
    minCoef = cornerMin;
    for (int g = 4; g < 20; ++g)
    {
      minCoef = std::min(minCoef, C[g]);
    }
    if (!(cornerMin > thr))
    {
      res.Inconclusive = cornerMin > 0.0;
      return -1;
    }
    if (minCoef > thr)
    {
      provenMin = std::min(provenMin, minCoef);
      return 1;
    }
    return 0;
  };

  std::vector<Piece> cur, next;
  Piece p0{};
  for (int k = 0; k < 4; ++k)
  {
    p0.Q[k][k] = 1.0;
  }
  const int rootState = classify(root.C, p0.MinCoef);
  auto finish = [&](bool valid, double lower)
  {
    res.Valid = valid;
    res.MinDetLowerBound = lower * scale;
    res.MinDetUpperBound = valueMin * scale;
    return res;
  };
  if (rootState != 0)
  {
    return finish(rootState == 1, p0.MinCoef);
  }
  cur.push_back(p0);

  // Lower bound over everything not yet proven: pieces cur[from..] and next.
  auto pendingMin = [&](size_t from)
  {
    double m = provenMin;
    for (size_t i = from; i < cur.size(); ++i)
    {
      m = std::min(m, cur[i].MinCoef);
    }
    for (const Piece& q : next)
    {
      m = std::min(m, q.MinCoef);
    }
    return m;
  };

  for (int depth = 1; depth <= maxDepth && !cur.empty(); ++depth)
  {
    next.clear();
    for (size_t pi = 0; pi < cur.size(); ++pi)
    {
      if (res.Subdivisions >= maxSubdivisions)
      {
        res.Inconclusive = true;
        return finish(false, pendingMin(pi));
      }
      ++res.Subdivisions;
      const Piece& par = cur[pi];
      double kids[8][4][4];
      elementdetail::SplitParamTet(par.Q, kids);
      for (int ch = 0; ch < 8; ++ch)
      {
        Piece q;
        std::copy(&kids[ch][0][0], &kids[ch][0][0] + 16, &q.Q[0][0]);
        double C[20];
        for (int g = 0; g < 20; ++g)
        {
          const int* a = elementdetail::kDetJ.Args[g];
          C[g] = BlossomDetJ(root, q.Q[a[0]], q.Q[a[1]], q.Q[a[2]]);
        }
        const int state = classify(C, q.MinCoef);
        if (state < 0)
        {
          return finish(false, std::min(pendingMin(pi), q.MinCoef));
        }
        if (state == 0)
        {
          next.push_back(q);
        }
      }
    }
    cur.swap(next);
  }
  if (!cur.empty())
  {
    res.Inconclusive = true;
    next.clear();
    return finish(false, pendingMin(0));
  }
  return finish(true, provenMin);
}

//------------------------------------------------------------------------------
// 5. Shape classification
//------------------------------------------------------------------------------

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

inline ElementShape Classify(const BezierTet& b, double relTol = 1e-10)
{
  ElementShape s{};
  double coordMax = 0.0;
  for (const Vec3& p : b.P)
  {
    coordMax =
      std::max(coordMax, std::max(std::fabs(p.x), std::max(std::fabs(p.y), std::fabs(p.z))));
  }
  const double tol = std::max(
    relTol * ElementSize(b), kClassifyUlps * std::numeric_limits<double>::epsilon() * coordMax);
  bool straight[6];
  s.LinearEdge = true;
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& pi = b.P[kTetEdge[e][0]];
    const Vec3& pj = b.P[kTetEdge[e][1]];
    straight[e] = Norm((b.P[4 + e] - pi) - 0.5 * (pj - pi)) <= tol;
    s.LinearEdge = s.LinearEdge && straight[e];
  }
  for (int f = 0; f < 4; ++f)
  {
    const int* c = kTetFace[f];
    bool affine = true;
    for (int k = 0; k < 3; ++k)
    {
      affine = affine && straight[kTetPairSlot[c[k]][c[(k + 1) % 3]] - 4];
    }
    s.FaceAffine[f] = affine;
    const Vec3 n = Cross(b.P[c[1]] - b.P[c[0]], b.P[c[2]] - b.P[c[0]]);
    const double nn = Norm(n);
    bool planar = affine;
    if (!affine && nn > 0.0)
    {
      planar = true;
      for (int k = 0; k < 3; ++k)
      {
        const Vec3& q = b.P[kTetPairSlot[c[k]][c[(k + 1) % 3]]];
        planar = planar && std::fabs(Dot(n, q - b.P[c[0]])) <= tol * nn;
      }
    }
    s.FacePlanar[f] = planar;
  }
  return s;
}

//------------------------------------------------------------------------------
// 6. Inversion x -> uvw
//------------------------------------------------------------------------------

enum class InverseStatus
{
  Inside,
  Outside,
  Failed
};

struct InverseResult
{
  Vec3 Uvw;
  InverseStatus Status = InverseStatus::Failed;
  int Iterations = 0;
  double Residual = 0.0; ///< |T(uvw) - x| / ElementSize at the returned uvw
};

struct InverseOptions
{
  /// A converged point is Inside when all four barycentric weights are >= -InsideTolerance
  /// (parameter units; the reference tet has unit legs). 1e-12 is a few hundred ulps of
  /// the converged parameter error, so points on a face are Inside.
  double InsideTolerance = 1e-12;
  /// Newton iterations (each with a backtracking line search). Convergence from the affine
  /// guess takes 3-6 for a reasonably curved element; 50 only bounds pathological cases.
  int MaxIterations = 50;
  /// An iterate with a barycentric weight < -OutsideBox is reported Outside at once: the
  /// preimage of a point of a valid element is never one element size away from the
  /// reference tet, so iterating further only wastes time on points far outside.
  double OutsideBox = 1.0;
  /// Extra Newton iterations once the residual is at round-off level (each improves the
  /// last bits while the residual keeps decreasing).
  int PolishIterations = 2;
};

namespace elementdetail
{
/// Residual T(uvw) - x in local coordinates (d_i = P_i - P0, xl = x - P0) and a bound
/// on its rounding error: the sum of the magnitudes of the terms.
inline Vec3 LocalResidual(const Vec3 d[10], const Vec3& xl, const Vec3& uvw, double& mag)
{
  double B[10];
  BernsteinBasis(uvw, B);
  Vec3 r = -xl;
  mag = Norm(xl);
  for (int i = 1; i < 10; ++i)
  {
    r += B[i] * d[i];
    mag += std::fabs(B[i]) * Norm(d[i]);
  }
  return r;
}

/// Residual round-off level: kResidualUlps units of round-off of the term magnitudes.
/// The residual is a sum of 10 rounded terms plus the rounding of uvw itself, each an
/// ulp or two of the magnitudes; 32 leaves a margin without accepting real error.
constexpr double kResidualUlps = 32.0;

/// Newton step below this (parameter units, times max(1, |uvw|)) means converged: a few
/// ulps of the parameters.
constexpr double kStepTol = 1e-15;

/// Backtracking halvings per Newton step before declaring "no decrease" (2^-30 ~ 1e-9).
constexpr int kMaxHalvings = 30;

} // namespace elementdetail

/// Exact affine inverse through the four corners (for LinearEdge elements, where T is
/// affine), with one step of iterative refinement. Status Failed if the corners are
/// (numerically) coplanar.
inline InverseResult InvertAffine(const BezierTet& b, const Vec3& x, const InverseOptions& opt = {})
{
  InverseResult res;
  Jacobian A;
  for (int a = 0; a < 3; ++a)
  {
    A.Col[a] = b.P[a + 1] - b.P[0];
  }
  const Vec3 xl = x - b.P[0];
  Vec3 uvw;
  const double L = ElementSize(b);
  if (!(L > 0.0) || !SolveJacobian(A, xl, uvw))
  {
    return res;
  }
  const Vec3 r = uvw.x * A.Col[0] + uvw.y * A.Col[1] + uvw.z * A.Col[2] - xl;
  Vec3 du;
  if (SolveJacobian(A, r, du))
  {
    uvw -= du;
  }
  res.Uvw = uvw;
  res.Iterations = 1;
  double mag;
  Vec3 d[10];
  for (int i = 0; i < 10; ++i)
  {
    d[i] = b.P[i] - b.P[0];
  }
  res.Residual = Norm(elementdetail::LocalResidual(d, xl, uvw, mag)) / L;
  res.Status =
    MinWeight(uvw) >= -opt.InsideTolerance ? InverseStatus::Inside : InverseStatus::Outside;
  return res;
}

/// An element relative to its control point 0 (D[i] = P[i] - P[0]), the form
/// InvertNear works in: made once when many points of one element are
/// inverted (a segment's field samples), not once per point.
struct LocalTet
{
  Vec3 P0;
  Vec3 D[10];
};

inline LocalTet MakeLocalTet(const BezierTet& b)
{
  LocalTet t;
  t.P0 = b.P[0];
  for (int i = 1; i < 10; ++i)
  {
    t.D[i] = b.P[i] - b.P[0];
  }
  return t;
}

/// Fast inversion from a close guess, for points known to lie in the element
/// (samples between two face hits of a ray): plain Newton steps without line
/// search, at most kNearIterations; converged when the step is below 1e-13 in
/// parameter units (then the error is already at round-off, Newton being
/// quadratic), or when two contracting steps s1 > s2, s2 <= 1e-7, predict the
/// next one, K s2^2 with K = s2 / s1^2, at <= 1e-16: that step would only
/// confirm (a third of an inversion's cost on Figure 7, whose first steps
/// from the predictor reach 1e-4). Were the convergence only linear (ratio
/// r = s2 / s1, next step r s2 > K s2^2), the error left is
/// sqrt(1e-16 s2) <= 3.2e-12, still far below the field fit's 1e-7 of the
/// range and the cutter's 1e-10. Returns false if not converged: callers then
/// use Invert. The BezierTet overload makes the LocalTet first.
/// Evaluation uses the homogeneous form: with G_k = dX/dl_k, the Jacobian
/// columns are G_k - G_0 and X = P0 + (1/2) sum_k l_k G_k (Euler, degree 2),
/// all relative to P0 so far-off meshes keep their precision.
constexpr int kNearIterations = 8;

inline bool InvertNear(const LocalTet& t, const Vec3& x, const Vec3& guess, Vec3& uvw)
{
  const Vec3* d = t.D;
  const Vec3 xl = x - t.P0;
  uvw = guess;
  double prev = 0; // the previous step's size
  for (int it = 0; it < kNearIterations; ++it)
  {
    const double l0 = 1.0 - uvw.x - uvw.y - uvw.z, l1 = uvw.x, l2 = uvw.y, l3 = uvw.z;
    // G_k / 2 = l_k P_k + sum over edges (k, j) of l_j P_kj (P_0 = 0 locally).
    const Vec3 g0 = l1 * d[4] + l2 * d[6] + l3 * d[7];
    const Vec3 g1 = l1 * d[1] + l0 * d[4] + l2 * d[5] + l3 * d[8];
    const Vec3 g2 = l2 * d[2] + l1 * d[5] + l0 * d[6] + l3 * d[9];
    const Vec3 g3 = l3 * d[3] + l0 * d[7] + l1 * d[8] + l2 * d[9];
    const Vec3 r = l0 * g0 + l1 * g1 + l2 * g2 + l3 * g3 - xl; // X - x
    const Vec3 c0 = 2.0 * (g1 - g0), c1 = 2.0 * (g2 - g0), c2 = 2.0 * (g3 - g0);
    const double det = Det3(c0, c1, c2);
    if (!(std::fabs(det) > 0.0))
    {
      return false;
    }
    const double inv = 1.0 / det;
    const Vec3 step(
      Det3(r, c1, c2) * inv, Det3(c0, r, c2) * inv, Det3(c0, c1, r) * inv);
    uvw -= step;
    const double sn = std::max(std::fabs(step.x), std::max(std::fabs(step.y), std::fabs(step.z)));
    if (!(sn < 1.0))
    {
      return false; // diverging: let the robust path handle it
    }
    if (sn <= 1e-13)
    {
      return true;
    }
    if (sn <= 1e-7 && sn < prev)
    {
      const double ratio = sn / prev;
      if (sn * ratio * ratio <= 1e-16) // K sn^2 = sn^3 / prev^2
      {
        return true;
      }
    }
    prev = sn;
  }
  return false;
}

inline bool InvertNear(const BezierTet& b, const Vec3& x, const Vec3& guess, Vec3& uvw)
{
  return InvertNear(MakeLocalTet(b), x, guess, uvw);
}

/// Newton inversion of T(uvw) = x.
/// - Local coordinates relative to P0; residual round-off level estimated per iterate
///   (kResidualUlps * eps * sum of term magnitudes).
/// - Start: *initialGuess, else the affine inverse of the corners, else the centroid.
/// - Each Newton step is halved until |residual| decreases (kMaxHalvings).
/// - Converged when the step is below kStepTol, or when no decrease is possible with the
///   residual at round-off, or after PolishIterations iterations at round-off.
/// - Inside: converged, residual at round-off and all weights >= -InsideTolerance.
///   Outside: converged with a weight < -InsideTolerance, or an iterate left the box
///   (a weight < -OutsideBox). Failed: singular Jacobian, stagnation with a residual above
///   round-off, or MaxIterations reached. Never Inside unless converged at round-off.
inline InverseResult Invert(const BezierTet& b, const Vec3& x, const Vec3* initialGuess = nullptr,
  const InverseOptions& opt = {})
{
  constexpr double eps = std::numeric_limits<double>::epsilon();
  InverseResult res;
  const double L = ElementSize(b);
  if (!(L > 0.0) || !std::isfinite(L) || !std::isfinite(x.x) || !std::isfinite(x.y) ||
    !std::isfinite(x.z))
  {
    return res;
  }
  Vec3 d[10];
  for (int i = 0; i < 10; ++i)
  {
    d[i] = b.P[i] - b.P[0];
  }
  const Vec3 xl = x - b.P[0];

  Vec3 uvw(0.25, 0.25, 0.25);
  if (initialGuess)
  {
    uvw = *initialGuess;
  }
  else
  {
    Jacobian A;
    for (int a = 0; a < 3; ++a)
    {
      A.Col[a] = d[a + 1];
    }
    Vec3 g;
    if (SolveJacobian(A, xl, g))
    {
      uvw = g;
    }
  }

  double mag;
  Vec3 r = elementdetail::LocalResidual(d, xl, uvw, mag);
  double rn = Norm(r);
  bool converged = false;
  bool leftBox = false;
  int polish = 0;
  int it = 0;
  while (it < opt.MaxIterations)
  {
    ++it;
    // Jacobian from the local control points (same as EvalJacobian).
    double dB[3][10];
    BernsteinDerivatives(uvw, dB);
    Jacobian J;
    for (int i = 1; i < 10; ++i)
    {
      for (int a = 0; a < 3; ++a)
      {
        J.Col[a] += dB[a][i] * d[i];
      }
    }
    Vec3 dx;
    if (!SolveJacobian(J, -r, dx))
    {
      converged = rn <= elementdetail::kResidualUlps * eps * mag;
      break;
    }
    const double stepNorm = Norm(dx);
    double alpha = 1.0;
    bool accepted = false;
    Vec3 trial;
    Vec3 rt;
    double magT = 0.0;
    double rnT = 0.0;
    for (int h = 0; h < elementdetail::kMaxHalvings; ++h)
    {
      trial = uvw + alpha * dx;
      rt = elementdetail::LocalResidual(d, xl, trial, magT);
      rnT = Norm(rt);
      if (rnT < rn)
      {
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted)
    {
      // No decrease along the Newton direction: converged if already at round-off,
      // otherwise stuck (a local minimum of |T - x|: x is not in the image nearby).
      converged = rn <= elementdetail::kResidualUlps * eps * mag;
      break;
    }
    uvw = trial;
    r = rt;
    rn = rnT;
    mag = magT;
    if (MinWeight(uvw) < -opt.OutsideBox)
    {
      leftBox = true;
      break;
    }
    const double uvwMag =
      std::max(1.0, std::max(std::fabs(uvw.x), std::max(std::fabs(uvw.y), std::fabs(uvw.z))));
    if (alpha * stepNorm <= elementdetail::kStepTol * uvwMag)
    {
      converged = true;
      break;
    }
    if (rn <= elementdetail::kResidualUlps * eps * mag && ++polish > opt.PolishIterations)
    {
      converged = true;
      break;
    }
  }
  res.Uvw = uvw;
  res.Iterations = it;
  res.Residual = rn / L;
  if (leftBox)
  {
    res.Status = InverseStatus::Outside;
  }
  else if (converged && rn <= elementdetail::kResidualUlps * eps * mag)
  {
    res.Status =
      MinWeight(uvw) >= -opt.InsideTolerance ? InverseStatus::Inside : InverseStatus::Outside;
  }
  else
  {
    res.Status = InverseStatus::Failed;
  }
  return res;
}

/// Bounds of the control points (contain the element by the convex hull
/// property; PatchBounds' twin).
inline Box3 ElementBounds(const BezierTet& b)
{
  Box3 box;
  for (const Vec3& p : b.P)
  {
    box.Add(p);
  }
  return box;
}

/// LocateInElement's restarts: Newton again from the centroid, then from the
/// kLocateRestarts points of the degree-kLocateLatticeDegree parameter lattice
/// (35 points, pulled 15 % towards the centroid) whose images lie closest to x.
/// Measured (TestElement Invert.LocateInElementRestarts, valid elements with
/// edge nodes moved up to 40 % of the edge): from the affine guess alone Newton
/// ends outside for 0.8 % of inside points; with these restarts for none of
/// 800 000 (one start fewer left 1).
constexpr int kLocateLatticeDegree = 4;
constexpr int kLocateRestarts = 3;

/// Point location in one element: is x inside, and where? Invert from guess (or
/// the affine guess); where that ends Outside or Failed on a point inside the
/// control points' box, Invert again from the restarts above. Why: on a valid
/// element the map is one-to-one inside, so there is one inside preimage, but
/// a curved element's map folds outside the element, and from a poor start
/// Newton can settle on a spurious preimage there (weights -0.3 and less for a
/// point well inside). The first Inside result is returned, else the first
/// run's. A point outside the box costs one run, one inside the box but
/// outside the element up to five (and 35 position evaluations).
inline InverseResult LocateInElement(
  const BezierTet& b, const Vec3& x, const Vec3* guess = nullptr, const InverseOptions& opt = {})
{
  const InverseResult first = Invert(b, x, guess, opt);
  if (first.Status == InverseStatus::Inside)
  {
    return first;
  }
  // The pad covers the Inside tolerance (1e-12 parameter units) many times over.
  const Box3 box = ElementBounds(b);
  const double pad = 1e-9 * ElementSize(b);
  for (int a = 0; a < 3; ++a)
  {
    if (!(x[a] >= box.Min[a] - pad && x[a] <= box.Max[a] + pad))
    {
      return first;
    }
  }
  const Vec3 centroid(0.25, 0.25, 0.25);
  if (guess)
  {
    const InverseResult r = Invert(b, x, nullptr, opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  {
    const InverseResult r = Invert(b, x, &centroid, opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  // The kLocateRestarts lattice points nearest to x in space, by insertion.
  constexpr int n = kLocateLatticeDegree;
  Vec3 best[kLocateRestarts];
  double bestDist[kLocateRestarts];
  int nBest = 0;
  for (int i = 0; i <= n; ++i)
  {
    for (int j = 0; i + j <= n; ++j)
    {
      for (int k = 0; i + j + k <= n; ++k)
      {
        const Vec3 uvw = 0.85 *
            Vec3(
              static_cast<double>(i) / n, static_cast<double>(j) / n, static_cast<double>(k) / n) +
          0.15 * centroid;
        const Vec3 dx = EvalPosition(b, uvw) - x;
        const double dist = Dot(dx, dx);
        int at = nBest < kLocateRestarts ? nBest++ : kLocateRestarts;
        for (; at > 0 && bestDist[at - 1] > dist; --at)
        {
          if (at < kLocateRestarts)
          {
            best[at] = best[at - 1];
            bestDist[at] = bestDist[at - 1];
          }
        }
        if (at < kLocateRestarts)
        {
          best[at] = uvw;
          bestDist[at] = dist;
        }
      }
    }
  }
  for (int q = 0; q < nBest; ++q)
  {
    const InverseResult r = Invert(b, x, &best[q], opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  return first;
}

/// Bounds on a field's derivatives along straight lines through an element,
/// per unit length: Slope >= |grad_x f| and Curvature >= |f''| (the second
/// derivative along a unit-speed line), everywhere in the element. +inf where
/// ElementDerivativeBounds gives none (strongly curved elements).
struct FieldDerivativeBounds
{
  double Slope = HUGE_VAL;
  double Curvature = HUGE_VAL;
};

namespace elementdetail
{
/// An upper bound on the spectral norm of the 3x3 matrix with columns (or
/// rows) a[0..2]: the smaller of |A|_F and the square root of the Gershgorin
/// bound on lambda_max(A^T A) (exact for orthogonal columns, where |A|_F is up
/// to sqrt(3) loose). Rounding: 1e-13 relative.
inline double SpectralNormBound(const Vec3 a[3])
{
  double rowMax = 0, frob2 = 0;
  for (int i = 0; i < 3; ++i)
  {
    double row = 0;
    for (int j = 0; j < 3; ++j)
    {
      row += std::fabs(Dot(a[i], a[j]));
    }
    rowMax = std::max(rowMax, row);
    frob2 += Dot(a[i], a[i]);
  }
  return std::sqrt(std::min(rowMax, frob2)) * (1 + 1e-13);
}

/// What ElementDerivativeBounds works from: the Jacobian J (columns dx/du_a)
/// and grad_u f at the element's corners (both affine in the weights, so any
/// point's values are the weighted corner values), and the constant second
/// derivatives in u of the field, H_ab, and of the map, X_ab, with
/// XNorm >= the norm of the bilinear map (v, w) -> sum_ab X_ab v_a w_b.
struct DerivativeData
{
  Vec3 J[4][3];
  Vec3 G[4];
  double H[3][3];
  Vec3 X[3][3];
  double XNorm;
};

/// Refinement depth of ElementDerivativeBounds: at most 1 + 8 simplices
/// (~1.5 us an element), only where the Jacobian varies by more than an eighth
/// of its smallest singular value. Depth 2 (73 simplices) saves another 2 % of
/// Figure 8's instructions but costs 15-20 us per curved element: 20 s of
/// set-up for a million of them.
constexpr int kDerivativeBoundDepth = 1;

/// ElementDerivativeBounds over the sub-simplex with corner weights Q (rows),
/// raising slope and curvature to its bounds. Weyl: over the simplex
/// sigma_min(J) >= sigma = sigma_min(Jm) - max_k |J_k - Jm|_2 with Jm the mean
/// of its corner values, sigma_min(Jm) >= 1 / |Jm^-1|_2. Along a unit line
/// u' = J^-1 d and f'' = u'^T (H - g . X) u' with g = grad_x f = J^-T grad_u f.
/// At the simplex's gc = Jm^-T (mean grad_u f) the two terms are combined,
/// Mc = H - gc . X and P = Jm^-T Mc Jm^-1 (where they cancel: a field
/// quadratic in x has a constant physical Hessian), and what the simplex adds
/// is bounded apart: u' = Jm^-1 d + delta, |Jm^-1 d| <= 1 / sm,
/// |delta| = |J^-1 (Jm - J) Jm^-1 d| <= dev / (sigma sm) = e, and
/// |g - gc| <= (max_k |G_k - Gm| + dev |gc|) / sigma = dg, so
/// |f''| <= |P| + |Mc| (2 e / sm + e^2) + dg |X| / sigma^2.
inline void BoundSubTet(
  const DerivativeData& dd, const double Q[4][4], int depth, double& slope, double& curvature)
{
  Vec3 jk[4][3], gk[4], jm[3], gm;
  double g = 0;
  for (int k = 0; k < 4; ++k)
  {
    for (int i = 0; i < 4; ++i)
    {
      for (int a = 0; a < 3; ++a)
      {
        jk[k][a] += Q[k][i] * dd.J[i][a];
      }
      gk[k] += Q[k][i] * dd.G[i];
    }
    for (int a = 0; a < 3; ++a)
    {
      jm[a] += 0.25 * jk[k][a];
    }
    gm += 0.25 * gk[k];
    g = std::max(g, Norm(gk[k]));
  }
  double dev = 0, devG = 0;
  for (int k = 0; k < 4; ++k)
  {
    const Vec3 d[3] = { jk[k][0] - jm[0], jk[k][1] - jm[1], jk[k][2] - jm[2] };
    dev = std::max(dev, SpectralNormBound(d));
    devG = std::max(devG, Norm(gk[k] - gm));
  }
  // The corner values carry a few ulp of |J| and |G| from the weighting.
  dev += 1e-14 * SpectralNormBound(jm);
  devG += 1e-14 * g;
  // Jm^-1 has the rows r_a / det.
  const Vec3 r[3] = { Cross(jm[1], jm[2]), Cross(jm[2], jm[0]), Cross(jm[0], jm[1]) };
  const double det = Dot(jm[0], r[0]);
  const double sm = std::fabs(det) / SpectralNormBound(r) * (1 - 1e-13);
  if (depth < kDerivativeBoundDepth && dev > 0.125 * sm)
  {
    double kids[8][4][4];
    SplitParamTet(Q, kids);
    for (const auto& kid : kids)
    {
      BoundSubTet(dd, kid, depth + 1, slope, curvature);
    }
    return;
  }
  const double sigma = sm - dev * (1 + 1e-13);
  if (!(sigma > 0) || !std::isfinite(sigma))
  {
    slope = curvature = HUGE_VAL;
    return;
  }
  const Vec3 gc = (1.0 / det) * (gm.x * r[0] + gm.y * r[1] + gm.z * r[2]);
  Vec3 mc[3], mr[3], pc[3];
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      mc[a][b] = dd.H[a][b] - Dot(gc, dd.X[a][b]);
    }
  }
  for (int a = 0; a < 3; ++a)
  {
    // Row a of Mc Jm^-1, then row a of P ((Jm^-1)_ai = r_a[i] / det).
    mr[a] = (1.0 / det) * (mc[a][0] * r[0] + mc[a][1] * r[1] + mc[a][2] * r[2]);
  }
  for (int i = 0; i < 3; ++i)
  {
    pc[i] = (1.0 / det) * (r[0][i] * mr[0] + r[1][i] * mr[1] + r[2][i] * mr[2]);
  }
  // gc and P carry the round-off of 3x3 solves: the 1e-12 terms cover it.
  const double mn = SpectralNormBound(mc);
  const double e = dev / (sigma * sm);
  const double dg = (devG + dev * Norm(gc)) / sigma + 1e-12 * Norm(gc);
  const double pn = SpectralNormBound(pc) + 1e-12 * mn / (sm * sm);
  const double sl = g / sigma * (1 + 1e-13);
  const double cu =
    (pn + mn * (2 * e / sm + e * e) + dg * dd.XNorm / (sigma * sigma)) * (1 + 1e-12);
  slope = std::max(slope, sl);
  curvature = std::max(curvature, cu);
}
} // namespace elementdetail

/// FieldDerivativeBounds of element b with field Bezier coefficients c.
/// Slope: over a simplex of the parameter tetrahedron J and grad_u f are
/// convex combinations of their corner values, so |grad_u f| <= its largest
/// corner value and sigma_min(J) >= sigma (Weyl); then |grad_x f| <=
/// max |grad_u f| / sigma. Curvature: along x(t) = x0 + t d the parameters
/// satisfy J u' = d and, differentiated, J u'' = -X(u', u'), so f'' =
/// u'^T (H - grad_x f . X) u' (elementdetail::BoundSubTet bounds it). In
/// barycentric form f = l^T C l (C_ij = c[TetNode(i, j)]), so H_ab = 2 (C_ab -
/// C_a0 - C_0b + C_00), and X alike from the control points; at corner i,
/// dx/dl_j = 2 P_ij (no basis is evaluated).
/// Where J varies by more than an eighth of its smallest singular value
/// (twisted elements: over the whole element the Weyl bound is then near 0
/// or none) the bounds are taken over its 8 sub-simplices (SplitParamTet). Rounding: every computed
/// quantity is relative-accurate to a few ulp; the 1e-12 to 1e-14 terms make the bounds hold over
/// them.
inline FieldDerivativeBounds ElementDerivativeBounds(const BezierTet& b, const double c[10])
{
  elementdetail::DerivativeData dd;
  for (int i = 0; i < 4; ++i)
  {
    for (int a = 0; a < 3; ++a)
    {
      // d/du_a = d/dl_{a+1} - d/dl_0 at corner i.
      const int ia = kTetNode[i][a + 1], i0 = kTetNode[i][0];
      dd.J[i][a] = 2.0 * (b.P[ia] - b.P[i0]);
      dd.G[i][a] = 2.0 * (c[ia] - c[i0]);
    }
  }
  for (int a = 1; a <= 3; ++a)
  {
    for (int k = 1; k <= 3; ++k)
    {
      const int ak = kTetNode[a][k], a0 = kTetNode[a][0], k0 = kTetNode[0][k];
      dd.H[a - 1][k - 1] = 2.0 * (c[ak] - c[a0] - c[k0] + c[0]);
      dd.X[a - 1][k - 1] = 2.0 * (b.P[ak] - b.P[a0] - b.P[k0] + b.P[0]);
    }
  }
  // |X(v, w)|^2 = sum_m (v^T X_m w)^2 <= sum_m |X_m|_2^2 |v|^2 |w|^2.
  double x2 = 0;
  for (int m = 0; m < 3; ++m)
  {
    const Vec3 xm[3] = { { dd.X[0][0][m], dd.X[0][1][m], dd.X[0][2][m] },
      { dd.X[1][0][m], dd.X[1][1][m], dd.X[1][2][m] },
      { dd.X[2][0][m], dd.X[2][1][m], dd.X[2][2][m] } };
    const double n = elementdetail::SpectralNormBound(xm);
    x2 += n * n;
  }
  dd.XNorm = std::sqrt(x2) * (1 + 1e-13);
  const double whole[4][4] = { { 1, 0, 0, 0 }, { 0, 1, 0, 0 }, { 0, 0, 1, 0 }, { 0, 0, 0, 1 } };
  double slope = 0, curvature = 0;
  elementdetail::BoundSubTet(dd, whole, 0, slope, curvature);
  FieldDerivativeBounds fb;
  if (std::isfinite(slope) && std::isfinite(curvature))
  {
    fb.Slope = slope;
    fb.Curvature = curvature;
  }
  return fb;
}

} // namespace cq

#endif
