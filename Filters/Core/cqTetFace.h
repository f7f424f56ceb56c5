// SPDX-License-Identifier: BSD-3-Clause
// The boundary faces of a quadratic tetrahedron as quadratic Bezier triangles:
// extraction (FaceOf), evaluation and derivatives, and the map from face
// parameters (s, t) to the element's (u, v, w).
#ifndef cqTetFace_h
#define cqTetFace_h

#include "cqBasis.h"
#include "cqTypes.h"

namespace cq
{

/// Triangle analogue: slot of e_i + e_j in the six-slot triangle order.
constexpr int kTriPairSlot[3][3] = { { 0, 3, 5 }, { 3, 1, 4 }, { 5, 4, 2 } };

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

} // namespace cq

#endif
