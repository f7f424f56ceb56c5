// SPDX-License-Identifier: BSD-3-Clause
#include "cqCulling.h"

namespace cq
{

CullMasks ComputeCulling(
  const TraceScene& scene, const double* fieldBounds, const TransferFunction& tf)
{
  CullMasks masks;
  const Mesh& m = *scene.M;
  const int64_t ne = m.NumElements(), nf = m.NumFaces();
  masks.Element.resize(static_cast<size_t>(ne));
  int64_t hidden = 0;
  for (int64_t e = 0; e < ne; ++e)
  {
    masks.Element[e] = tf.IsTransparentOver(fieldBounds[2 * e], fieldBounds[2 * e + 1]) ? 0 : 1;
    hidden += 1 - masks.Element[e];
  }
  if (hidden < kCullMinHiddenShare * static_cast<double>(ne))
  {
    return CullMasks();
  }
  masks.Face.resize(static_cast<size_t>(nf));
  for (int64_t f = 0; f < nf; ++f)
  {
    const int32_t o = m.FaceOwner[f].Element, t = m.FaceOther[f].Element;
    masks.Face[f] = masks.Element[o] || (t >= 0 && masks.Element[t]);
  }
  scene.Faces.MarkNodes(masks.Face.data(), masks.Node);
  return masks;
}

} // namespace cq
