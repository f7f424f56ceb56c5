// SPDX-License-Identifier: BSD-3-Clause
// Mesh intake: from the flat arrays of an unstructured grid to the kernel's
// element table (Bezier control points in a mesh-local frame, shape flags) and
// face adjacency (BuildMesh, cqMesh.cxx). No VTK includes: the VTK glue hands
// over raw arrays, the kind of each cell (CellKind) and the names of its cell
// types; every message is built here so both filters say the same.
//
// Cost: one pass over the cells plus one open-addressing hash of the 4 faces
// of every tetrahedron, so time and memory are linear in the mesh.
#ifndef cqMesh_h
#define cqMesh_h

#include "cqElement.h"
#include "cqTypes.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace cq
{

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
  kFlagLinearCell = 1u << 5,  ///< input was a LinearTet (linear field)
  kFlagBezierCell = 1u << 6,  ///< input was a BezierTet (values are control values)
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
  /// Box of the points the elements use (world coordinates; unused points,
  /// lower-dimensional cells and the cells left out as unsupported or invalid
  /// do not count): what a default view frames.
  Box3 NodeBounds;
  int64_t NumInputPoints = 0;
  std::vector<int64_t> CellIds; ///< element -> input cell id
  std::vector<Vec3> Control;    ///< 10 Bezier control points per element
  std::vector<int64_t> NodeIds; ///< 10 input point ids per element (-1: none, linear tet edges)
  std::vector<uint16_t> Flags;  ///< ElementFlag bits per element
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

/// Builds the element table and face adjacency. Returns the report; on failure
/// `mesh` is left empty. ctx (optional): checked after the cell and point
/// passes; the per-element conversion and validity proof run through ctx->Run;
/// the tables grow in steps of ~16 MB with a check after each, and the face
/// pass checks ctx every 65536 elements (fractions by wall time for 1.31 M
/// twisted tets, where allocating and first touching the ~0.6 GB of tables
/// weighs as much as the arithmetic). Cancelled: report.Cancelled. The result
/// does not depend on ctx.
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
