// SPDX-License-Identifier: BSD-3-Clause
// Mesh intake: from the flat arrays of an unstructured grid to the kernel's
// element table (Bezier control points in a mesh-local frame, shape flags) and
// face adjacency. No VTK includes: the VTK glue hands over raw arrays and
// formats nothing; every message is built here so both filters say the same.
//
// Cost: one pass over the cells plus one open-addressing hash of the 4 faces
// of every tetrahedron, so time and memory are linear in the mesh.
#ifndef cqMesh_h
#define cqMesh_h

#include "cqElement.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace cq
{

/// VTK cell type codes (values are VTK's ABI, vtkCellType.h) that the intake knows by name.
enum CellTypeCode : int
{
  kCellTetra = 10,
  kCellQuadraticTetra = 24,
  kCellLagrangeTetra = 71,
  kCellBezierTetra = 78,
};

/// Human-readable VTK name of a cell type code, for messages.
inline std::string CellTypeName(int type)
{
  switch (type)
  {
    case 0: return "VTK_EMPTY_CELL";
    case 1: return "VTK_VERTEX";
    case 2: return "VTK_POLY_VERTEX";
    case 3: return "VTK_LINE";
    case 4: return "VTK_POLY_LINE";
    case 5: return "VTK_TRIANGLE";
    case 6: return "VTK_TRIANGLE_STRIP";
    case 7: return "VTK_POLYGON";
    case 8: return "VTK_PIXEL";
    case 9: return "VTK_QUAD";
    case 10: return "VTK_TETRA";
    case 11: return "VTK_VOXEL";
    case 12: return "VTK_HEXAHEDRON";
    case 13: return "VTK_WEDGE";
    case 14: return "VTK_PYRAMID";
    case 15: return "VTK_PENTAGONAL_PRISM";
    case 16: return "VTK_HEXAGONAL_PRISM";
    case 21: return "VTK_QUADRATIC_EDGE";
    case 22: return "VTK_QUADRATIC_TRIANGLE";
    case 23: return "VTK_QUADRATIC_QUAD";
    case 24: return "VTK_QUADRATIC_TETRA";
    case 25: return "VTK_QUADRATIC_HEXAHEDRON";
    case 26: return "VTK_QUADRATIC_WEDGE";
    case 27: return "VTK_QUADRATIC_PYRAMID";
    case 28: return "VTK_BIQUADRATIC_QUAD";
    case 29: return "VTK_TRIQUADRATIC_HEXAHEDRON";
    case 30: return "VTK_QUADRATIC_LINEAR_QUAD";
    case 31: return "VTK_QUADRATIC_LINEAR_WEDGE";
    case 32: return "VTK_BIQUADRATIC_QUADRATIC_WEDGE";
    case 33: return "VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON";
    case 34: return "VTK_BIQUADRATIC_TRIANGLE";
    case 35: return "VTK_CUBIC_LINE";
    case 36: return "VTK_QUADRATIC_POLYGON";
    case 37: return "VTK_TRIQUADRATIC_PYRAMID";
    case 42: return "VTK_POLYHEDRON";
    case 68: return "VTK_LAGRANGE_CURVE";
    case 69: return "VTK_LAGRANGE_TRIANGLE";
    case 70: return "VTK_LAGRANGE_QUADRILATERAL";
    case 71: return "VTK_LAGRANGE_TETRAHEDRON";
    case 72: return "VTK_LAGRANGE_HEXAHEDRON";
    case 73: return "VTK_LAGRANGE_WEDGE";
    case 74: return "VTK_LAGRANGE_PYRAMID";
    case 75: return "VTK_BEZIER_CURVE";
    case 76: return "VTK_BEZIER_TRIANGLE";
    case 77: return "VTK_BEZIER_QUADRILATERAL";
    case 78: return "VTK_BEZIER_TETRAHEDRON";
    case 79: return "VTK_BEZIER_HEXAHEDRON";
    case 80: return "VTK_BEZIER_WEDGE";
    case 81: return "VTK_BEZIER_PYRAMID";
    default: return "cell type " + std::to_string(type);
  }
}

/// The grid as flat arrays (borrowed, not copied). CellDimensions comes from
/// the caller (VTK knows each type's dimension) so the kernel needs no type table.
struct MeshInput
{
  const double* Points = nullptr; ///< 3 doubles per point
  int64_t NumPoints = 0;
  const unsigned char* CellTypes = nullptr; ///< NumCells VTK type codes
  const unsigned char* CellDimensions = nullptr; ///< NumCells topological dimensions
  int64_t NumCells = 0;
  const int64_t* Offsets = nullptr;      ///< NumCells + 1 offsets into Connectivity
  const int64_t* Connectivity = nullptr; ///< point ids
  const double* RationalWeights = nullptr; ///< per point (VTK's HigherOrderWeights) or null
};

struct MeshOptions
{
  /// Skip unsupported 3D cells (hexahedra, wedges, cubic tets, rational Bezier)
  /// with one warning instead of failing.
  bool SkipUnsupportedCells = false;
  /// Skip inverted or folded tetrahedra with one warning instead of failing.
  bool SkipInvalidCells = false;
  /// Relative tolerance of the linear-edge / flat-face classification (see Classify).
  double LinearTolerance = 1e-10;
};

/// What the intake found. Ok == false means the mesh must not be used; Error
/// says why, naming cell or point ids.
struct MeshReport
{
  bool Ok = false;
  std::string Error;
  std::vector<std::string> Warnings;
  int64_t NumElements = 0;
  int64_t NumLinearEdge = 0;
  int64_t NumCurved = 0;
  int64_t NumLowerDimensional = 0;
  int64_t NumUnsupported = 0;
  int64_t NumInvalid = 0;
  int64_t NumFaces = 0;
  int64_t NumBoundaryFaces = 0;
  int64_t NumNonConformingFaces = 0;
  bool Cancelled = false; ///< stopped by its BuildContext (Ok false, mesh empty)
};

/// Element shape flags, packed in Mesh::Flags.
enum ElementFlag : uint16_t
{
  kFlagLinearEdge = 1u << 0,
  kFlagFaceAffine0 = 1u << 1, ///< bits 1..4: face f is a flat triangle
  kFlagFacePlanar0 = 1u << 5, ///< bits 5..8: face f lies in a plane
  kFlagLinearCell = 1u << 9,  ///< input was a 4-node VTK_TETRA (linear field)
  kFlagBezierCell = 1u << 10, ///< input was VTK_BEZIER_TETRAHEDRON (values are control values)
};

/// One side of a face: element index and local face index (kTetFace order).
struct FaceSide
{
  int32_t Element = -1;
  int8_t LocalFace = -1;
};

/// The element table. Geometry is in a local frame: world = Origin + local.
/// Faces are stored once; Owner sees the face patch FaceOf(owner, local)
/// oriented outward, Other (if any) sees the identical patch oriented inward,
/// so both neighbours intersect bit-for-bit the same surface.
struct Mesh
{
  Vec3 Origin;
  /// Box of the points the supported cells use (world coordinates; unused
  /// points and lower-dimensional cells left out): what a default view frames.
  Box3 NodeBounds;
  int64_t NumInputPoints = 0;
  std::vector<int64_t> CellIds;  ///< element -> input cell id
  std::vector<Vec3> Control;     ///< 10 Bezier control points per element
  std::vector<int64_t> NodeIds;  ///< 10 input point ids per element (-1: none, linear tet edges)
  std::vector<uint16_t> Flags;   ///< ElementFlag bits per element
  std::vector<int32_t> ElementFaces; ///< 4 face ids per element
  std::vector<FaceSide> FaceOwner;   ///< per face
  std::vector<FaceSide> FaceOther;   ///< per face; Element == -1 on the boundary
  /// Per face: OtherCorner[3 * f + k] is the Other element's local face corner
  /// (0..2 in kTetFace order) that coincides with the owner patch's corner k.
  std::vector<int8_t> OtherCorner;

  int64_t NumElements() const { return static_cast<int64_t>(CellIds.size()); }
  int64_t NumFaces() const { return static_cast<int64_t>(FaceOwner.size()); }
  BezierTet Element(int64_t e) const
  {
    BezierTet t;
    std::copy(Control.begin() + 10 * e, Control.begin() + 10 * e + 10, t.P);
    return t;
  }
  bool IsLinearEdge(int64_t e) const { return (Flags[e] & kFlagLinearEdge) != 0; }
  bool IsFaceAffine(int64_t e, int f) const { return (Flags[e] & (kFlagFaceAffine0 << f)) != 0; }
  bool IsFacePlanar(int64_t e, int f) const { return (Flags[e] & (kFlagFacePlanar0 << f)) != 0; }
  /// The face patch in the owner's outward orientation.
  BezierTri FacePatch(int64_t face) const
  {
    const FaceSide& o = FaceOwner[face];
    const Vec3* p = Control.data() + 10 * static_cast<int64_t>(o.Element);
    BezierTri tri;
    const int* c = kTetFace[o.LocalFace];
    for (int k = 0; k < 3; ++k)
    {
      tri.P[k] = p[c[k]];
    }
    for (int k = 0; k < 3; ++k)
    {
      tri.P[3 + k] = p[kTetPairSlot[c[k]][c[(k + 1) % 3]]];
    }
    return tri;
  }
  /// Bytes held by the tables above (for the memory budget).
  size_t MemoryBytes() const
  {
    return CellIds.capacity() * sizeof(int64_t) + Control.capacity() * sizeof(Vec3) +
      NodeIds.capacity() * sizeof(int64_t) + Flags.capacity() * sizeof(uint16_t) +
      ElementFaces.capacity() * sizeof(int32_t) +
      (FaceOwner.capacity() + FaceOther.capacity()) * sizeof(FaceSide) + OtherCorner.capacity();
  }
};

namespace detail
{
inline std::string IdList(const std::vector<int64_t>& ids, int64_t count)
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

/// Open-addressing hash of sorted corner triples -> first face reference.
/// v.resize(n) in steps of ~16 MB with run.Check (fractions lo..hi) between
/// them: zero-filling and first touching the build's ~0.6 GB of tables takes
/// ~1 s on the project's VM (page faults), too long to leave an abort waiting.
/// False when cancelled.
template <class T>
bool GrowInSteps(std::vector<T>& v, size_t n, BuildContext& run, double lo, double hi)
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
} // namespace detail

/// Builds the element table and face adjacency. Returns the report; on failure
/// `mesh` is left empty. ctx (optional): checked after the cell and point
/// passes; the per-element conversion and validity proof run through
/// ctx->Run; the tables grow in steps (GrowInSteps) and the face pass checks
/// ctx every 65536 elements (fractions by wall time for 1.31 M twisted tets,
/// where allocating and first touching the ~0.6 GB of tables weighs as much
/// as the arithmetic). Cancelled:
/// report.Cancelled. The result does not depend on ctx.
inline MeshReport BuildMesh(
  const MeshInput& in, const MeshOptions& opt, Mesh& mesh, BuildContext* ctx = nullptr)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  MeshReport rep;
  mesh = Mesh();
  auto cancelled = [&]()
  {
    mesh = Mesh();
    rep.Cancelled = true;
    rep.Error = "cancelled";
    return rep;
  };
  constexpr size_t kListed = 10; // ids named in a message before "..."

  if (in.NumCells <= 0)
  {
    rep.Error = in.NumPoints > 0 ? "the mesh has " + std::to_string(in.NumPoints) +
        " points but no cells"
                                 : "the mesh is empty (no points, no cells)";
    return rep;
  }

  // Pass 1: classify cells by type.
  std::vector<int64_t> accepted;
  accepted.reserve(static_cast<size_t>(in.NumCells));
  std::vector<std::pair<int, int64_t>> unsupported; // type -> count
  std::vector<int64_t> unsupportedIds;
  auto countUnsupported = [&](int type, int64_t cell) {
    auto it = std::find_if(unsupported.begin(), unsupported.end(),
      [type](const std::pair<int, int64_t>& p) { return p.first == type; });
    if (it == unsupported.end())
    {
      unsupported.emplace_back(type, 1);
    }
    else
    {
      ++it->second;
    }
    if (unsupportedIds.size() < kListed)
    {
      unsupportedIds.push_back(cell);
    }
  };
  std::string unsupportedDetail;
  for (int64_t c = 0; c < in.NumCells; ++c)
  {
    const int type = in.CellTypes[c];
    const int64_t npts = in.Offsets[c + 1] - in.Offsets[c];
    if (in.CellDimensions[c] < 3)
    {
      ++rep.NumLowerDimensional;
      continue;
    }
    bool ok = false;
    if (type == kCellTetra)
    {
      ok = npts == 4;
    }
    else if (type == kCellQuadraticTetra)
    {
      ok = npts == 10;
    }
    else if (type == kCellLagrangeTetra || type == kCellBezierTetra)
    {
      ok = npts == 10;
      if (!ok && unsupportedDetail.empty())
      {
        unsupportedDetail = " (cell " + std::to_string(c) + " has " + std::to_string(npts) +
          " points: only 10-point, second-order " + CellTypeName(type) + " is supported)";
      }
      if (ok && type == kCellBezierTetra && in.RationalWeights)
      {
        const int64_t* ids = in.Connectivity + in.Offsets[c];
        for (int k = 0; k < 10 && ok; ++k)
        {
          const int64_t id = ids[k];
          if (id >= 0 && id < in.NumPoints && in.RationalWeights[id] != 1.0)
          {
            ok = false;
            if (unsupportedDetail.empty())
            {
              unsupportedDetail = " (cell " + std::to_string(c) + " has rational weight " +
                std::to_string(in.RationalWeights[id]) + " at point " + std::to_string(id) +
                ": only polynomial Bezier cells, weights 1, are supported)";
            }
          }
        }
      }
    }
    if (ok)
    {
      accepted.push_back(c);
    }
    else
    {
      ++rep.NumUnsupported;
      countUnsupported(type, c);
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
    for (size_t i = 0; i < unsupported.size(); ++i)
    {
      s << (i ? ", " : "") << unsupported[i].second << " " << CellTypeName(unsupported[i].first)
        << " (" << unsupported[i].first << ")";
    }
    const std::string what = std::to_string(rep.NumUnsupported) +
      " unsupported 3D cells: " + s.str() + unsupportedDetail + "; first cell ids " +
      detail::IdList(unsupportedIds, rep.NumUnsupported);
    if (!opt.SkipUnsupportedCells)
    {
      rep.Error = "the mesh has " + what +
        ". Only quadratic tetrahedra (VTK_QUADRATIC_TETRA, 10-point VTK_LAGRANGE_TETRAHEDRON "
        "and VTK_BEZIER_TETRAHEDRON) and VTK_TETRA are supported; turn SkipUnsupportedCells on "
        "to leave the others out";
      return rep;
    }
    rep.Warnings.push_back("skipped " + what);
  }
  if (accepted.empty())
  {
    rep.Error = "the mesh has no tetrahedra (" + std::to_string(in.NumCells) + " cells, " +
      std::to_string(rep.NumLowerDimensional) + " of them lower-dimensional, " +
      std::to_string(rep.NumUnsupported) + " unsupported)";
    return rep;
  }

  if (!run.Check(0.05))
  {
    return cancelled();
  }
  // Pass 2: point ids in range and finite coordinates; local frame origin.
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
        return rep;
      }
      const double* p = in.Points + 3 * id;
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      {
        rep.Error = "point " + std::to_string(id) + " (used by cell " + std::to_string(c) +
          ") has a non-finite coordinate (NaN or Inf)";
        return rep;
      }
      box.Add(Vec3(p[0], p[1], p[2]));
    }
  }
  // Centre of the bounds: subtracting it keeps relative precision for meshes far
  // from the origin (1e6 and beyond); the kernel's tolerances are relative to size.
  mesh.Origin = 0.5 * (box.Min + box.Max);
  mesh.NodeBounds = box;
  mesh.NumInputPoints = in.NumPoints;

  if (!run.Check(0.1))
  {
    return cancelled();
  }
  // Pass 3: elements in Bezier form, validity and shape (~0.4 us per element of
  // arithmetic: run through ctx, possibly in parallel). Every
  // accepted cell fills its own slot; the invalid ones are squeezed out after,
  // so the result does not depend on how the loop was split.
  const size_t n = accepted.size();
  mesh.CellIds.resize(n);
  mesh.Flags.resize(n);
  std::vector<uint8_t> status(n); // 0 invalid, 1 linear-edge, 2 curved
  if (!detail::GrowInSteps(mesh.Control, 10 * n, run, 0.1, 0.15) ||
    !detail::GrowInSteps(mesh.NodeIds, 10 * n, run, 0.15, 0.2))
  {
    return cancelled();
  }
  auto local = [&](int64_t id) {
    const double* p = in.Points + 3 * id;
    return Vec3(p[0] - mesh.Origin.x, p[1] - mesh.Origin.y, p[2] - mesh.Origin.z);
  };
  auto convert = [&](int64_t begin, int64_t end)
  {
    for (int64_t i = begin; i < end; ++i)
    {
      const int64_t c = accepted[static_cast<size_t>(i)];
      const int type = in.CellTypes[c];
      const int64_t* ids = in.Connectivity + in.Offsets[c];
      BezierTet tet;
      int64_t* nodes = mesh.NodeIds.data() + 10 * i;
      uint16_t flags = 0;
      if (type == kCellTetra)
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
      }
      else
      {
        Vec3 pts[10];
        for (int k = 0; k < 10; ++k)
        {
          pts[k] = local(ids[k]);
          nodes[k] = ids[k];
        }
        if (type == kCellBezierTetra)
        {
          std::copy(pts, pts + 10, tet.P);
          flags |= kFlagBezierCell;
        }
        else
        {
          tet = LagrangeToBezier(pts);
        }
      }
      mesh.CellIds[static_cast<size_t>(i)] = c;
      std::copy(tet.P, tet.P + 10, mesh.Control.data() + 10 * i);
      if (!CheckValidity(tet).Valid)
      {
        status[static_cast<size_t>(i)] = 0;
        mesh.Flags[static_cast<size_t>(i)] = flags;
        continue;
      }
      const ElementShape shape = Classify(tet, opt.LinearTolerance);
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
        if (shape.LinearEdge || shape.FacePlanar[f])
        {
          flags |= static_cast<uint16_t>(kFlagFacePlanar0 << f);
        }
      }
      mesh.Flags[static_cast<size_t>(i)] = flags;
      status[static_cast<size_t>(i)] = shape.LinearEdge ? 1 : 2;
    }
  };
  if (!run.Run(static_cast<int64_t>(n), convert, 0.2, 0.4))
  {
    return cancelled();
  }
  std::vector<int64_t> invalidIds;
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i)
  {
    if (status[i] == 0)
    {
      ++rep.NumInvalid;
      if (invalidIds.size() < kListed)
      {
        invalidIds.push_back(mesh.CellIds[i]);
      }
      continue;
    }
    ++(status[i] == 1 ? rep.NumLinearEdge : rep.NumCurved);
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
      detail::IdList(invalidIds, rep.NumInvalid);
    if (!opt.SkipInvalidCells)
    {
      rep.Error = "the mesh has " + what + "; turn SkipInvalidCells on to leave them out";
      mesh = Mesh();
      return rep;
    }
    rep.Warnings.push_back("skipped " + what);
  }
  rep.NumElements = mesh.NumElements();
  if (rep.NumElements == 0)
  {
    rep.Error = "no valid tetrahedra remain after skipping " + std::to_string(rep.NumInvalid) +
      " invalid ones";
    mesh = Mesh();
    return rep;
  }

  // Pass 4: face adjacency by sorted corner ids. A face is shared only when the
  // two sides also agree on the edge control points bit for bit; otherwise the
  // two sides are kept as separate boundary faces (non-conforming, warned).
  const int64_t ne = rep.NumElements;
  mesh.ElementFaces.assign(static_cast<size_t>(4 * ne), -1);
  mesh.FaceOwner.reserve(static_cast<size_t>(2 * ne + 8));
  mesh.FaceOther.reserve(static_cast<size_t>(2 * ne + 8));
  mesh.OtherCorner.reserve(static_cast<size_t>(6 * ne + 24));
  // Sized for the usual ~2 distinct faces per element (load <= 1/2). The table
  // has >= 4 ne + 16 slots, so even 4 distinct faces per element (disconnected
  // tetrahedra) leave empty slots and every probe ends.
  detail::FaceHash hash;
  if (!hash.Init(static_cast<size_t>(2 * ne + 8), run, 0.4, 0.5))
  {
    return cancelled();
  }
  std::vector<int64_t> overShared;
  int64_t numOverShared = 0;
  for (int64_t e = 0; e < ne; ++e)
  {
    if ((e & 0xFFFF) == 0 && !run.Check(0.5 + 0.5 * static_cast<double>(e) / ne))
    {
      return cancelled();
    }
    const int64_t* nodes = mesh.NodeIds.data() + 10 * e;
    for (int f = 0; f < 4; ++f)
    {
      int64_t k[3] = { nodes[kTetFace[f][0]], nodes[kTetFace[f][1]], nodes[kTetFace[f][2]] };
      std::sort(k, k + 3);
      detail::FaceHash::Slot& slot = hash.Find(k[0], k[1], k[2]);
      if (slot.Face >= 0 && mesh.FaceOther[slot.Face].Element < 0)
      {
        const int32_t face = slot.Face;
        const FaceSide owner = mesh.FaceOwner[face];
        // Match corners and compare the shared patch control points.
        const BezierTri ownerPatch = mesh.FacePatch(face);
        const int64_t* onodes = mesh.NodeIds.data() + 10 * static_cast<int64_t>(owner.Element);
        int8_t corner[3];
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
        if (same)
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
  if (numOverShared > 0)
  {
    rep.Error = "the mesh has " + std::to_string(numOverShared) +
      " faces shared by more than two tetrahedra (overlapping cells): cell ids " +
      detail::IdList(overShared, numOverShared);
    mesh = Mesh();
    return rep;
  }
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
  return rep;
}

/// Bezier coefficients of a scalar field, 10 per element, from per-point values
/// (nodal for VTK_QUADRATIC_TETRA and VTK_LAGRANGE_TETRAHEDRON, control values for
/// VTK_BEZIER_TETRAHEDRON, corner values for VTK_TETRA) or per-cell values
/// (constant over the element). Returns false and names the first offending
/// point or cell when a value is not finite.
inline bool BuildBezierField(const Mesh& mesh, const double* values,
  bool cellData, std::vector<double>& coeffs, std::string& error)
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

#endif
