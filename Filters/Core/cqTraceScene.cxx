// SPDX-License-Identifier: BSD-3-Clause
#include "cqTraceScene.h"

#include <algorithm>
#include <limits>
#include <mutex>

namespace cq
{
namespace
{
/// Element side -> face, for the face walk. A side claimed by two faces (a
/// mesh with over-shared faces) leaves the table empty: no walk.
void BuildElementFaces(const Mesh& m, std::vector<int32_t>& table)
{
  table.assign(4 * static_cast<size_t>(m.NumElements()), -1);
  bool unique = true;
  auto claim = [&](const FaceSide& side, int64_t f)
  {
    if (side.Element < 0)
    {
      return;
    }
    int32_t& slot = table[4 * static_cast<size_t>(side.Element) + side.LocalFace];
    unique = unique && slot < 0;
    slot = static_cast<int32_t>(f);
  };
  for (int64_t f = 0; f < m.NumFaces(); ++f)
  {
    claim(m.FaceOwner[f], f);
    claim(m.FaceOther[f], f);
  }
  if (!unique)
  {
    table.clear();
    table.shrink_to_fit();
  }
}
} // namespace

bool BuildTraceScene(const Mesh& m, TraceScene& scene, BuildContext* ctx)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  scene = TraceScene();
  scene.M = &m;
  const int64_t nf = m.NumFaces();
  // The BVH's float boxes straight away (half the bytes of the double ones);
  // the union of the double boxes for the size, merged per chunk (min and max
  // do not depend on the order).
  std::vector<BVHBox> boxes;
  ReserveTable(boxes, static_cast<size_t>(nf));
  boxes.resize(static_cast<size_t>(nf));
  scene.FaceAffine.resize(static_cast<size_t>(nf));
  Box3 all;
  std::mutex allMutex;
  const bool done = run.Run(
    nf,
    [&](int64_t begin, int64_t end)
    {
      Box3 part;
      for (int64_t f = begin; f < end; ++f)
      {
        const FaceSide o = m.FaceOwner[f];
        scene.FaceAffine[f] = m.IsFaceAffine(o.Element, o.LocalFace) ? 1 : 0;
        const Box3 b = PatchBounds(m.FacePatch(f));
        part.Add(b);
        bool valid = true;
        for (int a = 0; a < 3; ++a)
        {
          valid = valid && b.Min[a] <= b.Max[a]; // false for NaN too
        }
        if (valid)
        {
          boxes[f] = ToFloatBox(b);
        }
        else
        {
          const float nan = std::numeric_limits<float>::quiet_NaN();
          boxes[f] = BVHBox{ { nan, nan, nan }, { nan, nan, nan } };
        }
      }
      if (begin < end)
      {
        const std::lock_guard<std::mutex> lock(allMutex);
        for (int a = 0; a < 3; ++a)
        {
          all.Min[a] = part.Min[a] < all.Min[a] ? part.Min[a] : all.Min[a];
          all.Max[a] = part.Max[a] > all.Max[a] ? part.Max[a] : all.Max[a];
        }
      }
    },
    0.0, 0.1);
  if (done)
  {
    scene.Size = all.Empty() ? 1.0 : std::max(Norm(all.Max - all.Min), 1e-300);
    scene.Faces.BuildFromFloatBoxes(boxes, 4, &run, 0.1, 1.0);
    BuildElementFaces(m, scene.ElementFaces);
    scene.BoundaryFace.resize(static_cast<size_t>(nf));
    for (int64_t f = 0; f < nf; ++f)
    {
      scene.BoundaryFace[f] = m.FaceOther[f].Element < 0 ? 1 : 0;
    }
    scene.Faces.MarkNodes(scene.BoundaryFace.data(), scene.BoundaryNode);
  }
  if (run.Cancelled)
  {
    scene = TraceScene();
    return false;
  }
  return true;
}

size_t TessellationBytes(const TraceScene& scene, int level)
{
  const size_t n = static_cast<size_t>(std::max(level, 1));
  const size_t perFace =
    (n + 1) * (n + 2) / 2 * sizeof(Vec3) + n * sizeof(Box3) + sizeof(TessellatedPatch);
  size_t curved = 0;
  for (const uint8_t affine : scene.FaceAffine)
  {
    curved += affine ? 0 : 1;
  }
  return curved * perFace + scene.FaceAffine.size() * sizeof(TessellatedPatch);
}

void PrepareTessellation(TraceScene& scene, int level)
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
} // namespace cq
