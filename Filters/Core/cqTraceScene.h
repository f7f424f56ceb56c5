// SPDX-License-Identifier: BSD-3-Clause
// The per-mesh tables rays are traced against: a BVH over the mesh's unique
// faces, each face's kind and, for the paper's method, the faces'
// tessellations. Built once per mesh and only read while rays are traced, so
// threads share one.
#ifndef cqTraceScene_h
#define cqTraceScene_h

#include "cqBVH.h"
#include "cqMesh.h"
#include "cqPatch.h"
#include "cqTessellation.h"
#include "cqTypes.h"

#include <cstdint>
#include <vector>

namespace cq
{

/// Per-mesh acceleration data: a BVH over the unique faces, the face kind
/// (flat triangle, or patch) and, for the paper method, face tessellations.
struct TraceScene
{
  const Mesh* M = nullptr;
  BVH Faces;
  std::vector<uint8_t> FaceAffine; ///< 1: the face is a flat triangle (exact, cheap test)
  std::vector<TessellatedPatch> Tessellations; ///< Paper only, per face (empty if affine)
  int TessellationLevel = 0;
  /// Per element, 4 face ids (local faces in kTetFace order; -1: none), for
  /// the face walk. Empty when some element side has several faces.
  std::vector<int32_t> ElementFaces;
  /// Per face: on the mesh boundary (one side only), and per node of Faces:
  /// holds such a face. Where the face walk enters the mesh (masks of
  /// Faces::Traverse: 1 byte a face and a node instead of a second BVH).
  std::vector<uint8_t> BoundaryFace;
  std::vector<uint8_t> BoundaryNode;
  double Size = 1; ///< diagonal of the mesh bounds (scale of the tolerances)
  size_t MemoryBytes() const
  {
    size_t t = 0;
    for (const TessellatedPatch& p : this->Tessellations)
    {
      t += p.Verts.capacity() * sizeof(Vec3) + p.RowBoxes.capacity() * sizeof(Box3);
    }
    return this->Faces.MemoryBytes() + this->FaceAffine.capacity() +
      this->ElementFaces.capacity() * sizeof(int32_t) + this->BoundaryFace.capacity() +
      this->BoundaryNode.capacity() + t + this->Tessellations.capacity() * sizeof(TessellatedPatch);
  }
};

/// Builds the face BVH. O(n log n); the mesh must outlive the scene.
/// ctx (optional): the face boxes run through ctx->Run (fractions 0..0.1),
/// the BVH checks it (0.1..1). Returns false when cancelled (the scene is then
/// empty and unusable). The scene does not depend on ctx.
bool BuildTraceScene(const Mesh& m, TraceScene& scene, BuildContext* ctx = nullptr);

/// Bytes the paper method's tessellation of every curved face at `level`
/// takes ((N + 1)(N + 2) / 2 vertices and N row boxes per face), before it is
/// made, so a caller can refuse a level whose memory it cannot spend.
size_t TessellationBytes(const TraceScene& scene, int level);

/// Tessellates the curved faces for the paper method (cached per level).
void PrepareTessellation(TraceScene& scene, int level);

} // namespace cq

#endif
