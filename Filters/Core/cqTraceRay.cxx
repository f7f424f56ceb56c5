// SPDX-License-Identifier: BSD-3-Clause
#include "cqTraceRay.h"

#include "cqFaceWalk.h"
#include "cqFieldAlongSegment.h"
#include "cqFieldExtrema.h"
#include "cqIsoSurface.h"

#include <algorithm>
#include <cmath>

namespace cq
{

double ProjectionSensitivity(const TransferFunction& tf)
{
  double c = 0, a = 0;
  for (const TFInterval& iv : tf.Intervals)
  {
    a = std::max(a, std::abs(iv.SA));
    for (int k = 0; k < 3; ++k)
    {
      c = std::max(c, std::abs(iv.SC[k]));
    }
  }
  return c + tf.ColorScale * a;
}

namespace
{
enum class Walk
{
  Continue,
  Stop,
  Cancelled,
};

/// What a piece's visitor asks for next.
enum class PieceAction
{
  Continue,
  Stop,
  Split, ///< halve the piece and visit the halves (only when it may split)
};

/// Segment i's parameter curve from the face walk, if it found one.
const SegmentCurve* CurveOf(const TraceScratch& scratch, size_t i)
{
  const bool have = scratch.Curves.size() == scratch.Segments.size() && scratch.Curves[i].Order > 0;
  return have ? &scratch.Curves[i] : nullptr;
}

/// Walks one segment front to back in pieces whose field fits one
/// polynomial (halving where it does not) and hands each piece and its
/// polynomial to visit(piece, poly, maySplit), which says what next. tf (optional):
/// pieces whose field provably stays where its opacity is 0 are skipped.
/// curve (optional): the segment's parameter curve, for its first piece.
template <class Visit>
Walk ForEachPiece(const TraceInputs& in, const Ray& ray, const RaySegment& seg, double absTol,
  const TransferFunction* tf, TraceScratch& scratch, TraceStats& stats, Visit&& visit,
  const SegmentCurve* curve = nullptr)
{
  const Mesh& m = *in.Scene->M;
  const TraceOptions& opt = in.Options;
  SegmentPiece* stack = scratch.Pieces;
  int top = 0;
  stack[top++] = SegmentPiece{ seg, 0 };
  while (top > 0)
  {
    if (in.Cancel && in.Cancel(in.CancelContext))
    {
      return Walk::Cancelled;
    }
    const SegmentPiece p = stack[--top];
    BernsteinPoly poly;
    const bool maySplit = p.Depth < kMaxSplitDepth && top + 2 <= kSplitStack;
    Vec3 seriesMid(NAN, NAN, NAN); // set by the series when it asks for the split
    const FieldFit fit = FieldAlongSegment(m, in.Field, ray, p.Seg, opt.Method, absTol, tf, poly,
      stats, maySplit ? &seriesMid : nullptr, p.Depth == 0 ? curve : nullptr);
    const bool haveSeriesMid = !std::isnan(seriesMid.x);
    if (fit == FieldFit::Transparent)
    {
      ++stats.SkippedSegments;
      continue;
    }
    PieceAction action = PieceAction::Split;
    if (fit != FieldFit::NotConverged || !maySplit)
    {
      action = visit(p.Seg, poly, maySplit);
      if (action == PieceAction::Stop)
      {
        return Walk::Stop;
      }
    }
    if (action == PieceAction::Split && maySplit)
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
    }
  }
  return Walk::Continue;
}

/// Where the field of a segment of length len (world units) can be: the
/// element's field bounds, narrowed with the derivative bounds when the
/// tables have them (|f'| <= G along the segment keeps f within (f0 + f1 -+
/// G len) / 2, and |f''| <= K within K len^2 / 8 of the chord from f0 to
/// f1), widened by absTol.
void SegmentFieldRange(
  const TraceInputs& in, const RaySegment& seg, double len, double absTol, double& lo, double& hi)
{
  const double* fb = in.Tables->Bounds.data() + 2 * static_cast<int64_t>(seg.Element);
  lo = fb[0];
  hi = fb[1];
  if (in.Tables->Derivatives.empty() || in.Options.Method == TraceMethod::Paper)
  {
    return;
  }
  const double* c = in.Field + 10 * static_cast<int64_t>(seg.Element);
  const FieldDerivativeBounds& db = in.Tables->Derivatives[seg.Element];
  const double f0 = EvalScalar(c, seg.Uvw0), f1 = EvalScalar(c, seg.Uvw1);
  const double mid = 0.5 * (f0 + f1);
  const double half = 0.5 * db.Slope * len + absTol;
  const double bow = 0.125 * db.Curvature * len * len + absTol;
  lo = std::max(std::max(fb[0], mid - half), std::min(f0, f1) - bow);
  hi = std::min(std::min(fb[1], mid + half), std::max(f0, f1) + bow);
}

/// CollectFragments: cuts a ray's light into runs of consecutive segments.
/// Begin(seg) before a segment is used (or skipped) closes the open run when
/// seg starts past its end (a gap: other processes' cells, or outside),
/// pushing the run's light and starting the next one from transmittance 1.
struct RunCutter
{
  std::vector<RayFragment>* Out = nullptr; // nullptr: one run, nothing pushed
  double GapTol = 0;
  double DirLen = 1;
  bool Open = false;
  double Start = 0, End = 0;

  void Begin(const RaySegment& seg, RayResult& result, double& T)
  {
    if (!this->Out)
    {
      return;
    }
    if (this->Open && seg.S0 > this->End + this->GapTol)
    {
      this->Close(result, T);
    }
    if (!this->Open)
    {
      this->Open = true;
      this->Start = seg.S0;
    }
    this->End = std::max(this->End, seg.S1);
  }

  void Close(RayResult& result, double& T)
  {
    if (!this->Out || !this->Open)
    {
      return;
    }
    RayFragment f;
    f.S = this->Start;
    f.Depth = static_cast<float>(result.FirstHit);
    for (int c = 0; c < 3; ++c)
    {
      f.RGB[c] = static_cast<float>(result.RGBA[c]);
    }
    f.Transmittance = static_cast<float>(T);
    this->Out->push_back(f);
    this->Open = false;
    result = RayResult();
    T = 1.0;
  }
};

/// Crossings of one piece taken at once (more: the piece is halved).
constexpr int kMaxIsoCrossings = 64;

/// Every crossing of an iso value, front to back, an opaque layer of the
/// value's opacity and shaded colour.
RayResult TraceIsosurface(
  const TraceInputs& in, const Ray& ray, TraceScratch& scratch, TraceStats& stats, double dirLen)
{
  RayResult result;
  const TransferFunction& tf = *in.Transfer;
  const double* levels = in.IsoValues;
  const int nLevels = in.NumberOfIsoValues;
  const double absTol = std::max(in.FieldFloor, kIsoFitTolerance * in.FieldScale);
  // Hit positions to round-off: 1e-12 of the mesh's size.
  const double sTol = 1e-12 * in.Scene->Size / dirLen;
  const Vec3 toViewer = (-1.0 / dirLen) * ray.Direction;
  double T = 1.0;
  IsoCrossing hits[kMaxIsoCrossings];
  RunCutter runs{ in.CollectFragments ? &scratch.Fragments : nullptr,
    2e-10 * in.Scene->Size / dirLen, dirLen };
  for (size_t si = 0; si < scratch.Segments.size(); ++si)
  {
    const RaySegment& seg = scratch.Segments[si];
    const SegmentCurve* curve = CurveOf(scratch, si);
    ++stats.Segments;
    runs.Begin(seg, result, T);
    const double len = (seg.S1 - seg.S0) * dirLen;
    double lo, hi;
    if (len > 0)
    {
      SegmentFieldRange(in, seg, len, absTol, lo, hi);
    }
    if (!(len > 0) || lo > hi || levels[nLevels - 1] < lo || levels[0] > hi ||
      std::lower_bound(levels, levels + nLevels, lo) ==
        std::upper_bound(levels, levels + nLevels, hi))
    {
      ++stats.SkippedSegments;
      continue;
    }
    const double* coeffs = in.Field + 10 * static_cast<int64_t>(seg.Element);
    const Walk w = ForEachPiece(
      in, ray, seg, absTol, nullptr, scratch, stats,
      [&](const RaySegment& piece, const BernsteinPoly& poly, bool maySplit)
      {
        const int n = IsoCrossings(*in.Scene->M, coeffs, ray, piece, poly, absTol, levels, nLevels,
          sTol, hits, kMaxIsoCrossings);
        if (n > kMaxIsoCrossings && maySplit)
        {
          return PieceAction::Split; // more layers than the buffer: halve the piece
        }
        for (int k = 0; k < std::min(n, kMaxIsoCrossings); ++k)
        {
          const double a = std::min(1.0, std::max(0.0, tf.OpacityAt(hits[k].Value)));
          if (a <= 0)
          {
            continue;
          }
          if (result.FirstHit < 0)
          {
            result.FirstHit = hits[k].S * dirLen;
          }
          double base[3], rgb[3];
          tf.ColorAt(hits[k].Value, base);
          Shade(in.Light, base, hits[k].Gradient, toViewer, rgb);
          for (int c = 0; c < 3; ++c)
          {
            result.RGBA[c] += T * a * rgb[c];
          }
          result.RGBA[3] += T * a;
          T *= 1 - a;
          if (T < in.Options.TerminationTransmittance)
          {
            return PieceAction::Stop;
          }
        }
        return PieceAction::Continue;
      },
      curve);
    if (w == Walk::Cancelled)
    {
      result.Cancelled = true;
      return result;
    }
    if (w == Walk::Stop)
    {
      break;
    }
  }
  runs.Close(result, T);
  return result;
}

/// The colour and opacity at the field's extreme or mean along the ray.
RayResult TraceProjection(
  const TraceInputs& in, const Ray& ray, TraceScratch& scratch, TraceStats& stats, double dirLen)
{
  RayResult result;
  const TransferFunction& tf = *in.Transfer;
  const BlendMode mode = in.Options.Blend;
  const double slope = in.HaveSensitivity ? in.ProjectionSlope : ProjectionSensitivity(tf);
  // The pixel moves by at most slope x the field's error: the field's share
  // of MaximumError.
  const double absTol = in.Options.FieldTolerance > 0
    ? std::max(in.FieldFloor, in.Options.FieldTolerance * in.FieldScale)
    : std::max(in.FieldFloor,
        std::min(in.FieldScale,
          slope > 0 ? kFieldShare * in.Options.MaximumError / slope : in.FieldScale));
  ProjectionState state;
  bool& any = state.Any;
  double &best = state.Best, &sum = state.Sum, &total = state.Total;
  for (size_t si = 0; si < scratch.Segments.size(); ++si)
  {
    const RaySegment& seg = scratch.Segments[si];
    const SegmentCurve* curve = CurveOf(scratch, si);
    ++stats.Segments;
    if (result.FirstHit < 0)
    {
      result.FirstHit = seg.S0 * dirLen;
    }
    const double len = (seg.S1 - seg.S0) * dirLen;
    if (!(len > 0))
    {
      ++stats.SkippedSegments;
      continue;
    }
    if (any && mode != BlendMode::AverageIntensity)
    {
      // Nothing here can beat the extreme so far.
      double lo, hi;
      SegmentFieldRange(in, seg, len, absTol, lo, hi);
      if (mode == BlendMode::MaximumIntensity ? hi <= best : lo >= best)
      {
        ++stats.SkippedSegments;
        continue;
      }
    }
    const Walk w = ForEachPiece(
      in, ray, seg, absTol, nullptr, scratch, stats,
      [&](const RaySegment& piece, const BernsteinPoly& poly, bool)
      {
        const PolyExtent e = ExtentOf(poly);
        const double plen = (piece.S1 - piece.S0) * dirLen;
        if (mode == BlendMode::MaximumIntensity)
        {
          best = any ? std::max(best, e.Max) : e.Max;
        }
        else if (mode == BlendMode::MinimumIntensity)
        {
          best = any ? std::min(best, e.Min) : e.Min;
        }
        sum += e.Mean * plen;
        total += plen;
        any = true;
        return PieceAction::Continue;
      },
      curve);
    if (w == Walk::Cancelled)
    {
      result.Cancelled = true;
      return result;
    }
  }
  state.FirstHit = result.FirstHit;
  if (in.CollectFragments)
  {
    result.Projection = state;
  }
  FinishProjection(tf, mode, state, result.RGBA);
  return result;
}
}

double FieldToleranceForRay(const TraceInputs& in, const FieldSensitivity& s, double totalLength)
{
  const TraceOptions& opt = in.Options;
  if (opt.FieldTolerance > 0)
  {
    return std::max(in.FieldFloor, opt.FieldTolerance * in.FieldScale);
  }
  // Lit volumes: the gain D <= Ambient + Diffuse scales the colour's
  // sensitivity, and the light's fits take kLightShare of the field's share.
  const bool lit = in.Shade || (in.GradientOpacity && in.GradientOpacity->Active());
  const double gain = in.Shade ? std::max(1.0, in.Light.Ambient + in.Light.Diffuse) : 1.0;
  const double share = lit ? kFieldShare - kLightShare : kFieldShare;
  // The brightest emission, relative to the unlit one, for the attenuation
  // of what lies behind.
  const double emit = in.Shade && in.Transfer
    ? gain + in.Light.Specular / std::max(in.Transfer->ColorScale, 1e-300)
    : 1.0;
  const double sensitivity = gain * s.Color + emit * s.PerLength * totalLength;
  // A field nothing depends on (constant colour and opacity) still gets a
  // fit: to its whole range.
  const double tol = sensitivity > 0 ? share * opt.MaximumError / sensitivity : in.FieldScale;
  return std::max(in.FieldFloor, std::min(tol, in.FieldScale));
}

RayResult TraceRay(
  const TraceInputs& in, const Ray& ray, TraceScratch& scratch, TraceStats& stats, double sMax)
{
  const TraceScene& scene = *in.Scene;
  const double* fieldBounds = in.Tables->Bounds.data();
  const TransferFunction& tf = *in.Transfer;
  const TraceOptions& opt = in.Options;
  const Mesh& m = *scene.M;
  scratch.Fragments.clear();
  const double dirLen = Norm(ray.Direction);
  if (!(dirLen > 0))
  {
    return RayResult();
  }
  // Hits closer than 1e-10 of the mesh size are one crossing.
  const double groupTol = 1e-10 * scene.Size / dirLen;
  const uint8_t* visible =
    in.Culling && in.Culling->Active() ? in.Culling->Element.data() : nullptr;
  // The face walk where every element may be seen; with culling the face
  // hits skip the hidden elements in one BVH traversal, where the walk would
  // cross them element by element. Small meshes: kWalkMinElements.
  bool walked = false;
  if (opt.FaceWalk && opt.Method == TraceMethod::Exact && !visible &&
    m.NumElements() >= kWalkMinElements)
  {
    WalkStats ws;
    walked = WalkSegments(scene, ray, groupTol, scratch.Segments, sMax, ws, &scratch.Curves);
    stats.Hits += ws.Hits;
    stats.WalkFallbacks += walked ? 0 : 1;
  }
  if (!walked)
  {
    scratch.Curves.clear();
    // All hits, also beyond sMax: segments are clipped there (BuildSegments).
    CollectHits(scene, ray, 1e300, opt.Method == TraceMethod::Paper, scratch.Hits, in.Culling);
    stats.Hits += static_cast<int64_t>(scratch.Hits.size());
    BuildSegments(m, ray, scratch.Hits, groupTol, scratch.Segments, sMax, visible);
  }
  if (opt.Blend == BlendMode::Isosurface)
  {
    return TraceIsosurface(in, ray, scratch, stats, dirLen);
  }
  if (opt.Blend != BlendMode::Composite)
  {
    return TraceProjection(in, ray, scratch, stats, dirLen);
  }
  RayResult result;
  double* rgba = result.RGBA;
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
  if (in.LengthBox)
  {
    totalLength = ChordLength(*in.LengthBox, ray, sMax);
  }
  else
  {
    for (const RaySegment& seg : scratch.Segments)
    {
      if (!invisible(seg.Element))
      {
        totalLength += (seg.S1 - seg.S0) * dirLen;
      }
    }
  }
  const double tolPerLength = totalLength > 0 ? IntegrationToleranceOf(opt) / totalLength : 0.0;
  const bool litVolume = in.Shade || (in.GradientOpacity && in.GradientOpacity->Active());
  const double absTol = FieldToleranceForRay(in,
    in.HaveSensitivity ? in.Sensitivity : SensitivityToField(tf, in.FieldScale, litVolume),
    totalLength);
  // Lit volumes: the light's fits take kLightShare; a fit error e moves the
  // emission c D + S by (ColorScale + 1) e at most.
  const bool lit = opt.Method == TraceMethod::Exact && litVolume;
  const double lightTol = kLightShare * opt.MaximumError / (tf.ColorScale + 1);
  SegmentLight light;
  light.Light = in.Shade ? &in.Light : nullptr;
  light.GradOpacity =
    in.GradientOpacity && in.GradientOpacity->Active() ? in.GradientOpacity : nullptr;
  light.ToViewer = (-1.0 / dirLen) * ray.Direction;
  RunCutter runs{ in.CollectFragments ? &scratch.Fragments : nullptr, 2e-10 * scene.Size / dirLen,
    dirLen };
  for (size_t si = 0; si < scratch.Segments.size(); ++si)
  {
    const RaySegment& seg = scratch.Segments[si];
    const SegmentCurve* curve = CurveOf(scratch, si);
    ++stats.Segments;
    runs.Begin(seg, result, T);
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
      // Nothing to do when the opacity is 0 wherever f can be (no inversion needed).
      double lo, hi;
      SegmentFieldRange(in, seg, len, absTol, lo, hi);
      if (lo <= hi && tf.IsTransparentOver(lo, hi))
      {
        ++stats.SkippedSegments;
        continue;
      }
    }
    const Walk w = ForEachPiece(
      in, ray, seg, absTol, &tf, scratch, stats,
      [&](const RaySegment& piece, const BernsteinPoly& poly, bool maySplit)
      {
        const SegmentLight* lp = nullptr;
        if (lit)
        {
          const LightFit lf = FitSegmentLight(
            m, in.Field + 10 * static_cast<int64_t>(piece.Element), ray, piece, lightTol, light);
          stats.FieldEvaluations += lf.Evaluations;
          if (!lf.Converged && maySplit)
          {
            ++stats.FitFailures;
            return PieceAction::Split;
          }
          lp = &light;
        }
        const double plen = (piece.S1 - piece.S0) * dirLen;
        // This piece's share of the ray's budget. What it adds is scaled by
        // the transmittance in front of it, so its own tolerance may grow as
        // 1 / T (capped: the integrator's error control stays meaningful).
        const double segTol =
          std::min(1e-2, std::max(1e-15, tolPerLength * plen) / std::max(T, 1e-300));
        const SegmentResult r = opt.Method == TraceMethod::Exact
          ? IntegrateSegmentExact(poly, plen, tf, segTol, lp)
          : IntegrateSegmentSampled(poly, plen, tf, opt.SampleDistance);
        Composite(rgba, T, r);
        return T < opt.TerminationTransmittance ? PieceAction::Stop : PieceAction::Continue;
      },
      curve);
    if (w != Walk::Continue)
    {
      result.Cancelled = w == Walk::Cancelled;
      if (!result.Cancelled)
      {
        runs.Close(result, T);
      }
      return result;
    }
  }
  runs.Close(result, T);
  return result;
}

} // namespace cq
