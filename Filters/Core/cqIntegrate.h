// SPDX-License-Identifier: BSD-3-Clause
// The emission-absorption integral along one ray segment (docs/design.md, "The
// compositing contract"); the transfer functions are in cqTransferFunction.h.
// No VTK includes; the per-segment code is inline.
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
#include "cqSegmentLight.h"
#include "cqTransferFunction.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <vector>

namespace cq
{

namespace detail
{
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
  // Inline on purpose: built where it is used, the table never escapes, so GaussStep
  // keeps its entries in registers across its log and exp calls (an out-of-line
  // constructor costs GaussStep<8> 4 % more instructions).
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
  /// The optical depth to the step's first node exceeds kStiffDepth: every
  /// node sees less than e^-8 of the light entering the step, so the rule
  /// misses almost all of what the step emits (for very stiff extinction it
  /// returns C ~ 0 for an opaque step, and so do both its halves: the
  /// step-halving error estimate cannot see it). Such a step is halved until
  /// it is not stiff (kExactMaxDepth: see IntegratePiece for the limit there).
  bool Stiff;
};

/// See SubResult::Stiff. A step with tau(first node) <= 8 resolves its light
/// well enough that its halves differ from it by far more than any local
/// tolerance when it is inaccurate (the half steps' first nodes see >= e^-4).
/// Only steps whose whole optical depth exceeds 8 / X[0] (170 at M = 5, 400 at
/// M = 8) can be stiff: ordinary scenes never take this path, and a very stiff
/// piece costs 2 steps per halving of its front sub-interval until that one is
/// resolved (the ray is then opaque: early termination).
constexpr double kStiffDepth = 8;

struct PieceContext
{
  const BernsteinPoly* F;
  const TFPiece* I;
  const TransferFunction* TF;
  double Length;
  double InvUnit;
  int* Evaluations;
  const SegmentLight* Light; ///< lit volumes, else nullptr
};

/// The emitted colour at t of a lit piece: c D(t) + S(t).
inline void LightColor(const SegmentLight& L, double t, double c[3])
{
  if (L.Light)
  {
    const LightSample s = LightAt(L, t);
    for (int k = 0; k < 3; ++k)
    {
      c[k] = c[k] * s.D + s.S;
    }
  }
}

/// The gradient opacity's factor at t of a lit piece, in [0, 1].
inline double LightOpacity(const SegmentLight* L, double t)
{
  return L && L->GradOpacity ? LightAt(*L, t).G : 1.0;
}

template <int M>
inline SubResult GaussStep(const PieceContext& pc, double p, double q)
{
  const GaussTable<M>& g = GetGaussTable<M>();
  const TFPiece& I = *pc.I;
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
    // Inside the piece's interval: a fitted field a rounding outside it would
    // extrapolate the linear colour and opacity past their end values.
    const double xc = std::min(std::max(f[i], I.X0), I.X1);
    const double x = xc - I.XRef;
    LightSample ls;
    if (pc.Light)
    {
      ls = LightAt(*pc.Light, t[i]);
      sig[i] = Sigma((I.ARef + x * I.SA) * ls.G, pc.InvUnit);
    }
    else
    {
      sig[i] = Sigma(I.ARef + x * I.SA, pc.InvUnit);
    }
    if (I.Fine0 == I.Fine1)
    {
      for (int k = 0; k < 3; ++k)
      {
        col[i][k] = I.CRef[k] + x * I.SC[k];
      }
    }
    else
    {
      pc.TF->PieceColor(I, xc, col[i]);
    }
    if (pc.Light && pc.Light->Light)
    {
      for (int k = 0; k < 3; ++k)
      {
        col[i][k] = col[i][k] * ls.D + ls.S;
      }
    }
  }
  *pc.Evaluations += M;
  SubResult r{ 0, { 0, 0, 0 }, false };
  for (int i = 0; i < M; ++i)
  {
    double tauI = 0;
    for (int j = 0; j < M; ++j)
    {
      tauI += g.A[i][j] * sig[j];
    }
    r.Stiff = r.Stiff || h * tauI > kStiffDepth;
    // The collocation's depth can dip below 0 where sigma changes by orders
    // of magnitude within the step (A has negative entries): e^+huge is inf.
    const double e = std::exp(-h * std::max(tauI, 0.0)) * g.W[i] * sig[i];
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
/// From this tolerance of a segment up, its pieces run across all the smooth
/// colour points of TransferFunction::Pieces: a resampled curve's corners are
/// then far below what the step halving resolves. Below it they need
/// resolving, a few bisections each, and a piece can hold thousands (past
/// kExactQuietBisections: measured 1e-7 off at 5e-10): the pieces are cut
/// at every kSplitStride-th of them too (PieceXDense).
constexpr double kMergedPieceTol = 1e-8;
/// Pieces integrated with the 3-point rule (order 6) instead of 5: from this
/// tolerance up, where the opacity changes by at most kGauss3Spread over the
/// piece (a gentle ramp: 13 % less time on the twisted mesh), not across a
/// narrow peak's flank (8 % more time there).
constexpr double kGauss3Tol = 1e-5;
constexpr double kGauss3Spread = 0.25;
/// Unlit pieces first tested against the embedded (M - 1)-point rule: where
/// the opacity changes by at most this over the piece (IntegratePiece).
constexpr double kEmbeddedSpread = 0.25;

/// Work per piece. A smooth piece needs a few bisections (a log-singular end
/// ~2 per level, <= 100); so does a stiff front (2 per halving of the optical
/// depth down to kStiffDepth). A piece still unresolved after
/// kExactQuietBisections is one whose integrand the error estimate cannot
/// resolve: the field's evaluation round-off dx (RoundOffOf) times a transfer
/// function as steep as 1 / dx (nodes at the field's round-off level, e.g. a
/// ramp over the range of a near-constant field) makes sigma and c noise
/// between the quadrature nodes, which no halving removes. From then on:
/// - a piece whose field varies by at most dx is constant to round-off: it is
///   integrated in closed form at the field's mean over the piece (what the
///   contract gives for a constant field, exact to the data's resolution);
/// - otherwise a sub-interval is also accepted when its estimate differs by no
///   more than the noise the round-off dx can cause (NoiseRate): the result is
///   within tol of the integral of some field within dx of f, the best the
///   data resolve. Typically a few more bisections.
/// kExactMaxBisections caps the rest (2 M (1 + cap) evaluations per piece):
/// the remaining sub-intervals are then accepted as they are, with an error
/// of up to their step-halving estimates (not reached in the measured cases:
/// near-constant pieces finish within ~35 bisections past the quiet budget).
constexpr int kExactQuietBisections = 256;
constexpr int kExactMaxBisections = 2048;

/// Bound on |Eval(f, t) - f(t)| (Eval has de Casteljau's backward error, at
/// most ~(2 n + 1) eps / 2 relative to max |C_i|): twice that.
inline double RoundOffOf(const BernsteinPoly& f)
{
  double cmax = 0;
  for (int i = 0; i <= f.Degree; ++i)
  {
    cmax = std::max(cmax, std::fabs(f.C[i]));
  }
  return 2.0 * (f.Degree + 1) * DBL_EPSILON * cmax;
}

/// Largest change, per unit length and unit transmittance, that a field error
/// of dx can make in the estimates of one step (coarse and fine: factor 2)
/// whose opacity is about a: sigma moves by at most dsig (sigma is convex in
/// a, so the window [a - da, a + da] is widened by the step's own spread only
/// where a is near 1: the caller passes the opacity of the step's mean sigma),
/// tau by h dsig, C by h (dsig |c| + sigma dc) directly and by h dsig C through
/// the attenuation.
inline double NoiseRate(const TFPiece& I, double a, double dx, double invUnit, double colorScale)
{
  const double da = std::fabs(I.SA) * dx;
  const double sHi = Sigma(std::min(a + da, kMaxOpacity), invUnit);
  const double dsig = sHi - Sigma(std::max(a - da, 0.0), invUnit);
  const double dc = I.MaxColorSlope * dx;
  return 2 * (2 * dsig * colorScale + sHi * dc);
}

/// How far two estimates of one step differ: in transmittance and in each
/// colour channel; +inf when either is NaN (never accepted).
inline double StepDifference(const SubResult& a, const SubResult& b)
{
  double err = std::fabs(std::exp(-a.Tau) - std::exp(-b.Tau));
  for (int k = 0; k < 3; ++k)
  {
    const double d = std::fabs(a.C[k] - b.C[k]);
    err = d <= err ? err : d; // a NaN difference is never taken
  }
  return std::isnan(err) || std::isnan(a.Tau) || std::isnan(b.Tau) ? HUGE_VAL : err;
}

inline void AccumulateSub(ExactAccumulator& acc, const SubResult& s)
{
  for (int k = 0; k < 3; ++k)
  {
    acc.C[k] += acc.T * s.C[k];
  }
  acc.T *= std::exp(-s.Tau);
}

/// The closed form of a piece [ta, tb] over which opacity and colour are those
/// of the field value x: a constant extinction over its length.
inline void AddConstantPiece(ExactAccumulator& acc, const TFPiece& I, const TransferFunction& tf,
  double x, double length, double ta, double tb)
{
  const double tau = Sigma(I.OpacityLinear(x), tf.InvUnit) * length * (tb - ta);
  const double alpha = -std::expm1(-tau);
  double c[3];
  tf.PieceColor(I, x, c);
  for (int k = 0; k < 3; ++k)
  {
    acc.C[k] += acc.T * alpha * c[k];
  }
  acc.T *= std::exp(-tau);
}

inline void Wall(ExactAccumulator& acc, const TFPiece& I, const TransferFunction& tf, double x,
  const SegmentLight* light = nullptr, double t = 0)
{
  double c[3];
  tf.PieceColor(I, x, c);
  if (light)
  {
    LightColor(*light, t, c);
  }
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
  const TransferFunction& tf, const TFPiece& I, double ta, double tb, double xa, double xb,
  bool fConstant, double tol, double paramScale, double tEarly, const SegmentLight* light)
{
  if (I.Transparent)
  {
    return;
  }
  // A gradient opacity below 1 keeps a from reaching 1 there: no wall.
  if ((I.Opaque || I.OpacityExactAt(xa) >= 1) && LightOpacity(light, ta) >= 1)
  {
    Wall(acc, I, tf, xa, light, ta);
    return;
  }
  ++acc.Pieces;
  if ((I.Constant || fConstant) && !light)
  {
    AddConstantPiece(acc, I, tf, xa, length, ta, tb);
  }
  else
  {
    struct Pending
    {
      double P, Q;
      SubResult Coarse;
      int Depth;
      bool Embedded; ///< test Coarse against the embedded rule first (the whole piece)
    };
    Pending stack[kExactMaxDepth + 2];
    int top = 0;
    const PieceContext pc{ &f, &I, &tf, length, tf.InvUnit, &acc.Evaluations, light };
    const SubResult coarse = GaussStep<M>(pc, ta, tb);
    // Faint piece: a stays within [A0, A1] here, so its whole contribution is
    // at most T tauMax max(1, |c|); when that is below the local tolerance any
    // estimate in [0, contribution] will do: keep the single step.
    const double tauMax = Sigma(std::max(I.A0, I.A1), tf.InvUnit) * length * (tb - ta);
    const double colorBound =
      light && light->Light ? tf.ColorScale * light->MaxGain + light->MaxSpecular : tf.ColorScale;
    if (acc.T * tauMax * colorBound <= tol * std::max((tb - ta) * paramScale, kExactTolFloor))
    {
      AccumulateSub(acc, coarse);
    }
    else
    {
      // The embedded rule pays where the opacity changes gently over the
      // piece (a ramp); across a narrow peak's flank it mostly disagrees and
      // the half steps follow anyway. Not for lit pieces: a highlight
      // narrower than the step can pass both rules alike (measured 2.7 E on
      // the twisted mesh at E = 1e-5, TestLitVolume).
      stack[top++] = { ta, tb, coarse, 0,
        !light && std::fabs(I.SA * (xb - xa)) <= kEmbeddedSpread };
    }
    const ExactAccumulator start = acc; // restart point if constant to round-off
    int bisections = 0;
    double roundOff = 0; // > 0 (the field's round-off) once the piece is integrated to it
    while (top > 0)
    {
      if (++bisections > kExactQuietBisections && roundOff == 0)
      {
        const double dx = RoundOffOf(f);
        double lo, hi;
        const BernsteinPoly fp = Restrict(f, ta, tb);
        CoefficientBounds(fp, lo, hi);
        if (hi - lo <= dx && !light)
        {
          double mean = 0;
          for (int i = 0; i <= fp.Degree; ++i)
          {
            mean += fp.C[i];
          }
          mean = std::min(std::max(mean / (fp.Degree + 1), I.X0), I.X1);
          const int evaluations = acc.Evaluations;
          acc = start;
          acc.Evaluations = evaluations;
          AddConstantPiece(acc, I, tf, mean, length, ta, tb);
          break;
        }
        roundOff = std::max(dx, DBL_MIN);
      }
      const Pending cur = stack[--top];
      if (cur.Embedded)
      {
        // The embedded estimate: the (M - 1)-point rule over the whole piece,
        // M - 1 evaluations against 2 M for the half steps. Its error
        // dominates the difference (order 2M - 2 against 2M), so when they
        // agree the M-point step is within the tolerance with room to spare.
        // Most pieces of a smooth transfer function end here; the others go
        // on by step halving.
        const SubResult low = GaussStep<M - 1>(pc, cur.P, cur.Q);
        if (acc.T * StepDifference(cur.Coarse, low) <=
            tol * std::max((cur.Q - cur.P) * paramScale, kExactTolFloor) &&
          !cur.Coarse.Stiff)
        {
          AccumulateSub(acc, cur.Coarse);
          if (acc.T < tEarly)
          {
            acc.Done = true;
            return;
          }
          continue;
        }
        stack[top++] = { cur.P, cur.Q, cur.Coarse, cur.Depth, false };
        continue;
      }
      const double m = 0.5 * (cur.P + cur.Q);
      const SubResult l = GaussStep<M>(pc, cur.P, m);
      const SubResult r = GaussStep<M>(pc, m, cur.Q);
      const double tl = std::exp(-l.Tau);
      SubResult fine{ l.Tau + r.Tau, { 0, 0, 0 }, l.Stiff };
      for (int k = 0; k < 3; ++k)
      {
        fine.C[k] = l.C[k] + tl * r.C[k];
      }
      const double err = StepDifference(fine, cur.Coarse);
      double localTol = tol * std::max((cur.Q - cur.P) * paramScale, kExactTolFloor);
      if (roundOff > 0)
      {
        const double h = length * (cur.Q - cur.P);
        const double aMean = -std::expm1(-std::max(cur.Coarse.Tau, fine.Tau) / (h * tf.InvUnit));
        localTol += acc.T * h * NoiseRate(I, aMean, roundOff, tf.InvUnit, tf.ColorScale);
      }
      const bool last = cur.Depth >= kExactMaxDepth || !(m > cur.P && m < cur.Q) ||
        bisections > kExactMaxBisections;
      if ((acc.T * err <= localTol && !cur.Coarse.Stiff) || last)
      {
        if (last &&
          (fine.Stiff || fine.Tau > kStiffDepth ||
            !std::isfinite(fine.C[0] + fine.C[1] + fine.C[2])))
        {
          // Extinction too stiff to resolve even at the finest step: the
          // step's light comes from its very front, C = c(front) (1 - e^-tau)
          // (the limit for sigma -> inf; the colour varies over the step by
          // |SC| times the field's change over 2^-50 of the piece at most).
          double c[3];
          tf.PieceColor(I, Eval(f, cur.P), c);
          if (light)
          {
            LightColor(*light, cur.P, c);
          }
          const double alpha = std::isnan(fine.Tau) ? 1.0 : -std::expm1(-fine.Tau);
          for (int k = 0; k < 3; ++k)
          {
            fine.C[k] = alpha * c[k];
          }
        }
        AccumulateSub(acc, fine);
        if (acc.T < tEarly)
        {
          acc.Done = true;
          return;
        }
      }
      else
      {
        stack[top++] = { m, cur.Q, r, cur.Depth + 1, false };
        stack[top++] = { cur.P, m, l, cur.Depth + 1, false };
      }
    }
  }
  if (acc.T < tEarly)
  {
    acc.Done = true;
    return;
  }
  if (I.OpacityExactAt(xb) >= 1 && LightOpacity(light, tb) >= 1)
  {
    Wall(acc, I, tf, xb, light, tb); // a reaches 1 at the end of the piece
  }
}

template <int M>
inline void IntegrateExactRange(ExactAccumulator& acc, const BernsteinPoly& f, double length,
  const TransferFunction& tf, double tol, double paramScale, double tEarly, int halvings,
  const SegmentLight* light)
{
  double fmin, fmax;
  CoefficientBounds(f, fmin, fmax);
  if (tf.IsTransparentOver(fmin, fmax))
  {
    return;
  }
  const bool fConstant = (fmin == fmax);
  const bool merged = tol >= kMergedPieceTol;
  struct SplitPoint
  {
    double T;
    double X;
  };
  SplitPoint splits[kExactMaxSplits];
  int ns = 0;
  if (!fConstant)
  {
    const std::vector<double>& levels = merged ? tf.PieceX : tf.PieceXDense;
    const auto first = std::lower_bound(levels.begin(), levels.end(), fmin);
    const auto last = std::upper_bound(levels.begin(), levels.end(), fmax);
    LevelCrossing cross[kExactMaxSplits];
    const int nc = first == last
      ? 0
      : LevelCrossings(f, &*first, static_cast<int>(last - first), cross, kExactMaxSplits);
    if (nc > kExactMaxSplits && halvings < kExactMaxHalvings)
    {
      // Too many crossings for the fixed buffer: halve the segment instead.
      BernsteinPoly left, right;
      Split(f, 0.5, left, right);
      // The light's polynomials follow the field's halves.
      SegmentLight lightL, lightR;
      if (light)
      {
        lightL = lightR = *light;
        Split(light->Gx, 0.5, lightL.Gx, lightR.Gx);
        Split(light->Gy, 0.5, lightL.Gy, lightR.Gy);
        Split(light->Gz, 0.5, lightL.Gz, lightR.Gz);
      }
      IntegrateExactRange<M>(acc, left, 0.5 * length, tf, tol, 0.5 * paramScale, tEarly,
        halvings + 1, light ? &lightL : nullptr);
      if (!acc.Done)
      {
        IntegrateExactRange<M>(acc, right, 0.5 * length, tf, tol, 0.5 * paramScale, tEarly,
          halvings + 1, light ? &lightR : nullptr);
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
    if (light && light->Light)
    {
      // Two-sided shading turns the normal to the viewer: where grad f . v
      // changes sign (an extremum of f along the ray) the shading jumps.
      BernsteinPoly facing = light->Gx;
      for (int i = 0; i <= facing.Degree; ++i)
      {
        facing.C[i] = light->Gx.C[i] * light->ToViewer.x + light->Gy.C[i] * light->ToViewer.y +
          light->Gz.C[i] * light->ToViewer.z;
      }
      double turn[kMaxPolyDegree];
      const int nt = RootsInUnitInterval(facing, 0.0, turn, kMaxPolyDegree);
      for (int i = 0; i < nt && ns < kExactMaxSplits; ++i)
      {
        if (turn[i] > 0 && turn[i] < 1)
        {
          splits[ns++] = { turn[i], Eval(f, turn[i]) };
        }
      }
    }
    std::sort(
      splits, splits + ns, [](const SplitPoint& a, const SplitPoint& b) { return a.T < b.T; });
  }
  double ta = 0, xa = f.C[0];
  for (int i = 0; i <= ns && !acc.Done; ++i)
  {
    const double tb = (i < ns) ? splits[i].T : 1.0;
    const double xb = (i < ns) ? splits[i].X : f.C[f.Degree];
    if (tb > ta)
    {
      const double xm = fConstant ? fmin : Eval(f, 0.5 * (ta + tb));
      const TFPiece& I = tf.Pieces[static_cast<size_t>(tf.PieceIndex(xm))];
      if (M == 5 && tol >= kGauss3Tol && std::fabs(I.SA * (xb - xa)) <= kGauss3Spread)
      {
        IntegratePiece<3>(
          acc, f, length, tf, I, ta, tb, xa, xb, fConstant, tol, paramScale, tEarly, light);
      }
      else
      {
        IntegratePiece<M>(
          acc, f, length, tf, I, ta, tb, xa, xb, fConstant, tol, paramScale, tEarly, light);
      }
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
/// front), and the two halves are kept. A whole unlit piece over which the
/// opacity changes gently (kEmbeddedSpread) is first tested against the embedded
/// (M - 1)-point rule instead, and its one M-point step kept when they agree.
/// A faint piece whose whole contribution
/// is provably below its tolerance share costs one step. Typical cost (three
/// narrow peaks, quadratic f): 40 field evaluations at tol 1e-6, 70 at 1e-10. Sub-intervals are
/// composited front to back, so attenuation inside a piece is exact up to the quadrature error.
/// Where a reaches 1 (an opaque interval, or a piece end at an a = 1 node) the ray stops: C += T c
/// there, T = 0. The segment also stops early once T < 1e-3 tol / max(1, |c|max), an error below
/// tol/1000. Stiff extinction (a step's optical depth to its first node above kStiffDepth) is
/// halved until resolved, so sigma L of 1e12 still gives the colour where the ray turns opaque;
/// the work per piece is bounded (kExactQuietBisections, kExactMaxBisections: a transfer function
/// whose nodes sit at the field's round-off level is integrated to that round-off). L <= 0 (or
/// an invalid transfer function) gives C = 0, T = 1. A transfer function without Finalize() is
/// finalized into a temporary copy (slow: allocates).
inline SegmentResult IntegrateSegmentExact(const BernsteinPoly& f, double length,
  const TransferFunction& tf, double tol, const SegmentLight* light = nullptr)
{
  SegmentResult res{ { 0, 0, 0 }, 1.0, 0, 0 };
  if (!(length > 0))
  {
    return res;
  }
  if (!tf.IsFinalized())
  {
    TransferFunction tmp(tf);
    return tmp.Finalize() ? IntegrateSegmentExact(f, length, tmp, tol, light) : res;
  }
  tol = std::max(tol, 1e-15);
  detail::ExactAccumulator acc{ { 0, 0, 0 }, 1.0, false, 0, 0 };
  const double tEarly = 1e-3 * tol / tf.ColorScale;
  if (tol >= 1e-7)
  {
    detail::IntegrateExactRange<5>(acc, f, length, tf, tol, 1.0, tEarly, 0, light);
  }
  else
  {
    detail::IntegrateExactRange<8>(acc, f, length, tf, tol, 1.0, tEarly, 0, light);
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
