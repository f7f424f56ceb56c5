// SPDX-License-Identifier: BSD-3-Clause
#include "cqClassify.h"

#include "cqBasis.h"
#include "cqJacobian.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cq
{

ElementShape Classify(const BezierTet& b, double relTol)
{
  ElementShape s{};
  double coordMax = 0.0;
  for (const Vec3& p : b.P)
  {
    coordMax =
      std::max(coordMax, std::max(std::fabs(p.x), std::max(std::fabs(p.y), std::fabs(p.z))));
  }
  const double tol = std::max(
    relTol * ElementSize(b), kClassifyUlps * std::numeric_limits<double>::epsilon() * coordMax);
  bool straight[6];
  s.LinearEdge = true;
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& pi = b.P[kTetEdge[e][0]];
    const Vec3& pj = b.P[kTetEdge[e][1]];
    straight[e] = Norm((b.P[4 + e] - pi) - 0.5 * (pj - pi)) <= tol;
    s.LinearEdge = s.LinearEdge && straight[e];
  }
  for (int f = 0; f < 4; ++f)
  {
    const int* c = kTetFace[f];
    bool affine = true;
    for (int k = 0; k < 3; ++k)
    {
      affine = affine && straight[kTetPairSlot[c[k]][c[(k + 1) % 3]] - 4];
    }
    s.FaceAffine[f] = affine;
    const Vec3 n = Cross(b.P[c[1]] - b.P[c[0]], b.P[c[2]] - b.P[c[0]]);
    const double nn = Norm(n);
    bool planar = affine;
    if (!affine && nn > 0.0)
    {
      planar = true;
      for (int k = 0; k < 3; ++k)
      {
        const Vec3& q = b.P[kTetPairSlot[c[k]][c[(k + 1) % 3]]];
        planar = planar && std::fabs(Dot(n, q - b.P[c[0]])) <= tol * nn;
      }
    }
    s.FacePlanar[f] = planar;
  }
  return s;
}

} // namespace cq
