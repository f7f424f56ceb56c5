// SPDX-License-Identifier: BSD-3-Clause
// BuildMesh, as the sequence of its steps (the static functions below, in order), and
// BuildBezierField.
#include "cqMesh.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace cq
{

void AdviseHugePages(void* p, size_t bytes)
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  // Below a few huge pages the table lives in the heap or gains nothing.
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  if (p && bytes >= 4 * kHuge)
  {
    // Whole 4 KB pages inside the block only: its neighbours are not ours.
    const uintptr_t lo = (reinterpret_cast<uintptr_t>(p) + 4095) & ~uintptr_t(4095);
    const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes) & ~uintptr_t(4095);
    madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
#else
  (void)p;
  (void)bytes;
#endif
}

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
    rep.NoTetrahedra = true;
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
/// local frame's origin and the node bounds. writer[p]: the first slot
/// (10 i + k for node k of accepted[i]) that uses point p, all ones for none; each
/// point is checked and added to the bounds at its first use only, which is
/// the same box as adding it at every use.
template <class W>
static bool CheckPoints(const MeshInput& in, const std::vector<int64_t>& accepted, Mesh& mesh,
  MeshReport& rep, std::vector<W>& writer)
{
  constexpr W kNone = ~W(0);
  ReserveTable(writer, static_cast<size_t>(in.NumPoints));
  writer.assign(static_cast<size_t>(in.NumPoints), kNone);
  Box3 box;
  for (size_t i = 0; i < accepted.size(); ++i)
  {
    const int64_t c = accepted[i];
    const int64_t* ids = in.Connectivity + in.Offsets[c];
    const int64_t n = in.Offsets[c + 1] - in.Offsets[c];
    for (int64_t k = 0; k < n; ++k)
    {
      const int64_t id = ids[k];
      if (id < 0 || id >= in.NumPoints)
      {
        rep.Error = "cell " + std::to_string(c) + " refers to point " + std::to_string(id) +
          ", outside the " + std::to_string(in.NumPoints) + " points of the mesh";
        return false;
      }
      W& w = writer[static_cast<size_t>(id)];
      if (w != kNone)
      {
        continue;
      }
      w = static_cast<W>(10 * i + k);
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

/// Bitwise equality: a node's control point is shared only where every
/// element computes the very same doubles.
static bool SameBits(const Vec3& a, const Vec3& b)
{
  return std::memcmp(&a, &b, sizeof(Vec3)) == 0;
}

/// Every accepted cell to its own slot of the tables (~0.4 us per element of
/// arithmetic: run through run.Run, possibly in parallel), status[i] saying
/// what it is; the invalid ones are squeezed out after (DropInvalid), so the
/// result does not depend on how the loop was split. Each node's control
/// point is written by its writer (CheckPoints), the first slot that uses it;
/// a second pass flags the elements whose own conversion gives other bits
/// for one of their nodes (kFlagOwnControl: their points are kept apart by
/// KeepOwnControl). False when cancelled.
template <class W>
static bool ConvertElements(const MeshInput& in, const MeshOptions& opt,
  const std::vector<int64_t>& accepted, const std::vector<W>& writer, Mesh& mesh,
  std::vector<uint8_t>& status, BuildContext& run, MeshReport& rep)
{
  const size_t n = accepted.size();
  ReserveTable(mesh.CellIds, n);
  ReserveTable(mesh.NodeIds, 10 * n);
  ReserveTable(mesh.NodeControl, static_cast<size_t>(in.NumPoints));
  mesh.CellIds.resize(n);
  mesh.Flags.resize(n);
  status.assign(n, kInvalid);
  mesh.NodeIds.resize(10 * n);
  mesh.NodeControl.resize(static_cast<size_t>(in.NumPoints));
  auto convert = [&](int64_t begin, int64_t end)
  {
    for (int64_t i = begin; i < end; ++i)
    {
      const int64_t c = accepted[static_cast<size_t>(i)];
      uint16_t flags = 0;
      int64_t* nodes = mesh.NodeIds.data() + 10 * i;
      const BezierTet tet = ToBezier(in, mesh.Origin, c, nodes, flags);
      mesh.CellIds[static_cast<size_t>(i)] = c;
      for (int k = 0; k < 10; ++k)
      {
        if (nodes[k] >= 0 && writer[static_cast<size_t>(nodes[k])] == static_cast<W>(10 * i + k))
        {
          mesh.NodeControl[static_cast<size_t>(nodes[k])] = tet.P[k];
        }
      }
      status[static_cast<size_t>(i)] = ProveAndClassify(tet, opt.LinearTolerance, flags);
      mesh.Flags[static_cast<size_t>(i)] = flags;
    }
  };
  auto compare = [&](int64_t begin, int64_t end)
  {
    for (int64_t i = begin; i < end; ++i)
    {
      uint16_t flags = 0;
      int64_t nodes[10];
      const BezierTet tet =
        ToBezier(in, mesh.Origin, accepted[static_cast<size_t>(i)], nodes, flags);
      bool same = true;
      for (int k = 0; k < 10 && same; ++k)
      {
        same = nodes[k] < 0 || SameBits(tet.P[k], mesh.NodeControl[static_cast<size_t>(nodes[k])]);
      }
      if (!same)
      {
        mesh.Flags[static_cast<size_t>(i)] |= kFlagOwnControl;
      }
    }
  };
  if (!run.Run(static_cast<int64_t>(n), convert, 0.2, 0.35) ||
    !run.Run(static_cast<int64_t>(n), compare, 0.35, 0.4))
  {
    return Cancel(rep);
  }
  return true;
}

/// The control points of the kFlagOwnControl elements, converted again from
/// their cells (the same arithmetic as ConvertElements).
static void KeepOwnControl(const MeshInput& in, Mesh& mesh)
{
  for (int64_t e = 0; e < mesh.NumElements(); ++e)
  {
    if (mesh.Flags[e] & kFlagOwnControl)
    {
      uint16_t flags = 0;
      int64_t nodes[10];
      const BezierTet tet = ToBezier(in, mesh.Origin, mesh.CellIds[e], nodes, flags);
      mesh.OwnElements.push_back(e);
      mesh.OwnControl.insert(mesh.OwnControl.end(), tet.P, tet.P + 10);
    }
  }
  mesh.OwnElements.shrink_to_fit();
  mesh.OwnControl.shrink_to_fit();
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
      std::copy_n(mesh.NodeIds.begin() + 10 * i, 10, mesh.NodeIds.begin() + 10 * kept);
    }
    ++kept;
  }
  if (kept != n)
  {
    mesh.CellIds.resize(kept);
    mesh.Flags.resize(kept);
    mesh.NodeIds.resize(10 * kept);
    mesh.CellIds.shrink_to_fit();
    mesh.Flags.shrink_to_fit();
    mesh.NodeIds.shrink_to_fit();
  }
  KeepOwnControl(in, mesh);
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
    rep.NoTetrahedra = true;
    rep.Error = "no valid tetrahedra remain after skipping " + std::to_string(rep.NumInvalid) +
      " invalid ones";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Step 4: the faces

/// Does local face f of element e carry the same patch as the owner side
/// (bit for bit, corners matched)? corner[a]: e's local face corner at the
/// owner patch's corner a.
static bool SameFacePatch(const Mesh& mesh, FaceSide owner, int64_t e, int f, int8_t corner[3])
{
  const BezierTri ownerPatch = FaceOf(mesh.Element(owner.Element), owner.LocalFace);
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
  const BezierTet tet = mesh.Element(e);
  bool same = true;
  for (int a = 0; a < 3 && same; ++a)
  {
    const int ca = kTetFace[f][corner[a]];
    const int cb = kTetFace[f][corner[(a + 1) % 3]];
    const Vec3 q = tet.P[kTetPairSlot[ca][cb]];
    const Vec3& r = ownerPatch.P[3 + a];
    same = q.x == r.x && q.y == r.y && q.z == r.z;
  }
  return same;
}

/// SameFacePatch's quick yes: both elements read their points from their
/// nodes and the face's edge nodes are the same nodes, so the points are the
/// same doubles. False: ask SameFacePatch. corner[] as there.
static bool SharedNodes(const Mesh& mesh, FaceSide owner, int64_t e, int f, int8_t corner[3])
{
  const uint16_t kinds = mesh.Flags[owner.Element] | mesh.Flags[e];
  if (kinds & (kFlagOwnControl | kFlagLinearCell))
  {
    return false;
  }
  const int64_t* nodes = mesh.NodeIds.data() + 10 * e;
  const int64_t* onodes = mesh.NodeIds.data() + 10 * static_cast<int64_t>(owner.Element);
  const int* oc = kTetFace[owner.LocalFace];
  for (int a = 0; a < 3; ++a)
  {
    corner[a] = -1;
    for (int b = 0; b < 3; ++b)
    {
      if (nodes[kTetFace[f][b]] == onodes[oc[a]])
      {
        corner[a] = static_cast<int8_t>(b);
      }
    }
    if (corner[a] < 0)
    {
      return false;
    }
  }
  for (int a = 0; a < 3; ++a)
  {
    const int ca = kTetFace[f][corner[a]];
    const int cb = kTetFace[f][corner[(a + 1) % 3]];
    if (nodes[kTetPairSlot[ca][cb]] != onodes[kTetPairSlot[oc[a]][oc[(a + 1) % 3]]])
    {
      return false;
    }
  }
  return true;
}

/// The sorted corner ids of local face f of an element with point ids `nodes`.
static void FaceKey(const int64_t* nodes, int f, int64_t k[3])
{
  k[0] = nodes[kTetFace[f][0]];
  k[1] = nodes[kTetFace[f][1]];
  k[2] = nodes[kTetFace[f][2]];
  if (k[0] > k[1])
  {
    std::swap(k[0], k[1]);
  }
  if (k[1] > k[2])
  {
    std::swap(k[1], k[2]);
  }
  if (k[0] > k[1])
  {
    std::swap(k[0], k[1]);
  }
}

/// BuildFaces for the usual mesh, without a hash table: the element sides
/// (4 e + f) are bucketed by their smallest corner id (a counting sort, so
/// each bucket lists its sides in ascending order) and matched within their
/// bucket, buckets in parallel. When every corner triple occurs once or
/// twice, the two sides of a pair are distinct elements and agree on their
/// edge control points, the serial loop of BuildFaces would create a face at
/// each triple's first side, in side order, and link the second: so the faces
/// are numbered by their first sides and the tables come out identical. Any
/// other mesh (duplicates, non-conforming or over-shared faces) returns
/// false with the mesh's face tables untouched, and BuildFaces names the
/// problem. Cancelled: false with rep.Cancelled.
static bool BuildFacesBucketed(Mesh& mesh, BuildContext& run, MeshReport& rep)
{
  const int64_t ne = rep.NumElements;
  const int64_t np = mesh.NumInputPoints;
  const uint64_t nsides = 4 * static_cast<uint64_t>(ne);
  if (nsides >= 0xFFFFFFFFu)
  {
    return false;
  }
  const int64_t* ids = mesh.NodeIds.data();
  // Bucket offsets by smallest corner, then the sides in ascending order.
  std::vector<uint32_t> start(static_cast<size_t>(np) + 1, 0);
  for (uint64_t s = 0; s < nsides; ++s)
  {
    int64_t k[3];
    FaceKey(ids + 10 * (s >> 2), static_cast<int>(s & 3), k);
    ++start[static_cast<size_t>(k[0]) + 1];
  }
  for (int64_t p = 0; p < np; ++p)
  {
    start[p + 1] += start[p];
  }
  std::vector<uint32_t> sides;
  ReserveTable(sides, static_cast<size_t>(nsides));
  sides.resize(static_cast<size_t>(nsides));
  {
    std::vector<uint32_t> next(start.begin(), start.end() - 1);
    for (uint64_t s = 0; s < nsides; ++s)
    {
      int64_t k[3];
      FaceKey(ids + 10 * (s >> 2), static_cast<int>(s & 3), k);
      sides[next[static_cast<size_t>(k[0])]++] = static_cast<uint32_t>(s);
    }
  }
  if (!Checked(run, 0.6, rep))
  {
    return false;
  }
  // partner[s]: the other side of s's face (kNone: boundary); corner[s] for
  // the second side of a pair: its local corners at the first's, 2 bits each.
  constexpr uint32_t kNone = 0xFFFFFFFFu;
  std::vector<uint32_t> partner;
  std::vector<uint8_t> corners;
  ReserveTable(partner, static_cast<size_t>(nsides));
  ReserveTable(corners, static_cast<size_t>(nsides));
  partner.resize(static_cast<size_t>(nsides));
  corners.resize(static_cast<size_t>(nsides));
  std::atomic<bool> irregular(false);
  auto match = [&](int64_t p0, int64_t p1)
  {
    struct Entry
    {
      int64_t B, C;
      uint32_t Side;
    };
    std::vector<Entry> bucket;
    for (int64_t p = p0; p < p1 && !irregular.load(std::memory_order_relaxed); ++p)
    {
      bucket.clear();
      for (uint32_t i = start[p]; i < start[p + 1]; ++i)
      {
        int64_t k[3];
        FaceKey(ids + 10 * (sides[i] >> 2), static_cast<int>(sides[i] & 3), k);
        bucket.push_back({ k[1], k[2], sides[i] });
      }
      // Stable: equal triples keep their side order.
      std::stable_sort(bucket.begin(), bucket.end(),
        [](const Entry& x, const Entry& y) { return x.B < y.B || (x.B == y.B && x.C < y.C); });
      for (size_t i = 0; i < bucket.size();)
      {
        size_t j = i + 1;
        while (j < bucket.size() && bucket[j].B == bucket[i].B && bucket[j].C == bucket[i].C)
        {
          ++j;
        }
        if (j - i == 1)
        {
          partner[bucket[i].Side] = kNone;
        }
        else if (j - i == 2)
        {
          const uint32_t s0 = bucket[i].Side, s1 = bucket[i + 1].Side;
          const FaceSide first{ static_cast<int32_t>(s0 >> 2), static_cast<int8_t>(s0 & 3) };
          const int64_t e1 = s1 >> 2;
          const int f1 = static_cast<int>(s1 & 3);
          const int* c0 = kTetFace[first.LocalFace];
          const int* c1 = kTetFace[f1];
          const bool sameElement =
            ids[10 * static_cast<int64_t>(first.Element) + (6 - c0[0] - c0[1] - c0[2])] ==
            ids[10 * e1 + (6 - c1[0] - c1[1] - c1[2])];
          int8_t corner[3];
          if (sameElement ||
            (!SharedNodes(mesh, first, e1, f1, corner) &&
              !SameFacePatch(mesh, first, e1, f1, corner)))
          {
            irregular.store(true, std::memory_order_relaxed);
            return;
          }
          partner[s0] = s1;
          partner[s1] = s0;
          corners[s1] = static_cast<uint8_t>(corner[0] | (corner[1] << 2) | (corner[2] << 4));
        }
        else
        {
          irregular.store(true, std::memory_order_relaxed);
          return;
        }
        i = j;
      }
    }
  };
  if (!run.Run(np, match, 0.6, 0.9))
  {
    return Cancel(rep);
  }
  if (irregular.load())
  {
    return false;
  }
  size_t nf = 0;
  for (uint64_t s = 0; s < nsides; ++s)
  {
    nf += partner[s] == kNone || partner[s] > s ? 1 : 0;
  }
  ReserveTable(mesh.FaceOwner, nf);
  ReserveTable(mesh.FaceOther, nf);
  ReserveTable(mesh.OtherCorner, 3 * nf);
  mesh.FaceOwner.resize(nf);
  mesh.FaceOther.resize(nf);
  mesh.OtherCorner.resize(3 * nf);
  size_t face = 0;
  for (uint64_t s = 0; s < nsides; ++s)
  {
    const uint32_t t = partner[s];
    if (t != kNone && t < s)
    {
      continue;
    }
    mesh.FaceOwner[face] = FaceSide{ static_cast<int32_t>(s >> 2), static_cast<int8_t>(s & 3) };
    int8_t* oc = mesh.OtherCorner.data() + 3 * face;
    if (t == kNone)
    {
      oc[0] = oc[1] = oc[2] = -1;
    }
    else
    {
      mesh.FaceOther[face] = FaceSide{ static_cast<int32_t>(t >> 2), static_cast<int8_t>(t & 3) };
      for (int a = 0; a < 3; ++a)
      {
        oc[a] = static_cast<int8_t>((corners[t] >> (2 * a)) & 3);
      }
    }
    ++face;
  }
  return true;
}

/// Face adjacency by sorted corner ids. A face is shared only when the two
/// sides also agree on the edge control points bit for bit; otherwise the two
/// sides are kept as separate boundary faces (non-conforming, counted). Refuses
/// faces of more than two elements (returns false with rep.Error); false also
/// when cancelled.
static bool BuildFaces(Mesh& mesh, BuildContext& run, MeshReport& rep)
{
  if (BuildFacesBucketed(mesh, run, rep) || rep.Cancelled)
  {
    return !rep.Cancelled;
  }
  const int64_t ne = rep.NumElements;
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
        if (SameFacePatch(mesh, mesh.FaceOwner[face], e, f, corner))
        {
          mesh.FaceOther[face] = FaceSide{ static_cast<int32_t>(e), static_cast<int8_t>(f) };
          for (int a = 0; a < 3; ++a)
          {
            mesh.OtherCorner[3 * face + a] = corner[a];
          }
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
    }
  }
  mesh.FaceOwner.shrink_to_fit();
  mesh.FaceOther.shrink_to_fit();
  mesh.OtherCorner.shrink_to_fit();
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
  // Points and conversion, with the writers' slots in 32 bits where they fit
  // (half the bytes of a randomly accessed table).
  auto pointsAndElements = [&](auto& writer)
  {
    if (!(CheckPoints(in, accepted, mesh, rep, writer) && Checked(run, 0.1, rep)))
    {
      return false;
    }
    if (opt.HaveOrigin)
    {
      mesh.Origin = opt.Origin;
    }
    return ConvertElements(in, opt, accepted, writer, mesh, status, run, rep);
  };
  std::vector<uint32_t> writer32;
  std::vector<uint64_t> writer64;
  const bool built = SelectCells(in, opt, rep, accepted) && Checked(run, 0.05, rep) &&
    (10 * accepted.size() < 0xFFFFFFFFu ? pointsAndElements(writer32)
                                        : pointsAndElements(writer64)) &&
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
  ReserveTable(coeffs, static_cast<size_t>(10 * ne));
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
