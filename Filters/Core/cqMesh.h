// SPDX-License-Identifier: BSD-3-Clause
// Mesh intake: from the flat arrays of an unstructured grid to the kernel's
// element table (Bezier control points in a mesh-local frame, shape flags) and
// face adjacency (BuildMesh, cqMesh.cxx). No VTK includes: the VTK glue hands
// over raw arrays, the kind of each cell (CellKind) and the names of its cell
// types; every message is built here so both filters say the same.
//
// Cost: a few passes over the cells; faces are matched by a counting sort of
// the element sides on their smallest corner id (an open-addressing hash for
// meshes with duplicated, over-shared or non-conforming faces), so time and
// memory are linear in the mesh. Control points are held once per node.
#ifndef cqMesh_h
#define cqMesh_h

#include "cqElement.h"
#include "cqTypes.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace cq
{

/// Asks the OS to back [p, p + bytes) with huge pages where it can (Linux
/// transparent huge pages in "madvise" mode; elsewhere nothing). For fresh
/// tables of many MB: first touching 4 KB pages costs more than the build's
/// arithmetic on virtual machines (~3 ms per MB measured, ~0.4 ms with huge pages).
void AdviseHugePages(void* p, size_t bytes);

/// v.reserve(n), with huge pages advised for a large table before it is first written.
template <class T>
void ReserveTable(std::vector<T>& v, size_t n)
{
  const bool fresh = v.capacity() < n;
  v.reserve(n);
  if (fresh)
  {
    AdviseHugePages(v.data(), n * sizeof(T));
  }
}

/// What a cell is to the kernel. The caller maps its own cell types to these
/// (the VTK intake: VTK's type codes and dimensions).
enum class CellKind : unsigned char
{
  LowerDimensional, ///< vertex, edge or face: left out, counted
  LinearTet,        ///< 4 corner nodes
  QuadraticTet,     ///< 10 nodes (cqTypes.h order), nodal values
  LagrangeTet,      ///< Lagrange tetrahedron of any order: supported with 10 nodes
  BezierTet,        ///< Bezier tetrahedron of any order: supported with 10 points, weights 1
  Unsupported3D,    ///< any other 3D cell
};

/// The grid as flat arrays (borrowed, not copied).
struct MeshInput
{
  const double* Points = nullptr; ///< 3 doubles per point
  int64_t NumPoints = 0;
  const CellKind* CellKinds = nullptr; ///< NumCells kinds
  /// NumCells of the caller's type codes, only for messages: unsupported cells
  /// are counted and named by type (null: all of type -1).
  const unsigned char* CellTypes = nullptr;
  /// The caller's name of a type code, for messages (the VTK intake:
  /// "VTK_HEXAHEDRON"); null: "cell type <code>".
  std::string (*CellTypeName)(int type) = nullptr;
  /// The supported cells as the caller names them, for the error on unsupported ones.
  const char* SupportedCellTypes = "linear and quadratic tetrahedra";
  int64_t NumCells = 0;
  /// NumCells + 1 offsets into Connectivity: cell c's point ids are
  /// Connectivity[Offsets[c]] up to Connectivity[Offsets[c + 1]] (exclusive).
  /// BuildMesh checks them before reading any cell.
  const int64_t* Offsets = nullptr;
  const int64_t* Connectivity = nullptr; ///< point ids
  /// Length of Connectivity; -1: not given (the last offset is trusted).
  int64_t ConnectivitySize = -1;
  const double* RationalWeights = nullptr; ///< per point (Bezier cells' weights) or null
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
  /// The local frame's origin (world coordinates) when HaveOrigin, instead of
  /// the centre of the bounds: pieces of one mesh on several processes then
  /// share a frame, and compute what they share bit for bit as one process.
  bool HaveOrigin = false;
  Vec3 Origin;
};

/// What the intake found. Ok == false means the mesh must not be used; Error
/// says why, naming cell or point ids.
struct MeshReport
{
  bool Ok = false;
  std::string Error;
  std::vector<std::string> Warnings;
  int64_t NumElements = 0;
  /// Not Ok only because no tetrahedron is left to draw (none in the mesh,
  /// or all skipped): a piece of a distributed mesh may be so.
  bool NoTetrahedra = false;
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
  kFlagLinearCell = 1u << 5,  ///< input was a LinearTet (linear field)
  kFlagBezierCell = 1u << 6,  ///< input was a BezierTet (values are control values)
  /// The element's control points are not those of its nodes (a node that is
  /// a corner here and an edge node elsewhere, non-conforming edges): they are
  /// kept with the element, in Mesh::OwnControl.
  kFlagOwnControl = 1u << 7,
};

/// One side of a face: element index and local face index (kTetFace order).
struct FaceSide
{
  int32_t Element = -1;
  int8_t LocalFace = -1;
};

struct Mesh;

/// The elements' control points read as one flat array, 10 per element:
/// Control[10 e + k] is control point k of element e (cqTypes.h order). They
/// are stored once per node (Mesh::NodeControl) and gathered on reading, so a
/// point shared by n elements is held once, not n times (240 B per element
/// become ~35 B for a conforming quadratic mesh, ~1.4 nodes per element).
class ControlPoints
{
public:
  class Iterator
  {
  public:
    Iterator(const ControlPoints* c, size_t i)
      : C(c)
      , I(i)
    {
    }
    Vec3 operator*() const { return (*this->C)[this->I]; }
    Iterator& operator++()
    {
      ++this->I;
      return *this;
    }
    bool operator==(const Iterator& o) const { return this->I == o.I; }
    bool operator!=(const Iterator& o) const { return this->I != o.I; }

  private:
    const ControlPoints* C;
    size_t I;
  };

  explicit ControlPoints(const Mesh* m)
    : M(m)
  {
  }
  // Bound to its mesh for life: Mesh copies and moves its tables, not this.
  ControlPoints(const ControlPoints&) = delete;
  ControlPoints& operator=(const ControlPoints&) = delete;

  inline Vec3 operator[](size_t i) const;
  inline size_t size() const;
  bool empty() const { return this->size() == 0; }
  Iterator begin() const { return Iterator(this, 0); }
  Iterator end() const { return Iterator(this, this->size()); }

private:
  const Mesh* M;
};

/// The element table's storage (Mesh adds the accessors).
struct MeshTables
{
  Vec3 Origin;
  /// Box of the points the elements use (world coordinates; unused points,
  /// lower-dimensional cells and the cells left out as unsupported or invalid
  /// do not count): what a default view frames.
  Box3 NodeBounds;
  int64_t NumInputPoints = 0;
  std::vector<int64_t> CellIds; ///< element -> input cell id
  std::vector<int64_t> NodeIds; ///< 10 input point ids per element (-1: none, linear tet edges)
  /// Per input point: the Bezier control point its node is, in the local
  /// frame (a corner's position; an edge node's 2 x_ij - (x_i + x_j) / 2 for
  /// Lagrange cells; the point itself for Bezier cells). Linear tets' edge
  /// control points are their edges' midpoints, computed on reading.
  std::vector<Vec3> NodeControl;
  std::vector<int64_t> OwnElements; ///< the kFlagOwnControl elements, ascending
  std::vector<Vec3> OwnControl;     ///< their 10 control points each, in that order
  std::vector<uint16_t> Flags;      ///< ElementFlag bits per element
  std::vector<FaceSide> FaceOwner;  ///< per face
  std::vector<FaceSide> FaceOther;  ///< per face; Element == -1 on the boundary
  /// Per face: OtherCorner[3 * f + k] is the Other element's local face corner
  /// (0..2 in kTetFace order) that coincides with the owner patch's corner k.
  std::vector<int8_t> OtherCorner;
};

/// The element table. Geometry is in a local frame: world = Origin + local.
/// Faces are stored once; Owner sees the face patch FaceOf(owner, local)
/// oriented outward, Other (if any) sees the identical patch oriented inward,
/// so both neighbours intersect bit-for-bit the same surface.
struct Mesh : MeshTables
{
  ControlPoints Control{ this };

  Mesh() = default;
  Mesh(const Mesh& o)
    : MeshTables(o)
  {
  }
  Mesh(Mesh&& o) noexcept
    : MeshTables(std::move(o))
  {
  }
  Mesh& operator=(const Mesh& o)
  {
    MeshTables::operator=(o);
    return *this;
  }
  Mesh& operator=(Mesh&& o) noexcept
  {
    MeshTables::operator=(std::move(o));
    return *this;
  }

  int64_t NumElements() const { return static_cast<int64_t>(this->CellIds.size()); }
  int64_t NumFaces() const { return static_cast<int64_t>(this->FaceOwner.size()); }
  /// The control points of an element kept with it (kFlagOwnControl).
  const Vec3* OwnControlOf(int64_t e) const
  {
    const auto it = std::lower_bound(this->OwnElements.begin(), this->OwnElements.end(), e);
    return this->OwnControl.data() + 10 * (it - this->OwnElements.begin());
  }
  BezierTet Element(int64_t e) const
  {
    BezierTet t;
    const uint16_t flags = this->Flags[e];
    if (flags & kFlagOwnControl)
    {
      std::copy(this->OwnControlOf(e), this->OwnControlOf(e) + 10, t.P);
      return t;
    }
    const int64_t* n = this->NodeIds.data() + 10 * e;
    const Vec3* c = this->NodeControl.data();
    if (flags & kFlagLinearCell)
    {
      const Vec3 corners[4] = { c[n[0]], c[n[1]], c[n[2]], c[n[3]] };
      return LinearTetToBezier(corners);
    }
    for (int k = 0; k < 10; ++k)
    {
      t.P[k] = c[n[k]];
    }
    return t;
  }
  /// Control point k of element e (Control[10 e + k]).
  Vec3 ControlPoint(int64_t e, int k) const
  {
    const uint16_t flags = this->Flags[e];
    if ((flags & kFlagOwnControl) || (k >= 4 && (flags & kFlagLinearCell)))
    {
      return this->Element(e).P[k];
    }
    return this->NodeControl[this->NodeIds[10 * e + k]];
  }
  bool IsLinearEdge(int64_t e) const { return (this->Flags[e] & kFlagLinearEdge) != 0; }
  bool IsFaceAffine(int64_t e, int f) const
  {
    return (this->Flags[e] & (kFlagFaceAffine0 << f)) != 0;
  }
  /// The face patch in the owner's outward orientation.
  BezierTri FacePatch(int64_t face) const
  {
    const FaceSide& o = this->FaceOwner[face];
    const int* c = kTetFace[o.LocalFace];
    const int slot[6] = { c[0], c[1], c[2], kTetPairSlot[c[0]][c[1]], kTetPairSlot[c[1]][c[2]],
      kTetPairSlot[c[2]][c[0]] };
    BezierTri tri;
    const int64_t e = o.Element;
    if (this->Flags[e] & (kFlagOwnControl | kFlagLinearCell))
    {
      const BezierTet t = this->Element(e);
      for (int k = 0; k < 6; ++k)
      {
        tri.P[k] = t.P[slot[k]];
      }
      return tri;
    }
    const int64_t* n = this->NodeIds.data() + 10 * e;
    for (int k = 0; k < 6; ++k)
    {
      tri.P[k] = this->NodeControl[n[slot[k]]];
    }
    return tri;
  }
  /// Bytes held by the tables above (for the memory budget).
  size_t MemoryBytes() const
  {
    return this->CellIds.capacity() * sizeof(int64_t) + this->NodeIds.capacity() * sizeof(int64_t) +
      this->NodeControl.capacity() * sizeof(Vec3) + this->OwnElements.capacity() * sizeof(int64_t) +
      this->OwnControl.capacity() * sizeof(Vec3) + this->Flags.capacity() * sizeof(uint16_t) +
      (this->FaceOwner.capacity() + this->FaceOther.capacity()) * sizeof(FaceSide) +
      this->OtherCorner.capacity();
  }
};

inline Vec3 ControlPoints::operator[](size_t i) const
{
  return this->M->ControlPoint(static_cast<int64_t>(i / 10), static_cast<int>(i % 10));
}

inline size_t ControlPoints::size() const
{
  return 10 * this->M->CellIds.size();
}

/// Builds the element table and face adjacency. Returns the report; on failure
/// `mesh` is left empty. ctx (optional): checked after the cell and point
/// passes; the per-element conversion, validity proof and face matching run
/// through ctx->Run (the hash fallback checks ctx every 65536 elements).
/// Cancelled: report.Cancelled. The result does not depend on ctx.
MeshReport BuildMesh(
  const MeshInput& in, const MeshOptions& opt, Mesh& mesh, BuildContext* ctx = nullptr);

/// Bezier coefficients of a scalar field, 10 per element, from per-point values
/// (nodal for QuadraticTet and LagrangeTet cells, control values for BezierTet,
/// corner values for LinearTet) or per-cell values (constant over the element).
/// Returns false and names the first offending point or cell when a value is
/// not finite.
bool BuildBezierField(const Mesh& mesh, const double* values, bool cellData,
  std::vector<double>& coeffs, std::string& error);

} // namespace cq

#endif
