// SPDX-License-Identifier: BSD-3-Clause
// Exact intersection of a ray with a quadratic Bezier triangle: IntersectPatch. No VTK includes.
//
// The patch is projected onto the plane orthogonal to the ray (origin at the ray origin), giving
// two scalar quadratic Bezier triangles F = (f, g) over the parameter triangle; the hits are the
// common zeros of f and g. Depth-first subdivision of the parameter triangle into four (control
// points of each piece by blossoming the original): a piece is dropped when the origin is
// outside the hull of its projected control points (axis box, then the normals of its three
// corner chords), certified to hold at most one root when the gradient cones of f and g are
// separated (nine 2x2 determinants), then solved by Newton from the root of its flat (corner)
// triangle. A Newton root outside the piece proves the piece empty when the cones stay
// separated on hull(piece, root). Only pieces near a double root (ray tangent to the surface)
// reach the depth limit; there |F| is minimised (damped Gauss-Newton) and an on-ray point is
// kept as a Tangent hit. Nearly flat patches with a transversal ray are certified on the whole
// triangle (the fast path: one piece). No root is lost except, by design, in tangent contacts,
// which are numerically ambiguous and are reported as at most one Tangent hit per contact.
//
// IntersectPatch is the sequence of its steps (cq::detail, below): 1. the control-point box
// against the ray segment, 2. the projection, 3. the subdivision collecting candidate roots,
// 4. merging them, 5. the hits.
#ifndef cqIntersectPatch_h
#define cqIntersectPatch_h

#include "cqPatch.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cq
{

// ---------------------------------------------------------------------------------------------
// Tolerances and limits (all relative: parameters are dimensionless, lengths are scaled by the
// patch size or by the distance of the control points from the ray origin). kPatchEdgeTol is in
// cqPatch.h.

/// For a root known only to u in parameters (u = 4 noise / sigma_min of the projected Jacobian,
/// large when the ray nearly grazes), the closed triangle is widened to max(kPatchEdgeTol,
/// min(u, kPatchMaxEdgeWidening)). Non-tangent roots have u <~ 3e-8.
constexpr double kPatchMaxEdgeWidening = 1e-7;
/// Subdivision depth limit: sub-triangles of parameter size 2^-16 ~ 1.5e-5. Only reached near
/// a double root (ray tangent to the surface) or a degenerate configuration.
constexpr int kPatchMaxDepth = 16;
/// Work limit per query (sub-triangles visited; ~0.1 us each). A tangent ray needs a few
/// hundred; beyond this the ray lies (numerically) in the surface along a curve (a ruled or
/// planar patch containing it) and the query reports no hits (PatchQueryStats::BudgetExceeded).
constexpr int kPatchMaxSubTris = 6000;
/// Newton iteration limit (quadratic convergence needs 3-6 from the linear start).
constexpr int kPatchMaxNewton = 40;
/// Damped Gauss-Newton (Levenberg-Marquardt) iteration limit at maximum depth.
constexpr int kPatchMaxMinimise = 60;
/// Roots closer than this in parameter space are one root (the same root found from two
/// neighbouring sub-triangles agrees to ~1e-15).
constexpr double kPatchDuplicateTol = 1e-9;
/// A root found only at maximum depth (double root) absorbs every candidate within this
/// parameter distance (four maximum-depth sub-triangle sizes): the pair of a nearly tangent ray
/// is reported once, flagged Tangent.
constexpr double kPatchTangentMergeTol = 4.0 / (1 << kPatchMaxDepth);
/// A hit is Tangent when |cos(ray, normal)| <= kPatchTangentSafety sqrt(noise / size), noise
/// being the round-off of the projected patch (~16 eps x distance from the ray origin): below
/// that a root cannot be told from a double root (~5e-7 for a ray origin near the patch).
constexpr double kPatchTangentSafety = 8.0;
/// A point whose projected distance from the ray is <= kPatchResidualRel x projected patch size
/// (plus round-off of the projection) is on the ray; used to accept roots found by minimisation.
constexpr double kPatchResidualRel = 1e-13;

// ---------------------------------------------------------------------------------------------
// The projected patch and the tests on it

namespace detail
{
constexpr double kPatchEps = std::numeric_limits<double>::epsilon();

/// The projected patch: two scalar quadratic Bezier triangles and their gradients, which are
/// affine in (s, t) and given by their values at the three corners.
struct ProjectedPatch
{
  double F[6], G[6];
  double Fs[3], Ft[3], Gs[3], Gt[3];
};

inline void TriScalarGradients(const double* c, double* cs, double* ct)
{
  cs[0] = 2.0 * (c[3] - c[0]);
  cs[1] = 2.0 * (c[1] - c[3]);
  cs[2] = 2.0 * (c[4] - c[5]);
  ct[0] = 2.0 * (c[5] - c[0]);
  ct[1] = 2.0 * (c[4] - c[3]);
  ct[2] = 2.0 * (c[2] - c[5]);
}

inline double EvalTriScalar(const double* c, double s, double t)
{
  const double m0 = 1.0 - s - t;
  return m0 * (m0 * c[0] + 2.0 * s * c[3] + 2.0 * t * c[5]) + s * (s * c[1] + 2.0 * t * c[4]) +
    t * t * c[2];
}

/// Blossom (polar form) of a scalar quadratic triangle at parameters (s1,t1), (s2,t2): the
/// control points of the restriction to a sub-triangle are blossoms of its corners.
inline double TriBlossom(const double* c, double s1, double t1, double s2, double t2)
{
  const double x0 = 1.0 - s1 - t1, y0 = 1.0 - s2 - t2;
  return c[0] * x0 * y0 + c[1] * s1 * s2 + c[2] * t1 * t2 + c[3] * (x0 * s2 + s1 * y0) +
    c[4] * (s1 * t2 + t1 * s2) + c[5] * (t1 * y0 + x0 * t2);
}

struct PatchJet
{
  double F, G, Fs, Ft, Gs, Gt;
};

inline PatchJet EvalJet(const ProjectedPatch& q, double s, double t)
{
  const double m0 = 1.0 - s - t;
  PatchJet j;
  j.F = EvalTriScalar(q.F, s, t);
  j.G = EvalTriScalar(q.G, s, t);
  j.Fs = m0 * q.Fs[0] + s * q.Fs[1] + t * q.Fs[2];
  j.Ft = m0 * q.Ft[0] + s * q.Ft[1] + t * q.Ft[2];
  j.Gs = m0 * q.Gs[0] + s * q.Gs[1] + t * q.Gs[2];
  j.Gt = m0 * q.Gt[0] + s * q.Gt[1] + t * q.Gt[2];
  return j;
}

struct SubTri
{
  double S[3], T[3];
  int Depth;
};

/// Barycentric coordinates of (s, t) in a sub-triangle (orientation independent).
inline void SubBary(const SubTri& st, double s, double t, double l[3])
{
  const double ax = st.S[1] - st.S[0], ay = st.T[1] - st.T[0];
  const double bx = st.S[2] - st.S[0], by = st.T[2] - st.T[0];
  const double px = s - st.S[0], py = t - st.T[0];
  const double inv = 1.0 / (ax * by - ay * bx);
  l[1] = (px * by - py * bx) * inv;
  l[2] = (ax * py - ay * px) * inv;
  l[0] = 1.0 - l[1] - l[2];
}

/// Gradient-cone test: with df = grad f, dg = grad g, if det[df(p), dg(q)] has one strict sign
/// for all p, q in a convex set K, f = g = 0 has at most one root in K (two roots a != b would
/// give, by the mean value theorem, p and q with df(p) and dg(q) both orthogonal to b - a).
/// The gradients are affine, so the extremes are at the vertices of K: check all pairs i < nf,
/// j < ng, skipping those with i < nfOld and j < ngOld (already checked). `sign` in/out: the
/// common sign so far (0: none yet). A margin of 1e-12 x |df| |dg| guards against round-off.
inline bool ConePairs(const double (*df)[2], int nf, const double (*dg)[2], int ng, int& sign,
  int nfOld = 0, int ngOld = 0)
{
  constexpr double kRel = 1e-12;
  double lo = 1e300, hi = -1e300, magF = 0, magG = 0;
  for (int i = 0; i < nf; ++i)
  {
    magF = std::max(magF, std::fabs(df[i][0]) + std::fabs(df[i][1]));
    for (int j = (i < nfOld ? ngOld : 0); j < ng; ++j)
    {
      const double det = df[i][0] * dg[j][1] - df[i][1] * dg[j][0];
      lo = std::min(lo, det);
      hi = std::max(hi, det);
    }
  }
  for (int j = 0; j < ng; ++j)
  {
    magG = std::max(magG, std::fabs(dg[j][0]) + std::fabs(dg[j][1]));
  }
  const double margin = kRel * magF * magG;
  if (lo > margin && sign >= 0)
  {
    sign = 1;
    return true;
  }
  if (hi < -margin && sign <= 0)
  {
    sign = -1;
    return true;
  }
  return false;
}

/// Oriented version of the box test: the origin is outside the convex hull of the projected
/// control points if they all lie on one side of a line through the origin; try the normals of
/// the three corner chords, which fit thin (grazing) projections far better than the axes.
inline bool SeparatedByChords(const double* cf, const double* cg, double tol)
{
  static constexpr int kC[3][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 } };
  for (const auto& c : kC)
  {
    const double nx = cg[c[0]] - cg[c[1]], ny = cf[c[1]] - cf[c[0]];
    const double t = tol * (std::fabs(nx) + std::fabs(ny));
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i < 6; ++i)
    {
      const double v = nx * cf[i] + ny * cg[i];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (lo > t || hi < -t)
    {
      return true;
    }
  }
  return false;
}

struct PatchNewtonResult
{
  double S, T;
  bool Converged;
  int Iterations;
};

/// Newton on F(s, t) = 0. Stops when the step is below ~4 ulp of the parameters (quadratic
/// convergence: the error after is far smaller) or stagnates at round-off; gives up after
/// kPatchMaxNewton steps, on a singular Jacobian, or when it leaves [-4, 5]^2 (far outside
/// the triangle, where nothing we look for lives).
inline PatchNewtonResult PatchNewton(const ProjectedPatch& q, double s, double t)
{
  PatchNewtonResult r{ s, t, false, 0 };
  double prevStep = 0; // 0: no step yet
  for (int it = 0; it < kPatchMaxNewton; ++it)
  {
    r.Iterations = it + 1;
    const PatchJet j = EvalJet(q, s, t);
    const double det = j.Fs * j.Gt - j.Ft * j.Gs;
    if (!(det != 0) || !std::isfinite(det))
    {
      break;
    }
    const double inv = 1.0 / det;
    const double ds = (j.F * j.Gt - j.G * j.Ft) * inv;
    const double dt = (j.Fs * j.G - j.Gs * j.F) * inv;
    s -= ds;
    t -= dt;
    const double step = std::max(std::fabs(ds), std::fabs(dt));
    if (!(std::fabs(s) < 5 && std::fabs(t) < 5))
    {
      break;
    }
    // Quadratic convergence predicts the next step as step^3 / prevStep^2: stop when that is
    // below round-off (saves the last, no-op iteration). Linear convergence (double root) keeps
    // the ratio near 1/2 and runs on until the step itself is round-off or stagnates.
    if (step <= 4 * kPatchEps ||
      (prevStep > 0 &&
        (step * step * step <= 4 * kPatchEps * prevStep * prevStep ||
          (step < 1e-9 && step >= prevStep))))
    {
      r.Converged = true;
      break;
    }
    prevStep = step;
  }
  r.S = s;
  r.T = t;
  return r;
}

/// Minimise |F|^2 over a sub-triangle (damped Gauss-Newton, steps clipped to the triangle):
/// robust where the Jacobian is (nearly) singular, i.e. at a double root. Returns |F|.
inline double MinimiseInSubTri(const ProjectedPatch& q, const SubTri& st, double& s, double& t)
{
  s = (st.S[0] + st.S[1] + st.S[2]) / 3.0;
  t = (st.T[0] + st.T[1] + st.T[2]) / 3.0;
  PatchJet j = EvalJet(q, s, t);
  double r2 = j.F * j.F + j.G * j.G;
  double mu = -1;
  for (int it = 0; it < kPatchMaxMinimise && r2 > 0; ++it)
  {
    const double h00 = j.Fs * j.Fs + j.Gs * j.Gs, h01 = j.Fs * j.Ft + j.Gs * j.Gt,
                 h11 = j.Ft * j.Ft + j.Gt * j.Gt;
    const double g0 = j.Fs * j.F + j.Gs * j.G, g1 = j.Ft * j.F + j.Gt * j.G;
    if (mu < 0)
    {
      mu = 1e-10 * (h00 + h11) + 1e-300;
    }
    const double a = h00 + mu, c = h11 + mu;
    const double det = a * c - h01 * h01;
    if (!(det > 0) || !std::isfinite(det))
    {
      break;
    }
    double ds = -(c * g0 - h01 * g1) / det;
    double dt = -(a * g1 - h01 * g0) / det;
    // Clip the step to the sub-triangle.
    double l0[3], l1[3];
    SubBary(st, s, t, l0);
    SubBary(st, s + ds, t + dt, l1);
    double alpha = 1.0;
    for (int k = 0; k < 3; ++k)
    {
      if (l1[k] < 0 && l0[k] > l1[k])
      {
        alpha = std::min(alpha, std::max(0.0, l0[k]) / (l0[k] - l1[k]));
      }
    }
    ds *= alpha;
    dt *= alpha;
    if (std::max(std::fabs(ds), std::fabs(dt)) <= kPatchEps * 1e-2)
    {
      break;
    }
    const PatchJet jn = EvalJet(q, s + ds, t + dt);
    const double r2n = jn.F * jn.F + jn.G * jn.G;
    if (r2n < r2)
    {
      s += ds;
      t += dt;
      j = jn;
      r2 = r2n;
      mu *= 0.25;
    }
    else
    {
      mu *= 16.0;
    }
  }
  return std::sqrt(r2);
}

struct RootCandidate
{
  double S, T, Residual;
  double Uncertainty; ///< parameter distance within which round-off cannot separate roots
  bool Resolved;      ///< found on a sub-triangle certified to hold at most one root
};

/// Smallest singular value of the 2x2 Jacobian of F.
inline double SigmaMin(const PatchJet& j)
{
  const double a = j.Fs * j.Fs + j.Gs * j.Gs, c = j.Ft * j.Ft + j.Gt * j.Gt;
  const double b = j.Fs * j.Ft + j.Gs * j.Gt;
  const double det = std::fabs(j.Fs * j.Gt - j.Ft * j.Gs);
  const double sMax2 = 0.5 * (a + c + std::sqrt((a - c) * (a - c) + 4 * b * b));
  return sMax2 > 0 ? det / std::sqrt(sMax2) : 0.0;
}

/// Duff et al. 2017, "Building an orthonormal basis, revisited": e1, e2 orthogonal to unit n.
inline void OrthonormalBasis(const Vec3& n, Vec3& e1, Vec3& e2)
{
  const double sign = std::copysign(1.0, n.z);
  const double a = -1.0 / (sign + n.z);
  const double b = n.x * n.y * a;
  e1 = Vec3(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
  e2 = Vec3(b, sign + n.y * n.y * a, -n.y);
}
} // namespace detail

// ---------------------------------------------------------------------------------------------
// The ray

/// A ray with what every patch test along it needs: |d|^2 and the orthonormal
/// basis (E1, E2) of the plane orthogonal to it, onto which patches are
/// projected. Made once per ray (MakePatchRay) rather than once per patch.
struct PatchRay
{
  Ray R;
  Vec3 E1, E2;
  double D2 = 0;
  bool Valid = false; ///< direction nonzero and finite
};

inline PatchRay MakePatchRay(const Ray& ray)
{
  PatchRay p;
  p.R = ray;
  p.D2 = Dot(ray.Direction, ray.Direction);
  p.Valid = p.D2 > 0 && std::isfinite(p.D2);
  if (p.Valid)
  {
    detail::OrthonormalBasis((1.0 / std::sqrt(p.D2)) * ray.Direction, p.E1, p.E2);
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// The steps of IntersectPatch, each called once per query. CQ_ALWAYS_INLINE keeps the query one
// function for the optimiser whatever the size of the file it is compiled in (cqTypes.h).

namespace detail
{
/// Step 1: does the ray segment miss the control-point box? (padded for round-off of the slab
/// test)
CQ_ALWAYS_INLINE bool MissesControlBox(const BezierTri& B, const Ray& ray, double sMin, double sMax)
{
  Box3 box;
  box.Min = box.Max = B.P[0];
  for (int i = 1; i < 6; ++i)
  {
    const Vec3& p = B.P[i];
    box.Min = Vec3(std::min(box.Min.x, p.x), std::min(box.Min.y, p.y), std::min(box.Min.z, p.z));
    box.Max = Vec3(std::max(box.Max.x, p.x), std::max(box.Max.y, p.y), std::max(box.Max.z, p.z));
  }
  const double ext = (box.Max.x - box.Min.x) + (box.Max.y - box.Min.y) + (box.Max.z - box.Min.z);
  const double mag = std::max(std::max(std::fabs(box.Min.x), std::fabs(box.Max.x)),
    std::max(std::max(std::fabs(box.Min.y), std::fabs(box.Max.y)),
      std::max(std::fabs(box.Min.z), std::fabs(box.Max.z))));
  return !RayHitsBox(box, 1e-9 * ext + 8 * kPatchEps * mag, ray, sMin, sMax);
}

/// The patch projected for one ray, with the scales its tests are padded by.
struct PatchProjection
{
  ProjectedPatch Q;
  double ErrF;   ///< round-off of a projected coordinate
  double SizeF;  ///< extent of the projected control points
  double TolBox; ///< padding of the hull tests
  double TolRes; ///< |F| up to which a point is on the ray
};

/// Step 2: projection onto the plane orthogonal to the ray, origin at the ray origin. False when
/// the origin is outside the box of the projected control points (no hit) or the patch is not
/// finite.
CQ_ALWAYS_INLINE bool ProjectPatch(const BezierTri& B, const PatchRay& pray, PatchProjection& p)
{
  const Vec3& o = pray.R.Origin;
  const Vec3& e1 = pray.E1;
  const Vec3& e2 = pray.E2;
  ProjectedPatch& q = p.Q;
  double dist = 0;
  double fMin = 1e300, fMax = -1e300, gMin = 1e300, gMax = -1e300;
  double pMin = 1e300, pMax = -1e300, mMin = 1e300, mMax = -1e300; // F + G, F - G
  for (int i = 0; i < 6; ++i)
  {
    const Vec3 v = B.P[i] - o;
    q.F[i] = Dot(v, e1);
    q.G[i] = Dot(v, e2);
    dist = std::max(dist, std::fabs(v.x) + std::fabs(v.y) + std::fabs(v.z));
    fMin = std::min(fMin, q.F[i]);
    fMax = std::max(fMax, q.F[i]);
    gMin = std::min(gMin, q.G[i]);
    gMax = std::max(gMax, q.G[i]);
    pMin = std::min(pMin, q.F[i] + q.G[i]);
    pMax = std::max(pMax, q.F[i] + q.G[i]);
    mMin = std::min(mMin, q.F[i] - q.G[i]);
    mMax = std::max(mMax, q.F[i] - q.G[i]);
  }
  // Round-off of a projected coordinate (subtraction, dot product, blossoms): a few ulp of the
  // distance from the ray origin.
  p.ErrF = 16 * kPatchEps * dist;
  p.SizeF = (fMax - fMin) + (gMax - gMin);
  // Boxes are padded by round-off plus what F can change over kPatchEdgeTol of parameter, so a
  // root just outside the closed triangle (still accepted) is never culled.
  p.TolBox = p.ErrF + 8 * kPatchEdgeTol * p.SizeF;
  p.TolRes = p.ErrF + kPatchResidualRel * p.SizeF;
  if (fMin > p.TolBox || fMax < -p.TolBox || gMin > p.TolBox || gMax < -p.TolBox)
  {
    return false;
  }
  // The same hull test along the diagonals (an octagon instead of a box
  // around the projected control points; the box's padding TolBox per axis
  // is 2 TolBox along F + G and F - G, with room for their rounding): 43 % of
  // the patches that pass the box and have no root on the twisted mesh.
  const double tolDiag = 2 * p.TolBox + 2 * p.ErrF;
  if (pMin > tolDiag || pMax < -tolDiag || mMin > tolDiag || mMax < -tolDiag)
  {
    return false;
  }
  if (!std::isfinite(p.SizeF))
  {
    return false;
  }
  TriScalarGradients(q.F, q.Fs, q.Ft);
  TriScalarGradients(q.G, q.Gs, q.Gt);
  return true;
}

/// The candidate roots of one query.
struct CandidateList
{
  static constexpr int kMax = 96; ///< distinct candidates; duplicates are merged on insertion
  RootCandidate C[kMax];
  int N = 0;
};

/// Adds a candidate root (s, t) with jet j (unused unless resolved) and residual |F| = res. A
/// root is known to about noise / sigma_min in parameters (noise: errF, the round-off of F);
/// closer roots are indistinguishable and are merged (then flagged Tangent).
inline void AddCandidate(CandidateList& cand, double errF, double s, double t, const PatchJet& j,
  double res, bool resolved)
{
  {
    // The same root is often reached from several sub-triangles, and a tangent contact
    // yields a cluster of maximum-depth points: keep one copy, so the list cannot fill up.
    const double tol = resolved ? kPatchDuplicateTol : kPatchTangentMergeTol;
    for (int i = 0; i < cand.N; ++i)
    {
      if (cand.C[i].Resolved == resolved &&
        std::fabs(cand.C[i].S - s) + std::fabs(cand.C[i].T - t) <= tol)
      {
        if (res < cand.C[i].Residual)
        {
          cand.C[i].S = s;
          cand.C[i].T = t;
          cand.C[i].Residual = res;
        }
        return;
      }
    }
  }
  if (cand.N < CandidateList::kMax)
  {
    double u = kPatchTangentMergeTol;
    if (resolved)
    {
      const double sig = SigmaMin(j);
      u = 4 * errF < sig * kPatchTangentMergeTol ? 4 * errF / sig : kPatchTangentMergeTol;
    }
    cand.C[cand.N++] = { s, t, res, u, resolved };
  }
}

/// Control points cf, cg of the restriction of F to the sub-triangle. False when the origin is
/// outside their box: the sub-triangle holds no root. (Step 2 tested the whole triangle's.)
CQ_ALWAYS_INLINE bool RestrictToSubTri(
  const ProjectedPatch& q, const SubTri& sub, double tolBox, double cf[6], double cg[6])
{
  if (sub.Depth == 0)
  {
    std::copy(q.F, q.F + 6, cf);
    std::copy(q.G, q.G + 6, cg);
    return true;
  }
  static constexpr int kE[6][2] = { { 0, 0 }, { 1, 1 }, { 2, 2 }, { 0, 1 }, { 1, 2 }, { 2, 0 } };
  for (int i = 0; i < 6; ++i)
  {
    const int a = kE[i][0], b = kE[i][1];
    cf[i] = TriBlossom(q.F, sub.S[a], sub.T[a], sub.S[b], sub.T[b]);
    cg[i] = TriBlossom(q.G, sub.S[a], sub.T[a], sub.S[b], sub.T[b]);
  }
  double lo = cf[0], hi = cf[0];
  for (int i = 1; i < 6; ++i)
  {
    lo = std::min(lo, cf[i]);
    hi = std::max(hi, cf[i]);
  }
  if (lo > tolBox || hi < -tolBox)
  {
    return false;
  }
  lo = cg[0];
  hi = cg[0];
  for (int i = 1; i < 6; ++i)
  {
    lo = std::min(lo, cg[i]);
    hi = std::max(hi, cg[i]);
  }
  return !(lo > tolBox || hi < -tolBox);
}

/// Gradients of f and g at the sub-triangle's corners, in slots 0..2 (slot 3 is for the
/// extended cone test of SolveCertified).
CQ_ALWAYS_INLINE void CornerGradients(
  const ProjectedPatch& q, const SubTri& sub, double gf[4][2], double gg[4][2])
{
  for (int k = 0; k < 3; ++k)
  {
    if (sub.Depth == 0)
    {
      gf[k][0] = q.Fs[k];
      gf[k][1] = q.Ft[k];
      gg[k][0] = q.Gs[k];
      gg[k][1] = q.Gt[k];
      continue;
    }
    const double s = sub.S[k], t = sub.T[k], m0 = 1.0 - s - t;
    gf[k][0] = m0 * q.Fs[0] + s * q.Fs[1] + t * q.Fs[2];
    gf[k][1] = m0 * q.Ft[0] + s * q.Ft[1] + t * q.Ft[2];
    gg[k][0] = m0 * q.Gs[0] + s * q.Gs[1] + t * q.Gs[2];
    gg[k][1] = m0 * q.Gt[0] + s * q.Gt[1] + t * q.Gt[2];
  }
}

/// Newton's start in a sub-triangle: the root of the flat triangle through its corner values
/// (the centroid when that root is far outside or the flat triangle degenerate).
CQ_ALWAYS_INLINE void FlatStart(
  const SubTri& sub, const double* cf, const double* cg, double& s0, double& t0)
{
  const double a00 = cf[1] - cf[0], a01 = cf[2] - cf[0];
  const double a10 = cg[1] - cg[0], a11 = cg[2] - cg[0];
  const double det = a00 * a11 - a01 * a10;
  double lb = 1.0 / 3.0, lc = 1.0 / 3.0;
  if (det != 0)
  {
    const double xb = (-cf[0] * a11 + cg[0] * a01) / det;
    const double xc = (-a00 * cg[0] + a10 * cf[0]) / det;
    if (std::fabs(xb) < 2 && std::fabs(xc) < 2)
    {
      lb = xb;
      lc = xc;
    }
  }
  s0 = sub.S[0] + lb * (sub.S[1] - sub.S[0]) + lc * (sub.S[2] - sub.S[0]);
  t0 = sub.T[0] + lb * (sub.T[1] - sub.T[0]) + lc * (sub.T[2] - sub.T[0]);
}

/// A sub-triangle whose gradient cones are separated (at most one root): Newton from FlatStart,
/// and a converged root on the ray becomes a candidate. True when that settles the sub-triangle:
/// the root is inside it (its unique root), or outside with the cones still separated on
/// hull(sub-triangle, root), so that the root is the only one there and the sub-triangle holds
/// none. gf, gg: CornerGradients (slot 3 is overwritten); sign: ConePairs' common sign.
CQ_ALWAYS_INLINE bool SolveCertified(const PatchProjection& p, const SubTri& sub, const double* cf,
  const double* cg, double gf[4][2], double gg[4][2], int& sign, PatchQueryStats& st,
  CandidateList& cand)
{
  double s0, t0;
  FlatStart(sub, cf, cg, s0, t0);
  const PatchNewtonResult nr = PatchNewton(p.Q, s0, t0);
  st.NewtonIterations += nr.Iterations;
  if (!nr.Converged)
  {
    return false;
  }
  const PatchJet j = EvalJet(p.Q, nr.S, nr.T);
  const double res = std::sqrt(j.F * j.F + j.G * j.G);
  if (!(res <= p.TolRes))
  {
    return false;
  }
  AddCandidate(cand, p.ErrF, nr.S, nr.T, j, res, true);
  double l[3];
  if (sub.Depth == 0)
  {
    l[0] = 1.0 - nr.S - nr.T;
    l[1] = nr.S;
    l[2] = nr.T;
  }
  else
  {
    SubBary(sub, nr.S, nr.T, l);
  }
  if (l[0] >= 0 && l[1] >= 0 && l[2] >= 0)
  {
    return true;
  }
  gf[3][0] = j.Fs;
  gf[3][1] = j.Ft;
  gg[3][0] = j.Gs;
  gg[3][1] = j.Gt;
  return ConePairs(gf, 4, gg, 4, sign, 3, 3);
}

/// A planar patch containing the ray projects onto a segment through the origin, F = 0 on a
/// whole curve (the cone test always fails for it): are the projected control points on one
/// line through the origin, up to round-off errF?
CQ_ALWAYS_INLINE bool ProjectsOntoLine(const ProjectedPatch& q, double errF)
{
  int kMax = 0;
  double nMax = 0;
  for (int i = 0; i < 6; ++i)
  {
    const double nn = std::hypot(q.F[i], q.G[i]);
    if (nn > nMax)
    {
      nMax = nn;
      kMax = i;
    }
  }
  bool onLine = true;
  if (nMax > 0)
  {
    const double ux = q.F[kMax] / nMax, uy = q.G[kMax] / nMax;
    for (int i = 0; i < 6 && onLine; ++i)
    {
      onLine = std::fabs(ux * q.G[i] - uy * q.F[i]) <= 4 * errF;
    }
  }
  return onLine;
}

/// Splits the sub-triangle at its edge midpoints into four, pushed onto the stack.
CQ_ALWAYS_INLINE void PushChildren(const SubTri& sub, SubTri* stack, int& top)
{
  const double ms[3] = { 0.5 * (sub.S[0] + sub.S[1]), 0.5 * (sub.S[1] + sub.S[2]),
    0.5 * (sub.S[2] + sub.S[0]) };
  const double mt[3] = { 0.5 * (sub.T[0] + sub.T[1]), 0.5 * (sub.T[1] + sub.T[2]),
    0.5 * (sub.T[2] + sub.T[0]) };
  const int dep = sub.Depth + 1;
  stack[top++] = { { sub.S[0], ms[0], ms[2] }, { sub.T[0], mt[0], mt[2] }, dep };
  stack[top++] = { { ms[0], sub.S[1], ms[1] }, { mt[0], sub.T[1], mt[1] }, dep };
  stack[top++] = { { ms[2], ms[1], sub.S[2] }, { mt[2], mt[1], sub.T[2] }, dep };
  stack[top++] = { { ms[0], ms[1], ms[2] }, { mt[0], mt[1], mt[2] }, dep };
}

/// Step 3: depth-first subdivision of the parameter triangle, collecting candidate roots; the
/// root triangle is the fast path. A sub-triangle is dropped when the origin is outside the hull
/// of its projected control points, solved when it is certified to hold at most one root, and
/// split otherwise; at the depth limit its best point is kept if it is on the ray. False when
/// the query gives up: the ray lies in a planar patch (st.Degenerate) or the work budget ran out
/// (st.BudgetExceeded).
CQ_ALWAYS_INLINE bool SearchRoots(
  const PatchProjection& p, PatchQueryStats& st, CandidateList& cand)
{
  const ProjectedPatch& q = p.Q;
  constexpr int kStack = 4 * kPatchMaxDepth + 8;
  SubTri stack[kStack];
  int top = 0;
  stack[top++] = { { 0, 1, 0 }, { 0, 0, 1 }, 0 };
  bool checkedDegenerate = false;
  while (top > 0)
  {
    const SubTri sub = stack[--top];
    if (++st.SubTris > kPatchMaxSubTris)
    {
      st.BudgetExceeded = true;
      return false;
    }
    double cf[6], cg[6];
    if (!RestrictToSubTri(q, sub, p.TolBox, cf, cg) || SeparatedByChords(cf, cg, p.TolBox))
    {
      continue;
    }
    double gf[4][2], gg[4][2];
    CornerGradients(q, sub, gf, gg);
    int sign = 0;
    if (ConePairs(gf, 3, gg, 3, sign))
    {
      if (SolveCertified(p, sub, cf, cg, gf, gg, sign, st, cand))
      {
        continue;
      }
    }
    else if (sub.Depth == 0 && !checkedDegenerate)
    {
      checkedDegenerate = true;
      if (ProjectsOntoLine(q, p.ErrF))
      {
        st.Degenerate = true;
        return false;
      }
    }
    if (sub.Depth >= kPatchMaxDepth)
    {
      // Near a double root: take the best point of the sub-triangle if it is on the ray.
      st.DepthLimited = true;
      double s, t;
      const double res = MinimiseInSubTri(q, sub, s, t);
      if (res <= p.TolRes)
      {
        AddCandidate(cand, p.ErrF, s, t, PatchJet(), res, false);
      }
      continue;
    }
    PushChildren(sub, stack, top);
  }
  return true;
}

/// The candidates merged into clusters, each represented by its best point.
struct RootClusters
{
  RootCandidate C[CandidateList::kMax];
  bool Tangent[CandidateList::kMax]; ///< a tangent contact
  int N = 0;
};

/// Step 4: merges duplicates and indistinguishable roots, keeping the best point of each
/// cluster. A cluster that merged distinct points, or holds a root found only at maximum depth,
/// is a tangent contact.
CQ_ALWAYS_INLINE void MergeCandidates(const CandidateList& cand, RootClusters& clus)
{
  for (int i = 0; i < cand.N; ++i)
  {
    const RootCandidate& c = cand.C[i];
    int found = -1;
    double dFound = 0;
    for (int k = 0; k < clus.N && found < 0; ++k)
    {
      const double dd = std::fabs(c.S - clus.C[k].S) + std::fabs(c.T - clus.C[k].T);
      const double tol = std::max(
        kPatchDuplicateTol, std::min(kPatchTangentMergeTol, c.Uncertainty + clus.C[k].Uncertainty));
      if (dd <= tol)
      {
        found = k;
        dFound = dd;
      }
    }
    if (found < 0)
    {
      clus.C[clus.N] = c;
      clus.Tangent[clus.N] = !c.Resolved;
      ++clus.N;
      continue;
    }
    RootCandidate& k = clus.C[found];
    clus.Tangent[found] = clus.Tangent[found] || !c.Resolved || dFound > kPatchDuplicateTol;
    const double u = std::max(k.Uncertainty, c.Uncertainty);
    if (c.Residual < k.Residual)
    {
      k = c;
    }
    k.Uncertainty = u;
  }
}

/// Step 5: the clusters in the closed triangle and the ray segment become hits, sorted by S;
/// returns their number.
CQ_ALWAYS_INLINE int ClassifyHits(const BezierTri& B, const PatchRay& pray,
  const PatchProjection& p, const RootClusters& clus, double sMin, double sMax,
  PatchHit out[kMaxPatchHits])
{
  const Vec3& o = pray.R.Origin;
  const Vec3& d = pray.R.Direction;
  const double d2 = pray.D2;
  // Below this |cos| (ray direction vs normal) a root and its partner across the fold are closer
  // than their round-off uncertainty: sigma_min^2 <~ noise x curvature, curvature ~ sizeF.
  const double cosTangent = kPatchTangentSafety * std::sqrt(p.ErrF / std::max(p.SizeF, 1e-300));

  // S from the Bernstein sum of (P_k - o) . d: translation invariant, so a mesh far from the
  // coordinate origin loses nothing when the ray origin is near the patch.
  int nOut = 0;
  const double dn = std::sqrt(d2);
  double hd[6];
  for (int i = 0; i < 6 && clus.N > 0; ++i)
  {
    hd[i] = Dot(B.P[i] - o, d);
  }
  for (int k = 0; k < clus.N; ++k)
  {
    const double u = clus.C[k].S, v = clus.C[k].T, w = 1.0 - u - v;
    const double lMin = std::min(w, std::min(u, v));
    // An ill-conditioned (nearly grazing) root is only known to its uncertainty: widen the
    // closed triangle by it, so a ray grazing a face at a shared edge is not lost there.
    const double edgeTol =
      std::max(kPatchEdgeTol, std::min(clus.C[k].Uncertainty, kPatchMaxEdgeWidening));
    if (lMin < -edgeTol)
    {
      continue;
    }
    const double s = EvalTriScalar(hd, u, v) / d2;
    if (!(s >= sMin && s <= sMax))
    {
      continue;
    }
    Vec3 dS, dT;
    PatchDerivs(B, u, v, dS, dT);
    const Vec3 nrm = Cross(dS, dT);
    PatchHit h;
    h.S = s;
    h.U = u;
    h.V = v;
    h.DDotN = Dot(d, nrm);
    h.OnEdge = lMin <= edgeTol;
    const double nn = Norm(nrm);
    h.Tangent = clus.Tangent[k] || !(std::fabs(h.DDotN) > cosTangent * dn * nn);
    if (nOut < kMaxPatchHits)
    {
      out[nOut++] = h;
    }
  }
  if (nOut > 1)
  {
    std::sort(out, out + nOut, [](const PatchHit& a, const PatchHit& b) { return a.S < b.S; });
  }
  return nOut;
}
} // namespace detail

/// Exact intersection of the ray segment [sMin, sMax] with the patch. Returns the number of
/// hits written to `out` (at most kMaxPatchHits), sorted by S, each refined to round-off:
/// |PatchPoint(U, V) - (Origin + S Direction)| ~ 1e-16 x (patch size + distance to the
/// origin). S filtering against [sMin, sMax] is exact (no tolerance).
/// Degenerate cases: a zero direction, a ray lying in the plane of a planar patch, or a ray
/// lying in a curved surface along a curve (work budget exceeded) report no hits.
/// boxTested: the caller has already found the ray segment to touch the patch's control-point
/// box (PatchBounds, e.g. through a BVH over them), so step 1 is skipped; the result is the same.
inline int IntersectPatch(const BezierTri& B, const PatchRay& pray, double sMin, double sMax,
  PatchHit out[kMaxPatchHits], PatchQueryStats* stats = nullptr, bool boxTested = false)
{
  PatchQueryStats localStats;
  PatchQueryStats& st = stats ? *stats : localStats;
  st = PatchQueryStats();
  if (!pray.Valid || !(sMin <= sMax))
  {
    return 0;
  }
  if (!boxTested && detail::MissesControlBox(B, pray.R, sMin, sMax))
  {
    return 0;
  }
  detail::PatchProjection proj;
  if (!detail::ProjectPatch(B, pray, proj))
  {
    return 0;
  }
  detail::CandidateList cand;
  if (!detail::SearchRoots(proj, st, cand))
  {
    return 0;
  }
  detail::RootClusters clus;
  detail::MergeCandidates(cand, clus);
  return detail::ClassifyHits(B, pray, proj, clus, sMin, sMax, out);
}

/// IntersectPatch for a single query (makes the PatchRay).
inline int IntersectPatch(const BezierTri& B, const Ray& ray, double sMin, double sMax,
  PatchHit out[kMaxPatchHits], PatchQueryStats* stats = nullptr)
{
  return IntersectPatch(B, MakePatchRay(ray), sMin, sMax, out, stats);
}

} // namespace cq

#endif
