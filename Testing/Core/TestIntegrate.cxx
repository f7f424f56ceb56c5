// SPDX-License-Identifier: BSD-3-Clause
// Tests of the Bernstein polynomial kernel (cqPolynomial.h) and of the segment
// integrators (cqIntegrate.h) against closed forms, dense scans and brute-force
// references computed here independently (raw OpacityAt / ColorAt, composite
// Simpson in long double).
#include "cqIntegrate.h"
#include "cqIntegrateOracles.h"
#include "cqPolynomial.h"
#include "cqTestTransferFunction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

namespace
{
using namespace cq;

double Uniform(std::mt19937_64& rng, double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

BernsteinPoly RandomPoly(std::mt19937_64& rng, int degree, double lo = -1, double hi = 1)
{
  BernsteinPoly p;
  p.Degree = degree;
  for (int i = 0; i <= degree; ++i)
  {
    p.C[i] = Uniform(rng, lo, hi);
  }
  return p;
}

// Independent evaluation: sum C_i binom(n,i) t^i (1-t)^(n-i) in long double.
long double DirectBernstein(const BernsteinPoly& p, long double t)
{
  long double s = 0, binom = 1;
  for (int i = 0; i <= p.Degree; ++i)
  {
    s += p.C[i] * binom * std::pow(t, i) * std::pow(1 - t, p.Degree - i);
    binom = binom * (p.Degree - i) / (i + 1);
  }
  return s;
}

double Horner(const std::vector<double>& a, double t)
{
  double s = 0;
  for (size_t k = a.size(); k-- > 0;)
  {
    s = s * t + a[k];
  }
  return s;
}

// p(t) = scale * prod (t - r_k), multiplied out directly in Bernstein form
// (c_k = sum_{i+j=k} binom(m,i) binom(1,j) / binom(m+1,k) a_i b_j), which keeps
// the roots well conditioned (the monomial expansion would not).
BernsteinPoly FromRoots(const std::vector<double>& r, double scale)
{
  BernsteinPoly p = Constant(scale);
  for (double rk : r)
  {
    const int m = p.Degree;
    BernsteinPoly q;
    q.Degree = m + 1;
    const double lin[2] = { -rk, 1 - rk }; // t - r in degree-1 Bernstein form
    for (int k = 0; k <= m + 1; ++k)
    {
      double s = 0;
      for (int j = 0; j <= 1; ++j)
      {
        const int i = k - j;
        if (i >= 0 && i <= m)
        {
          // binom(m,i) binom(1,j) / binom(m+1,k)
          const double w = (j == 0) ? static_cast<double>(m + 1 - k) / (m + 1)
                                    : static_cast<double>(k) / (m + 1);
          s += w * p.C[i] * lin[j];
        }
      }
      q.C[k] = s;
    }
    p = q;
  }
  return p;
}

TransferFunction RandomTF(std::mt19937_64& rng, double maxOpacity = 0.9)
{
  TransferFunction tf;
  const int no = 3 + static_cast<int>(rng() % 6);
  for (int k = 0; k < no; ++k)
  {
    tf.OpacityX.push_back(Uniform(rng, -0.1, 1.1));
  }
  std::sort(tf.OpacityX.begin(), tf.OpacityX.end());
  for (int k = 0; k < no; ++k)
  {
    tf.Opacity.push_back(Uniform(rng, 0.0, maxOpacity));
  }
  const int nc = 2 + static_cast<int>(rng() % 5);
  for (int k = 0; k < nc; ++k)
  {
    tf.ColorX.push_back(Uniform(rng, 0.0, 1.0));
  }
  std::sort(tf.ColorX.begin(), tf.ColorX.end());
  for (int k = 0; k < nc; ++k)
  {
    tf.R.push_back(Uniform(rng, 0, 1));
    tf.G.push_back(Uniform(rng, 0, 1));
    tf.B.push_back(Uniform(rng, 0, 1));
  }
  tf.UnitDistance = Uniform(rng, 0.5, 2.0);
  EXPECT_TRUE(tf.Finalize());
  return tf;
}

using cqtest::SimpleTF;

// The paper's figure-7/8 style transfer function: three narrow peaks near
// {0.2, 0.575, 0.725} and the red-orange-yellow-green-blue colour map.
TransferFunction ThreePeakTF(double unit)
{
  TransferFunction tf;
  tf.OpacityX = { 0.0 };
  tf.Opacity = { 0.0 };
  for (double c : { 0.2, 0.575, 0.725 })
  {
    for (double dx : { -0.02, 0.0, 0.02 })
    {
      tf.OpacityX.push_back(c + dx);
      tf.Opacity.push_back(dx == 0 ? 0.6 : 0.0);
    }
  }
  tf.OpacityX.push_back(1.0);
  tf.Opacity.push_back(0.0);
  tf.ColorX = { 0.0, 0.25, 0.5, 0.75, 1.0 };
  tf.R = { 1, 1, 1, 0, 0 };
  tf.G = { 0, 0.5, 1, 1, 0 };
  tf.B = { 0, 0, 0, 0, 1 };
  tf.UnitDistance = unit;
  EXPECT_TRUE(tf.Finalize());
  return tf;
}

// Brute-force reference: the segment split at every merged breakpoint of the
// transfer function (found with RootsInUnitInterval, tested separately), then
// composite Simpson with about nTotal sub-steps in total. Per sub-step the
// optical depth to the midpoint uses the quadratic-interpolation weights
// (5, 8, -1) / 24, so attenuation inside a sub-step is 4th-order accurate.
// Opacity and colour come from the raw OpacityAt / ColorAt, independent of
// the tables Finalize() builds.
SegmentResult BruteForce(const BernsteinPoly& f, double L, const TransferFunction& tf,
  double nTotal = 1e6)
{
  std::vector<double> bps;
  tf.Breakpoints(bps);
  std::vector<double> ts{ 0.0, 1.0 };
  double roots[kMaxPolyDegree + 2];
  for (double x : bps)
  {
    const int nr = RootsInUnitInterval(f, x, roots, kMaxPolyDegree + 2);
    ts.insert(ts.end(), roots, roots + nr);
  }
  std::sort(ts.begin(), ts.end());
  auto eval = [&](double t, long double& sig, long double c[3])
  {
    const double x = Eval(f, t);
    double a = std::min(1.0, std::max(0.0, tf.OpacityAt(x)));
    sig = -std::log1p(-a) / tf.UnitDistance;
    double rgb[3];
    tf.ColorAt(x, rgb);
    for (int k = 0; k < 3; ++k)
    {
      c[k] = rgb[k];
    }
  };
  long double C[3] = { 0, 0, 0 }, T = 1;
  for (size_t p = 0; p + 1 < ts.size(); ++p)
  {
    const double ta = ts[p], tb = ts[p + 1];
    if (!(tb > ta))
    {
      continue;
    }
    const long n = std::max(2L, static_cast<long>(std::ceil(nTotal * (tb - ta))));
    const long double h = static_cast<long double>(L) * (tb - ta) / n;
    long double s0, c0[3];
    // Evaluate just inside the piece so the linear form of its interval is used.
    eval(ta, s0, c0);
    for (long i = 0; i < n; ++i)
    {
      const double tm = ta + (tb - ta) * (i + 0.5) / n;
      const double t1 = ta + (tb - ta) * static_cast<double>(i + 1) / n;
      long double sm, cm[3], s1, c1[3];
      eval(tm, sm, cm);
      eval(t1, s1, c1);
      const long double tauHalf = h / 24 * (5 * s0 + 8 * sm - s1);
      const long double tau = h / 6 * (s0 + 4 * sm + s1);
      const long double em = std::exp(-static_cast<double>(tauHalf));
      const long double e1 = std::exp(-static_cast<double>(tau));
      for (int k = 0; k < 3; ++k)
      {
        C[k] += T * h / 6 * (c0[k] * s0 + 4 * em * cm[k] * sm + e1 * c1[k] * s1);
      }
      T *= e1;
      s0 = s1;
      std::copy(c1, c1 + 3, c0);
    }
  }
  SegmentResult r{ { static_cast<double>(C[0]), static_cast<double>(C[1]),
                     static_cast<double>(C[2]) },
    static_cast<double>(T), 0, 0 };
  return r;
}

double MaxDiff(const SegmentResult& a, const SegmentResult& b)
{
  double d = std::fabs(a.Transmittance - b.Transmittance);
  for (int k = 0; k < 3; ++k)
  {
    d = std::max(d, std::fabs(a.RGB[k] - b.RGB[k]));
  }
  return d;
}

bool AllFinite(const SegmentResult& r)
{
  return std::isfinite(r.RGB[0]) && std::isfinite(r.RGB[1]) && std::isfinite(r.RGB[2]) &&
    std::isfinite(r.Transmittance);
}

//==============================================================================
// Polynomials
//==============================================================================

TEST(Polynomial, EvalMatchesMonomialAndDirectSum)
{
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 200; ++trial)
  {
    const int n = static_cast<int>(rng() % (kMaxPolyDegree + 1));
    std::vector<double> a(n + 1);
    for (double& ak : a)
    {
      ak = Uniform(rng, -1, 1);
    }
    const BernsteinPoly p = FromMonomial(a.data(), n);
    for (int k = 0; k < 10; ++k)
    {
      const double t = Uniform(rng, 0, 1);
      EXPECT_NEAR(Eval(p, t), Horner(a, t), 1e-12) << "degree " << n;
      EXPECT_NEAR(Eval(p, t), static_cast<double>(DirectBernstein(p, t)), 1e-14);
      double d;
      EXPECT_NEAR(EvalWithDerivative(p, t, d), Eval(p, t), 1e-15);
      double dref = 0;
      for (int j = n; j >= 1; --j)
      {
        dref = dref * t + j * a[j];
      }
      EXPECT_NEAR(d, dref, 1e-11);
      EXPECT_NEAR(Eval(Derivative(p), t), dref, 1e-11);
    }
    EXPECT_EQ(Eval(p, 0.0), p.C[0]);
    EXPECT_EQ(Eval(p, 1.0), p.C[n]);
  }
  // Pinned: p = B-coefficients (1, -2, 3) at t = 0.25: 0.5625 - 0.75 + 0.1875 = 0.
  EXPECT_DOUBLE_EQ(Eval(FromQuadratic(1, -2, 3), 0.25), 0.5625 * 1 - 2 * 0.375 + 3 * 0.0625);
}

// EvalMany (the quadrature's interleaved evaluation) gives Eval's bits.
TEST(Polynomial, EvalManyIsEvalBitForBit)
{
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 2000; ++trial)
  {
    const BernsteinPoly p = RandomPoly(rng, static_cast<int>(rng() % (kMaxPolyDegree + 1)));
    double t[5], got[5];
    for (double& x : t)
    {
      x = (rng() % 8 == 0) ? static_cast<double>(rng() % 3) * 0.5 : Uniform(rng, 0, 1);
    }
    EvalMany<5>(p, t, got);
    for (int m = 0; m < 5; ++m)
    {
      ASSERT_EQ(got[m], Eval(p, t[m])) << "degree " << p.Degree << " t " << t[m];
    }
  }
}

TEST(Polynomial, SplitRestrictElevateConsistency)
{
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 200; ++trial)
  {
    const int n = static_cast<int>(rng() % (kMaxPolyDegree + 1));
    const BernsteinPoly p = RandomPoly(rng, n);
    const double s = Uniform(rng, 0.01, 0.99);
    BernsteinPoly l, r;
    Split(p, s, l, r);
    EXPECT_EQ(l.C[n], r.C[0]);
    EXPECT_EQ(l.C[0], p.C[0]);
    EXPECT_EQ(r.C[n], p.C[n]);
    const double a = Uniform(rng, 0, 0.5), b = Uniform(rng, 0.5, 1);
    const BernsteinPoly q = Restrict(p, a, b);
    const BernsteinPoly e = Elevate(p, kMaxPolyDegree);
    EXPECT_EQ(e.Degree, kMaxPolyDegree);
    for (int k = 0; k < 10; ++k)
    {
      const double u = Uniform(rng, 0, 1);
      EXPECT_NEAR(Eval(l, u), Eval(p, s * u), 1e-14);
      EXPECT_NEAR(Eval(r, u), Eval(p, s + (1 - s) * u), 1e-14);
      EXPECT_NEAR(Eval(q, u), Eval(p, a + (b - a) * u), 1e-13);
      EXPECT_NEAR(Eval(e, u), Eval(p, u), 1e-14);
    }
    double lo, hi;
    CoefficientBounds(p, lo, hi);
    for (int k = 0; k <= 50; ++k)
    {
      const double v = Eval(p, k / 50.0);
      EXPECT_LE(lo, v);
      EXPECT_GE(hi, v);
    }
  }
}

TEST(Polynomial, PaperQuadraticFit)
{
  // Eq. 7: c1 = 2 f(1/2) - (f0 + f1) / 2; interpolates the three samples.
  const BernsteinPoly p = FromQuadraticSamples(0.3, 0.9, -0.2);
  EXPECT_EQ(p.C[0], 0.3);
  EXPECT_DOUBLE_EQ(p.C[1], 2 * 0.9 - 0.05);
  EXPECT_EQ(p.C[2], -0.2);
  EXPECT_DOUBLE_EQ(Eval(p, 0.5), 0.9);
  // Figure 7 edge: corners 0, nodal mid value 0.5 <=> Bezier coefficient 1.
  EXPECT_DOUBLE_EQ(FromQuadraticSamples(0, 0.5, 0).C[1], 1.0);
  // Exact for a quadratic field.
  const BernsteinPoly q = FromQuadratic(0.1, 0.7, 0.4);
  const BernsteinPoly fit = FromQuadraticSamples(Eval(q, 0), Eval(q, 0.5), Eval(q, 1));
  for (int i = 0; i < 3; ++i)
  {
    EXPECT_NEAR(fit.C[i], q.C[i], 1e-15);
  }
}

TEST(Polynomial, RootsConstantAndLinear)
{
  double r[8];
  EXPECT_EQ(RootsInUnitInterval(Constant(0.5), 0.5, r, 8), 0); // identically equal
  EXPECT_EQ(RootsInUnitInterval(Constant(0.5), 0.7, r, 8), 0);
  EXPECT_EQ(RootsInUnitInterval(FromQuadratic(0.5, 0.5, 0.5), 0.5, r, 8), 0);
  BernsteinPoly lin;
  lin.Degree = 1;
  lin.C[0] = 0;
  lin.C[1] = 1;
  ASSERT_EQ(RootsInUnitInterval(lin, 0.25, r, 8), 1);
  EXPECT_NEAR(r[0], 0.25, 1e-16);
  ASSERT_EQ(RootsInUnitInterval(lin, 0.0, r, 8), 1);
  EXPECT_EQ(r[0], 0.0);
  ASSERT_EQ(RootsInUnitInterval(lin, 1.0, r, 8), 1);
  EXPECT_EQ(r[0], 1.0);
  EXPECT_EQ(RootsInUnitInterval(lin, 1.5, r, 8), 0);
  EXPECT_EQ(RootsInUnitInterval(lin, -1e-300, r, 8), 0);
  lin.C[0] = 3;
  lin.C[1] = -1; // 3 - 4t = value 0 at 0.75
  ASSERT_EQ(RootsInUnitInterval(lin, 0.0, r, 8), 1);
  EXPECT_NEAR(r[0], 0.75, 1e-16);
  // Linear written as a quadratic (0, 0.5, 1): exactly one root.
  ASSERT_EQ(RootsInUnitInterval(FromQuadratic(0, 0.5, 1), 1.0 / 3.0, r, 8), 1);
  EXPECT_NEAR(r[0], 1.0 / 3.0, 1e-16);
  // maxRoots respected.
  const BernsteinPoly p = FromRoots({ 0.2, 0.5, 0.8 }, 1.0);
  EXPECT_EQ(RootsInUnitInterval(p, 0.0, r, 2), 2);
  EXPECT_EQ(RootsInUnitInterval(p, 0.0, r, 0), 0);
}

TEST(Polynomial, RootsKnownAndDoubleRoots)
{
  std::mt19937_64 rng(3);
  double r[kMaxPolyDegree + 2];
  for (int trial = 0; trial < 300; ++trial)
  {
    const int n = 1 + static_cast<int>(rng() % 8);
    std::vector<double> roots;
    while (static_cast<int>(roots.size()) < n)
    {
      const double x = Uniform(rng, 0.001, 0.999);
      bool ok = true;
      for (double y : roots)
      {
        ok = ok && std::fabs(x - y) > 0.05;
      }
      if (ok)
      {
        roots.push_back(x);
      }
    }
    std::sort(roots.begin(), roots.end());
    const double scale = Uniform(rng, 0.5, 2) * (rng() % 2 ? 1 : -1);
    const BernsteinPoly p = FromRoots(roots, scale);
    const double value = Uniform(rng, -0.5, 0.5);
    BernsteinPoly q = p;
    for (int i = 0; i <= n; ++i)
    {
      q.C[i] += value; // q = value exactly at the roots (up to the rounding of +)
    }
    const int nr = RootsInUnitInterval(q, value, r, kMaxPolyDegree + 2);
    ASSERT_EQ(nr, n) << "trial " << trial;
    for (int i = 0; i < n; ++i)
    {
      // Forward error = backward error (round-off of the shifted coefficients,
      // ~eps |value|) over the slope: allow 16 eps (|value| + max|C|) / |p'(r)|.
      double dp;
      EvalWithDerivative(p, roots[i], dp);
      double cmax = 0;
      for (int k = 0; k <= n; ++k)
      {
        cmax = std::max(cmax, std::fabs(q.C[k]));
      }
      const double bound = 1e-15 + 16 * DBL_EPSILON * (std::fabs(value) + cmax) / std::fabs(dp);
      EXPECT_NEAR(r[i], roots[i], bound) << "slope " << dp;
      EXPECT_LE(std::fabs(Eval(q, r[i]) - value), 8 * DBL_EPSILON * (std::fabs(value) + cmax));
    }
  }
  // Double root (t - 0.3)^2: reported once or twice, near 0.3 (sqrt(eps) scale).
  int nr = RootsInUnitInterval(FromRoots({ 0.3, 0.3 }, 1.0), 0.0, r, 8);
  ASSERT_GE(nr, 1);
  ASSERT_LE(nr, 2);
  for (int i = 0; i < nr; ++i)
  {
    EXPECT_NEAR(r[i], 0.3, 1e-6);
  }
  // Double root plus a simple one: the simple root is exact.
  nr = RootsInUnitInterval(FromRoots({ 0.3, 0.3, 0.7 }, 1.0), 0.0, r, 8);
  ASSERT_GE(nr, 2);
  EXPECT_NEAR(r[nr - 1], 0.7, 1e-14);
  EXPECT_NEAR(r[0], 0.3, 1e-6);
  // Tangent from above, clearly separated: no root.
  BernsteinPoly above = FromRoots({ 0.3, 0.3 }, 1.0);
  for (int i = 0; i <= above.Degree; ++i)
  {
    above.C[i] += 1e-3;
  }
  EXPECT_EQ(RootsInUnitInterval(above, 0.0, r, 8), 0);
  // Field maximum exactly on the value (f = 1 - 4 (t - 1/2)^2 = value 1).
  nr = RootsInUnitInterval(FromQuadratic(0, 2, 0), 1.0, r, 8);
  ASSERT_GE(nr, 1);
  EXPECT_NEAR(r[0], 0.5, 1e-7);
}

TEST(Polynomial, RootsRandomVsDenseScan)
{
  std::mt19937_64 rng(4);
  double r[kMaxPolyDegree + 2];
  const int nscan = 20000;
  for (int trial = 0; trial < 300; ++trial)
  {
    const int n = 1 + static_cast<int>(rng() % kMaxPolyDegree);
    const BernsteinPoly p = RandomPoly(rng, n);
    const double value = Uniform(rng, -0.3, 0.3);
    const int nr = RootsInUnitInterval(p, value, r, kMaxPolyDegree + 2);
    for (int i = 0; i < nr; ++i)
    {
      EXPECT_LE(std::fabs(Eval(p, r[i]) - value), 1e-12) << "spurious root";
      if (i > 0)
      {
        EXPECT_LT(r[i - 1], r[i]);
      }
    }
    // Every sign change of the dense scan holds a reported root.
    double prev = Eval(p, 0) - value;
    for (int k = 1; k <= nscan; ++k)
    {
      const double t0 = (k - 1.0) / nscan, t1 = static_cast<double>(k) / nscan;
      const double cur = Eval(p, t1) - value;
      if ((prev < 0 && cur > 0) || (prev > 0 && cur < 0))
      {
        bool found = false;
        for (int i = 0; i < nr; ++i)
        {
          found = found || (r[i] >= t0 - 1e-12 && r[i] <= t1 + 1e-12);
        }
        EXPECT_TRUE(found) << "lost crossing in [" << t0 << ", " << t1 << "] trial " << trial;
      }
      prev = cur;
    }
  }
}

// LevelCrossings (the integrator's splitting step) against one
// RootsInUnitInterval per level: the same crossings, each to round-off, on
// random polynomials of every degree with levels inside their range.
TEST(Polynomial, LevelCrossingsMatchRootsPerLevel)
{
  std::mt19937_64 rng(11);
  double r[kMaxPolyDegree + 2];
  LevelCrossing c[256];
  for (int trial = 0; trial < 2000; ++trial)
  {
    const int n = 1 + static_cast<int>(rng() % kMaxPolyDegree);
    const BernsteinPoly p = RandomPoly(rng, n);
    double lo, hi;
    CoefficientBounds(p, lo, hi);
    std::vector<double> levels(1 + rng() % 12);
    for (double& l : levels)
    {
      l = Uniform(rng, lo, hi);
    }
    std::sort(levels.begin(), levels.end());
    const int nc = LevelCrossings(p, levels.data(), static_cast<int>(levels.size()), c, 256);
    ASSERT_LE(nc, 256);
    std::vector<std::pair<double, double>> got, want;
    for (int i = 0; i < nc; ++i)
    {
      EXPECT_GT(c[i].T, 0.0);
      EXPECT_LT(c[i].T, 1.0);
      EXPECT_LE(std::fabs(Eval(p, c[i].T) - c[i].Level), 1e-12) << "trial " << trial;
      got.emplace_back(c[i].Level, c[i].T);
    }
    for (double l : levels)
    {
      const int nr = RootsInUnitInterval(p, l, r, kMaxPolyDegree + 2);
      for (int i = 0; i < nr; ++i)
      {
        // Crossings only: RootsInUnitInterval also reports touching points.
        const double e = 1e-6;
        const double a = Eval(p, std::max(0.0, r[i] - e)) - l,
                     b = Eval(p, std::min(1.0, r[i] + e)) - l;
        if (r[i] > 0 && r[i] < 1 && ((a < 0 && b > 0) || (a > 0 && b < 0)))
        {
          want.emplace_back(l, r[i]);
        }
      }
    }
    std::sort(got.begin(), got.end());
    std::sort(want.begin(), want.end());
    // Every transversal crossing is found (near-tangent pairs may differ).
    for (const auto& w : want)
    {
      bool found = false;
      for (const auto& g : got)
      {
        found = found || (g.first == w.first && std::fabs(g.second - w.second) <= 1e-9);
      }
      EXPECT_TRUE(found) << "trial " << trial << " level " << w.first << " t " << w.second;
    }
  }
}

// Crossing accuracy against a long double bisection: each crossing lies
// within the round-off of p itself, 16 eps (|level| + sum |C_i| B_i(t)) /
// |p'(t)| + 4 ulp, of the true one; levels come in narrow-peak clusters
// (three 1e-2 of the range apart, as the paper's transfer functions), where
// each crossing starts from a Newton step off its neighbour's.
TEST(Polynomial, LevelCrossingsToRoundOff)
{
  std::mt19937_64 rng(20261217);
  LevelCrossing c[256];
  double worst = 0; // error / allowed
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial)
  {
    const int n = 2 + static_cast<int>(rng() % (kMaxPolyDegree - 1));
    const BernsteinPoly p = RandomPoly(rng, n);
    double lo, hi;
    CoefficientBounds(p, lo, hi);
    std::vector<double> levels;
    for (int k = 0; k < 3; ++k)
    {
      const double centre = Uniform(rng, lo, hi), w = 1e-2 * (hi - lo);
      levels.insert(levels.end(), { centre - w, centre, centre + w });
    }
    std::sort(levels.begin(), levels.end());
    levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
    const int nc = LevelCrossings(p, levels.data(), static_cast<int>(levels.size()), c, 256);
    ASSERT_LE(nc, 256);
    BernsteinPoly absP = p;
    for (int i = 0; i <= n; ++i)
    {
      absP.C[i] = std::fabs(p.C[i]);
    }
    const BernsteinPoly d = Derivative(p);
    for (int i = 0; i < nc; ++i)
    {
      const double t = c[i].T, level = c[i].Level;
      const double slope = std::fabs(Eval(d, t));
      if (slope < 1e-3)
      {
        continue; // near an extremum the crossing is ill-conditioned: skip
      }
      // Long double bisection on a bracket of +-1e-6 around t.
      long double a = std::max(0.0, t - 1e-6), b = std::min(1.0, t + 1e-6);
      const long double fa = DirectBernstein(p, a) - level;
      if ((fa < 0) == (DirectBernstein(p, b) - level < 0))
      {
        ADD_FAILURE() << "trial " << trial << ": no sign change within 1e-6 of t = " << t;
        continue;
      }
      for (int it = 0; it < 64; ++it) // 2e-6 / 2^64 ~ 1e-25
      {
        const long double m = 0.5L * (a + b);
        ((DirectBernstein(p, m) - level < 0) == (fa < 0) ? a : b) = m;
      }
      const double allowed =
        16 * DBL_EPSILON * (std::fabs(level) + Eval(absP, t)) / slope + 4 * DBL_EPSILON;
      const double err = std::fabs(t - static_cast<double>(0.5L * (a + b)));
      worst = std::max(worst, err / allowed);
      EXPECT_LE(err, allowed) << "trial " << trial << " level " << level << " t " << t;
      ++checked;
    }
  }
  EXPECT_GE(checked, 1000);
  std::cout << "[ LevelCrossings ] " << checked << " crossings, worst error " << worst
            << " of the round-off allowance\n";
}

// Pinned: p = 4 t (1 - t) (peak 1 at t = 1/2), levels 0.75 (crossed twice,
// at 1/4 and 3/4), 1 (touched at the peak: no crossing), 0.2 (crossed twice).
TEST(Polynomial, LevelCrossingsPinned)
{
  const BernsteinPoly p = FromQuadratic(0, 2, 0);
  const double levels[] = { 0.2, 0.75, 1.0 };
  LevelCrossing c[8];
  const int nc = LevelCrossings(p, levels, 3, c, 8);
  ASSERT_EQ(nc, 4);
  std::vector<double> t75, t2;
  for (int i = 0; i < nc; ++i)
  {
    (c[i].Level == 0.75 ? t75 : t2).push_back(c[i].T);
    EXPECT_NE(c[i].Level, 1.0);
  }
  std::sort(t75.begin(), t75.end());
  std::sort(t2.begin(), t2.end());
  ASSERT_EQ(t75.size(), 2u);
  EXPECT_NEAR(t75[0], 0.25, 1e-15);
  EXPECT_NEAR(t75[1], 0.75, 1e-15);
  const double d = 0.5 * std::sqrt(0.8); // 4 t (1 - t) = 0.2
  EXPECT_NEAR(t2[0], 0.5 - d, 1e-15);
  EXPECT_NEAR(t2[1], 0.5 + d, 1e-15);
  // A monotone cubic through a level exactly at its inflection point: one crossing.
  const BernsteinPoly cub = Elevate(FromQuadratic(0, 0.5, 1), 3);
  const double half[] = { 0.5 };
  ASSERT_EQ(LevelCrossings(cub, half, 1, c, 8), 1);
  EXPECT_NEAR(c[0].T, 0.5, 1e-15);
  // The count is returned even when the buffer is short.
  EXPECT_EQ(LevelCrossings(p, levels, 3, c, 1), 4);
}

// The Chebyshev tables behind FitAdaptive, at every degree.
TEST(Polynomial, InterpolateLobattoExactForPolynomials)
{
  std::mt19937_64 rng(5);
  double worst = 0;
  for (int n = 1; n <= kMaxPolyDegree; ++n)
  {
    for (int m = 0; m <= n; ++m)
    {
      const BernsteinPoly q = RandomPoly(rng, m);
      double v[kMaxPolyDegree + 1];
      for (int j = 0; j <= n; ++j)
      {
        v[j] = Eval(q, LobattoNode(n, j));
      }
      const BernsteinPoly p = detail::InterpolateLobatto(v, n);
      EXPECT_EQ(p.Degree, n);
      EXPECT_EQ(p.C[0], q.C[0]); // end values interpolated exactly
      EXPECT_EQ(p.C[n], q.C[m]);
      for (int k = 0; k <= 100; ++k)
      {
        const double t = k / 100.0;
        const double d = std::fabs(Eval(p, t) - Eval(q, t));
        worst = std::max(worst, d);
        EXPECT_LE(d, 1e-13) << "n " << n << " m " << m << " t " << t;
      }
    }
  }
  std::cout << "[ info ] InterpolateLobatto max error on polynomials of degree <= n: " << worst
            << "\n";
}

TEST(Polynomial, FitAdaptive)
{
  int calls = 0;
  auto expf = [&](double t)
  {
    ++calls;
    return std::exp(t);
  };
  FitResult r = FitAdaptive(expf, 1e-12);
  EXPECT_TRUE(r.Converged);
  EXPECT_EQ(r.Evaluations, calls);
  EXPECT_LE(r.ErrorEstimate, 1e-12);
  EXPECT_EQ(r.P.C[0], 1.0);
  EXPECT_EQ(r.P.C[r.P.Degree], std::exp(1.0));
  double err = 0;
  for (int k = 0; k <= 1000; ++k)
  {
    err = std::max(err, std::fabs(Eval(r.P, k / 1000.0) - std::exp(k / 1000.0)));
  }
  EXPECT_LE(err, 1e-12);
  // Pinned: the degree-n interpolation error of exp on [0, 1] is about
  // 2 e (1/4)^(n+1) / (n+1)!: ~4e-5 at n = 4, ~6e-11 at n = 8. So 1e-4 is met
  // at degree 4 (3 + 2 + 4 calls), 1e-6 only at degree 8 (17 calls).
  r = FitAdaptive(expf, 1e-4);
  EXPECT_TRUE(r.Converged);
  EXPECT_EQ(r.P.Degree, 4);
  EXPECT_EQ(r.Evaluations, 9);
  r = FitAdaptive(expf, 1e-6);
  EXPECT_TRUE(r.Converged);
  EXPECT_EQ(r.P.Degree, 8);
  EXPECT_EQ(r.Evaluations, 17);
  EXPECT_GT(r.ErrorEstimate, 1e-12);

  auto inv = [](double t) { return 1.0 / (1.0 + t); };
  r = FitAdaptive(inv, 1e-10);
  EXPECT_TRUE(r.Converged);
  err = 0;
  for (int k = 0; k <= 1000; ++k)
  {
    err = std::max(err, std::fabs(Eval(r.P, k / 1000.0) - inv(k / 1000.0)));
  }
  EXPECT_LE(err, 1e-10);
  EXPECT_LE(r.P.Degree, kMaxPolyDegree);

  // A steep front: not representable at degree 16 -> reported, and the true
  // error indeed exceeds the tolerance.
  auto front = [](double t) { return std::tanh(200 * (t - 0.5)); };
  r = FitAdaptive(front, 1e-6);
  EXPECT_FALSE(r.Converged);
  EXPECT_GT(r.ErrorEstimate, 1e-6);
  EXPECT_EQ(r.Evaluations, 33);
  EXPECT_LE(r.Evaluations, 2 * kMaxPolyDegree + 1);
  // The caller's remedy: subdivide until every piece converges.
  std::vector<std::pair<double, double>> work{ { 0.0, 1.0 } };
  int pieces = 0;
  double worst = 0;
  while (!work.empty())
  {
    const auto iv = work.back();
    work.pop_back();
    const double a = iv.first, b = iv.second;
    const FitResult fr = FitAdaptive([&](double t) { return front(a + (b - a) * t); }, 1e-6);
    if (!fr.Converged)
    {
      ASSERT_GT(b - a, 1e-4);
      work.push_back({ a, 0.5 * (a + b) });
      work.push_back({ 0.5 * (a + b), b });
      continue;
    }
    ++pieces;
    for (int k = 0; k <= 200; ++k)
    {
      const double u = k / 200.0;
      worst = std::max(worst, std::fabs(Eval(fr.P, u) - front(a + (b - a) * u)));
    }
  }
  EXPECT_LE(worst, 1e-5); // sampled estimate vs true max: within a small factor
  EXPECT_GT(pieces, 1);
  std::cout << "[ info ] tanh(200(t-1/2)) to 1e-6: " << pieces << " pieces, true max error "
            << worst << "\n";

  // maxDegree caps the degree.
  r = FitAdaptive(inv, 1e-14, 4);
  EXPECT_FALSE(r.Converged);
  EXPECT_EQ(r.P.Degree, 4);
  EXPECT_EQ(r.Evaluations, 5 + 4);
}

//==============================================================================
// Transfer functions
//==============================================================================

// LogOneMinus replaces std::log1p(-a) in the integrators: relative error within
// 2 * 2^-52 (2 ulp; 1.11 measured, std::log1p 0.65) of the long double value on seeded samples
// spread over [0, 1) (tiny, moderate and within 1e-12 of 1, where 1 - a is exact), plus pinned
// values.
TEST(Integrate, LogOneMinusWithinTwoUlp)
{
  std::mt19937_64 rng(20261217);
  double worst = 0;
  for (int i = 0; i < 200000; ++i)
  {
    double a = Uniform(rng, 0, 1);
    switch (i % 4)
    {
      case 1:
        a *= std::pow(10.0, -Uniform(rng, 1, 300));
        break;
      case 2:
        a = 1 - a * std::pow(10.0, -Uniform(rng, 0, 15));
        break;
      default:
        break;
    }
    if (!(a < 1))
    {
      continue;
    }
    const long double ref = log1pl(-static_cast<long double>(a));
    const double got = detail::LogOneMinus(a);
    if (ref != 0)
    {
      // Relative error in units of 2^-52 (one ulp at the bottom of a binade).
      const double e = static_cast<double>(std::fabs((got - ref) / ref)) / DBL_EPSILON;
      worst = std::max(worst, e);
    }
    else
    {
      ASSERT_EQ(got, 0.0) << "a = " << a;
    }
  }
  std::cout << "[ LogOneMinus ] max relative error " << worst << " x 2^-52\n";
  EXPECT_LE(worst, 2.0);
  EXPECT_EQ(detail::LogOneMinus(0.0), 0.0);
  EXPECT_EQ(detail::LogOneMinus(1e-300), -1e-300);
  EXPECT_DOUBLE_EQ(detail::LogOneMinus(0.5), -std::log(2.0));
  EXPECT_DOUBLE_EQ(detail::LogOneMinus(1.0 - DBL_EPSILON / 2), -53 * std::log(2.0));
  EXPECT_EQ(detail::LogOneMinus(1.0), -HUGE_VAL);
}

TEST(TransferFunction, EvaluationClampingBreakpoints)
{
  TransferFunction tf = SimpleTF({ 0.0, 1.0, 1.0, 2.0 }, { 0.0, 0.5, 0.2, 0.4 }, 1.0,
    { 0.0, 2.0 }, { 0.0, 1.0 }, { 1.0, 0.0 }, { 0.5, 0.5 });
  EXPECT_DOUBLE_EQ(tf.OpacityAt(-5), 0.0);
  EXPECT_DOUBLE_EQ(tf.OpacityAt(0.5), 0.25);
  EXPECT_DOUBLE_EQ(tf.OpacityAt(1.0), 0.2); // right limit at a jump
  EXPECT_DOUBLE_EQ(tf.OpacityAt(1.5), 0.3);
  EXPECT_DOUBLE_EQ(tf.OpacityAt(7), 0.4);
  double c[3];
  tf.ColorAt(0.5, c);
  EXPECT_DOUBLE_EQ(c[0], 0.25);
  EXPECT_DOUBLE_EQ(c[1], 0.75);
  EXPECT_DOUBLE_EQ(c[2], 0.5);
  tf.ColorAt(-1, c);
  EXPECT_DOUBLE_EQ(c[0], 0.0);
  tf.ColorAt(3, c);
  EXPECT_DOUBLE_EQ(c[0], 1.0);
  std::vector<double> bp;
  tf.Breakpoints(bp);
  EXPECT_EQ(bp, (std::vector<double>{ 0.0, 1.0, 2.0 }));
  // Interval tables agree with the raw functions away from the jump.
  for (double x : { -1.0, 0.1, 0.7, 1.3, 1.9, 4.0 })
  {
    const TFInterval& I = tf.Intervals[static_cast<size_t>(tf.IntervalIndex(x))];
    EXPECT_NEAR(I.OpacityLinear(x), tf.OpacityAt(x), 1e-15);
    double ci[3];
    I.Color(x, ci);
    tf.ColorAt(x, c);
    EXPECT_NEAR(ci[0], c[0], 1e-15);
  }
  // Invalid input is refused.
  TransferFunction bad = tf;
  bad.Opacity.pop_back();
  EXPECT_FALSE(bad.Finalize());
  bad = tf;
  bad.OpacityX = { 1.0, 0.0, 2.0, 3.0 };
  EXPECT_FALSE(bad.Finalize());
  bad = tf;
  bad.UnitDistance = 0;
  EXPECT_FALSE(bad.Finalize());
  // Empty functions: opacity 0 (as VTK), transparent.
  TransferFunction empty;
  EXPECT_TRUE(empty.Finalize());
  EXPECT_EQ(empty.OpacityAt(0.3), 0.0);
  EXPECT_TRUE(empty.IsTransparentOver(-1e9, 1e9));
}

TEST(TransferFunction, TransparencyQueries)
{
  // Opacity nonzero only on (0.4, 0.6); a colour node at 0.1 in the empty part.
  TransferFunction tf = SimpleTF({ 0.0, 0.4, 0.5, 0.6, 1.0 }, { 0.0, 0.0, 0.7, 0.0, 0.0 }, 1.0,
    { 0.0, 0.1, 1.0 }, { 0, 1, 0 }, { 0, 1, 0 }, { 0, 1, 0 });
  TransferFunction raw = tf;
  raw.Finalized = false; // exercise the scan path
  for (const TransferFunction* t : { &tf, &raw })
  {
    EXPECT_TRUE(t->IsTransparentOver(-3, 0.4));
    EXPECT_TRUE(t->IsTransparentOver(0.6, 0.9));
    EXPECT_TRUE(t->IsTransparentOver(0.05, 0.2));
    EXPECT_FALSE(t->IsTransparentOver(0.3, 0.41));
    EXPECT_FALSE(t->IsTransparentOver(0.45, 0.46));
    EXPECT_FALSE(t->IsTransparentOver(-10, 10));
    EXPECT_FALSE(t->IsTransparentOver(0.59, 0.3)); // reversed bounds
  }
  // The colour-only breakpoint at 0.1 lies in a transparent region: not a split.
  EXPECT_EQ(std::count(tf.SplitX.begin(), tf.SplitX.end(), 0.1), 0);
  EXPECT_EQ(std::count(tf.SplitX.begin(), tf.SplitX.end(), 0.5), 1);
  // Negative opacity clamps to 0.
  TransferFunction neg = SimpleTF({ 0.0, 1.0 }, { -0.5, -0.1 });
  EXPECT_TRUE(neg.IsTransparentOver(-1, 2));
  // Crossing of 0 inserted: opacity -1..1 on [0, 1] is transparent below 0.5.
  TransferFunction cross = SimpleTF({ 0.0, 1.0 }, { -1.0, 1.0 });
  EXPECT_TRUE(cross.IsTransparentOver(0.0, 0.5));
  EXPECT_FALSE(cross.IsTransparentOver(0.0, 0.5000001));
}

//==============================================================================
// Integration
//==============================================================================

TEST(Integrate, ConstantFieldClosedForm)
{
  // Pinned: a = 0.5, u = 1, L = 2: tau = 2 ln 2, T = 1/4, C = 3/4 c.
  TransferFunction tf = SimpleTF({ 0.0 }, { 0.5 }, 1.0, { 0.0 }, { 1.0 }, { 0.5 }, { 0.25 });
  SegmentResult r = IntegrateSegmentExact(FromQuadratic(0.3, 0.3, 0.3), 2.0, tf, 1e-12);
  EXPECT_NEAR(r.Transmittance, 0.25, 1e-15);
  EXPECT_NEAR(r.RGB[0], 0.75, 1e-15);
  EXPECT_NEAR(r.RGB[1], 0.375, 1e-15);
  EXPECT_NEAR(r.RGB[2], 0.1875, 1e-15);
  std::mt19937_64 rng(6);
  for (int trial = 0; trial < 200; ++trial)
  {
    const TransferFunction t = RandomTF(rng, 1.0);
    const double f = Uniform(rng, -0.2, 1.2);
    const double L = Uniform(rng, 0.01, 5);
    const SegmentResult ref = IntegrateConstantField(f, L, t);
    // The formula once more, literally.
    const double a = std::min(1.0, std::max(0.0, t.OpacityAt(f)));
    const double sig = -std::log(1 - a) / t.UnitDistance;
    double c[3];
    t.ColorAt(f, c);
    EXPECT_NEAR(ref.Transmittance, std::exp(-sig * L), 1e-14);
    EXPECT_NEAR(ref.RGB[0], c[0] * (1 - std::exp(-sig * L)), 1e-14);
    BernsteinPoly p = Constant(f);
    if (trial % 2)
    {
      p = Elevate(p, 1 + trial % 5);
    }
    const SegmentResult ex = IntegrateSegmentExact(p, L, t, 1e-10);
    EXPECT_LE(MaxDiff(ex, ref), 1e-14);
  }
}

TEST(Integrate, LinearFieldLinearRampAnalytic)
{
  // f = t, a(f) = 0.8 f, constant colour: tau = (L/u)(1/0.8)[y - y ln y]_{0.2}^{1}.
  const double L = 1.5, u = 0.7;
  TransferFunction tf = SimpleTF({ 0.0, 1.0 }, { 0.0, 0.8 }, u);
  const double tau = L / u / 0.8 * (1 - (0.2 - 0.2 * std::log(0.2)));
  BernsteinPoly f;
  f.Degree = 1;
  f.C[0] = 0;
  f.C[1] = 1;
  for (const BernsteinPoly& p : { f, Elevate(f, 2), Elevate(f, 7) })
  {
    const SegmentResult r = IntegrateSegmentExact(p, L, tf, 1e-12);
    EXPECT_NEAR(r.Transmittance, std::exp(-tau), 2e-12);
    EXPECT_NEAR(r.RGB[0], 0.2 * (1 - std::exp(-tau)), 2e-12);
    EXPECT_NEAR(r.RGB[2], 0.6 * (1 - std::exp(-tau)), 2e-12);
  }
  // Pinned literal value of the same integral.
  EXPECT_NEAR(std::exp(-tau), 0.27785433951191085, 1e-15);
  // Linear colour as well, vs the brute-force reference (state: 1e-11).
  TransferFunction tc = SimpleTF({ 0.0, 1.0 }, { 0.0, 0.8 }, u, { 0.0, 1.0 }, { 0.0, 1.0 },
    { 1.0, 0.0 }, { 0.3, 0.9 });
  const SegmentResult r = IntegrateSegmentExact(f, L, tc, 1e-12);
  const SegmentResult ref = BruteForce(f, L, tc, 2e5);
  EXPECT_LE(MaxDiff(r, ref), 1e-11);
}

// The embedded rule: a piece over which the opacity changes gently (0.32 ->
// 0.36: f = 0.4 + 0.05 t, a = 0.8 f) is decided by its one M-point step and
// the (M - 1)-point rule, M + M - 1 evaluations: 3 + 2 from tol 1e-5 up, 5 + 4
// below, 8 + 7 below 1e-7. At 1e-5 the rules differ by more than the
// tolerance: the two half steps follow (3 + 2 + 6). Against the closed form
// tau = (L / u) (1 / 0.04) [y - y ln y] from y1 = 0.64 to y0 = 0.68, within
// tol. The full ramp (a from 0 to 0.8 over the piece) is halved as before:
// at least one step and its two halves.
TEST(Integrate, EmbeddedRuleDecidesGentlePieces)
{
  const double L = 1.5, u = 0.7;
  const TransferFunction tf = SimpleTF({ 0.0, 1.0 }, { 0.0, 0.8 }, u);
  auto primitive = [](double y) { return y - y * std::log(y); };
  const double tau = L / u / 0.04 * (primitive(0.68) - primitive(0.64));
  BernsteinPoly f;
  f.Degree = 1;
  f.C[0] = 0.4;
  f.C[1] = 0.45;
  const struct
  {
    double Tol;
    int Evaluations;
  } cases[] = { { 1e-3, 5 }, { 1e-4, 5 }, { 1e-5, 11 }, { 1e-6, 9 }, { 1e-9, 15 } };
  for (const auto& c : cases)
  {
    const SegmentResult r = IntegrateSegmentExact(f, L, tf, c.Tol);
    EXPECT_EQ(r.Evaluations, c.Evaluations) << "tol " << c.Tol;
    EXPECT_NEAR(r.Transmittance, std::exp(-tau), c.Tol) << "tol " << c.Tol;
    EXPECT_NEAR(r.RGB[0], 0.2 * (1 - std::exp(-tau)), c.Tol) << "tol " << c.Tol;
    EXPECT_NEAR(r.RGB[2], 0.6 * (1 - std::exp(-tau)), c.Tol) << "tol " << c.Tol;
  }
  // Pinned literal value of the same integral.
  EXPECT_NEAR(std::exp(-tau), 0.41036089189515357, 1e-15);
  BernsteinPoly full;
  full.Degree = 1;
  full.C[0] = 0;
  full.C[1] = 1;
  const SegmentResult r = IntegrateSegmentExact(full, L, tf, 1e-3);
  EXPECT_GE(r.Evaluations, 3 * 5);
}

TEST(Integrate, RandomQuadraticsExactVsSampledVsReference)
{
  std::mt19937_64 rng(7);
  double worstSampled = 0, worstRef = 0;
  for (int trial = 0; trial < 5; ++trial)
  {
    const TransferFunction tf = RandomTF(rng);
    const BernsteinPoly f = RandomPoly(rng, 2, -0.1, 1.1);
    const double L = Uniform(rng, 0.1, 2.0);
    const SegmentResult ex = IntegrateSegmentExact(f, L, tf, 1e-10);
    const SegmentResult sm = IntegrateSegmentSampled(f, L, tf, 1e-6 * L);
    const SegmentResult ref = BruteForce(f, L, tf, 1e6);
    EXPECT_TRUE(AllFinite(ex));
    EXPECT_LE(MaxDiff(ex, sm), 1e-6) << "trial " << trial;
    EXPECT_LE(MaxDiff(ex, ref), 1e-10) << "trial " << trial;
    EXPECT_GE(ex.Pieces, 1);
    worstSampled = std::max(worstSampled, MaxDiff(ex, sm));
    worstRef = std::max(worstRef, MaxDiff(ex, ref));
  }
  // Higher-degree fields (curved elements' fits).
  for (int trial = 0; trial < 2; ++trial)
  {
    const TransferFunction tf = RandomTF(rng);
    const BernsteinPoly f = RandomPoly(rng, 4 + 8 * trial, -0.1, 1.1);
    const double L = Uniform(rng, 0.1, 2.0);
    const SegmentResult ex = IntegrateSegmentExact(f, L, tf, 1e-10);
    const SegmentResult ref = BruteForce(f, L, tf, 1e6);
    EXPECT_LE(MaxDiff(ex, ref), 1e-10) << "degree " << f.Degree;
    worstRef = std::max(worstRef, MaxDiff(ex, ref));
  }
  std::cout << "[ info ] max |Exact(1e-10) - Sampled(1e-6 L)| = " << worstSampled
            << ", max |Exact - Simpson 1e6| = " << worstRef << "\n";
}

TEST(Integrate, NarrowPeakNeverMissed)
{
  // Opacity nonzero only on a window of width 1e-3 of the field range [0, 1].
  const double w = 5e-4, u = 1e-3, L = 1.0;
  TransferFunction tf = SimpleTF(
    { 0.0, 0.5 - w, 0.5, 0.5 + w, 1.0 }, { 0.0, 0.0, 0.9, 0.0, 0.0 }, u);
  // Linear field: per ramp integral (w / 0.9) (0.9 + 0.1 ln 0.1).
  const double tau = L / u * 2 * (w / 0.9) * (0.9 + 0.1 * std::log(0.1));
  EXPECT_NEAR(tau, 0.744157, 1e-6);
  BernsteinPoly f;
  f.Degree = 1;
  f.C[0] = 0;
  f.C[1] = 1;
  const SegmentResult ex = IntegrateSegmentExact(f, L, tf, 1e-12);
  EXPECT_NEAR(ex.Transmittance, std::exp(-tau), 1e-11);
  EXPECT_NEAR(ex.RGB[1], 0.4 * (1 - std::exp(-tau)), 1e-11);
  const SegmentResult coarse = IntegrateSegmentSampled(f, L, tf, L / 10);
  EXPECT_EQ(coarse.Evaluations, 10);
  EXPECT_GT(std::fabs(coarse.Transmittance - ex.Transmittance), 0.3); // stepped over
  EXPECT_EQ(coarse.Transmittance, 1.0);
  // Curved monotone field (Bezier 0, 0.2, 1) and the reversed direction.
  for (const BernsteinPoly& q : { FromQuadratic(0, 0.2, 1), FromQuadratic(1, 0.2, 0) })
  {
    const SegmentResult e = IntegrateSegmentExact(q, L, tf, 1e-12);
    const SegmentResult ref = BruteForce(q, L, tf, 1e6);
    EXPECT_LE(MaxDiff(e, ref), 1e-10);
    EXPECT_LT(e.Transmittance, 0.9);
    EXPECT_GT(std::fabs(IntegrateSegmentSampled(q, L, tf, L / 10).Transmittance -
                e.Transmittance),
      0.1);
  }
}

TEST(Integrate, OpacityExactlyOne)
{
  const double L = 1.0, u = 0.5;
  BernsteinPoly f;
  f.Degree = 1;
  f.C[0] = 0;
  f.C[1] = 1;
  // Ramp 0 -> 1 on [0, 0.5], opaque plateau beyond: wall at t = 1/2.
  TransferFunction ramp = SimpleTF({ 0.0, 0.5, 1.0 }, { 0.0, 1.0, 1.0 }, u);
  SegmentResult r = IntegrateSegmentExact(f, L, ramp, 1e-12);
  EXPECT_EQ(r.Transmittance, 0.0);
  EXPECT_TRUE(AllFinite(r));
  EXPECT_NEAR(r.RGB[0], 0.2, 1e-14); // constant colour: C = c (1 - T)
  EXPECT_NEAR(r.RGB[2], 0.6, 1e-14);
  // Same through node values above 1 (a = 2 f clamps at f = 1/2).
  TransferFunction over = SimpleTF({ 0.0, 1.0 }, { 0.0, 2.0 }, u);
  EXPECT_LE(MaxDiff(IntegrateSegmentExact(f, L, over, 1e-12), r), 1e-13);
  // Linear colour c = (f, 1 - f, 1/4): C_R = int_0^{1/2} exp(-tau(x)) dx with
  // tau(x) = (L / 2u)(1 - z + z ln z), z = 1 - 2x (integration by parts), and
  // C_R + C_G = 1 exactly since T ends at 0.
  TransferFunction rampc = SimpleTF({ 0.0, 0.5, 1.0 }, { 0.0, 1.0, 1.0 }, u, { 0.0, 1.0 },
    { 0.0, 1.0 }, { 1.0, 0.0 }, { 0.25, 0.25 });
  r = IntegrateSegmentExact(f, L, rampc, 1e-12);
  EXPECT_EQ(r.Transmittance, 0.0);
  long double ref = 0;
  const int n = 200000;
  auto g = [&](long double x)
  {
    const long double z = 1 - 2 * x;
    return std::exp(-(L / (2 * u)) * (1 - z + (z > 0 ? z * std::log(z) : 0)));
  };
  for (int i = 0; i < n; ++i)
  {
    const long double a = 0.5L * i / n, b = 0.5L * (i + 1) / n;
    ref += (b - a) / 6 * (g(a) + 4 * g((a + b) / 2) + g(b));
  }
  EXPECT_NEAR(r.RGB[0], static_cast<double>(ref), 1e-8);
  EXPECT_NEAR(r.RGB[0] + r.RGB[1], 1.0, 1e-13);
  EXPECT_NEAR(r.RGB[2], 0.25, 1e-14);
  // A peak touching 1 at a single value is opaque there too (the contract's
  // wall), also approached from above.
  TransferFunction peak = SimpleTF({ 0.0, 0.5, 1.0 }, { 0.0, 1.0, 0.0 }, u);
  for (const BernsteinPoly& q : { f, FromQuadratic(1, 0.5, 0), FromQuadratic(0, 0.5, 0.5) })
  {
    r = IntegrateSegmentExact(q, L, peak, 1e-10);
    EXPECT_EQ(r.Transmittance, 0.0);
    EXPECT_NEAR(r.RGB[0], 0.2, 1e-13);
    EXPECT_TRUE(AllFinite(r));
  }
  // Constant field inside the plateau and at the node itself.
  for (double x : { 0.5, 0.75 })
  {
    r = IntegrateSegmentExact(Constant(x), L, ramp, 1e-10);
    EXPECT_EQ(r.Transmittance, 0.0);
    EXPECT_DOUBLE_EQ(r.RGB[1], 0.4);
    r = IntegrateSegmentSampled(Constant(x), L, ramp, 0.1);
    EXPECT_EQ(r.Transmittance, 0.0);
    EXPECT_DOUBLE_EQ(r.RGB[1], 0.4);
  }
  // Sampling through the opaque plateau stays finite and opaque.
  r = IntegrateSegmentSampled(f, L, ramp, 1e-3);
  EXPECT_EQ(r.Transmittance, 0.0);
  EXPECT_TRUE(AllFinite(r));
  // Opacity just below 1: stable, T = (1 - a)^(L/u).
  TransferFunction near1 = SimpleTF({ 0.0 }, { 1.0 - 1e-12 }, u);
  r = IntegrateSegmentExact(FromQuadratic(0, 0.3, 1), L, near1, 1e-12);
  EXPECT_NEAR(r.Transmittance, 1e-24, 1e-27);
  EXPECT_NEAR(r.RGB[0], 0.2, 1e-14);
}

TEST(Integrate, FullyTransparent)
{
  TransferFunction tf = SimpleTF({ 0.0, 0.5, 1.0 }, { 0.0, 0.0, 0.0 }, 1.0, { 0.0, 1.0 },
    { 1.0, 0.0 }, { 1.0, 0.0 }, { 1.0, 0.0 });
  EXPECT_TRUE(tf.IsTransparentOver(-1e3, 1e3));
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 20; ++trial)
  {
    const BernsteinPoly f = RandomPoly(rng, 1 + trial % 6, -2, 2);
    for (const SegmentResult& r :
      { IntegrateSegmentExact(f, 3.0, tf, 1e-10), IntegrateSegmentSampled(f, 3.0, tf, 0.01) })
    {
      EXPECT_EQ(r.RGB[0], 0.0);
      EXPECT_EQ(r.RGB[1], 0.0);
      EXPECT_EQ(r.RGB[2], 0.0);
      EXPECT_EQ(r.Transmittance, 1.0);
      EXPECT_EQ(r.Evaluations, 0);
    }
  }
  // Transparent part of a non-trivial TF: skipped without evaluations.
  TransferFunction win = SimpleTF({ 0.0, 0.4, 0.5, 0.6, 1.0 }, { 0.0, 0.0, 0.7, 0.0, 0.0 });
  const SegmentResult r = IntegrateSegmentExact(FromQuadratic(0.0, 0.3, 0.1), 1.0, win, 1e-10);
  EXPECT_EQ(r.Transmittance, 1.0);
  EXPECT_EQ(r.Evaluations, 0);
  // Zero length: identity.
  EXPECT_EQ(IntegrateSegmentExact(Constant(0.5), 0.0, win, 1e-10).Transmittance, 1.0);
}

TEST(Integrate, SemigroupAndCompositing)
{
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 40; ++trial)
  {
    const TransferFunction tf = RandomTF(rng, trial % 4 == 0 ? 1.0 : 0.95);
    const BernsteinPoly f = RandomPoly(rng, 1 + trial % 4, -0.1, 1.1);
    const double L = Uniform(rng, 0.1, 3.0);
    const double s = (trial % 2) ? 0.5 : Uniform(rng, 0.05, 0.95);
    BernsteinPoly left, right;
    Split(f, s, left, right);
    const SegmentResult whole = IntegrateSegmentExact(f, L, tf, 1e-14);
    double rgba[4] = { 0, 0, 0, 0 }, T = 1;
    Composite(rgba, T, IntegrateSegmentExact(left, s * L, tf, 1e-14));
    Composite(rgba, T, IntegrateSegmentExact(right, (1 - s) * L, tf, 1e-14));
    EXPECT_NEAR(rgba[0], whole.RGB[0], 1e-12) << "trial " << trial;
    EXPECT_NEAR(rgba[1], whole.RGB[1], 1e-12);
    EXPECT_NEAR(rgba[2], whole.RGB[2], 1e-12);
    EXPECT_NEAR(T, whole.Transmittance, 1e-12);
    EXPECT_NEAR(rgba[3], 1 - whole.Transmittance, 1e-12);
    if (s == 0.5)
    {
      // Sampling with an even number of steps samples the same points.
      const SegmentResult sw = IntegrateSegmentSampled(f, L, tf, L / 64);
      double q[4] = { 0, 0, 0, 0 }, Tq = 1;
      Composite(q, Tq, IntegrateSegmentSampled(left, 0.5 * L, tf, L / 64));
      Composite(q, Tq, IntegrateSegmentSampled(right, 0.5 * L, tf, L / 64));
      EXPECT_NEAR(q[0], sw.RGB[0], 1e-13);
      EXPECT_NEAR(Tq, sw.Transmittance, 1e-13);
    }
  }
  // Composite arithmetic, pinned.
  double rgba[4] = { 0.1, 0.2, 0.3, 0.5 }, T = 0.5;
  Composite(rgba, T, SegmentResult{ { 0.2, 0.4, 0.6 }, 0.25, 1, 0 });
  EXPECT_DOUBLE_EQ(rgba[0], 0.2);
  EXPECT_DOUBLE_EQ(rgba[1], 0.4);
  EXPECT_DOUBLE_EQ(rgba[2], 0.6);
  EXPECT_DOUBLE_EQ(T, 0.125);
  EXPECT_DOUBLE_EQ(rgba[3], 0.875);
}

TEST(Integrate, ManyBreakpointsFallback)
{
  // 300 opacity nodes (a sawtooth): more crossings than the fixed split buffer,
  // so the segment is halved internally. Must still match fine sampling.
  TransferFunction tf;
  for (int k = 0; k < 300; ++k)
  {
    tf.OpacityX.push_back(k / 299.0);
    tf.Opacity.push_back(k % 2 ? 0.3 : 0.05);
  }
  tf.ColorX = { 0.0, 1.0 };
  tf.R = { 1, 0 };
  tf.G = { 0, 1 };
  tf.B = { 0.5, 0.5 };
  tf.UnitDistance = 0.5;
  ASSERT_TRUE(tf.Finalize());
  const BernsteinPoly f = FromQuadratic(0.0, 1.2, 0.9);
  const SegmentResult ex = IntegrateSegmentExact(f, 1.0, tf, 1e-10);
  const SegmentResult sm = IntegrateSegmentSampled(f, 1.0, tf, 1e-6);
  EXPECT_LE(MaxDiff(ex, sm), 1e-7);
  EXPECT_GT(ex.Pieces, kMaxPolyDegree * 16);
  // A TF that was never finalized is finalized into a copy: same answer.
  TransferFunction raw = tf;
  raw.Finalized = false;
  EXPECT_LE(MaxDiff(IntegrateSegmentExact(f, 1.0, raw, 1e-10), ex), 1e-15);
}

// The cost quoted in IntegrateSegmentExact's documentation (three narrow
// peaks, quadratic f: ~40 evaluations at tol 1e-6, ~70 at 1e-10), on 4000
// seeded fields; counts, not times (timings belong in the benchmark). The
// pieces come from the transfer function's crossings alone, so they do not
// depend on tol; and each tolerance's results agree with 1e-10's within it.
TEST(Integrate, EvaluationCountsMatchTheDocumentedCost)
{
  const TransferFunction tf = ThreePeakTF(0.05);
  std::mt19937_64 rng(10);
  std::vector<BernsteinPoly> fields;
  for (int i = 0; i < 4000; ++i)
  {
    fields.push_back(RandomPoly(rng, 2, 0.0, 0.8));
  }
  const double tols[3] = { 1e-4, 1e-6, 1e-10 };
  double meanEvals[3], meanPieces[3];
  std::vector<SegmentResult> results[3];
  for (int k = 0; k < 3; ++k)
  {
    long evals = 0, pieces = 0;
    for (const BernsteinPoly& f : fields)
    {
      results[k].push_back(IntegrateSegmentExact(f, 0.3, tf, tols[k]));
      evals += results[k].back().Evaluations;
      pieces += results[k].back().Pieces;
    }
    meanEvals[k] = static_cast<double>(evals) / fields.size();
    meanPieces[k] = static_cast<double>(pieces) / fields.size();
    std::printf("[ info ] tol %g: %.1f evaluations, %.2f pieces per segment\n", tols[k],
      meanEvals[k], meanPieces[k]);
  }
  EXPECT_GE(meanEvals[1], 35.0);
  EXPECT_LE(meanEvals[1], 50.0);
  EXPECT_GE(meanEvals[2], 60.0);
  EXPECT_LE(meanEvals[2], 80.0);
  EXPECT_LE(meanEvals[0], meanEvals[1]);
  EXPECT_EQ(meanPieces[0], meanPieces[2]);
  EXPECT_EQ(meanPieces[1], meanPieces[2]);
  for (int k = 0; k < 2; ++k)
  {
    double worst = 0;
    for (size_t i = 0; i < fields.size(); ++i)
    {
      const SegmentResult& a = results[k][i];
      const SegmentResult& r = results[2][i];
      worst = std::max(worst, std::fabs(a.Transmittance - r.Transmittance));
      for (int c = 0; c < 3; ++c)
      {
        worst = std::max(worst, std::fabs(a.RGB[c] - r.RGB[c]));
      }
    }
    EXPECT_LE(worst, tols[k]) << "tol " << tols[k];
    std::printf("[ info ] tol %g: largest difference to tol 1e-10 %.3g\n", tols[k], worst);
  }
}

// Near-constant fields (solver noise): f = base + k_i ulp-scale offsets, with
// the transfer functions that hung, whose nodes sit at the field's round-off
// level (the renderer's default, a gray ramp over the field's range with
// opacity 0 -> 1, and a ramp 0 -> 0.9 with constant colour). The evaluated
// field, and so sigma, is noise between quadrature nodes, which no halving
// resolves: the old adaptive loop ran to ~1e7 evaluations per segment.
// Asserted: the documented bound on evaluations per piece, and the result.
// - base 1e5, d 1e-11: the field varies by less than its evaluation
//   round-off (RoundOffOf), so it is constant to round-off: the closed form of
//   its mean value over the chord, A = 1 - (1 - a)^(L / u), RGB = c A, to
//   1e-15 (the same operations up to the order of the mean's sum). This is
//   not the integral without the cancellation (below): the data do not
//   resolve the field at this transfer function's scale.
// - base 1, d 1e-15 (40 ulps of range): resolved to its evaluation round-off
//   dx (6 to 10 ulps at degree 2 to 4), integrated to it: within 1e-2 of the
//   same integral without the cancellation (the field base + g as g, the
//   nodes shifted by base; to 1e-12). Measured worst 5.5e-3 (degree 4, tol
//   1e-4): the opacity is uncertain by dx / range ~ 0.25 at each node, which
//   the quadrature averages; the seeded test below brackets it properly.
TEST(Integrate, NearConstantFieldBoundedAndClosedForm)
{
  const int cap5 = 5 * (1 + 2 * (detail::kExactMaxBisections + detail::kExactMaxDepth + 2));
  for (double base : { 1e5, 1.0 })
  {
    const double d = base == 1 ? 1e-15 : 1e-11;
    const double lo = base, hi = base + 9 * d;
    for (int gray = 0; gray < 2; ++gray)
    {
      auto makeTF = [&](double b)
      {
        return gray ? SimpleTF({ lo - b, hi - b }, { 0.0, 1.0 }, 0.1, { lo - b, hi - b },
                        { 0.0, 1.0 }, { 0.0, 1.0 }, { 0.0, 1.0 })
                    : SimpleTF({ lo - b, hi - b }, { 0.0, 0.9 }, 0.3, { lo - b }, { 0.8 },
                        { 0.4 }, { 0.1 });
      };
      const TransferFunction tf = makeTF(0), shifted = makeTF(base);
      for (int degree : { 2, 4 })
      {
        const double k[5] = { 2, 7, 4, 8, 3 };
        BernsteinPoly f, g;
        f.Degree = g.Degree = degree;
        for (int i = 0; i <= degree; ++i)
        {
          f.C[i] = base + k[i] * d;
          g.C[i] = f.C[i] - base; // exact
        }
        for (double tol : { 1e-4, 1e-9 })
        {
          const SegmentResult r = IntegrateSegmentExact(f, 1.0, tf, tol);
          const SegmentResult ref = IntegrateSegmentExact(g, 1.0, shifted, 1e-12);
          ASSERT_TRUE(AllFinite(r));
          EXPECT_LE(r.Evaluations, tol >= 1e-7 ? cap5 : cap5 / 5 * 8);
          double cmin, cmax;
          CoefficientBounds(f, cmin, cmax);
          if (cmax - cmin <= detail::RoundOffOf(f))
          {
            double mean = 0;
            for (int i = 0; i <= degree; ++i)
            {
              mean += f.C[i];
            }
            mean /= degree + 1;
            const double a = tf.OpacityAt(mean);
            const double T = std::pow(1 - a, 1.0 / tf.UnitDistance);
            double c[3];
            tf.ColorAt(mean, c);
            EXPECT_NEAR(r.Transmittance, T, 1e-15);
            for (int q = 0; q < 3; ++q)
            {
              EXPECT_NEAR(r.RGB[q], c[q] * (1 - T), 1e-15);
            }
            EXPECT_EQ(r.Pieces, 1);
          }
          else
          {
            EXPECT_EQ(base, 1.0);
            EXPECT_LE(MaxDiff(r, ref), 1e-2) << "degree " << degree << " tol " << tol;
          }
          std::printf("[ info ] near-constant %g + %g k, %s, degree %d, tol %g: T %.9g R %.9g, "
                      "%d evaluations; without cancellation T %.9g R %.9g\n",
            base, d, gray ? "gray ramp" : "ramp", degree, tol, r.Transmittance, r.RGB[0],
            r.Evaluations, ref.Transmittance, ref.RGB[0]);
        }
      }
    }
  }
  // Pinned: 1e5 + (2, 7, 4) 1e-11 with the gray ramp (unit 0.1): the mean is
  // the nodes' midpoint to the ulp, a = 1/2, T = 2^-10, R = (1 - 2^-10) / 2.
  const TransferFunction tf = SimpleTF({ 1e5, 1e5 + 9e-11 }, { 0.0, 1.0 }, 0.1,
    { 1e5, 1e5 + 9e-11 }, { 0.0, 1.0 }, { 0.0, 1.0 }, { 0.0, 1.0 });
  const SegmentResult r =
    IntegrateSegmentExact(FromQuadratic(1e5 + 2e-11, 1e5 + 7e-11, 1e5 + 4e-11), 1.0, tf, 1e-4);
  EXPECT_EQ(r.Transmittance, 0.0009765625);
  EXPECT_EQ(r.RGB[0], 0.49951171875);
  EXPECT_EQ(r.Evaluations, 5 + 10 * detail::kExactQuietBisections);
}

// Seeded: near-constant fields of random degree 1..6 and base 1e-3..1e8, the
// offsets 0..64 ulps, the gray ramp over the coefficients' range. Bounded
// evaluations, finite, and A (opacity increases with the field) within the
// results of the cancellation-free problem with the field shifted by
// -+ 4 dx (dx = RoundOffOf: the integrator's result is that of some field
// within its round-off) widened by tol + the noise allowance measured above.
TEST(Integrate, NearConstantFieldsSeeded)
{
  std::mt19937_64 rng(17);
  int constant = 0;
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial)
  {
    const double base = std::pow(10.0, Uniform(rng, -3, 8));
    const double ulp = std::nextafter(base, HUGE_VAL) - base;
    BernsteinPoly f, g;
    f.Degree = g.Degree = 1 + static_cast<int>(rng() % 6);
    for (int i = 0; i <= f.Degree; ++i)
    {
      f.C[i] = base + ulp * static_cast<double>(rng() % 65);
      g.C[i] = f.C[i] - base;
    }
    double lo, hi;
    CoefficientBounds(f, lo, hi);
    if (!(hi > lo))
    {
      continue;
    }
    const double unit = Uniform(rng, 0.05, 2);
    auto makeTF = [&](double b)
    {
      return SimpleTF({ lo - b, hi - b }, { 0.0, 1.0 }, unit, { lo - b, hi - b }, { 0.0, 1.0 },
        { 0.0, 1.0 }, { 0.0, 1.0 });
    };
    const TransferFunction tf = makeTF(0), shifted = makeTF(base);
    const double tol = trial % 2 ? 1e-4 : 1e-9;
    const SegmentResult r = IntegrateSegmentExact(f, 1.0, tf, tol);
    ASSERT_TRUE(AllFinite(r));
    const int m = tol >= 1e-7 ? 5 : 8;
    EXPECT_LE(r.Evaluations, m * (1 + 2 * (detail::kExactMaxBisections + detail::kExactMaxDepth + 2)));
    constant += hi - lo <= detail::RoundOffOf(f);
    const double dx = 4 * detail::RoundOffOf(f);
    BernsteinPoly gl = g, gh = g;
    for (int i = 0; i <= g.Degree; ++i)
    {
      gl.C[i] -= dx;
      gh.C[i] += dx;
    }
    const double aLo = 1 - IntegrateSegmentExact(gl, 1.0, shifted, 1e-12).Transmittance;
    const double aHi = 1 - IntegrateSegmentExact(gh, 1.0, shifted, 1e-12).Transmittance;
    const double A = 1 - r.Transmittance;
    worst = std::max({ worst, aLo - A, A - aHi });
    EXPECT_GE(A, aLo - 5e-3) << "trial " << trial;
    EXPECT_LE(A, aHi + 5e-3) << "trial " << trial;
  }
  std::printf("[ info ] near-constant seeded: %d constant to round-off, worst excess %.3g\n",
    constant, worst);
  EXPECT_GT(constant, 10);
}

// Stiff extinction: u = 1e-6 L down to 1e-12 L, so sigma L ~ 1e5 .. 1e11.
// The ray is opaque within ~u of where a > 0 and C tends to the colour there.
// (1) f = 0.2 -> 0.6 linear, a = f, c = (f, 1 - f, 0.5): with sigma ~
// sigma0 = -ln(0.8) / u at the front, the light comes from a mean depth of
// 1 / sigma0: R = 0.2 + 0.4 u / ln 1.25 + O(u^2) (second order: the slope of
// sigma, 45 u^2 here), G = 0.8 - the same, B = 0.5 (1 - T) exactly, T = 0
// (underflow: tau ~ 1e5 and more). Tolerance tol + 50 u^2.
// (2) f = -0.1 -> 0.6 (a > 0 from t = 1/7): sigma ~ f / u, tau = f^2 / (1.4 u),
// R = E[f] = Gamma(3/2) sqrt(1.4 u) (1 + O(sqrt u)): within 2 sqrt(u) of it,
// relatively, + tol. The old integrator gave C = 0 (black) for all of these.
TEST(Integrate, StiffExtinctionTendsToTheFrontColour)
{
  for (double u : { 1e-6, 1e-8, 1e-10, 1e-12 })
  {
    const TransferFunction tf = SimpleTF(
      { 0.0, 1.0 }, { 0.0, 1.0 }, u, { 0.0, 1.0 }, { 0.0, 1.0 }, { 1.0, 0.0 }, { 0.5, 0.5 });
    for (double tol : { 1e-4, 1e-10 })
    {
      const SegmentResult r = IntegrateSegmentExact(FromQuadratic(0.2, 0.4, 0.6), 1.0, tf, tol);
      const double shift = 0.4 * u / std::log(1.25);
      EXPECT_NEAR(r.RGB[0], 0.2 + shift, tol + 50 * u * u) << "u " << u << " tol " << tol;
      EXPECT_NEAR(r.RGB[1], 0.8 - shift, tol + 50 * u * u) << "u " << u << " tol " << tol;
      EXPECT_NEAR(r.RGB[2], 0.5, tol);
      EXPECT_LE(r.Transmittance, 1e-3 * tol);
      EXPECT_LE(r.Evaluations, 1000);
      const SegmentResult z = IntegrateSegmentExact(FromQuadratic(-0.1, 0.25, 0.6), 1.0, tf, tol);
      const double lead = 0.886226925452758 * std::sqrt(1.4 * u);
      EXPECT_NEAR(z.RGB[0], lead, 2 * std::sqrt(u) * lead + tol) << "u " << u << " tol " << tol;
      EXPECT_NEAR(z.RGB[1], 1 - lead, 2 * std::sqrt(u) * lead + tol) << "u " << u;
      EXPECT_LE(z.Transmittance, 1e-3 * tol);
      EXPECT_LE(z.Evaluations, 1000);
      std::printf("[ info ] stiff u %g tol %g: R %.12g (limit %.12g), %d evaluations; from a = 0: "
                  "R %.6g (limit %.6g), %d evaluations\n",
        u, tol, r.RGB[0], 0.2 + shift, r.Evaluations, z.RGB[0], lead, z.Evaluations);
    }
  }
  // Pinned, u = 1e-6 at tol 1e-10.
  const TransferFunction tf = SimpleTF(
    { 0.0, 1.0 }, { 0.0, 1.0 }, 1e-6, { 0.0, 1.0 }, { 0.0, 1.0 }, { 1.0, 0.0 }, { 0.5, 0.5 });
  const SegmentResult r = IntegrateSegmentExact(FromQuadratic(0.2, 0.4, 0.6), 1.0, tf, 1e-10);
  EXPECT_NEAR(r.RGB[0], 0.2000017925, 1e-10);
}

} // namespace
