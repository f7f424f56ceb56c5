// SPDX-License-Identifier: BSD-3-Clause
// cqTransferFunction's integration pieces (Pieces, PieceX, PieceColor,
// PieceIndex: intervals merged across smooth colour points inside a linear,
// neither transparent nor opaque opacity), NowhereTransparent and
// SensitivityToField, each against an independent statement of what it must
// be: the node lists themselves, finite differences of IntegrateSegmentExact,
// and the same integral with every colour node split.
#include "cqBernstein.h"
#include "cqIntegrate.h"
#include "cqTransferFunction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

namespace
{
using namespace cq;

double Uniform(std::mt19937_64& rng, double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

struct ColorNode
{
  double X, R, G, B;
  bool Smooth;
};

TransferFunction MakeTF(const std::vector<std::pair<double, double>>& opacity,
  const std::vector<ColorNode>& color, double unit = 1.0, bool flags = true)
{
  TransferFunction tf;
  for (const auto& n : opacity)
  {
    tf.OpacityX.push_back(n.first);
    tf.Opacity.push_back(n.second);
  }
  for (const ColorNode& n : color)
  {
    tf.ColorX.push_back(n.X);
    tf.R.push_back(n.R);
    tf.G.push_back(n.G);
    tf.B.push_back(n.B);
    if (flags)
    {
      tf.ColorSmooth.push_back(n.Smooth ? 1 : 0);
    }
  }
  tf.UnitDistance = unit;
  EXPECT_TRUE(tf.Finalize());
  return tf;
}

/// Sorted distinct positions in [0, 1], n of them.
std::vector<double> Positions(std::mt19937_64& rng, int n)
{
  std::vector<double> x;
  while (static_cast<int>(x.size()) < n)
  {
    x.push_back(Uniform(rng, 0, 1));
    std::sort(x.begin(), x.end());
    x.erase(std::unique(x.begin(), x.end()), x.end());
  }
  return x;
}

/// Random continuous transfer function: opacity nodes with some 0s and 1s
/// (maxOpacity caps the rest), colour nodes 70 % flagged smooth.
TransferFunction RandomTF(std::mt19937_64& rng, double maxOpacity, bool withExtremes)
{
  std::vector<std::pair<double, double>> o;
  const int no = 3 + static_cast<int>(rng() % 6);
  for (double x : Positions(rng, no))
  {
    const double u = Uniform(rng, 0, 1);
    double a = Uniform(rng, 0, maxOpacity);
    if (withExtremes && u < 0.2)
    {
      a = 0;
    }
    else if (withExtremes && u < 0.35)
    {
      a = 1;
    }
    o.push_back({ x, a });
  }
  std::vector<ColorNode> c;
  const int nc = 5 + static_cast<int>(rng() % 30);
  for (double x : Positions(rng, nc))
  {
    c.push_back(
      { x, Uniform(rng, 0, 1), Uniform(rng, 0, 1), Uniform(rng, 0, 1), Uniform(rng, 0, 1) < 0.7 });
  }
  return MakeTF(o, c, Uniform(rng, 0.1, 2.0));
}

/// What PieceX must be, from the node lists alone: the split points, less
/// those at a smooth colour node (one node there) that is no opacity node,
/// strictly between the outermost breakpoints (the clamped ends are kinks)
/// and where the opacity is strictly between 0 and 1 (the opacity is then
/// linear and neither transparent nor opaque on both sides).
std::vector<double> ExpectedPieceX(const TransferFunction& tf)
{
  std::vector<double> bp;
  tf.Breakpoints(bp);
  std::vector<double> out;
  for (double s : tf.SplitX)
  {
    const auto n = std::count(tf.ColorX.begin(), tf.ColorX.end(), s);
    const auto at = std::find(tf.ColorX.begin(), tf.ColorX.end(), s);
    const bool smooth = !tf.ColorSmooth.empty() && n == 1 &&
      tf.ColorSmooth[static_cast<size_t>(at - tf.ColorX.begin())] != 0;
    const bool opacityNode =
      std::find(tf.OpacityX.begin(), tf.OpacityX.end(), s) != tf.OpacityX.end();
    const double a = tf.OpacityAt(s);
    const bool merged = smooth && !opacityNode && s > bp.front() && s < bp.back() && a > 0 && a < 1;
    if (!merged)
    {
      out.push_back(s);
    }
  }
  return out;
}

/// The pieces tile the intervals; PieceColor is ColorAt; the piece's opacity
/// is the opacity (linear across every merge); PieceIndex finds the piece.
void CheckPieces(const TransferFunction& tf, const char* what)
{
  SCOPED_TRACE(what);
  ASSERT_EQ(tf.Pieces.size(), tf.PieceX.size() + 1);
  EXPECT_EQ(tf.PieceX, ExpectedPieceX(tf));
  ASSERT_FALSE(tf.Pieces.empty());
  EXPECT_EQ(tf.Pieces.front().Fine0, 0);
  EXPECT_EQ(tf.Pieces.back().Fine1, static_cast<int>(tf.Intervals.size()) - 1);
  for (size_t i = 0; i < tf.Pieces.size(); ++i)
  {
    const TFPiece& p = tf.Pieces[i];
    if (i > 0)
    {
      EXPECT_EQ(p.Fine0, tf.Pieces[i - 1].Fine1 + 1);
    }
    EXPECT_EQ(p.X0, tf.Intervals[static_cast<size_t>(p.Fine0)].X0);
    EXPECT_EQ(p.X1, tf.Intervals[static_cast<size_t>(p.Fine1)].X1);
    double slope = 0;
    for (int k = p.Fine0; k <= p.Fine1; ++k)
    {
      const TFInterval& I = tf.Intervals[static_cast<size_t>(k)];
      slope = std::max({ slope, std::fabs(I.SC[0]), std::fabs(I.SC[1]), std::fabs(I.SC[2]) });
    }
    EXPECT_EQ(p.MaxColorSlope, slope);
  }
  std::vector<double> xs;
  for (int k = 0; k <= 4000; ++k)
  {
    xs.push_back(-0.1 + 1.2 * k / 4000.0);
  }
  xs.insert(xs.end(), tf.ColorX.begin(), tf.ColorX.end());
  xs.insert(xs.end(), tf.OpacityX.begin(), tf.OpacityX.end());
  for (double x : xs)
  {
    const int pi = tf.PieceIndex(x);
    ASSERT_GE(pi, 0);
    ASSERT_LT(pi, static_cast<int>(tf.Pieces.size()));
    const TFPiece& p = tf.Pieces[static_cast<size_t>(pi)];
    EXPECT_TRUE(x >= p.X0 && (x < p.X1 || (x == p.X1 && p.X1 == HUGE_VAL))) << x;
    double got[3], want[3];
    tf.PieceColor(p, x, got);
    tf.ColorAt(x, want);
    // Where the opacity is 0 nothing is emitted: Finalize merges transparent
    // intervals and keeps one colour form for them.
    for (int k = 0; k < 3 && !p.Transparent; ++k)
    {
      // Both interpolate linearly between the same two nodes; they differ by
      // the rounding of their forms (a few ulps of colours <= 1).
      EXPECT_NEAR(got[k], want[k], 1e-14) << "x " << x << " channel " << k;
    }
    const double a = tf.OpacityAt(x);
    if (p.Transparent)
    {
      EXPECT_LE(a, 0) << x;
    }
    else if (p.Opaque)
    {
      EXPECT_GE(a, 1) << x;
    }
    else
    {
      // Linear across the whole piece: as exact as the interpolation itself.
      EXPECT_NEAR(p.OpacityLinear(x), a, 1e-14) << x;
    }
  }
}

//------------------------------------------------------------------------------
// Pieces
//------------------------------------------------------------------------------

// Every case the merge rule distinguishes, at literal positions: merged at
// the smooth nodes 0.1, 0.2 (opacity ramping up from 0), 0.5 (a linear
// opacity piece), 0.75 and 0.9; split at the opacity node 0.4 (smooth colour,
// but the opacity kinks), the non-smooth node 0.3, the smooth node 0.65
// inside the opaque stretch [0.6, 0.7], and the smooth outermost nodes 0 and 1
// (the colour is clamped beyond them).
TEST(TransferPieces, PinnedMergeRule)
{
  const std::vector<std::pair<double, double>> o = { { 0, 0 }, { 0.4, 0.8 }, { 0.6, 1 }, { 0.7, 1 },
    { 0.8, 0.4 }, { 1, 0.4 } };
  std::vector<ColorNode> c;
  const double xs[] = { 0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.65, 0.75, 0.9, 1 };
  for (double x : xs)
  {
    c.push_back({ x, x, 1 - x, 0.5 * x * x, x != 0.3 });
  }
  const TransferFunction tf = MakeTF(o, c);
  const std::vector<double> want = { 0, 0.3, 0.4, 0.6, 0.65, 0.7, 0.8, 1 };
  EXPECT_EQ(tf.PieceX, want);
  CheckPieces(tf, "pinned");
  // A merged piece still reports its colour kinks' steepest slope.
  const TFPiece& p = tf.Pieces[static_cast<size_t>(tf.PieceIndex(0.15))];
  EXPECT_EQ(p.Fine1 - p.Fine0, 2);
  EXPECT_FALSE(p.Transparent);
  // The same nodes without the flags: nothing is merged.
  const TransferFunction split = MakeTF(o, c, 1.0, false);
  EXPECT_EQ(split.PieceX, split.SplitX);
  CheckPieces(split, "no flags");
  EXPECT_EQ(tf.SplitX, split.SplitX);
}

// Two colour nodes at the same position (a colour jump) are never merged,
// even when flagged smooth.
TEST(TransferPieces, ColourJumpIsKept)
{
  const std::vector<std::pair<double, double>> o = { { 0, 0.3 }, { 1, 0.6 } };
  const std::vector<ColorNode> c = { { 0, 0, 0, 0, true }, { 0.5, 0.2, 0.2, 0.2, true },
    { 0.5, 0.9, 0.9, 0.9, true }, { 1, 1, 1, 1, true } };
  const TransferFunction tf = MakeTF(o, c);
  EXPECT_TRUE(std::binary_search(tf.PieceX.begin(), tf.PieceX.end(), 0.5));
  CheckPieces(tf, "jump");
}

TEST(TransferPieces, SeededMergeRule)
{
  std::mt19937_64 rng(0x71ece5);
  size_t merged = 0, total = 0;
  for (int trial = 0; trial < 400; ++trial)
  {
    const TransferFunction tf = RandomTF(rng, 1.0, true);
    CheckPieces(tf, ("trial " + std::to_string(trial)).c_str());
    merged += tf.SplitX.size() - tf.PieceX.size();
    total += tf.SplitX.size();
  }
  std::printf("[ pieces ] %zu of %zu split points merged\n", merged, total);
  // Both outcomes are common in this population.
  EXPECT_GT(merged, total / 5);
  EXPECT_LT(merged, total - total / 5);
}

//------------------------------------------------------------------------------
// NowhereTransparent
//------------------------------------------------------------------------------

TEST(TransferPieces, NowhereTransparent)
{
  const std::vector<ColorNode> c = { { 0, 0, 0, 1, true }, { 1, 1, 0, 0, true } };
  EXPECT_TRUE(MakeTF({ { 0, 0.2 }, { 1, 0.8 } }, c).NowhereTransparent);
  // Clamped to 0 below the first node.
  EXPECT_FALSE(MakeTF({ { 0, 0 }, { 1, 0.8 } }, c).NowhereTransparent);
  // A peak.
  EXPECT_FALSE(MakeTF({ { 0.4, 0 }, { 0.5, 0.8 }, { 0.6, 0 } }, c).NowhereTransparent);
  // Zero over a stretch in the middle.
  EXPECT_FALSE(MakeTF({ { 0, 0.5 }, { 0.3, 0 }, { 0.6, 0 }, { 1, 0.5 } }, c).NowhereTransparent);
  // Seeded: nowhere transparent exactly when no stretch of positive length
  // (between two nodes, or beyond the outer ones) has opacity 0 throughout.
  std::mt19937_64 rng(99);
  int yes = 0, no = 0;
  for (int trial = 0; trial < 500; ++trial)
  {
    const TransferFunction tf = RandomTF(rng, 1.0, true);
    bool zeroStretch = tf.Opacity.front() <= 0 || tf.Opacity.back() <= 0;
    for (size_t k = 0; k + 1 < tf.Opacity.size(); ++k)
    {
      zeroStretch = zeroStretch || (tf.Opacity[k] <= 0 && tf.Opacity[k + 1] <= 0);
    }
    EXPECT_EQ(tf.NowhereTransparent, !zeroStretch) << "trial " << trial;
    (tf.NowhereTransparent ? yes : no)++;
  }
  EXPECT_GT(yes, 50);
  EXPECT_GT(no, 50);
}

//------------------------------------------------------------------------------
// SensitivityToField
//------------------------------------------------------------------------------

BernsteinPoly RandomPoly(std::mt19937_64& rng, int degree, double lo, double hi)
{
  BernsteinPoly p;
  p.Degree = degree;
  for (int i = 0; i <= degree; ++i)
  {
    p.C[i] = Uniform(rng, lo, hi);
  }
  return p;
}

/// max |RGB change| and |alpha change| between the field f and f + e g.
void Change(const BernsteinPoly& f, const BernsteinPoly& g, double e, double length,
  const TransferFunction& tf, double tol, double& dRGB, double& dA)
{
  // Both at one degree: a coefficient past a polynomial's degree is not set.
  const int degree = std::max(f.Degree, g.Degree);
  BernsteinPoly h = Elevate(f, degree);
  const BernsteinPoly ge = Elevate(g, degree);
  for (int i = 0; i <= h.Degree; ++i)
  {
    h.C[i] += e * ge.C[i];
  }
  const SegmentResult a = IntegrateSegmentExact(f, length, tf, tol);
  const SegmentResult b = IntegrateSegmentExact(h, length, tf, tol);
  dRGB = 0;
  for (int k = 0; k < 3; ++k)
  {
    dRGB = std::max(dRGB, std::fabs(a.RGB[k] - b.RGB[k]));
  }
  dA = std::fabs(a.Transmittance - b.Transmittance);
}

// Field errors of at most e = 1e-7 (a constant shift either way, or e times
// a polynomial bounded by 1): the pixel moves by at most the first-order
// bound. Opacities stay <= 0.95, below the bound's cap at 0.999.
TEST(TransferPieces, SensitivityBoundsTheChange)
{
  std::mt19937_64 rng(31415);
  const double e = 1e-7, tol = 1e-13;
  double worst = 0;
  int moved = 0;
  for (int trial = 0; trial < 300; ++trial)
  {
    const TransferFunction tf = RandomTF(rng, 0.95, false);
    const FieldSensitivity s = SensitivityToField(tf);
    ASSERT_GE(s.Color, 0);
    ASSERT_GE(s.PerLength, 0);
    const BernsteinPoly f = RandomPoly(rng, 1 + static_cast<int>(rng() % 4), -0.1, 1.1);
    const double length = Uniform(rng, 0.05, 3.0);
    BernsteinPoly g = Constant(1.0);
    for (int kind = 0; kind < 3; ++kind)
    {
      if (kind == 1)
      {
        g = Constant(-1.0);
      }
      else if (kind == 2)
      {
        g = RandomPoly(rng, 3, -1, 1); // |g| <= 1: a convex combination
      }
      double dRGB, dA;
      Change(f, g, e, length, tf, tol, dRGB, dA);
      const double bound = e * (s.Color + s.PerLength * length);
      const double boundA = 0.5 * e * s.PerLength * length;
      // Slack: 1 % for the second-order terms (e sigma''/sigma' <= 1e-7 x
      // slopes of <= 1e3 / (1 - 0.95)), 1e-12 for the two integrations' error
      // (tol 1e-13 each, and their difference's rounding).
      EXPECT_LE(dRGB, 1.01 * bound + 1e-12) << "trial " << trial << " kind " << kind;
      EXPECT_LE(dA, 1.01 * boundA + 1e-12) << "trial " << trial << " kind " << kind;
      if (dRGB > 1e-10)
      {
        ++moved;
        worst = std::max(worst, dRGB / bound);
      }
    }
  }
  std::printf(
    "[ pieces ] sensitivity: %d changes measured, worst change / bound %.3g\n", moved, worst);
  EXPECT_GT(moved, 300);
}

/// The colour ramp of the step tests (slope 1 in R and B), with the one-ulp
/// step of 1e-4 in G that Convert adds at a diverging map's top node when
/// withStep.
std::vector<ColorNode> RampColours(bool withStep)
{
  std::vector<ColorNode> c = { { 0, 0, 0.3, 1, false }, { 1, 1, 0.3, 0, false } };
  if (withStep)
  {
    c.push_back({ std::nextafter(1.0, 2.0), 1, 0.3001, 0, false });
  }
  return c;
}

// Steps (IsStep) are left out of the sensitivity: a one-ulp colour jump of
// 1e-4 at the ramp's top node (what Convert adds for a diverging map), and
// two opacity nodes 1e-12 apart mid-range (a field scale of 1). Nodes 1e-6
// apart are an ordinary steep interval and count.
TEST(TransferPieces, SensitivityLeavesStepsOut)
{
  const std::vector<ColorNode> ramp = RampColours(false);
  const TransferFunction a = MakeTF({ { 0, 0.2 }, { 1, 0.8 } }, ramp);
  const TransferFunction b = MakeTF({ { 0, 0.2 }, { 1, 0.8 } }, RampColours(true));
  const FieldSensitivity sa = SensitivityToField(a, 1.0), sb = SensitivityToField(b, 1.0);
  EXPECT_EQ(sb.Color, sa.Color);
  EXPECT_EQ(sb.PerLength, sa.PerLength);
  EXPECT_NEAR(sb.Color, 1.0, 1e-15);
  // Counted, the step would be the sensitivity: 1e-4 per ulp.
  double steepest = 0;
  for (const TFInterval& I : b.Intervals)
  {
    if (std::isfinite(I.X1 - I.X0))
    {
      steepest = std::max(steepest, std::fabs(I.SC[1]));
    }
  }
  EXPECT_GT(steepest, 1e11);
  // Lit volumes count them.
  EXPECT_EQ(SensitivityToField(b, 1.0, true).Color, steepest);

  const std::vector<std::pair<double, double>> cliff = { { 0, 0.2 }, { 0.5, 0.2 },
    { 0.5 + 1e-12, 0.6 }, { 1, 0.6 } };
  const TransferFunction c = MakeTF(cliff, ramp);
  EXPECT_NEAR(SensitivityToField(c, 1.0).PerLength, 0.0, 1e-300);
  const std::vector<std::pair<double, double>> steep = { { 0, 0.2 }, { 0.5, 0.2 },
    { 0.5 + 1e-6, 0.6 }, { 1, 0.6 } };
  const TransferFunction d = MakeTF(steep, ramp);
  // 2 x ColorScale 1 x (0.4 / 1e-6) / (1 - 0.6).
  EXPECT_NEAR(SensitivityToField(d, 1.0).PerLength, 2 * 0.4e6 / 0.4, 2.0);
}

// Away from a step, the bound holds as for any function: fields that stay
// more than e below the stepped node of SensitivityLeavesStepsOut, shifted by
// e, move the pixel by at most the first-order bound of the sensitivity that
// leaves the step out.
TEST(TransferPieces, SensitivityWithAStepBoundsTheChange)
{
  const TransferFunction tf = MakeTF({ { 0, 0.2 }, { 1, 0.8 } }, RampColours(true), 0.5);
  const FieldSensitivity s = SensitivityToField(tf, 1.0);
  std::mt19937_64 rng(2718);
  const double e = 1e-7;
  for (int trial = 0; trial < 200; ++trial)
  {
    const BernsteinPoly f = RandomPoly(rng, 1 + static_cast<int>(rng() % 3), 0.0, 0.99);
    const double length = Uniform(rng, 0.05, 2.0);
    double dRGB, dA;
    Change(f, Constant(1.0), e, length, tf, 1e-13, dRGB, dA);
    EXPECT_LE(dRGB, 1.01 * e * (s.Color + s.PerLength * length) + 1e-12) << "trial " << trial;
    EXPECT_LE(dA, 1.01 * 0.5 * e * s.PerLength * length + 1e-12) << "trial " << trial;
  }
}

// On a ramp (the defaults' shape: opacity 0.2 -> 0.8, a colour ramp of slope
// 1, one unit distance, the field across most of the range) the bound is
// within 100 x the change it bounds.
TEST(TransferPieces, SensitivityIsNotLooseOnARamp)
{
  const TransferFunction tf =
    MakeTF({ { 0, 0.2 }, { 1, 0.8 } }, { { 0, 0, 0.3, 1, false }, { 1, 1, 0.3, 0, false } });
  const FieldSensitivity s = SensitivityToField(tf);
  // Color = 1 (the slope of R and B); PerLength = 2 x 1 x 0.6 / (1 - 0.8).
  EXPECT_NEAR(s.Color, 1.0, 1e-15);
  EXPECT_NEAR(s.PerLength, 2 * 0.6 / 0.2, 1e-12);
  const BernsteinPoly f = FromQuadratic(0.1, 0.5, 0.9);
  for (double length : { 0.1, 1.0, 3.0 })
  {
    const double e = 1e-7;
    double dRGB, dA;
    Change(f, Constant(1.0), e, length, tf, 1e-13, dRGB, dA);
    const double bound = e * (s.Color + s.PerLength * length);
    std::printf("[ pieces ] ramp L = %g: change %.3g, bound %.3g (x %.3g)\n", length, dRGB, bound,
      bound / dRGB);
    EXPECT_LE(dRGB, bound);
    EXPECT_LE(bound, 100 * dRGB) << "L = " << length;
  }
}

//------------------------------------------------------------------------------
// Integrating merged pieces
//------------------------------------------------------------------------------

/// A smooth colour curve (sines of frequency freq, a parabola) sampled at
/// n + 1 equal steps, the inner points flagged smooth as
/// vtkCurvedQuadraticTransferFunction flags its resampled points.
std::vector<ColorNode> SampledCurve(double phase, double freq, int n)
{
  std::vector<ColorNode> c;
  for (int k = 0; k <= n; ++k)
  {
    const double x = static_cast<double>(k) / n;
    c.push_back({ x, 0.5 + 0.45 * std::sin(freq * x + phase),
      0.5 + 0.45 * std::cos(1.3 * freq * x + phase), x * x, k > 0 && k < n });
  }
  return c;
}

// The curve sampled as the filter resamples it, within r of the curve
// (h^2 / 8 max |c''| <= r), and integrated at tol = 10 r (the filter's
// integration share is 10 x its resampling share): over the merged pieces the
// integral equals the one with every node split to tol. Opacities: a ramp or
// a peak. The kinks left inside a merged piece are then below what the
// integrator resolves anyway (measured: the difference is <= 0.3 tol).
TEST(TransferPieces, MergedPiecesIntegrateAsSplitOnes)
{
  std::mt19937_64 rng(2718);
  for (double r : { 1e-5, 1e-7, 1e-8 })
  {
    const double tol = 10 * r;
    long evalsMerged = 0, evalsSplit = 0;
    double worst = 0;
    for (int trial = 0; trial < 12; ++trial)
    {
      const double phase = Uniform(rng, 0, 6.3), freq = Uniform(rng, 2, 8);
      const double curvature = 0.45 * (1.3 * freq) * (1.3 * freq) + 2;
      const int n = static_cast<int>(std::ceil(1 / std::sqrt(8 * r / curvature)));
      const std::vector<ColorNode> c = SampledCurve(phase, freq, n);
      std::vector<std::pair<double, double>> o;
      if (trial % 2 == 0)
      {
        o = { { 0, Uniform(rng, 0.05, 0.3) }, { 1, Uniform(rng, 0.5, 0.9) } };
      }
      else
      {
        const double p = Uniform(rng, 0.2, 0.8);
        o = { { p - 0.15, 0 }, { p, Uniform(rng, 0.3, 0.9) }, { p + 0.15, 0 } };
      }
      const double unit = Uniform(rng, 0.2, 2);
      const TransferFunction merged = MakeTF(o, c, unit, true);
      const TransferFunction split = MakeTF(o, c, unit, false);
      ASSERT_LT(merged.Pieces.size(), 10u);
      ASSERT_EQ(split.Pieces.size(), split.Intervals.size());
      for (int k = 0; k < 3; ++k)
      {
        const BernsteinPoly f = RandomPoly(rng, 2 + static_cast<int>(rng() % 5), -0.1, 1.1);
        const double length = Uniform(rng, 0.1, 3);
        const SegmentResult a = IntegrateSegmentExact(f, length, merged, tol);
        const SegmentResult b = IntegrateSegmentExact(f, length, split, tol);
        evalsMerged += a.Evaluations;
        evalsSplit += b.Evaluations;
        for (int ch = 0; ch < 3; ++ch)
        {
          worst = std::max(worst, std::fabs(a.RGB[ch] - b.RGB[ch]));
          EXPECT_NEAR(a.RGB[ch], b.RGB[ch], tol) << "r " << r << " trial " << trial << " " << k;
        }
        worst = std::max(worst, std::fabs(a.Transmittance - b.Transmittance));
        EXPECT_NEAR(a.Transmittance, b.Transmittance, tol) << "r " << r << " trial " << trial;
      }
    }
    std::printf(
      "[ pieces ] resampled to %g, tol %g: merged vs split %.3g, evaluations %ld vs %ld\n", r, tol,
      worst, evalsMerged, evalsSplit);
    // What merging is for: far fewer field evaluations.
    EXPECT_LT(10 * evalsMerged, evalsSplit);
  }
}

} // namespace
