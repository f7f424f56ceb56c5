// SPDX-License-Identifier: BSD-3-Clause
#include "cqTransferFunction.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace cq
{

void TransferFunction::Breakpoints(std::vector<double>& out) const
{
  out.clear();
  out.insert(out.end(), OpacityX.begin(), OpacityX.end());
  out.insert(out.end(), ColorX.begin(), ColorX.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

namespace
{
std::string Num(double v)
{
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Empty when every entry of `v` is finite (and, for `sorted`, not below the
/// one before), else what is wrong with the first bad one.
std::string CheckArray(const std::vector<double>& v, const char* name, bool sorted)
{
  for (size_t i = 0; i < v.size(); ++i)
  {
    if (!std::isfinite(v[i]))
    {
      return std::string(name) + " " + std::to_string(i) + " is " + Num(v[i]) + " (not finite)";
    }
    if (sorted && i > 0 && v[i] < v[i - 1])
    {
      return std::string(name) + " " + std::to_string(i) + " (" + Num(v[i]) +
        ") is below the one before (" + Num(v[i - 1]) + "): positions must ascend";
    }
  }
  return std::string();
}
} // namespace

bool TransferFunction::Finalize(std::string* why)
{
  Finalized = false;
  NowhereTransparent = false;
  SplitX.clear();
  Intervals.clear();
  NonTransparentBefore.clear();
  std::string error;
  if (OpacityX.size() != Opacity.size() || ColorX.size() != R.size() || ColorX.size() != G.size() ||
    ColorX.size() != B.size() || (!ColorSmooth.empty() && ColorSmooth.size() != ColorX.size()))
  {
    error = "mismatched table sizes (" + std::to_string(OpacityX.size()) + " opacity positions, " +
      std::to_string(Opacity.size()) + " opacities, " + std::to_string(ColorX.size()) +
      " colour positions, " + std::to_string(R.size()) + "/" + std::to_string(G.size()) + "/" +
      std::to_string(B.size()) + " R/G/B values, " + std::to_string(ColorSmooth.size()) +
      " smoothness marks)";
  }
  else if (!(UnitDistance > 0) || !std::isfinite(UnitDistance))
  {
    error = "the unit distance (" + Num(UnitDistance) + ") is not positive and finite";
  }
  else if (!std::isfinite(1.0 / UnitDistance))
  {
    error = "the unit distance (" + Num(UnitDistance) + ") is so small that its inverse overflows";
  }
  else
  {
    const std::pair<const std::vector<double>*, const char*> arrays[] = { { &OpacityX,
                                                                            "opacity position" },
      { &Opacity, "opacity value" }, { &ColorX, "colour position" }, { &R, "red value" },
      { &G, "green value" }, { &B, "blue value" } };
    for (const auto& a : arrays)
    {
      error = CheckArray(*a.first, a.second, a.first == &OpacityX || a.first == &ColorX);
      if (!error.empty())
      {
        break;
      }
    }
  }
  if (!error.empty())
  {
    if (why)
    {
      *why = error;
    }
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
  if (nb > 1 && !std::isfinite(xs.back() - xs.front()))
  {
    // The interval widths and slopes would overflow (a transparent result).
    if (why)
    {
      *why = "the opacity and colour positions span " + Num(xs.front()) + " to " + Num(xs.back()) +
        ", a width that overflows a double";
    }
    return false;
  }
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
      const bool loLeft = (e == 0); // (-inf, xs0]: value just below xs0
      const bool hiLeft = (e != n); // [.., xs_e): value just below xs_e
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
    // An interval too narrow for its slope (a subnormal width) is constant:
    // no double lies strictly inside it.
    auto slope = [bounded, w](double y0, double y1)
    {
      const double s = bounded ? (y1 - y0) / w : 0.0;
      return std::isfinite(s) ? s : 0.0;
    };
    I.SA = slope(I.A0, I.A1);
    I.Constant = (I.SA == 0);
    for (int k = 0; k < 3; ++k)
    {
      I.CRef[k] = (e == 0) ? c1[k] : c0[k];
      I.SC[k] = slope(c0[k], c1[k]);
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
  NowhereTransparent = NonTransparentBefore.back() == static_cast<int>(Intervals.size());
  BuildPieces();
  Finalized = true;
  return true;
}

void TransferFunction::BuildPieces()
{
  PieceX.clear();
  PieceXDense.clear();
  Pieces.clear();
  const size_t ni = Intervals.size();
  auto fine = [this](size_t k)
  {
    TFPiece p;
    static_cast<TFInterval&>(p) = Intervals[k];
    p.Fine0 = p.Fine1 = static_cast<int>(k);
    p.MaxColorSlope = std::max({ std::fabs(p.SC[0]), std::fabs(p.SC[1]), std::fabs(p.SC[2]) });
    return p;
  };
  // A split point is dropped only at a smooth colour point inside a linear,
  // neither transparent nor opaque opacity: the integrand is smooth there.
  auto mergeable = [this](size_t k) // split point SplitX[k], intervals k and k + 1
  {
    const TFInterval& a = Intervals[k];
    const TFInterval& b = Intervals[k + 1];
    const double x = SplitX[k];
    if (ColorSmooth.empty() || a.Transparent || b.Transparent || a.Opaque || b.Opaque || k == 0 ||
      k + 2 == Intervals.size() || std::binary_search(OpacityX.begin(), OpacityX.end(), x) ||
      a.A1 <= 0 || a.A1 >= 1)
    {
      return false;
    }
    const auto lo = std::lower_bound(ColorX.begin(), ColorX.end(), x);
    const auto hi = std::upper_bound(lo, ColorX.end(), x);
    return hi - lo == 1 && ColorSmooth[static_cast<size_t>(lo - ColorX.begin())] != 0;
  };
  size_t first = 0;
  for (size_t k = 0; k < ni; ++k)
  {
    if (k + 1 < ni && mergeable(k))
    {
      if ((k + 1 - first) % kSplitStride == 0)
      {
        PieceXDense.push_back(SplitX[k]);
      }
      continue;
    }
    // Intervals first..k make one piece.
    TFPiece p = fine(first);
    if (k > first)
    {
      const TFInterval& last = Intervals[k];
      p.X1 = last.X1;
      p.A1 = last.A1;
      p.Fine1 = static_cast<int>(k);
      p.XRef = p.X0;
      p.ARef = p.A0;
      const double s = (p.A1 - p.A0) / (p.X1 - p.X0);
      p.SA = std::isfinite(s) ? s : 0.0;
      p.Constant = p.SA == 0;
      for (size_t q = first; q <= k; ++q)
      {
        const TFInterval& I = Intervals[q];
        p.MaxColorSlope =
          std::max({ p.MaxColorSlope, std::fabs(I.SC[0]), std::fabs(I.SC[1]), std::fabs(I.SC[2]) });
      }
      p.Constant = p.Constant && p.MaxColorSlope == 0;
      p.Transparent = false;
      p.Opaque = false;
    }
    if (k + 1 < ni)
    {
      PieceX.push_back(SplitX[k]);
      PieceXDense.push_back(SplitX[k]);
    }
    Pieces.push_back(p);
    first = k + 1;
  }
}

FieldSensitivity SensitivityToField(const TransferFunction& tf, double fieldScale, bool countSteps)
{
  FieldSensitivity fs;
  double sigmaSlope = 0;
  for (const TFInterval& I : tf.Intervals)
  {
    if (I.Transparent || I.Opaque || (!countSteps && IsStep(I, fieldScale)))
    {
      continue;
    }
    fs.Color = std::max({ fs.Color, std::fabs(I.SC[0]), std::fabs(I.SC[1]), std::fabs(I.SC[2]) });
    const double a = std::min(std::max({ I.A0, I.A1, 0.0 }), kSensitivityMaxOpacity);
    sigmaSlope = std::max(sigmaSlope, std::fabs(I.SA) / (1 - a));
  }
  fs.PerLength = 2 * tf.ColorScale * sigmaSlope * tf.InvUnit;
  return fs;
}

} // namespace cq
