// SPDX-License-Identifier: BSD-3-Clause
// The paper's way of intersecting a quadratic Bezier triangle (section 5.2, step 1): an N x N
// uniform grid on the parameter triangle (N^2 flat triangles; N = 20 gives the paper's 400),
// watertight ray/triangle tests, parameters interpolated linearly. The tessellation is made once
// per mesh (cqTessellation.cxx), the tests per ray. No VTK includes.
#ifndef cqTessellation_h
#define cqTessellation_h

#include "cqFlatTriangle.h"
#include "cqPatch.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace cq
{

/// The patch sampled on the uniform grid P(i/N, j/N), i + j <= N, cached by callers. Triangles
/// of grid row j (between vertex rows j and j + 1) are culled together by RowBoxes[j].
struct TessellatedPatch
{
  int N = 0;
  std::vector<Vec3> Verts;
  std::vector<Box3> RowBoxes;
  Box3 Bounds;
  double Pad = 0; ///< box padding that keeps the culling conservative under round-off
  int Index(int i, int j) const { return j * (N + 1) - j * (j - 1) / 2 + i; }
};

/// Samples the patch on the N x N grid (N < 1 counts as 1). Vertices on the patch's edges are
/// evaluated canonically, so faces sharing an edge meet exactly.
TessellatedPatch Tessellate(const BezierTri& b, int N);

/// Paper's method on a cached tessellation: every flat triangle hit (watertight), (U, V) mapped
/// linearly from the sub-triangle's barycentrics, S from the flat triangle, DDotN scaled by N^2
/// so it approximates Direction . (dS x dT). Hits on shared sub-triangle edges or vertices are
/// reported once (parameter distance <= 1e-10). Tangent is never set. Returns the number of hits
/// written (<= maxHits), sorted by S.
inline int IntersectTessellated(
  const TessellatedPatch& tp, const Ray& ray, double sMin, double sMax, PatchHit out[], int maxHits)
{
  const int N = tp.N;
  if (N < 1 || maxHits <= 0 || !detail::RayHitsBox(tp.Bounds, tp.Pad, ray, sMin, sMax))
  {
    return 0;
  }
  const WatertightRay w = MakeWatertightRay(ray);
  if (!w.Valid)
  {
    return 0;
  }
  constexpr int kLocal = 64;
  PatchHit hits[kLocal];
  int nHits = 0;
  const double invN = 1.0 / N;
  const double n2 = double(N) * N;
  std::vector<detail::Sheared> row0, row1; // sheared vertices of the two vertex rows
  auto shearRow = [&](int j, std::vector<detail::Sheared>& r)
  {
    r.resize(N + 1 - j);
    for (int i = 0; i + j <= N; ++i)
    {
      r[i] = detail::Shear(w, tp.Verts[tp.Index(i, j)]);
    }
  };
  auto record = [&](const Vec3& a, const Vec3& b, const Vec3& c, double l0, double l1, double l2,
                  double s, double ia, double ja, double ib, double jb, double ic, double jc)
  {
    PatchHit h;
    h.S = s;
    h.U = (l0 * ia + l1 * ib + l2 * ic) * invN;
    h.V = (l0 * ja + l1 * jb + l2 * jc) * invN;
    h.DDotN = n2 * Dot(ray.Direction, Cross(b - a, c - a));
    h.Tangent = false;
    const double lMin = std::min(1.0 - h.U - h.V, std::min(h.U, h.V));
    h.OnEdge = lMin <= kPatchEdgeTol;
    for (int k = 0; k < nHits; ++k)
    {
      if (std::fabs(hits[k].U - h.U) + std::fabs(hits[k].V - h.V) <= 1e-10)
      {
        return; // same point reached through a shared sub-triangle edge or vertex
      }
    }
    if (nHits < kLocal)
    {
      hits[nHits++] = h;
    }
  };
  for (int j = 0; j < N; ++j)
  {
    if (!detail::RayHitsBox(tp.RowBoxes[j], tp.Pad, ray, sMin, sMax))
    {
      continue;
    }
    shearRow(j, row0);
    shearRow(j + 1, row1);
    for (int i = 0; i + j < N; ++i)
    {
      double l0, l1, l2, s;
      // Up triangle (i,j), (i+1,j), (i,j+1).
      if (detail::WatertightSheared(row0[i], row0[i + 1], row1[i], sMin, sMax, l0, l1, l2, s))
      {
        record(tp.Verts[tp.Index(i, j)], tp.Verts[tp.Index(i + 1, j)], tp.Verts[tp.Index(i, j + 1)],
          l0, l1, l2, s, i, j, i + 1, j, i, j + 1);
      }
      // Down triangle (i+1,j), (i+1,j+1), (i,j+1).
      if (i + j + 1 < N &&
        detail::WatertightSheared(row0[i + 1], row1[i + 1], row1[i], sMin, sMax, l0, l1, l2, s))
      {
        record(tp.Verts[tp.Index(i + 1, j)], tp.Verts[tp.Index(i + 1, j + 1)],
          tp.Verts[tp.Index(i, j + 1)], l0, l1, l2, s, i + 1, j, i + 1, j + 1, i, j + 1);
      }
    }
  }
  std::sort(hits, hits + nHits, [](const PatchHit& a, const PatchHit& b) { return a.S < b.S; });
  const int n = std::min(nHits, maxHits);
  std::copy(hits, hits + n, out);
  return n;
}

inline int IntersectPatchTessellated(
  const BezierTri& b, const Ray& ray, int N, double sMin, double sMax, PatchHit out[], int maxHits)
{
  return IntersectTessellated(Tessellate(b, N), ray, sMin, sMax, out, maxHits);
}

} // namespace cq

#endif
