// SPDX-License-Identifier: BSD-3-Clause
// The inverse map x -> (u, v, w) of a quadratic tetrahedron: the exact affine
// inverse, fast Newton from a close guess (InvertNear), robust damped Newton
// (Invert) and point location with restarts (LocateInElement).
#ifndef cqInvert_h
#define cqInvert_h

#include "cqBasis.h"
#include "cqElementBounds.h"
#include "cqJacobian.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cq
{

enum class InverseStatus
{
  Inside,
  Outside,
  Failed
};

struct InverseResult
{
  Vec3 Uvw;
  InverseStatus Status = InverseStatus::Failed;
  int Iterations = 0;
  double Residual = 0.0; ///< |T(uvw) - x| / ElementSize at the returned uvw
};

struct InverseOptions
{
  /// A converged point is Inside when all four barycentric weights are >= -InsideTolerance
  /// (parameter units; the reference tet has unit legs). 1e-12 is a few hundred ulps of
  /// the converged parameter error, so points on a face are Inside.
  double InsideTolerance = 1e-12;
  /// Newton iterations (each with a backtracking line search). Convergence from the affine
  /// guess takes 3-6 for a reasonably curved element; 50 only bounds pathological cases.
  int MaxIterations = 50;
  /// An iterate with a barycentric weight < -OutsideBox is reported Outside at once: the
  /// preimage of a point of a valid element is never one element size away from the
  /// reference tet, so iterating further only wastes time on points far outside.
  double OutsideBox = 1.0;
  /// Extra Newton iterations once the residual is at round-off level (each improves the
  /// last bits while the residual keeps decreasing).
  int PolishIterations = 2;
};

namespace detail
{
/// Residual T(uvw) - x in local coordinates (d_i = P_i - P0, xl = x - P0) and a bound
/// on its rounding error: the sum of the magnitudes of the terms.
inline Vec3 LocalResidual(const Vec3 d[10], const Vec3& xl, const Vec3& uvw, double& mag)
{
  double B[10];
  BernsteinBasis(uvw, B);
  Vec3 r = -xl;
  mag = Norm(xl);
  for (int i = 1; i < 10; ++i)
  {
    r += B[i] * d[i];
    mag += std::fabs(B[i]) * Norm(d[i]);
  }
  return r;
}

/// Residual round-off level: kResidualUlps units of round-off of the term magnitudes.
/// The residual is a sum of 10 rounded terms plus the rounding of uvw itself, each an
/// ulp or two of the magnitudes; 32 leaves a margin without accepting real error.
constexpr double kResidualUlps = 32.0;

/// Newton step below this (parameter units, times max(1, |uvw|)) means converged: a few
/// ulps of the parameters.
constexpr double kStepTol = 1e-15;

/// Backtracking halvings per Newton step before declaring "no decrease" (2^-30 ~ 1e-9).
constexpr int kMaxHalvings = 30;

} // namespace detail

/// Exact affine inverse through the four corners (for LinearEdge elements, where T is
/// affine), with one step of iterative refinement. Status Failed if the corners are
/// (numerically) coplanar.
inline InverseResult InvertAffine(const BezierTet& b, const Vec3& x, const InverseOptions& opt = {})
{
  InverseResult res;
  Jacobian A;
  for (int a = 0; a < 3; ++a)
  {
    A.Col[a] = b.P[a + 1] - b.P[0];
  }
  const Vec3 xl = x - b.P[0];
  Vec3 uvw;
  const double L = ElementSize(b);
  if (!(L > 0.0) || !SolveJacobian(A, xl, uvw))
  {
    return res;
  }
  const Vec3 r = uvw.x * A.Col[0] + uvw.y * A.Col[1] + uvw.z * A.Col[2] - xl;
  Vec3 du;
  if (SolveJacobian(A, r, du))
  {
    uvw -= du;
  }
  res.Uvw = uvw;
  res.Iterations = 1;
  double mag;
  Vec3 d[10];
  for (int i = 0; i < 10; ++i)
  {
    d[i] = b.P[i] - b.P[0];
  }
  res.Residual = Norm(detail::LocalResidual(d, xl, uvw, mag)) / L;
  res.Status =
    MinWeight(uvw) >= -opt.InsideTolerance ? InverseStatus::Inside : InverseStatus::Outside;
  return res;
}

/// An element relative to its control point 0 (D[i] = P[i] - P[0]), the form
/// InvertNear works in: made once when many points of one element are
/// inverted (a segment's field samples), not once per point.
struct LocalTet
{
  Vec3 P0;
  Vec3 D[10];
};

inline LocalTet MakeLocalTet(const BezierTet& b)
{
  LocalTet t;
  t.P0 = b.P[0];
  for (int i = 1; i < 10; ++i)
  {
    t.D[i] = b.P[i] - b.P[0];
  }
  return t;
}

/// Fast inversion from a close guess, for points known to lie in the element
/// (samples between two face hits of a ray): plain Newton steps without line
/// search, at most kNearIterations; converged when the step is below 1e-13 in
/// parameter units (then the error is already at round-off, Newton being
/// quadratic), or when two contracting steps s1 > s2, s2 <= 1e-7, predict the
/// next one, K s2^2 with K = s2 / s1^2, at <= 1e-16: that step would only
/// confirm (a third of an inversion's cost on Figure 7, whose first steps
/// from the predictor reach 1e-4). Were the convergence only linear (ratio
/// r = s2 / s1, next step r s2 > K s2^2), the error left is
/// sqrt(1e-16 s2) <= 3.2e-12, still far below the field fit's 1e-7 of the
/// range and the cutter's 1e-10. Returns false if not converged: callers then
/// use Invert. The BezierTet overload makes the LocalTet first.
/// Evaluation uses the homogeneous form: with G_k = dX/dl_k, the Jacobian
/// columns are G_k - G_0 and X = P0 + (1/2) sum_k l_k G_k (Euler, degree 2),
/// all relative to P0 so far-off meshes keep their precision.
constexpr int kNearIterations = 8;

/// Position (relative to P0) and Jacobian columns of a local tet at uvw, from
/// the homogeneous form (see InvertNear).
struct LocalJet
{
  Vec3 X;
  Vec3 Col[3];
};

inline LocalJet EvalLocalJet(const LocalTet& t, const Vec3& uvw)
{
  const Vec3* d = t.D;
  const double l0 = 1.0 - uvw.x - uvw.y - uvw.z, l1 = uvw.x, l2 = uvw.y, l3 = uvw.z;
  // G_k / 2 = l_k P_k + sum over edges (k, j) of l_j P_kj (P_0 = 0 locally).
  const Vec3 g0 = l1 * d[4] + l2 * d[6] + l3 * d[7];
  const Vec3 g1 = l1 * d[1] + l0 * d[4] + l2 * d[5] + l3 * d[8];
  const Vec3 g2 = l2 * d[2] + l1 * d[5] + l0 * d[6] + l3 * d[9];
  const Vec3 g3 = l3 * d[3] + l0 * d[7] + l1 * d[8] + l2 * d[9];
  return { l0 * g0 + l1 * g1 + l2 * g2 + l3 * g3,
    { 2.0 * (g1 - g0), 2.0 * (g2 - g0), 2.0 * (g3 - g0) } };
}

/// The Newton step at uvw towards the local point xl (x - P0), by Cramer's
/// rule: uvw - step is the next iterate. False when J(uvw) is singular.
inline bool LocalNewtonStep(const LocalTet& t, const Vec3& xl, const Vec3& uvw, Vec3& step)
{
  const LocalJet jet = EvalLocalJet(t, uvw);
  const Vec3 r = jet.X - xl; // X - x
  const Vec3 &c0 = jet.Col[0], &c1 = jet.Col[1], &c2 = jet.Col[2];
  const double det = Det3(c0, c1, c2);
  if (!(std::fabs(det) > 0.0))
  {
    return false;
  }
  const double inv = 1.0 / det;
  step = Vec3(Det3(r, c1, c2) * inv, Det3(c0, r, c2) * inv, Det3(c0, c1, r) * inv);
  return true;
}

inline bool InvertNear(const LocalTet& t, const Vec3& x, const Vec3& guess, Vec3& uvw)
{
  const Vec3 xl = x - t.P0;
  uvw = guess;
  double prev = 0; // the previous step's size
  for (int it = 0; it < kNearIterations; ++it)
  {
    Vec3 step;
    if (!LocalNewtonStep(t, xl, uvw, step))
    {
      return false;
    }
    uvw -= step;
    const double sn = std::max(std::fabs(step.x), std::max(std::fabs(step.y), std::fabs(step.z)));
    if (!(sn < 1.0))
    {
      return false; // diverging: let the robust path handle it
    }
    if (sn <= 1e-13)
    {
      return true;
    }
    if (sn <= 1e-7 && sn < prev)
    {
      const double ratio = sn / prev;
      if (sn * ratio * ratio <= 1e-16) // K sn^2 = sn^3 / prev^2
      {
        return true;
      }
    }
    prev = sn;
  }
  return false;
}

inline bool InvertNear(const BezierTet& b, const Vec3& x, const Vec3& guess, Vec3& uvw)
{
  return InvertNear(MakeLocalTet(b), x, guess, uvw);
}

/// Newton inversion of T(uvw) = x.
/// - Local coordinates relative to P0; residual round-off level estimated per iterate
///   (kResidualUlps * eps * sum of term magnitudes).
/// - Start: *initialGuess, else the affine inverse of the corners, else the centroid.
/// - Each Newton step is halved until |residual| decreases (kMaxHalvings).
/// - Converged when the step is below kStepTol, or when no decrease is possible with the
///   residual at round-off, or after PolishIterations iterations at round-off.
/// - Inside: converged, residual at round-off and all weights >= -InsideTolerance.
///   Outside: converged with a weight < -InsideTolerance, or an iterate left the box
///   (a weight < -OutsideBox). Failed: singular Jacobian, stagnation with a residual above
///   round-off, or MaxIterations reached. Never Inside unless converged at round-off.
inline InverseResult Invert(const BezierTet& b, const Vec3& x, const Vec3* initialGuess = nullptr,
  const InverseOptions& opt = {})
{
  constexpr double eps = std::numeric_limits<double>::epsilon();
  InverseResult res;
  const double L = ElementSize(b);
  if (!(L > 0.0) || !std::isfinite(L) || !std::isfinite(x.x) || !std::isfinite(x.y) ||
    !std::isfinite(x.z))
  {
    return res;
  }
  Vec3 d[10];
  for (int i = 0; i < 10; ++i)
  {
    d[i] = b.P[i] - b.P[0];
  }
  const Vec3 xl = x - b.P[0];

  Vec3 uvw(0.25, 0.25, 0.25);
  if (initialGuess)
  {
    uvw = *initialGuess;
  }
  else
  {
    Jacobian A;
    for (int a = 0; a < 3; ++a)
    {
      A.Col[a] = d[a + 1];
    }
    Vec3 g;
    if (SolveJacobian(A, xl, g))
    {
      uvw = g;
    }
  }

  double mag;
  Vec3 r = detail::LocalResidual(d, xl, uvw, mag);
  double rn = Norm(r);
  bool converged = false;
  bool leftBox = false;
  int polish = 0;
  int it = 0;
  while (it < opt.MaxIterations)
  {
    ++it;
    // Jacobian from the local control points (same as EvalJacobian).
    double dB[3][10];
    BernsteinDerivatives(uvw, dB);
    Jacobian J;
    for (int i = 1; i < 10; ++i)
    {
      for (int a = 0; a < 3; ++a)
      {
        J.Col[a] += dB[a][i] * d[i];
      }
    }
    Vec3 dx;
    if (!SolveJacobian(J, -r, dx))
    {
      converged = rn <= detail::kResidualUlps * eps * mag;
      break;
    }
    const double stepNorm = Norm(dx);
    double alpha = 1.0;
    bool accepted = false;
    Vec3 trial;
    Vec3 rt;
    double magT = 0.0;
    double rnT = 0.0;
    for (int h = 0; h < detail::kMaxHalvings; ++h)
    {
      trial = uvw + alpha * dx;
      rt = detail::LocalResidual(d, xl, trial, magT);
      rnT = Norm(rt);
      if (rnT < rn)
      {
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted)
    {
      // No decrease along the Newton direction: converged if already at round-off,
      // otherwise stuck (a local minimum of |T - x|: x is not in the image nearby).
      converged = rn <= detail::kResidualUlps * eps * mag;
      break;
    }
    uvw = trial;
    r = rt;
    rn = rnT;
    mag = magT;
    if (MinWeight(uvw) < -opt.OutsideBox)
    {
      leftBox = true;
      break;
    }
    const double uvwMag =
      std::max(1.0, std::max(std::fabs(uvw.x), std::max(std::fabs(uvw.y), std::fabs(uvw.z))));
    if (alpha * stepNorm <= detail::kStepTol * uvwMag)
    {
      converged = true;
      break;
    }
    if (rn <= detail::kResidualUlps * eps * mag && ++polish > opt.PolishIterations)
    {
      converged = true;
      break;
    }
  }
  res.Uvw = uvw;
  res.Iterations = it;
  res.Residual = rn / L;
  if (leftBox)
  {
    res.Status = InverseStatus::Outside;
  }
  else if (converged && rn <= detail::kResidualUlps * eps * mag)
  {
    res.Status =
      MinWeight(uvw) >= -opt.InsideTolerance ? InverseStatus::Inside : InverseStatus::Outside;
  }
  else
  {
    res.Status = InverseStatus::Failed;
  }
  return res;
}

/// LocateInElement's restarts: Newton again from the centroid, then from the
/// kLocateRestarts points of the degree-kLocateLatticeDegree parameter lattice
/// (35 points, pulled 15 % towards the centroid) whose images lie closest to x.
/// Measured (TestElement Invert.LocateInElementRestarts, valid elements with
/// edge nodes moved up to 40 % of the edge): from the affine guess alone Newton
/// ends outside for 0.8 % of inside points; with these restarts for none of
/// 800 000 (one start fewer left 1).
constexpr int kLocateLatticeDegree = 4;
constexpr int kLocateRestarts = 3;

/// Point location in one element: is x inside, and where? Invert from guess (or
/// the affine guess); where that ends Outside or Failed on a point inside the
/// control points' box, Invert again from the restarts above. Why: on a valid
/// element the map is one-to-one inside, so there is one inside preimage, but
/// a curved element's map folds outside the element, and from a poor start
/// Newton can settle on a spurious preimage there (weights -0.3 and less for a
/// point well inside). The first Inside result is returned, else the first
/// run's. A point outside the box costs one run, one inside the box but
/// outside the element up to five (and 35 position evaluations).
inline InverseResult LocateInElement(
  const BezierTet& b, const Vec3& x, const Vec3* guess = nullptr, const InverseOptions& opt = {})
{
  const InverseResult first = Invert(b, x, guess, opt);
  if (first.Status == InverseStatus::Inside)
  {
    return first;
  }
  // The pad covers the Inside tolerance (1e-12 parameter units) many times over.
  const Box3 box = ElementBounds(b);
  const double pad = 1e-9 * ElementSize(b);
  for (int a = 0; a < 3; ++a)
  {
    if (!(x[a] >= box.Min[a] - pad && x[a] <= box.Max[a] + pad))
    {
      return first;
    }
  }
  const Vec3 centroid(0.25, 0.25, 0.25);
  if (guess)
  {
    const InverseResult r = Invert(b, x, nullptr, opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  {
    const InverseResult r = Invert(b, x, &centroid, opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  // The kLocateRestarts lattice points nearest to x in space, by insertion.
  constexpr int n = kLocateLatticeDegree;
  Vec3 best[kLocateRestarts];
  double bestDist[kLocateRestarts];
  int nBest = 0;
  for (int i = 0; i <= n; ++i)
  {
    for (int j = 0; i + j <= n; ++j)
    {
      for (int k = 0; i + j + k <= n; ++k)
      {
        const Vec3 uvw = 0.85 *
            Vec3(
              static_cast<double>(i) / n, static_cast<double>(j) / n, static_cast<double>(k) / n) +
          0.15 * centroid;
        const Vec3 dx = EvalPosition(b, uvw) - x;
        const double dist = Dot(dx, dx);
        int at = nBest < kLocateRestarts ? nBest++ : kLocateRestarts;
        for (; at > 0 && bestDist[at - 1] > dist; --at)
        {
          if (at < kLocateRestarts)
          {
            best[at] = best[at - 1];
            bestDist[at] = bestDist[at - 1];
          }
        }
        if (at < kLocateRestarts)
        {
          best[at] = uvw;
          bestDist[at] = dist;
        }
      }
    }
  }
  for (int q = 0; q < nBest; ++q)
  {
    const InverseResult r = Invert(b, x, &best[q], opt);
    if (r.Status == InverseStatus::Inside)
    {
      return r;
    }
  }
  return first;
}

} // namespace cq

#endif
