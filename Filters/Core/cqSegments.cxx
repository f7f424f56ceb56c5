// SPDX-License-Identifier: BSD-3-Clause
#include "cqSegments.h"

#include "cqFlatTriangle.h"
#include "cqIntersectPatch.h"
#include "cqTessellation.h"

#include <algorithm>

namespace cq
{

void CollectHits(const TraceScene& scene, const Ray& ray, double sMax, bool tessellated,
  std::vector<RayHit>& hits, const CullMasks* culling)
{
  hits.clear();
  const Mesh& m = *scene.M;
  const WatertightRay wray = MakeWatertightRay(ray); // once per ray, for the flat faces
  const PatchRay pray = MakePatchRay(ray);           // and for the curved ones
  const bool culled = culling && culling->Active();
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
    culled ? culling->Face.data() : nullptr, culled ? culling->Node.data() : nullptr);
  std::sort(hits.begin(), hits.end(),
    [](const RayHit& a, const RayHit& b) { return a.S < b.S || (a.S == b.S && a.Face < b.Face); });
}

// BuildSegments' steps, file-local.
namespace
{
/// Is x inside element e (exact inversion, LocateInElement's restarts on
/// curved elements)? Returns the parameters too. guess (optional): Newton's
/// first start, near the wanted preimage.
bool Locate(const Mesh& m, int32_t e, const Vec3& x, Vec3& uvw, const Vec3* guess = nullptr)
{
  const BezierTet tet = m.Element(e);
  const InverseResult r = m.IsLinearEdge(e) ? InvertAffine(tet, x) : LocateInElement(tet, x, guess);
  uvw = r.Uvw;
  return r.Status == InverseStatus::Inside;
}

/// One element's count in a group of hits: the faces around one point of the
/// ray (a vertex has rarely more than ~30 faces around it).
struct Tally
{
  int32_t Element;
  int Net;
  bool HaveParam;
  Vec3 Param;  // parameters where the ray enters this element in this group
  double S;    // ... and the ray parameter there
  double Last; // the last hit of this group on one of its faces
};

/// BuildSegments' state as it walks the groups of hits front to back.
struct SegmentWalk
{
  const Mesh& M;
  const Ray& R;
  const std::vector<RayHit>& Hits;
  const uint8_t* Visible;
  std::vector<RaySegment>& Segs;
  std::vector<Tally> Group;
  int32_t Current = -1;
  bool Known = false; // before the first group the state is unknown (camera may be inside)
  double SPrev = 0;
  Vec3 UvwPrev;
  bool HaveUvwPrev = false;
  size_t GrazePrev; // a grazing hit of the previous group (Hits.size(): none)

  Vec3 At(double s) const { return this->R.Origin + s * this->R.Direction; }
};

/// Where the ray leaves an element in a group: the hit and its parameters.
struct GroupExit
{
  bool HaveExit = false;  // a crossing of one of the element's faces
  bool HaveGraze = false; // only a grazing hit of one
  double S;
  Vec3 Uvw;
};

/// Entries minus exits per element over hits [i, j).
void TallyGroup(SegmentWalk& w, size_t i, size_t j)
{
  w.Group.clear();
  auto add = [&](int32_t e, int d, bool haveParam, const Vec3& p, double s)
  {
    if (e < 0)
    {
      return;
    }
    for (Tally& t : w.Group)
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
    w.Group.push_back(Tally{ e, d, d > 0 && haveParam, p, s, s });
  };
  for (size_t k = i; k < j; ++k)
  {
    const RayHit& h = w.Hits[k];
    if (h.Tangent)
    {
      continue; // grazing: touches, does not cross
    }
    int32_t owner = w.M.FaceOwner[h.Face].Element;
    int32_t other = w.M.FaceOther[h.Face].Element;
    if (w.Visible)
    {
      owner = w.Visible[owner] ? owner : -1;
      other = other >= 0 && w.Visible[other] ? other : -1;
    }
    if (h.DDotN < 0) // into the owner
    {
      add(owner, +1, owner >= 0, owner >= 0 ? HitParam(w.M, h, true) : Vec3(), h.S);
      add(other, -1, false, Vec3(), h.S);
    }
    else
    {
      add(owner, -1, false, Vec3(), h.S);
      add(other, +1, true, other >= 0 ? HitParam(w.M, h, false) : Vec3(), h.S);
    }
  }
}

/// Which element was the ray in before the group [i, j) at sGroup? Trusts
/// the exits when the state is unknown (first group: the origin may be inside
/// the mesh); a found element also sets where its segment starts.
int32_t ElementBefore(SegmentWalk& w, size_t i, size_t j, double sGroup)
{
  const size_t nh = w.Hits.size();
  int32_t before = w.Current;
  if (w.Known && w.Current >= 0)
  {
    return before;
  }
  int32_t exited = -1;
  int count = 0;
  for (const Tally& t : w.Group)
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
  const double s0 = w.Known ? w.SPrev : 0.0;
  const Vec3 mid = w.At(0.5 * (s0 + sGroup));
  Vec3 uvw;
  int32_t found = -1;
  if (sGroup > s0)
  {
    if (count == 1 && Locate(w.M, exited, mid, uvw))
    {
      found = exited;
    }
    for (size_t t = 0; found < 0 && j - i > 1 && t < w.Group.size(); ++t)
    {
      if (w.Group[t].Element != exited && Locate(w.M, w.Group[t].Element, mid, uvw))
      {
        found = w.Group[t].Element;
      }
    }
    if (found >= 0 && !w.Known && !Locate(w.M, found, w.R.Origin, uvw))
    {
      found = -1;
    }
  }
  if (found >= 0)
  {
    before = found;
    w.HaveUvwPrev = false;
    w.SPrev = s0;
    // Entered where the previous group grazed one of its faces (no
    // crossing counted there): that hit's parameters, as at an exit.
    if (w.Known && w.GrazePrev < nh && HitParamIn(w.M, w.Hits[w.GrazePrev], found, w.UvwPrev))
    {
      w.HaveUvwPrev = true;
      w.SPrev = w.Hits[w.GrazePrev].S;
    }
  }
  return before;
}

/// Where the ray leaves `before` in the group: its first crossing of one of
/// the element's faces. A grazing hit from inside leaves nothing, but where
/// the segment ends there anyway its parameters are the end parameters: its s
/// is ill-conditioned, and the ray point there may lie outside the element.
GroupExit FindExit(const SegmentWalk& w, size_t i, size_t j, int32_t before, double sGroup)
{
  GroupExit x;
  x.S = sGroup;
  for (size_t k = i; k < j && before >= 0 && !x.HaveExit; ++k)
  {
    const RayHit& h = w.Hits[k];
    if ((!h.Tangent || !x.HaveGraze) && HitParamIn(w.M, h, before, x.Uvw))
    {
      x.S = h.S;
      x.HaveExit = !h.Tangent;
      x.HaveGraze = h.Tangent;
    }
  }
  return x;
}

/// The element after the group: the one with a net entry, if exactly one.
int32_t ElementAfter(
  const SegmentWalk& w, size_t i, size_t j, int32_t before, double sGroup, double groupTol)
{
  const size_t nh = w.Hits.size();
  int32_t after = -1;
  int entered = 0;
  for (const Tally& t : w.Group)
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
    for (const Tally& t : w.Group)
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
    const double sNext = j < nh ? w.Hits[j].S : sGroup + groupTol * 1e3;
    const Vec3 mid = w.At(0.5 * (sGroup + sNext));
    Vec3 uvwMid;
    if (entered > 1 || (sNext > sGroup && !(after >= 0 && Locate(w.M, after, mid, uvwMid))))
    {
      after = -1;
      for (const Tally& t : w.Group)
      {
        if (Locate(w.M, t.Element, mid, uvwMid))
        {
          after = t.Element;
          break;
        }
      }
    }
  }
  return after;
}

/// Other elements' faces only, and the ray goes on in `before` (one
/// inversion checks: counts across a glancing face can be wrong): not a
/// crossing of this segment (a neighbour's face within round-off, or one
/// that culling leaves out), so the segment goes on unsplit.
bool GoesOnUnsplit(
  const SegmentWalk& w, size_t j, int32_t before, const GroupExit& exit, int32_t after)
{
  if (!(before >= 0 && !exit.HaveExit && after == before && j < w.Hits.size()))
  {
    return false;
  }
  const Vec3 mid = w.At(0.5 * (w.Hits[j - 1].S + w.Hits[j].S));
  Vec3 uvwMid;
  return Locate(w.M, before, mid, uvwMid);
}

/// The segment of `before`, from where it started to the exit.
void EmitSegment(SegmentWalk& w, int32_t before, const GroupExit& exit)
{
  if (!(before >= 0 && exit.S > w.SPrev))
  {
    return;
  }
  RaySegment seg;
  seg.Element = before;
  seg.S0 = w.SPrev;
  seg.S1 = exit.S;
  if (!w.HaveUvwPrev)
  {
    Locate(w.M, before, w.At(seg.S0), seg.Uvw0);
  }
  else
  {
    seg.Uvw0 = w.UvwPrev;
  }
  if (exit.HaveExit || exit.HaveGraze)
  {
    seg.Uvw1 = exit.Uvw;
  }
  else if (!Locate(w.M, before, w.At(seg.S1), seg.Uvw1) && MinWeight(seg.Uvw1) < -1e-9 &&
    MinWeight(seg.Uvw0) >= -1e-9)
  {
    // No exit on this element's faces and the end point far outside it:
    // with tessellated faces (the paper's method) the hits and the true
    // elements can disagree about the element after a vertex (Testing/
    // Fuzz/corpus/regress-paper-exit-outside-*). End on its boundary.
    seg.Uvw1 = ClipToElement(seg.Uvw0, seg.Uvw1);
  }
  w.Segs.push_back(seg);
}

/// A contact that enters and leaves at once from outside (a ray touching an
/// edge or a vertex of the mesh): a zero-length segment, so that a point
/// sample there (the cutter) is inside; it adds nothing to an integral.
void EmitContact(SegmentWalk& w, int32_t before)
{
  if (!(before < 0 && !w.Group.empty()))
  {
    return;
  }
  bool touching = true;
  for (const Tally& t : w.Group)
  {
    touching = touching && t.Net == 0;
  }
  for (const Tally& t : w.Group)
  {
    if (touching && t.HaveParam)
    {
      RaySegment seg;
      seg.Element = t.Element;
      seg.S0 = seg.S1 = t.S;
      seg.Uvw0 = seg.Uvw1 = t.Param;
      w.Segs.push_back(seg);
      break;
    }
  }
}

/// The next segment starts at its element's entry hit (or, entered by no hit
/// of this group, at the last hit on one of its faces).
void Advance(SegmentWalk& w, size_t i, size_t j, int32_t after)
{
  const size_t nh = w.Hits.size();
  w.Current = after;
  w.Known = true;
  w.SPrev = w.Hits[j - 1].S;
  w.HaveUvwPrev = false;
  w.GrazePrev = nh;
  for (size_t k = i; k < j && w.GrazePrev == nh; ++k)
  {
    w.GrazePrev = w.Hits[k].Tangent ? k : nh;
  }
  for (const Tally& t : w.Group)
  {
    if (t.Element == after)
    {
      w.SPrev = t.HaveParam ? t.S : t.Last;
      w.UvwPrev = t.Param;
      w.HaveUvwPrev = t.HaveParam;
    }
  }
}

} // namespace

// The hits cover the whole ray, so the element the ray is in at sEnd is known
// by counting (hits only up to sEnd would leave a camera inside an element
// with no hit at all before sEnd).
void ClipSegments(const Mesh& m, const Ray& ray, double sEnd, std::vector<RaySegment>& segs)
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
      if (!Locate(m, sg.Element, x, p, &guess) && MinWeight(p) < -1e-9)
      {
        // Far from the true element (tessellated faces, the paper's method):
        // between the segment's end parameters, so inside, by convexity.
        p = guess;
      }
    }
  }
  segs.resize(keep);
}

void BuildSegments(const Mesh& m, const Ray& ray, const std::vector<RayHit>& hits, double groupTol,
  std::vector<RaySegment>& segs, double sEnd, const uint8_t* visible)
{
  segs.clear();
  const size_t nh = hits.size();
  if (nh == 0)
  {
    return;
  }
  SegmentWalk w{ m, ray, hits, visible, segs, {}, -1, false, 0, Vec3(), false, nh };
  w.Group.reserve(32);
  size_t i = 0;
  while (i < nh)
  {
    size_t j = i + 1;
    while (j < nh && hits[j].S - hits[i].S <= groupTol)
    {
      ++j;
    }
    const double sGroup = hits[i].S;
    TallyGroup(w, i, j);
    const int32_t before = ElementBefore(w, i, j, sGroup);
    const GroupExit exit = FindExit(w, i, j, before, sGroup);
    const int32_t after = ElementAfter(w, i, j, before, sGroup, groupTol);
    if (GoesOnUnsplit(w, j, before, exit, after))
    {
      w.Known = true;
      i = j;
      continue;
    }
    EmitSegment(w, before, exit);
    EmitContact(w, before);
    Advance(w, i, j, after);
    i = j;
  }
  if (sEnd < 1e300)
  {
    ClipSegments(m, ray, sEnd, segs);
  }
}

} // namespace cq
