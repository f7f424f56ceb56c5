// SPDX-License-Identifier: BSD-3-Clause
// The field along one segment as a polynomial in t in [0, 1]: exact for
// straight elements, the paper's quadratic fit, or an adaptive fit through
// exact inversions.
#ifndef cqFieldAlongSegment_h
#define cqFieldAlongSegment_h

#include "cqElement.h"
#include "cqFieldSeries.h"
#include "cqIntegrate.h"
#include "cqMesh.h"
#include "cqParameterCurve.h"
#include "cqPolynomial.h"
#include "cqSegments.h"
#include "cqTraceOptions.h"
#include "cqTypes.h"

#include <algorithm>
#include <cmath>

namespace cq
{

/// What FieldAlongSegment found.
enum class FieldFit
{
  Fitted,       ///< poly holds the field to the tolerance
  NotConverged, ///< the field needs a higher degree: split the segment
  Transparent,  ///< nothing to integrate: the field provably stays where the opacity
                ///< is 0, or (paper method) the segment fails the step-4 inside test
};

/// The field of element e along a segment as a polynomial in t in [0, 1].
/// An element of one value (cell data): that constant (not with the paper's
/// method, whose inside test may still drop the segment). Linear-edge
/// elements: exact quadratic. Paper method: eq. 13's quadratic.
/// Exact and sampled methods: the Taylor series of the segment's curve in
/// parameter space (FieldSeries). Where it does not converge within the
/// degree cap but reaches the segment's middle, and splitAt is given, the
/// segment is to be halved there (NotConverged, *splitAt the parameters of
/// its midpoint to refine). Otherwise a polynomial fit to absTol through
/// exact inversions warm-started on the cubic Hermite parameter curve
/// (HermiteCurve). curve (optional): the segment's known parameter curve
/// (FieldSeries). First,
/// one inversion at t = 1/2 and the end slopes give a quartic and an error
/// estimate (how far the ends' cubic Hermite misses the sample); when the
/// quartic, widened by twice that estimate, stays where the opacity is 0, the
/// segment is skipped without further work (Figure 8: half of the segments
/// that get here; TraceRay's derivative bounds skip 45 % of all before).
inline FieldFit FieldAlongSegment(const Mesh& m, const double* fieldCoeffs, const Ray& ray,
  const RaySegment& seg, TraceMethod method, double absTol, const TransferFunction* tf,
  BernsteinPoly& poly, TraceStats& stats, Vec3* splitAt = nullptr,
  const SegmentCurve* curve = nullptr)
{
  const int32_t e = seg.Element;
  const double* c = fieldCoeffs + 10 * static_cast<int64_t>(e);
  if (method != TraceMethod::Paper &&
    std::all_of(c + 1, c + 10, [c](double v) { return v == c[0]; }))
  {
    poly = Constant(c[0]); // a cell value, or a field constant over the element
    return FieldFit::Fitted;
  }
  if (m.IsLinearEdge(e))
  {
    const double f0 = EvalScalar(c, seg.Uvw0);
    const double f1 = EvalScalar(c, seg.Uvw1);
    // Affine map: parameters are linear in t, the field is exactly quadratic.
    const double fm = EvalScalar(c, 0.5 * (seg.Uvw0 + seg.Uvw1));
    poly = FromQuadratic(f0, 2 * fm - 0.5 * (f0 + f1), f1);
    stats.FieldEvaluations += 3;
    return FieldFit::Fitted;
  }
  const BezierTet tet = m.Element(e);
  const LocalTet local = MakeLocalTet(tet);
  const Vec3 x0 = ray.Origin + seg.S0 * ray.Direction;
  const Vec3 dx = (seg.S1 - seg.S0) * ray.Direction;
  if (method != TraceMethod::Paper)
  {
    const FieldSeriesResult sr =
      FieldSeries(local, c, seg.Uvw0, seg.Uvw1, x0, dx, absTol, poly, tf, curve);
    stats.FieldEvaluations += 2;
    if (sr.Transparent)
    {
      return FieldFit::Transparent;
    }
    if (!sr.Converged && sr.HaveMidpoint && splitAt)
    {
      // Each half is within the series' reach: cheaper than the fit.
      *splitAt = sr.Midpoint;
      return FieldFit::NotConverged;
    }
    if (sr.Converged)
    {
      if (tf && !tf->NowhereTransparent)
      {
        double lo, hi;
        CoefficientBounds(poly, lo, hi);
        if (tf->IsTransparentOver(lo - absTol, hi + absTol))
        {
          return FieldFit::Transparent;
        }
      }
      return FieldFit::Fitted;
    }
  }
  const double f0 = EvalScalar(c, seg.Uvw0);
  const double f1 = EvalScalar(c, seg.Uvw1);
  Vec3 w0, w1;
  const bool haveTangents = ParameterTangents(tet, ray.Direction, seg.Uvw0, seg.Uvw1, w0, w1);
  if (method == TraceMethod::Paper)
  {
    const Vec3 b = haveTangents ? ParameterCurveControl(seg.Uvw0, seg.Uvw1, w0, w1)
                                : 0.5 * (seg.Uvw0 + seg.Uvw1);
    // Section 5.2 step 4: a segment whose curve midpoint lies outside the
    // standard tetrahedron is outside the element. The curve itself is only
    // the paper's estimate: a segment running near a face of a twisted element
    // had its midpoint at 1.6e-4 outside while the true one is 1.3e-3 inside
    // (Figure 8, pixel (179, 274): a whole pixel lost at 1e-6), so only a
    // midpoint more than 1e-2 outside (parameter units) is taken as outside.
    const Vec3 mid = QuadraticCurve(seg.Uvw0, b, seg.Uvw1, 0.5);
    const double tol = 1e-2;
    if (mid.x < -tol || mid.y < -tol || mid.z < -tol || mid.x + mid.y + mid.z > 1 + tol)
    {
      return FieldFit::Transparent;
    }
    const double fm = EvalScalar(c, mid);
    poly = FromQuadratic(f0, 2 * fm - 0.5 * (f0 + f1), f1);
    stats.FieldEvaluations += 3;
    return FieldFit::Fitted;
  }
  InverseOptions io;
  io.OutsideBox = 0.5;
  const double ds = seg.S1 - seg.S0;
  const Vec3 d0 = ds * w0, d1 = ds * w1; // parameter-curve derivatives per unit t
  // FitAdaptive keeps its own samples (its grids are nested); only t = 1/2,
  // the pre-check's sample and a node of every grid, is kept here.
  double halfValue = 0;
  bool haveHalf = false;
  auto field = [&](double t) -> double
  {
    if (t <= 0)
    {
      return f0;
    }
    if (t >= 1)
    {
      return f1;
    }
    if (t == 0.5 && haveHalf)
    {
      return halfValue;
    }
    const Vec3 guess = haveTangents ? HermiteCurve(seg.Uvw0, d0, seg.Uvw1, d1, t)
                                    : (1 - t) * seg.Uvw0 + t * seg.Uvw1;
    const Vec3 x = x0 + t * dx;
    ++stats.FieldEvaluations;
    Vec3 uvw;
    double v;
    if (InvertNear(local, x, guess, uvw))
    {
      v = EvalScalar(c, uvw);
    }
    else
    {
      // Inside the element by construction; a Failed inversion (never seen
      // on valid elements) falls back to the predictor rather than to garbage.
      const InverseResult r = LocateInElement(tet, x, &guess, io);
      v = EvalScalar(c, r.Status == InverseStatus::Failed ? guess : r.Uvw);
    }
    if (t == 0.5)
    {
      halfValue = v;
      haveHalf = true;
    }
    return v;
  };
  if (tf && haveTangents)
  {
    // Transparency pre-check for one inversion: the end values and slopes
    // (the slopes come with the tangents) and the value at t = 1/2 give the
    // quartic through all five; the cubic Hermite of the ends alone misses
    // f(1/2) by delta, a fresh sample's measure of what the ends do not tell.
    const double g0 = Dot(EvalScalarGradientParam(c, seg.Uvw0), d0);
    const double g1 = Dot(EvalScalarGradientParam(c, seg.Uvw1), d1);
    const double fm = field(0.5);
    const double delta = std::fabs(0.5 * (f0 + f1) + 0.125 * (g0 - g1) - fm);
    BernsteinPoly p4;
    p4.Degree = 4;
    p4.C[0] = f0;
    p4.C[1] = f0 + 0.25 * g0;
    p4.C[3] = f1 - 0.25 * g1;
    p4.C[4] = f1;
    p4.C[2] = (16 * fm - p4.C[0] - 4 * p4.C[1] - 4 * p4.C[3] - p4.C[4]) / 6;
    double lo, hi;
    CoefficientBounds(p4, lo, hi);
    const double margin = 2 * delta + absTol;
    if (tf->IsTransparentOver(lo - margin, hi + margin))
    {
      return FieldFit::Transparent;
    }
  }
  const FitResult fit = FitAdaptive(field, absTol, kMaxPolyDegree);
  poly = fit.P;
  return fit.Converged ? FieldFit::Fitted : FieldFit::NotConverged;
}

} // namespace cq

#endif
