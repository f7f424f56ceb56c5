// SPDX-License-Identifier: BSD-3-Clause
#include "cqVolumeShading.h"

#include "cqChebyshevFit.h"
#include "cqIsoSurface.h"
#include "cqJacobian.h"

#include <algorithm>
#include <cmath>

namespace cq
{

LightFit FitSegmentLight(const Mesh& m, const double* coeffs, const Ray& ray,
  const RaySegment& piece, double tol, SegmentLight& out)
{
  LightFit fit;
  const double ds = piece.S1 - piece.S0;
  constexpr int top = kLightMaxDegree;
  Vec3 v[top + 1];
  Vec3 params[top + 1];
  bool have[top + 1] = {};
  const BezierTet tet = m.Element(piece.Element);
  // The gradient at t: at the ends from their exact parameters, inside by
  // inversion started from the nearest node already inverted, moved along
  // the chord (Newton then needs a step or two).
  auto sampleAt = [&](double t, Vec3* uvwOut)
  {
    Vec3 grad;
    if (t == 0 || t == 1)
    {
      const Vec3& uvw = t == 0 ? piece.Uvw0 : piece.Uvw1;
      grad = EvalScalarGradient(tet, coeffs, uvw);
      if (uvwOut)
      {
        *uvwOut = uvw;
      }
      return grad;
    }
    Vec3 uvw = (1 - t) * piece.Uvw0 + t * piece.Uvw1;
    double best = 2;
    for (int j = 0; j <= top; ++j)
    {
      const double d = std::fabs(LobattoNode(top, j) - t);
      if (have[j] && d < best)
      {
        best = d;
        uvw = params[j] + (t - LobattoNode(top, j)) * (piece.Uvw1 - piece.Uvw0);
      }
    }
    double f;
    ++fit.Evaluations;
    if (!ExactFieldAt(m, piece.Element, coeffs, ray, piece.S0 + t * ds, uvw, f, grad))
    {
      grad = Vec3();
    }
    if (uvwOut)
    {
      *uvwOut = uvw;
    }
    return grad;
  };
  auto node = [&](int j) -> const Vec3&
  {
    if (!have[j])
    {
      v[j] = sampleAt(LobattoNode(top, j), &params[j]);
      have[j] = true;
    }
    return v[j];
  };
  const Lighting* L = out.Light;
  const double turn = L ? 2 * (L->Diffuse + L->Specular * std::max(1.0, L->SpecularPower)) : 0.0;
  const double slope = out.GradOpacity ? out.GradOpacity->MaxSlope() : 0.0;
  const double pi = 3.141592653589793238462643383279502884;
  double gMax = 0, gMin = HUGE_VAL;
  for (int n = 2; n <= top; n *= 2)
  {
    const int stride = top / n;
    double g[3][top + 1];
    for (int j = 0; j <= n; ++j)
    {
      const Vec3& x = node(j * stride);
      gMax = std::max(gMax, Norm(x));
      gMin = std::min(gMin, Norm(x));
      for (int k = 0; k < 3; ++k)
      {
        g[k][j] = x[k];
      }
    }
    out.Gx = detail::InterpolateLobatto(g[0], n);
    out.Gy = detail::InterpolateLobatto(g[1], n);
    out.Gz = detail::InterpolateLobatto(g[2], n);
    double err = 0;
    for (int j = 0; j < n; ++j)
    {
      double tj;
      Vec3 x;
      if (n < top)
      {
        const int idx = j * stride + stride / 2; // a node of the next grid
        x = node(idx);
        tj = LobattoNode(top, idx);
      }
      else
      {
        const double sj = std::sin((2 * j + 1) * pi / (4 * n));
        tj = sj * sj;
        x = sampleAt(tj, nullptr);
      }
      const Vec3 p(Eval(out.Gx, tj), Eval(out.Gy, tj), Eval(out.Gz, tj));
      err = std::max(err, Norm(p - x));
      if (std::isnan(err))
      {
        err = HUGE_VAL;
      }
    }
    // A zero gradient (a constant field) lights as ambient: nothing to fit.
    // The normal turns by 2 e / |grad f| where the gradient is smallest; near
    // a critical point (|grad f| below 1e-2 of its largest here) the normal
    // is what the fit makes it within that bound.
    const double gLow = std::max(gMin, 1e-2 * gMax);
    const double effect = gMax > 0 ? err * (turn / gLow + slope) : 0.0;
    fit.Converged = effect <= tol;
    if (fit.Converged)
    {
      break;
    }
  }
  out.MaxGain = L ? std::max(L->Ambient + L->Diffuse, 0.0) : 1.0;
  out.MaxSpecular = L ? std::max(L->Specular, 0.0) : 0.0;
  return fit;
}

} // namespace cq
