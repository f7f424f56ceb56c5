// SPDX-License-Identifier: BSD-3-Clause
// Ray against a quadratic Bezier triangle (one face of a curved tetrahedron).
// No VTK includes.
//
// Two ways to intersect, both here:
// - IntersectPatch: exact. The patch is projected onto the plane orthogonal to the ray (origin
//   at the ray origin), giving two scalar quadratic Bezier triangles F = (f, g) over the
//   parameter triangle; the hits are the common zeros of f and g. Depth-first subdivision of
//   the parameter triangle into four (control points of each piece by blossoming the original):
//   a piece is dropped when the origin is outside the hull of its projected control points
//   (axis box, then the normals of its three corner chords), certified to hold at most one root
//   when the gradient cones of f and g are separated (nine 2x2 determinants), then solved by
//   Newton from the root of its flat (corner) triangle. A Newton root outside the piece proves
//   the piece empty when the cones stay separated on hull(piece, root). Only pieces near a
//   double root (ray tangent to the surface) reach the depth limit; there |F| is minimised
//   (damped Gauss-Newton) and an on-ray point is kept as a Tangent hit. Nearly flat patches with
//   a transversal ray are certified on the whole triangle (the fast path: one piece).
//   No root is lost except, by design, in tangent contacts, which are numerically ambiguous and
//   are reported as at most one Tangent hit per contact.
// - IntersectPatchTessellated / IntersectTessellated: the paper's way (section 5.2, step 1):
//   N x N uniform grid on the parameter triangle (N^2 flat triangles; N = 20 gives the paper's
//   400), watertight ray/triangle tests, parameters interpolated linearly.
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
#include <limits>
#include <utility>
#include <vector>

namespace cq
{

// ---------------------------------------------------------------------------------------------
// Tolerances and limits (all relative: parameters are dimensionless, lengths are scaled by the
// patch size or by the distance of the control points from the ray origin).

/// A root whose barycentric coordinates are all >= -kPatchEdgeTol counts as inside the closed
/// triangle, and it is OnEdge when the smallest one is <= kPatchEdgeTol. Newton refines
/// transversal roots to ~1e-15, so a ray through an edge shared by two faces (same control
/// points) is found by both.
constexpr double kPatchEdgeTol = 1e-12;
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

// ---------------------------------------------------------------------------------------------
// Flat triangles: watertight test of Woop, Benthin and Wald, "Watertight ray/triangle
// intersection", JCGT 2(1), 2013, in double precision.

/// Per-ray constants of the watertight test (shear to the ray's dominant axis).
struct WatertightRay
{
  Vec3 O;
  Vec3 D;
  int Kx = 0, Ky = 1, Kz = 2;
  double Sx = 0, Sy = 0, Sz = 0;
  bool Valid = false;
};

inline WatertightRay MakeWatertightRay(const Ray& r)
{
  WatertightRay w;
  w.O = r.Origin;
  w.D = r.Direction;
  const double ax = std::fabs(r.Direction.x), ay = std::fabs(r.Direction.y),
               az = std::fabs(r.Direction.z);
  w.Kz = (ax > ay) ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  w.Kx = (w.Kz + 1) % 3;
  w.Ky = (w.Kx + 1) % 3;
  const double dz = r.Direction[w.Kz];
  if (!(std::fabs(dz) > 0) || !std::isfinite(dz))
  {
    return w;
  }
  if (dz < 0)
  {
    std::swap(w.Kx, w.Ky); // keep the winding of the sheared frame
  }
  w.Sx = r.Direction[w.Kx] / dz;
  w.Sy = r.Direction[w.Ky] / dz;
  w.Sz = 1.0 / dz;
  w.Valid = true;
  return w;
}

namespace detail_patch
{
/// 2D edge function q x p (= Qx Py - Qy Px) evaluated on the operands in a canonical order, so
/// that the two triangles sharing an edge get exactly opposite values even if the compiler
/// contracts to FMA. This is what makes the test watertight.
inline double EdgeFunction(double px, double py, double qx, double qy)
{
  if (px < qx || (px == qx && py < qy))
  {
    return qx * py - qy * px;
  }
  return -(px * qy - py * qx);
}

struct Sheared
{
  double X, Y, Z;
};

inline Sheared Shear(const WatertightRay& w, const Vec3& p)
{
  const Vec3 a = p - w.O;
  return { a[w.Kx] - w.Sx * a[w.Kz], a[w.Ky] - w.Sy * a[w.Kz], w.Sz * a[w.Kz] };
}

/// Core test on sheared vertices. Returns barycentrics (of a, b, c) and the ray parameter.
inline bool WatertightSheared(const Sheared& A, const Sheared& B, const Sheared& C, double sMin,
  double sMax, double& b0, double& b1, double& b2, double& s)
{
  const double u = EdgeFunction(B.X, B.Y, C.X, C.Y); // weight of a
  const double v = EdgeFunction(C.X, C.Y, A.X, A.Y); // weight of b
  const double w = EdgeFunction(A.X, A.Y, B.X, B.Y); // weight of c
  if ((u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 || w > 0))
  {
    return false;
  }
  const double det = u + v + w;
  if (det == 0 || !std::isfinite(det))
  {
    return false; // ray in the triangle's plane (or degenerate triangle): no transversal hit
  }
  const double inv = 1.0 / det;
  s = (u * A.Z + v * B.Z + w * C.Z) * inv;
  if (!(s >= sMin && s <= sMax))
  {
    return false;
  }
  b0 = u * inv;
  b1 = v * inv;
  b2 = w * inv;
  return true;
}
} // namespace detail_patch

/// Exact watertight ray/triangle test; (U, V) are the barycentric weights of b and c, DDotN is
/// Direction . ((b - a) x (c - a)). A ray in the triangle's plane reports no hit.
/// Returns 1 on a hit with S in [sMin, sMax], else 0.
inline int IntersectFlatTriangle(const WatertightRay& w, const Vec3& a, const Vec3& b,
  const Vec3& c, double sMin, double sMax, PatchHit& out)
{
  if (!w.Valid)
  {
    return 0;
  }
  using namespace detail_patch;
  double b0, b1, b2, s;
  if (!WatertightSheared(Shear(w, a), Shear(w, b), Shear(w, c), sMin, sMax, b0, b1, b2, s))
  {
    return 0;
  }
  out.S = s;
  out.U = b1;
  out.V = b2;
  out.DDotN = Dot(w.D, Cross(b - a, c - a));
  out.Tangent = false;
  out.OnEdge = std::min(b0, std::min(b1, b2)) <= kPatchEdgeTol;
  return 1;
}

inline int IntersectFlatTriangle(const Vec3& a, const Vec3& b, const Vec3& c, const Ray& ray,
  double sMin, double sMax, PatchHit& out)
{
  return IntersectFlatTriangle(MakeWatertightRay(ray), a, b, c, sMin, sMax, out);
}

// ---------------------------------------------------------------------------------------------
// Exact intersection

namespace detail_patch
{
constexpr double kEps = std::numeric_limits<double>::epsilon();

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

/// The projected patch: two scalar quadratic Bezier triangles and their gradients, which are
/// affine in (s, t) and given by their values at the three corners.
struct Projected
{
  double F[6], G[6];
  double Fs[3], Ft[3], Gs[3], Gt[3];
};

inline void Gradients(const double* c, double* cs, double* ct)
{
  cs[0] = 2.0 * (c[3] - c[0]);
  cs[1] = 2.0 * (c[1] - c[3]);
  cs[2] = 2.0 * (c[4] - c[5]);
  ct[0] = 2.0 * (c[5] - c[0]);
  ct[1] = 2.0 * (c[4] - c[3]);
  ct[2] = 2.0 * (c[2] - c[5]);
}

inline double EvalScalar(const double* c, double s, double t)
{
  const double m0 = 1.0 - s - t;
  return m0 * (m0 * c[0] + 2.0 * s * c[3] + 2.0 * t * c[5]) + s * (s * c[1] + 2.0 * t * c[4]) +
    t * t * c[2];
}

/// Blossom (polar form) of a scalar quadratic triangle at parameters (s1,t1), (s2,t2): the
/// control points of the restriction to a sub-triangle are blossoms of its corners.
inline double Blossom(const double* c, double s1, double t1, double s2, double t2)
{
  const double x0 = 1.0 - s1 - t1, y0 = 1.0 - s2 - t2;
  return c[0] * x0 * y0 + c[1] * s1 * s2 + c[2] * t1 * t2 + c[3] * (x0 * s2 + s1 * y0) +
    c[4] * (s1 * t2 + t1 * s2) + c[5] * (t1 * y0 + x0 * t2);
}

struct Jet
{
  double F, G, Fs, Ft, Gs, Gt;
};

inline Jet Evaluate(const Projected& q, double s, double t)
{
  const double m0 = 1.0 - s - t;
  Jet j;
  j.F = EvalScalar(q.F, s, t);
  j.G = EvalScalar(q.G, s, t);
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

struct NewtonOut
{
  double S, T;
  bool Converged;
  int Iterations;
};

/// Newton on F(s, t) = 0. Stops when the step is below ~4 ulp of the parameters (quadratic
/// convergence: the error after is far smaller) or stagnates at round-off; gives up after
/// kPatchMaxNewton steps, on a singular Jacobian, or when it leaves [-4, 5]^2 (far outside
/// the triangle, where nothing we look for lives).
inline NewtonOut Newton(const Projected& q, double s, double t)
{
  NewtonOut r{ s, t, false, 0 };
  double prevStep = 0; // 0: no step yet
  for (int it = 0; it < kPatchMaxNewton; ++it)
  {
    r.Iterations = it + 1;
    const Jet j = Evaluate(q, s, t);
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
    if (step <= 4 * kEps ||
      (prevStep > 0 &&
        (step * step * step <= 4 * kEps * prevStep * prevStep ||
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
inline double MinimiseInSubTri(const Projected& q, const SubTri& st, double& s, double& t)
{
  s = (st.S[0] + st.S[1] + st.S[2]) / 3.0;
  t = (st.T[0] + st.T[1] + st.T[2]) / 3.0;
  Jet j = Evaluate(q, s, t);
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
    if (std::max(std::fabs(ds), std::fabs(dt)) <= kEps * 1e-2)
    {
      break;
    }
    const Jet jn = Evaluate(q, s + ds, t + dt);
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

struct Candidate
{
  double S, T, Residual;
  double Uncertainty; ///< parameter distance within which round-off cannot separate roots
  bool Resolved;      ///< found on a sub-triangle certified to hold at most one root
};

/// Smallest singular value of the 2x2 Jacobian of F.
inline double SigmaMin(const Jet& j)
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
} // namespace detail_patch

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
    detail_patch::OrthonormalBasis((1.0 / std::sqrt(p.D2)) * ray.Direction, p.E1, p.E2);
  }
  return p;
}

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
  using namespace detail_patch;
  PatchQueryStats localStats;
  PatchQueryStats& st = stats ? *stats : localStats;
  st = PatchQueryStats();

  const Ray& ray = pray.R;
  const Vec3& o = ray.Origin;
  const Vec3& d = ray.Direction;
  const double d2 = pray.D2;
  if (!pray.Valid || !(sMin <= sMax))
  {
    return 0;
  }

  // 1. Control-point box against the ray segment (padded for round-off of the slab test).
  if (!boxTested)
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
    if (!RayHitsBox(box, 1e-9 * ext + 8 * kEps * mag, ray, sMin, sMax))
    {
      return 0;
    }
  }

  // 2. Project onto the plane orthogonal to the ray, origin at the ray origin.
  const Vec3& e1 = pray.E1;
  const Vec3& e2 = pray.E2;
  Projected q;
  double dist = 0;
  double fMin = 1e300, fMax = -1e300, gMin = 1e300, gMax = -1e300;
  for (int i = 0; i < 6; ++i)
  {
    const Vec3 p = B.P[i] - o;
    q.F[i] = Dot(p, e1);
    q.G[i] = Dot(p, e2);
    dist = std::max(dist, std::fabs(p.x) + std::fabs(p.y) + std::fabs(p.z));
    fMin = std::min(fMin, q.F[i]);
    fMax = std::max(fMax, q.F[i]);
    gMin = std::min(gMin, q.G[i]);
    gMax = std::max(gMax, q.G[i]);
  }
  // Round-off of a projected coordinate (subtraction, dot product, blossoms): a few ulp of the
  // distance from the ray origin.
  const double errF = 16 * kEps * dist;
  const double sizeF = (fMax - fMin) + (gMax - gMin);
  // Boxes are padded by round-off plus what F can change over kPatchEdgeTol of parameter, so a
  // root just outside the closed triangle (still accepted) is never culled.
  const double tolBox = errF + 8 * kPatchEdgeTol * sizeF;
  const double tolRes = errF + kPatchResidualRel * sizeF;
  if (fMin > tolBox || fMax < -tolBox || gMin > tolBox || gMax < -tolBox)
  {
    return 0;
  }
  if (!std::isfinite(sizeF))
  {
    return 0;
  }
  Gradients(q.F, q.Fs, q.Ft);
  Gradients(q.G, q.Gs, q.Gt);

  // 3. Subdivision, depth first. The root triangle is the fast path.
  constexpr int kMaxCand = 96; // distinct candidates; duplicates are merged on insertion
  Candidate cand[kMaxCand];
  int nCand = 0;
  // A root is known to about noise / sigma_min in parameters (noise: round-off of F); closer
  // roots are indistinguishable and are merged (then flagged Tangent).
  auto addCandidate = [&](double s, double t, const Jet& j, double res, bool resolved)
  {
    {
      // The same root is often reached from several sub-triangles, and a tangent contact
      // yields a cluster of maximum-depth points: keep one copy, so the list cannot fill up.
      const double tol = resolved ? kPatchDuplicateTol : kPatchTangentMergeTol;
      for (int i = 0; i < nCand; ++i)
      {
        if (cand[i].Resolved == resolved &&
          std::fabs(cand[i].S - s) + std::fabs(cand[i].T - t) <= tol)
        {
          if (res < cand[i].Residual)
          {
            cand[i].S = s;
            cand[i].T = t;
            cand[i].Residual = res;
          }
          return;
        }
      }
    }
    if (nCand < kMaxCand)
    {
      double u = kPatchTangentMergeTol;
      if (resolved)
      {
        const double sig = SigmaMin(j);
        u = 4 * errF < sig * kPatchTangentMergeTol ? 4 * errF / sig : kPatchTangentMergeTol;
      }
      cand[nCand++] = { s, t, res, u, resolved };
    }
  };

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
      return 0;
    }
    // Control points of the restriction of F to the sub-triangle.
    double cf[6], cg[6];
    if (sub.Depth == 0)
    {
      std::copy(q.F, q.F + 6, cf);
      std::copy(q.G, q.G + 6, cg);
    }
    else
    {
      static constexpr int kE[6][2] = { { 0, 0 }, { 1, 1 }, { 2, 2 }, { 0, 1 }, { 1, 2 },
        { 2, 0 } };
      for (int i = 0; i < 6; ++i)
      {
        const int a = kE[i][0], b = kE[i][1];
        cf[i] = Blossom(q.F, sub.S[a], sub.T[a], sub.S[b], sub.T[b]);
        cg[i] = Blossom(q.G, sub.S[a], sub.T[a], sub.S[b], sub.T[b]);
      }
      double lo = cf[0], hi = cf[0];
      for (int i = 1; i < 6; ++i)
      {
        lo = std::min(lo, cf[i]);
        hi = std::max(hi, cf[i]);
      }
      if (lo > tolBox || hi < -tolBox)
      {
        continue;
      }
      lo = cg[0];
      hi = cg[0];
      for (int i = 1; i < 6; ++i)
      {
        lo = std::min(lo, cg[i]);
        hi = std::max(hi, cg[i]);
      }
      if (lo > tolBox || hi < -tolBox)
      {
        continue;
      }
    }
    if (SeparatedByChords(cf, cg, tolBox))
    {
      continue;
    }

    // Gradients at the sub-triangle's corners (slot 3 is used by the extended test).
    double gf[4][2], gg[4][2];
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
    int sign = 0;
    if (ConePairs(gf, 3, gg, 3, sign))
    {
      // Start from the root of the flat triangle through the sub-triangle's corner values.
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
      const double s0 = sub.S[0] + lb * (sub.S[1] - sub.S[0]) + lc * (sub.S[2] - sub.S[0]);
      const double t0 = sub.T[0] + lb * (sub.T[1] - sub.T[0]) + lc * (sub.T[2] - sub.T[0]);
      const NewtonOut nr = Newton(q, s0, t0);
      st.NewtonIterations += nr.Iterations;
      if (nr.Converged)
      {
        const Jet j = Evaluate(q, nr.S, nr.T);
        const double res = std::sqrt(j.F * j.F + j.G * j.G);
        if (res <= tolRes)
        {
          addCandidate(nr.S, nr.T, j, res, true);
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
            continue; // the unique root of this sub-triangle
          }
          // Root outside: if the cones stay separated on hull(sub-triangle, root), it is the
          // only root there, so the sub-triangle holds none.
          gf[3][0] = j.Fs;
          gf[3][1] = j.Ft;
          gg[3][0] = j.Gs;
          gg[3][1] = j.Gt;
          if (ConePairs(gf, 4, gg, 4, sign, 3, 3))
          {
            continue;
          }
        }
      }
    }
    else if (sub.Depth == 0 && !checkedDegenerate)
    {
      // A planar patch containing the ray projects onto a segment through the origin: F = 0
      // on a whole curve. Detect it here (the cone test always fails for it).
      checkedDegenerate = true;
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
      if (onLine)
      {
        st.Degenerate = true;
        return 0;
      }
    }

    if (sub.Depth >= kPatchMaxDepth)
    {
      // Near a double root: take the best point of the sub-triangle if it is on the ray.
      st.DepthLimited = true;
      double s, t;
      const double res = MinimiseInSubTri(q, sub, s, t);
      if (res <= tolRes)
      {
        addCandidate(s, t, Jet(), res, false);
      }
      continue;
    }
    // Split at the edge midpoints into four.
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

  // 4. Merge duplicates and indistinguishable roots, keep the best point of each cluster. A
  // cluster that merged distinct points, or holds a root found only at maximum depth, is a
  // tangent contact.
  Candidate clus[kMaxCand];
  bool clusTangent[kMaxCand];
  int nClus = 0;
  for (int i = 0; i < nCand; ++i)
  {
    const Candidate& c = cand[i];
    int found = -1;
    double dFound = 0;
    for (int k = 0; k < nClus && found < 0; ++k)
    {
      const double dd = std::fabs(c.S - clus[k].S) + std::fabs(c.T - clus[k].T);
      const double tol = std::max(
        kPatchDuplicateTol, std::min(kPatchTangentMergeTol, c.Uncertainty + clus[k].Uncertainty));
      if (dd <= tol)
      {
        found = k;
        dFound = dd;
      }
    }
    if (found < 0)
    {
      clus[nClus] = c;
      clusTangent[nClus] = !c.Resolved;
      ++nClus;
      continue;
    }
    Candidate& k = clus[found];
    clusTangent[found] = clusTangent[found] || !c.Resolved || dFound > kPatchDuplicateTol;
    const double u = std::max(k.Uncertainty, c.Uncertainty);
    if (c.Residual < k.Residual)
    {
      k = c;
    }
    k.Uncertainty = u;
  }
  // Below this |cos| (ray direction vs normal) a root and its partner across the fold are closer
  // than their round-off uncertainty: sigma_min^2 <~ noise x curvature, curvature ~ sizeF.
  const double cosTangent = kPatchTangentSafety * std::sqrt(errF / std::max(sizeF, 1e-300));

  // 5. Keep roots in the closed triangle and the ray segment; sort by S.
  // S from the Bernstein sum of (P_k - o) . d: translation invariant, so a mesh far from the
  // coordinate origin loses nothing when the ray origin is near the patch.
  int nOut = 0;
  const double dn = std::sqrt(d2);
  double hd[6];
  for (int i = 0; i < 6 && nClus > 0; ++i)
  {
    hd[i] = Dot(B.P[i] - o, d);
  }
  for (int k = 0; k < nClus; ++k)
  {
    const double u = clus[k].S, v = clus[k].T, w = 1.0 - u - v;
    const double lMin = std::min(w, std::min(u, v));
    // An ill-conditioned (nearly grazing) root is only known to its uncertainty: widen the
    // closed triangle by it, so a ray grazing a face at a shared edge is not lost there.
    const double edgeTol =
      std::max(kPatchEdgeTol, std::min(clus[k].Uncertainty, kPatchMaxEdgeWidening));
    if (lMin < -edgeTol)
    {
      continue;
    }
    const double s = EvalScalar(hd, u, v) / d2;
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
    h.Tangent = clusTangent[k] || !(std::fabs(h.DDotN) > cosTangent * dn * nn);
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

/// IntersectPatch for a single query (makes the PatchRay).
inline int IntersectPatch(const BezierTri& B, const Ray& ray, double sMin, double sMax,
  PatchHit out[kMaxPatchHits], PatchQueryStats* stats = nullptr)
{
  return IntersectPatch(B, MakePatchRay(ray), sMin, sMax, out, stats);
}

// ---------------------------------------------------------------------------------------------
// Tessellated intersection (the paper's method)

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

/// The point k/N of the way from a to b on the quadratic edge (a, m, b), evaluated
/// the same way whichever end it is walked from (ends in lexicographic order), so
/// the tessellations of two faces sharing an edge have bit-identical vertices
/// along it and the watertight triangle test leaves no crack between them.
inline Vec3 CanonicalEdgePoint(Vec3 a, const Vec3& m, Vec3 b, int k, int N)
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

inline TessellatedPatch Tessellate(const BezierTri& b, int N)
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
  double mag = 0;
  for (int k = 0; k < 3; ++k)
  {
    mag = std::max(mag, std::max(std::fabs(tp.Bounds.Min[k]), std::fabs(tp.Bounds.Max[k])));
  }
  tp.Pad = 1e-9 * Norm(tp.Bounds.Max - tp.Bounds.Min) + 8 * detail_patch::kEps * mag;
  return tp;
}

/// Paper's method on a cached tessellation: every flat triangle hit (watertight), (U, V) mapped
/// linearly from the sub-triangle's barycentrics, S from the flat triangle, DDotN scaled by N^2
/// so it approximates Direction . (dS x dT). Hits on shared sub-triangle edges or vertices are
/// reported once (parameter distance <= 1e-10). Tangent is never set. Returns the number of hits
/// written (<= maxHits), sorted by S.
inline int IntersectTessellated(
  const TessellatedPatch& tp, const Ray& ray, double sMin, double sMax, PatchHit out[], int maxHits)
{
  using namespace detail_patch;
  const int N = tp.N;
  if (N < 1 || maxHits <= 0 || !RayHitsBox(tp.Bounds, tp.Pad, ray, sMin, sMax))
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
  std::vector<Sheared> row0, row1; // sheared vertices of the two vertex rows
  auto shearRow = [&](int j, std::vector<Sheared>& r)
  {
    r.resize(N + 1 - j);
    for (int i = 0; i + j <= N; ++i)
    {
      r[i] = Shear(w, tp.Verts[tp.Index(i, j)]);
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
    if (!RayHitsBox(tp.RowBoxes[j], tp.Pad, ray, sMin, sMax))
    {
      continue;
    }
    shearRow(j, row0);
    shearRow(j + 1, row1);
    for (int i = 0; i + j < N; ++i)
    {
      double l0, l1, l2, s;
      // Up triangle (i,j), (i+1,j), (i,j+1).
      if (WatertightSheared(row0[i], row0[i + 1], row1[i], sMin, sMax, l0, l1, l2, s))
      {
        record(tp.Verts[tp.Index(i, j)], tp.Verts[tp.Index(i + 1, j)], tp.Verts[tp.Index(i, j + 1)],
          l0, l1, l2, s, i, j, i + 1, j, i, j + 1);
      }
      // Down triangle (i+1,j), (i+1,j+1), (i,j+1).
      if (i + j + 1 < N &&
        WatertightSheared(row0[i + 1], row1[i + 1], row1[i], sMin, sMax, l0, l1, l2, s))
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
