// SPDX-License-Identifier: BSD-3-Clause
// cq::ExtentOf (cqFieldExtrema.h), what the intensity projections read from a
// segment's field polynomial: its minimum, maximum and mean over [0, 1].
// Pinned polynomials with literal Bernstein coefficients against closed forms
// (from their monomial forms, worked out by hand), and seeded polynomials of
// every degree against a reference that shares nothing with the kernel: the
// Bernstein sum evaluated in long double at 10^5 points, each local extremum
// among them refined by golden-section search, and the mean by 20-point
// Gauss-Legendre quadrature (exact up to degree 39).
#include "cqBernstein.h"
#include "cqFieldExtrema.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <random>
#include <vector>

namespace
{
using cq::BernsteinPoly;
using cq::ExtentOf;
using cq::PolyExtent;

constexpr double kEps = 2.220446049250313e-16; // DBL_EPSILON

BernsteinPoly Poly(std::initializer_list<double> c)
{
  BernsteinPoly p;
  p.Degree = static_cast<int>(c.size()) - 1;
  std::copy(c.begin(), c.end(), p.C);
  return p;
}

double MaxAbs(const BernsteinPoly& p)
{
  double m = 0;
  for (int i = 0; i <= p.Degree; ++i)
  {
    m = std::max(m, std::fabs(p.C[i]));
  }
  return m;
}

/// The error ExtentOf may make on p: the kernel's evaluation at a critical
/// point is backward stable (error <= ~2n eps sum |C_i| B_i(t) <= 2n eps
/// max |C|), a critical point found to round-off moves a smooth extremum's
/// value by O(eps^2), and the coefficient mean is a sum of n + 1 terms.
/// 4 (n + 1) eps max |C| covers these twice over.
double Tolerance(const BernsteinPoly& p)
{
  return 4.0 * (p.Degree + 1) * kEps * std::max(MaxAbs(p), 1e-300);
}

//------------------------------------------------------------------------------
// The independent reference
//------------------------------------------------------------------------------

/// sum_i C_i binom(n, i) t^i (1 - t)^(n - i) in long double, term by term.
long double BernsteinSum(const BernsteinPoly& p, long double t)
{
  const int n = p.Degree;
  long double tp[cq::kMaxPolyDegree + 1], sp[cq::kMaxPolyDegree + 1];
  tp[0] = sp[0] = 1;
  for (int i = 1; i <= n; ++i)
  {
    tp[i] = tp[i - 1] * t;
    sp[i] = sp[i - 1] * (1 - t);
  }
  long double sum = 0, binom = 1;
  for (int i = 0; i <= n; ++i)
  {
    sum += p.C[i] * binom * tp[i] * sp[n - i];
    binom = binom * (n - i) / (i + 1);
  }
  return sum;
}

/// Golden-section search for a maximum of sign * p on [a, b] (p unimodal
/// there), to the long double round-off of t.
long double GoldenExtreme(const BernsteinPoly& p, long double a, long double b, int sign)
{
  const long double g = 0.6180339887498948482045868343656381L;
  long double x1 = b - g * (b - a), x2 = a + g * (b - a);
  long double f1 = sign * BernsteinSum(p, x1), f2 = sign * BernsteinSum(p, x2);
  for (int it = 0; it < 200 && b - a > 1e-18L; ++it)
  {
    if (f1 < f2)
    {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + g * (b - a);
      f2 = sign * BernsteinSum(p, x2);
    }
    else
    {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - g * (b - a);
      f1 = sign * BernsteinSum(p, x1);
    }
  }
  return std::max(f1, f2) * sign;
}

struct DenseExtent
{
  long double Min, Max, Mean;
  long double SampledMin, SampledMax; ///< the best of the 10^5 samples alone
};

/// Min and max over kSamples equally spaced points (ends included), every
/// sample not beaten by its neighbours refined by golden-section search on
/// the two sample spacings around it; the mean by Gauss-Legendre.
DenseExtent Dense(
  const BernsteinPoly& p, const std::vector<long double>& glX, const std::vector<long double>& glW)
{
  constexpr int kSamples = 100000;
  std::vector<long double> v(kSamples);
  for (int k = 0; k < kSamples; ++k)
  {
    v[k] = BernsteinSum(p, static_cast<long double>(k) / (kSamples - 1));
  }
  DenseExtent r;
  r.SampledMin = *std::min_element(v.begin(), v.end());
  r.SampledMax = *std::max_element(v.begin(), v.end());
  r.Min = r.SampledMin;
  r.Max = r.SampledMax;
  const long double h = 1.0L / (kSamples - 1);
  for (int k = 1; k + 1 < kSamples; ++k)
  {
    if (v[k] >= v[k - 1] && v[k] >= v[k + 1] && !(v[k] == v[k - 1]))
    {
      r.Max = std::max(r.Max, GoldenExtreme(p, (k - 1) * h, (k + 1) * h, +1));
    }
    if (v[k] <= v[k - 1] && v[k] <= v[k + 1] && !(v[k] == v[k - 1]))
    {
      r.Min = std::min(r.Min, GoldenExtreme(p, (k - 1) * h, (k + 1) * h, -1));
    }
  }
  long double mean = 0;
  for (size_t k = 0; k < glX.size(); ++k)
  {
    mean += glW[k] * BernsteinSum(p, 0.5L * (glX[k] + 1));
  }
  r.Mean = 0.5L * mean;
  return r;
}

/// Gauss-Legendre nodes and weights on [-1, 1]: Newton on P_n from the
/// Chebyshev guesses, in long double.
void GaussLegendre(int n, std::vector<long double>& x, std::vector<long double>& w)
{
  x.resize(n);
  w.resize(n);
  const long double pi = 3.14159265358979323846264338327950288L;
  for (int i = 0; i < n; ++i)
  {
    long double z = std::cos(pi * (i + 0.75L) / (n + 0.5L)), dp = 0;
    for (int it = 0; it < 100; ++it)
    {
      long double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k)
      {
        const long double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const long double dz = p1 / dp;
      z -= dz;
      if (std::fabs(dz) < 1e-19L)
      {
        break;
      }
    }
    x[i] = z;
    w[i] = 2 / ((1 - z * z) * dp * dp);
  }
}

//------------------------------------------------------------------------------
// Pinned polynomials, closed forms
//------------------------------------------------------------------------------

struct Pinned
{
  const char* Name;
  BernsteinPoly P;
  double Min, Max, Mean;
};

std::vector<Pinned> PinnedCases()
{
  const double r3 = std::sqrt(3.0);
  // (2t - 1)^16 = ((1 - t)(-1) + t)^16: C_i = (-1)^(16 - i).
  BernsteinPoly alt = Poly({ 1 });
  BernsteinPoly bump = Poly({ 0 });
  alt.Degree = bump.Degree = 16;
  for (int i = 0; i <= 16; ++i)
  {
    alt.C[i] = (16 - i) % 2 == 0 ? 1 : -1;
    bump.C[i] = 1 - alt.C[i]; // 1 - (2t - 1)^16
  }
  return {
    // Degree 0 and 1: the end values.
    { "degree 0", Poly({ 2.5 }), 2.5, 2.5, 2.5 },
    { "degree 1", Poly({ 3, -1 }), -1, 3, 1 },
    // 2t(1 - t): max 1/2 at t = 1/2, mean 1/3.
    { "degree 2, interior max", Poly({ 0, 1, 0 }), 0, 0.5, 1.0 / 3 },
    // (2t - 1)^2: min 0 at t = 1/2, mean 1/3.
    { "degree 2, interior min", Poly({ 1, -1, 1 }), 0, 1, 1.0 / 3 },
    // t^2: the extremum at an end, with p'(0) = 0.
    { "degree 2, flat end", Poly({ 0, 0, 1 }), 0, 1, 1.0 / 3 },
    // 3.6 t - 4.5 t^2 + 1.9 t^3: a hull beyond the end values (1.2 > 1), yet
    // p' = 3 (1.2 - 3t + 1.9t^2) has no real root: monotone. Mean 1.8 - 1.5 + 0.475.
    { "degree 3, monotone, hull beyond the ends", Poly({ 0, 1.2, 0.9, 1 }), 0, 1, 0.775 },
    // t (t - 1/2)(t - 1): extrema +-sqrt(3)/36 at t = 1/2 -+ sqrt(3)/6, mean 0.
    { "degree 3, interior max and min", Poly({ 0, 1.0 / 6, -1.0 / 6, 0 }), -r3 / 36, r3 / 36, 0 },
    // The same at 1e-200 and 1e200 (fields from 1e-300 to the largest double
    // are valid input): p' is a quadratic whose square under- or overflows.
    { "degree 3, interior extrema at 1e-200", Poly({ 0, 1e-200 / 6, -1e-200 / 6, 0 }),
      -1e-200 * r3 / 36, 1e-200 * r3 / 36, 0 },
    { "degree 3, interior extrema at 1e200", Poly({ 0, 1e200 / 6, -1e200 / 6, 0 }),
      -1e200 * r3 / 36, 1e200 * r3 / 36, 0 },
    // 4 constant coefficients: exactly that constant.
    { "degree 4, constant", Poly({ 0.7, 0.7, 0.7, 0.7, 0.7 }), 0.7, 0.7, 0.7 },
    // t^2 (1 - t)^3 = B_2^5 / 10: max (2/5)^2 (3/5)^3 at t = 2/5, mean B(3, 4) = 1/60.
    { "degree 5, skewed interior max", Poly({ 0, 0, 0.1, 0, 0, 0 }), 0, 0.16 * 0.216, 1.0 / 60 },
    // t^9: monotone, mean 1/10.
    { "degree 9, monotone", Poly({ 0, 0, 0, 0, 0, 0, 0, 0, 0, 1 }), 0, 1, 0.1 },
    // (2t - 1)^16: min 0 at t = 1/2 where p' has a 15-fold root; mean 1/17.
    { "degree 16, 15-fold critical point", alt, 0, 1, 1.0 / 17 },
    // 1 - (2t - 1)^16: max 1 at t = 1/2, mean 16/17.
    { "degree 16, flat interior max", bump, 0, 1, 16.0 / 17 },
    // 1 - 1e-12 (t - 0.3)^2: the interior max 1 is only 9e-14 above p(0).
    { "degree 2, max 9e-14 above the end", Poly({ 1 - 9e-14, 1 + 2.1e-13, 1 - 4.9e-13 }),
      1 - 4.9e-13, 1, 1 - 1e-12 * (1.0 / 3 - 0.3 + 0.09) },
  };
}

TEST(FieldExtrema, PinnedClosedForms)
{
  for (const Pinned& c : PinnedCases())
  {
    const PolyExtent e = ExtentOf(c.P);
    // Literal coefficients round to double: the closed forms hold to their
    // round-off, within Tolerance (a few ulps of the largest coefficient).
    const double tol = Tolerance(c.P);
    EXPECT_NEAR(e.Min, c.Min, tol) << c.Name;
    EXPECT_NEAR(e.Max, c.Max, tol) << c.Name;
    EXPECT_NEAR(e.Mean, c.Mean, tol) << c.Name;
    EXPECT_LE(e.Min, e.Mean) << c.Name;
    EXPECT_LE(e.Mean, e.Max) << c.Name;
  }
}

TEST(FieldExtrema, ConstantAndEndValuesAreExact)
{
  // No arithmetic can be needed: a constant gives itself, and a polynomial
  // whose coefficients stay within its end values has those as min and max,
  // bit for bit (p(0) = C_0, p(1) = C_n).
  for (int n = 0; n <= cq::kMaxPolyDegree; ++n)
  {
    BernsteinPoly p;
    p.Degree = n;
    std::fill(p.C, p.C + n + 1, -0.3);
    const PolyExtent e = ExtentOf(p);
    EXPECT_EQ(e.Min, -0.3) << n;
    EXPECT_EQ(e.Max, -0.3) << n;
    EXPECT_NEAR(e.Mean, -0.3, Tolerance(p)) << n;
    for (int i = 0; i <= n; ++i)
    {
      p.C[i] = 1.5 + 0.25 * i * i; // increasing coefficients: p increases
    }
    const PolyExtent m = ExtentOf(p);
    EXPECT_EQ(m.Min, p.C[0]) << n;
    EXPECT_EQ(m.Max, p.C[n]) << n;
  }
}

//------------------------------------------------------------------------------
// Seeded polynomials against the dense reference
//------------------------------------------------------------------------------

enum class Kind
{
  Uniform,   ///< coefficients uniform in [-1, 1]
  Wave,      ///< coefficients sampled from a random sinusoid: interior extrema
  Offset,    ///< 1e6 + 1e-3 x a wave: features at 1e-9 of the magnitude
  NearFlat,  ///< the end values inside, one inner coefficient a few ulps beyond
  TinyScale, ///< a wave times 1e-200 (fields from 1e-300 are valid input)
  HugeScale, ///< a wave times 1e200 (fields up to the largest double are)
};

BernsteinPoly RandomPoly(std::mt19937_64& rng, Kind kind, int n)
{
  std::uniform_real_distribution<double> u(-1, 1);
  BernsteinPoly p;
  p.Degree = n;
  const double freq = 1 + 12 * (0.5 + 0.5 * u(rng)), phase = 3.2 * u(rng);
  for (int i = 0; i <= n; ++i)
  {
    const double t = n > 0 ? static_cast<double>(i) / n : 0.5;
    const double wave = std::sin(freq * t + phase) + 0.2 * u(rng);
    switch (kind)
    {
      case Kind::Uniform:
        p.C[i] = u(rng);
        break;
      case Kind::Wave:
        p.C[i] = wave;
        break;
      case Kind::Offset:
        p.C[i] = 1e6 + 1e-3 * wave;
        break;
      case Kind::NearFlat:
        p.C[i] = 0.5 + 0.25 * u(rng);
        break;
      case Kind::TinyScale:
        p.C[i] = 1e-200 * wave;
        break;
      case Kind::HugeScale:
        p.C[i] = 1e200 * wave;
        break;
    }
  }
  if (kind == Kind::NearFlat && n >= 2)
  {
    p.C[0] = 0.25;
    p.C[n] = 0.75;
    const int k = 1 + static_cast<int>((n - 1) * (0.5 + 0.5 * u(rng)) * 0.999);
    p.C[k] = 0.75 + 8 * kEps * (1 + 0.5 * u(rng)); // just above the larger end
  }
  return p;
}

TEST(FieldExtrema, SeededAgainstDenseEvaluation)
{
  std::vector<long double> glX, glW;
  GaussLegendre(20, glX, glW);
  std::mt19937_64 rng(20250601u);
  const Kind kinds[] = { Kind::Uniform, Kind::Wave, Kind::Offset, Kind::NearFlat, Kind::TinyScale,
    Kind::HugeScale };
  const char* names[] = { "uniform", "wave", "offset", "near-flat", "tiny scale", "huge scale" };
  int cases = 0, interior = 0;
  for (int k = 0; k < 6; ++k)
  {
    double worst[3] = { 0, 0, 0 }; // min, max, mean error / Tolerance
    for (int n = 0; n <= cq::kMaxPolyDegree; ++n)
    {
      for (int rep = 0; rep < 3; ++rep)
      {
        const BernsteinPoly p = RandomPoly(rng, kinds[k], n);
        const PolyExtent e = ExtentOf(p);
        const DenseExtent d = Dense(p, glX, glW);
        const double tol = Tolerance(p);
        const double err[3] = { std::fabs(e.Min - static_cast<double>(d.Min)),
          std::fabs(e.Max - static_cast<double>(d.Max)),
          std::fabs(e.Mean - static_cast<double>(d.Mean)) };
        for (int q = 0; q < 3; ++q)
        {
          worst[q] = std::max(worst[q], err[q] / tol);
        }
        ++cases;
        interior += d.Max > std::max(p.C[0], p.C[n]) || d.Min < std::min(p.C[0], p.C[n]);
        EXPECT_LE(err[0], tol) << names[k] << " degree " << n << " rep " << rep << ": min " << e.Min
                               << " vs " << static_cast<double>(d.Min);
        EXPECT_LE(err[1], tol) << names[k] << " degree " << n << " rep " << rep << ": max " << e.Max
                               << " vs " << static_cast<double>(d.Max);
        EXPECT_LE(err[2], tol) << names[k] << " degree " << n << " rep " << rep << ": mean "
                               << e.Mean << " vs " << static_cast<double>(d.Mean);
        // The samples alone bound the extrema from inside: ExtentOf may not
        // report less than a value p takes (up to its evaluation error).
        EXPECT_GE(e.Max, static_cast<double>(d.SampledMax) - tol) << names[k] << " degree " << n;
        EXPECT_LE(e.Min, static_cast<double>(d.SampledMin) + tol) << names[k] << " degree " << n;
      }
    }
    std::printf("[ extrema, %s ] worst error / tolerance: min %.3g, max %.3g, mean %.3g\n",
      names[k], worst[0], worst[1], worst[2]);
  }
  std::printf("[ extrema ] %d polynomials, %d with an extremum inside (0, 1)\n", cases, interior);
  // The seeds must exercise the critical-point search, not only the ends.
  EXPECT_GT(interior, cases / 2);
}

} // namespace
