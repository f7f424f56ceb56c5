// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticTransferFunction.h"

#include "vtkColorTransferFunction.h"
#include "vtkPiecewiseFunction.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cmath>

namespace vtkCurvedQuadraticTransferFunction
{
namespace
{
// Appends (x, y) to a piecewise table, resampling a node interval that is not
// linear (midpoint != 0.5 or sharpness != 0) at 64 points through `eval`.
constexpr int kResample = 64;
}

bool Convert(vtkVolumeProperty* property, const double range[2], double diagonal,
  cq::TransferFunction& tf, std::string& error)
{
  tf = cq::TransferFunction();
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
    tf.Finalize();
    return true;
  }
  vtkPiecewiseFunction* opacity = property->GetScalarOpacity(0);
  if (!opacity || opacity->GetSize() == 0)
  {
    error = "the scalar opacity function has no nodes";
    return false;
  }
  tf.UnitDistance = property->GetScalarOpacityUnitDistance(0);
  if (!(tf.UnitDistance > 0))
  {
    error =
      "the scalar opacity unit distance (" + std::to_string(tf.UnitDistance) + ") is not positive";
    return false;
  }
  // Opacity nodes.
  const int no = opacity->GetSize();
  for (int k = 0; k < no; ++k)
  {
    double v[4];
    opacity->GetNodeValue(k, v);
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]))
    {
      error = "opacity node " + std::to_string(k) + " is not finite";
      return false;
    }
    tf.OpacityX.push_back(v[0]);
    tf.Opacity.push_back(v[1]);
    if (k + 1 < no && (v[2] != 0.5 || v[3] != 0.0))
    {
      double w[4];
      opacity->GetNodeValue(k + 1, w);
      for (int q = 1; q < kResample; ++q)
      {
        const double x = v[0] + (w[0] - v[0]) * q / kResample;
        tf.OpacityX.push_back(x);
        tf.Opacity.push_back(opacity->GetValue(x));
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
  // Colour nodes (RGB, or gray for one-channel properties).
  auto addColor = [&tf](double x, double r, double g, double b)
  {
    tf.ColorX.push_back(x);
    tf.R.push_back(r);
    tf.G.push_back(g);
    tf.B.push_back(b);
  };
  if (property->GetColorChannels(0) == 1)
  {
    vtkPiecewiseFunction* gray = property->GetGrayTransferFunction(0);
    const int ng = gray ? gray->GetSize() : 0;
    for (int k = 0; k < ng; ++k)
    {
      double v[4];
      gray->GetNodeValue(k, v);
      addColor(v[0], v[1], v[1], v[1]);
    }
  }
  else
  {
    vtkColorTransferFunction* color = property->GetRGBTransferFunction(0);
    const int nc = color ? color->GetSize() : 0;
    const bool linearSpace = color && color->GetColorSpace() == VTK_CTF_RGB;
    for (int k = 0; k < nc; ++k)
    {
      double v[6];
      color->GetNodeValue(k, v);
      addColor(v[0], v[1], v[2], v[3]);
      if (k + 1 < nc && (!linearSpace || v[4] != 0.5 || v[5] != 0.0))
      {
        double w[6];
        color->GetNodeValue(k + 1, w);
        for (int q = 1; q < kResample; ++q)
        {
          const double x = v[0] + (w[0] - v[0]) * q / kResample;
          double rgb[3];
          color->GetColor(x, rgb);
          addColor(x, rgb[0], rgb[1], rgb[2]);
        }
      }
    }
  }
  if (tf.ColorX.empty())
  {
    // VTK's default: white.
    tf.ColorX = { range[0] };
    tf.R = { 1.0 };
    tf.G = { 1.0 };
    tf.B = { 1.0 };
  }
  tf.Finalize();
  return true;
}
}
