// SPDX-License-Identifier: BSD-3-Clause
// cqFieldSeries.h: the field along a segment from the Taylor series of the
// segment's parameter-space curve, checked against the exact field (Newton
// inversion to round-off, followed along the chord, and EvalScalar): closed
// form on straight elements, the error bound on seeded curved elements and
// chords (mild to near-inverted), exact end values, PolishParam, the
// Transparent early exit against a peaked opacity, and pinned literals.
#include "cqBasis.h"
#include "cqBernstein.h"
#include "cqFieldSeries.h"
#include "cqInvert.h"
#include "cqTestTransferFunction.h"
#include "cqTypes.h"
#include "cqValidity.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace
{
using namespace cq;

struct Element
{
  BezierTet B;
  LocalTet L;
  double C[10];
  double Scale; ///< max - min of the field's Bezier coefficients (bounds its range)
};

double Uniform(std::mt19937_64& rng, double lo, double hi)
{
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Vec3 InBall(std::mt19937_64& rng)
{
  for (;;)
  {
    const Vec3 v(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    if (Dot(v, v) <= 1)
    {
      return v;
    }
  }
}

void FinishField(Element& e)
{
  const auto mm = std::minmax_element(e.C, e.C + 10);
  e.Scale = *mm.second - *mm.first;
  e.L = MakeLocalTet(e.B);
}

/// The unit tetrahedron with its corners jittered by up to 0.15 and every
/// edge node moved by up to `perturb` x its edge length; a random nodal field
/// in [0, 1]. Only elements proven valid (det J > 0 throughout) are kept.
Element RandomCurved(std::mt19937_64& rng, double perturb)
{
  const Vec3 ref[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  for (;;)
  {
    Vec3 nodal[10];
    for (int k = 0; k < 4; ++k)
    {
      nodal[k] = ref[k] + 0.15 * InBall(rng);
    }
    for (int e = 0; e < 6; ++e)
    {
      const Vec3& a = nodal[kTetEdge[e][0]];
      const Vec3& b = nodal[kTetEdge[e][1]];
      nodal[4 + e] = 0.5 * (a + b) + (perturb * Norm(b - a)) * InBall(rng);
    }
    Element el;
    el.B = LagrangeToBezier(nodal);
    if (!CheckValidity(el.B).Valid)
    {
      continue;
    }
    double f[10];
    for (double& v : f)
    {
      v = Uniform(rng, 0, 1);
    }
    LagrangeToBezierField(f, 1, el.C);
    FinishField(el);
    return el;
  }
}

/// Newton from the previous point's parameters (continuation): converged to
/// round-off, inside or not. False if Invert fails.
bool Follow(const Element& e, const Vec3& x, Vec3& uvw)
{
  const InverseResult r = Invert(e.B, x, &uvw);
  if (r.Status == InverseStatus::Failed)
  {
    return false;
  }
  uvw = r.Uvw;
  return true;
}

/// A chord through the element: from an interior point, along a random
/// direction both ways to the first point where a barycentric weight reaches
/// 0 (steps of 1/64 of the element's size, then bisection to 2^-60), so the
/// segment lies in the element. Its end parameters are exact (to round-off)
/// and also given rounded to float, as face hits store them.
struct Chord
{
  Vec3 X0, D;
  Vec3 Uvw0, Uvw1;   ///< exact
  Vec3 Uvw0f, Uvw1f; ///< float-rounded
};

bool ExitAlong(const Element& e, const Vec3& x, Vec3 uvw, const Vec3& d, double& s, Vec3& at)
{
  const double h = ElementSize(e.B) / 64;
  double sIn = 0;
  Vec3 uIn = uvw;
  for (int k = 1; k <= 1024; ++k)
  {
    Vec3 u = uIn;
    if (!Follow(e, x + (k * h) * d, u))
    {
      return false;
    }
    if (MinWeight(u) < 0)
    {
      double lo = sIn, hi = k * h;
      for (int it = 0; it < 60; ++it)
      {
        const double mid = 0.5 * (lo + hi);
        Vec3 um = uIn;
        if (!Follow(e, x + mid * d, um))
        {
          return false;
        }
        if (MinWeight(um) < 0)
        {
          hi = mid;
        }
        else
        {
          lo = mid;
          uIn = um;
        }
      }
      s = lo;
      at = uIn;
      return true;
    }
    sIn = k * h;
    uIn = u;
  }
  return false;
}

Vec3 ToFloat(const Vec3& v)
{
  return Vec3(static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z));
}

bool RandomChord(std::mt19937_64& rng, const Element& e, Chord& c)
{
  double l[4], sum = 0;
  for (double& w : l)
  {
    w = 0.1 + Uniform(rng, 0, 1);
    sum += w;
  }
  const Vec3 uvw(l[1] / sum, l[2] / sum, l[3] / sum);
  const Vec3 x = EvalPosition(e.B, uvw);
  const Vec3 d = Normalized(InBall(rng));
  double sF, sB;
  Vec3 uF, uB;
  if (!ExitAlong(e, x, uvw, d, sF, uF) || !ExitAlong(e, x, uvw, -d, sB, uB))
  {
    return false;
  }
  c.X0 = x - sB * d;
  c.D = (sF + sB) * d;
  c.Uvw0 = uB;
  c.Uvw1 = uF;
  // Exact to round-off at the end points themselves.
  if (!Follow(e, c.X0, c.Uvw0) || !Follow(e, c.X0 + c.D, c.Uvw1))
  {
    return false;
  }
  c.Uvw0f = ToFloat(c.Uvw0);
  c.Uvw1f = ToFloat(c.Uvw1);
  return sF + sB > 1e-3 * ElementSize(e.B);
}

/// The exact field at t = k / n, k = 0..n, following the chord's curve in
/// parameter space from its entry (n / 4 Newton continuations per 1/4 of t:
/// fine enough that every start is within Newton's basin).
bool ExactAlong(const Element& e, const Chord& c, int n, std::vector<double>& f)
{
  f.assign(static_cast<size_t>(n + 1), 0.0);
  Vec3 uvw = c.Uvw0;
  for (int k = 0; k <= n; ++k)
  {
    if (!Follow(e, c.X0 + (static_cast<double>(k) / n) * c.D, uvw))
    {
      return false;
    }
    f[static_cast<size_t>(k)] = EvalScalar(e.C, uvw);
  }
  return true;
}

double MaxError(const BernsteinPoly& p, const std::vector<double>& f)
{
  const int n = static_cast<int>(f.size()) - 1;
  double err = 0;
  for (int k = 0; k <= n; ++k)
  {
    err = std::max(err, std::fabs(Eval(p, static_cast<double>(k) / n) - f[static_cast<size_t>(k)]));
  }
  return err;
}

//------------------------------------------------------------------------------
// Closed form
//------------------------------------------------------------------------------

// A straight element: the parameter curve is affine (c_k = 0 for k >= 2 up
// to the rounding of the edge midpoints), so the series of a quadratic field
// ends at a_2 and is accepted at the first order with a tail estimate (3).
TEST(FieldSeries, AffineElementGivesTheExactQuadratic)
{
  std::mt19937_64 rng(20240601);
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial)
  {
    Vec3 corners[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
    for (Vec3& p : corners)
    {
      p = 2.0 * (p + 0.2 * InBall(rng)) + Vec3(3, -1, 2);
    }
    Element e;
    e.B = LinearTetToBezier(corners);
    for (double& v : e.C)
    {
      v = Uniform(rng, -1, 1);
    }
    FinishField(e);
    // Entry and exit on two different faces (one weight 0).
    auto facePoint = [&](int face)
    {
      double l[4], sum = 0;
      for (int k = 0; k < 4; ++k)
      {
        l[k] = k == face ? 0.0 : Uniform(rng, 0.05, 1);
        sum += l[k];
      }
      return Vec3(l[1] / sum, l[2] / sum, l[3] / sum);
    };
    const int f0 = trial % 4, f1 = (trial + 1 + trial / 4 % 3) % 4;
    const Vec3 u0 = facePoint(f0), u1 = facePoint(f1);
    const Vec3 x0 = EvalPosition(e.B, u0), x1 = EvalPosition(e.B, u1);
    BernsteinPoly poly;
    poly.Degree = -1;
    const FieldSeriesResult r =
      FieldSeries(e.L, e.C, ToFloat(u0), ToFloat(u1), x0, x1 - x0, 1e-12 * e.Scale, poly);
    ASSERT_TRUE(r.Converged) << "trial " << trial;
    EXPECT_LE(r.Order, 3) << "trial " << trial;
    EXPECT_LE(poly.Degree, 3) << "trial " << trial;
    for (int k = 0; k <= 4; ++k)
    {
      const double t = 0.25 * k;
      const InverseResult inv = InvertAffine(e.B, x0 + t * (x1 - x0));
      ASSERT_NE(inv.Status, InverseStatus::Failed);
      const double exact = EvalScalar(e.C, inv.Uvw);
      const double err = std::fabs(Eval(poly, t) - exact) / e.Scale;
      worst = std::max(worst, err);
      // 1e-14 of the field's scale: a few dozen ulps of the coefficient
      // sums (the series' terms, the power-to-Bernstein conversion and the
      // reference's inversion each round at ~1e-16).
      EXPECT_LE(err, 1e-14) << "trial " << trial << " t " << t;
    }
  }
  std::printf("[ series ] affine: worst relative error %.3g\n", worst);
}

//------------------------------------------------------------------------------
// The error bound on curved elements
//------------------------------------------------------------------------------

struct BoundStats
{
  int Chords = 0, Converged = 0, Refused = 0;
  double WorstRatio = 0; ///< max error / absTol over the converged
};

/// For every accepted series: max |poly - exact| over 65 points <= absTol.
/// Returns the statistics (failures reported at the caller's test).
BoundStats CheckBound(uint64_t seed, double perturb, int elements, int chordsPerElement,
  const std::vector<double>& relTols)
{
  std::mt19937_64 rng(seed);
  BoundStats st;
  std::vector<double> exact;
  for (int el = 0; el < elements; ++el)
  {
    const Element e = RandomCurved(rng, perturb);
    for (int ch = 0; ch < chordsPerElement; ++ch)
    {
      Chord c;
      if (!RandomChord(rng, e, c) || !ExactAlong(e, c, 64, exact))
      {
        continue;
      }
      for (double rel : relTols)
      {
        ++st.Chords;
        const double absTol = rel * e.Scale;
        BernsteinPoly poly;
        poly.Degree = -1;
        const FieldSeriesResult r =
          FieldSeries(e.L, e.C, c.Uvw0f, c.Uvw1f, c.X0, c.D, absTol, poly);
        if (!r.Converged)
        {
          ++st.Refused;
          EXPECT_EQ(poly.Degree, -1) << "a refused series must leave the polynomial untouched";
          continue;
        }
        ++st.Converged;
        const double err = MaxError(poly, exact);
        st.WorstRatio = std::max(st.WorstRatio, err / absTol);
        // absTol itself: the reference is exact to ~1e-15 of the scale, far
        // below the smallest absTol (1e-10 of it), so nothing is added.
        EXPECT_LE(err, absTol) << "seed " << seed << " element " << el << " chord " << ch
                               << " absTol " << absTol << " order " << r.Order << " tail " << r.Tail
                               << " end error " << r.EndError;
      }
    }
  }
  return st;
}

// Edge nodes moved by up to 2, 5 and 10 % of the edge length, element-wide
// chords: every accepted series holds the tolerance. How often the series is
// taken falls with curvature and tolerance (its radius of convergence is a
// few chord lengths at 10 %, where most chords fall back to fits through
// inversions at tight tolerances); at 2 % it must be nearly always
// (measured 94 % over the tolerances; 90 % required).
TEST(FieldSeries, CurvedElementsHoldTheTolerance)
{
  const std::vector<double> tols = { 1e-3, 1e-4, 1e-6, 1e-8, 1e-10 };
  for (double perturb : { 0.02, 0.05, 0.10 })
  {
    const BoundStats st =
      CheckBound(0x5eed0001 + static_cast<uint64_t>(100 * perturb), perturb, 150, 6, tols);
    std::printf(
      "[ series ] %.0f %%: %d chords x tol, %d converged, %d refused, worst err/tol %.3g\n",
      100 * perturb, st.Chords, st.Converged, st.Refused, st.WorstRatio);
    ASSERT_GT(st.Chords, 3000);
    if (perturb == 0.02)
    {
      EXPECT_GE(st.Converged, 0.9 * st.Chords);
    }
    // The acceptance is conservative (measured: the true error is at most
    // ~6 % of absTol), and not vacuous: some error is left.
    EXPECT_GT(st.WorstRatio, 1e-4);
  }
}

// Near inversion (edge nodes moved by up to 45 %, only elements proven
// valid): radii of convergence near or below the chord make the series
// refuse; whatever it accepts must still be right.
TEST(FieldSeries, ExtremeCurvatureRefusesRatherThanErrs)
{
  const std::vector<double> tols = { 1e-3, 1e-6, 1e-10 };
  BoundStats total;
  for (double perturb : { 0.25, 0.35, 0.45 })
  {
    const BoundStats st =
      CheckBound(0x5eed0002 + static_cast<uint64_t>(100 * perturb), perturb, 200, 5, tols);
    std::printf(
      "[ series ] %.0f %%: %d chords x tol, %d converged, %d refused, worst err/tol %.3g\n",
      100 * perturb, st.Chords, st.Converged, st.Refused, st.WorstRatio);
    total.Chords += st.Chords;
    total.Converged += st.Converged;
    total.Refused += st.Refused;
  }
  // Both outcomes occur, so the property above was exercised on both sides.
  EXPECT_GT(total.Refused, 0);
  // Measured 533 accepted of 8900 (the short chords near the faces).
  EXPECT_GT(total.Converged, 200);
}

//------------------------------------------------------------------------------
// End values and PolishParam
//------------------------------------------------------------------------------

TEST(FieldSeries, EndValuesAreTheFieldAtThePolishedEnds)
{
  std::mt19937_64 rng(77);
  int checked = 0;
  for (int el = 0; el < 60; ++el)
  {
    const Element e = RandomCurved(rng, 0.05);
    for (int ch = 0; ch < 4; ++ch)
    {
      Chord c;
      if (!RandomChord(rng, e, c))
      {
        continue;
      }
      BernsteinPoly poly;
      const FieldSeriesResult r = FieldSeries(e.L, e.C, c.Uvw0f, c.Uvw1f, c.X0, c.D, 1e-6, poly);
      if (!r.Converged)
      {
        continue;
      }
      ++checked;
      Vec3 p0 = c.Uvw0f, p1 = c.Uvw1f;
      ASSERT_TRUE(detail::PolishParam(e.L, c.X0, p0));
      ASSERT_TRUE(detail::PolishParam(e.L, c.X0 + c.D, p1));
      // Bit for bit: the end coefficients are these values, and a Bernstein
      // polynomial is exact at its ends.
      EXPECT_EQ(r.F0, EvalScalar(e.C, p0));
      EXPECT_EQ(r.F1, EvalScalar(e.C, p1));
      EXPECT_EQ(poly.C[0], r.F0);
      EXPECT_EQ(poly.C[poly.Degree], r.F1);
      EXPECT_EQ(Eval(poly, 0.0), r.F0);
      EXPECT_EQ(Eval(poly, 1.0), r.F1);
      // Against the exact end parameters: the polished ones are within
      // ~1e-14 (below), and the field's gradient is O(1) in parameters.
      EXPECT_NEAR(r.F0, EvalScalar(e.C, c.Uvw0), 1e-13);
      EXPECT_NEAR(r.F1, EvalScalar(e.C, c.Uvw1), 1e-13);
    }
  }
  EXPECT_GT(checked, 150);
}

TEST(FieldSeries, PolishParamRecoversFloatRoundedParameters)
{
  std::mt19937_64 rng(91);
  double worstFloat = 0, worstPolished = 0;
  for (int el = 0; el < 200; ++el)
  {
    const Element e = RandomCurved(rng, 0.1);
    for (int k = 0; k < 10; ++k)
    {
      double l[4], sum = 0;
      for (double& w : l)
      {
        w = Uniform(rng, 0, 1);
        sum += w;
      }
      Vec3 exact(l[1] / sum, l[2] / sum, l[3] / sum);
      const Vec3 x = EvalPosition(e.B, exact);
      ASSERT_TRUE(Follow(e, x, exact)); // the parameters of x itself, to round-off
      const Vec3 rounded = ToFloat(exact);
      Vec3 p = rounded;
      ASSERT_TRUE(detail::PolishParam(e.L, x, p));
      const double before = Norm(rounded - exact), after = Norm(p - exact);
      worstFloat = std::max(worstFloat, before);
      worstPolished = std::max(worstPolished, after);
      // One Newton step from 6e-8: quadratic convergence leaves
      // ~|H| / |J| x (6e-8)^2 <= 1e-14 for these elements, plus round-off.
      EXPECT_LE(after, 2e-14) << "element " << el << " before " << before;
    }
  }
  std::printf("[ series ] polish: float error %.3g -> %.3g\n", worstFloat, worstPolished);
  EXPECT_GT(worstFloat, 1e-9); // the float rounding was real
  // Not a float-rounded point of the element (a step of 1e-3 or more): refused,
  // the parameters left as they were.
  const Element e = RandomCurved(rng, 0.1);
  const Vec3 exact(0.25, 0.25, 0.25);
  const Vec3 far = exact + Vec3(0.01, -0.01, 0.02);
  Vec3 p = far;
  EXPECT_FALSE(detail::PolishParam(e.L, EvalPosition(e.B, exact), p));
  EXPECT_EQ(p.x, far.x);
  EXPECT_EQ(p.y, far.y);
  EXPECT_EQ(p.z, far.z);
}

// The helpers against their definitions: the second derivatives of the
// quadratic with Bezier coefficients p, by central differences of EvalScalar
// (exact for a quadratic up to round-off), and the bilinear form's symmetry.
TEST(FieldSeries, SecondDerivativesAndBilinear)
{
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 100; ++trial)
  {
    double p[10];
    for (double& v : p)
    {
      v = Uniform(rng, -1, 1);
    }
    double h[6];
    detail::SecondDerivatives(p, h);
    const Vec3 at(0.2, 0.3, 0.1);
    const double s = 0.125; // a power of two: the differences round little
    const Vec3 e[3] = { Vec3(s, 0, 0), Vec3(0, s, 0), Vec3(0, 0, s) };
    const int slot[3][3] = { { 0, 3, 4 }, { 3, 1, 5 }, { 4, 5, 2 } };
    for (int a = 0; a < 3; ++a)
    {
      for (int b = 0; b < 3; ++b)
      {
        const double fd = (EvalScalar(p, at + e[a] + e[b]) - EvalScalar(p, at + e[a] - e[b]) -
                            EvalScalar(p, at - e[a] + e[b]) + EvalScalar(p, at - e[a] - e[b])) /
          (4 * s * s);
        // Exact for a quadratic; the four values round at ~1e-16 each, / 4 s^2.
        EXPECT_NEAR(h[slot[a][b]], fd, 1e-12) << a << b;
      }
    }
    const Vec3 u(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    const Vec3 v(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    EXPECT_NEAR(detail::Bilinear(h, u, v), detail::Bilinear(h, v, u), 1e-15);
    // B(u, u) = u^T H u: the second derivative along u.
    const double fd = (EvalScalar(p, at + u) - 2 * EvalScalar(p, at) + EvalScalar(p, at - u));
    EXPECT_NEAR(detail::Bilinear(h, u, u), fd, 1e-13);
  }
}

//------------------------------------------------------------------------------
// Transparent
//------------------------------------------------------------------------------

// A peak of half width 2 % of the scale at a random place in and around the
// field's range (edge nodes moved by up to 2 %): Transparent only when the exact field along the
// whole segment (257 samples) stays where the opacity is 0.
TEST(FieldSeries, TransparentOnlyWhereTheOpacityIsZero)
{
  std::mt19937_64 rng(4242);
  int transparent = 0, crossing = 0, other = 0;
  std::vector<double> exact;
  for (int el = 0; el < 150; ++el)
  {
    const Element e = RandomCurved(rng, 0.02);
    for (int ch = 0; ch < 5; ++ch)
    {
      Chord c;
      if (!RandomChord(rng, e, c) || !ExactAlong(e, c, 256, exact))
      {
        continue;
      }
      const auto mm = std::minmax_element(exact.begin(), exact.end());
      const double w = 0.02 * e.Scale;
      const double peak = Uniform(rng, *mm.first - 0.3 * e.Scale, *mm.second + 0.3 * e.Scale);
      const TransferFunction tf =
        cqtest::SimpleTF({ peak - w, peak, peak + w }, { 0.0, 0.8, 0.0 }, 0.1);
      ASSERT_FALSE(tf.NowhereTransparent);
      BernsteinPoly poly;
      const FieldSeriesResult r =
        FieldSeries(e.L, e.C, c.Uvw0f, c.Uvw1f, c.X0, c.D, 1e-6 * e.Scale, poly, &tf);
      bool visible = false;
      for (double f : exact)
      {
        visible = visible || tf.OpacityAt(f) > 0;
      }
      if (r.Transparent)
      {
        ++transparent;
        EXPECT_FALSE(r.Converged);
        EXPECT_FALSE(visible) << "element " << el << " chord " << ch << ": reported transparent"
                              << " but the field reaches the peak (" << peak << " +- " << w
                              << "); field in [" << *mm.first << ", " << *mm.second << "]";
      }
      else
      {
        (visible ? crossing : other)++;
      }
    }
  }
  std::printf(
    "[ series ] transparent %d, crossing the peak %d, other %d\n", transparent, crossing, other);
  // Both sides are exercised: many chords miss the peak, many cross it.
  EXPECT_GT(transparent, 50);
  EXPECT_GT(crossing, 100);
}

//------------------------------------------------------------------------------
// Pinned regressions (literal coordinates; Bezier control points and
// coefficients, chords from the generator above)
//------------------------------------------------------------------------------

// Edge nodes moved by up to 5 %: accepted at order 13 for absTol 1e-8 of the
// scale; the value at t = 0.5 pinned to 1e-14 (the series' round-off; a
// change of order or coefficients moves it by ~1e-11 or more), the exact value
// there (Newton, to round-off) within absTol.
TEST(FieldSeries, PinnedCurvedChord)
{
  Element e;
  const Vec3 p[10] = { Vec3(-0.032816379851565387, 0.0033645286674157671, -0.10159473579659589),
    Vec3(0.98269373723902231, 0.066329496225460541, 0.082620227633558224),
    Vec3(-0.08602123894324061, 1.0227269526895593, -0.077903314801357884),
    Vec3(-0.047661819796569166, 0.063142315117624317, 0.88258532565195025),
    Vec3(0.5224014297332924, 0.095140658925427724, -0.052726778902561958),
    Vec3(0.44474675816712433, 0.49896982280537883, 0.030161716297012024),
    Vec3(-0.03441013597727284, 0.43752733012232237, -0.026658406231736508),
    Vec3(-0.035077133830104759, 0.042779255028136835, 0.42280072094013776),
    Vec3(0.44467874225774578, 0.084408619432706181, 0.4486585396757703),
    Vec3(0.0050716928350736032, 0.62418272601082347, 0.44710586619543058) };
  const double c[10] = { 0.70394777113795404, 0.64201024756531366, 0.1349033992316144,
    0.58328268071922496, 0.3997383154337189, 0.97303733158075612, 0.26791262679958616,
    0.70487992769251351, -0.37165504998658827, 0.67638215595929685 };
  std::copy(p, p + 10, e.B.P);
  std::copy(c, c + 10, e.C);
  FinishField(e);
  const Vec3 x0(-0.02961386542635959, 0.42538028922648385, 0.46948452351050618);
  const Vec3 d(0.21403843808559136, -0.3861424359013646, -0.47898905110809953);
  const Vec3 u0(2.3435252635295078e-17, 0.35524719953536987, 0.54602611064910889);
  const Vec3 u1(0.20123052597045898, -1.7334816019525751e-18, 0.066575527955179778);
  const double absTol = 1e-8 * e.Scale;
  BernsteinPoly poly;
  const FieldSeriesResult r = FieldSeries(e.L, e.C, u0, u1, x0, d, absTol, poly);
  ASSERT_TRUE(r.Converged);
  EXPECT_EQ(r.Order, 13);
  EXPECT_EQ(poly.Degree, 13);
  EXPECT_NEAR(Eval(poly, 0.5), 0.51611800731175106, 1e-14);
  EXPECT_NEAR(Eval(poly, 0.5), 0.5161180073119217, absTol);
  // The exact value, recomputed: the literal above is not stale.
  Vec3 uvw = u0;
  for (int k = 1; k <= 32; ++k)
  {
    ASSERT_TRUE(Follow(e, x0 + (k / 64.0) * d, uvw));
  }
  EXPECT_NEAR(EvalScalar(e.C, uvw), 0.5161180073119217, 1e-14);
}

// Edge nodes moved by up to 45 % (valid, but nearly folded): along this short
// chord (0.23 of the element) the series diverges, so it refuses even for a
// tolerance of 1000 x the field's scale, and leaves the polynomial alone.
TEST(FieldSeries, PinnedDivergentChordIsRefused)
{
  Element e;
  const Vec3 p[10] = { Vec3(0.13551802800472221, 0.04702984620786179, -0.023281977608299753),
    Vec3(0.9283667424845683, 0.058370022776765403, 0.048454569091614753),
    Vec3(-0.13366829964950472, 0.96578275953420534, 0.036575212110377994),
    Vec3(-0.056994417493415196, -0.098463157747012753, 1.0467781972933032),
    Vec3(0.65708167233722414, 0.66803130840544944, -0.13602658622849539),
    Vec3(1.0304706508972907, -0.050916423466726368, 0.95777228536079995),
    Vec3(-0.15749223871712043, 0.66635009593206029, 0.42188238176846693),
    Vec3(-0.51393763243320079, 0.49363014859672782, 0.87432676364141437),
    Vec3(0.38015325394790001, -0.98859045560247372, 0.68337887644203033),
    Vec3(-0.87152007656376274, 1.4671464954829418, 0.46915639016960065) };
  const double c[10] = { 0.98421826262226231, 0.45638098672287564, 0.74332289589212963,
    0.75869389713363689, 0.66916051857417536, 0.34704878343348056, -0.39411227665400594,
    -0.081290379710458327, -0.51629195669132266, -0.68148252515493479 };
  std::copy(p, p + 10, e.B.P);
  std::copy(c, c + 10, e.C);
  FinishField(e);
  ASSERT_TRUE(CheckValidity(e.B).Valid);
  const Vec3 x0(0.34098406765410105, -0.0085685507378933969, 0.59149653390573731);
  const Vec3 d(-0.017599497072035217, 0.038544908479903522, -0.22105948598857461);
  const Vec3 u0(0.43113690614700317, 0.23680697381496429, 0.33205613493919373);
  const Vec3 u1(0.40616884827613831, -5.8953562613263787e-17, 0.2862453663275365);
  // The chord is a real one: its exact field follows by continuation.
  Chord ch;
  ch.X0 = x0;
  ch.D = d;
  ch.Uvw0 = u0;
  ASSERT_TRUE(Follow(e, x0, ch.Uvw0));
  std::vector<double> exact;
  ASSERT_TRUE(ExactAlong(e, ch, 64, exact));
  for (double rel : { 1e3, 1e-3, 1e-8 })
  {
    BernsteinPoly poly;
    poly.Degree = -1;
    const FieldSeriesResult r = FieldSeries(e.L, e.C, u0, u1, x0, d, rel * e.Scale, poly);
    EXPECT_FALSE(r.Converged) << rel;
    EXPECT_FALSE(r.Transparent) << rel;
    EXPECT_EQ(poly.Degree, -1) << rel;
  }
}

} // namespace
