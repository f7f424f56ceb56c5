// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer target over the numeric kernel (Filters/Core, no VTK): random
// control points, fields and rays drive ray/patch intersection, inversion,
// polynomial root isolation and the whole per-ray path (mesh intake, face BVH,
// hits, segments, the face walk against them, integration). Each call checks
// the kernel's documented invariants and aborts with a message when one fails,
// so libFuzzer reports it and the replay driver (cqFuzzReplay.cxx, a ctest
// test) fails on it.
//
// Input format (all of it optional: a short input reads zeros):
//   byte 0      mode: 0 patch, 1 inversion, 2 polynomial roots, 3 mesh + ray,
//               4 mesh + ray under random transfer functions and trace settings
//   then        mode parameters, each read as a byte (a choice) or as two bytes
//               mapped to [-1, 1] (Unit), so mutations move values smoothly;
//               ray targets are picked among exact features (vertices, edge
//               midpoints, face points) to reach the coincident cases. Reads
//               are sequenced one by one (never two in one call's arguments,
//               whose order differs between compilers), so an input means the
//               same case to the clang fuzzer and to the replay built by GCC.
// Seeds: Testing/Fuzz/corpus (make_seeds.py says how they were made).
#include "cqBVH.h"
#include "cqElement.h"
#include "cqFaceWalk.h"
#include "cqFlatTriangle.h"
#include "cqIntegrate.h"
#include "cqIntersectPatch.h"
#include "cqMesh.h"
#include "cqPatch.h"
#include "cqPolynomial.h"
#include "cqRayTrace.h"
#include "cqTessellation.h"
#include "cqTraceOptions.h"
#include "cqTraceRay.h"
#include "cqTraceScene.h"
#include "cqTransferFunction.h"
#include "cqTwoTets.h"
#include "cqTypes.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace
{
using namespace cq;

/// Reads the fuzzer's bytes as choices and smooth values; zeros once exhausted.
struct Reader
{
  const uint8_t* Data;
  size_t Size;
  size_t Pos = 0;

  uint8_t Byte() { return this->Pos < this->Size ? this->Data[this->Pos++] : 0; }
  /// [-1, 1] from two bytes (65535 levels, 0 included exactly).
  double Unit()
  {
    const int hi = this->Byte();
    const int v = (hi << 8) | this->Byte();
    return (v - 32768) / 32768.0;
  }
  /// [0, 1].
  double Fraction() { return 0.5 * (this->Unit() + 1.0); }
  Vec3 Unit3()
  {
    const double x = this->Unit();
    const double y = this->Unit();
    return Vec3(x, y, this->Unit());
  }
  Vec3 Fraction3()
  {
    const double x = this->Fraction();
    const double y = this->Fraction();
    return Vec3(x, y, this->Fraction());
  }
  /// 10^e, e uniform in [lo, hi] (lo for a zero input).
  double Decades(double lo, double hi) { return std::pow(10.0, lo + (hi - lo) * this->Fraction()); }
  /// A double of any class and magnitude: mostly Unit(); else a power of ten
  /// from 1e-320 (denormal) to 1e308 with either sign, an extreme (+-DBL_MAX,
  /// +-1e308, +-1e-300, the least denormal, -0), NaN or +-Inf.
  double Wide()
  {
    const int kind = this->Byte();
    if (kind < 160)
    {
      return this->Unit();
    }
    if (kind < 224)
    {
      const double m = this->Unit();
      return m * std::pow(10.0, -320.0 + 628.0 * this->Fraction());
    }
    if (kind < 248)
    {
      static const double kExtremes[] = { DBL_MAX, -DBL_MAX, 1e308, -1e308, 1e-300, -1e-300,
        std::numeric_limits<double>::denorm_min(), -0.0 };
      return kExtremes[kind % 8];
    }
    static const double kNonFinite[] = { std::numeric_limits<double>::quiet_NaN(), HUGE_VAL,
      -HUGE_VAL };
    return kNonFinite[kind % 3];
  }
  /// A scale among the extreme ones the filters promise to handle.
  double Scale()
  {
    static const double kScales[] = { 1.0, 1e-6, 1e6, 0.1, 10.0, 1e-3 };
    return kScales[this->Byte() % 6];
  }
};

/// What the current input drew, where its bytes alone say too little (mode 4's
/// tables and settings), printed with a failure.
std::string gCase;

void PrintCase()
{
  if (!gCase.empty())
  {
    std::fprintf(stderr, "cqFuzzKernel: the input drew:\n%s", gCase.c_str());
  }
}

[[noreturn]] void Fail(const char* what, double a = 0, double b = 0)
{
  std::fprintf(stderr, "cqFuzzKernel: invariant violated: %s (%.17g, %.17g)\n", what, a, b);
  PrintCase();
  std::abort();
}

[[noreturn]] void Fail(const char* what, const std::string& detail)
{
  std::fprintf(stderr, "cqFuzzKernel: invariant violated: %s: %s\n", what, detail.c_str());
  PrintCase();
  std::abort();
}

void Require(bool ok, const char* what, double a = 0, double b = 0)
{
  if (!ok)
  {
    Fail(what, a, b);
  }
}

bool Finite(const Vec3& v)
{
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

/// The reference tetrahedron's Bezier net with every node moved by amp * Unit3.
BezierTet PerturbedTet(Reader& in, double amp)
{
  const Vec3 corners[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  BezierTet t = LinearTetToBezier(corners);
  for (Vec3& p : t.P)
  {
    p += amp * in.Unit3();
  }
  return t;
}

//------------------------------------------------------------------------------
// Mode 0: ray against one quadratic triangle. The ray is aimed at a point of
// the patch chosen by its parameters, so one root is known exactly.
//------------------------------------------------------------------------------
void FuzzPatch(Reader& in)
{
  const double amp = 0.6 * in.Fraction();
  const double scale = in.Scale();
  BezierTri b;
  const Vec3 flat[6] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.5, 0, 0),
    Vec3(0.5, 0.5, 0), Vec3(0, 0.5, 0) };
  for (int k = 0; k < 6; ++k)
  {
    b.P[k] = scale * (flat[k] + amp * in.Unit3());
  }
  // Target parameters: a corner, an edge midpoint, an edge point or an interior point.
  double s = 0, t = 0;
  switch (in.Byte() % 4)
  {
    case 0:
      s = (in.Byte() % 3 == 1) ? 1.0 : 0.0;
      t = s == 0 && in.Byte() % 2 ? 1.0 : 0.0;
      break;
    case 1:
      s = 0.5;
      t = (in.Byte() % 2) ? 0.5 : 0.0;
      break;
    case 2:
      s = in.Fraction();
      t = 1.0 - s;
      break;
    default:
      s = in.Fraction();
      t = (1.0 - s) * in.Fraction();
      break;
  }
  const Vec3 target = PatchPoint(b, s, t);
  Ray ray;
  ray.Origin = target + scale * 2.0 * in.Unit3();
  ray.Direction = target - ray.Origin;
  if (in.Byte() % 4 == 0)
  {
    ray.Direction += scale * 1e-3 * in.Unit3(); // a near miss: no known root then
  }
  const double sMax = 4.0;
  PatchHit hits[kMaxPatchHits];
  PatchQueryStats stats;
  const int n = IntersectPatch(b, ray, 0.0, sMax, hits, &stats);
  Require(n >= 0 && n <= kMaxPatchHits, "patch: hit count", n);
  const double size = Norm(PatchBounds(b).Max - PatchBounds(b).Min);
  const double dn = Norm(ray.Direction);
  for (int i = 0; i < n; ++i)
  {
    const PatchHit& h = hits[i];
    Require(std::isfinite(h.S) && h.S >= 0.0 && h.S <= sMax, "patch: S outside [sMin, sMax]", h.S);
    const double prev = i > 0 ? hits[i - 1].S : 0.0;
    Require(prev <= h.S, "patch: hits not sorted", prev, h.S);
    // The closed triangle, widened by at most kPatchMaxEdgeWidening for roots known only to
    // that (nearly grazing rays), as documented.
    const double edge = kPatchMaxEdgeWidening + 1e-15;
    Require(h.U >= -edge && h.V >= -edge && h.U + h.V <= 1 + edge, "patch: (U, V) off the triangle",
      h.U, h.V);
    // Refined to round-off (documented ~1e-16 x (size + distance)); 1e-9 leaves room for
    // nearly tangent hits, whose position along the ray is ill-conditioned.
    const Vec3 gap = PatchPoint(b, h.U, h.V) - (ray.Origin + h.S * ray.Direction);
    const double tol = 1e-9 * (size + Norm(ray.Origin) + h.S * dn);
    Require(Norm(gap) <= tol, "patch: hit not on the patch", Norm(gap), tol);
  }
  // No root lost: the aimed-at point is hit at S = 1 unless the ray is nearly tangent there
  // (where a double root may be reported once, within the tangent-merge tolerance) or the
  // search gave up on a degenerate configuration, which it must say.
  if (stats.Degenerate || stats.BudgetExceeded || !(dn > 0))
  {
    return;
  }
  const Vec3 nrm = PatchNormal(b, s, t);
  const double cosine = std::fabs(Dot(nrm, ray.Direction)) / (Norm(nrm) * dn + 1e-300);
  if (Norm(ray.Origin + ray.Direction - target) <= 1e-14 * (size + Norm(target)) && cosine > 1e-2 &&
    Norm(nrm) > 1e-6 * size * size)
  {
    bool found = false;
    for (int i = 0; i < n; ++i)
    {
      found = found || std::fabs(hits[i].S - 1.0) <= 1e-6;
    }
    Require(found, "patch: the aimed-at root was lost", s, t);
  }
}

//------------------------------------------------------------------------------
// Mode 1: inversion of a point given by its parameters.
//------------------------------------------------------------------------------
void FuzzInversion(Reader& in)
{
  const double amp = 0.3 * in.Fraction();
  const double scale = in.Scale();
  const double offset = (in.Byte() % 4 == 0) ? 1e6 : 0.0;
  BezierTet tet = PerturbedTet(in, amp);
  for (Vec3& p : tet.P)
  {
    p = scale * p + Vec3(offset, -offset, offset);
  }
  // Parameters inside (often on a face, edge or corner) or outside the element.
  Vec3 u = in.Fraction3();
  switch (in.Byte() % 4)
  {
    case 0:
      u = Vec3(std::round(u.x), std::round(u.y), std::round(u.z));
      break;
    case 1:
      u = u * (1.0 / std::max(1.0, u.x + u.y + u.z));
      break;
    case 2:
      u = 1.5 * u - Vec3(0.25, 0.25, 0.25);
      break;
    default:
      break;
  }
  const Vec3 x = EvalPosition(tet, u);
  const InverseResult r = Invert(tet, x);
  const InverseOptions opt;
  Require(r.Iterations >= 0 && r.Iterations <= opt.MaxIterations + opt.PolishIterations + 1,
    "inversion: iteration limit not honoured", r.Iterations);
  if (r.Status == InverseStatus::Inside)
  {
    Require(Finite(r.Uvw), "inversion: non-finite parameters");
    double l[4];
    BarycentricWeights(r.Uvw, l);
    for (double w : l)
    {
      Require(w >= -1e-9, "inversion: Inside with a negative weight", w);
    }
    // Inside means converged at round-off: the point maps back (relative to the element size
    // plus the offset's rounding).
    const double L = ElementSize(tet);
    const double back = Norm(EvalPosition(tet, r.Uvw) - x);
    Require(back <= 1e-10 * L + 1e-14 * offset, "inversion: inverse does not map back", back, L);
  }
  // A valid element is injective: a point given by parameters well inside is found Inside.
  double l[4];
  BarycentricWeights(u, l);
  const double margin = std::min(std::min(l[0], l[1]), std::min(l[2], l[3]));
  if (margin > 1e-3 && amp < 0.1)
  {
    const ValidityResult v = CheckValidity(tet);
    if (v.Valid && v.MinDetLowerBound > 1e-3 * std::pow(ElementSize(tet), 3))
    {
      Require(r.Status == InverseStatus::Inside,
        "inversion: interior point of a valid element "
        "not found Inside",
        margin, static_cast<double>(r.Status));
    }
  }
}

//------------------------------------------------------------------------------
// Mode 2: roots of a Bernstein polynomial (transfer-function breakpoints).
//------------------------------------------------------------------------------
void FuzzRoots(Reader& in)
{
  BernsteinPoly p;
  p.Degree = in.Byte() % (kMaxPolyDegree + 1);
  const double scale = in.Scale() * ((in.Byte() % 3 == 0) ? 1e-12 : 1.0);
  double mag = 0;
  for (int i = 0; i <= p.Degree; ++i)
  {
    // Repeated coefficients make flat stretches and multiple roots.
    p.C[i] = (in.Byte() % 3 == 0 && i > 0) ? p.C[i - 1] : scale * in.Unit();
    mag = std::max(mag, std::fabs(p.C[i]));
  }
  const double value = (in.Byte() % 2) ? p.C[in.Byte() % (p.Degree + 1)] : scale * in.Unit();
  double roots[64];
  const int n = RootsInUnitInterval(p, value, roots, 64);
  Require(n >= 0 && n <= 64, "roots: count", n);
  const double tol = 1e-10 * (mag + std::fabs(value)) + 1e-300;
  for (int i = 0; i < n; ++i)
  {
    Require(roots[i] >= 0.0 && roots[i] <= 1.0, "roots: outside [0, 1]", roots[i]);
    const double prev = i > 0 ? roots[i - 1] : 0.0;
    Require(prev <= roots[i], "roots: not sorted", prev, roots[i]);
    const double r = Eval(p, roots[i]) - value;
    Require(std::fabs(r) <= tol, "roots: p(root) != value", r, tol);
  }
  // No root lost: a clear sign change over [0, 1] has at least one root.
  const double a = p.C[0] - value;
  const double b = p.C[p.Degree] - value;
  if ((a > tol && b < -tol) || (a < -tol && b > tol))
  {
    Require(n >= 1, "roots: sign change over [0, 1] without a root", a, b);
  }
}

//------------------------------------------------------------------------------
// Modes 3 and 4: a two-element quadratic mesh (a shared curved face) and one ray
// through the whole path: intake, BVH, hits, segments, integration.
//------------------------------------------------------------------------------

/// The two elements: their arrays (reference positions kept) and mesh.
struct TwoTetCase
{
  double Scale = 1;
  cqtest::TwoTetArrays Arrays;
  Mesh M;
};

/// Reads the mesh's scale, offset and curved edges and builds it; false when
/// the intake refused it (an invalid, folded element: correct), which it must
/// explain.
bool ReadTwoTets(Reader& in, TwoTetCase& tc)
{
  const double amp = 0.25 * in.Fraction();
  const double scale = in.Scale();
  const double offset = (in.Byte() % 4 == 0) ? 1e6 : 0.0;
  const Vec3 shift(offset, -offset, offset);
  tc.Scale = scale;
  tc.Arrays = cqtest::MakeTwoTets(
    [&](const Vec3& p) { return scale * p + shift; }, [&] { return amp * in.Unit3(); });
  const MeshReport rep = BuildMesh(tc.Arrays.Input(), MeshOptions(), tc.M);
  if (!rep.Ok)
  {
    Require(!rep.Error.empty(), "mesh: refused without a message");
    return false;
  }
  Require(rep.NumElements == 2 && rep.NumFaces == 7, "mesh: counts", rep.NumElements, rep.NumFaces);
  return true;
}

/// A ray (mesh-local coordinates) from a random origin at a node, the shared
/// face's centre or a random point; false when its direction is zero.
bool ReadRay(Reader& in, const TwoTetCase& tc, Ray& ray)
{
  const std::vector<Vec3>& pts = tc.Arrays.Nodes;
  const std::vector<double>& xyz = tc.Arrays.Xyz;
  const double scale = tc.Scale;
  const Vec3 local0 = Vec3(xyz[0], xyz[1], xyz[2]) - tc.M.Origin;
  const int pick = in.Byte() % static_cast<int>(pts.size() + 2);
  Vec3 target = scale * in.Fraction3();
  if (pick < static_cast<int>(pts.size()))
  {
    target = scale * pts[pick];
  }
  else if (pick == static_cast<int>(pts.size()))
  {
    target = scale * (1.0 / 3.0) * (pts[1] + pts[2] + pts[3]); // on the shared face
  }
  target += local0;
  ray.Origin = target + scale * 3.0 * in.Unit3();
  ray.Direction = target - ray.Origin;
  return Norm(ray.Direction) > 0;
}

/// Where the face walk vouches for a ray's segments, they are the face hits'
/// segments: the same elements in order, the ends to the faces' round-off
/// (both are Newton roots on the same patches; the walk refuses crossings
/// whose sine is below kWalkMinSine, so 1e-7 of the mesh size bounds their
/// conditioning), the parameters to the hits' float storage.
void CheckWalkAgainstHits(const TraceScene& scene, const Ray& ray, double sEnd)
{
  const double dn = Norm(ray.Direction);
  if (!(dn > 0) || !std::isfinite(dn))
  {
    return;
  }
  const double groupTol = 1e-10 * scene.Size / dn;
  std::vector<RaySegment> walk;
  WalkStats st;
  if (!WalkSegments(scene, ray, groupTol, walk, sEnd, st))
  {
    return;
  }
  std::vector<RayHit> hits;
  CollectHits(scene, ray, 1e300, false, hits);
  std::vector<RaySegment> ref;
  BuildSegments(*scene.M, ray, hits, groupTol, ref, sEnd);
  Require(walk.size() == ref.size(), "walk: segment count differs from the hits'",
    static_cast<double>(walk.size()), static_cast<double>(ref.size()));
  const double sTol = 1e-7 * scene.Size / dn;
  for (size_t k = 0; k < walk.size(); ++k)
  {
    Require(walk[k].Element == ref[k].Element, "walk: element differs from the hits'",
      walk[k].Element, ref[k].Element);
    Require(std::fabs(walk[k].S0 - ref[k].S0) <= sTol && std::fabs(walk[k].S1 - ref[k].S1) <= sTol,
      "walk: segment ends differ from the hits'", walk[k].S0 - ref[k].S0, walk[k].S1 - ref[k].S1);
    Require(Norm(walk[k].Uvw0 - ref[k].Uvw0) <= 1e-5 && Norm(walk[k].Uvw1 - ref[k].Uvw1) <= 1e-5,
      "walk: segment parameters differ from the hits'", Norm(walk[k].Uvw0 - ref[k].Uvw0),
      Norm(walk[k].Uvw1 - ref[k].Uvw1));
  }
}

void FuzzMeshRay(Reader& in)
{
  TwoTetCase tc;
  if (!ReadTwoTets(in, tc))
  {
    return;
  }
  const std::vector<Vec3>& pts = tc.Arrays.Nodes;
  const Mesh& mesh = tc.M;
  const double scale = tc.Scale;
  std::vector<double> values(pts.size());
  for (double& v : values)
  {
    v = in.Unit();
  }
  std::vector<double> coeffs;
  std::string why;
  Require(BuildBezierField(mesh, values.data(), false, coeffs, why), "mesh: field refused");
  FieldTables tables; // bounds only: the derivative skip is checked below
  ElementFieldBounds(coeffs, tables.Bounds);
  TraceScene scene;
  BuildTraceScene(mesh, scene);

  // A transfer function with a narrow peak placed by the input.
  TransferFunction tf;
  const double peak = 0.5 * in.Unit();
  const double width = 0.4 * std::pow(10.0, -3.0 * in.Fraction()); // breakpoints stay sorted
  tf.OpacityX = { -1.0, peak - width, peak, peak + width, 1.0 };
  tf.Opacity = { 0.1 * in.Fraction(), 0.0, in.Fraction(), 0.0, 0.2 * in.Fraction() };
  tf.ColorX = { -1.0, 1.0 };
  tf.R = { 1.0, 0.0 };
  tf.G = { 0.5, 0.5 };
  tf.B = { 0.0, 1.0 };
  tf.UnitDistance = scale * (0.05 + in.Fraction());
  Require(tf.Finalize(), "tf: refused");

  Ray ray;
  if (!ReadRay(in, tc, ray))
  {
    return;
  }
  TraceOptions opt;
  opt.Method = (in.Byte() % 3 == 1) ? TraceMethod::Paper : TraceMethod::Exact;
  opt.TessellationLevel = 1 + in.Byte() % 8;
  opt.SampleDistance = scale * 0.02;
  if (opt.Method == TraceMethod::Paper)
  {
    PrepareTessellation(scene, opt.TessellationLevel);
  }
  TraceScratch scratch;
  TraceStats stats;
  TraceInputs tin;
  tin.Scene = &scene;
  tin.Field = coeffs.data();
  tin.Tables = &tables;
  tin.FieldScale = 2.0;
  tin.Transfer = &tf;
  tin.Options = opt;
  const RayResult result = TraceRay(tin, ray, scratch, stats, 4.0);
  const double* rgba = result.RGBA;

  for (int c = 0; c < 4; ++c)
  {
    Require(std::isfinite(rgba[c]), "trace: non-finite RGBA", c, rgba[c]);
  }
  Require(rgba[3] >= -1e-12 && rgba[3] <= 1.0 + 1e-12, "trace: alpha outside [0, 1]", rgba[3]);
  // Premultiplied colour: integral of T c sigma with 0 <= c <= 1, so 0 <= rgb <= alpha.
  for (int c = 0; c < 3; ++c)
  {
    Require(rgba[c] >= -1e-9 && rgba[c] <= rgba[3] + 1e-6,
      "trace: premultiplied colour outside "
      "[0, alpha]",
      rgba[c], rgba[3]);
  }
  if (opt.Method != TraceMethod::Paper)
  {
    // Culling the elements the transfer function makes invisible changes no bit; the
    // derivative-bound skip only leaves out segments whose true field is transparent, where
    // the unskipped path may still integrate what its fit (FieldTolerance, against peaks
    // down to 4e-4 wide) puts into a peak: ~1e-5 at most; a wrong skip would lose O(a).
    // Neither is used with the paper's method (its tessellated faces can disagree with
    // the true elements: regress-paper-culled-vertex).
    // Culled rays are traced by their face hits (no face walk): compared
    // with the same path unculled.
    const CullMasks culling = ComputeCulling(scene, tables.Bounds.data(), tf);
    TraceInputs hin = tin;
    hin.Options.FaceWalk = false;
    TraceScratch s2;
    TraceStats st2;
    const RayResult r0 = TraceRay(hin, ray, s2, st2, 4.0);
    TraceInputs cin = hin;
    cin.Culling = &culling;
    const RayResult r1 = TraceRay(cin, ray, s2, st2, 4.0);
    const double* c1 = r1.RGBA;
    for (int c = 0; c < 4; ++c)
    {
      Require(c1[c] == r0.RGBA[c], "culling: RGBA changed", c1[c], r0.RGBA[c]);
    }
    CheckWalkAgainstHits(scene, ray, 4.0);
    FieldTables withDerivatives;
    Require(BuildFieldTables(mesh, coeffs, withDerivatives), "field tables: cancelled");
    cin.Tables = &withDerivatives;
    const RayResult r2 = TraceRay(cin, ray, s2, st2, 4.0);
    const double* c2 = r2.RGBA;
    for (int c = 0; c < 4; ++c)
    {
      Require(
        std::fabs(c2[c] - rgba[c]) <= 1e-4, "derivative-bound skip: RGBA changed", c2[c], rgba[c]);
    }
  }
  // Segments (as TraceRay built them): one element each, ordered, non-overlapping, with
  // parameters in the element that map back to the ray.
  const double dn = Norm(ray.Direction);
  const double L = scene.Size;
  for (size_t k = 0; k < scratch.Segments.size(); ++k)
  {
    const RaySegment& sg = scratch.Segments[k];
    Require(sg.Element >= 0 && sg.Element < 2, "segments: element id", sg.Element);
    Require(sg.S0 <= sg.S1, "segments: reversed", sg.S0, sg.S1);
    if (k > 0)
    {
      Require(scratch.Segments[k - 1].S1 <= sg.S0 + 1e-9 * L / dn, "segments: overlap",
        scratch.Segments[k - 1].S1, sg.S0);
    }
    const BezierTet tet = mesh.Element(sg.Element);
    // The paper's method meets tessellated faces: its segment ends are only within the
    // tessellation's distance of the true faces (the chordal error of a quadratic edge,
    // ~1/(8 N^2) of its bulge), so their parameters may lie that far outside and map to
    // the ray only that closely. (Tessellations of faces sharing an edge meet exactly:
    // CanonicalEdgePoint; regress-paper-edge-crack is the ray that passed between them.)
    const double level = opt.TessellationLevel;
    const double paramTol = opt.Method == TraceMethod::Exact ? 1e-6 : 0.5 / (level * level);
    for (const auto& pr : { std::make_pair(sg.S0, sg.Uvw0), std::make_pair(sg.S1, sg.Uvw1) })
    {
      double l[4];
      BarycentricWeights(pr.second, l);
      for (double w : l)
      {
        Require(w >= -paramTol, "segments: end parameters outside the element", w, pr.first);
      }
      const double gap =
        Norm(EvalPosition(tet, pr.second) - (ray.Origin + pr.first * ray.Direction));
      Require(opt.Method != TraceMethod::Exact || gap <= 1e-7 * L,
        "segments: end parameters do not map to the ray", gap, L);
    }
  }
}

//------------------------------------------------------------------------------
// Mode 4: mode 3's mesh and ray under random transfer functions and trace
// settings. The node tables have 0 to 8 entries of any class and magnitude
// (NaN, +-Inf, +-1e308, denormals, repeated positions, a jump one ulp wide),
// now and then out of order or of mismatched sizes, and a unit distance from
// denormal to huge; Finalize must refuse, with a reason, every table its
// contract names. The settings are drawn over the ranges the ray caster
// accepts: every method, tolerances from its minimum up to 100, sample
// distances from its smallest fraction of the diagonal up to 10 diagonals, any
// termination in [0, 1); tessellation levels stay small so an input stays fast.
// Every accepted function must give finite RGBA with alpha in [0, 1] and, for
// colours and opacities in [0, 1] (what the filters hand the kernel: finite
// RGBA, alpha in [0, 1]), each channel in [0, alpha]
// and within the range of its node values times alpha; culling changes no bit.
//------------------------------------------------------------------------------

/// The ray caster's tolerance floor (vtkCurvedQuadraticRayCaster::kMinimumTolerance,
/// in a header this VTK-free target cannot include) and a sample-distance
/// floor below its own (2e-4 of the diagonal): the kernel takes finer ones.
constexpr double kMinimumTolerance = 1e-13;
constexpr double kMinimumSampleFraction = 1e-6;

/// n node positions: drawn (Wide), or the one before repeated (a jump) or one
/// ulp above it; sorted (NaN last) except in one input of eight.
std::vector<double> ReadPositions(Reader& in, size_t n)
{
  std::vector<double> x;
  for (size_t k = 0; k < n; ++k)
  {
    const int how = in.Byte() % 8;
    if (k > 0 && how == 6)
    {
      x.push_back(x.back());
    }
    else if (k > 0 && how == 7)
    {
      x.push_back(std::nextafter(x.back(), HUGE_VAL));
    }
    else
    {
      x.push_back(in.Wide());
    }
  }
  if (in.Byte() % 8 != 7)
  {
    // NaN after every number (a strict weak order, unlike operator<).
    std::sort(x.begin(), x.end(),
      [](double a, double b) { return a < b || (!std::isnan(a) && std::isnan(b)); });
  }
  return x;
}

/// An opacity or colour value: mostly in [0, 1] (0 or 1 exactly in a quarter
/// of them), else of any class and magnitude (Wide).
double ReadValue(Reader& in)
{
  switch (in.Byte() % 8)
  {
    case 1:
      return 0.0;
    case 2:
      return 1.0;
    case 7:
      return in.Wide();
    default:
      return in.Fraction();
  }
}

void Describe(const char* name, const std::vector<double>& v)
{
  gCase += std::string("  ") + name + " =";
  char buf[32];
  for (double x : v)
  {
    std::snprintf(buf, sizeof(buf), " %.17g", x);
    gCase += buf;
  }
  gCase += "\n";
}

void Describe(const char* name, double x)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), "  %s = %.17g\n", name, x);
  gCase += buf;
}

bool AllFinite(const std::vector<double>& v)
{
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

bool Ascending(const std::vector<double>& v)
{
  return std::is_sorted(v.begin(), v.end());
}

void FuzzTransferAndSettings(Reader& in)
{
  TwoTetCase tc;
  if (!ReadTwoTets(in, tc))
  {
    return;
  }
  const Mesh& mesh = tc.M;
  TraceScene scene;
  BuildTraceScene(mesh, scene);
  const double diagonal = scene.Size;

  TransferFunction tf;
  const size_t no = in.Byte() % 9;
  tf.OpacityX = ReadPositions(in, no);
  for (size_t k = 0; k < no; ++k)
  {
    tf.Opacity.push_back(ReadValue(in));
  }
  const size_t nc = in.Byte() % 9;
  tf.ColorX = ReadPositions(in, nc);
  for (size_t k = 0; k < nc; ++k)
  {
    tf.R.push_back(ReadValue(in));
    tf.G.push_back(ReadValue(in));
    tf.B.push_back(ReadValue(in));
  }
  // Now and then one table an entry short or long.
  const int mismatch = in.Byte();
  if (mismatch >= 244)
  {
    std::vector<double>* tables[] = { &tf.OpacityX, &tf.Opacity, &tf.ColorX, &tf.R, &tf.G, &tf.B };
    std::vector<double>& t = *tables[mismatch % 6];
    if (t.empty() || mismatch % 2)
    {
      t.push_back(0.5);
    }
    else
    {
      t.pop_back();
    }
  }
  // Relative to the mesh, of any magnitude, an extreme, or one to refuse.
  switch (in.Byte() % 8)
  {
    case 5:
      tf.UnitDistance = in.Decades(-323, 308);
      break;
    case 6:
    {
      static const double kExtremes[] = { std::numeric_limits<double>::denorm_min(), DBL_MIN,
        DBL_MAX };
      tf.UnitDistance = kExtremes[in.Byte() % 3];
      break;
    }
    case 7:
    {
      static const double kRefused[] = { 0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
        HUGE_VAL };
      tf.UnitDistance = kRefused[in.Byte() % 4];
      break;
    }
    default:
      tf.UnitDistance = tc.Scale * std::pow(10.0, 6.0 * in.Unit());
      break;
  }

  // Finalize refuses mismatched sizes, non-finite or unsorted entries, a unit
  // distance not positive and finite, and positions whose span overflows (it
  // may refuse more: what it accepts must then trace soundly).
  std::vector<double> all = tf.OpacityX;
  all.insert(all.end(), tf.ColorX.begin(), tf.ColorX.end());
  const bool sizes = tf.OpacityX.size() == tf.Opacity.size() && tf.ColorX.size() == tf.R.size() &&
    tf.ColorX.size() == tf.G.size() && tf.ColorX.size() == tf.B.size();
  const bool finite = AllFinite(all) && AllFinite(tf.Opacity) && AllFinite(tf.R) &&
    AllFinite(tf.G) && AllFinite(tf.B);
  const bool sorted = Ascending(tf.OpacityX) && Ascending(tf.ColorX);
  const bool unit = tf.UnitDistance > 0 && std::isfinite(tf.UnitDistance);
  bool span = true;
  if (finite && !all.empty())
  {
    const auto mm = std::minmax_element(all.begin(), all.end());
    span = std::isfinite(*mm.second - *mm.first);
  }
  Describe("OpacityX", tf.OpacityX);
  Describe("Opacity", tf.Opacity);
  Describe("ColorX", tf.ColorX);
  Describe("R", tf.R);
  Describe("G", tf.G);
  Describe("B", tf.B);
  Describe("UnitDistance", tf.UnitDistance);
  std::string why;
  const bool ok = tf.Finalize(&why);
  Require(ok || !why.empty(), "tf: refused without a reason");
  if (!ok)
  {
    return;
  }
  Require(sizes && finite && sorted && unit && span, "tf: accepted a table its contract refuses");
  Require(tf.Intervals.size() == tf.SplitX.size() + 1 &&
      tf.NonTransparentBefore.size() == tf.Intervals.size() + 1,
    "tf: table sizes", static_cast<double>(tf.SplitX.size()),
    static_cast<double>(tf.Intervals.size()));
  for (size_t k = 1; k < tf.SplitX.size(); ++k)
  {
    Require(tf.SplitX[k - 1] < tf.SplitX[k], "tf: split points not ascending", tf.SplitX[k - 1],
      tf.SplitX[k]);
  }
  // Each channel's range over the whole function (linear between nodes, clamped
  // outside; no nodes: 0), and whether it is a fraction as the filters require.
  double cmin[3] = { 0, 0, 0 }, cmax[3] = { 0, 0, 0 };
  bool fractions = true;
  const std::vector<double>* channels[3] = { &tf.R, &tf.G, &tf.B };
  for (int k = 0; k < 3; ++k)
  {
    const std::vector<double>& c = *channels[k];
    if (!c.empty())
    {
      cmin[k] = *std::min_element(c.begin(), c.end());
      cmax[k] = *std::max_element(c.begin(), c.end());
    }
    fractions = fractions && cmin[k] >= 0 && cmax[k] <= 1;
  }
  // The integrators' results are held to their contract for the tables the
  // filters can hand them: colours in [0, 1] (others refused) and opacity in
  // [0, 1] (clamped with crossing nodes). Beyond it (colours near +-1e308 times
  // a large extinction overflow) only the sanitizers' checks apply.
  const bool opacityFractions =
    std::all_of(tf.Opacity.begin(), tf.Opacity.end(), [](double a) { return a >= 0 && a <= 1; });
  const bool inContract = fractions && opacityFractions;

  TraceOptions opt;
  static const TraceMethod kMethods[] = { TraceMethod::Exact, TraceMethod::Paper,
    TraceMethod::Sampled };
  opt.Method = kMethods[in.Byte() % 3];
  opt.FieldTolerance = kMinimumTolerance * in.Decades(0, 15);
  opt.IntegrationTolerance = kMinimumTolerance * in.Decades(0, 15);
  switch (in.Byte() % 4)
  {
    case 1:
      opt.TerminationTransmittance = 0; // never
      break;
    case 2:
      opt.TerminationTransmittance = std::nextafter(1.0, 0.0) * in.Fraction();
      break;
    case 3:
      opt.TerminationTransmittance = std::nextafter(1.0, 0.0);
      break;
    default:
      break; // the default
  }
  opt.SampleDistance = in.Byte() % 4 == 0 ? diagonal / 500 // the ray caster's default
                                          : kMinimumSampleFraction * diagonal * in.Decades(0, 7);
  opt.TessellationLevel = 1 + in.Byte() % 12;

  // Nodal values at one magnitude (the intake scales fields above 2^500, and
  // the transfer functions with them, below it), a quarter of them exactly at
  // a node position, where the integrator splits.
  static const double kMagnitudes[] = { 1.0, 1e-6, 1e6, 1e-300, 1e150 };
  const double magnitude = kMagnitudes[in.Byte() % 5];
  std::vector<double> snap;
  for (double x : all)
  {
    if (std::fabs(x) <= std::ldexp(1.0, 500))
    {
      snap.push_back(x);
    }
  }
  std::vector<double> values(tc.Arrays.Nodes.size());
  for (double& v : values)
  {
    if (in.Byte() % 4 == 3 && !snap.empty())
    {
      v = snap[in.Byte() % snap.size()];
    }
    else
    {
      v = magnitude * in.Unit();
    }
  }
  std::vector<double> coeffs;
  if (!BuildBezierField(mesh, values.data(), false, coeffs, why))
  {
    Fail("mesh: finite field refused", why);
  }
  FieldTables tables;
  if (in.Byte() % 2)
  {
    Require(BuildFieldTables(mesh, coeffs, tables), "field tables: cancelled");
  }
  else
  {
    ElementFieldBounds(coeffs, tables.Bounds); // no derivative-bound skip
  }
  // The field's range as the ray caster passes it (FieldTolerance is relative to it).
  const auto range = std::minmax_element(coeffs.begin(), coeffs.end());
  const double fieldScale = *range.second > *range.first
    ? *range.second - *range.first
    : std::max(std::fabs(*range.first), std::numeric_limits<double>::min());

  Ray ray;
  if (!ReadRay(in, tc, ray))
  {
    return;
  }
  Describe("Method", static_cast<double>(opt.Method));
  Describe("FieldTolerance", opt.FieldTolerance);
  Describe("IntegrationTolerance", opt.IntegrationTolerance);
  Describe("TerminationTransmittance", opt.TerminationTransmittance);
  Describe("SampleDistance", opt.SampleDistance);
  Describe("TessellationLevel", opt.TessellationLevel);
  Describe("diagonal", diagonal);
  Describe("field values", values);
  Describe("derivative tables", tables.Derivatives.empty() ? 0.0 : 1.0);
  Describe("ray origin", { ray.Origin.x, ray.Origin.y, ray.Origin.z });
  Describe("ray direction", { ray.Direction.x, ray.Direction.y, ray.Direction.z });
  if (opt.Method == TraceMethod::Paper)
  {
    PrepareTessellation(scene, opt.TessellationLevel);
  }
  TraceInputs tin;
  tin.Scene = &scene;
  tin.Field = coeffs.data();
  tin.Tables = &tables;
  tin.FieldScale = fieldScale;
  tin.Transfer = &tf;
  tin.Options = opt;
  TraceScratch scratch;
  TraceStats stats;
  const RayResult result = TraceRay(tin, ray, scratch, stats, 4.0);
  const double* rgba = result.RGBA;
  Require(!result.Cancelled, "trace: cancelled without a Cancel callback");
  for (int c = 0; c < 4 && inContract; ++c)
  {
    Require(std::isfinite(rgba[c]), "trace: non-finite RGBA", c, rgba[c]);
  }
  Require(!inContract || (rgba[3] >= -1e-12 && rgba[3] <= 1.0 + 1e-12),
    "trace: alpha outside [0, 1]", rgba[3]);
  if (inContract)
  {
    // RGB = integral of T c sigma, alpha = integral of T sigma: with c in
    // [cmin, cmax], RGB is in [cmin alpha, cmax alpha] (so in [0, alpha]). The
    // exact method may miss each by its tolerance; sampling meets them exactly.
    const double slack =
      1e-6 + (opt.Method == TraceMethod::Exact ? 2 * opt.IntegrationTolerance : 0.0);
    for (int c = 0; c < 3; ++c)
    {
      Require(rgba[c] >= -1e-9 && rgba[c] <= rgba[3] + slack,
        "trace: premultiplied colour outside [0, alpha]", rgba[c], rgba[3]);
      Require(rgba[c] >= cmin[c] * rgba[3] - slack && rgba[c] <= cmax[c] * rgba[3] + slack,
        "trace: premultiplied colour outside [cmin alpha, cmax alpha]", rgba[c], rgba[3]);
    }
  }
  if (opt.Method != TraceMethod::Paper)
  {
    // Culling changes no bit (ComputeCulling), whatever the function, of
    // the face hits' path that culled rays take.
    const CullMasks culling = ComputeCulling(scene, tables.Bounds.data(), tf);
    TraceInputs hin = tin;
    hin.Options.FaceWalk = false;
    TraceScratch s2;
    TraceStats st2;
    const RayResult r0 = TraceRay(hin, ray, s2, st2, 4.0);
    TraceInputs cin = hin;
    cin.Culling = &culling;
    const RayResult r1 = TraceRay(cin, ray, s2, st2, 4.0);
    for (int c = 0; c < 4; ++c)
    {
      Require(r1.RGBA[c] == r0.RGBA[c] || (std::isnan(r1.RGBA[c]) && std::isnan(r0.RGBA[c])),
        "culling: RGBA changed", r1.RGBA[c], r0.RGBA[c]);
    }
    CheckWalkAgainstHits(scene, ray, 4.0);
  }
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
  Reader in{ data, size };
  gCase.clear();
  try
  {
    switch (in.Byte() % 5)
    {
      case 0:
        FuzzPatch(in);
        break;
      case 1:
        FuzzInversion(in);
        break;
      case 2:
        FuzzRoots(in);
        break;
      case 3:
        FuzzMeshRay(in);
        break;
      default:
        FuzzTransferAndSettings(in);
        break;
    }
  }
  catch (const std::exception& e)
  {
    Fail("the kernel threw", e.what());
  }
  catch (...)
  {
    Fail("the kernel threw", "not a std::exception");
  }
  return 0;
}
