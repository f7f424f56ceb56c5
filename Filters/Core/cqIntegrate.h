// SPDX-License-Identifier: BSD-3-Clause
// Transfer functions and the emission-absorption integral along one ray segment
// (DESIGN.md, "The compositing contract"). No VTK includes; header-only.
//
// On a segment of length L with field f(t), t in [0, 1], s = t L:
//   sigma(s) = -ln(1 - a(f(s))) / u            (a clamped to [0, 1], u = unit distance)
//   T(s)     = exp(-integral_0^s sigma)
//   C        = integral_0^L T(s) c(f(s)) sigma(s) ds   (premultiplied RGB)
// and the segment transmittance T(L). Front to back: RGB += Tray C, Tray *= T(L).
//
// Opaque points: where a reaches 1 the ray stops (the contract's "a = 1 is
// opaque"): C += T(s*) c(f(s*)), T = 0 from s* on. This applies also when a = 1
// at a single field value (a peak or a ramp end touching 1), where the integral
// of the log-singular sigma alone would stay finite.
#ifndef cqIntegrate_h
#define cqIntegrate_h

#include "cqPolynomial.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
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
inline double PwlEval(const std::vector<double>& X, const std::vector<double>& Y, double x,
  bool leftLimit = false)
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
  return Y[i - 1] + (x - x0) * ((Y[i] - Y[i - 1]) / (x1 - x0));
}

/// Largest opacity used in -ln(1 - a): 1 - 2^-53, so sigma <= 36.7 / u. Only
/// reached within round-off of a point where a = 1 (which is handled as
/// opaque), so the cap costs nothing but keeps every value finite.
constexpr double kMaxOpacity = 1.0 - DBL_EPSILON / 2;

/// Clamp to [0, 1]; NaN maps to 0.
inline double ClampUnit(double a)
{
  return a > 0 ? (a < 1 ? a : 1.0) : 0.0;
}

/// ln(1 - a) for a in [0, 1), relative error within 2^-51 (1.1 x 2^-52 measured
/// against long double, std::log1p 0.65; TestIntegrate). Why not std::log1p: glibc's is the old
/// fdlibm code, 15 ns against 9 ns for this on the project's machine, and the
/// integrators call it at every quadrature node. u = 1 - a rounds; the exact
/// residual (1 - a) - u = -((u - 1) + a) (u - 1 is exact by Sterbenz for u in
/// [1/2, 1], and for a >= 1/2 u itself is exact, the residual 0) gives the
/// first-order correction ln(1 + r/u) ~ r/u, whose dropped r^2/2u^2 is below
/// 2^-105 (|r| <= 2^-54, u >= 1/2). a = 1 gives -inf.
inline double LogOneMinus(double a)
{
  const double u = 1 - a;
  return u == 0 ? -HUGE_VAL : std::log(u) - ((u - 1) + a) / u;
}

/// Extinction coefficient sigma = -ln(1 - a) / u, stable near a = 1.
inline double Sigma(double a, double invUnit)
{
  a = a > 0 ? (a < kMaxOpacity ? a : kMaxOpacity) : 0.0;
  return -LogOneMinus(a) * invUnit;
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

  double OpacityLinear(double x) const { return ARef + (x - XRef) * SA; }
  /// Unclamped opacity, exact at the interval's end points.
  double OpacityExactAt(double x) const
  {
    return x == X0 ? A0 : (x == X1 ? A1 : OpacityLinear(x));
  }
  void Color(double x, double rgb[3]) const
  {
    for (int k = 0; k < 3; ++k)
    {
      rgb[k] = CRef[k] + (x - XRef) * SC[k];
    }
  }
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
  double UnitDistance = 1;

  // Filled by Finalize().
  std::vector<double> SplitX;      ///< split points used by the exact integrator
  std::vector<TFInterval> Intervals; ///< SplitX.size() + 1 intervals
  std::vector<int> NonTransparentBefore;   ///< # non-transparent intervals before index k
  double InvUnit = 1;              ///< 1 / UnitDistance
  double ColorScale = 1;           ///< max(1, max |colour|), for early termination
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
  void Breakpoints(std::vector<double>& out) const
  {
    out.clear();
    out.insert(out.end(), OpacityX.begin(), OpacityX.end());
    out.insert(out.end(), ColorX.begin(), ColorX.end());
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  bool IsFinalized() const { return Finalized; }

  /// Index into Intervals of the interval containing x (a split point belongs to
  /// the interval above it).
  int IntervalIndex(double x) const
  {
    return static_cast<int>(std::upper_bound(SplitX.begin(), SplitX.end(), x) - SplitX.begin());
  }

  /// Validate and build the integration tables. Returns false (and leaves the
  /// function unusable for the integrators, which then return "no effect") for
  /// mismatched array sizes, unsorted or non-finite values, or UnitDistance <= 0.
  ///
  /// Split points: all breakpoints plus the points where the linear opacity
  /// crosses 0 or 1 (so clamping never happens inside an interval), minus those
  /// breakpoints that have zero opacity on both sides (colour kinks where
  /// nothing is emitted need no split).
  bool Finalize()
  {
    Finalized = false;
    SplitX.clear();
    Intervals.clear();
    NonTransparentBefore.clear();
    const bool sizesOk = OpacityX.size() == Opacity.size() && ColorX.size() == R.size() &&
      ColorX.size() == G.size() && ColorX.size() == B.size();
    if (!sizesOk || !(UnitDistance > 0) || !std::isfinite(UnitDistance))
    {
      return false;
    }
    auto finiteSorted = [](const std::vector<double>& x)
    {
      for (size_t i = 0; i < x.size(); ++i)
      {
        if (!std::isfinite(x[i]) || (i > 0 && x[i] < x[i - 1]))
        {
          return false;
        }
      }
      return true;
    };
    auto finite = [](const std::vector<double>& v)
    {
      for (double y : v)
      {
        if (!std::isfinite(y))
        {
          return false;
        }
      }
      return true;
    };
    if (!finiteSorted(OpacityX) || !finiteSorted(ColorX) || !finite(Opacity) || !finite(R) ||
      !finite(G) || !finite(B))
    {
      return false;
    }
    InvUnit = 1.0 / UnitDistance;
    ColorScale = 1;
    for (const std::vector<double>* v : { &R, &G, &B })
    {
      for (double y : *v)
      {
        ColorScale = std::max(ColorScale, std::fabs(y));
      }
    }

    std::vector<double> xs;
    Breakpoints(xs);
    const size_t nb = xs.size();
    for (size_t k = 0; k + 1 < nb; ++k)
    {
      const double a0 = detail::PwlEval(OpacityX, Opacity, xs[k]);
      const double a1 = detail::PwlEval(OpacityX, Opacity, xs[k + 1], true);
      for (double level : { 0.0, 1.0 })
      {
        if ((a0 - level) * (a1 - level) < 0)
        {
          const double x = xs[k] + (level - a0) / (a1 - a0) * (xs[k + 1] - xs[k]);
          if (x > xs[k] && x < xs[k + 1])
          {
            xs.push_back(x);
          }
        }
      }
    }
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());

    // Elementary intervals e = 0..n between consecutive xs (outer two unbounded).
    const size_t n = xs.size();
    std::vector<TFInterval> elem(n + 1);
    for (size_t e = 0; e <= n; ++e)
    {
      TFInterval& I = elem[e];
      I.X0 = (e == 0) ? -HUGE_VAL : xs[e - 1];
      I.X1 = (e == n) ? HUGE_VAL : xs[e];
      double c0[3], c1[3];
      if (n == 0)
      {
        I.XRef = 0;
        I.A0 = I.A1 = OpacityAt(0);
        ColorAt(0, c0);
        std::copy(c0, c0 + 3, c1);
      }
      else
      {
        // Outer intervals are constant (clamping); evaluate at their finite end
        // from the inside of the interval.
        const double lo = (e == 0) ? xs[0] : xs[e - 1];
        const double hi = (e == n) ? xs[n - 1] : xs[e];
        const bool loLeft = (e == 0);     // (-inf, xs0]: value just below xs0
        const bool hiLeft = (e != n);     // [.., xs_e): value just below xs_e
        I.XRef = (e == 0) ? hi : lo;
        I.A0 = detail::PwlEval(OpacityX, Opacity, lo, loLeft);
        I.A1 = detail::PwlEval(OpacityX, Opacity, hi, hiLeft);
        c0[0] = detail::PwlEval(ColorX, R, lo, loLeft);
        c0[1] = detail::PwlEval(ColorX, G, lo, loLeft);
        c0[2] = detail::PwlEval(ColorX, B, lo, loLeft);
        c1[0] = detail::PwlEval(ColorX, R, hi, hiLeft);
        c1[1] = detail::PwlEval(ColorX, G, hi, hiLeft);
        c1[2] = detail::PwlEval(ColorX, B, hi, hiLeft);
      }
      const bool bounded = (e > 0 && e < n);
      const double w = bounded ? I.X1 - I.X0 : 1.0;
      I.ARef = (e == 0) ? I.A1 : I.A0;
      I.SA = bounded ? (I.A1 - I.A0) / w : 0.0;
      I.Constant = (I.SA == 0);
      for (int k = 0; k < 3; ++k)
      {
        I.CRef[k] = (e == 0) ? c1[k] : c0[k];
        I.SC[k] = bounded ? (c1[k] - c0[k]) / w : 0.0;
        I.Constant = I.Constant && I.SC[k] == 0;
      }
      if (!bounded)
      {
        I.A0 = I.A1 = I.ARef;
      }
      I.Transparent = std::max(I.A0, I.A1) <= 0;
      I.Opaque = std::min(I.A0, I.A1) >= 1;
    }

    // Drop split points with transparent intervals on both sides; merge those.
    Intervals.push_back(elem[0]);
    for (size_t k = 0; k < n; ++k)
    {
      const TFInterval& next = elem[k + 1];
      if (Intervals.back().Transparent && next.Transparent)
      {
        Intervals.back().X1 = next.X1;
        continue;
      }
      SplitX.push_back(xs[k]);
      Intervals.push_back(next);
    }
    NonTransparentBefore.assign(Intervals.size() + 1, 0);
    for (size_t k = 0; k < Intervals.size(); ++k)
    {
      NonTransparentBefore[k + 1] = NonTransparentBefore[k] + (Intervals[k].Transparent ? 0 : 1);
    }
    Finalized = true;
    return true;
  }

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
      // Intervals lo..hi overlap [fmin, fmax]. Interval lo may only touch fmin
      // with its upper end (outside the range: skip it); interval hi may only
      // touch fmax with its lower end (only its value there counts).
      const size_t ns = SplitX.size();
      size_t lo = static_cast<size_t>(
        std::lower_bound(SplitX.begin(), SplitX.end(), fmin) - SplitX.begin());
      const size_t hi = static_cast<size_t>(
        std::upper_bound(SplitX.begin(), SplitX.end(), fmax) - SplitX.begin());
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
};

/// Result of one segment: premultiplied RGB, transmittance T(L), the number of
/// transfer-function pieces integrated (non-transparent, closed form or
/// quadrature) and of field evaluations.
struct SegmentResult
{
  double RGB[3];
  double Transmittance;
  int Pieces;
  int Evaluations;
};

/// Front-to-back compositing: rgba[0..2] += T * seg.RGB, T *= seg.T,
/// rgba[3] = 1 - T. rgba is premultiplied.
inline void Composite(double rgba[4], double& transmittance, const SegmentResult& seg)
{
  for (int k = 0; k < 3; ++k)
  {
    rgba[k] += transmittance * seg.RGB[k];
  }
  transmittance *= seg.Transmittance;
  rgba[3] = 1.0 - transmittance;
}

/// Closed form for a constant field f over length L (constant cells, tests):
/// T = exp(-sigma L), C = c (1 - T), computed as -expm1 for small sigma L;
/// a >= 1 gives T = 0, C = c. Uses OpacityAt / ColorAt directly (no Finalize).
inline SegmentResult IntegrateConstantField(double f, double length, const TransferFunction& tf)
{
  SegmentResult r{ { 0, 0, 0 }, 1.0, 0, 0 };
  if (!(length > 0) || !(tf.UnitDistance > 0))
  {
    return r;
  }
  const double a = detail::ClampUnit(tf.OpacityAt(f));
  if (a <= 0)
  {
    return r;
  }
  double c[3];
  tf.ColorAt(f, c);
  r.Pieces = 1;
  if (a >= 1)
  {
    r.Transmittance = 0;
    std::copy(c, c + 3, r.RGB);
    return r;
  }
  const double tau = -detail::LogOneMinus(a) * length / tf.UnitDistance;
  const double alpha = -std::expm1(-tau);
  for (int k = 0; k < 3; ++k)
  {
    r.RGB[k] = c[k] * alpha;
  }
  r.Transmittance = std::exp(-tau);
  return r;
}

namespace detail
{
/// Gauss-Legendre rule of M points on [0, 1] with its collocation matrix
/// A[i][j] = integral_0^{X[i]} l_j, l_j the Lagrange basis on the nodes. Used as
/// the M-stage Gauss Runge-Kutta method (order 2M) for the system
///   tau' = sigma(s),  C' = exp(-tau) c(s) sigma(s),
/// which is explicit here because sigma and c do not depend on the state.
/// M = 5 (order 10) for tol >= 1e-7, M = 8 (order 16) below: fewest
/// evaluations per segment measured for each range (three-peak benchmark).
template <int M>
struct GaussTable
{
  double X[M], W[M], A[M][M];
  GaussTable()
  {
    const int m = M;
    const long double pi = 3.141592653589793238462643383279502884L;
    long double x[M], w[M];
    for (int i = 0; i < m; ++i)
    {
      long double z = std::cos(pi * (i + 0.75L) / (m + 0.5L));
      long double dp = 1;
      for (int it = 0; it < 100; ++it)
      {
        long double p0 = 1, p1 = z;
        for (int k = 2; k <= m; ++k)
        {
          const long double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = m * (z * p1 - p0) / (z * z - 1);
        const long double dz = p1 / dp;
        z -= dz;
        if (std::fabs(dz) < 1e-19L)
        {
          break;
        }
      }
      // Ascending order on [0, 1].
      x[m - 1 - i] = (1 + z) / 2;
      w[m - 1 - i] = 1 / ((1 - z * z) * dp * dp); // (2 / ((1-z^2) P'^2)) / 2
    }
    for (int i = 0; i < m; ++i)
    {
      X[i] = static_cast<double>(x[i]);
      W[i] = static_cast<double>(w[i]);
      for (int j = 0; j < m; ++j)
      {
        // l_j has degree m - 1: the m-point rule on [0, x_i] integrates it exactly.
        long double s = 0;
        for (int k = 0; k < m; ++k)
        {
          const long double y = x[i] * x[k];
          long double l = 1;
          for (int q = 0; q < m; ++q)
          {
            if (q != j)
            {
              l *= (y - x[q]) / (x[j] - x[q]);
            }
          }
          s += w[k] * l;
        }
        A[i][j] = static_cast<double>(x[i] * s);
      }
    }
  }
};

template <int M>
inline const GaussTable<M>& GetGaussTable()
{
  static const GaussTable<M> table;
  return table;
}

/// Local result of a sub-interval: optical depth and premultiplied colour as if
/// it started with T = 1.
struct SubResult
{
  double Tau;
  double C[3];
};

struct PieceContext
{
  const BernsteinPoly* F;
  const TFInterval* I;
  double Length;
  double InvUnit;
  int* Evaluations;
};

template <int M>
inline SubResult GaussStep(const PieceContext& pc, double p, double q)
{
  const GaussTable<M>& g = GetGaussTable<M>();
  const TFInterval& I = *pc.I;
  const double dt = q - p;
  const double h = pc.Length * dt;
  double sig[M], col[M][3], t[M], f[M];
  for (int i = 0; i < M; ++i)
  {
    t[i] = p + dt * g.X[i];
  }
  EvalMany<M>(*pc.F, t, f);
  for (int i = 0; i < M; ++i)
  {
    const double x = f[i] - I.XRef;
    sig[i] = Sigma(I.ARef + x * I.SA, pc.InvUnit);
    for (int k = 0; k < 3; ++k)
    {
      col[i][k] = I.CRef[k] + x * I.SC[k];
    }
  }
  *pc.Evaluations += M;
  SubResult r{ 0, { 0, 0, 0 } };
  for (int i = 0; i < M; ++i)
  {
    double tauI = 0;
    for (int j = 0; j < M; ++j)
    {
      tauI += g.A[i][j] * sig[j];
    }
    const double e = std::exp(-h * tauI) * g.W[i] * sig[i];
    r.Tau += g.W[i] * sig[i];
    for (int k = 0; k < 3; ++k)
    {
      r.C[k] += e * col[i][k];
    }
  }
  r.Tau *= h;
  for (int k = 0; k < 3; ++k)
  {
    r.C[k] *= h;
  }
  return r;
}

/// Running front-to-back state of one exact segment integration.
struct ExactAccumulator
{
  double C[3];
  double T;
  bool Done; // opaque point reached or T below the early-termination level
  int Pieces;
  int Evaluations;
};

/// Adaptive limits: depth 50 (sub-interval 2^-50 of a piece); the local
/// tolerance is tol * max(width, 1e-3) (width as a fraction of the original
/// segment), weighted by the transmittance in front of the sub-interval, so the
/// errors of all accepted sub-intervals sum to ~tol while log-singular ends
/// (a -> 1) still terminate.
constexpr int kExactMaxDepth = 50;
constexpr double kExactTolFloor = 1e-3;
/// Split points kept per segment before it is halved instead (no heap).
constexpr int kExactMaxSplits = 256;
constexpr int kExactMaxHalvings = 20;

inline void AccumulateSub(ExactAccumulator& acc, const SubResult& s)
{
  for (int k = 0; k < 3; ++k)
  {
    acc.C[k] += acc.T * s.C[k];
  }
  acc.T *= std::exp(-s.Tau);
}

inline void Wall(ExactAccumulator& acc, const TFInterval& I, double x)
{
  double c[3];
  I.Color(x, c);
  for (int k = 0; k < 3; ++k)
  {
    acc.C[k] += acc.T * c[k];
  }
  acc.T = 0;
  acc.Done = true;
}

/// Integrate the piece [ta, tb] of f lying in transfer-function interval I;
/// xa, xb are the exact field values at its ends.
template <int M>
inline void IntegratePiece(ExactAccumulator& acc, const BernsteinPoly& f, double length,
  const TransferFunction& tf, const TFInterval& I, double ta, double tb, double xa, double xb,
  bool fConstant, double tol, double paramScale, double tEarly)
{
  if (I.Transparent)
  {
    return;
  }
  if (I.Opaque || I.OpacityExactAt(xa) >= 1)
  {
    Wall(acc, I, xa);
    return;
  }
  ++acc.Pieces;
  if (I.Constant || fConstant)
  {
    const double tau = Sigma(I.OpacityLinear(xa), tf.InvUnit) * length * (tb - ta);
    const double alpha = -std::expm1(-tau);
    double c[3];
    I.Color(xa, c);
    for (int k = 0; k < 3; ++k)
    {
      acc.C[k] += acc.T * alpha * c[k];
    }
    acc.T *= std::exp(-tau);
  }
  else
  {
    struct Pending
    {
      double P, Q;
      SubResult Coarse;
      int Depth;
    };
    Pending stack[kExactMaxDepth + 2];
    int top = 0;
    const PieceContext pc{ &f, &I, length, tf.InvUnit, &acc.Evaluations };
    const SubResult coarse = GaussStep<M>(pc, ta, tb);
    // Faint piece: a stays within [A0, A1] here, so its whole contribution is
    // at most T tauMax max(1, |c|); when that is below the local tolerance any
    // estimate in [0, contribution] will do: keep the single step.
    const double tauMax =
      Sigma(std::max(I.A0, I.A1), tf.InvUnit) * length * (tb - ta);
    if (acc.T * tauMax * tf.ColorScale <= tol * std::max((tb - ta) * paramScale, kExactTolFloor))
    {
      AccumulateSub(acc, coarse);
    }
    else
    {
      stack[top++] = { ta, tb, coarse, 0 };
    }
    while (top > 0)
    {
      const Pending cur = stack[--top];
      const double m = 0.5 * (cur.P + cur.Q);
      const SubResult l = GaussStep<M>(pc, cur.P, m);
      const SubResult r = GaussStep<M>(pc, m, cur.Q);
      const double tl = std::exp(-l.Tau);
      SubResult fine{ l.Tau + r.Tau, { 0, 0, 0 } };
      double err = std::fabs(std::exp(-fine.Tau) - std::exp(-cur.Coarse.Tau));
      for (int k = 0; k < 3; ++k)
      {
        fine.C[k] = l.C[k] + tl * r.C[k];
        err = std::max(err, std::fabs(fine.C[k] - cur.Coarse.C[k]));
      }
      const double localTol = tol * std::max((cur.Q - cur.P) * paramScale, kExactTolFloor);
      if (acc.T * err <= localTol || cur.Depth >= kExactMaxDepth || !(m > cur.P && m < cur.Q))
      {
        AccumulateSub(acc, fine);
        if (acc.T < tEarly)
        {
          acc.Done = true;
          return;
        }
      }
      else
      {
        stack[top++] = { m, cur.Q, r, cur.Depth + 1 };
        stack[top++] = { cur.P, m, l, cur.Depth + 1 };
      }
    }
  }
  if (acc.T < tEarly)
  {
    acc.Done = true;
    return;
  }
  if (I.OpacityExactAt(xb) >= 1)
  {
    Wall(acc, I, xb); // a reaches 1 at the end of the piece
  }
}

template <int M>
inline void IntegrateExactRange(ExactAccumulator& acc, const BernsteinPoly& f, double length,
  const TransferFunction& tf, double tol, double paramScale, double tEarly, int halvings)
{
  double fmin, fmax;
  CoefficientBounds(f, fmin, fmax);
  if (tf.IsTransparentOver(fmin, fmax))
  {
    return;
  }
  const bool fConstant = (fmin == fmax);
  struct SplitPoint
  {
    double T;
    double X;
  };
  SplitPoint splits[kExactMaxSplits];
  int ns = 0;
  if (!fConstant)
  {
    const auto first = std::lower_bound(tf.SplitX.begin(), tf.SplitX.end(), fmin);
    const auto last = std::upper_bound(tf.SplitX.begin(), tf.SplitX.end(), fmax);
    LevelCrossing cross[kExactMaxSplits];
    const int nc = first == last
      ? 0
      : LevelCrossings(f, &*first, static_cast<int>(last - first), cross, kExactMaxSplits);
    if (nc > kExactMaxSplits && halvings < kExactMaxHalvings)
    {
      // Too many crossings for the fixed buffer: halve the segment instead.
      BernsteinPoly left, right;
      Split(f, 0.5, left, right);
      IntegrateExactRange<M>(
        acc, left, 0.5 * length, tf, tol, 0.5 * paramScale, tEarly, halvings + 1);
      if (!acc.Done)
      {
        IntegrateExactRange<M>(
          acc, right, 0.5 * length, tf, tol, 0.5 * paramScale, tEarly, halvings + 1);
      }
      return;
    }
    for (int i = 0; i < std::min(nc, kExactMaxSplits); ++i)
    {
      if (cross[i].T > 0 && cross[i].T < 1)
      {
        splits[ns++] = { cross[i].T, cross[i].Level };
      }
    }
    std::sort(splits, splits + ns, [](const SplitPoint& a, const SplitPoint& b) { return a.T < b.T; });
  }
  double ta = 0, xa = f.C[0];
  for (int i = 0; i <= ns && !acc.Done; ++i)
  {
    const double tb = (i < ns) ? splits[i].T : 1.0;
    const double xb = (i < ns) ? splits[i].X : f.C[f.Degree];
    if (tb > ta)
    {
      const double xm = fConstant ? fmin : Eval(f, 0.5 * (ta + tb));
      const TFInterval& I = tf.Intervals[static_cast<size_t>(tf.IntervalIndex(xm))];
      IntegratePiece<M>(acc, f, length, tf, I, ta, tb, xa, xb, fConstant, tol, paramScale, tEarly);
    }
    ta = tb;
    xa = xb;
  }
}
} // namespace detail

/// Reference-quality integral of one segment to absolute tolerance tol on RGB
/// and on 1 - T (tol is clamped to >= 1e-15).
///
/// Method: split [0, 1] at every t where f crosses a split point of the
/// transfer function (LevelCrossings: one root search for f', then one bracketed Newton per
/// crossing; only split points within f's
/// coefficient range), so on each piece a and c are linear in f and no narrow
/// peak can be stepped over. Per piece: transparent -> skipped without
/// evaluations; a and c constant -> closed form; otherwise the M-stage Gauss
/// Runge-Kutta method (M = 5 for tol >= 1e-7, else 8; order 2M) on
/// tau' = sigma, C' = e^-tau c sigma with adaptive bisection: a sub-interval is
/// accepted when one step and two half steps agree to the local tolerance
/// (see kExactTolFloor; the difference is weighted by the transmittance in
/// front), and the two halves are kept. A faint piece whose whole contribution
/// is provably below its tolerance share costs one step. Typical cost (three
/// narrow peaks, quadratic f): 40 field evaluations at tol 1e-6, 70 at 1e-10. Sub-intervals are
/// composited front to back, so attenuation inside a piece is exact up to the quadrature error.
/// Where a reaches 1 (an opaque interval, or a piece end at an a = 1 node) the ray stops: C += T c
/// there, T = 0. The segment also stops early once T < 1e-3 tol / max(1, |c|max), an error below
/// tol/1000. L <= 0 (or an invalid transfer function) gives C = 0, T = 1. A transfer function
/// without Finalize() is finalized into a temporary copy (slow: allocates).
inline SegmentResult IntegrateSegmentExact(
  const BernsteinPoly& f, double length, const TransferFunction& tf, double tol)
{
  SegmentResult res{ { 0, 0, 0 }, 1.0, 0, 0 };
  if (!(length > 0))
  {
    return res;
  }
  if (!tf.IsFinalized())
  {
    TransferFunction tmp(tf);
    return tmp.Finalize() ? IntegrateSegmentExact(f, length, tmp, tol) : res;
  }
  tol = std::max(tol, 1e-15);
  detail::ExactAccumulator acc{ { 0, 0, 0 }, 1.0, false, 0, 0 };
  const double tEarly = 1e-3 * tol / tf.ColorScale;
  if (tol >= 1e-7)
  {
    detail::IntegrateExactRange<5>(acc, f, length, tf, tol, 1.0, tEarly, 0);
  }
  else
  {
    detail::IntegrateExactRange<8>(acc, f, length, tf, tol, 1.0, tEarly, 0);
  }
  for (int k = 0; k < 3; ++k)
  {
    res.RGB[k] = acc.C[k];
  }
  res.Transmittance = acc.T;
  res.Pieces = acc.Pieces;
  res.Evaluations = acc.Evaluations;
  return res;
}

/// VTK-style uniform sampling: N = ceil(L / step) equal sub-steps of length
/// d = L / N (ceil taken with a 1e-12 relative guard, so L = 10 step gives 10,
/// not 11; N capped at 2^30), one sample at the centre of each, t_i = (i + 1/2)
/// / N, so the segment is covered exactly and consecutive segments tile the ray.
/// Per sample: opacity correction alpha = 1 - (1 - a)^(d / u), RGB += T alpha c,
/// T *= 1 - alpha (a = 1 gives alpha = 1). This is the midpoint rule for sigma
/// with exact per-step attenuation, the method VTK's mappers use. step <= 0
/// means one sample.
inline SegmentResult IntegrateSegmentSampled(
  const BernsteinPoly& f, double length, const TransferFunction& tf, double step)
{
  SegmentResult res{ { 0, 0, 0 }, 1.0, 0, 0 };
  if (!(length > 0))
  {
    return res;
  }
  if (!tf.IsFinalized())
  {
    TransferFunction tmp(tf);
    return tmp.Finalize() ? IntegrateSegmentSampled(f, length, tmp, step) : res;
  }
  double fmin, fmax;
  CoefficientBounds(f, fmin, fmax);
  if (tf.IsTransparentOver(fmin, fmax))
  {
    return res;
  }
  double nd = (step > 0) ? std::ceil(length / step * (1.0 - 1e-12)) : 1.0;
  nd = std::max(1.0, std::min(nd, 1073741824.0));
  const long n = static_cast<long>(nd);
  const double d = length / nd;
  const double expo = d * tf.InvUnit;
  double T = 1;
  for (long i = 0; i < n; ++i)
  {
    const double x = Eval(f, (i + 0.5) / nd);
    const TFInterval& I = tf.Intervals[static_cast<size_t>(tf.IntervalIndex(x))];
    if (I.Transparent)
    {
      continue;
    }
    const double a = detail::ClampUnit(I.OpacityLinear(x));
    if (a <= 0)
    {
      continue;
    }
    double c[3];
    I.Color(x, c);
    double alpha, keep;
    if (a >= 1)
    {
      alpha = 1;
      keep = 0;
    }
    else
    {
      const double lt = expo * detail::LogOneMinus(a);
      alpha = -std::expm1(lt);
      keep = std::exp(lt);
    }
    for (int k = 0; k < 3; ++k)
    {
      res.RGB[k] += T * alpha * c[k];
    }
    T *= keep;
    if (T == 0)
    {
      break;
    }
  }
  res.Transmittance = T;
  res.Pieces = 1;
  res.Evaluations = static_cast<int>(std::min<long>(n, 2147483647L));
  return res;
}

} // namespace cq

#endif
