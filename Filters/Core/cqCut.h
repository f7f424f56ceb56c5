// SPDX-License-Identifier: BSD-3-Clause
// Cutting planes by in-plane rays (Wiley et al. 2004, section 9): one ray per
// row of samples, segments from the ray caster's code (cqSegments.h), and per
// sample the containing element and its exact parameter coordinates.
#ifndef cqCut_h
#define cqCut_h

#include "cqParameterCurve.h"
#include "cqSegments.h"
#include "cqTraceRay.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace cq
{

/// A sample of a row: the element containing it (-1: outside the mesh) and
/// the parameter coordinates there.
struct RowSample
{
  int32_t Element;
  Vec3 Uvw;
  /// Inside only by a closed end: exactly at (or within the tolerance past)
  /// a last exit, or within the tolerance before an entry from outside. A
  /// piece of a mesh split across processes finds such a sample where
  /// another piece may have it inside a half-open segment, which then wins.
  bool Closed;
};

/// Samples x_i = rowStart + i / (n - 1) * rowAxis, i in [0, n). The ray is
/// extended back to where the row's line enters the mesh bounds, so every
/// crossing before the first sample is seen. A sample on a shared face or
/// edge goes to exactly one element: segments are half-open [S0, S1), except
/// that a sample exactly on the mesh's last exit belongs to the last segment.
/// paper: tessellated faces and the paper's parameter curve C(t); otherwise
/// exact inversion warm-started along the row.
inline void SampleRow(const TraceScene& scene, const Vec3& rowStart, const Vec3& rowAxis, int n,
  bool paper, const Box3& meshBox, TraceScratch& scratch, RowSample* out)
{
  for (int i = 0; i < n; ++i)
  {
    out[i].Element = -1;
    out[i].Uvw = Vec3();
    out[i].Closed = false;
  }
  const double a2 = Dot(rowAxis, rowAxis);
  if (!(a2 > 0) || n < 2)
  {
    return;
  }
  // Where the row's line is within the mesh box (slab test, in row units).
  double lo = 0, hi = 1;
  for (int k = 0; k < 3; ++k)
  {
    if (rowAxis[k] != 0)
    {
      double t0 = (meshBox.Min[k] - rowStart[k]) / rowAxis[k];
      double t1 = (meshBox.Max[k] - rowStart[k]) / rowAxis[k];
      if (t0 > t1)
      {
        std::swap(t0, t1);
      }
      lo = std::min(lo, t0);
      hi = std::max(hi, t1);
    }
  }
  const double shift = lo - 1e-3 * (hi - lo) - 1e-3; // start outside the mesh
  Ray ray;
  ray.Origin = rowStart + shift * rowAxis;
  ray.Direction = rowAxis;
  const Mesh& m = *scene.M;
  CollectHits(scene, ray, hi - shift + 1e-3, paper, scratch.Hits);
  if (scratch.Hits.empty())
  {
    return;
  }
  const double dirLen = std::sqrt(a2);
  // Hits and samples closer than this (row units) are at the same place: the
  // sample parameters and the hits are rounded along different paths.
  const double tol = 1e-10 * scene.Size / dirLen;
  BuildSegments(m, ray, scratch.Hits, tol, scratch.Segments);
  const std::vector<RaySegment>& segs = scratch.Segments;
  size_t k = 0;
  Vec3 warm, warm2;
  bool haveWarm2 = false;
  size_t warmSegment = static_cast<size_t>(-1);
  size_t curveSegment = static_cast<size_t>(-1);
  BezierTet tet;
  LocalTet local; // tet relative to its P0, for InvertNear
  Vec3 ctl;       // middle control point of the segment's parameter curve
  for (int i = 0; i < n; ++i)
  {
    const double s = static_cast<double>(i) / (n - 1) - shift;
    // Segments ending before s (beyond the tolerance) are done.
    while (k < segs.size() && segs[k].S1 < s - tol)
    {
      ++k;
    }
    if (k == segs.size())
    {
      break;
    }
    size_t use = k;
    bool closed = false;
    if (s >= segs[k].S1)
    {
      // At (or within tol past) the end of segment k: the next segment if it
      // starts here (half-open: a shared face belongs to the element behind
      // it), else k itself (the mesh's exit is closed).
      if (k + 1 < segs.size() && segs[k + 1].S0 <= s + tol)
      {
        use = k + 1;
      }
      else
      {
        closed = true;
      }
    }
    else if (s < segs[k].S0)
    {
      // Before segment k: inside only within tol of an entry from outside.
      const bool entry = k == 0 || segs[k - 1].S1 < segs[k].S0 - tol;
      if (!(entry && s >= segs[k].S0 - tol))
      {
        continue;
      }
      closed = true;
    }
    const RaySegment& seg = segs[use];
    k = use;
    const int32_t e = seg.Element;
    if (curveSegment != k)
    {
      // Once per segment: the element and the paper's parameter curve, which
      // seeds the first inversion (and is the answer in paper mode).
      tet = m.Element(e);
      if (!m.IsLinearEdge(e))
      {
        ParameterCurve(tet, ray.Direction, seg.Uvw0, seg.Uvw1, ctl);
        local = MakeLocalTet(tet);
      }
      curveSegment = k;
    }
    const Vec3 x = ray.Origin + s * ray.Direction;
    const double len = seg.S1 - seg.S0;
    const double t = len > 0 ? std::min(1.0, std::max(0.0, (s - seg.S0) / len)) : 0.0;
    Vec3 uvw;
    if (m.IsLinearEdge(e))
    {
      uvw = InvertAffine(tet, x).Uvw;
    }
    else
    {
      const Vec3 guess = QuadraticCurve(seg.Uvw0, ctl, seg.Uvw1, t);
      if (paper)
      {
        uvw = guess;
      }
      else
      {
        // From the curve's guess for a segment's first sample (or when the
        // quick Newton does not settle), else from the samples before.
        bool fromGuess = warmSegment != k;
        if (!InvertNear(local, x, fromGuess ? guess : (haveWarm2 ? 2.0 * warm - warm2 : warm), uvw))
        {
          // The quick Newton did not settle: the robust one (never seen to fail
          // inside a valid element; then the curve's guess is the best we have).
          const InverseResult r = LocateInElement(tet, x, &guess);
          uvw = r.Status == InverseStatus::Failed ? guess : r.Uvw;
          fromGuess = true;
        }
        if (fromGuess)
        {
          // The guess's last bits depend on where the row entered the element
          // (on the faces it came through), and Newton's answer keeps a trace
          // of its start: the last steps again, from the answer rounded to a
          // 2^-24 grid, make it depend on the element and the point alone.
          // The samples after it start from it, so the pieces of a mesh split
          // across processes cut bit for bit as the whole mesh does. From
          // 3e-8 away Newton settles in two steps.
          constexpr double kUp = 0x1p24, kDown = 0x1p-24;
          const Vec3 start(std::nearbyint(uvw.x * kUp) * kDown, std::nearbyint(uvw.y * kUp) * kDown,
            std::nearbyint(uvw.z * kUp) * kDown);
          Vec3 settled;
          if (InvertNear(local, x, start, settled))
          {
            uvw = settled;
          }
        }
      }
    }
    out[i].Element = e;
    out[i].Uvw = uvw;
    out[i].Closed = closed;
    // Samples are evenly spaced: extrapolating the last two parameters
    // predicts the next to O(h^2), so Newton needs one or two steps.
    haveWarm2 = warmSegment == k;
    warm2 = warm;
    warm = uvw;
    warmSegment = k;
  }
}

/// Interpolates an input point array at a sample: nodal shape functions for
/// Lagrange cells, Bernstein for Bezier cells, barycentric for VTK_TETRA.
/// values: numComponents per input point, finite. out: numComponents, finite:
/// values near the largest double interpolate without overflow, and a result
/// beyond it (the interpolant overshoots its nodes) saturates at +-DBL_MAX.
inline void InterpolatePointArray(
  const Mesh& m, int32_t e, const Vec3& uvw, const double* values, int numComponents, double* out)
{
  const int64_t* nodes = m.NodeIds.data() + 10 * static_cast<int64_t>(e);
  double w[10];
  int count = 10;
  if (m.Flags[e] & kFlagLinearCell)
  {
    BarycentricWeights(uvw, w);
    count = 4;
  }
  else if (m.Flags[e] & kFlagBezierCell)
  {
    BernsteinBasis(uvw, w);
  }
  else
  {
    LagrangeShapeFunctions(uvw, w);
  }
  for (int c = 0; c < numComponents; ++c)
  {
    double v = 0;
    for (int k = 0; k < count; ++k)
    {
      v += w[k] * values[nodes[k] * numComponents + c];
    }
    if (!std::isfinite(v))
    {
      // A partial sum overflowed: again relative to the largest node value's
      // power of two (exact), so only a result beyond DBL_MAX is lost.
      double m = 0;
      for (int k = 0; k < count; ++k)
      {
        m = std::max(m, std::abs(values[nodes[k] * numComponents + c]));
      }
      const int e = std::ilogb(m);
      v = 0;
      for (int k = 0; k < count; ++k)
      {
        v += w[k] * std::ldexp(values[nodes[k] * numComponents + c], -e);
      }
      v = std::ldexp(v, e);
      if (!std::isfinite(v))
      {
        v = std::copysign(DBL_MAX, v);
      }
    }
    out[c] = v;
  }
}

} // namespace cq

#endif
