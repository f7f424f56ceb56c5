// SPDX-License-Identifier: BSD-3-Clause
// One ray through a mesh of curved quadratic tetrahedra: face hits (exact or
// tessellated), the segments they bound (one element each), the field along
// each segment (exact or the paper's quadratic fit) and the emission-absorption
// integral. Shared by the ray caster (per pixel) and the cutter (per row).
//
// Watertightness comes from the mesh: each face is stored once and both
// neighbours use the same patch, so a ray crossing a shared face gets one hit.
// Hits closer than a group tolerance (rays through edges and vertices meet
// several faces at one point) are resolved together by counting, per element,
// entries minus exits; anything still ambiguous is settled by locating the
// middle of the next interval.
#ifndef cqRayTrace_h
#define cqRayTrace_h

#include "cqBVH.h"
#include "cqElement.h"
#include "cqIntegrate.h"
#include "cqMesh.h"
#include "cqPatch.h"
#include "cqPolynomial.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace cq
{

/// How segments are found and integrated.
enum class TraceMethod : int
{
  /// Exact patch intersections (Newton to round-off), the exact field along
  /// each segment (polynomial fit to FieldTolerance through exact inversions)
  /// and the integral split at transfer-function breakpoints.
  Exact = 0,
  /// The paper (Wiley et al. 2004, sections 4-6): curved faces tessellated
  /// into N x N triangles, the parameter curve C(t) from ray tangents, the
  /// quadratic functional fit C^c(t) of eq. 13, uniform samples.
  Paper = 1,
  /// Exact segments and field, uniformly sampled like VTK's volume mappers.
  Sampled = 2,
};

struct TraceOptions
{
  TraceMethod Method = TraceMethod::Exact;
  /// Paper: sub-triangles per face edge (N = 20 is the paper's 400 triangles).
  int TessellationLevel = 20;
  /// Paper / Sampled: distance between samples along the ray (world units, > 0).
  double SampleDistance = 0.01;
  /// Exact: absolute accuracy of the field fit along a segment, as a fraction of
  /// the field's range. 1e-7 of the range moves the integral by far less than
  /// 1e-3 even for peaks 1e-3 of the range wide with opacity slopes of 1e3.
  double FieldTolerance = 1e-7;
  /// Exact: absolute tolerance of a ray's RGB and alpha integral, shared out
  /// among its segments by length (so it bounds the whole ray, however many
  /// elements it crosses). 1e-4: the integrator's error control is
  /// conservative (measured errors 20-40x below the request on the paper's
  /// scenes), so 1e-4 delivers a few 1e-6, below the field fit's share on
  /// the paper's scenes; 1e-5 cost 7-13 % more time for no measured change.
  double IntegrationTolerance = 1e-4;
  /// A ray stops once its transmittance drops below this (its remaining
  /// contribution is then below it too).
  double TerminationTransmittance = 1e-6;
};

/// A face crossing along one ray.
struct RayHit
{
  double S;
  int32_t Face;
  float U, V; // owner-patch parameters (float: only used to seed, refined by inversion)
  double DDotN;
  bool Tangent;
};

/// A piece of the ray inside one element.
struct RaySegment
{
  int32_t Element;
  double S0, S1;
  Vec3 Uvw0, Uvw1;
};

/// Per-mesh acceleration data: a BVH over the unique faces, the face kind
/// (flat triangle, or patch) and, for the paper method, face tessellations.
struct TraceScene
{
  const Mesh* M = nullptr;
  BVH Faces;
  std::vector<uint8_t> FaceAffine; ///< 1: the face is a flat triangle (exact, cheap test)
  std::vector<TessellatedPatch> Tessellations; ///< Paper only, per face (empty if affine)
  int TessellationLevel = 0;
  double Size = 1; ///< diagonal of the mesh bounds (scale of the tolerances)
  /// Culling for one render (UpdateCulling; all empty: none). An element whose
  /// field range maps to zero opacity adds nothing to any ray, so it is treated
  /// as empty space: faces between two such elements (or such an element and
  /// the outside) are never tested, and BVH subtrees holding only those are
  /// never entered. The BVH itself is not rebuilt.
  std::vector<uint8_t> ElementVisible; ///< per element: 1 if it may be seen
  std::vector<uint8_t> FaceVisible;    ///< per face: bounds a visible element
  std::vector<uint8_t> NodeVisible;    ///< per BVH node: holds a visible face
  /// Per element bounds on the field's first and second derivatives along a
  /// line (UpdateFieldDerivatives; empty: none), for skipping segments whose end
  /// values show they stay where the opacity is 0.
  std::vector<FieldDerivativeBounds> ElementDerivatives;

  size_t MemoryBytes() const
  {
    size_t t = 0;
    for (const TessellatedPatch& p : this->Tessellations)
    {
      t += p.Verts.capacity() * sizeof(Vec3) + p.RowBoxes.capacity() * sizeof(Box3);
    }
    return this->Faces.MemoryBytes() + this->FaceAffine.capacity() + t +
      this->Tessellations.capacity() * sizeof(TessellatedPatch) + this->ElementVisible.capacity() +
      this->FaceVisible.capacity() + this->NodeVisible.capacity() +
      this->ElementDerivatives.capacity() * sizeof(FieldDerivativeBounds);
  }
};

/// Builds the face BVH. O(n log n); the mesh must outlive the scene.
/// ctx (optional): the face boxes run through ctx->Run (fractions 0..0.1),
/// the BVH checks it (0.1..1). Returns false when cancelled (the scene is then
/// empty and unusable). The scene does not depend on ctx.
inline bool BuildTraceScene(const Mesh& m, TraceScene& scene, BuildContext* ctx = nullptr)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  scene = TraceScene();
  scene.M = &m;
  const int64_t nf = m.NumFaces();
  std::vector<Box3> boxes(static_cast<size_t>(nf));
  scene.FaceAffine.resize(static_cast<size_t>(nf));
  const bool done = run.Run(
    nf,
    [&](int64_t begin, int64_t end)
    {
      for (int64_t f = begin; f < end; ++f)
      {
        const FaceSide o = m.FaceOwner[f];
        scene.FaceAffine[f] = m.IsFaceAffine(o.Element, o.LocalFace) ? 1 : 0;
        boxes[f] = PatchBounds(m.FacePatch(f));
      }
    },
    0.0, 0.1);
  if (done)
  {
    Box3 all;
    for (const Box3& b : boxes)
    {
      all.Add(b);
    }
    scene.Size = all.Empty() ? 1.0 : std::max(Norm(all.Max - all.Min), 1e-300);
    scene.Faces.Build(boxes, 4, &run, 0.1, 1.0);
  }
  if (run.Cancelled)
  {
    scene = TraceScene();
    return false;
  }
  return true;
}

/// Culls the elements whose field bounds (ElementFieldBounds) map to zero
/// opacity, for the renders with this field and transfer function; O(elements
/// + faces + BVH nodes). Images are bit for bit those without culling: such
/// elements' segments are skipped anyway (TraceRay) and the segments of the
/// others are bounded by their own faces, which all stay.
inline void UpdateCulling(TraceScene& scene, const double* fieldBounds, const TransferFunction& tf)
{
  const Mesh& m = *scene.M;
  const int64_t ne = m.NumElements(), nf = m.NumFaces();
  scene.ElementVisible.resize(static_cast<size_t>(ne));
  for (int64_t e = 0; e < ne; ++e)
  {
    scene.ElementVisible[e] =
      tf.IsTransparentOver(fieldBounds[2 * e], fieldBounds[2 * e + 1]) ? 0 : 1;
  }
  scene.FaceVisible.resize(static_cast<size_t>(nf));
  for (int64_t f = 0; f < nf; ++f)
  {
    const int32_t o = m.FaceOwner[f].Element, t = m.FaceOther[f].Element;
    scene.FaceVisible[f] = scene.ElementVisible[o] || (t >= 0 && scene.ElementVisible[t]);
  }
  scene.Faces.MarkNodes(scene.FaceVisible.data(), scene.NodeVisible);
}

/// Back to testing every face (depth and segment counts need every element).
inline void DisableCulling(TraceScene& scene)
{
  scene.ElementVisible.clear();
  scene.FaceVisible.clear();
  scene.NodeVisible.clear();
}

/// Tessellates the curved faces for the paper method (cached per level).
inline void PrepareTessellation(TraceScene& scene, int level)
{
  if (scene.TessellationLevel == level && !scene.Tessellations.empty())
  {
    return;
  }
  const Mesh& m = *scene.M;
  scene.Tessellations.assign(static_cast<size_t>(m.NumFaces()), TessellatedPatch());
  for (int64_t f = 0; f < m.NumFaces(); ++f)
  {
    if (!scene.FaceAffine[f])
    {
      scene.Tessellations[f] = Tessellate(m.FacePatch(f), level);
    }
  }
  scene.TessellationLevel = level;
}

/// Parameter point of a face hit, seen from one side's element.
inline Vec3 HitParam(const Mesh& m, const RayHit& h, bool ownerSide)
{
  const FaceSide& o = m.FaceOwner[h.Face];
  if (ownerSide)
  {
    return FaceParamToTet(o.LocalFace, h.U, h.V);
  }
  const FaceSide& t = m.FaceOther[h.Face];
  const double w[3] = { 1.0 - h.U - h.V, h.U, h.V };
  double v[3] = { 0, 0, 0 };
  for (int k = 0; k < 3; ++k)
  {
    v[m.OtherCorner[3 * h.Face + k]] = w[k];
  }
  return FaceParamToTet(t.LocalFace, v[1], v[2]);
}

/// Parameter point of hit h in element e, if h's face bounds e.
inline bool HitParamIn(const Mesh& m, const RayHit& h, int32_t e, Vec3& uvw)
{
  const bool own = m.FaceOwner[h.Face].Element == e;
  if (!own && m.FaceOther[h.Face].Element != e)
  {
    return false;
  }
  uvw = HitParam(m, h, own);
  return true;
}

/// All face hits of the ray with s in [0, sMax], sorted by s.
inline void CollectHits(
  const TraceScene& scene, const Ray& ray, double sMax, bool tessellated, std::vector<RayHit>& hits)
{
  hits.clear();
  const Mesh& m = *scene.M;
  const WatertightRay wray = MakeWatertightRay(ray); // once per ray, for the flat faces
  const PatchRay pray = MakePatchRay(ray);           // and for the curved ones
  const bool culled = !scene.FaceVisible.empty();
  // Once per ray, not per visited face: PatchHit's member initialisers made
  // this a 384-byte memset per face (8 % of the traversal, 1.31 M scene).
  PatchHit ph[kMaxPatchHits];
  scene.Faces.Traverse(
    ray, 0.0, sMax,
    [&](uint32_t f, double, double)
    {
      int n = 0;
      const BezierTri patch = m.FacePatch(f);
      if (scene.FaceAffine[f])
      {
        n = IntersectFlatTriangle(wray, patch.P[0], patch.P[1], patch.P[2], 0.0, sMax, ph[0]);
      }
      else if (tessellated)
      {
        n = IntersectTessellated(scene.Tessellations[f], ray, 0.0, sMax, ph, kMaxPatchHits);
      }
      else
      {
        n = IntersectPatch(patch, pray, 0.0, sMax, ph, nullptr, true); // box tested by the BVH
      }
      for (int k = 0; k < n; ++k)
      {
        hits.push_back(RayHit{ ph[k].S, static_cast<int32_t>(f), static_cast<float>(ph[k].U),
          static_cast<float>(ph[k].V), ph[k].DDotN, ph[k].Tangent });
      }
    },
    culled ? scene.FaceVisible.data() : nullptr, culled ? scene.NodeVisible.data() : nullptr);
  std::sort(hits.begin(), hits.end(),
    [](const RayHit& a, const RayHit& b) { return a.S < b.S || (a.S == b.S && a.Face < b.Face); });
}

namespace detail_trace
{
/// Is x inside element e (exact inversion, LocateInElement's restarts on
/// curved elements)? Returns the parameters too. guess (optional): Newton's
/// first start, near the wanted preimage.
inline bool Locate(const Mesh& m, int32_t e, const Vec3& x, Vec3& uvw, const Vec3* guess = nullptr)
{
  const BezierTet tet = m.Element(e);
  const InverseResult r = m.IsLinearEdge(e) ? InvertAffine(tet, x) : LocateInElement(tet, x, guess);
  uvw = r.Uvw;
  return r.Status == InverseStatus::Inside;
}
} // namespace detail_trace

/// Cuts the ray into segments, one element each, from sorted hits.
/// groupTol: hits within it (ray units) are one crossing (edges, vertices).
/// sEnd: where the ray ends (a depth-buffer limit): segments are clipped
/// there. The hits must cover the whole ray, beyond sEnd too.
/// visible (optional, TraceScene::ElementVisible): elements with 0 are empty
/// space, as outside the mesh (the hits then need only the visible faces).
/// A segment starts and ends at hits on its own element's faces (where the
/// group holds several, the first exit and the last entry), never at another
/// face's hit in the same group: so hits of faces that culling leaves out
/// cannot move it, and consecutive segments at an edge or a vertex overlap or
/// leave a gap of at most groupTol there (in practice the faces' round-off).
inline void BuildSegments(const Mesh& m, const Ray& ray, const std::vector<RayHit>& hits,
  double groupTol, std::vector<RaySegment>& segs, double sEnd = 1e300,
  const uint8_t* visible = nullptr)
{
  segs.clear();
  const size_t nh = hits.size();
  if (nh == 0)
  {
    return;
  }
  // Small fixed-size per-group tallies: a group holds the faces around one
  // point of the ray (a vertex has rarely more than ~30 faces around it).
  struct Tally
  {
    int32_t Element;
    int Net;
    bool HaveParam;
    Vec3 Param;  // parameters where the ray enters this element in this group
    double S;    // ... and the ray parameter there
    double Last; // the last hit of this group on one of its faces
  };
  std::vector<Tally> tally;
  tally.reserve(32);
  int32_t current = -1;
  bool known = false; // before the first group the state is unknown (camera may be inside)
  double sPrev = 0;
  Vec3 uvwPrev;
  bool haveUvwPrev = false;
  size_t grazePrev = nh; // a grazing hit of the previous group (nh: none)

  size_t i = 0;
  while (i < nh)
  {
    size_t j = i + 1;
    while (j < nh && hits[j].S - hits[i].S <= groupTol)
    {
      ++j;
    }
    const double sGroup = hits[i].S;
    tally.clear();
    auto add = [&](int32_t e, int d, bool haveParam, const Vec3& p, double s)
    {
      if (e < 0)
      {
        return;
      }
      for (Tally& t : tally)
      {
        if (t.Element == e)
        {
          t.Net += d;
          if (d > 0 && haveParam)
          {
            t.HaveParam = true;
            t.Param = p;
            t.S = s;
          }
          t.Last = s;
          return;
        }
      }
      tally.push_back(Tally{ e, d, d > 0 && haveParam, p, s, s });
    };
    for (size_t k = i; k < j; ++k)
    {
      const RayHit& h = hits[k];
      if (h.Tangent)
      {
        continue; // grazing: touches, does not cross
      }
      int32_t owner = m.FaceOwner[h.Face].Element;
      int32_t other = m.FaceOther[h.Face].Element;
      if (visible)
      {
        owner = visible[owner] ? owner : -1;
        other = other >= 0 && visible[other] ? other : -1;
      }
      if (h.DDotN < 0) // into the owner
      {
        add(owner, +1, owner >= 0, owner >= 0 ? HitParam(m, h, true) : Vec3(), h.S);
        add(other, -1, false, Vec3(), h.S);
      }
      else
      {
        add(owner, -1, false, Vec3(), h.S);
        add(other, +1, true, other >= 0 ? HitParam(m, h, false) : Vec3(), h.S);
      }
    }
    // Which element was the ray in before this group? Trust the exits when
    // the state is unknown (first group: the origin may be inside the mesh).
    int32_t before = current;
    if (!known || current < 0)
    {
      int32_t exited = -1;
      int count = 0;
      for (const Tally& t : tally)
      {
        if (t.Net < 0)
        {
          exited = t.Element;
          ++count;
        }
      }
      // Only if the ray really was in that element: at edges and vertices
      // where curved faces meet, the counts of one group can be off by one,
      // and one inversion settles it. There (a group of several faces) every
      // element of the group is a candidate, so a ray leaving through a
      // vertex from inside (counts inconclusive) keeps its segment. A segment
      // from the ray's origin also needs the origin inside: where faces are
      // tessellated (the paper's method) the true element can bulge across the
      // ray with no hit on its tessellation.
      const double s0 = known ? sPrev : 0.0;
      const Vec3 mid = ray.Origin + (0.5 * (s0 + sGroup)) * ray.Direction;
      Vec3 uvw;
      int32_t found = -1;
      if (sGroup > s0)
      {
        if (count == 1 && detail_trace::Locate(m, exited, mid, uvw))
        {
          found = exited;
        }
        for (size_t t = 0; found < 0 && j - i > 1 && t < tally.size(); ++t)
        {
          if (tally[t].Element != exited && detail_trace::Locate(m, tally[t].Element, mid, uvw))
          {
            found = tally[t].Element;
          }
        }
        if (found >= 0 && !known && !detail_trace::Locate(m, found, ray.Origin, uvw))
        {
          found = -1;
        }
      }
      if (found >= 0)
      {
        before = found;
        haveUvwPrev = false;
        sPrev = s0;
        // Entered where the previous group grazed one of its faces (no
        // crossing counted there): that hit's parameters, as at an exit.
        if (known && grazePrev < nh && HitParamIn(m, hits[grazePrev], found, uvwPrev))
        {
          haveUvwPrev = true;
          sPrev = hits[grazePrev].S;
        }
      }
    }
    // Where the ray leaves `before`: the group's first crossing of one of its
    // faces. A grazing hit from inside leaves nothing, but where the segment
    // ends there anyway its parameters are the end parameters: its s is
    // ill-conditioned, and the ray point there may lie outside the element.
    bool haveExit = false, haveGraze = false;
    double sExit = sGroup;
    Vec3 uvwExit;
    for (size_t k = i; k < j && before >= 0 && !haveExit; ++k)
    {
      const RayHit& h = hits[k];
      if ((!h.Tangent || !haveGraze) && HitParamIn(m, h, before, uvwExit))
      {
        sExit = h.S;
        haveExit = !h.Tangent;
        haveGraze = h.Tangent;
      }
    }
    // After the group: the element with a net entry, if exactly one.
    int32_t after = -1;
    int entered = 0;
    for (const Tally& t : tally)
    {
      if (t.Net > 0)
      {
        ++entered;
        after = t.Element;
      }
    }
    if (entered > 1)
    {
      after = -1;
    }
    else if (entered == 0)
    {
      // Touching only (e.g. a ray grazing an edge from inside keeps its element).
      bool stillIn = before >= 0;
      for (const Tally& t : tally)
      {
        if (t.Element == before && t.Net < 0)
        {
          stillIn = false;
        }
      }
      after = stillIn ? before : -1;
    }
    // Several net entries are ambiguous, and at an edge or a vertex (a group of
    // several faces) the counts of curved faces meeting there can be off, e.g.
    // a ray through a mesh vertex from outside may count as entering: in both
    // cases one inversion in the middle of the next interval settles it.
    if (entered > 1 || j - i > 1)
    {
      const double sNext = j < nh ? hits[j].S : sGroup + groupTol * 1e3;
      const Vec3 mid = ray.Origin + (0.5 * (sGroup + sNext)) * ray.Direction;
      Vec3 uvwMid;
      if (entered > 1 ||
        (sNext > sGroup && !(after >= 0 && detail_trace::Locate(m, after, mid, uvwMid))))
      {
        after = -1;
        for (const Tally& t : tally)
        {
          if (detail_trace::Locate(m, t.Element, mid, uvwMid))
          {
            after = t.Element;
            break;
          }
        }
      }
    }
    if (before >= 0 && !haveExit && after == before && j < nh)
    {
      // Other elements' faces only, and the ray goes on in `before` (one
      // inversion checks: counts across a glancing face can be wrong): not a
      // crossing of this segment (a neighbour's face within round-off, or
      // one that culling leaves out), so the segment goes on unsplit.
      const Vec3 mid = ray.Origin + (0.5 * (hits[j - 1].S + hits[j].S)) * ray.Direction;
      Vec3 uvwMid;
      if (detail_trace::Locate(m, before, mid, uvwMid))
      {
        known = true;
        i = j;
        continue;
      }
    }
    if (before >= 0 && sExit > sPrev)
    {
      RaySegment seg;
      seg.Element = before;
      seg.S0 = sPrev;
      seg.S1 = sExit;
      if (!haveUvwPrev)
      {
        detail_trace::Locate(m, before, ray.Origin + seg.S0 * ray.Direction, seg.Uvw0);
      }
      else
      {
        seg.Uvw0 = uvwPrev;
      }
      if (haveExit || haveGraze)
      {
        seg.Uvw1 = uvwExit;
      }
      else if (!detail_trace::Locate(m, before, ray.Origin + seg.S1 * ray.Direction, seg.Uvw1) &&
        MinWeight(seg.Uvw1) < -1e-9 && MinWeight(seg.Uvw0) >= -1e-9)
      {
        // No exit on this element's faces and the end point far outside it:
        // with tessellated faces (the paper's method) the hits and the true
        // elements can disagree about the element after a vertex (Testing/
        // Fuzz/corpus/regress-paper-exit-outside-*). End on its boundary.
        seg.Uvw1 = ClipToElement(seg.Uvw0, seg.Uvw1);
      }
      segs.push_back(seg);
    }
    // A contact that enters and leaves at once from outside (a ray touching an
    // edge or a vertex of the mesh): a zero-length segment, so that a point
    // sample there (the cutter) is inside; it adds nothing to an integral.
    if (before < 0 && !tally.empty())
    {
      bool touching = true;
      for (const Tally& t : tally)
      {
        touching = touching && t.Net == 0;
      }
      for (const Tally& t : tally)
      {
        if (touching && t.HaveParam)
        {
          RaySegment seg;
          seg.Element = t.Element;
          seg.S0 = seg.S1 = t.S;
          seg.Uvw0 = seg.Uvw1 = t.Param;
          segs.push_back(seg);
          break;
        }
      }
    }
    // The next segment starts at its element's entry hit (or, entered by no
    // hit of this group, at the last hit on one of its faces).
    current = after;
    known = true;
    sPrev = hits[j - 1].S;
    haveUvwPrev = false;
    grazePrev = nh;
    for (size_t k = i; k < j && grazePrev == nh; ++k)
    {
      grazePrev = hits[k].Tangent ? k : nh;
    }
    for (const Tally& t : tally)
    {
      if (t.Element == after)
      {
        sPrev = t.HaveParam ? t.S : t.Last;
        uvwPrev = t.Param;
        haveUvwPrev = t.HaveParam;
      }
    }
    i = j;
  }
  // Clip at sEnd. The hits cover the whole ray, so the element the ray is in
  // at sEnd is known by counting (hits only up to sEnd would leave a camera
  // inside an element with no hit at all before sEnd).
  if (sEnd < 1e300)
  {
    size_t keep = 0;
    while (keep < segs.size() && segs[keep].S0 < sEnd)
    {
      RaySegment& sg = segs[keep++];
      if (sg.S1 > sEnd)
      {
        const double a = (sEnd - sg.S0) / (sg.S1 - sg.S0);
        const Vec3 u1 = sg.Uvw1;
        sg.S1 = sEnd;
        Vec3& p = sg.Uvw1;
        // Newton first from between the segment's end parameters: the point is
        // on the segment (from the affine guess alone, regress-exact-clip-not-in-
        // element found a spurious preimage, weight -0.49, for a point whose true
        // weights are all >= 0.027).
        const Vec3 guess = sg.Uvw0 + a * (u1 - sg.Uvw0);
        const Vec3 x = ray.Origin + sEnd * ray.Direction;
        if (!detail_trace::Locate(m, sg.Element, x, p, &guess) && MinWeight(p) < -1e-9)
        {
          // Far from the true element (tessellated faces, the paper's method):
          // between the segment's end parameters, so inside, by convexity.
          p = guess;
        }
      }
    }
    segs.resize(keep);
  }
}

/// Ray tangents carried into parameter space at both ends of a segment:
/// w = J^{-1} d (parameter units per unit of the ray parameter s). False if a
/// Jacobian is singular.
inline bool ParameterTangents(
  const BezierTet& tet, const Vec3& dir, const Vec3& u0, const Vec3& u1, Vec3& w0, Vec3& w1)
{
  const bool ok0 = SolveJacobianCramer(EvalJacobian(tet, u0), dir, w0);
  const bool ok1 = SolveJacobianCramer(EvalJacobian(tet, u1), dir, w1);
  return ok0 && ok1;
}

/// The paper's parameter curve C(t) (section 5.2, step 3): control points
/// u0, b, u1 with b the midpoint of the closest points of the tangent lines
/// u0 + a w0 and u1 + c w1 (w0, w1 from ParameterTangents).
inline Vec3 ParameterCurveControl(const Vec3& u0, const Vec3& u1, const Vec3& w0, const Vec3& w1)
{
  // Closest points of two lines p + a w0, q + c w1.
  const Vec3 r = u0 - u1;
  const double A = Dot(w0, w0), B = Dot(w0, w1), C = Dot(w1, w1);
  const double D = Dot(w0, r), E = Dot(w1, r);
  const double den = A * C - B * B;
  if (!(den > 1e-14 * A * C))
  {
    return 0.5 * (u0 + u1); // parallel tangents: the segment is straight in parameter space
  }
  const double a = (B * E - C * D) / den;
  const double c = (A * E - B * D) / den;
  const Vec3 g0 = u0 + a * w0;
  const Vec3 g1 = u1 + c * w1;
  return 0.5 * (g0 + g1);
}

/// ParameterCurveControl from the element (b = the straight midpoint if a
/// Jacobian is singular).
inline void ParameterCurve(
  const BezierTet& tet, const Vec3& dir, const Vec3& u0, const Vec3& u1, Vec3& b)
{
  Vec3 w0, w1;
  b = ParameterTangents(tet, dir, u0, u1, w0, w1) ? ParameterCurveControl(u0, u1, w0, w1)
                                                  : 0.5 * (u0 + u1);
}

/// The cubic Hermite curve in parameter space with end points u0, u1 and end
/// derivatives d0, d1 (per unit t): the predictor of the exact field's
/// inversions. It matches the parameter curve to fourth order where the
/// paper's quadratic matches to second, so Newton starts about 40x closer and
/// needs ~2 steps instead of ~3 (Figure 8: mean first step 7e-6 against 2.6e-4).
inline Vec3 HermiteCurve(const Vec3& u0, const Vec3& d0, const Vec3& u1, const Vec3& d1, double t)
{
  const double s = 1 - t;
  return ((1 + 2 * t) * s * s) * u0 + (t * s * s) * d0 + (t * t * (3 - 2 * t)) * u1 -
    (t * t * s) * d1;
}

/// Point of the quadratic Bezier curve with control points a, b, c.
inline Vec3 QuadraticCurve(const Vec3& a, const Vec3& b, const Vec3& c, double t)
{
  const double s = 1 - t;
  return (s * s) * a + (2 * s * t) * b + (t * t) * c;
}

/// Statistics of one ray (summed by the caller for diagnostics).
struct TraceStats
{
  int64_t Hits = 0;
  int64_t Segments = 0;
  int64_t SkippedSegments = 0; ///< zero opacity over the element's field range
  int64_t FieldEvaluations = 0;
  int64_t FitFailures = 0; ///< fits that needed subdivision
};

/// A piece of a segment waiting on TraceRay's split stack (segments whose
/// field does not fit one polynomial are halved, at most 12 times).
struct SegmentPiece
{
  RaySegment Seg;
  int Depth;
};

/// Per-ray scratch space (one per thread).
struct TraceScratch
{
  std::vector<RayHit> Hits;
  std::vector<RaySegment> Segments;
  SegmentPiece Pieces[32]; // here, not on TraceRay's stack: its Vec3s zero on construction
};

/// What FieldAlongSegment found.
enum class FieldFit
{
  Fitted,       ///< poly holds the field to the tolerance
  NotConverged, ///< the field needs a higher degree: split the segment
  Transparent,  ///< nothing to integrate: the field provably stays where the opacity
                ///< is 0, or (paper method) the segment fails the step-4 inside test
};

/// The field of element e along a segment as a polynomial in t in [0, 1].
/// Linear-edge elements: exact quadratic. Paper method: eq. 13's quadratic.
/// Exact method: a polynomial fit to absTol through exact inversions
/// warm-started on the cubic Hermite parameter curve (HermiteCurve). First,
/// one inversion at t = 1/2 and the end slopes give a quartic and an error
/// estimate (how far the ends' cubic Hermite misses the sample); when the
/// quartic, widened by twice that estimate, stays where the opacity is 0, the
/// segment is skipped without further work (Figure 8: half of the segments
/// that get here; TraceRay's derivative bounds skip 45 % of all before).
inline FieldFit FieldAlongSegment(const Mesh& m, const double* fieldCoeffs, const Ray& ray,
  const RaySegment& seg, TraceMethod method, double absTol, const TransferFunction* tf,
  BernsteinPoly& poly, TraceStats& stats)
{
  const int32_t e = seg.Element;
  const double* c = fieldCoeffs + 10 * static_cast<int64_t>(e);
  const double f0 = EvalScalar(c, seg.Uvw0);
  const double f1 = EvalScalar(c, seg.Uvw1);
  if (m.IsLinearEdge(e))
  {
    // Affine map: parameters are linear in t, the field is exactly quadratic.
    const double fm = EvalScalar(c, 0.5 * (seg.Uvw0 + seg.Uvw1));
    poly = FromQuadratic(f0, 2 * fm - 0.5 * (f0 + f1), f1);
    stats.FieldEvaluations += 3;
    return FieldFit::Fitted;
  }
  const BezierTet tet = m.Element(e);
  Vec3 w0, w1;
  const bool haveTangents = ParameterTangents(tet, ray.Direction, seg.Uvw0, seg.Uvw1, w0, w1);
  if (method == TraceMethod::Paper)
  {
    const Vec3 b = haveTangents ? ParameterCurveControl(seg.Uvw0, seg.Uvw1, w0, w1)
                                : 0.5 * (seg.Uvw0 + seg.Uvw1);
    // Section 5.2 step 4: a segment whose curve midpoint lies outside the
    // standard tetrahedron is outside the element. The curve itself is only
    // the paper's estimate: a segment running near a face of a twisted element
    // had its midpoint at 1.6e-4 outside while the true one is 1.3e-3 inside
    // (Figure 8, pixel (179, 274): a whole pixel lost at 1e-6), so only a
    // midpoint more than 1e-2 outside (parameter units) is taken as outside.
    const Vec3 mid = QuadraticCurve(seg.Uvw0, b, seg.Uvw1, 0.5);
    const double tol = 1e-2;
    if (mid.x < -tol || mid.y < -tol || mid.z < -tol || mid.x + mid.y + mid.z > 1 + tol)
    {
      return FieldFit::Transparent;
    }
    const double fm = EvalScalar(c, mid);
    poly = FromQuadratic(f0, 2 * fm - 0.5 * (f0 + f1), f1);
    stats.FieldEvaluations += 3;
    return FieldFit::Fitted;
  }
  const LocalTet local = MakeLocalTet(tet);
  const Vec3 x0 = ray.Origin + seg.S0 * ray.Direction;
  const Vec3 dx = (seg.S1 - seg.S0) * ray.Direction;
  InverseOptions io;
  io.OutsideBox = 0.5;
  const double ds = seg.S1 - seg.S0;
  const Vec3 d0 = ds * w0, d1 = ds * w1; // parameter-curve derivatives per unit t
  // FitAdaptive keeps its own samples (its grids are nested); only t = 1/2,
  // the pre-check's sample and a node of every grid, is kept here.
  double halfValue = 0;
  bool haveHalf = false;
  auto field = [&](double t) -> double
  {
    if (t <= 0)
    {
      return f0;
    }
    if (t >= 1)
    {
      return f1;
    }
    if (t == 0.5 && haveHalf)
    {
      return halfValue;
    }
    const Vec3 guess = haveTangents ? HermiteCurve(seg.Uvw0, d0, seg.Uvw1, d1, t)
                                    : (1 - t) * seg.Uvw0 + t * seg.Uvw1;
    const Vec3 x = x0 + t * dx;
    ++stats.FieldEvaluations;
    Vec3 uvw;
    double v;
    if (InvertNear(local, x, guess, uvw))
    {
      v = EvalScalar(c, uvw);
    }
    else
    {
      // Inside the element by construction; a Failed inversion (never seen
      // on valid elements) falls back to the predictor rather than to garbage.
      const InverseResult r = LocateInElement(tet, x, &guess, io);
      v = EvalScalar(c, r.Status == InverseStatus::Failed ? guess : r.Uvw);
    }
    if (t == 0.5)
    {
      halfValue = v;
      haveHalf = true;
    }
    return v;
  };
  if (tf && haveTangents)
  {
    // Transparency pre-check for one inversion: the end values and slopes
    // (the slopes come with the tangents) and the value at t = 1/2 give the
    // quartic through all five; the cubic Hermite of the ends alone misses
    // f(1/2) by delta, a fresh sample's measure of what the ends do not tell.
    const double g0 = Dot(EvalScalarGradientParam(c, seg.Uvw0), d0);
    const double g1 = Dot(EvalScalarGradientParam(c, seg.Uvw1), d1);
    const double fm = field(0.5);
    const double delta = std::fabs(0.5 * (f0 + f1) + 0.125 * (g0 - g1) - fm);
    BernsteinPoly p4;
    p4.Degree = 4;
    p4.C[0] = f0;
    p4.C[1] = f0 + 0.25 * g0;
    p4.C[3] = f1 - 0.25 * g1;
    p4.C[4] = f1;
    p4.C[2] = (16 * fm - p4.C[0] - 4 * p4.C[1] - 4 * p4.C[3] - p4.C[4]) / 6;
    double lo, hi;
    CoefficientBounds(p4, lo, hi);
    const double margin = 2 * delta + absTol;
    if (tf->IsTransparentOver(lo - margin, hi + margin))
    {
      return FieldFit::Transparent;
    }
  }
  const FitResult fit = FitAdaptive(field, absTol, kMaxPolyDegree);
  poly = fit.P;
  return fit.Converged ? FieldFit::Fitted : FieldFit::NotConverged;
}

/// TraceRay's fieldBounds: per element the min and max of the field's 10
/// Bezier coefficients (by the convex hull property they bound the field).
inline void ElementFieldBounds(const std::vector<double>& coeffs, std::vector<double>& bounds)
{
  const size_t ne = coeffs.size() / 10;
  bounds.resize(2 * ne);
  for (size_t e = 0; e < ne; ++e)
  {
    const auto c = coeffs.begin() + 10 * e;
    bounds[2 * e] = *std::min_element(c, c + 10);
    bounds[2 * e + 1] = *std::max_element(c, c + 10);
  }
}

/// TraceScene::ElementDerivatives: ElementDerivativeBounds of the field for
/// every element (~1.5 us for a curved one). ctx (optional) runs the loop,
/// possibly in parallel (elements are independent); cancelled: the bounds are
/// left empty (none) and false is returned.
inline bool UpdateFieldDerivatives(
  TraceScene& scene, const std::vector<double>& coeffs, BuildContext* ctx = nullptr)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  const Mesh& m = *scene.M;
  scene.ElementDerivatives.resize(static_cast<size_t>(m.NumElements()));
  const bool done = run.Run(
    m.NumElements(),
    [&](int64_t begin, int64_t end)
    {
      for (int64_t e = begin; e < end; ++e)
      {
        scene.ElementDerivatives[e] = ElementDerivativeBounds(m.Element(e), coeffs.data() + 10 * e);
      }
    },
    0.0, 1.0);
  if (!done)
  {
    scene.ElementDerivatives.clear();
  }
  return done;
}

/// Integrates one ray front to back into premultiplied rgba (rgba[3] = 1 - T).
/// fieldRange: per-element min/max of the field's Bezier coefficients (2 per
/// element), used to skip elements whose values map to zero opacity.
inline void TraceRay(const TraceScene& scene, const double* fieldCoeffs, const double* fieldBounds,
  double fieldScale, const TransferFunction& tf, const Ray& ray, const TraceOptions& opt,
  TraceScratch& scratch, double rgba[4], double* firstHit, TraceStats& stats, double sMax = 1e300)
{
  rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
  if (firstHit)
  {
    *firstHit = -1;
  }
  const Mesh& m = *scene.M;
  const double dirLen = Norm(ray.Direction);
  if (!(dirLen > 0))
  {
    return;
  }
  // All hits, also beyond sMax: segments are clipped there (BuildSegments).
  CollectHits(scene, ray, 1e300, opt.Method == TraceMethod::Paper, scratch.Hits);
  stats.Hits += static_cast<int64_t>(scratch.Hits.size());
  // Hits closer than 1e-10 of the mesh size are one crossing.
  const uint8_t* visible = scene.ElementVisible.empty() ? nullptr : scene.ElementVisible.data();
  BuildSegments(m, ray, scratch.Hits, 1e-10 * scene.Size / dirLen, scratch.Segments, sMax, visible);
  double T = 1.0;
  const double absTol = opt.FieldTolerance * fieldScale;
  // The integration budget per unit length (world units): each segment gets
  // its share, so the tolerances of all segments add up to the ray's.
  // Segments of elements that are transparent throughout take no share, so
  // culling them (UpdateCulling, after which every segment is visible)
  // changes no bit.
  auto invisible = [&](int32_t e)
  {
    const double* fb = fieldBounds + 2 * static_cast<int64_t>(e);
    return visible ? !visible[e] : tf.IsTransparentOver(fb[0], fb[1]);
  };
  double totalLength = 0;
  for (const RaySegment& seg : scratch.Segments)
  {
    if (!invisible(seg.Element))
    {
      totalLength += (seg.S1 - seg.S0) * dirLen;
    }
  }
  const double tolPerLength = totalLength > 0 ? opt.IntegrationTolerance / totalLength : 0.0;
  SegmentPiece* stack = scratch.Pieces;
  for (const RaySegment& seg : scratch.Segments)
  {
    ++stats.Segments;
    if (firstHit && *firstHit < 0)
    {
      *firstHit = seg.S0 * dirLen;
    }
    const double len = (seg.S1 - seg.S0) * dirLen;
    if (len <= 0 || invisible(seg.Element))
    {
      ++stats.SkippedSegments;
      continue;
    }
    if (!scene.ElementDerivatives.empty() && opt.Method != TraceMethod::Paper)
    {
      // Nothing to do when the opacity is 0 wherever f can be (no inversion
      // needed): |f'| <= G along the segment keeps f within (f0 + f1 -+ G len)
      // / 2, and |f''| <= K within K len^2 / 8 of the chord from f0 to f1.
      const double* c = fieldCoeffs + 10 * static_cast<int64_t>(seg.Element);
      const double* fb = fieldBounds + 2 * static_cast<int64_t>(seg.Element);
      const FieldDerivativeBounds& db = scene.ElementDerivatives[seg.Element];
      const double f0 = EvalScalar(c, seg.Uvw0), f1 = EvalScalar(c, seg.Uvw1);
      const double mid = 0.5 * (f0 + f1);
      const double half = 0.5 * db.Slope * len + absTol;
      const double bow = 0.125 * db.Curvature * len * len + absTol;
      const double lo = std::max(std::max(fb[0], mid - half), std::min(f0, f1) - bow);
      const double hi = std::min(std::min(fb[1], mid + half), std::max(f0, f1) + bow);
      if (lo <= hi && tf.IsTransparentOver(lo, hi))
      {
        ++stats.SkippedSegments;
        continue;
      }
    }
    // Split segments whose field does not fit one polynomial (steep layers).
    int top = 0;
    stack[top++] = SegmentPiece{ seg, 0 };
    while (top > 0)
    {
      const SegmentPiece p = stack[--top];
      BernsteinPoly poly;
      const FieldFit fit =
        FieldAlongSegment(m, fieldCoeffs, ray, p.Seg, opt.Method, absTol, &tf, poly, stats);
      if (fit == FieldFit::Transparent)
      {
        ++stats.SkippedSegments;
        continue;
      }
      if (fit == FieldFit::NotConverged && p.Depth < 12 && top + 2 <= 32)
      {
        ++stats.FitFailures;
        // Halve in s; the middle parameters by inversion from the curve guess.
        RaySegment a = p.Seg, b = p.Seg;
        const double sm = 0.5 * (p.Seg.S0 + p.Seg.S1);
        const BezierTet tet = m.Element(p.Seg.Element);
        Vec3 ctl;
        ParameterCurve(tet, ray.Direction, p.Seg.Uvw0, p.Seg.Uvw1, ctl);
        const Vec3 guess = QuadraticCurve(p.Seg.Uvw0, ctl, p.Seg.Uvw1, 0.5);
        const InverseResult r = LocateInElement(tet, ray.Origin + sm * ray.Direction, &guess);
        const Vec3 um = r.Status == InverseStatus::Failed ? guess : r.Uvw;
        a.S1 = sm;
        a.Uvw1 = um;
        b.S0 = sm;
        b.Uvw0 = um;
        stack[top++] = SegmentPiece{ b, p.Depth + 1 }; // far half below: processed second
        stack[top++] = SegmentPiece{ a, p.Depth + 1 };
        continue;
      }
      const double plen = (p.Seg.S1 - p.Seg.S0) * dirLen;
      // This piece's share of the ray's budget. What it adds is scaled by the
      // transmittance in front of it, so its own tolerance may grow as 1 / T
      // (capped: the integrator's error control stays meaningful).
      const double segTol =
        std::min(1e-2, std::max(1e-15, tolPerLength * plen) / std::max(T, 1e-300));
      const SegmentResult r = opt.Method == TraceMethod::Exact
        ? IntegrateSegmentExact(poly, plen, tf, segTol)
        : IntegrateSegmentSampled(poly, plen, tf, opt.SampleDistance);
      Composite(rgba, T, r);
      if (T < opt.TerminationTransmittance)
      {
        return;
      }
    }
  }
}

} // namespace cq

#endif
