// SPDX-License-Identifier: BSD-3-Clause
// The surface view's kernel: cqSurfaceHit.h (FirstSurfaceHit against a brute
// force over every boundary face, EdgeDistanceInPixels against the closed
// form of a flat face under a parallel camera, EdgeCoverage's ramp),
// cqShading.h (Shade against Blinn-Phong's closed forms) and cqSurfaceView.h
// (TraceSurface: colour, edges, misses, depth limits). Meshes: cqTwoTets.h's
// pair (straight and curved), a curved cube of six tetrahedra and one
// strongly curved tetrahedron.
#include "cqBasis.h"
#include "cqFlatTriangle.h"
#include "cqIntersectPatch.h"
#include "cqMesh.h"
#include "cqPatch.h"
#include "cqShading.h"
#include "cqSurfaceHit.h"
#include "cqSurfaceView.h"
#include "cqTestTransferFunction.h"
#include "cqTraceScene.h"
#include "cqTwoTets.h"
#include "cqTypes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace
{
using namespace cq;
using Rng = std::mt19937_64;

double Uni(Rng& r, double a, double b)
{
  return std::uniform_real_distribution<double>(a, b)(r);
}

Vec3 InBall(Rng& r)
{
  for (;;)
  {
    const Vec3 v(Uni(r, -1, 1), Uni(r, -1, 1), Uni(r, -1, 1));
    if (Dot(v, v) <= 1 && Dot(v, v) > 1e-6)
    {
      return v;
    }
  }
}

/// Quadratic tetrahedra from corner points and 4-corner cells (turned to a
/// positive orientation), with one mid-edge node per distinct edge, displaced
/// by `midOffset(a, b)` (a < b: the corner ids) to curve it.
struct TetArrays
{
  std::vector<double> Xyz;
  std::vector<int64_t> Conn, Offsets;
  std::vector<CellKind> Kinds;
  MeshInput Input() const
  {
    MeshInput in;
    in.Points = this->Xyz.data();
    in.NumPoints = static_cast<int64_t>(this->Xyz.size() / 3);
    in.CellKinds = this->Kinds.data();
    in.NumCells = static_cast<int64_t>(this->Kinds.size());
    in.Offsets = this->Offsets.data();
    in.Connectivity = this->Conn.data();
    return in;
  }
};

template <class Offset>
TetArrays MakeTets(
  const std::vector<Vec3>& corners, std::vector<std::array<int, 4>> tets, Offset midOffset)
{
  TetArrays a;
  for (const Vec3& p : corners)
  {
    a.Xyz.insert(a.Xyz.end(), { p.x, p.y, p.z });
  }
  std::map<std::pair<int, int>, int64_t> mid;
  a.Offsets.push_back(0);
  for (auto& t : tets)
  {
    const Vec3& p0 = corners[t[0]];
    if (Det3(corners[t[1]] - p0, corners[t[2]] - p0, corners[t[3]] - p0) < 0)
    {
      std::swap(t[1], t[2]);
    }
    a.Conn.insert(a.Conn.end(), t.begin(), t.end());
    for (const auto& e : kTetEdge)
    {
      const std::pair<int, int> key(std::min(t[e[0]], t[e[1]]), std::max(t[e[0]], t[e[1]]));
      auto it = mid.find(key);
      if (it == mid.end())
      {
        it = mid.emplace(key, static_cast<int64_t>(a.Xyz.size() / 3)).first;
        const Vec3 p =
          0.5 * (corners[key.first] + corners[key.second]) + midOffset(key.first, key.second);
        a.Xyz.insert(a.Xyz.end(), { p.x, p.y, p.z });
      }
      a.Conn.push_back(it->second);
    }
    a.Offsets.push_back(static_cast<int64_t>(a.Conn.size()));
    a.Kinds.push_back(CellKind::QuadraticTet);
  }
  return a;
}

/// A mesh with its trace scene and boundary masks.
struct Scene
{
  std::string Name;
  Mesh M;
  MeshReport Report;
  TraceScene S;
  BoundaryMasks Masks;
  std::vector<Vec3> Targets; ///< world points worth aiming at: corners, edge curve points

  void Build(const MeshInput& in)
  {
    this->Report = BuildMesh(in, MeshOptions(), this->M);
    ASSERT_TRUE(this->Report.Ok) << this->Name << ": " << this->Report.Error;
    ASSERT_TRUE(BuildTraceScene(this->M, this->S));
    this->Masks = MakeBoundaryMasks(this->S);
    for (int64_t f = 0; f < this->M.NumFaces(); ++f)
    {
      const BezierTri p = this->M.FacePatch(f);
      // Corners, the edges' curve midpoints and the face's centre.
      const double st[7][2] = { { 0, 0 }, { 1, 0 }, { 0, 1 }, { 0.5, 0 }, { 0.5, 0.5 }, { 0, 0.5 },
        { 1.0 / 3, 1.0 / 3 } };
      for (const auto& q : st)
      {
        this->Targets.push_back(this->M.Origin + PatchPoint(p, q[0], q[1]));
      }
    }
  }
};

std::unique_ptr<Scene> StraightTwoTets()
{
  auto s = std::make_unique<Scene>();
  s->Name = "two straight tets";
  const cqtest::TwoTetArrays a = cqtest::MakeTwoTets([](const Vec3& p) { return p; });
  s->Build(a.Input());
  return s;
}

std::unique_ptr<Scene> CurvedTwoTets(uint64_t seed)
{
  auto s = std::make_unique<Scene>();
  s->Name = "two curved tets";
  Rng rng(seed);
  // Mid-edge nodes moved by up to 0.08 (edges of length ~1): curved, valid.
  const cqtest::TwoTetArrays a = cqtest::MakeTwoTets(
    [](const Vec3& p) { return 2.0 * p; }, [&]() { return 0.08 * InBall(rng); });
  s->Build(a.Input());
  return s;
}

/// The unit cube as six tetrahedra around its diagonal (0,0,0)-(1,1,1),
/// every edge node (boundary ones too) moved by up to 0.06.
std::unique_ptr<Scene> CurvedCube(uint64_t seed)
{
  auto s = std::make_unique<Scene>();
  s->Name = "curved cube of six tets";
  std::vector<Vec3> corners;
  for (int k = 0; k < 8; ++k)
  {
    corners.emplace_back(k & 1, (k >> 1) & 1, (k >> 2) & 1);
  }
  // Paths from corner 0 to corner 7 along x, y, z in each order.
  const int axes[6][3] = { { 1, 2, 4 }, { 1, 4, 2 }, { 2, 1, 4 }, { 2, 4, 1 }, { 4, 1, 2 },
    { 4, 2, 1 } };
  std::vector<std::array<int, 4>> tets;
  for (const auto& a : axes)
  {
    tets.push_back({ 0, a[0], a[0] + a[1], 7 });
  }
  Rng rng(seed);
  const TetArrays arr = MakeTets(corners, tets, [&](int, int) { return 0.06 * InBall(rng); });
  s->Build(arr.Input());
  return s;
}

/// One tetrahedron with every edge node pushed out from the centroid by 0.12
/// of its edge (the paper's Figure 7 shape), shifted away from the origin.
std::unique_ptr<Scene> BulgingTet()
{
  auto s = std::make_unique<Scene>();
  s->Name = "one bulging tet";
  const Vec3 shift(3.25, -1.5, 0.75);
  const std::vector<Vec3> corners = { shift + Vec3(0, 0, 0), shift + Vec3(1, 0, 0),
    shift + Vec3(0.5, std::sqrt(3.0) / 2, 0),
    shift + Vec3(0.5, std::sqrt(3.0) / 6, std::sqrt(2.0 / 3.0)) };
  const Vec3 centroid = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
  const TetArrays arr = MakeTets(corners, { { 0, 1, 2, 3 } },
    [&](int a, int b)
    {
      const Vec3 m = 0.5 * (corners[a] + corners[b]);
      return (0.12 * Norm(corners[b] - corners[a])) * Normalized(m - centroid);
    });
  s->Build(arr.Input());
  return s;
}

/// Every hit of the ray on one face: the exact patch test, or the watertight
/// flat-triangle test for flat faces, over the whole ray.
int FaceHits(const Scene& sc, int64_t f, const Ray& ray, PatchHit out[kMaxPatchHits])
{
  const BezierTri patch = sc.M.FacePatch(f);
  if (sc.S.FaceAffine[f])
  {
    return IntersectFlatTriangle(patch.P[0], patch.P[1], patch.P[2], ray, 0.0, 1e300, out[0]);
  }
  return IntersectPatch(patch, ray, 0.0, 1e300, out);
}

struct BruteForce
{
  double S = -1;                                ///< nearest boundary hit
  int64_t Face = -1;                            ///< its face (the lowest id among exact ties)
  double InteriorS = 1e300;                     ///< nearest interior-face hit
  std::vector<std::pair<double, int64_t>> Hits; ///< every boundary hit
};

BruteForce Brute(const Scene& sc, const Ray& ray)
{
  BruteForce b;
  PatchHit ph[kMaxPatchHits];
  for (int64_t f = 0; f < sc.M.NumFaces(); ++f)
  {
    const int n = FaceHits(sc, f, ray, ph);
    const bool boundary = sc.M.FaceOther[f].Element < 0;
    for (int k = 0; k < n; ++k)
    {
      if (!boundary)
      {
        b.InteriorS = std::min(b.InteriorS, ph[k].S);
        continue;
      }
      b.Hits.emplace_back(ph[k].S, f);
      if (b.Face < 0 || ph[k].S < b.S || (ph[k].S == b.S && f < b.Face))
      {
        b.S = ph[k].S;
        b.Face = f;
      }
    }
  }
  return b;
}

struct HitTally
{
  int Rays = 0, Hits = 0, Bitwise = 0, Ties = 0, InsideStarts = 0, InteriorFirst = 0, AtLimit = 0;
};

/// FirstSurfaceHit against the brute force on one ray (world origin `o`).
void CheckRay(const Scene& sc, const Vec3& o, const Vec3& d, HitTally& tally)
{
  Ray ray;
  ray.Origin = o - sc.M.Origin;
  ray.Direction = d;
  const SurfaceHit h = FirstSurfaceHit(sc.S, sc.Masks, ray);
  const BruteForce b = Brute(sc, ray);
  ++tally.Rays;
  char where[256];
  std::snprintf(where, sizeof(where), "%s: o = (%.17g, %.17g, %.17g), d = (%.17g, %.17g, %.17g)",
    sc.Name.c_str(), o.x, o.y, o.z, d.x, d.y, d.z);
  SCOPED_TRACE(where);
  if (b.Face < 0)
  {
    EXPECT_FALSE(h.Hit()) << "a hit where no boundary face is hit";
    EXPECT_EQ(h.S, -1.0);
    return;
  }
  ASSERT_TRUE(h.Hit()) << "boundary face " << b.Face << " is hit at s = " << b.S;
  ++tally.Hits;
  // Both ask the same primitives; only the pruned traversal differs, so S
  // agrees to round-off (it is bitwise whenever the same face call decides).
  const double tol = 1e-14 * std::max(1.0, std::fabs(b.S));
  EXPECT_NEAR(h.S, b.S, tol);
  tally.Bitwise += h.S == b.S ? 1 : 0;
  EXPECT_LT(sc.M.FaceOther[h.Face].Element, 0) << "interior face " << h.Face << " reported";
  // Faces hit at the nearest S to round-off: more than one for a ray
  // through an edge or corner, where the reported face may be any of them.
  int tied = 0;
  bool reportedTies = false;
  for (const auto& q : b.Hits)
  {
    if (std::fabs(q.first - b.S) <= tol)
    {
      ++tied;
      reportedTies = reportedTies || q.second == h.Face;
    }
  }
  tally.Ties += tied > 1 ? 1 : 0;
  if (h.Face != b.Face)
  {
    EXPECT_TRUE(tied > 1 && reportedTies) << "face " << h.Face << " instead of " << b.Face;
  }
  // The hit lies on its patch, the normal is the patch's unit normal there.
  const BezierTri p = sc.M.FacePatch(h.Face);
  const Vec3 x = ray.Origin + h.S * ray.Direction;
  EXPECT_LE(Norm(PatchPoint(p, h.U, h.V) - x), 1e-12 * (sc.S.Size + Norm(ray.Origin)));
  EXPECT_NEAR(Norm(h.Normal), 1.0, 1e-14);
  EXPECT_NEAR(Dot(h.Normal, Normalized(PatchNormal(p, h.U, h.V))), 1.0, 1e-12);
  if (b.InteriorS < b.S)
  {
    ++tally.InteriorFirst; // an interior face was nearer and had to be passed over
  }
  // A depth limit just short of the hit hides it; one at it keeps it (the
  // range is closed). Off the face's border only: the patch test accepts
  // hits up to kPatchEdgeTol outside the triangle in parameters, which can
  // lie ~1e-14 outside the face's control-point box, where the BVH prunes a
  // range that ends exactly at the hit.
  const SurfaceHit shortOf = FirstSurfaceHit(sc.S, sc.Masks, ray, b.S * (1 - 1e-9));
  EXPECT_FALSE(shortOf.Hit()) << "hit at s = " << shortOf.S << " beyond sMax";
  if (std::min(std::min(h.U, h.V), 1 - h.U - h.V) > 1e-9)
  {
    const SurfaceHit at = FirstSurfaceHit(sc.S, sc.Masks, ray, h.S);
    EXPECT_TRUE(at.Hit()) << "no hit with sMax = its s";
    EXPECT_EQ(at.S, h.S);
    ++tally.AtLimit;
  }
}

void SeededRays(const Scene& sc, uint64_t seed, int n, HitTally& tally)
{
  Rng rng(seed);
  const Box3 box = [&]()
  {
    Box3 b;
    for (const Vec3& p : sc.M.Control)
    {
      b.Add(sc.M.Origin + p);
    }
    return b;
  }();
  const Vec3 centre = 0.5 * (box.Min + box.Max);
  const double size = Norm(box.Max - box.Min);
  for (int k = 0; k < n; ++k)
  {
    Vec3 o, target;
    const int kind = k % 4;
    if (kind == 3)
    {
      // From a point in the box (often inside the mesh) in any direction.
      o = Vec3(Uni(rng, box.Min.x, box.Max.x), Uni(rng, box.Min.y, box.Max.y),
        Uni(rng, box.Min.z, box.Max.z));
      target = o + InBall(rng);
      ++tally.InsideStarts;
    }
    else
    {
      // From outside, at a random point of the box or at a corner or an edge
      // curve's point (rays through edges shared by two boundary faces).
      o = centre + (1.5 * size) * Normalized(InBall(rng));
      target = kind == 0 ? Vec3(Uni(rng, box.Min.x, box.Max.x), Uni(rng, box.Min.y, box.Max.y),
                             Uni(rng, box.Min.z, box.Max.z))
                         : sc.Targets[static_cast<size_t>(rng() % sc.Targets.size())];
    }
    // Directions of varying length: S is in units of |d|.
    CheckRay(sc, o, Uni(rng, 0.3, 3.0) * Normalized(target - o), tally);
  }
}

TEST(SurfaceHit, FirstHitEqualsTheNearestBoundaryHitOfEveryFace)
{
  std::vector<std::unique_ptr<Scene>> scenes;
  scenes.push_back(StraightTwoTets());
  scenes.push_back(CurvedTwoTets(71));
  scenes.push_back(CurvedCube(5));
  scenes.push_back(BulgingTet());
  uint64_t seed = 20261221;
  for (const auto& sc : scenes)
  {
    ASSERT_TRUE(sc->Report.Ok);
    HitTally t;
    SeededRays(*sc, seed++, 2000, t);
    std::printf(
      "[ first hit ] %s: %d rays, %d hits (%d bitwise equal S), %d through edges, %d with an "
      "interior face first\n",
      sc->Name.c_str(), t.Rays, t.Hits, t.Bitwise, t.Ties, t.InteriorFirst);
    // The test means something only if rays hit, and some start inside the
    // mesh so that an interior face lies before the boundary.
    EXPECT_GT(t.Hits, t.Rays / 3) << sc->Name;
    EXPECT_GT(t.AtLimit, t.Hits / 2) << sc->Name;
    EXPECT_GT(t.Ties, 100) << sc->Name << ": too few rays through edges and corners";
    if (sc->M.NumElements() > 1)
    {
      EXPECT_GT(t.InteriorFirst, 20) << sc->Name;
    }
  }
  // The meshes are what they claim: boundary and interior faces.
  EXPECT_EQ(scenes[0]->Report.NumBoundaryFaces, 6);
  EXPECT_EQ(scenes[0]->Report.NumFaces, 7);
  EXPECT_EQ(scenes[2]->Report.NumBoundaryFaces, 12);
  EXPECT_EQ(scenes[2]->Report.NumFaces, 18);
  EXPECT_GT(scenes[2]->Report.NumCurved, 0);
}

TEST(SurfaceHit, PinnedRaysThroughTheSharedFaceAndAnEdge)
{
  const auto sc = StraightTwoTets();
  ASSERT_TRUE(sc->Report.Ok);
  // Along +x from inside element 0: the shared face x + y + z = 1 comes at
  // s = 0.3 and is passed over; the boundary is element 1's far side.
  {
    Ray ray;
    ray.Origin = Vec3(0.1, 0.3, 0.3) - sc->M.Origin;
    ray.Direction = Vec3(1, 0, 0);
    const SurfaceHit h = FirstSurfaceHit(sc->S, sc->Masks, ray);
    const BruteForce b = Brute(*sc, ray);
    EXPECT_NEAR(b.InteriorS, 0.3, 1e-15);
    ASSERT_TRUE(h.Hit());
    EXPECT_LT(sc->M.FaceOther[h.Face].Element, 0);
    EXPECT_GT(h.S, b.InteriorS) << "stopped at the shared face";
    EXPECT_EQ(h.S, b.S);
    EXPECT_EQ(h.Face, b.Face);
  }
  // From outside through the midpoint of the edge (0,0,0)-(1,0,0), shared by
  // the boundary faces z = 0 and y = 0: s = 1, and where both faces report
  // the same S the lower face id.
  {
    Ray ray;
    ray.Origin = Vec3(0.5, -1, -1) - sc->M.Origin;
    ray.Direction = Vec3(0, 1, 1);
    const SurfaceHit h = FirstSurfaceHit(sc->S, sc->Masks, ray);
    const BruteForce b = Brute(*sc, ray);
    ASSERT_TRUE(h.Hit());
    EXPECT_NEAR(h.S, 1.0, 1e-15);
    std::vector<int64_t> atEdge;
    for (const auto& q : b.Hits)
    {
      if (q.first == h.S)
      {
        atEdge.push_back(q.second);
      }
    }
    ASSERT_FALSE(atEdge.empty());
    EXPECT_EQ(h.Face, *std::min_element(atEdge.begin(), atEdge.end()));
    std::printf("[ first hit ] edge ray: %zu face(s) report s = %.17g\n", atEdge.size(), h.S);
  }
}

//------------------------------------------------------------------------------
// Shade
//------------------------------------------------------------------------------
Vec3 RandomUnit(Rng& r)
{
  return Normalized(InBall(r));
}

TEST(Shading, LambertWithoutSpecular)
{
  Rng rng(11);
  for (int k = 0; k < 2000; ++k)
  {
    Lighting L;
    L.Ambient = Uni(rng, 0, 0.5);
    L.Diffuse = Uni(rng, 0, 1);
    L.Specular = 0;
    L.SpecularPower = Uni(rng, 1, 50);
    L.ToLight = RandomUnit(rng);
    const double base[3] = { Uni(rng, 0, 1), Uni(rng, 0, 1), Uni(rng, 0, 1) };
    const Vec3 n = Uni(rng, 0.01, 100) * RandomUnit(rng); // any length: it is normalised
    // A headlight seen from the light (iso surfaces, parallel views): |n.l|.
    double out[3];
    Shade(L, base, n, L.ToLight, out);
    const double lambert = std::fabs(Dot(Normalized(n), L.ToLight));
    for (int c = 0; c < 3; ++c)
    {
      // A few roundings of numbers <= 1.5.
      EXPECT_NEAR(out[c], base[c] * (L.Ambient + L.Diffuse * lambert), 1e-15);
    }
    // Another viewer: n turned to it first, then max(0, n.l).
    const Vec3 v = RandomUnit(rng);
    Shade(L, base, n, v, out);
    const Vec3 nv = Dot(n, v) < 0 ? -Normalized(n) : Normalized(n);
    const double diffuse = std::max(0.0, Dot(nv, L.ToLight));
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(out[c], base[c] * (L.Ambient + L.Diffuse * diffuse), 1e-15);
    }
  }
}

TEST(Shading, SpecularHighlight)
{
  Lighting L;
  L.Ambient = 0;
  L.Diffuse = 0;
  L.Specular = 0.375;
  L.SpecularPower = 13;
  const double black[3] = { 0, 0, 0 };
  double out[3];
  // n = h with every step exact (h = l + v along z, |h| a power of two or
  // n.h / |h| = 1 in binary): the highlight is Specular, bit for bit.
  const std::array<std::array<Vec3, 2>, 3> cases = { { { Vec3(0, 0, 1), Vec3(0, 0, 1) },
    { Vec3(0.6, 0, 0.8), Vec3(-0.6, 0, 0.8) }, { Vec3(0, 0.8, 0.6), Vec3(0, -0.8, 0.6) } } };
  for (const auto& lv : cases)
  {
    L.ToLight = lv[0];
    Shade(L, black, Vec3(0, 0, 1), lv[1], out);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_EQ(out[c], L.Specular)
        << "l = (" << lv[0].x << ", " << lv[0].y << ", " << lv[0].z << ")";
    }
  }
  // The same on a coloured surface: the highlight is white, added to Lambert.
  L.Ambient = 0.125;
  L.Diffuse = 0.5;
  L.ToLight = Vec3(0, 0, 1);
  const double base[3] = { 0.25, 0.5, 1 };
  Shade(L, base, Vec3(0, 0, 2), Vec3(0, 0, 1), out);
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_EQ(out[c], base[c] * 0.625 + 0.375);
  }
  // Blinn-Phong's closed form at random angles, n.h < 1.
  Rng rng(12);
  for (int k = 0; k < 1000; ++k)
  {
    L.ToLight = RandomUnit(rng);
    const Vec3 v = RandomUnit(rng);
    const Vec3 n = RandomUnit(rng);
    const Vec3 nv = Dot(n, v) < 0 ? -n : n;
    const Vec3 h = Normalized(L.ToLight + v);
    const double spec = L.Specular * std::pow(std::max(0.0, Dot(nv, h)), L.SpecularPower);
    const double diff = std::max(0.0, Dot(nv, L.ToLight));
    Shade(L, base, n, v, out);
    for (int c = 0; c < 3; ++c)
    {
      // Power 13 amplifies the round-off of n.h (~1e-16) 13 times.
      EXPECT_NEAR(out[c], base[c] * (L.Ambient + L.Diffuse * diff) + spec, 1e-14);
    }
  }
  // Light behind the surface as the viewer sees it: no diffuse, no highlight
  // (n.h = 0 exactly here).
  L.ToLight = Vec3(1, 0, 0);
  Shade(L, base, Vec3(-1, 0, 1), Vec3(0, 0, 1), out);
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_EQ(out[c], base[c] * L.Ambient);
  }
}

TEST(Shading, TwoSidedAndDegenerateNormals)
{
  Rng rng(13);
  const double base[3] = { 0.9, 0.6, 0.3 };
  for (int k = 0; k < 1000; ++k)
  {
    Lighting L;
    L.ToLight = RandomUnit(rng);
    const Vec3 v = RandomUnit(rng);
    const Vec3 n = Uni(rng, 0.1, 10) * RandomUnit(rng);
    double a[3], b[3];
    Shade(L, base, n, v, a);
    Shade(L, base, -n, v, b);
    for (int c = 0; c < 3; ++c)
    {
      // Negation is exact and n is turned to the viewer: the same bits.
      EXPECT_EQ(a[c], b[c]);
    }
  }
  // A zero normal (a degenerate gradient): the ambient term alone.
  Lighting L;
  L.Ambient = 0.3;
  L.Diffuse = 0.6;
  L.Specular = 0.5;
  double out[3];
  Shade(L, base, Vec3(0, 0, 0), Vec3(0, 0, 1), out);
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_EQ(out[c], base[c] * 0.3);
  }
}

//------------------------------------------------------------------------------
// Edges
//------------------------------------------------------------------------------
TEST(SurfaceHit, EdgeCoverageRamp)
{
  // clamp(0.5 w + 0.5 - d, 0, 1): full inside the line, a one-pixel ramp at
  // its border, zero beyond (dyadic inputs: exact values).
  EXPECT_EQ(EdgeCoverage(0, 1), 1.0);
  EXPECT_EQ(EdgeCoverage(0.25, 1), 0.75);
  EXPECT_EQ(EdgeCoverage(0.5, 1), 0.5);
  EXPECT_EQ(EdgeCoverage(1, 1), 0.0);
  EXPECT_EQ(EdgeCoverage(5, 1), 0.0);
  EXPECT_EQ(EdgeCoverage(0.5, 2), 1.0);
  EXPECT_EQ(EdgeCoverage(1.25, 2), 0.25);
  EXPECT_EQ(EdgeCoverage(1.5, 2), 0.0);
  EXPECT_EQ(EdgeCoverage(2.75, 6), 0.75);
  EXPECT_EQ(EdgeCoverage(0, 0.5), 0.75); // thinner than a pixel: never full
  EXPECT_EQ(EdgeCoverage(std::numeric_limits<double>::infinity(), 4), 0.0);
  // Monotone: falls with the distance, grows with the width.
  for (double w : { 0.5, 1.0, 2.0, 3.5 })
  {
    double last = 2;
    for (double d = 0; d < w + 2; d += 1.0 / 16)
    {
      const double c = EdgeCoverage(d, w);
      EXPECT_LE(c, last);
      EXPECT_GE(EdgeCoverage(d, w + 0.5), c);
      EXPECT_EQ(c, std::min(1.0, std::max(0.0, 0.5 * w + 0.5 - d)));
      last = c;
    }
  }
}

/// One straight tetrahedron (corners given), for the flat-face distances.
std::unique_ptr<Scene> OneTet(const std::vector<Vec3>& corners)
{
  auto s = std::make_unique<Scene>();
  s->Name = "one straight tet";
  const TetArrays arr = MakeTets(corners, { { 0, 1, 2, 3 } }, [](int, int) { return Vec3(); });
  s->Build(arr.Input());
  return s;
}

/// Parallel rays of a camera with unit image axes ex, ey (orthogonal to d)
/// and square pixels of size `pixel`: the ray through world point x and its
/// neighbours one pixel to the right and above, all starting 4 units before x.
struct ParallelPixel
{
  Ray R, X, Y;
};

ParallelPixel PixelAt(
  const Scene& sc, const Vec3& x, const Vec3& d, const Vec3& ex, const Vec3& ey, double pixel)
{
  ParallelPixel p;
  p.R.Origin = x - 4.0 * d - sc.M.Origin;
  p.R.Direction = d;
  p.X = p.R;
  p.X.Origin += pixel * ex;
  p.Y = p.R;
  p.Y.Origin += pixel * ey;
  return p;
}

/// Distance in the image plane (axes ex, ey) from x to the line through a
/// and b, in pixels.
double ImageDistance(
  const Vec3& x, const Vec3& a, const Vec3& b, const Vec3& ex, const Vec3& ey, double pixel)
{
  const double px = Dot(x - a, ex), py = Dot(x - a, ey);
  const double qx = Dot(b - a, ex), qy = Dot(b - a, ey);
  return std::fabs(px * qy - py * qx) / std::hypot(qx, qy) / pixel;
}

TEST(SurfaceHit, EdgeDistanceOnAFlatFaceIsTheClosedForm)
{
  // The face z = 0 of the tet (0,0,0), (1,0,0), (0,1,0), (0,0,1), seen from
  // below along +z with pixels of 1/64: at barycentric (m0, m1, m2) the point
  // is (m1, m2, 0), at distances m1 (edge x = 0), m2 (edge y = 0) and
  // m0 / sqrt(2) (edge x + y = 1) from the edge lines.
  const std::vector<Vec3> c = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  const auto sc = OneTet(c);
  ASSERT_TRUE(sc->Report.Ok);
  const double pixel = 1.0 / 64;
  Rng rng(14);
  int checked = 0;
  for (int k = 0; k < 500; ++k)
  {
    double m1 = Uni(rng, 0, 1), m2 = Uni(rng, 0, 1);
    if (m1 + m2 > 1)
    {
      m1 = 1 - m1;
      m2 = 1 - m2;
    }
    if (k < 3)
    {
      // Pinned: on the edge x + y = 1 (the other two border faces seen
      // edge-on), a quarter pixel from the edge y = 0, the centroid.
      const double pin[3][2] = { { 0.25, 0.75 }, { 0.5, 1.0 / 256 }, { 1.0 / 3, 1.0 / 3 } };
      m1 = pin[k][0];
      m2 = pin[k][1];
    }
    const double m0 = 1 - m1 - m2;
    const Vec3 x(m1, m2, 0);
    const ParallelPixel p = PixelAt(*sc, x, Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), pixel);
    const SurfaceHit h = FirstSurfaceHit(sc->S, sc->Masks, p.R);
    ASSERT_TRUE(h.Hit());
    const double d = EdgeDistanceInPixels(sc->M, h, p.R, p.X, p.Y);
    const double expect = std::min(std::min(m1, m2), m0 / std::sqrt(2.0)) / pixel;
    // The hit's weights are exact to ~1e-16 and the ray differentials are
    // exact on a flat face: far inside 1e-9 pixels.
    EXPECT_NEAR(d, expect, 1e-9) << "m = (" << m0 << ", " << m1 << ", " << m2 << ")";
    ++checked;
  }
  EXPECT_EQ(checked, 500);
}

TEST(SurfaceHit, EdgeDistanceUnderAnObliqueParallelView)
{
  // The slanted face (1,0,0), (0,1,0), (0,0,1) seen along a direction that
  // is not its normal, on a tet scaled and moved away from the origin: the
  // distance in pixels is the one in the image plane, the edges projected.
  const Vec3 shift(-2.5, 7.0, 1.25);
  const double scale = 0.3;
  std::vector<Vec3> c = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  for (Vec3& p : c)
  {
    p = shift + scale * p;
  }
  const auto sc = OneTet(c);
  ASSERT_TRUE(sc->Report.Ok);
  Rng rng(15);
  int checked = 0;
  for (int view = 0; view < 20; ++view)
  {
    // Directions that enter through the slanted face (d . (1,1,1) < 0).
    Vec3 d;
    do
    {
      d = RandomUnit(rng);
    } while (Dot(d, Vec3(1, 1, 1)) > -0.5);
    const Vec3 ex = Normalized(Cross(d, RandomUnit(rng)));
    const Vec3 ey = Cross(d, ex);
    const double pixel = Uni(rng, 1e-3, 2e-2);
    for (int k = 0; k < 50; ++k)
    {
      double m[3] = { Uni(rng, 0, 1), Uni(rng, 0, 1), 0 };
      if (m[0] + m[1] > 1)
      {
        m[0] = 1 - m[0];
        m[1] = 1 - m[1];
      }
      m[2] = 1 - m[0] - m[1];
      const Vec3 x = m[0] * c[1] + m[1] * c[2] + m[2] * c[3];
      const ParallelPixel p = PixelAt(*sc, x, d, ex, ey, pixel);
      const SurfaceHit h = FirstSurfaceHit(sc->S, sc->Masks, p.R);
      ASSERT_TRUE(h.Hit());
      ASSERT_LT(Norm(sc->M.Origin + p.R.Origin + h.S * d - x), 1e-12) << "not the slanted face";
      const double expect = std::min(ImageDistance(x, c[1], c[2], ex, ey, pixel),
        std::min(ImageDistance(x, c[2], c[3], ex, ey, pixel),
          ImageDistance(x, c[3], c[1], ex, ey, pixel)));
      const double d0 = EdgeDistanceInPixels(sc->M, h, p.R, p.X, p.Y);
      // Distances up to ~400 pixels, computed from weights exact to ~1e-16
      // through a 2 x 2 solve: 1e-9 pixels with a wide margin.
      EXPECT_NEAR(d0, expect, 1e-9) << "view " << view;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 1000);
}

TEST(SurfaceHit, EdgeDistanceIsZeroOnCurvedEdges)
{
  // Perspective rays from one eye through points on the curved edges of the
  // bulging tet: the hit's smallest weight is round-off, so the distance is
  // far below a pixel (exact at the edge, the header says).
  const auto sc = BulgingTet();
  ASSERT_TRUE(sc->Report.Ok);
  const Vec3 eye = sc->M.Origin + Vec3(0.3, -0.4, 3.0);
  int n = 0;
  for (int64_t f = 0; f < sc->M.NumFaces(); ++f)
  {
    const BezierTri patch = sc->M.FacePatch(f);
    for (double s : { 0.125, 0.5, 0.75 })
    {
      const double st[3][2] = { { s, 0 }, { 1 - s, s }, { 0, s } };
      for (const auto& q : st)
      {
        const Vec3 x = sc->M.Origin + PatchPoint(patch, q[0], q[1]);
        Ray r;
        r.Origin = eye - sc->M.Origin;
        r.Direction = Normalized(x - eye);
        const SurfaceHit h = FirstSurfaceHit(sc->S, sc->Masks, r);
        ASSERT_TRUE(h.Hit());
        if (std::fabs(h.S - Norm(x - eye)) > 1e-12)
        {
          continue; // another face is in front of this edge point
        }
        // The pixel's neighbours: rays turned by 1/500 radian.
        const Vec3 ax = Normalized(Cross(r.Direction, Vec3(0, 1, 0)));
        const Vec3 ay = Cross(ax, r.Direction);
        Ray rx = r, ry = r;
        rx.Direction = Normalized(r.Direction + 2e-3 * ax);
        ry.Direction = Normalized(r.Direction + 2e-3 * ay);
        EXPECT_LE(EdgeDistanceInPixels(sc->M, h, r, rx, ry), 1e-9);
        ++n;
      }
    }
  }
  EXPECT_GT(n, 10) << "too few edge points seen";
}

//------------------------------------------------------------------------------
// TraceSurface
//------------------------------------------------------------------------------
TEST(TraceSurface, ColourEdgesDepthLimitAndMisses)
{
  // Two straight tets; the face z = 0 of element 0 seen from below along +z.
  const auto sc = StraightTwoTets();
  ASSERT_TRUE(sc->Report.Ok);
  // The field f = world x + 2 world y (linear: its Bezier coefficients are
  // its values at the control points) through a colour ramp over [0, 4].
  std::vector<double> field;
  for (int64_t e = 0; e < sc->M.NumElements(); ++e)
  {
    const BezierTet t = sc->M.Element(e);
    for (const Vec3& p : t.P)
    {
      const Vec3 w = sc->M.Origin + p;
      field.push_back(w.x + 2 * w.y);
    }
  }
  const TransferFunction tf =
    cqtest::SimpleTF({ 0, 4 }, { 1, 1 }, 1, { 0, 4 }, { 0, 1 }, { 1, 0 }, { 0.5, 0.5 });
  SurfaceInputs in;
  in.Scene = &sc->S;
  in.Boundary = &sc->Masks;
  in.Color[0] = 0.25;
  in.Color[1] = 0.5;
  in.Color[2] = 0.75;
  in.Light.Ambient = 0.125;
  in.Light.Diffuse = 0.75;
  in.Light.Specular = 0;
  in.Light.ToLight = Vec3(0, 0, -1); // the headlight of a view along +z
  const double pixel = 1.0 / 128;
  auto pixelAt = [&](double x, double y, double len)
  {
    ParallelPixel p =
      PixelAt(*sc, Vec3(x, y, 0), Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), pixel);
    p.R.Direction = len * p.R.Direction; // S in units of |d|, FirstHit a distance
    p.X.Direction = p.R.Direction;
    p.Y.Direction = p.R.Direction;
    return p;
  };
  // One colour: Lambert at n = -z, l = -z; FirstHit the distance 4.
  {
    const ParallelPixel p = pixelAt(0.25, 0.5, 2.5);
    const RayResult r = TraceSurface(in, p.R, p.X, p.Y);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_EQ(r.RGBA[c], in.Color[c] * 0.875);
    }
    EXPECT_EQ(r.RGBA[3], 1.0);
    EXPECT_NEAR(r.FirstHit, 4.0, 1e-15);
    // Beyond the depth limit (4 units = s 1.6): empty.
    const RayResult cut = TraceSurface(in, p.R, p.X, p.Y, 1.5);
    for (double v : cut.RGBA)
    {
      EXPECT_EQ(v, 0.0);
    }
    EXPECT_EQ(cut.FirstHit, -1.0);
  }
  // Coloured by the field: at (0.25, 0.5) f = 1.25, the ramp gives
  // (0.3125, 0.6875, 0.5), shaded by 0.875.
  in.Field = field.data();
  in.Transfer = &tf;
  {
    const ParallelPixel p = pixelAt(0.25, 0.5, 1);
    const RayResult r = TraceSurface(in, p.R, p.X, p.Y);
    const double expect[3] = { 0.3125, 0.6875, 0.5 };
    for (int c = 0; c < 3; ++c)
    {
      // The field at the hit to round-off (a few 1e-16), the ramp's slope 1/4.
      EXPECT_NEAR(r.RGBA[c], expect[c] * 0.875, 1e-15);
    }
  }
  // Edges of width 3 pixels in (1, 0, 0) near the edge x + y = 1 (the face's
  // other edges border faces seen edge-on): on it and 1 pixel in full
  // (3/2 + 1/2 - 1 = 1), 1.5 pixels in half, 1.75 a quarter, 2 nothing.
  in.Edges = true;
  in.EdgeWidth = 3;
  in.EdgeColor[0] = 1;
  in.EdgeColor[1] = 0;
  in.EdgeColor[2] = 0;
  in.Field = nullptr;
  in.Transfer = nullptr;
  const double shaded[3] = { 0.25 * 0.875, 0.5 * 0.875, 0.75 * 0.875 };
  const std::array<std::array<double, 2>, 5> cover = { { { 0, 1 }, { 1, 1 }, { 1.5, 0.5 },
    { 1.75, 0.25 }, { 2, 0 } } };
  for (const auto& dc : cover)
  {
    const double back = dc[0] * pixel / std::sqrt(2.0);
    const ParallelPixel p = pixelAt(0.5 - back, 0.5 - back, 1);
    const RayResult r = TraceSurface(in, p.R, p.X, p.Y);
    for (int c = 0; c < 3; ++c)
    {
      // Distances exact to ~1e-13 pixels on a flat face.
      EXPECT_NEAR(r.RGBA[c], shaded[c] + dc[1] * (in.EdgeColor[c] - shaded[c]), 1e-12)
        << dc[0] << " pixels from the edge";
    }
  }
  // A miss: all zero, FirstHit -1.
  const ParallelPixel miss = pixelAt(2, 2, 1);
  const RayResult r = TraceSurface(in, miss.R, miss.X, miss.Y);
  for (double v : r.RGBA)
  {
    EXPECT_EQ(v, 0.0);
  }
  EXPECT_EQ(r.FirstHit, -1.0);
}

} // namespace
