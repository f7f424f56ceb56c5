// SPDX-License-Identifier: BSD-3-Clause
// What the intensity projections read from a segment's field polynomial: its
// exact minimum and maximum over the segment (the end values and the
// polynomial at the roots of its derivative) and its mean (the mean of the
// Bernstein coefficients is the integral over [0, 1]).
#ifndef cqFieldExtrema_h
#define cqFieldExtrema_h

#include "cqBernstein.h"
#include "cqRoots.h"

#include <algorithm>
#include <cmath>

namespace cq
{

struct PolyExtent
{
  double Min = 0, Max = 0;
  double Mean = 0; ///< integral of p over [0, 1]
};

inline PolyExtent ExtentOf(const BernsteinPoly& p)
{
  const int n = p.Degree;
  PolyExtent r;
  r.Min = std::min(p.C[0], p.C[n]);
  r.Max = std::max(p.C[0], p.C[n]);
  double sum = 0;
  double lo = p.C[0], hi = p.C[0];
  for (int i = 0; i <= n; ++i)
  {
    sum += p.C[i];
    lo = std::min(lo, p.C[i]);
    hi = std::max(hi, p.C[i]);
  }
  r.Mean = sum / (n + 1);
  // The hull of the coefficients bounds p: inside the end values already,
  // there is no interior extremum beyond them.
  if (n >= 2 && (lo < r.Min || hi > r.Max))
  {
    // Scaling by powers of two moves no root (exactly), and the search's
    // closed form for a quadratic p' squares its coefficients, which under-
    // or overflows beyond about 1e+-154: it runs on p' scaled to a largest
    // coefficient near 1 (p first, so that p' cannot overflow either).
    auto toUnit = [](BernsteinPoly& q)
    {
      double m = 0;
      for (int i = 0; i <= q.Degree; ++i)
      {
        m = std::max(m, std::abs(q.C[i]));
      }
      if (m > 0 && std::isfinite(m))
      {
        const int e = std::ilogb(m);
        for (int i = 0; i <= q.Degree; ++i)
        {
          q.C[i] = std::ldexp(q.C[i], -e);
        }
      }
    };
    BernsteinPoly unit = p;
    toUnit(unit);
    BernsteinPoly d = Derivative(unit);
    toUnit(d);
    double crit[kMaxPolyDegree + 1];
    const int nr = RootsInUnitInterval(d, 0.0, crit, kMaxPolyDegree);
    for (int i = 0; i < nr; ++i)
    {
      const double v = Eval(p, crit[i]);
      r.Min = std::min(r.Min, v);
      r.Max = std::max(r.Max, v);
    }
  }
  return r;
}

} // namespace cq

#endif
