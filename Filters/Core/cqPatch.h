// SPDX-License-Identifier: BSD-3-Clause
// Ray against a quadratic Bezier triangle (one face of a curved tetrahedron): the patch itself
// (evaluation, bounds) and what every intersection method reports (PatchHit). No VTK includes.
//
// The methods, one header each (each includes this one):
// - cqFlatTriangle.h: watertight ray/triangle test, for faces that are flat triangles.
// - cqIntersectPatch.h: IntersectPatch, exact (subdivision with certified Newton).
// - cqTessellation.h: the paper's way, flat triangles on an N x N grid of the patch.
//
// Parameter conventions follow cqTypes.h: (s, t), weights m0 = 1 - s - t, m1 = s, m2 = t,
// control points corners 0..2 then edges (0,1), (1,2), (2,0), and
// P(s, t) = sum m_k^2 P_k + 2 (m0 m1 P3 + m1 m2 P4 + m2 m0 P5).
// Ray parameters S are in units of |Direction| (point Origin + S Direction).
#ifndef cqPatch_h
#define cqPatch_h

#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace cq
{

// ---------------------------------------------------------------------------------------------
// Tolerances shared by the methods (the exact method's own are in cqIntersectPatch.h).

/// A root whose barycentric coordinates are all >= -kPatchEdgeTol counts as inside the closed
/// triangle, and it is OnEdge when the smallest one is <= kPatchEdgeTol. Newton refines
/// transversal roots to ~1e-15, so a ray through an edge shared by two faces (same control
/// points) is found by both.
constexpr double kPatchEdgeTol = 1e-12;
/// A line meets a quadratic triangle in at most 4 points (Bezout); room for a margin.
constexpr int kMaxPatchHits = 8;

struct PatchHit
{
  double S = 0;         ///< ray parameter, point Origin + S Direction
  double U = 0;         ///< triangle parameter s of the hit
  double V = 0;         ///< triangle parameter t of the hit
  double DDotN = 0;     ///< Direction . (dS x dT): < 0 entering, > 0 leaving for outward faces
  bool Tangent = false; ///< the ray grazes the surface (double root, DDotN ~ 0)
  bool OnEdge = false;  ///< (U, V) on the boundary within kPatchEdgeTol (see kPatchMaxEdgeWidening)
};

/// Optional diagnostics of one IntersectPatch query.
struct PatchQueryStats
{
  int SubTris = 0; ///< sub-triangles visited (1 on the fast path)
  int NewtonIterations = 0;
  bool Degenerate = false;     ///< ray lies in the plane of a planar patch: reported no hits
  bool BudgetExceeded = false; ///< kPatchMaxSubTris reached: reported no hits
  bool DepthLimited = false;   ///< some sub-triangle reached kPatchMaxDepth
};

// ---------------------------------------------------------------------------------------------
// Evaluation

inline Vec3 PatchPoint(const BezierTri& b, double s, double t)
{
  const double m0 = 1.0 - s - t;
  const Vec3* P = b.P;
  return m0 * (m0 * P[0] + 2.0 * s * P[3] + 2.0 * t * P[5]) + s * (s * P[1] + 2.0 * t * P[4]) +
    (t * t) * P[2];
}

inline void PatchDerivs(const BezierTri& b, double s, double t, Vec3& dS, Vec3& dT)
{
  const double m0 = 1.0 - s - t;
  const Vec3* P = b.P;
  dS = 2.0 * (m0 * (P[3] - P[0]) + s * (P[1] - P[3]) + t * (P[4] - P[5]));
  dT = 2.0 * (m0 * (P[5] - P[0]) + s * (P[4] - P[3]) + t * (P[2] - P[5]));
}

/// dS x dT, unnormalized.
inline Vec3 PatchNormal(const BezierTri& b, double s, double t)
{
  Vec3 dS, dT;
  PatchDerivs(b, s, t, dS, dT);
  return Cross(dS, dT);
}

/// Bounds of the control points (contain the patch by the convex hull property).
inline Box3 PatchBounds(const BezierTri& b)
{
  Box3 box;
  for (const Vec3& p : b.P)
  {
    box.Add(p);
  }
  return box;
}

/// Bound on |P(s,t) - L(s,t)| over the triangle, where L is the flat triangle of the corners
/// at the same parameters. P - L = sum_edges 2 m_i m_j D_ij with D_ij = P_ij - (P_i + P_j)/2,
/// and 2 m_i m_j <= 1/2, sum 2 m_i m_j <= 2/3. A grid sub-triangle of parameter size 1/N has
/// offsets D_ij / N^2, so an N-tessellation is within PatchFlatnessBound / N^2 of the patch.
inline double PatchFlatnessBound(const BezierTri& b)
{
  const double d01 = Norm(b.P[3] - 0.5 * (b.P[0] + b.P[1]));
  const double d12 = Norm(b.P[4] - 0.5 * (b.P[1] + b.P[2]));
  const double d20 = Norm(b.P[5] - 0.5 * (b.P[2] + b.P[0]));
  const double dMax = std::max(d01, std::max(d12, d20));
  return std::min(2.0 / 3.0 * dMax, 0.5 * (d01 + d12 + d20));
}

namespace detail
{
/// Slab test of the ray segment [sMin, sMax] against a box padded by `pad`.
inline bool RayHitsBox(const Box3& b, double pad, const Ray& r, double sMin, double sMax)
{
  double t0 = sMin, t1 = sMax;
  for (int k = 0; k < 3; ++k)
  {
    const double lo = b.Min[k] - pad, hi = b.Max[k] + pad;
    const double o = r.Origin[k], d = r.Direction[k];
    if (d == 0)
    {
      if (o < lo || o > hi)
      {
        return false;
      }
      continue;
    }
    const double inv = 1.0 / d;
    double ta = (lo - o) * inv, tb = (hi - o) * inv;
    if (ta > tb)
    {
      std::swap(ta, tb);
    }
    t0 = ta > t0 ? ta : t0;
    t1 = tb < t1 ? tb : t1;
    if (t0 > t1)
    {
      return false;
    }
  }
  return true;
}
} // namespace detail

} // namespace cq

#endif
