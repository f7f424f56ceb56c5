// SPDX-License-Identifier: BSD-3-Clause
#include "cqIsoSurface.h"

#include "cqBasis.h"
#include "cqInvert.h"
#include "cqJacobian.h"
#include "cqRoots.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cq
{

bool ExactFieldAt(const Mesh& m, int32_t e, const double* coeffs, const Ray& ray, double s,
  Vec3& uvw, double& f, Vec3& grad)
{
  const BezierTet tet = m.Element(e);
  const Vec3 x = ray.Origin + s * ray.Direction;
  Vec3 u;
  if (m.IsLinearEdge(e))
  {
    u = InvertAffine(tet, x).Uvw;
  }
  else if (!InvertNear(MakeLocalTet(tet), x, uvw, u))
  {
    const InverseResult r = LocateInElement(tet, x, &uvw);
    if (r.Status == InverseStatus::Failed)
    {
      return false;
    }
    u = r.Uvw;
  }
  uvw = u;
  f = EvalScalar(coeffs, uvw);
  grad = EvalScalarGradient(tet, coeffs, uvw);
  return std::isfinite(f);
}

namespace
{
/// The root of poly - c in [a, b] (a sign change there), Newton safeguarded
/// by bisection on the polynomial: a start for the exact iteration.
double PolyRoot(const BernsteinPoly& p, double c, double a, double b, double qa)
{
  double lo = a, hi = b, t = 0.5 * (a + b);
  for (int it = 0; it < 60; ++it)
  {
    double d = 0;
    const double q = EvalWithDerivative(p, t, d) - c;
    if (q == 0)
    {
      return t;
    }
    ((q > 0) == (qa > 0) ? lo : hi) = t;
    double next = d != 0 ? t - q / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi))
    {
      next = 0.5 * (lo + hi);
    }
    if (std::fabs(next - t) <= 1e-15)
    {
      return next;
    }
    t = next;
  }
  return t;
}
}

int IsoCrossings(const Mesh& m, const double* coeffs, const Ray& ray, const RaySegment& piece,
  const BernsteinPoly& poly, double fitTol, const double* levels, int nLevels, double sTol,
  IsoCrossing out[], int maxOut)
{
  if (nLevels <= 0)
  {
    return 0;
  }
  double lo, hi;
  CoefficientBounds(poly, lo, hi);
  if (levels[nLevels - 1] < lo - 2 * fitTol || levels[0] > hi + 2 * fitTol)
  {
    return 0; // the hull of the coefficients bounds the polynomial
  }
  // Monotone pieces of the polynomial: cuts at its extrema.
  double cuts[kMaxPolyDegree + 2];
  int nc = 0;
  cuts[nc++] = 0.0;
  if (poly.Degree >= 2)
  {
    double crit[kMaxPolyDegree + 1];
    const int nr = RootsInUnitInterval(Derivative(poly), 0.0, crit, kMaxPolyDegree);
    for (int i = 0; i < nr; ++i)
    {
      if (crit[i] > cuts[nc - 1] && crit[i] < 1.0)
      {
        cuts[nc++] = crit[i];
      }
    }
  }
  cuts[nc++] = 1.0;
  const double ds = piece.S1 - piece.S0;
  // The value at each cut: the polynomial's, or the exact field's where a
  // level is within 2 fitTol (the polynomial cannot tell the side there).
  // The ends are the exact values at the piece's end parameters; a level
  // within the round-off of the field's magnitude of one is met there
  // exactly, so that the pieces on both sides of a face, whose end values
  // may differ in the last bits, agree on it.
  double magnitude = 0;
  for (int i = 0; i < 10; ++i)
  {
    magnitude = std::max(magnitude, std::fabs(coeffs[i]));
  }
  const double snap = 64 * std::numeric_limits<double>::epsilon() * magnitude;
  double v[kMaxPolyDegree + 2];
  Vec3 uvw = piece.Uvw0;
  for (int k = 0; k < nc; ++k)
  {
    const double t = cuts[k];
    if (k == 0 || k == nc - 1)
    {
      v[k] = EvalScalar(coeffs, k == 0 ? piece.Uvw0 : piece.Uvw1);
      const double* l = std::lower_bound(levels, levels + nLevels, v[k] - snap);
      if (l < levels + nLevels && *l <= v[k] + snap)
      {
        v[k] = *l;
      }
      continue;
    }
    v[k] = Eval(poly, t);
    const double* l = std::lower_bound(levels, levels + nLevels, v[k] - 2 * fitTol);
    if (l < levels + nLevels && *l <= v[k] + 2 * fitTol)
    {
      uvw = (1 - t) * piece.Uvw0 + t * piece.Uvw1;
      double f;
      Vec3 g;
      if (ExactFieldAt(m, piece.Element, coeffs, ray, piece.S0 + t * ds, uvw, f, g))
      {
        v[k] = f;
      }
    }
  }
  int count = 0;
  for (int k = 0; k + 1 < nc; ++k)
  {
    const double a = cuts[k], b = cuts[k + 1], va = v[k], vb = v[k + 1];
    if (va == vb)
    {
      continue;
    }
    // Levels between the end values: one crossing each. A level met exactly
    // at a cut (a face the ray crosses, where a level lies on the face)
    // belongs to the piece it leaves from: [va, vb) rising, (vb, va]
    // falling, so it is crossed once, not by both pieces nor by neither.
    const bool rising = vb > va;
    const double* first = rising ? std::lower_bound(levels, levels + nLevels, va)
                                 : std::upper_bound(levels, levels + nLevels, vb);
    const double* last = rising ? std::lower_bound(levels, levels + nLevels, vb)
                                : std::upper_bound(levels, levels + nLevels, va);
    for (int q = 0; q < last - first; ++q)
    {
      // Front to back: on a falling piece the highest level comes first.
      const double c = rising ? first[q] : last[-1 - q];
      // The side of c that a is on (below when rising), also when va == c.
      const double qa = rising ? -1.0 : 1.0;
      double t = PolyRoot(poly, c, a, b, qa);
      // The exact field, Newton in s, bracketed by [a, b] (its sign there).
      double tl = a, th = b;
      uvw = (1 - t) * piece.Uvw0 + t * piece.Uvw1;
      double f = c;
      Vec3 g;
      bool ok = false;
      for (int it = 0; it < kIsoMaxIterations; ++it)
      {
        if (!ExactFieldAt(m, piece.Element, coeffs, ray, piece.S0 + t * ds, uvw, f, g))
        {
          break;
        }
        ok = true;
        const double r = f - c;
        if (r == 0)
        {
          break;
        }
        ((r > 0) == (qa > 0) ? tl : th) = t;
        const double slope = Dot(g, ray.Direction) * ds; // df/dt
        double next = slope != 0 ? t - r / slope : 0.5 * (tl + th);
        if (!(next >= tl && next <= th))
        {
          next = 0.5 * (tl + th);
        }
        const double step = std::fabs(next - t) * ds;
        t = next;
        if (step <= sTol)
        {
          ExactFieldAt(m, piece.Element, coeffs, ray, piece.S0 + t * ds, uvw, f, g);
          break;
        }
      }
      if (!ok)
      {
        g = Vec3();
      }
      if (count < maxOut)
      {
        out[count] = IsoCrossing{ piece.S0 + t * ds, c, g };
      }
      ++count;
    }
  }
  return count;
}

} // namespace cq
