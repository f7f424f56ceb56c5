// SPDX-License-Identifier: BSD-3-Clause
// Reference versions of element operations the library does not need, for the
// tests to check it against: the inverse of LagrangeToBezierField and the
// evaluation of a multi-component field (EvalScalar component by component).
#ifndef cqElementOracles_h
#define cqElementOracles_h

#include "cqBasis.h"

namespace cq
{

/// Field version of BezierToLagrange (same layout as LagrangeToBezierField).
inline void BezierToLagrangeField(const double* bezier, int numComponents, double* nodal)
{
  const int nc = numComponents;
  for (int i = 0; i < 4 * nc; ++i)
  {
    nodal[i] = bezier[i];
  }
  for (int e = 0; e < 6; ++e)
  {
    for (int c = 0; c < nc; ++c)
    {
      const double fi = bezier[kTetEdge[e][0] * nc + c];
      const double fj = bezier[kTetEdge[e][1] * nc + c];
      const double be = bezier[(4 + e) * nc + c];
      nodal[(4 + e) * nc + c] = be + 0.25 * ((fi - be) + (fj - be));
    }
  }
}

/// Multi-component Bezier field, layout [i * numComponents + c]; out has numComponents.
inline void EvalField(const double* bezier, int numComponents, const Vec3& uvw, double* out)
{
  double B[10];
  BernsteinBasis(uvw, B);
  const int nc = numComponents;
  for (int c = 0; c < nc; ++c)
  {
    double s = 0.0;
    for (int i = 1; i < 10; ++i)
    {
      s += B[i] * (bezier[i * nc + c] - bezier[c]);
    }
    out[c] = bezier[c] + s;
  }
}

} // namespace cq

#endif
