// SPDX-License-Identifier: BSD-3-Clause
// Plain value types shared by the numeric kernel. No VTK includes: the kernel
// (everything under Filters/Core) is pure C++17 and is tested on its own.
//
// Conventions used throughout the kernel
// - Parameter coordinates of a tetrahedron are (u, v, w); the barycentric
//   weights are l0 = 1 - u - v - w, l1 = u, l2 = v, l3 = w, so corner k sits
//   where l_k = 1 (VTK's parametric convention for quadratic tetrahedra).
// - The ten points of a tetrahedron follow VTK's node order: corners 0..3,
//   then the edges (0,1), (1,2), (2,0), (0,3), (1,3), (2,3).
// - The parameter coordinates of a triangle are (s, t); weights
//   m0 = 1 - s - t, m1 = s, m2 = t. Its six points: corners 0..2, then the
//   edges (0,1), (1,2), (2,0) (VTK's quadratic triangle order).
// - "Bezier" arrays hold Bernstein-Bezier control points/coefficients in the
//   same slot order as the nodal (Lagrange) arrays.
#ifndef cqTypes_h
#define cqTypes_h

#include <cmath>
#include <cstdint>
#include <functional>

/// For the few tiny functions of the innermost loops: GCC's inlining choice
/// for them flips with unrelated growth of the caller (BVHRay::Hit out of
/// line cost 6 % of the traversal's instructions after a 4-line change
/// elsewhere in cqRayTrace.h).
#if defined(__GNUC__) || defined(__clang__)
#define CQ_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define CQ_ALWAYS_INLINE inline
#endif

namespace cq
{

struct Vec3
{
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double a, double b, double c)
    : x(a)
    , y(b)
    , z(c)
  {
  }
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};

inline Vec3 operator+(const Vec3& a, const Vec3& b)
{
  return { a.x + b.x, a.y + b.y, a.z + b.z };
}
inline Vec3 operator-(const Vec3& a, const Vec3& b)
{
  return { a.x - b.x, a.y - b.y, a.z - b.z };
}
inline Vec3 operator-(const Vec3& a)
{
  return { -a.x, -a.y, -a.z };
}
inline Vec3 operator*(double s, const Vec3& a)
{
  return { s * a.x, s * a.y, s * a.z };
}
inline Vec3 operator*(const Vec3& a, double s)
{
  return { s * a.x, s * a.y, s * a.z };
}
inline Vec3& operator+=(Vec3& a, const Vec3& b)
{
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline Vec3& operator-=(Vec3& a, const Vec3& b)
{
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
inline double Dot(const Vec3& a, const Vec3& b)
{
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline Vec3 Cross(const Vec3& a, const Vec3& b)
{
  return { a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x };
}
inline double Norm(const Vec3& a)
{
  return std::sqrt(Dot(a, a));
}
inline Vec3 Normalized(const Vec3& a)
{
  const double n = Norm(a);
  return n > 0 ? (1.0 / n) * a : a;
}
/// det[a b c] with a, b, c as columns.
inline double Det3(const Vec3& a, const Vec3& b, const Vec3& c)
{
  return Dot(a, Cross(b, c));
}

/// A ray origin + s * direction, s >= 0. The direction need not be unit length;
/// ray parameters s are in units of |direction|.
struct Ray
{
  Vec3 Origin;
  Vec3 Direction;
};

/// Axis-aligned box; empty when Min > Max.
struct Box3
{
  Vec3 Min{ 1e300, 1e300, 1e300 };
  Vec3 Max{ -1e300, -1e300, -1e300 };
  void Add(const Vec3& p)
  {
    for (int i = 0; i < 3; ++i)
    {
      Min[i] = p[i] < Min[i] ? p[i] : Min[i];
      Max[i] = p[i] > Max[i] ? p[i] : Max[i];
    }
  }
  void Add(const Box3& b)
  {
    Add(b.Min);
    Add(b.Max);
  }
  bool Empty() const { return Min.x > Max.x || Min.y > Max.y || Min.z > Max.z; }
};

/// Quadratic Bezier triangle (6 control points, order documented above).
struct BezierTri
{
  Vec3 P[6];
};

/// Quadratic Bezier tetrahedron geometry (10 control points, VTK node order).
struct BezierTet
{
  Vec3 P[10];
};

/// Edge slots of the tetrahedron: kTetEdge[e] are the corners of slot 4 + e.
constexpr int kTetEdge[6][2] = { { 0, 1 }, { 1, 2 }, { 2, 0 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

/// Control-point slot of the corner pair (i, j): corner i when i == j, else
/// the edge slot 4 + e with kTetEdge[e] = {i, j} in either order.
constexpr int TetNode(int i, int j)
{
  if (i == j)
  {
    return i;
  }
  for (int e = 0; e < 6; ++e)
  {
    if ((kTetEdge[e][0] == i && kTetEdge[e][1] == j) ||
      (kTetEdge[e][0] == j && kTetEdge[e][1] == i))
    {
      return 4 + e;
    }
  }
  return -1;
}

/// TetNode(i, j) for corners i, j in 0..3, as a table of constants (so a
/// compiler sees every entry is a valid node index, >= 0).
inline constexpr int kTetNode[4][4] = {
  { TetNode(0, 0), TetNode(0, 1), TetNode(0, 2), TetNode(0, 3) },
  { TetNode(1, 0), TetNode(1, 1), TetNode(1, 2), TetNode(1, 3) },
  { TetNode(2, 0), TetNode(2, 1), TetNode(2, 2), TetNode(2, 3) },
  { TetNode(3, 0), TetNode(3, 1), TetNode(3, 2), TetNode(3, 3) },
};

/// How a long build runs (BuildMesh, BuildTraceScene, BVH::Build): the kernel
/// has no threads and no notion of a user, so the caller may supply both.
/// For(n, body, lo, hi) runs body(begin, end) over all of [0, n), in chunks,
/// possibly in parallel (each index once; body must not depend on the order),
/// and returns false when the user cancelled before every chunk ran; lo and hi
/// are the fractions of the whole build where this loop starts and ends, for
/// progress. Report(done) is called at serial points with the fraction done
/// and returns false to cancel. Both empty (the default): serial, never
/// cancelled. Once cancelled, the build stops at its next check and its result
/// is unusable (BuildMesh's report says so; a BVH is left empty).
struct BuildContext
{
  using Body = std::function<void(int64_t, int64_t)>;
  std::function<bool(int64_t, const Body&, double, double)> For;
  std::function<bool(double)> Report;
  bool Cancelled = false;

  /// For, or body(0, n) when none is set; false once cancelled.
  bool Run(int64_t n, const Body& body, double lo, double hi)
  {
    if (this->Cancelled)
    {
      return false;
    }
    if (!this->For)
    {
      body(0, n);
      return this->Check(hi);
    }
    this->Cancelled = !this->For(n, body, lo, hi);
    return !this->Cancelled;
  }
  /// Report(done); false once cancelled.
  bool Check(double done)
  {
    if (!this->Cancelled && this->Report && !this->Report(done))
    {
      this->Cancelled = true;
    }
    return !this->Cancelled;
  }
};

/// Boundary faces, as corner triples ordered so that the right-hand normal
/// points outward for a positively oriented tetrahedron (det J > 0); VTK's
/// vtkTetra face order.
constexpr int kTetFace[4][3] = { { 0, 1, 3 }, { 1, 2, 3 }, { 2, 0, 3 }, { 0, 2, 1 } };

} // namespace cq

#endif
