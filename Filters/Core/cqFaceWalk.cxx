// SPDX-License-Identifier: BSD-3-Clause
#include "cqFaceWalk.h"

#include "cqExitSeries.h"
#include "cqFlatTriangle.h"
#include "cqIntersectPatch.h"
#include "cqTetFace.h"

#include <algorithm>
#include <cmath>

namespace cq
{

namespace
{
/// A face crossing the walk uses: where, and the face parameters.
struct WalkHit
{
  bool Found = false;
  bool Unsure = false;
  int32_t Face = -1;
  double S = 0, U = 0, V = 0, DDotN = 0;
  Vec3 Normal; ///< dS x dT there (exits; zero: not computed)
};

/// The ray's walk state, shared by its steps.
struct Walker
{
  const TraceScene& Scene;
  const Mesh& M;
  const Ray& R;
  const PatchRay PRay;
  const WatertightRay WRay;
  const double GroupTol;
};

/// The nearest crossing with s >= sFrom of a boundary face (the face BVH
/// under the boundary masks). The boundary is closed, so from a point
/// outside the mesh the first such crossing enters it, and from a point
/// inside it leaves (which the caller refuses): no interior face is needed.
/// A crossing on `skipFace` within the group tolerance of skipS is the exit
/// just made, not a new one. Unsure when another crossing, a grazing hit or
/// an edge hit lies within the group tolerance of the nearest, or any other
/// within it of sFrom.
WalkHit NearestCrossing(const Walker& w, double sFrom, int32_t skipFace, double skipS)
{
  WalkHit best;
  double second = HUGE_VAL;
  bool bestDoubtful = false;
  bool nearStart = false;
  const double tol = w.GroupTol;
  const double sLo = skipFace >= 0 ? sFrom - tol : sFrom;
  PatchHit ph[kMaxPatchHits];
  w.Scene.Faces.Traverse(
    w.R, sLo, 1e300,
    [&](uint32_t face, double, double sMaxNow) -> double
    {
      const int32_t f = static_cast<int32_t>(face);
      const BezierTri patch = w.M.FacePatch(f);
      const double sHi = std::min(sMaxNow, best.Found ? best.S + tol : 1e300);
      int n = 0;
      if (w.Scene.FaceAffine[f])
      {
        n = IntersectFlatTriangle(w.WRay, patch.P[0], patch.P[1], patch.P[2], sLo, sHi, ph[0]);
      }
      else
      {
        n = IntersectPatch(patch, w.PRay, sLo, sHi, ph, nullptr, true);
      }
      for (int k = 0; k < n; ++k)
      {
        const PatchHit& h = ph[k];
        if (f == skipFace && std::fabs(h.S - skipS) <= tol)
        {
          continue;
        }
        if (h.S <= sFrom + tol)
        {
          nearStart = true;
          continue;
        }
        if (best.Found && h.S >= best.S)
        {
          second = std::min(second, h.S);
          continue;
        }
        if (best.Found)
        {
          second = std::min(second, best.S);
        }
        best.Found = true;
        best.Face = f;
        best.S = h.S;
        best.U = h.U;
        best.V = h.V;
        best.DDotN = h.DDotN;
        bestDoubtful = h.Tangent || h.OnEdge;
      }
      return best.Found ? best.S + tol : 1e300;
    },
    w.Scene.BoundaryFace.data(), w.Scene.BoundaryNode.data());
  best.Unsure = nearStart || (best.Found && (bestDoubtful || second - best.S <= tol));
  return best;
}

/// Newton on the face patch for patch(u, v) = ray(s), from the series'
/// estimate; flat faces by the watertight triangle test.
WalkHit PolishExit(
  const Walker& w, const BezierTri& patch, int32_t face, double u, double v, double s, double sMin)
{
  WalkHit out;
  out.Face = face;
  if (w.Scene.FaceAffine[face])
  {
    PatchHit h;
    if (IntersectFlatTriangle(w.WRay, patch.P[0], patch.P[1], patch.P[2], sMin, 1e300, h) != 1)
    {
      return out;
    }
    out.Found = true;
    out.S = h.S;
    out.U = h.U;
    out.V = h.V;
    out.DDotN = h.DDotN;
    out.Normal = Cross(patch.P[1] - patch.P[0], patch.P[2] - patch.P[0]);
    return out;
  }
  const Vec3& d = w.R.Direction;
  double prev = 0;
  for (int it = 0; it < kWalkPolishIterations; ++it)
  {
    Vec3 dS, dT;
    EvalTriDerivs(patch, u, v, dS, dT);
    const Vec3 r = EvalTri(patch, u, v) - (w.R.Origin + s * d);
    const Vec3 md = -1.0 * d;
    const double det = Det3(dS, dT, md);
    if (!(std::fabs(det) > 0))
    {
      return out;
    }
    const double inv = 1.0 / det;
    const double du = Det3(r, dT, md) * inv, dv = Det3(dS, r, md) * inv, ds = Det3(dS, dT, r) * inv;
    u -= du;
    v -= dv;
    s -= ds;
    const double step = std::max(std::fabs(du), std::fabs(dv));
    if (!(step < 0.5))
    {
      return out;
    }
    // Converged as InvertNear: a step at round-off, or two contracting steps
    // that predict the next at 1e-16.
    const bool done = step <= 1e-13 ||
      (step <= 1e-7 && step < prev && step * (step / prev) * (step / prev) <= 1e-16);
    if (done)
    {
      // The normal at the last iterate, a step of at most 1e-7 away: for the
      // orientation and the grazing test only.
      out.Normal = Cross(dS, dT);
      out.Found = true;
      out.S = s;
      out.U = u;
      out.V = v;
      out.DDotN = Dot(d, out.Normal);
      return out;
    }
    prev = step;
  }
  return out;
}

/// The owner-patch parameters of element parameters uvw on the element's
/// local face lf, shared as `face`.
void OwnerFaceParams(
  const Mesh& m, int32_t face, bool ownerSide, int lf, const Vec3& uvw, double& u, double& v)
{
  double l[4];
  BarycentricWeights(uvw, l);
  const int* c = kTetFace[lf];
  const double mine[3] = { l[c[0]], l[c[1]], l[c[2]] };
  if (ownerSide)
  {
    u = mine[1];
    v = mine[2];
    return;
  }
  u = mine[m.OtherCorner[3 * face + 1]];
  v = mine[m.OtherCorner[3 * face + 2]];
}

/// Whether the ray crosses the face at h at an angle whose sine is at least
/// kWalkMinSine (not grazing).
bool Transversal(const Walker& w, const BezierTri& patch, const WalkHit& h)
{
  Vec3 n = h.Normal;
  if (n.x == 0 && n.y == 0 && n.z == 0)
  {
    Vec3 dS, dT;
    EvalTriDerivs(patch, h.U, h.V, dS, dT);
    n = Cross(dS, dT);
  }
  return h.DDotN * h.DDotN >=
    kWalkMinSine * kWalkMinSine * Dot(n, n) * Dot(w.R.Direction, w.R.Direction);
}
} // namespace

bool WalkSegments(const TraceScene& scene, const Ray& ray, double groupTol,
  std::vector<RaySegment>& segs, double sEnd, WalkStats& stats, std::vector<SegmentCurve>* curves)
{
  segs.clear();
  if (curves)
  {
    curves->clear();
  }
  const Mesh& m = *scene.M;
  if (scene.ElementFaces.size() != 4 * static_cast<size_t>(m.NumElements()) ||
    scene.BoundaryNode.empty() || !(groupTol >= 0) || !(Norm(ray.Direction) > 0))
  {
    return false;
  }
  const Walker w{ scene, m, ray, MakePatchRay(ray), MakeWatertightRay(ray), groupTol };
  double sFrom = 0;
  int32_t lastFace = -1;
  double lastS = 0;
  int64_t steps = 0;
  while (sFrom < sEnd)
  {
    // Into the mesh (again), from empty space.
    const WalkHit in = NearestCrossing(w, sFrom, lastFace, lastS);
    if (in.Unsure)
    {
      return false;
    }
    if (!in.Found)
    {
      break;
    }
    if (in.S >= sEnd)
    {
      // Beyond the end, but a crossing out of the mesh puts the camera inside.
      if (!(in.DDotN < 0))
      {
        return false;
      }
      break;
    }
    ++stats.Hits;
    // Into the owner, the boundary face's one side (a crossing out of it: the
    // camera is inside the mesh).
    if (!(in.DDotN < 0) || !Transversal(w, m.FacePatch(in.Face), in))
    {
      return false;
    }
    int32_t e = m.FaceOwner[in.Face].Element;
    double sIn = in.S;
    int32_t faceIn = in.Face;
    Vec3 uvwIn = FaceHitParam(m, in.Face, in.U, in.V, true);
    // Element to element through shared faces, until the ray leaves the mesh.
    for (;;)
    {
      if (++steps > kWalkMaxSteps)
      {
        return false;
      }
      const int32_t* faces = scene.ElementFaces.data() + 4 * static_cast<size_t>(e);
      int lfIn = -1;
      for (int k = 0; k < 4; ++k)
      {
        lfIn = faces[k] == faceIn ? k : lfIn;
      }
      if (lfIn < 0)
      {
        return false;
      }
      const LocalTet tet = MakeLocalTet(m.Element(e));
      SegmentCurve* curve = nullptr;
      if (curves)
      {
        curves->emplace_back();
        curve = &curves->back();
      }
      const SeriesExit ex = m.IsLinearEdge(e) ? FindExitAffine(tet, ray, sIn, uvwIn, lfIn)
                                              : FindExitBySeries(tet, ray, sIn, uvwIn, lfIn, curve);
      stats.Expansions += ex.Expansions;
      if (ex.Status != ExitStatus::Exit)
      {
        return false;
      }
      const int32_t faceOut = faces[ex.LocalFace];
      if (faceOut < 0)
      {
        return false;
      }
      const bool outOwner = m.FaceOwner[faceOut].Element == e;
      double u0, v0;
      OwnerFaceParams(m, faceOut, outOwner, ex.LocalFace, ex.Uvw, u0, v0);
      const BezierTri patch = m.FacePatch(faceOut);
      const WalkHit out = PolishExit(w, patch, faceOut, u0, v0, ex.S, sIn);
      if (!out.Found || !(std::fabs(out.U - u0) + std::fabs(out.V - v0) <= kWalkAgreement) ||
        !(std::min(1.0 - out.U - out.V, std::min(out.U, out.V)) > 0) ||
        !(out.S > sIn + kWalkMinGroups * groupTol) || (out.DDotN > 0) != outOwner ||
        !Transversal(w, patch, out))
      {
        return false;
      }
      ++stats.Hits;
      RaySegment seg;
      seg.Element = e;
      seg.S0 = sIn;
      seg.S1 = out.S;
      seg.Uvw0 = uvwIn;
      seg.Uvw1 = FaceHitParam(m, faceOut, out.U, out.V, outOwner);
      segs.push_back(seg);
      if (curve && curve->Order > 0)
      {
        ScaleCurve(*curve, ex.H, seg.S1 - seg.S0, seg.Uvw1);
      }
      const int32_t next = outOwner ? m.FaceOther[faceOut].Element : m.FaceOwner[faceOut].Element;
      if (out.S >= sEnd || next < 0)
      {
        sFrom = out.S;
        lastFace = faceOut;
        lastS = out.S;
        break;
      }
      e = next;
      sIn = out.S;
      faceIn = faceOut;
      uvwIn = FaceHitParam(m, faceOut, out.U, out.V, !outOwner);
    }
  }
  if (sEnd < 1e300 && !segs.empty())
  {
    const double s1 = segs.back().S1;
    ClipSegments(m, ray, sEnd, segs);
    if (curves && !segs.empty() && segs.back().S1 != s1)
    {
      (*curves)[segs.size() - 1].Order = 0; // cut: no longer the chord it was fitted to
    }
    if (curves)
    {
      curves->resize(segs.size());
    }
  }
  return true;
}

} // namespace cq
