// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticTransferFunction.h"

#include "vtkColorTransferFunction.h"
#include "vtkPiecewiseFunction.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace vtkCurvedQuadraticTransferFunction
{
namespace
{
// Appends (x, y) to a piecewise table, resampling a node interval that is not
// linear (midpoint != 0.5 or sharpness != 0) at 64 points through `eval`.
constexpr int kResample = 64;
/// Each of those pieces is halved, at most this many times, while its
/// midpoint misses the chord by more than the resampling tolerance (deep:
/// VTK's diverging maps turn sharply within 1e-5 of their end nodes).
constexpr int kResampleDepth = 20;

/// The points strictly inside (x0, x1) where `eval(x, v)` (nv values) is
/// sampled so that linear interpolation between them is within `tol` of it:
/// kResample equal pieces, each halved while its midpoint misses the chord,
/// and a sample at `kink` (VTK's midpoint: with sharpness 0 the curve is two
/// lines meeting there, a corner no halving would land on). Appended to `xs`
/// ascending, with their values.
template <typename Eval>
void Resample(double x0, double x1, double kink, int nv, double tol, Eval eval,
  std::vector<double>& xs, std::vector<std::array<double, 3>>& values)
{
  struct Sample
  {
    double X;
    std::array<double, 3> V;
  };
  auto at = [&](double x)
  {
    Sample s{ x, { 0, 0, 0 } };
    eval(x, s.V.data());
    return s;
  };
  // Depth-first, left half first, so the output ascends.
  auto refine = [&](const Sample& a, const Sample& b, int depth, auto& self) -> void
  {
    const Sample m = at(0.5 * (a.X + b.X));
    bool fine = depth >= kResampleDepth || !(m.X > a.X && m.X < b.X);
    if (!fine)
    {
      fine = true;
      for (int c = 0; c < nv; ++c)
      {
        fine = fine && std::fabs(m.V[c] - 0.5 * (a.V[c] + b.V[c])) <= tol;
      }
    }
    if (fine)
    {
      return;
    }
    self(a, m, depth + 1, self);
    xs.push_back(m.X);
    values.push_back(m.V);
    self(m, b, depth + 1, self);
  };
  std::vector<double> grid;
  for (int q = 1; q < kResample; ++q)
  {
    grid.push_back(x0 + (x1 - x0) * q / kResample);
  }
  if (kink > x0 && kink < x1)
  {
    grid.insert(std::upper_bound(grid.begin(), grid.end(), kink), kink);
  }
  grid.push_back(x1);
  Sample prev = at(x0);
  for (size_t q = 0; q < grid.size(); ++q)
  {
    const Sample next = at(grid[q]);
    if (!(next.X > prev.X))
    {
      continue;
    }
    refine(prev, next, 0, refine);
    if (q + 1 < grid.size())
    {
      xs.push_back(next.X);
      values.push_back(next.V);
    }
    prev = next;
  }
}

std::string Num(double v)
{
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Where a node position lies, for the span check and its message.
struct NodeAt
{
  const char* Function = nullptr;
  int Index = -1;
  double X = 0;
};

/// Node `k` of `function` ("scalar opacity", "RGB", "gray"): its position and
/// midpoint / sharpness finite (else the interpolation between nodes is NaN),
/// its values finite and, for colours, within [0, 1] (the integrator's early
/// termination scales with the largest colour: at 1e16 it would never come).
/// Empty when the node is good, else what is wrong.
std::string CheckNode(const char* function, int k, double x, const double* values,
  const char* const* names, int numValues, bool colour, double midpoint, double sharpness)
{
  const std::string node = std::string(function) + " node " + std::to_string(k);
  if (!std::isfinite(x))
  {
    return node + " is at " + Num(x) + ": node positions must be finite";
  }
  for (int i = 0; i < numValues; ++i)
  {
    const std::string what = node + " has " + names[i] + " = " + Num(values[i]);
    if (!std::isfinite(values[i]))
    {
      return what + ": values must be finite";
    }
    if (colour && (values[i] < 0 || values[i] > 1))
    {
      return what + ", outside [0, 1] (VTK colours are fractions)";
    }
  }
  if (!std::isfinite(midpoint) || !std::isfinite(sharpness))
  {
    return node + " has midpoint " + Num(midpoint) + " and sharpness " + Num(sharpness) +
      ": both must be finite";
  }
  return std::string();
}

/// The opacity clamped to [0, 1] node by node, with a node added where a
/// linear piece crosses 0 or 1: the function the integrators clamp anyway, with
/// no huge values left to overflow their slopes (at +-1e308 the crossings and
/// slopes overflow). Nothing changes when every value is already in [0, 1].
void ClampOpacity(std::vector<double>& X, std::vector<double>& A)
{
  if (std::all_of(A.begin(), A.end(), [](double a) { return a >= 0 && a <= 1; }))
  {
    return;
  }
  std::vector<double> x2, a2;
  for (size_t k = 0; k < X.size(); ++k)
  {
    if (k > 0)
    {
      const double x0 = X[k - 1], x1 = X[k], a0 = A[k - 1], a1 = A[k];
      std::pair<double, double> cross[2]; // (fraction along the piece, level)
      int n = 0;
      for (double level : { 0.0, 1.0 })
      {
        if ((a0 < level && a1 > level) || (a0 > level && a1 < level))
        {
          // Halved: a1 - a0 overflows for values near +-1e308.
          cross[n++] = { (0.5 * level - 0.5 * a0) / (0.5 * a1 - 0.5 * a0), level };
        }
      }
      if (n == 2 && cross[1].first < cross[0].first)
      {
        std::swap(cross[0], cross[1]);
      }
      for (int i = 0; i < n; ++i)
      {
        const double x = x0 + cross[i].first * (x1 - x0);
        if (x > x0 && x < x1)
        {
          x2.push_back(x);
          a2.push_back(cross[i].second);
        }
      }
    }
    x2.push_back(X[k]);
    a2.push_back(std::min(1.0, std::max(0.0, A[k])));
  }
  X.swap(x2);
  A.swap(a2);
}
} // namespace

bool Convert(vtkVolumeProperty* property, const double range[2], double diagonal,
  cq::TransferFunction& tf, std::string& error, double fieldScale, double resampleTolerance)
{
  tf = cq::TransferFunction();
  std::string why;
  if (!property)
  {
    const double lo = range[0], hi = range[1] > range[0] ? range[1] : range[0] + 1;
    tf.OpacityX = { lo, hi };
    tf.Opacity = { 0.0, 1.0 };
    tf.ColorX = { lo, hi };
    tf.R = { 0.0, 1.0 };
    tf.G = { 0.0, 1.0 };
    tf.B = { 0.0, 1.0 };
    tf.UnitDistance = diagonal / 10;
    if (!tf.Finalize(&why))
    {
      error = "the default transfer function over the field range [" + Num(range[0]) + ", " +
        Num(range[1]) + "] is unusable: " + why;
      return false;
    }
    return true;
  }
  vtkPiecewiseFunction* opacity = property->GetScalarOpacity(0);
  if (!opacity || opacity->GetSize() == 0)
  {
    error = "the scalar opacity function has no nodes";
    return false;
  }
  tf.UnitDistance = property->GetScalarOpacityUnitDistance(0);
  if (!(tf.UnitDistance > 0) || !std::isfinite(tf.UnitDistance))
  {
    error =
      "the scalar opacity unit distance (" + Num(tf.UnitDistance) + ") is not positive and finite";
    return false;
  }
  // Colours are fractions: their error is the image's. An opacity error da
  // moves sigma by da / u (more near a = 1), over lengths up to the diagonal.
  const double colorTolerance = resampleTolerance;
  const double opacityTolerance =
    resampleTolerance * std::min(1.0, tf.UnitDistance / std::max(diagonal, DBL_MIN));
  const bool gray = property->GetColorChannels(0) == 1;
  vtkPiecewiseFunction* grayFunction = gray ? property->GetGrayTransferFunction(0) : nullptr;
  vtkColorTransferFunction* color = gray ? nullptr : property->GetRGBTransferFunction(0);

  // Every node first, before any is used; the span of all positions too: the
  // tables' widths and slopes must stay finite.
  NodeAt lowest, highest;
  auto extend = [&](const char* function, int k, double x)
  {
    if (!lowest.Function || x < lowest.X)
    {
      lowest = { function, k, x };
    }
    if (!highest.Function || x > highest.X)
    {
      highest = { function, k, x };
    }
  };
  static const char* const kOpacityName[] = { "opacity" };
  static const char* const kGrayName[] = { "value" };
  static const char* const kRGBNames[] = { "R", "G", "B" };
  const int no = opacity->GetSize();
  for (int k = 0; k < no && why.empty(); ++k)
  {
    double v[4];
    opacity->GetNodeValue(k, v);
    why = CheckNode("scalar opacity", k, v[0], v + 1, kOpacityName, 1, false, v[2], v[3]);
    extend("scalar opacity", k, v[0]);
  }
  const int ng = grayFunction ? grayFunction->GetSize() : 0;
  for (int k = 0; k < ng && why.empty(); ++k)
  {
    double v[4];
    grayFunction->GetNodeValue(k, v);
    why = CheckNode("gray", k, v[0], v + 1, kGrayName, 1, true, v[2], v[3]);
    extend("gray", k, v[0]);
  }
  const int nc = color ? color->GetSize() : 0;
  for (int k = 0; k < nc && why.empty(); ++k)
  {
    double v[6];
    color->GetNodeValue(k, v);
    why = CheckNode("RGB", k, v[0], v + 1, kRGBNames, 3, true, v[4], v[5]);
    extend("RGB", k, v[0]);
  }
  if (why.empty() && lowest.Function &&
    !std::isfinite(fieldScale * highest.X - fieldScale * lowest.X))
  {
    why = std::string(lowest.Function) + " node " + std::to_string(lowest.Index) + " at " +
      Num(lowest.X) + " and " + highest.Function + " node " + std::to_string(highest.Index) +
      " at " + Num(highest.X) + " are too far apart: their distance overflows a double";
  }
  if (!why.empty())
  {
    error = why;
    return false;
  }

  // Opacity nodes.
  for (int k = 0; k < no; ++k)
  {
    double v[4];
    opacity->GetNodeValue(k, v);
    tf.OpacityX.push_back(fieldScale * v[0]);
    tf.Opacity.push_back(v[1]);
    if (k + 1 < no && (v[2] != 0.5 || v[3] != 0.0))
    {
      double w[4];
      opacity->GetNodeValue(k + 1, w);
      std::vector<double> xs;
      std::vector<std::array<double, 3>> values;
      Resample(
        v[0], w[0], v[0] + v[2] * (w[0] - v[0]), 1, opacityTolerance,
        [opacity](double x, double* out) { out[0] = opacity->GetValue(x); }, xs, values);
      for (size_t q = 0; q < xs.size(); ++q)
      {
        tf.OpacityX.push_back(fieldScale * xs[q]);
        tf.Opacity.push_back(values[q][0]);
      }
    }
  }
  if (!opacity->GetClamping())
  {
    // Outside its range the function is 0.
    const double lo = tf.OpacityX.front(), hi = tf.OpacityX.back();
    const double eps = 1e-12 * std::max(1.0, std::max(std::abs(lo), std::abs(hi)));
    tf.OpacityX.insert(tf.OpacityX.begin(), lo - eps);
    tf.Opacity.insert(tf.Opacity.begin(), 0.0);
    tf.OpacityX.push_back(hi + eps);
    tf.Opacity.push_back(0.0);
  }
  ClampOpacity(tf.OpacityX, tf.Opacity);
  // Colour nodes (RGB, or gray for one-channel properties).
  auto addColor = [&tf, fieldScale](double x, double r, double g, double b, bool smooth = false)
  {
    tf.ColorX.push_back(fieldScale * x);
    tf.R.push_back(r);
    tf.G.push_back(g);
    tf.B.push_back(b);
    tf.ColorSmooth.push_back(smooth ? 1 : 0);
  };
  for (int k = 0; k < ng; ++k)
  {
    double v[4];
    grayFunction->GetNodeValue(k, v);
    addColor(v[0], v[1], v[1], v[1]);
  }
  const bool linearSpace = color && color->GetColorSpace() == VTK_CTF_RGB;
  for (int k = 0; k < nc; ++k)
  {
    double v[6];
    color->GetNodeValue(k, v);
    if (linearSpace)
    {
      addColor(v[0], v[1], v[2], v[3]);
    }
    else
    {
      // Through the colour space's conversions VTK's curve misses its own
      // nodes (a diverging map's end node G 0.016 comes out 0.0161): what it
      // gives there is what its mappers show.
      // Past its end nodes it clamps to their stored colours, though: a jump
      // at the node (a field overshooting the map's range gets those).
      double rgb[3];
      color->GetColor(v[0], rgb);
      const bool jump = rgb[0] != v[1] || rgb[1] != v[2] || rgb[2] != v[3];
      // One ulp outside the node, so that at the node itself the table
      // gives what VTK's curve gives.
      if (k == 0 && jump)
      {
        addColor(std::nextafter(v[0], -HUGE_VAL), v[1], v[2], v[3]);
      }
      addColor(v[0], rgb[0], rgb[1], rgb[2]);
      if (k + 1 == nc && k > 0 && jump)
      {
        addColor(std::nextafter(v[0], HUGE_VAL), v[1], v[2], v[3]);
      }
    }
    if (k + 1 < nc && (!linearSpace || v[4] != 0.5 || v[5] != 0.0))
    {
      double w[6];
      color->GetNodeValue(k + 1, w);
      std::vector<double> xs;
      std::vector<std::array<double, 3>> values;
      const double kink = v[0] + v[4] * (w[0] - v[0]);
      Resample(
        v[0], w[0], kink, 3, colorTolerance,
        [color](double x, double* out) { color->GetColor(x, out); }, xs, values);
      for (size_t q = 0; q < xs.size(); ++q)
      {
        // Between two nodes VTK's curve is smooth but at the midpoint (where
        // a diverging map turns through white): the integrator may run
        // across the other points (cq::TransferFunction::ColorSmooth).
        addColor(xs[q], values[q][0], values[q][1], values[q][2], xs[q] != kink);
      }
    }
  }
  if (tf.ColorX.empty())
  {
    // VTK's default: white.
    tf.ColorX = { range[0] }; // kernel units already
    tf.R = { 1.0 };
    tf.G = { 1.0 };
    tf.B = { 1.0 };
  }
  if (!tf.Finalize(&why))
  {
    error = "the transfer functions give unusable tables: " + why;
    return false;
  }
  return true;
}
}
