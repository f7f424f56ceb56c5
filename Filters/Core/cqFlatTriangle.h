// SPDX-License-Identifier: BSD-3-Clause
// Ray against a flat triangle: the watertight test of Woop, Benthin and Wald, "Watertight
// ray/triangle intersection", JCGT 2(1), 2013, in double precision. For the faces that are
// flat triangles and for the tessellations of the paper's method (cqTessellation.h).
#ifndef cqFlatTriangle_h
#define cqFlatTriangle_h

#include "cqPatch.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace cq
{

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

namespace detail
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

CQ_ALWAYS_INLINE Sheared Shear(const WatertightRay& w, const Vec3& p)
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
} // namespace detail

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
  double b0, b1, b2, s;
  if (!detail::WatertightSheared(
        detail::Shear(w, a), detail::Shear(w, b), detail::Shear(w, c), sMin, sMax, b0, b1, b2, s))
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

} // namespace cq

#endif
