// SPDX-License-Identifier: BSD-3-Clause
#include "cqTraceRay.h"

#include "cqFieldAlongSegment.h"

#include <algorithm>
#include <cmath>

namespace cq
{

double FieldToleranceForRay(const TraceInputs& in, const FieldSensitivity& s, double totalLength)
{
  const TraceOptions& opt = in.Options;
  if (opt.FieldTolerance > 0)
  {
    return std::max(in.FieldFloor, opt.FieldTolerance * in.FieldScale);
  }
  const double sensitivity = s.Color + s.PerLength * totalLength;
  // A field nothing depends on (constant colour and opacity) still gets a
  // fit: to its whole range.
  const double tol = sensitivity > 0 ? kFieldShare * opt.MaximumError / sensitivity : in.FieldScale;
  return std::max(in.FieldFloor, std::min(tol, in.FieldScale));
}

RayResult TraceRay(
  const TraceInputs& in, const Ray& ray, TraceScratch& scratch, TraceStats& stats, double sMax)
{
  RayResult result;
  const TraceScene& scene = *in.Scene;
  const double* fieldCoeffs = in.Field;
  const double* fieldBounds = in.Tables->Bounds.data();
  const TransferFunction& tf = *in.Transfer;
  const TraceOptions& opt = in.Options;
  double* rgba = result.RGBA;
  const Mesh& m = *scene.M;
  const double dirLen = Norm(ray.Direction);
  if (!(dirLen > 0))
  {
    return result;
  }
  // All hits, also beyond sMax: segments are clipped there (BuildSegments).
  CollectHits(scene, ray, 1e300, opt.Method == TraceMethod::Paper, scratch.Hits, in.Culling);
  stats.Hits += static_cast<int64_t>(scratch.Hits.size());
  // Hits closer than 1e-10 of the mesh size are one crossing.
  const uint8_t* visible =
    in.Culling && in.Culling->Active() ? in.Culling->Element.data() : nullptr;
  BuildSegments(m, ray, scratch.Hits, 1e-10 * scene.Size / dirLen, scratch.Segments, sMax, visible);
  double T = 1.0;
  // The integration budget per unit length (world units): each segment gets
  // its share, so the tolerances of all segments add up to the ray's.
  // Segments of elements that are transparent throughout take no share, so
  // culling them (ComputeCulling, after which every segment is visible)
  // changes no bit.
  auto invisible = [&](int32_t e)
  {
    const double* fb = fieldBounds + 2 * static_cast<int64_t>(e);
    return visible ? !visible[e] : tf.IsTransparentOver(fb[0], fb[1]);
  };
  double totalLength = 0;
  for (const RaySegment& seg : scratch.Segments)
  {
    if (!invisible(seg.Element))
    {
      totalLength += (seg.S1 - seg.S0) * dirLen;
    }
  }
  const double tolPerLength = totalLength > 0 ? IntegrationToleranceOf(opt) / totalLength : 0.0;
  const double absTol = FieldToleranceForRay(
    in, in.HaveSensitivity ? in.Sensitivity : SensitivityToField(tf), totalLength);
  SegmentPiece* stack = scratch.Pieces;
  auto cancelled = [&in, &result]()
  {
    result.Cancelled = in.Cancel && in.Cancel(in.CancelContext);
    return result.Cancelled;
  };
  for (const RaySegment& seg : scratch.Segments)
  {
    ++stats.Segments;
    if (result.FirstHit < 0)
    {
      result.FirstHit = seg.S0 * dirLen;
    }
    const double len = (seg.S1 - seg.S0) * dirLen;
    if (len <= 0 || invisible(seg.Element))
    {
      ++stats.SkippedSegments;
      continue;
    }
    if (!in.Tables->Derivatives.empty() && opt.Method != TraceMethod::Paper &&
      !tf.NowhereTransparent)
    {
      // Nothing to do when the opacity is 0 wherever f can be (no inversion
      // needed): |f'| <= G along the segment keeps f within (f0 + f1 -+ G len)
      // / 2, and |f''| <= K within K len^2 / 8 of the chord from f0 to f1.
      const double* c = fieldCoeffs + 10 * static_cast<int64_t>(seg.Element);
      const double* fb = fieldBounds + 2 * static_cast<int64_t>(seg.Element);
      const FieldDerivativeBounds& db = in.Tables->Derivatives[seg.Element];
      const double f0 = EvalScalar(c, seg.Uvw0), f1 = EvalScalar(c, seg.Uvw1);
      const double mid = 0.5 * (f0 + f1);
      const double half = 0.5 * db.Slope * len + absTol;
      const double bow = 0.125 * db.Curvature * len * len + absTol;
      const double lo = std::max(std::max(fb[0], mid - half), std::min(f0, f1) - bow);
      const double hi = std::min(std::min(fb[1], mid + half), std::max(f0, f1) + bow);
      if (lo <= hi && tf.IsTransparentOver(lo, hi))
      {
        ++stats.SkippedSegments;
        continue;
      }
    }
    // Split segments whose field does not fit one polynomial (steep layers).
    int top = 0;
    stack[top++] = SegmentPiece{ seg, 0 };
    while (top > 0)
    {
      if (cancelled())
      {
        return result;
      }
      const SegmentPiece p = stack[--top];
      BernsteinPoly poly;
      const bool maySplit = p.Depth < kMaxSplitDepth && top + 2 <= kSplitStack;
      Vec3 seriesMid(NAN, NAN, NAN); // set by the series when it asks for the split
      const FieldFit fit = FieldAlongSegment(m, fieldCoeffs, ray, p.Seg, opt.Method, absTol, &tf,
        poly, stats, maySplit ? &seriesMid : nullptr);
      const bool haveSeriesMid = !std::isnan(seriesMid.x);
      if (fit == FieldFit::Transparent)
      {
        ++stats.SkippedSegments;
        continue;
      }
      if (fit == FieldFit::NotConverged && maySplit)
      {
        ++stats.FitFailures;
        // Halve in s; the middle parameters by inversion from the series'
        // guess, else the curve's.
        RaySegment a = p.Seg, b = p.Seg;
        const double sm = 0.5 * (p.Seg.S0 + p.Seg.S1);
        const BezierTet tet = m.Element(p.Seg.Element);
        Vec3 guess = seriesMid;
        if (!haveSeriesMid)
        {
          Vec3 ctl;
          ParameterCurve(tet, ray.Direction, p.Seg.Uvw0, p.Seg.Uvw1, ctl);
          guess = QuadraticCurve(p.Seg.Uvw0, ctl, p.Seg.Uvw1, 0.5);
        }
        const Vec3 xm = ray.Origin + sm * ray.Direction;
        Vec3 um;
        if (!(haveSeriesMid && InvertNear(MakeLocalTet(tet), xm, guess, um) &&
              MinWeight(um) >= -1e-9))
        {
          const InverseResult r = LocateInElement(tet, xm, &guess);
          um = r.Status == InverseStatus::Failed ? guess : r.Uvw;
        }
        a.S1 = sm;
        a.Uvw1 = um;
        b.S0 = sm;
        b.Uvw0 = um;
        stack[top++] = SegmentPiece{ b, p.Depth + 1 }; // far half below: processed second
        stack[top++] = SegmentPiece{ a, p.Depth + 1 };
        continue;
      }
      const double plen = (p.Seg.S1 - p.Seg.S0) * dirLen;
      // This piece's share of the ray's budget. What it adds is scaled by the
      // transmittance in front of it, so its own tolerance may grow as 1 / T
      // (capped: the integrator's error control stays meaningful).
      const double segTol =
        std::min(1e-2, std::max(1e-15, tolPerLength * plen) / std::max(T, 1e-300));
      const SegmentResult r = opt.Method == TraceMethod::Exact
        ? IntegrateSegmentExact(poly, plen, tf, segTol)
        : IntegrateSegmentSampled(poly, plen, tf, opt.SampleDistance);
      Composite(rgba, T, r);
      if (T < opt.TerminationTransmittance)
      {
        return result;
      }
    }
  }
  return result;
}

} // namespace cq
