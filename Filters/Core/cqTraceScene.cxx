// SPDX-License-Identifier: BSD-3-Clause
#include "cqTraceScene.h"

#include <algorithm>

namespace cq
{
bool BuildTraceScene(const Mesh& m, TraceScene& scene, BuildContext* ctx)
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
