// SPDX-License-Identifier: BSD-3-Clause
// Transfer functions: VTK's piecewise-linear opacity and colour functions in
// plain arrays, and the tables (TFInterval) that Finalize() builds for the
// segment integrators of cqIntegrate.h. No VTK includes.
#ifndef cqTransferFunction_h
#define cqTransferFunction_h

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cq
{

namespace detail
{
/// Piecewise-linear interpolation with clamped ends (vtkPiecewiseFunction /
/// vtkColorTransferFunction with Clamping on, midpoint 0.5, sharpness 0).
/// X sorted ascending; repeated X make a jump: the default is the right limit
/// (the value just above x), leftLimit = true gives the value just below x.
/// Empty function: 0 (as VTK).
inline double PwlEval(
  const std::vector<double>& X, const std::vector<double>& Y, double x, bool leftLimit = false)
{
  const size_t n = std::min(X.size(), Y.size());
  if (n == 0)
  {
    return 0;
  }
  const double* b = X.data();
  const size_t i = static_cast<size_t>(
    (leftLimit ? std::lower_bound(b, b + n, x) : std::upper_bound(b, b + n, x)) - b);
  if (i == 0)
  {
    return Y[0];
  }
  if (i == n)
  {
    return Y[n - 1];
  }
  const double x0 = X[i - 1], x1 = X[i];
  if (leftLimit && x == x1)
  {
    return Y[i];
  }
  // The fraction first: (Y[i] - Y[i - 1]) / (x1 - x0) overflows for nodes a
  // denormal apart.
  return Y[i - 1] + ((x - x0) / (x1 - x0)) * (Y[i] - Y[i - 1]);
}
} // namespace detail

/// One interval between consecutive split points of a finalized transfer
/// function: opacity and colour are linear in f over it.
struct TFInterval
{
  double X0, X1;         ///< field range (-/+HUGE_VAL for the two clamped outer ones)
  double A0, A1;         ///< unclamped opacity at X0 (right limit) and X1 (left limit)
  double XRef;           ///< finite reference point of the linear forms below
  double ARef, SA;       ///< a(x) = ARef + (x - XRef) SA
  double CRef[3], SC[3]; ///< c(x) = CRef + (x - XRef) SC
  bool Transparent;      ///< a <= 0 on the whole interval: contributes nothing
  bool Opaque;           ///< a >= 1 on the whole interval
  bool Constant;         ///< a and c constant

  /// At x clamped to [X0, X1]: never extrapolated past the end values.
  double OpacityLinear(double x) const
  {
    return ARef + (std::min(std::max(x, X0), X1) - XRef) * SA;
  }
  /// Unclamped opacity, exact at the interval's end points.
  double OpacityExactAt(double x) const { return x == X0 ? A0 : (x == X1 ? A1 : OpacityLinear(x)); }
  void Color(double x, double rgb[3]) const
  {
    const double d = std::min(std::max(x, X0), X1) - XRef;
    for (int k = 0; k < 3; ++k)
    {
      rgb[k] = CRef[k] + d * SC[k];
    }
  }
};

/// A piece of the exact integrator: consecutive TFIntervals (Fine0..Fine1)
/// over which the opacity is one linear function and the colour continuous,
/// so the integrand is smooth but for kinks of the colour at the nodes
/// inside. The TFInterval members describe the opacity over the piece; its
/// colour is TransferFunction::PieceColor (CRef and SC hold only when
/// Fine0 == Fine1).
struct TFPiece : TFInterval
{
  int Fine0 = 0, Fine1 = 0;
  double MaxColorSlope = 0; ///< the largest |SC| of the covered intervals
};

/// VTK's transfer functions copied into plain arrays: scalar opacity nodes
/// (OpacityX[k], Opacity[k]) and RGB colour nodes (ColorX[k], R/G/B[k]), X sorted
/// ascending, linear in between, clamped to the end values outside. Call
/// Finalize() after filling (and after any change): it validates the arrays and
/// precomputes the tables the integrators use, so the per-segment code does not
/// allocate. OpacityAt / ColorAt / Breakpoints work without Finalize().
struct TransferFunction
{
  std::vector<double> OpacityX, Opacity;
  std::vector<double> ColorX, R, G, B;
  /// Optional, one per colour node: 1 where the colour is smooth through the
  /// node (a point resampled from a smooth curve, not a node of its own), so
  /// the exact integrator need not split there. Empty: no node is. The
  /// integrator then treats the table's corner there as the curve's smooth
  /// turn: its result holds to the tolerance asked for plus about the size of
  /// those corners (the table's own distance from the curve), so flag only
  /// points whose corners are below the tolerances used (the filters resample
  /// to a tenth of them).
  std::vector<uint8_t> ColorSmooth;
  double UnitDistance = 1;

  // Filled by Finalize().
  std::vector<double> SplitX;            ///< split points used by the exact integrator
  std::vector<TFInterval> Intervals;     ///< SplitX.size() + 1 intervals
  std::vector<int> NonTransparentBefore; ///< # non-transparent intervals before index k
  /// The exact integrator's pieces: Intervals merged across the smooth
  /// colour points inside a linear opacity (PieceX: the split points left).
  std::vector<double> PieceX;
  std::vector<TFPiece> Pieces; ///< PieceX.size() + 1
  /// PieceX and every kSplitStride-th smooth point: where a tight tolerance
  /// cuts the merged pieces, so that none holds more corners than its step
  /// halving can resolve.
  std::vector<double> PieceXDense;
  static constexpr int kSplitStride = 256;
  double InvUnit = 1;    ///< 1 / UnitDistance
  double ColorScale = 1; ///< max(1, max |colour|), for early termination
  /// No interval is transparent: nothing can be skipped, so no test is worth
  /// its cost (an opacity ramp with a floor).
  bool NowhereTransparent = false;
  bool Finalized = false;

  double OpacityAt(double f) const { return detail::PwlEval(OpacityX, Opacity, f); }
  void ColorAt(double f, double rgb[3]) const
  {
    rgb[0] = detail::PwlEval(ColorX, R, f);
    rgb[1] = detail::PwlEval(ColorX, G, f);
    rgb[2] = detail::PwlEval(ColorX, B, f);
  }

  /// Merged, sorted, unique x values of both functions: between consecutive
  /// breakpoints a(f) and c(f) are linear.
  void Breakpoints(std::vector<double>& out) const;

  bool IsFinalized() const { return Finalized; }

  /// Index into Intervals of the interval containing x (a split point belongs to
  /// the interval above it).
  int IntervalIndex(double x) const
  {
    return static_cast<int>(std::upper_bound(SplitX.begin(), SplitX.end(), x) - SplitX.begin());
  }

  /// Index into Pieces of the piece containing x (as IntervalIndex).
  int PieceIndex(double x) const
  {
    return static_cast<int>(std::upper_bound(PieceX.begin(), PieceX.end(), x) - PieceX.begin());
  }

  /// The colour at x (clamped to the piece) of one of Pieces.
  void PieceColor(const TFPiece& p, double x, double rgb[3]) const
  {
    if (p.Fine0 == p.Fine1)
    {
      p.Color(x, rgb);
      return;
    }
    x = std::min(std::max(x, p.X0), p.X1);
    const double* s = SplitX.data();
    const size_t k = static_cast<size_t>(std::upper_bound(s + p.Fine0, s + p.Fine1, x) - s);
    Intervals[k].Color(x, rgb);
  }

  /// Validate and build the integration tables. Returns false (and leaves the
  /// function unusable for the integrators, which then return "no effect") for
  /// mismatched array sizes, unsorted or non-finite values, or UnitDistance <= 0;
  /// `why` (optional) then says which array and entry. The integrators' results
  /// are finite for colours and opacities in [0, 1], what the filters pass
  /// (vtkCurvedQuadraticTransferFunction refuses other colours and clamps the
  /// opacity); colours near +-1e308 times a large extinction overflow.
  ///
  /// Split points: all breakpoints plus the points where the linear opacity
  /// crosses 0 or 1 (so clamping never happens inside an interval), minus those
  /// breakpoints that have zero opacity on both sides (colour kinks where
  /// nothing is emitted need no split).
  bool Finalize(std::string* why = nullptr);

  /// True when the opacity is exactly 0 (or clamps to 0) over all of
  /// [fmin, fmax]: a segment whose field stays in that range can be skipped.
  /// O(log n) after Finalize(), a scan of the nodes otherwise.
  bool IsTransparentOver(double fmin, double fmax) const
  {
    if (fmin > fmax)
    {
      std::swap(fmin, fmax);
    }
    if (!(fmin == fmin) || !(fmax == fmax))
    {
      return false;
    }
    if (Finalized)
    {
      if (NowhereTransparent)
      {
        return false;
      }
      // Intervals lo..hi overlap [fmin, fmax]. Interval lo may only touch fmin
      // with its upper end (outside the range: skip it); interval hi may only
      // touch fmax with its lower end (only its value there counts).
      const size_t ns = SplitX.size();
      size_t lo =
        static_cast<size_t>(std::lower_bound(SplitX.begin(), SplitX.end(), fmin) - SplitX.begin());
      const size_t hi =
        static_cast<size_t>(std::upper_bound(SplitX.begin(), SplitX.end(), fmax) - SplitX.begin());
      if (lo < ns && SplitX[lo] == fmin && lo < hi)
      {
        ++lo;
      }
      if (hi > lo && SplitX[hi - 1] == fmax)
      {
        return NonTransparentBefore[hi] - NonTransparentBefore[lo] == 0 && Intervals[hi].A0 <= 0;
      }
      return NonTransparentBefore[hi + 1] - NonTransparentBefore[lo] == 0;
    }
    // Unfinalized: the value at fmin (right limit), both limits at fmax, and the
    // nodes strictly inside.
    double amax = std::max({ detail::PwlEval(OpacityX, Opacity, fmin),
      detail::PwlEval(OpacityX, Opacity, fmax, true), detail::PwlEval(OpacityX, Opacity, fmax) });
    for (size_t k = 0; k < OpacityX.size() && k < Opacity.size(); ++k)
    {
      if (OpacityX[k] > fmin && OpacityX[k] < fmax)
      {
        amax = std::max(amax, Opacity[k]);
      }
    }
    return amax <= 0;
  }

private:
  void BuildPieces();
};

/// How much a field error can move a pixel, to first order: a field off by
/// at most e along a ray whose visible length is L changes its premultiplied
/// RGB by at most e (Color + PerLength L) and its alpha by e PerLength L / 2.
/// With Lc the largest colour slope, Ls the largest extinction slope
/// |d sigma / d f| = |a'| / ((1 - a) u) and C = ColorScale: C' sigma + C
/// sigma' in the emission gives Lc (1 - T) + C Ls L, the attenuation of what
/// follows another C Ls L: Color = Lc, PerLength = 2 C Ls. The extinction
/// slope is taken with a capped at kSensitivityMaxOpacity: near a = 1 the
/// linear bound diverges while the light behind is already gone (a field
/// error there moves an opaque wall, whose colour it barely changes).
struct FieldSensitivity
{
  double Color = 0;
  double PerLength = 0;
};
constexpr double kSensitivityMaxOpacity = 0.999;

/// Intervals narrower than this fraction of their position (or of the
/// field's scale, if larger) are steps: the one-ulp intervals that reproduce
/// VTK's clamping to a map's stored end colours (1e-4 off its curve there
/// after a colour space's round trip), or nodes placed on top of each other.
/// Their slope (1e12 for that one ulp) says nothing about what a field error
/// e does there: it moves the step by e / |f'| along a ray, so the pixel by
/// the step's height times the opacity over that length. SensitivityToField
/// leaves steps out; counted, they would bring every volume's field
/// tolerance down to round-off. (The intensity projections, whose pixel is
/// the function at one value, keep them: there a step's height is the
/// pixel's error. So do lit volumes: see the ray caster.)
constexpr double kStepWidth = 1e-10;

/// Whether interval I is a step (kStepWidth) of a function over a field of
/// scale fieldScale (its range's width; 0: positions alone).
inline bool IsStep(const TFInterval& I, double fieldScale)
{
  const double width = I.X1 - I.X0; // inf for the two clamped outer intervals
  return width <= kStepWidth * std::max({ std::fabs(I.X0), std::fabs(I.X1), fieldScale }) &&
    std::isfinite(width);
}

/// Over the non-transparent intervals of a finalized transfer function,
/// steps (IsStep) left out unless countSteps.
FieldSensitivity SensitivityToField(
  const TransferFunction& tf, double fieldScale = 0, bool countSteps = false);

} // namespace cq

#endif
