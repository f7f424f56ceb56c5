// SPDX-License-Identifier: BSD-3-Clause
// BuildMesh, as the sequence of its steps (the static functions below, in order), and
// BuildBezierField.
#include "cqMesh.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace cq
{

// ---------------------------------------------------------------------------------------------
// Helpers

static constexpr size_t kListed = 10; // ids named in a message before "..."

static std::string IdList(const std::vector<int64_t>& ids, int64_t count)
{
  std::ostringstream s;
  for (size_t i = 0; i < ids.size(); ++i)
  {
    s << (i ? ", " : "") << ids[i];
  }
  if (count > static_cast<int64_t>(ids.size()))
  {
    s << " and " << count - static_cast<int64_t>(ids.size()) << " more";
  }
  return s.str();
}

/// v.resize(n) in steps of ~16 MB with run.Check (fractions lo..hi) between
/// them: zero-filling and first touching the build's ~0.6 GB of tables takes
/// ~1 s on the project's VM (page faults), too long to leave an abort waiting.
/// False when cancelled.
template <class T>
static bool GrowInSteps(std::vector<T>& v, size_t n, BuildContext& run, double lo, double hi)
{
  const size_t step = std::max<size_t>(1, (size_t(16) << 20) / sizeof(T));
  v.reserve(n);
  while (v.size() < n)
  {
    v.resize(std::min(n, v.size() + step));
    if (!run.Check(lo + (hi - lo) * static_cast<double>(v.size()) / n))
    {
      return false;
    }
  }
  return true;
}

namespace
{
/// Open-addressing hash of sorted corner triples -> first face reference.
struct FaceHash
{
  struct Slot
  {
    int64_t A = -1, B = -1, C = -1;
    int32_t Face = -1;
  };
  std::vector<Slot> Slots;
  size_t Mask = 0;
  /// Room for `expected` faces at load <= 1/2 (GrowInSteps: 270 MB for 1.31 M
  /// elements). False when cancelled.
  bool Init(size_t expected, BuildContext& run, double lo, double hi)
  {
    size_t n = 16;
    while (n < 2 * expected)
    {
      n <<= 1;
    }
    Mask = n - 1;
    return GrowInSteps(Slots, n, run, lo, hi);
  }
  static uint64_t Mix(uint64_t h)
  {
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdULL;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53ULL;
    h ^= h >> 33;
    return h;
  }
  /// Returns the slot for (a, b, c), a < b < c; Face == -1 if new.
  Slot& Find(int64_t a, int64_t b, int64_t c)
  {
    uint64_t h = Mix(static_cast<uint64_t>(a) * 0x9e3779b97f4a7c15ULL ^
      Mix(static_cast<uint64_t>(b) + 0x632be59bd9b4e019ULL) ^ static_cast<uint64_t>(c));
    for (size_t i = h & Mask;; i = (i + 1) & Mask)
    {
      Slot& s = Slots[i];
      if (s.Face < 0 || (s.A == a && s.B == b && s.C == c))
      {
        return s;
      }
    }
  }
};

/// The cells left out as unsupported, for the message.
struct UnsupportedCells
{
  std::vector<std::pair<int, int64_t>> ByType; ///< type -> count
  std::vector<int64_t> Ids;                    ///< the first kListed
  std::string Detail; ///< why the first refused Lagrange or Bezier tetrahedron is refused

  void Add(int type, int64_t cell)
  {
    auto it = std::find_if(this->ByType.begin(), this->ByType.end(),
      [type](const std::pair<int, int64_t>& p) { return p.first == type; });
    if (it == this->ByType.end())
    {
      this->ByType.emplace_back(type, 1);
    }
    else
    {
      ++it->second;
    }
    if (this->Ids.size() < kListed)
    {
      this->Ids.push_back(cell);
    }
  }
};
} // namespace

/// The caller's type code of cell c (-1 when it gave none).
static int TypeOf(const MeshInput& in, int64_t c)
{
  return in.CellTypes ? in.CellTypes[c] : -1;
}

static std::string TypeName(const MeshInput& in, int type)
{
  return in.CellTypeName ? in.CellTypeName(type) : "cell type " + std::to_string(type);
}

/// Notes a cancellation (BuildMesh reports it); false.
static bool Cancel(MeshReport& rep)
{
  rep.Cancelled = true;
  return false;
}

/// run.Check(done); false when cancelled.
static bool Checked(BuildContext& run, double done, MeshReport& rep)
{
  return run.Check(done) || Cancel(rep);
}

// ---------------------------------------------------------------------------------------------
// Step 1: the cells

/// The offsets must start at 0, never decrease and end inside the connectivity
/// (else false with rep.Error naming the first bad cell): every later step reads
/// a cell's point ids through them without looking again.
static bool CheckOffsets(const MeshInput& in, MeshReport& rep)
{
  const int64_t* o = in.Offsets;
  if (!o || (!in.Connectivity && o[in.NumCells] > 0))
  {
    rep.Error = "the cell array has no offsets or no connectivity";
    return false;
  }
  if (o[0] != 0)
  {
    rep.Error =
      "the cell array is corrupt: its first offset is " + std::to_string(o[0]) + ", not 0";
    return false;
  }
  const int64_t end = in.ConnectivitySize >= 0 ? in.ConnectivitySize : o[in.NumCells];
  for (int64_t c = 0; c < in.NumCells; ++c)
  {
    if (o[c + 1] < o[c])
    {
      rep.Error = "the cell array is corrupt: cell " + std::to_string(c) +
        "'s offsets run backwards (offset " + std::to_string(o[c + 1]) + " after " +
        std::to_string(o[c]) + ")";
      return false;
    }
    if (o[c + 1] > end)
    {
      rep.Error = "the cell array is corrupt: cell " + std::to_string(c) + " ends at offset " +
        std::to_string(o[c + 1]) + ", past the end of its " + std::to_string(end) + " point ids";
      return false;
    }
  }
  if (in.ConnectivitySize >= 0 && o[in.NumCells] != in.ConnectivitySize)
  {
    rep.Error = "the cell array is corrupt: its last offset is " + std::to_string(o[in.NumCells]) +
      ", but it holds " + std::to_string(in.ConnectivitySize) + " point ids";
    return false;
  }
  return true;
}

/// Can the 3D cell c be used? A cell of a supported kind can still have the
/// wrong number of points or rational weights; the first such Lagrange or
/// Bezier tetrahedron is described in `detail`.
static bool IsSupportedCell(const MeshInput& in, int64_t c, std::string& detail)
{
  const CellKind kind = in.CellKinds[c];
  const int64_t npts = in.Offsets[c + 1] - in.Offsets[c];
  bool ok = false;
  if (kind == CellKind::LinearTet)
  {
    ok = npts == 4;
  }
  else if (kind == CellKind::QuadraticTet)
  {
    ok = npts == 10;
  }
  else if (kind == CellKind::LagrangeTet || kind == CellKind::BezierTet)
  {
    ok = npts == 10;
    if (!ok && detail.empty())
    {
      detail = " (cell " + std::to_string(c) + " has " + std::to_string(npts) +
        " points: only 10-point, second-order " + TypeName(in, TypeOf(in, c)) + " is supported)";
    }
    if (ok && kind == CellKind::BezierTet && in.RationalWeights)
    {
      const int64_t* ids = in.Connectivity + in.Offsets[c];
      for (int k = 0; k < 10 && ok; ++k)
      {
        const int64_t id = ids[k];
        if (id >= 0 && id < in.NumPoints && in.RationalWeights[id] != 1.0)
        {
          ok = false;
          if (detail.empty())
          {
            detail = " (cell " + std::to_string(c) + " has rational weight " +
              std::to_string(in.RationalWeights[id]) + " at point " + std::to_string(id) +
              ": only polynomial Bezier cells, weights 1, are supported)";
          }
        }
      }
    }
  }
  return ok;
}

/// Reads the cell kinds: the supported cells go to `accepted`, the others are
/// counted, warned about, or refused (returns false with rep.Error).
static bool SelectCells(
  const MeshInput& in, const MeshOptions& opt, MeshReport& rep, std::vector<int64_t>& accepted)
{
  if (in.NumCells <= 0)
  {
    rep.Error = in.NumPoints > 0
      ? "the mesh has " + std::to_string(in.NumPoints) + " points but no cells"
      : "the mesh is empty (no points, no cells)";
    return false;
  }
  if (!CheckOffsets(in, rep))
  {
    return false;
  }
  accepted.reserve(static_cast<size_t>(in.NumCells));
  UnsupportedCells unsupported;
  for (int64_t c = 0; c < in.NumCells; ++c)
  {
    if (in.CellKinds[c] == CellKind::LowerDimensional)
    {
      ++rep.NumLowerDimensional;
      continue;
    }
    if (IsSupportedCell(in, c, unsupported.Detail))
    {
      accepted.push_back(c);
    }
    else
    {
      ++rep.NumUnsupported;
      unsupported.Add(TypeOf(in, c), c);
    }
  }

  if (rep.NumLowerDimensional > 0)
  {
    rep.Warnings.push_back("left out " + std::to_string(rep.NumLowerDimensional) +
      " lower-dimensional cells (vertices, edges, faces) written beside the tetrahedra");
  }
  if (rep.NumUnsupported > 0)
  {
    std::ostringstream s;
    for (size_t i = 0; i < unsupported.ByType.size(); ++i)
    {
      const int type = unsupported.ByType[i].first;
      s << (i ? ", " : "") << unsupported.ByType[i].second << " " << TypeName(in, type) << " ("
        << type << ")";
    }
    const std::string what = std::to_string(rep.NumUnsupported) +
      " unsupported 3D cells: " + s.str() + unsupported.Detail + "; first cell ids " +
      IdList(unsupported.Ids, rep.NumUnsupported);
    if (!opt.SkipUnsupportedCells)
    {
      const std::string supported =
        in.SupportedCellTypes ? in.SupportedCellTypes : "linear and quadratic tetrahedra";
      rep.Error = "the mesh has " + what + ". Only " + supported +
        " are supported; turn SkipUnsupportedCells on to leave the others out";
      return false;
    }
    rep.Warnings.push_back("skipped " + what);
  }
  if (accepted.empty())
  {
    rep.Error = "the mesh has no tetrahedra (" + std::to_string(in.NumCells) + " cells, " +
      std::to_string(rep.NumLowerDimensional) + " of them lower-dimensional, " +
      std::to_string(rep.NumUnsupported) + " unsupported)";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Step 2: the points

/// Point ids in range and finite coordinates (else false with rep.Error); the
/// local frame's origin and the node bounds.
static bool CheckPoints(
  const MeshInput& in, const std::vector<int64_t>& accepted, Mesh& mesh, MeshReport& rep)
{
  Box3 box;
  for (int64_t c : accepted)
  {
    for (int64_t k = in.Offsets[c]; k < in.Offsets[c + 1]; ++k)
    {
      const int64_t id = in.Connectivity[k];
      if (id < 0 || id >= in.NumPoints)
      {
        rep.Error = "cell " + std::to_string(c) + " refers to point " + std::to_string(id) +
          ", outside the " + std::to_string(in.NumPoints) + " points of the mesh";
        return false;
      }
      const double* p = in.Points + 3 * id;
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      {
        rep.Error = "point " + std::to_string(id) + " (used by cell " + std::to_string(c) +
          ") has a non-finite coordinate (NaN or Inf)";
        return false;
      }
      box.Add(Vec3(p[0], p[1], p[2]));
    }
  }
  // Centre of the bounds: subtracting it keeps relative precision for meshes far
  // from the origin (1e6 and beyond); the kernel's tolerances are relative to size.
  mesh.Origin = 0.5 * (box.Min + box.Max);
  mesh.NodeBounds = box;
  mesh.NumInputPoints = in.NumPoints;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Step 3: the elements in Bezier form, their validity and shape

/// What step 3 found for an element.
enum ElementStatus : uint8_t
{
  kInvalid = 0,
  kLinearEdge = 1,
  kCurved = 2,
};

/// Control points of cell c in the local frame; its point ids go to nodes[10]
/// (-1 for the missing edge nodes of a linear tetrahedron), the kind of input
/// to flags.
static BezierTet ToBezier(
  const MeshInput& in, const Vec3& origin, int64_t c, int64_t* nodes, uint16_t& flags)
{
  auto local = [&](int64_t id)
  {
    const double* p = in.Points + 3 * id;
    return Vec3(p[0] - origin.x, p[1] - origin.y, p[2] - origin.z);
  };
  const int64_t* ids = in.Connectivity + in.Offsets[c];
  BezierTet tet;
  if (in.CellKinds[c] == CellKind::LinearTet)
  {
    Vec3 corners[4];
    for (int k = 0; k < 4; ++k)
    {
      corners[k] = local(ids[k]);
      nodes[k] = ids[k];
    }
    for (int k = 4; k < 10; ++k)
    {
      nodes[k] = -1;
    }
    tet = LinearTetToBezier(corners);
    flags |= kFlagLinearCell;
    return tet;
  }
  Vec3 pts[10];
  for (int k = 0; k < 10; ++k)
  {
    pts[k] = local(ids[k]);
    nodes[k] = ids[k];
  }
  if (in.CellKinds[c] == CellKind::BezierTet)
  {
    std::copy(pts, pts + 10, tet.P);
    flags |= kFlagBezierCell;
  }
  else
  {
    tet = LagrangeToBezier(pts);
  }
  return tet;
}

/// The proof det J > 0 and, for a valid element, its shape flags.
static ElementStatus ProveAndClassify(const BezierTet& tet, double linearTol, uint16_t& flags)
{
  if (!CheckValidity(tet).Valid)
  {
    return kInvalid;
  }
  const ElementShape shape = Classify(tet, linearTol);
  if (shape.LinearEdge)
  {
    flags |= kFlagLinearEdge;
  }
  for (int f = 0; f < 4; ++f)
  {
    if (shape.LinearEdge || shape.FaceAffine[f])
    {
      flags |= static_cast<uint16_t>(kFlagFaceAffine0 << f);
    }
  }
  return shape.LinearEdge ? kLinearEdge : kCurved;
}

/// Every accepted cell to its own slot of the tables (~0.4 us per element of
/// arithmetic: run through run.Run, possibly in parallel), status[i] saying
/// what it is; the invalid ones are squeezed out after (DropInvalid), so the
/// result does not depend on how the loop was split. False when cancelled.
static bool ConvertElements(const MeshInput& in, const MeshOptions& opt,
  const std::vector<int64_t>& accepted, Mesh& mesh, std::vector<uint8_t>& status, BuildContext& run,
  MeshReport& rep)
{
  const size_t n = accepted.size();
  mesh.CellIds.resize(n);
  mesh.Flags.resize(n);
  status.assign(n, kInvalid);
  if (!GrowInSteps(mesh.Control, 10 * n, run, 0.1, 0.15) ||
    !GrowInSteps(mesh.NodeIds, 10 * n, run, 0.15, 0.2))
  {
    return Cancel(rep);
  }
  auto convert = [&](int64_t begin, int64_t end)
  {
    for (int64_t i = begin; i < end; ++i)
    {
      const int64_t c = accepted[static_cast<size_t>(i)];
      uint16_t flags = 0;
      const BezierTet tet = ToBezier(in, mesh.Origin, c, mesh.NodeIds.data() + 10 * i, flags);
      mesh.CellIds[static_cast<size_t>(i)] = c;
      std::copy(tet.P, tet.P + 10, mesh.Control.data() + 10 * i);
      status[static_cast<size_t>(i)] = ProveAndClassify(tet, opt.LinearTolerance, flags);
      mesh.Flags[static_cast<size_t>(i)] = flags;
    }
  };
  if (!run.Run(static_cast<int64_t>(n), convert, 0.2, 0.4))
  {
    return Cancel(rep);
  }
  return true;
}

/// Squeezes the invalid elements out of the tables and counts the kinds; the
/// invalid ones are warned about or refused (returns false with rep.Error),
/// as is a mesh with none left.
static bool DropInvalid(const MeshInput& in, const MeshOptions& opt,
  const std::vector<uint8_t>& status, Mesh& mesh, MeshReport& rep)
{
  const size_t n = status.size();
  std::vector<int64_t> invalidIds;
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i)
  {
    if (status[i] == kInvalid)
    {
      ++rep.NumInvalid;
      if (invalidIds.size() < kListed)
      {
        invalidIds.push_back(mesh.CellIds[i]);
      }
      continue;
    }
    ++(status[i] == kLinearEdge ? rep.NumLinearEdge : rep.NumCurved);
    if (kept != i)
    {
      mesh.CellIds[kept] = mesh.CellIds[i];
      mesh.Flags[kept] = mesh.Flags[i];
      std::copy_n(mesh.Control.begin() + 10 * i, 10, mesh.Control.begin() + 10 * kept);
      std::copy_n(mesh.NodeIds.begin() + 10 * i, 10, mesh.NodeIds.begin() + 10 * kept);
    }
    ++kept;
  }
  mesh.CellIds.resize(kept);
  mesh.Flags.resize(kept);
  mesh.Control.resize(10 * kept);
  mesh.NodeIds.resize(10 * kept);
  if (rep.NumInvalid > 0)
  {
    const std::string what = std::to_string(rep.NumInvalid) +
      " inverted or folded tetrahedra (det J not proven positive over the element): cell ids " +
      IdList(invalidIds, rep.NumInvalid);
    if (!opt.SkipInvalidCells)
    {
      rep.Error = "the mesh has " + what + "; turn SkipInvalidCells on to leave them out";
      return false;
    }
    rep.Warnings.push_back("skipped " + what);
    // What a default view frames: the elements kept.
    mesh.NodeBounds = Box3();
    for (int64_t id : mesh.NodeIds)
    {
      if (id >= 0)
      {
        const double* p = in.Points + 3 * id;
        mesh.NodeBounds.Add(Vec3(p[0], p[1], p[2]));
      }
    }
  }
  rep.NumElements = mesh.NumElements();
  if (rep.NumElements == 0)
  {
    rep.Error = "no valid tetrahedra remain after skipping " + std::to_string(rep.NumInvalid) +
      " invalid ones";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Step 4: the faces

/// Does local face f of element e carry the same patch as the stored face
/// (bit for bit, corners matched)? corner[a]: e's local face corner at the
/// stored patch's corner a.
static bool SameFacePatch(const Mesh& mesh, int32_t face, int64_t e, int f, int8_t corner[3])
{
  const FaceSide owner = mesh.FaceOwner[face];
  const BezierTri ownerPatch = mesh.FacePatch(face);
  const int64_t* nodes = mesh.NodeIds.data() + 10 * e;
  const int64_t* onodes = mesh.NodeIds.data() + 10 * static_cast<int64_t>(owner.Element);
  for (int a = 0; a < 3; ++a)
  {
    const int64_t id = onodes[kTetFace[owner.LocalFace][a]];
    corner[a] = -1;
    for (int b = 0; b < 3; ++b)
    {
      if (nodes[kTetFace[f][b]] == id)
      {
        corner[a] = static_cast<int8_t>(b);
      }
    }
  }
  const Vec3* p = mesh.Control.data() + 10 * e;
  bool same = true;
  for (int a = 0; a < 3 && same; ++a)
  {
    const int ca = kTetFace[f][corner[a]];
    const int cb = kTetFace[f][corner[(a + 1) % 3]];
    const Vec3 q = p[kTetPairSlot[ca][cb]];
    const Vec3& r = ownerPatch.P[3 + a];
    same = q.x == r.x && q.y == r.y && q.z == r.z;
  }
  return same;
}

/// Face adjacency by sorted corner ids. A face is shared only when the two
/// sides also agree on the edge control points bit for bit; otherwise the two
/// sides are kept as separate boundary faces (non-conforming, counted). Refuses
/// faces of more than two elements (returns false with rep.Error); false also
/// when cancelled.
static bool BuildFaces(Mesh& mesh, BuildContext& run, MeshReport& rep)
{
  const int64_t ne = rep.NumElements;
  mesh.ElementFaces.assign(static_cast<size_t>(4 * ne), -1);
  mesh.FaceOwner.reserve(static_cast<size_t>(2 * ne + 8));
  mesh.FaceOther.reserve(static_cast<size_t>(2 * ne + 8));
  mesh.OtherCorner.reserve(static_cast<size_t>(6 * ne + 24));
  // Sized for the usual ~2 distinct faces per element (load <= 1/2). The table
  // has >= 4 ne + 16 slots, so even 4 distinct faces per element (disconnected
  // tetrahedra) leave empty slots and every probe ends.
  FaceHash hash;
  if (!hash.Init(static_cast<size_t>(2 * ne + 8), run, 0.4, 0.5))
  {
    return Cancel(rep);
  }
  std::vector<int64_t> overShared;
  int64_t numOverShared = 0;
  // Two tetrahedra on one face lie on its two sides unless their fourth
  // corners are the same point: then they are one element given twice, which
  // would absorb twice (or, alone, hide each other's faces: an empty image).
  std::vector<std::pair<int64_t, int64_t>> duplicates;
  int64_t numDuplicates = 0;
  auto oppositeCorner = [&mesh](const FaceSide& side)
  {
    const int* c = kTetFace[side.LocalFace];
    return mesh.NodeIds[10 * static_cast<size_t>(side.Element) + (6 - c[0] - c[1] - c[2])];
  };
  auto sameElement = [&](int64_t e, int f, const FaceSide& side)
  {
    return side.Element >= 0 &&
      oppositeCorner(FaceSide{ static_cast<int32_t>(e), static_cast<int8_t>(f) }) ==
      oppositeCorner(side);
  };
  for (int64_t e = 0; e < ne; ++e)
  {
    if ((e & 0xFFFF) == 0 && !run.Check(0.5 + 0.5 * static_cast<double>(e) / ne))
    {
      return Cancel(rep);
    }
    const int64_t* nodes = mesh.NodeIds.data() + 10 * e;
    bool copy = false;
    for (int f = 0; f < 4; ++f)
    {
      int64_t k[3] = { nodes[kTetFace[f][0]], nodes[kTetFace[f][1]], nodes[kTetFace[f][2]] };
      std::sort(k, k + 3);
      FaceHash::Slot& slot = hash.Find(k[0], k[1], k[2]);
      if (slot.Face >= 0 && !copy)
      {
        const FaceSide owner = mesh.FaceOwner[slot.Face], other = mesh.FaceOther[slot.Face];
        const FaceSide* original = sameElement(e, f, owner) ? &owner
          : sameElement(e, f, other)                        ? &other
                                                            : nullptr;
        if (original)
        {
          copy = true;
          ++numDuplicates;
          if (duplicates.size() < kListed)
          {
            duplicates.emplace_back(mesh.CellIds[e], mesh.CellIds[original->Element]);
          }
        }
      }
      if (copy)
      {
        continue; // reported below; its faces are not linked
      }
      if (slot.Face >= 0 && mesh.FaceOther[slot.Face].Element < 0)
      {
        const int32_t face = slot.Face;
        int8_t corner[3];
        if (SameFacePatch(mesh, face, e, f, corner))
        {
          mesh.FaceOther[face] = FaceSide{ static_cast<int32_t>(e), static_cast<int8_t>(f) };
          for (int a = 0; a < 3; ++a)
          {
            mesh.OtherCorner[3 * face + a] = corner[a];
          }
          mesh.ElementFaces[4 * e + f] = face;
          continue;
        }
        ++rep.NumNonConformingFaces;
      }
      else if (slot.Face >= 0)
      {
        // A third element on the same corner triple: overlapping cells.
        ++numOverShared;
        if (overShared.size() < kListed)
        {
          overShared.push_back(mesh.CellIds[e]);
        }
      }
      const int32_t face = static_cast<int32_t>(mesh.FaceOwner.size());
      if (slot.Face < 0)
      {
        slot.A = k[0];
        slot.B = k[1];
        slot.C = k[2];
        slot.Face = face;
      }
      mesh.FaceOwner.push_back(FaceSide{ static_cast<int32_t>(e), static_cast<int8_t>(f) });
      mesh.FaceOther.push_back(FaceSide{});
      mesh.OtherCorner.insert(mesh.OtherCorner.end(), { -1, -1, -1 });
      mesh.ElementFaces[4 * e + f] = face;
    }
  }
  if (numDuplicates > 0)
  {
    std::string pairs;
    for (size_t i = 0; i < duplicates.size(); ++i)
    {
      pairs += (i ? ", " : "") + std::to_string(duplicates[i].first) + " (a copy of " +
        std::to_string(duplicates[i].second) + ")";
    }
    if (static_cast<size_t>(numDuplicates) > duplicates.size())
    {
      pairs += ", ...";
    }
    rep.Error = "the mesh has " + std::to_string(numDuplicates) +
      " duplicated tetrahedra (the same four corner points as another cell, which would count "
      "twice): cell ids " +
      pairs + "; remove the copies";
    return false;
  }
  if (numOverShared > 0)
  {
    rep.Error = "the mesh has " + std::to_string(numOverShared) +
      " faces shared by more than two tetrahedra (overlapping cells): cell ids " +
      IdList(overShared, numOverShared);
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Step 5: the report

static void ReportFaces(const Mesh& mesh, MeshReport& rep)
{
  rep.NumFaces = mesh.NumFaces();
  for (const FaceSide& s : mesh.FaceOther)
  {
    rep.NumBoundaryFaces += s.Element < 0 ? 1 : 0;
  }
  if (rep.NumNonConformingFaces > 0)
  {
    rep.Warnings.push_back(std::to_string(rep.NumNonConformingFaces) +
      " faces share their corners with a neighbour but not their edge nodes (non-conforming); "
      "each side is treated as a boundary");
  }
  rep.Ok = true;
}

// ---------------------------------------------------------------------------------------------

MeshReport BuildMesh(const MeshInput& in, const MeshOptions& opt, Mesh& mesh, BuildContext* ctx)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  MeshReport rep;
  mesh = Mesh();
  std::vector<int64_t> accepted;
  std::vector<uint8_t> status;
  const bool built = SelectCells(in, opt, rep, accepted) && Checked(run, 0.05, rep) &&
    CheckPoints(in, accepted, mesh, rep) && Checked(run, 0.1, rep) &&
    ConvertElements(in, opt, accepted, mesh, status, run, rep) &&
    DropInvalid(in, opt, status, mesh, rep) && BuildFaces(mesh, run, rep);
  if (!built)
  {
    mesh = Mesh();
    if (rep.Cancelled)
    {
      rep.Error = "cancelled";
    }
    return rep;
  }
  ReportFaces(mesh, rep);
  return rep;
}

bool BuildBezierField(const Mesh& mesh, const double* values, bool cellData,
  std::vector<double>& coeffs, std::string& error)
{
  const int64_t ne = mesh.NumElements();
  coeffs.resize(static_cast<size_t>(10 * ne));
  for (int64_t e = 0; e < ne; ++e)
  {
    double* out = coeffs.data() + 10 * e;
    const int64_t cell = mesh.CellIds[e];
    if (cellData)
    {
      const double v = values[cell];
      if (!std::isfinite(v))
      {
        error = "cell " + std::to_string(cell) + " has a non-finite field value (NaN or Inf)";
        return false;
      }
      std::fill(out, out + 10, v);
      continue;
    }
    const int64_t* nodes = mesh.NodeIds.data() + 10 * e;
    double nodal[10];
    const int count = (mesh.Flags[e] & kFlagLinearCell) ? 4 : 10;
    for (int k = 0; k < count; ++k)
    {
      nodal[k] = values[nodes[k]];
      if (!std::isfinite(nodal[k]))
      {
        error = "point " + std::to_string(nodes[k]) + " (used by cell " + std::to_string(cell) +
          ") has a non-finite field value (NaN or Inf)";
        return false;
      }
    }
    if (count == 4)
    {
      LinearTetFieldToBezier(nodal, 1, out);
    }
    else if (mesh.Flags[e] & kFlagBezierCell)
    {
      std::copy(nodal, nodal + 10, out);
    }
    else
    {
      LagrangeToBezierField(nodal, 1, out);
    }
  }
  return true;
}

} // namespace cq
