// SPDX-License-Identifier: BSD-3-Clause
// cqIsoSurface.h's IsoCrossings: the crossings of sorted levels along one
// segment piece, given the piece (from the kernel's own face hits,
// CollectHits + BuildSegments) and its field polynomial (FieldAlongSegment on
// curved elements, the exact quadratic through three exact values on affine
// ones). Checked against an independent dense scan of the exact field
// (Newton inversion, cq::Invert, from the previous sample) with golden-section
// refinement of its extrema and bisection of every sign change: each crossing
// must lie on the piece and on its level, come in ray order, and match the
// scan in number and position, also for levels just below and above an
// extremum of the field along the ray. Pinned literals: a sphere on an affine
// element (closed form), a curved element, a level lying on a shared face.
#include "cqBasis.h"
#include "cqBernstein.h"
#include "cqFieldAlongSegment.h"
#include "cqInvert.h"
#include "cqIsoSurface.h"
#include "cqJacobian.h"
#include "cqMesh.h"
#include "cqSegments.h"
#include "cqTraceScene.h"
#include "cqTwoTets.h"
#include "cqTypes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace
{
using namespace cq;

//------------------------------------------------------------------------------
// A kernel mesh and its field
//------------------------------------------------------------------------------
struct KernelMesh
{
  Mesh M;
  MeshReport Report;
  TraceScene Scene;
  std::vector<double> Coeffs; ///< 10 Bezier coefficients per element
  double Range = 1;           ///< max - min of the nodal values (the filter's field scale)
  bool Ok = false;

  /// in: the arrays; nodal: one value per input point.
  KernelMesh(const MeshInput& in, const std::vector<double>& nodal)
  {
    this->Report = BuildMesh(in, MeshOptions(), this->M);
    if (!this->Report.Ok || !BuildTraceScene(this->M, this->Scene))
    {
      return;
    }
    std::string err;
    if (!BuildBezierField(this->M, nodal.data(), false, this->Coeffs, err))
    {
      return;
    }
    const auto mm = std::minmax_element(nodal.begin(), nodal.end());
    this->Range = *mm.second - *mm.first;
    this->Ok = this->Range > 0;
  }
  const double* C(int32_t e) const { return this->Coeffs.data() + 10 * static_cast<int64_t>(e); }
  /// The segments of a ray in the mesh-local frame, as TraceRay builds them.
  std::vector<RaySegment> Segments(const Ray& local) const
  {
    std::vector<RayHit> hits;
    CollectHits(this->Scene, local, 1e300, false, hits);
    std::vector<RaySegment> segs;
    BuildSegments(this->M, local, hits, 1e-10 * this->Scene.Size / Norm(local.Direction), segs);
    return segs;
  }
};

/// One quadratic tetrahedron from 10 literal nodes (VTK order) and values.
struct OneTet
{
  double Xyz[30];
  int64_t Conn[10] = { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9 };
  CellKind Kind = CellKind::QuadraticTet;
  int64_t Offsets[2] = { 0, 10 };

  explicit OneTet(const Vec3 nodes[10])
  {
    for (int k = 0; k < 10; ++k)
    {
      for (int a = 0; a < 3; ++a)
      {
        this->Xyz[3 * k + a] = nodes[k][a];
      }
    }
  }
  MeshInput Input() const
  {
    MeshInput in;
    in.Points = this->Xyz;
    in.NumPoints = 10;
    in.CellKinds = &this->Kind;
    in.NumCells = 1;
    in.Offsets = this->Offsets;
    in.Connectivity = this->Conn;
    return in;
  }
};

/// The nodes of the straight element on four corners (edge nodes at midpoints).
void StraightNodes(const Vec3 corners[4], Vec3 nodes[10])
{
  for (int k = 0; k < 4; ++k)
  {
    nodes[k] = corners[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    nodes[4 + e] = 0.5 * (corners[kTetEdge[e][0]] + corners[kTetEdge[e][1]]);
  }
}

//------------------------------------------------------------------------------
// The exact field along a ray, and the independent crossing scan
//------------------------------------------------------------------------------

/// The element's own interpolant at the ray point s, by Newton inversion
/// (cq::Invert, the robust damped path; IsoCrossings polishes with InvertNear
/// and falls back to LocateInElement) from `guess`, which is updated.
bool ExactAt(const KernelMesh& k, int32_t e, const Ray& r, double s, Vec3& guess, double& f)
{
  const BezierTet tet = k.M.Element(e);
  const InverseResult inv = Invert(tet, r.Origin + s * r.Direction, &guess);
  if (inv.Status == InverseStatus::Failed)
  {
    return false;
  }
  guess = inv.Uvw;
  f = EvalScalar(k.C(e), inv.Uvw);
  return std::isfinite(f);
}

struct RefCrossing
{
  double S;
  double Value;
};

/// A point of the scan: ray parameter, exact value, parameters there.
struct Knot
{
  double S, F;
  Vec3 Uvw;
};

/// The extremum of the exact field in [a, b] around knot m by golden-section
/// search: f is unimodal there (the scan saw m above or below both sample
/// neighbours). 80 steps shrink the bracket by 0.618^80 ~ 2e-17, beyond what
/// comparisons of doubles can resolve; the value is what matters, and it is
/// met to round-off.
Knot RefineExtremum(const KernelMesh& k, int32_t e, const Ray& r, const Knot& a, const Knot& m,
  const Knot& b, bool max)
{
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double lo = a.S, hi = b.S;
  Knot best = m;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  Vec3 u1 = m.Uvw, u2 = m.Uvw;
  double f1, f2;
  if (!ExactAt(k, e, r, x1, u1, f1) || !ExactAt(k, e, r, x2, u2, f2))
  {
    return best;
  }
  for (int it = 0; it < 80 && hi - lo > 0; ++it)
  {
    const bool left = max ? f1 > f2 : f1 < f2;
    if (left)
    {
      hi = x2;
      x2 = x1;
      f2 = f1;
      u2 = u1;
      x1 = hi - g * (hi - lo);
      if (!ExactAt(k, e, r, x1, u1, f1))
      {
        break;
      }
    }
    else
    {
      lo = x1;
      x1 = x2;
      f1 = f2;
      u1 = u2;
      x2 = lo + g * (hi - lo);
      if (!ExactAt(k, e, r, x2, u2, f2))
      {
        break;
      }
    }
    if (max ? f1 > best.F : f1 < best.F)
    {
      best = Knot{ x1, f1, u1 };
    }
    if (max ? f2 > best.F : f2 < best.F)
    {
      best = Knot{ x2, f2, u2 };
    }
  }
  return best;
}

/// The independent reference along one piece: the exact field at n + 1
/// equally spaced points, every interior local extremum of the samples
/// refined (so a level the field only just reaches is seen at its peak),
/// then bisection of every bracket where f - c changes sign, to 1e-15 of
/// the element size or until the midpoint no longer moves.
struct Extremum
{
  Knot K;
  bool Max;
};

struct Scan
{
  std::vector<Knot> Knots; ///< samples and refined extrema, by S
  std::vector<Extremum> Extrema;
  bool Ok = false;
};

Scan ScanPiece(const KernelMesh& k, const Ray& r, const RaySegment& piece, int n = 256)
{
  Scan sc;
  const int32_t e = piece.Element;
  std::vector<Knot> samples;
  Vec3 u = piece.Uvw0;
  for (int i = 0; i <= n; ++i)
  {
    const double s = piece.S0 + (piece.S1 - piece.S0) * i / n;
    double f;
    if (!ExactAt(k, e, r, i == n ? piece.S1 : s, u, f))
    {
      return sc;
    }
    samples.push_back(Knot{ i == n ? piece.S1 : s, f, u });
  }
  for (int i = 0; i <= n; ++i)
  {
    sc.Knots.push_back(samples[i]);
    if (i == 0 || i == n)
    {
      continue;
    }
    const double fl = samples[i - 1].F, fm = samples[i].F, fr = samples[i + 1].F;
    const bool isMax = fm >= fl && fm >= fr && (fm > fl || fm > fr);
    const bool isMin = fm <= fl && fm <= fr && (fm < fl || fm < fr);
    if (isMax || isMin)
    {
      const Knot x = RefineExtremum(k, e, r, samples[i - 1], samples[i], samples[i + 1], isMax);
      sc.Extrema.push_back(Extremum{ x, isMax });
      sc.Knots.push_back(x);
    }
  }
  std::sort(
    sc.Knots.begin(), sc.Knots.end(), [](const Knot& a, const Knot& b) { return a.S < b.S; });
  sc.Ok = true;
  return sc;
}

std::vector<RefCrossing> ScanCrossings(const KernelMesh& k, const Ray& r, const RaySegment& piece,
  const Scan& sc, const std::vector<double>& levels)
{
  std::vector<RefCrossing> out;
  const double size = ElementSize(k.M.Element(piece.Element));
  for (size_t i = 0; i + 1 < sc.Knots.size(); ++i)
  {
    const Knot& a = sc.Knots[i];
    const Knot& b = sc.Knots[i + 1];
    std::vector<RefCrossing> here;
    for (double c : levels)
    {
      if (!((a.F - c) * (b.F - c) < 0))
      {
        continue;
      }
      double lo = a.S, hi = b.S;
      Vec3 u = a.Uvw;
      while (hi - lo > 1e-15 * size)
      {
        const double mid = 0.5 * (lo + hi);
        if (!(mid > lo && mid < hi))
        {
          break;
        }
        double f;
        if (!ExactAt(k, piece.Element, r, mid, u, f))
        {
          break;
        }
        ((f - c) * (a.F - c) > 0 ? lo : hi) = mid;
      }
      here.push_back(RefCrossing{ 0.5 * (lo + hi), c });
    }
    std::sort(here.begin(), here.end(),
      [](const RefCrossing& x, const RefCrossing& y) { return x.S < y.S; });
    out.insert(out.end(), here.begin(), here.end());
  }
  return out;
}

/// The piece's field polynomial: on an affine element the exact quadratic
/// through the exact values at t = 0, 1/2, 1 (the field is quadratic in the
/// parameters, which are affine along the ray), else FieldAlongSegment's
/// (exact method) to the iso render's tolerance.
bool PiecePoly(
  const KernelMesh& k, const Ray& r, const RaySegment& piece, double fitTol, BernsteinPoly& poly)
{
  if (k.M.IsLinearEdge(piece.Element))
  {
    double f[3];
    Vec3 u = piece.Uvw0;
    for (int i = 0; i < 3; ++i)
    {
      const double s = piece.S0 + 0.5 * i * (piece.S1 - piece.S0);
      if (!ExactAt(k, piece.Element, r, s, u, f[i]))
      {
        return false;
      }
    }
    poly = FromQuadraticSamples(f[0], f[1], f[2]);
    return true;
  }
  TraceStats stats;
  return FieldAlongSegment(k.M, k.Coeffs.data(), r, piece, TraceMethod::Exact, fitTol, nullptr,
           poly, stats) == FieldFit::Fitted;
}

//------------------------------------------------------------------------------
// The checks
//------------------------------------------------------------------------------
struct CheckStats
{
  int LevelSets = 0, Levels = 0, Crossings = 0;
  double WorstPosition = 0; ///< |S - S_ref| / element size
  double WorstResidual = 0; ///< |f(x(S)) - c| / field range
  double WorstGradient = 0; ///< |grad - central differences| / (range / size)
};

/// The crossing tolerances, all relative to the element size L or the field
/// range F:
/// - position against the scan, 1e-10 L: both sides resolve their roots to
///   ~1e-13 L or better (the kernel's Newton stops on a step below 1e-12 L
///   and converges quadratically; the scan bisects to 1e-15 L), and near an
///   extremum, where the slope is small, a value error of 1e-16 F moves a
///   root by 1e-16 F / |f'|; the test levels stay far enough from the peaks
///   (1e-9 F below, a root 4e-5 L away) for that to be ~1e-12 L;
/// - residual, 1e-11 F: the 1e-12 L step times the largest slopes here
///   (~3 F / L), plus the round-off of the inversion (~1e-15 F);
/// - gradient, 1e-6 F / L against central differences of the exact field in
///   x with h = 1e-5 L: truncation h^2 |f'''| / 6, ~1e-10 on mildly curved
///   elements and up to ~1e-7 on the 15 % ones (measured 1.3e-7: f''' grows
///   with the curvature), round-off 1e-16 / h ~ 1e-11.
constexpr double kPositionTol = 1e-10;
constexpr double kResidualTol = 1e-11;
constexpr double kGradientTol = 1e-6;

/// IsoCrossings on one piece against the scan, for one set of ascending levels.
void CheckPiece(const KernelMesh& k, const Ray& r, const RaySegment& piece,
  const BernsteinPoly& poly, const Scan& sc, const std::vector<double>& levels,
  const std::string& what, CheckStats& st)
{
  SCOPED_TRACE(what);
  const BezierTet tet = k.M.Element(piece.Element);
  const double L = ElementSize(tet);
  const double fitTol = kIsoFitTolerance * k.Range;
  const double sTol = 1e-12 * L;
  IsoCrossing out[64];
  const int n = IsoCrossings(k.M, k.C(piece.Element), r, piece, poly, fitTol, levels.data(),
    static_cast<int>(levels.size()), sTol, out, 64);
  const std::vector<RefCrossing> ref = ScanCrossings(k, r, piece, sc, levels);
  ++st.LevelSets;
  st.Levels += static_cast<int>(levels.size());
  st.Crossings += n;
  ASSERT_EQ(n, static_cast<int>(ref.size())) << "crossings, kernel vs scan";
  for (int q = 0; q < n; ++q)
  {
    const IsoCrossing& x = out[q];
    // (a) on the piece and on its level.
    EXPECT_GE(x.S, piece.S0) << "crossing " << q;
    EXPECT_LE(x.S, piece.S1) << "crossing " << q;
    EXPECT_EQ(x.Value, ref[q].Value) << "crossing " << q << ": another level";
    Vec3 u = piece.Uvw0;
    double f;
    ASSERT_TRUE(ExactAt(k, piece.Element, r, x.S, u, f));
    const double res = std::fabs(f - x.Value) / k.Range;
    st.WorstResidual = std::max(st.WorstResidual, res);
    EXPECT_LE(res, kResidualTol) << "crossing " << q << " at S " << x.S;
    // (b) in ray order.
    if (q > 0)
    {
      EXPECT_LE(out[q - 1].S, x.S) << "crossings " << q - 1 << ", " << q << " out of order";
    }
    // (c) where the scan has it.
    const double dpos = std::fabs(x.S - ref[q].S) / L;
    st.WorstPosition = std::max(st.WorstPosition, dpos);
    EXPECT_LE(dpos, kPositionTol) << "crossing " << q << ": S " << x.S << " vs " << ref[q].S;
    // The gradient against central differences of the exact field in x (the
    // element's polynomial extension: fine just outside it too).
    const Vec3 p = r.Origin + x.S * r.Direction;
    const double h = 1e-5 * L;
    Vec3 g;
    for (int a = 0; a < 3; ++a)
    {
      Vec3 d;
      d[a] = h;
      Vec3 up = u, um = u;
      const InverseResult ip = Invert(tet, p + d, &up);
      const InverseResult im = Invert(tet, p - d, &um);
      ASSERT_NE(ip.Status, InverseStatus::Failed);
      ASSERT_NE(im.Status, InverseStatus::Failed);
      g[a] =
        (EvalScalar(k.C(piece.Element), ip.Uvw) - EvalScalar(k.C(piece.Element), im.Uvw)) / (2 * h);
    }
    const double dg = Norm(x.Gradient - g) / (k.Range / L);
    st.WorstGradient = std::max(st.WorstGradient, dg);
    EXPECT_LE(dg, kGradientTol) << "crossing " << q;
  }
}

//------------------------------------------------------------------------------
// Seeded elements, fields and rays
//------------------------------------------------------------------------------
double Uniform(std::mt19937_64& rng, double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Vec3 InBall(std::mt19937_64& rng)
{
  for (;;)
  {
    const Vec3 v(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    if (Dot(v, v) <= 1)
    {
      return v;
    }
  }
}

/// The unit tetrahedron with its corners jittered by up to 0.15, scaled by
/// 2 and moved, every edge node moved by up to `perturb` x its edge length
/// (0: straight, an affine element); a random nodal field in [0, 1], so a
/// random quadratic in the parameters (and in x on an affine element). Only
/// elements the intake accepts (proven valid) are returned.
struct RandomElement
{
  std::vector<Vec3> Nodes;
  std::vector<double> Values;
};

RandomElement MakeRandomElement(std::mt19937_64& rng, double perturb)
{
  const Vec3 ref[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  RandomElement el;
  Vec3 corners[4], nodes[10];
  for (int k = 0; k < 4; ++k)
  {
    corners[k] = 2.0 * (ref[k] + 0.15 * InBall(rng)) + Vec3(0.5, -1, 3);
  }
  StraightNodes(corners, nodes);
  for (int e = 0; e < 6 && perturb > 0; ++e)
  {
    nodes[4 + e] +=
      (perturb * Norm(corners[kTetEdge[e][1]] - corners[kTetEdge[e][0]])) * InBall(rng);
  }
  el.Nodes.assign(nodes, nodes + 10);
  for (int k = 0; k < 10; ++k)
  {
    el.Values.push_back(Uniform(rng, 0, 1));
  }
  return el;
}

/// Seeded elements x rays x level sets, all pieces checked.
CheckStats RunSeeded(uint64_t seed, double perturb, int elements, int raysPerElement)
{
  std::mt19937_64 rng(seed);
  CheckStats st;
  int built = 0, pieces = 0, nearPairs = 0, notFitted = 0;
  for (int el = 0; el < elements; ++el)
  {
    const RandomElement re = MakeRandomElement(rng, perturb);
    const OneTet one(re.Nodes.data());
    const KernelMesh k(one.Input(), re.Values);
    if (!k.Ok)
    {
      continue; // not valid (folded by the perturbation): drawn again next time
    }
    ++built;
    EXPECT_EQ(k.M.IsLinearEdge(0), perturb == 0);
    const BezierTet tet = k.M.Element(0);
    const double L = ElementSize(tet);
    for (int ray = 0; ray < raysPerElement; ++ray)
    {
      // Through a random interior point, from outside.
      double l[4], sum = 0;
      for (double& w : l)
      {
        w = 0.05 + Uniform(rng, 0, 1);
        sum += w;
      }
      const Vec3 p = EvalPosition(tet, Vec3(l[1] / sum, l[2] / sum, l[3] / sum));
      const Vec3 d = Normalized(InBall(rng));
      const Ray r{ p - (2 * L) * d, d };
      for (const RaySegment& piece : k.Segments(r))
      {
        if (!(piece.S1 - piece.S0 > 1e-3 * L))
        {
          continue; // a corner cut: too short to hold anything but grazes
        }
        ++pieces;
        const double fitTol = kIsoFitTolerance * k.Range;
        BernsteinPoly poly;
        if (!PiecePoly(k, r, piece, fitTol, poly))
        {
          ++notFitted;
          continue;
        }
        const Scan sc = ScanPiece(k, r, piece);
        EXPECT_TRUE(sc.Ok) << "the scan's inversion failed";
        if (!sc.Ok)
        {
          continue;
        }
        double fmin = sc.Knots[0].F, fmax = fmin;
        for (const Knot& kn : sc.Knots)
        {
          fmin = std::min(fmin, kn.F);
          fmax = std::max(fmax, kn.F);
        }
        char what[160];
        std::snprintf(what, sizeof(what), "seed %llu element %d ray %d",
          static_cast<unsigned long long>(seed), el, ray);
        // Random levels: three over the field along the piece (crossed), one
        // over the element's nodal range (often missing it).
        std::vector<double> levels;
        for (int q = 0; q < 3; ++q)
        {
          levels.push_back(Uniform(rng, fmin, fmax));
        }
        levels.push_back(Uniform(rng, 0, 1));
        std::sort(levels.begin(), levels.end());
        levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
        CheckPiece(k, r, piece, poly, sc, levels, what, st);
        // Levels that only touch the field near an interior extremum: 1e-9
        // of the range inside the peak (two crossings ~4e-5 L from it; the
        // kernel decides on the exact field at the polynomial's extremum) or
        // beyond it (none), and 1e-4 inside (well resolved by the polynomial).
        for (const Extremum& x : sc.Extrema)
        {
          const double t = (x.K.S - piece.S0) / (piece.S1 - piece.S0);
          if (t < 0.05 || t > 0.95)
          {
            continue;
          }
          const double inward = x.Max ? -1 : 1;
          for (double tiny : { 1e-9, 1e-4, -1e-9 })
          {
            const std::vector<double> one = { x.K.F + inward * tiny * k.Range };
            CheckPiece(k, r, piece, poly, sc, one,
              std::string(what) + " near extremum, offset " + std::to_string(tiny), st);
            ++nearPairs;
          }
        }
      }
    }
  }
  std::printf("[ iso ] seed %llu perturb %.2f: %d elements, %d pieces (%d not fitted), %d level "
              "sets (%d near extrema), %d crossings; worst position %.2e L, residual %.2e F, "
              "gradient %.2e F/L\n",
    static_cast<unsigned long long>(seed), perturb, built, pieces, notFitted, st.LevelSets,
    nearPairs, st.Crossings, st.WorstPosition, st.WorstResidual, st.WorstGradient);
  EXPECT_GT(built, elements / 2) << "too few valid elements: the test shows little";
  EXPECT_GT(nearPairs, 20) << "too few interior extrema: the touch cases are not exercised";
  EXPECT_LE(notFitted, pieces / 50) << "many pieces without a fit";
  return st;
}

//------------------------------------------------------------------------------
// Seeded properties
//------------------------------------------------------------------------------
TEST(IsoCrossings, AffineElementsMatchTheScan)
{
  const CheckStats st = RunSeeded(0x150a0001, 0.0, 120, 4);
  EXPECT_GT(st.Crossings, 800);
}

TEST(IsoCrossings, CurvedElementsMatchTheScan)
{
  for (double perturb : { 0.05, 0.15 })
  {
    const CheckStats st =
      RunSeeded(0x150a0002 + static_cast<uint64_t>(100 * perturb), perturb, 120, 4);
    EXPECT_GT(st.Crossings, 800);
  }
}

//------------------------------------------------------------------------------
// Pinned regressions
//------------------------------------------------------------------------------

// An affine element with the nodal field f = |x - p|^2, exact in x: the
// crossings are the ray's intersections with the spheres about p, in closed
// form, those inside the element's chord.
TEST(IsoCrossings, AffineSphereClosedForm)
{
  const Vec3 corners[4] = { Vec3(0.1, 0.2, -0.3), Vec3(1.9, 0.1, 0.0), Vec3(0.2, 1.7, 0.3),
    Vec3(0.0, -0.2, 1.8) };
  const Vec3 p(0.5, 0.45, 0.4);
  Vec3 nodes[10];
  StraightNodes(corners, nodes);
  std::vector<double> values;
  for (const Vec3& x : nodes)
  {
    values.push_back(Dot(x - p, x - p));
  }
  const OneTet one(nodes);
  const KernelMesh k(one.Input(), values);
  ASSERT_TRUE(k.Ok) << k.Report.Error;
  const Vec3 world0(-1.0, 0.3, 0.35);
  const Vec3 d = Normalized(Vec3(1.0, 0.12, 0.05));
  const Ray r{ world0 - k.M.Origin, d };
  const std::vector<double> levels = { 0.01, 0.04, 0.09, 0.16 };
  const std::vector<RaySegment> segs = k.Segments(r);
  ASSERT_EQ(segs.size(), 1u);
  const RaySegment& piece = segs[0];
  BernsteinPoly poly;
  ASSERT_TRUE(PiecePoly(k, r, piece, kIsoFitTolerance * k.Range, poly));
  IsoCrossing out[16];
  const double L = ElementSize(k.M.Element(0));
  const int n = IsoCrossings(
    k.M, k.C(0), r, piece, poly, kIsoFitTolerance * k.Range, levels.data(), 4, 1e-12 * L, out, 16);
  // |o + s d - p|^2 = c: s = b -+ sqrt(b^2 - |o - p|^2 + c), b = d.(p - o).
  std::vector<RefCrossing> expected;
  const Vec3 op = world0 - p;
  const double b = -Dot(d, op);
  for (double c : levels)
  {
    const double disc = b * b - Dot(op, op) + c;
    if (disc > 0)
    {
      for (double s : { b - std::sqrt(disc), b + std::sqrt(disc) })
      {
        if (s > piece.S0 && s < piece.S1)
        {
          expected.push_back(RefCrossing{ s, c });
        }
      }
    }
  }
  std::sort(expected.begin(), expected.end(),
    [](const RefCrossing& x, const RefCrossing& y) { return x.S < y.S; });
  ASSERT_EQ(expected.size(), 8u) << "the ray should cross all four spheres inside the element";
  ASSERT_EQ(n, 8);
  for (int q = 0; q < n; ++q)
  {
    EXPECT_EQ(out[q].Value, expected[q].Value) << q;
    // 1e-12 L: the kernel's stopping step; the closed form is exact to
    // round-off (b ~ 1.5, sqrt of a well-separated discriminant).
    EXPECT_NEAR(out[q].S, expected[q].S, 1e-12 * L) << q;
    // The gradient 2 (x - p), to round-off of the affine inversion.
    const Vec3 x = world0 + expected[q].S * d;
    EXPECT_LE(Norm(out[q].Gradient - 2.0 * (x - p)), 1e-10) << q;
  }
}

// A curved element (the regular tetrahedron of edge 1 with every edge node
// pushed 0.12 away from the centroid, as vtkCurvedQuadraticPaperSource's
// Figure 7 element, to 4 digits), literal nodal values and ray: the kernel
// against the scan, with the touch levels of its extremum.
TEST(IsoCrossings, CurvedLiteralMatchesTheScan)
{
  const Vec3 nodes[10] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 0.8660, 0),
    Vec3(0.5, 0.2887, 0.8165), Vec3(0.5000, -0.0980, -0.0693), Vec3(0.8349, 0.4820, -0.0693),
    Vec3(0.1651, 0.4820, -0.0693), Vec3(0.1651, 0.0953, 0.4775), Vec3(0.8349, 0.0953, 0.4775),
    Vec3(0.5000, 0.6753, 0.4775) };
  const std::vector<double> values = { 0.1, 0.9, 0.3, 0.6, 0.95, 0.2, 0.8, 0.05, 0.7, 0.4 };
  const OneTet one(nodes);
  const KernelMesh k(one.Input(), values);
  ASSERT_TRUE(k.Ok) << k.Report.Error;
  ASSERT_FALSE(k.M.IsLinearEdge(0));
  const Vec3 d = Normalized(Vec3(0.9, 0.35, 0.2));
  const Ray r{ Vec3(-0.6, 0.05, 0.1) - k.M.Origin, d };
  const std::vector<RaySegment> segs = k.Segments(r);
  ASSERT_EQ(segs.size(), 1u);
  BernsteinPoly poly;
  ASSERT_TRUE(PiecePoly(k, r, segs[0], kIsoFitTolerance * k.Range, poly));
  const Scan sc = ScanPiece(k, r, segs[0]);
  ASSERT_TRUE(sc.Ok);
  CheckStats st;
  CheckPiece(k, r, segs[0], poly, sc, { 0.3, 0.45, 0.6, 0.75 }, "levels", st);
  ASSERT_EQ(sc.Extrema.size(), 1u) << "the pinned ray has one interior extremum";
  const Extremum& x = sc.Extrema[0];
  const double inward = x.Max ? -1 : 1;
  for (double tiny : { 1e-9, 1e-4, -1e-9 })
  {
    CheckPiece(k, r, segs[0], poly, sc, { x.K.F + inward * tiny * k.Range },
      "touch " + std::to_string(tiny), st);
  }
  EXPECT_GE(st.Crossings, 6);
}

// A level the field takes on a whole shared face: the two straight tets of
// cqTwoTets.h share the face x + y + z = 1. With a field that is a linear
// function of the distance to that face, the level of the face is met at the
// end of one piece and the start of the next; a ray from the first tet into
// the second crosses the surface once, at the face, whatever the rounding of
// the two elements' end values: exactly one of the two pieces must have it.
// Three placements: as given (f = x + y + z, level 1, the values on the face
// exact), moved by a rigid motion with the face's nodes given the level
// exactly (0.25), and moved with f the signed distance computed at every node
// (level 0, the face's values zero to round-off).
TEST(IsoCrossings, LevelOnASharedFaceIsCrossedOnce)
{
  const Vec3 n0 = Normalized(Vec3(1, 1, 1));
  // A rotation (unit quaternion's matrix) and a shift.
  const double qw = 0.8, qx = 0.36, qy = -0.48, qz = 0.0;
  const Vec3 rows[3] = { Vec3(1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw),
                           2 * (qx * qz + qy * qw)),
    Vec3(2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)),
    Vec3(2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)) };
  const Vec3 shift(2.3, -1.7, 0.6);
  for (int variant = 0; variant < 3; ++variant)
  {
    SCOPED_TRACE("variant " + std::to_string(variant));
    const auto place = [&](const Vec3& p)
    {
      if (variant == 0)
      {
        return p;
      }
      return Vec3(Dot(rows[0], p), Dot(rows[1], p), Dot(rows[2], p)) + shift;
    };
    const Vec3 n = variant == 0 ? n0 : Vec3(Dot(rows[0], n0), Dot(rows[1], n0), Dot(rows[2], n0));
    const Vec3 onPlane = place(Vec3(1, 0, 0));
    const cqtest::TwoTetArrays arrays = cqtest::MakeTwoTets(place);
    const double level = variant == 0 ? 1.0 : (variant == 1 ? 0.25 : 0.0);
    std::vector<double> values;
    for (size_t i = 0; i < arrays.Nodes.size(); ++i)
    {
      const Vec3& p = arrays.Nodes[i];
      const Vec3 x(arrays.Xyz[3 * i], arrays.Xyz[3 * i + 1], arrays.Xyz[3 * i + 2]);
      const bool onFace = std::fabs(p.x + p.y + p.z - 1) < 1e-12;
      if (variant == 0)
      {
        values.push_back(p.x + p.y + p.z);
      }
      else if (variant == 1)
      {
        values.push_back(onFace ? level : level + Dot(n, x - onPlane));
      }
      else
      {
        values.push_back(Dot(n, x - onPlane));
      }
    }
    const KernelMesh k(arrays.Input(), values);
    ASSERT_TRUE(k.Ok) << k.Report.Error;
    std::mt19937_64 rng(0x150a0003 + variant);
    int wrong = 0;
    for (int trial = 0; trial < 200; ++trial)
    {
      // A point on the shared face, weights >= 0.1, and a direction into
      // the second tet (towards its apex (0.7, 0.7, 0.7)).
      double l[3], sum = 0;
      for (double& w : l)
      {
        w = Uniform(rng, 0.1, 1);
        sum += w;
      }
      const Vec3 onFace = place(
        (l[0] / sum) * Vec3(1, 0, 0) + (l[1] / sum) * Vec3(0, 1, 0) + (l[2] / sum) * Vec3(0, 0, 1));
      const Vec3 d0 = Normalized(Vec3(1, 1, 1) + 0.5 * InBall(rng));
      const Vec3 d = variant == 0 ? d0 : Vec3(Dot(rows[0], d0), Dot(rows[1], d0), Dot(rows[2], d0));
      const Ray r{ onFace - 0.3 * d - k.M.Origin, d };
      int count = 0;
      double sAt = -1;
      for (const RaySegment& piece : k.Segments(r))
      {
        BernsteinPoly poly;
        ASSERT_TRUE(PiecePoly(k, r, piece, kIsoFitTolerance * k.Range, poly));
        IsoCrossing out[4];
        const int nc = IsoCrossings(k.M, k.C(piece.Element), r, piece, poly,
          kIsoFitTolerance * k.Range, &level, 1, 1e-12 * k.Scene.Size, out, 4);
        count += nc;
        if (nc > 0)
        {
          sAt = out[0].S;
        }
      }
      wrong += count != 1;
      EXPECT_EQ(count, 1) << "trial " << trial;
      if (count == 1)
      {
        // At the face: 1e-12 of the mesh, the kernel's stopping step (the
        // level set is the face to round-off).
        EXPECT_NEAR(sAt, 0.3, 1e-12 * k.Scene.Size) << "trial " << trial;
      }
    }
    std::printf("[ iso ] level on a shared face, variant %d: %d of 200 rays crossed it other "
                "than once\n",
      variant, wrong);
  }
}

} // namespace
