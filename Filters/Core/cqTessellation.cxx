// SPDX-License-Identifier: BSD-3-Clause
#include "cqTessellation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cq
{

/// The point k/N of the way from a to b on the quadratic edge (a, m, b), evaluated
/// the same way whichever end it is walked from (ends in lexicographic order), so
/// the tessellations of two faces sharing an edge have bit-identical vertices
/// along it and the watertight triangle test leaves no crack between them.
static Vec3 CanonicalEdgePoint(Vec3 a, const Vec3& m, Vec3 b, int k, int N)
{
  if (b.x < a.x || (b.x == a.x && (b.y < a.y || (b.y == a.y && b.z < a.z))))
  {
    std::swap(a, b);
    k = N - k;
  }
  const double t = static_cast<double>(k) / N;
  const double u = static_cast<double>(N - k) / N;
  return (u * u) * a + (2.0 * u * t) * m + (t * t) * b;
}

TessellatedPatch Tessellate(const BezierTri& b, int N)
{
  TessellatedPatch tp;
  N = std::max(1, N);
  tp.N = N;
  tp.Verts.resize(static_cast<size_t>((N + 1) * (N + 2) / 2));
  const double h = 1.0 / N;
  for (int j = 0; j <= N; ++j)
  {
    for (int i = 0; i + j <= N; ++i)
    {
      // Edges (P0 P1: t = 0, P0 P2: s = 0, P1 P2: s + t = 1) evaluated canonically, so
      // faces sharing an edge (neighbours, or two faces of one boundary) meet exactly.
      Vec3& v = tp.Verts[tp.Index(i, j)];
      if (j == 0)
      {
        v = CanonicalEdgePoint(b.P[0], b.P[3], b.P[1], i, N);
      }
      else if (i == 0)
      {
        v = CanonicalEdgePoint(b.P[0], b.P[5], b.P[2], j, N);
      }
      else if (i + j == N)
      {
        v = CanonicalEdgePoint(b.P[1], b.P[4], b.P[2], j, N);
      }
      else
      {
        v = PatchPoint(b, i * h, j * h);
      }
    }
  }
  tp.RowBoxes.resize(N);
  for (int j = 0; j < N; ++j)
  {
    for (int i = 0; i + j <= N; ++i)
    {
      tp.RowBoxes[j].Add(tp.Verts[tp.Index(i, j)]);
      if (i + j + 1 <= N)
      {
        tp.RowBoxes[j].Add(tp.Verts[tp.Index(i, j + 1)]);
      }
    }
    tp.Bounds.Add(tp.RowBoxes[j]);
  }
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  double mag = 0;
  for (int k = 0; k < 3; ++k)
  {
    mag = std::max(mag, std::max(std::fabs(tp.Bounds.Min[k]), std::fabs(tp.Bounds.Max[k])));
  }
  tp.Pad = 1e-9 * Norm(tp.Bounds.Max - tp.Bounds.Min) + 8 * kEps * mag;
  return tp;
}

} // namespace cq
