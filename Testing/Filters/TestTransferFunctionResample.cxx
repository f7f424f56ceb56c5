// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticTransferFunction::Convert's resampling of transfer
// functions that are not piecewise linear (a diverging colour space, opacity
// midpoint / sharpness): the tables against VTK's own curves (GetColor,
// GetValue) at dense x, for tolerances 1e-2 .. 1e-9; node counts growing as
// the tolerance tightens but bounded; linear RGB maps left alone.
#include "vtkCurvedQuadraticTransferFunction.h"

#include "vtkColorTransferFunction.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace
{
constexpr double kRange[2] = { -0.3, 1.7 };
constexpr double kDiagonal = 4.0;

struct Measured
{
  double Color = 0, Opacity = 0;     ///< max |table - VTK| over dense x
  double ColorAt = 0, OpacityAt = 0; ///< where
  size_t ColorNodes = 0, OpacityNodes = 0;
  size_t SmoothNodes = 0;
};

/// Max |table - VTK| over 200001 points of the range.
Measured Measure(vtkVolumeProperty* p, double tol, bool& ok)
{
  cq::TransferFunction tf;
  std::string err;
  ok = vtkCurvedQuadraticTransferFunction::Convert(p, kRange, kDiagonal, tf, err, 1.0, tol);
  EXPECT_TRUE(ok) << err;
  Measured m;
  if (!ok)
  {
    return m;
  }
  vtkColorTransferFunction* ctf = p->GetRGBTransferFunction(0);
  vtkPiecewiseFunction* pwf = p->GetScalarOpacity(0);
  // Within the map's nodes: beyond them VTK clamps to the node values it
  // misses at the nodes themselves (ClampedEndsMatchVTK below).
  const int n = 200000;
  for (int k = 0; k <= n; ++k)
  {
    const double x = kRange[0] + (kRange[1] - kRange[0]) * k / n;
    double want[3], got[3];
    ctf->GetColor(x, want);
    tf.ColorAt(x, got);
    for (int c = 0; c < 3; ++c)
    {
      if (std::fabs(got[c] - want[c]) > m.Color)
      {
        m.Color = std::fabs(got[c] - want[c]);
        m.ColorAt = x;
      }
    }
    const double da = std::fabs(tf.OpacityAt(x) - pwf->GetValue(x));
    if (da > m.Opacity)
    {
      m.Opacity = da;
      m.OpacityAt = x;
    }
  }
  m.ColorNodes = tf.ColorX.size();
  m.OpacityNodes = tf.OpacityX.size();
  m.SmoothNodes = static_cast<size_t>(std::count(tf.ColorSmooth.begin(), tf.ColorSmooth.end(), 1));
  return m;
}

/// cqrender's default colour map (ParaView's cool to warm, diverging) over the
/// range, and an opacity with a midpoint and a sharpness on every node.
void Configure(vtkVolumeProperty* p, bool diverging, bool shapedOpacity, double midpoint = 0.5)
{
  vtkNew<vtkColorTransferFunction> ctf;
  if (diverging)
  {
    ctf->SetColorSpaceToDiverging();
  }
  else
  {
    ctf->SetColorSpaceToRGB();
  }
  ctf->AddRGBPoint(kRange[0], 0.231, 0.299, 0.754);
  ctf->AddRGBPoint(0.5 * (kRange[0] + kRange[1]), 0.865, 0.865, 0.865);
  ctf->AddRGBPoint(kRange[1], 0.706, 0.016, 0.150);
  vtkNew<vtkPiecewiseFunction> pwf;
  if (shapedOpacity)
  {
    pwf->AddPoint(kRange[0], 0.05, midpoint, 0.6);
    pwf->AddPoint(0.4, 0.9, 0.5, 0.3);
    pwf->AddPoint(kRange[1], 0.2, 0.5, 0.0);
  }
  else
  {
    pwf->AddPoint(kRange[0], 0.2);
    pwf->AddPoint(kRange[1], 0.8);
  }
  p->SetColor(ctf);
  p->SetScalarOpacity(pwf);
  p->SetScalarOpacityUnitDistance(kDiagonal / 20);
}

/// Convert at the resampling tolerance tol; false (with the error reported
/// at the caller's test) when it fails.
bool ConvertAt(vtkVolumeProperty* p, double tol, cq::TransferFunction& tf)
{
  std::string err;
  const bool ok =
    vtkCurvedQuadraticTransferFunction::Convert(p, kRange, kDiagonal, tf, err, 1.0, tol);
  EXPECT_TRUE(ok) << err;
  return ok;
}

TEST(TransferFunctionResample, WithinToleranceOfVTK)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, true, true);
  // The opacity's tolerance: Convert scales it by min(1, u / diagonal).
  const double opacityScale = std::min(1.0, p->GetScalarOpacityUnitDistance() / kDiagonal);
  size_t lastColor = 0, lastOpacity = 0;
  for (double tol : { 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9 })
  {
    bool ok = false;
    const Measured m = Measure(p, tol, ok);
    ASSERT_TRUE(ok);
    std::printf("[ resample ] tol %.0e: colour error %.3g (%zu nodes), opacity error %.3g (%zu "
                "nodes)\n",
      tol, m.Color, m.ColorNodes, m.Opacity, m.OpacityNodes);
    // The midpoint test bounds each piece's error where the curve is smooth
    // (a chord's error peaks near the middle), not exactly: measured up to
    // 1.15 x the colour's tolerance (at 1e-7, 7e-3 below the end node, where
    // VTK's diverging curve turns sharply) and within the opacity's; 1.2 x
    // allowed for both (against MaximumError: 1.2 x a 5 % share).
    EXPECT_LE(m.Color, 1.2 * tol) << "tol " << tol << " at x = " << m.ColorAt;
    EXPECT_LE(m.Opacity, 1.2 * tol * opacityScale) << "tol " << tol << " at x = " << m.OpacityAt;
    // Denser as the tolerance tightens, and bounded: on a smooth curve the
    // pieces shrink like sqrt(tol), so a tenth of the tolerance gives ~3.2 x
    // the nodes (measured <= 3.4 x; 5 x allowed), far from the 2^20 halvings
    // a piece may take.
    EXPECT_GE(m.ColorNodes, lastColor);
    EXPECT_GE(m.OpacityNodes, lastOpacity);
    if (lastColor > 0)
    {
      EXPECT_LE(m.ColorNodes, 5 * lastColor) << "tol " << tol;
      EXPECT_LE(m.OpacityNodes, 5 * lastOpacity) << "tol " << tol;
    }
    EXPECT_LE(m.OpacityNodes, 1000000u) << "tol " << tol;
    // All but the map's three nodes, the stored colour one ulp past its end
    // (VTK's curve misses it) and the midpoints where the curve turns
    // through white (one per interval) are resampled points, flagged smooth.
    EXPECT_EQ(m.SmoothNodes + 3 + 1 + 2, m.ColorNodes);
    lastColor = m.ColorNodes;
    lastOpacity = m.OpacityNodes;
  }
  // Tightening from 1e-2 to 1e-9 must add nodes (a fixed 64 would miss 1e-9).
  bool ok = false;
  const Measured coarse = Measure(p, 1e-2, ok);
  EXPECT_GT(lastColor, 4 * coarse.ColorNodes);
  EXPECT_GT(lastOpacity, 4 * coarse.OpacityNodes);
}

// VTK's diverging curve misses its own nodes by ~1e-4 (the end node's G
// 0.016 comes out 0.0161): the table takes VTK's value there, not the node's.
TEST(TransferFunctionResample, DivergingNodesTakeVTKsColour)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, true, false);
  cq::TransferFunction tf;
  ASSERT_TRUE(ConvertAt(p, 1e-6, tf));
  vtkColorTransferFunction* ctf = p->GetRGBTransferFunction(0);
  double node[6], vtk[3], got[3];
  ctf->GetNodeValue(2, node);
  ctf->GetColor(node[0], vtk);
  tf.ColorAt(node[0], got);
  double miss = 0;
  for (int c = 0; c < 3; ++c)
  {
    EXPECT_NEAR(got[c], vtk[c], 1e-15) << c;
    miss = std::max(miss, std::fabs(vtk[c] - node[1 + c]));
  }
  std::printf("[ resample ] VTK's diverging curve misses its end node by %.3g\n", miss);
  EXPECT_GT(miss, 1e-6); // else this test shows nothing
}

// Beyond its end nodes VTK's diverging map clamps to the nodes' stored
// colours (G 0.016) while at the node it gives 0.0161265: the table has that
// jump too, so a field above the map's range is coloured as VTK colours it.
TEST(TransferFunctionResample, ClampedEndsMatchVTK)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, true, false);
  cq::TransferFunction tf;
  ASSERT_TRUE(ConvertAt(p, 1e-6, tf));
  vtkColorTransferFunction* ctf = p->GetRGBTransferFunction(0);
  for (double x : { kRange[0] - 0.1, kRange[1] + 0.1 })
  {
    double want[3], got[3];
    ctf->GetColor(x, want);
    tf.ColorAt(x, got);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(got[c], want[c], 1e-6) << "x " << x << " channel " << c;
    }
  }
}

// That jump is a step of one ulp (cq::IsStep): the field's sensitivity is
// the curve's slope, not the jump's 1e12 per field unit, which would bring the
// field tolerance of every render with a diverging map down to round-off.
TEST(TransferFunctionResample, EndStepsLeaveTheSensitivityAlone)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, true, false);
  cq::TransferFunction tf;
  ASSERT_TRUE(ConvertAt(p, 1e-6, tf));
  const double scale = kRange[1] - kRange[0];
  int steps = 0;
  double stepSlope = 0, curveSlope = 0;
  for (const cq::TFInterval& I : tf.Intervals)
  {
    const double slope = std::max({ std::fabs(I.SC[0]), std::fabs(I.SC[1]), std::fabs(I.SC[2]) });
    if (cq::IsStep(I, scale))
    {
      ++steps;
      stepSlope = std::max(stepSlope, slope);
    }
    else if (std::isfinite(I.X1 - I.X0))
    {
      curveSlope = std::max(curveSlope, slope);
    }
  }
  EXPECT_GE(steps, 1);
  EXPECT_GT(stepSlope, 1e9); // the jump this is about
  // VTK's curve itself turns steeply within 1e-5 of its nodes (2.2e3 per
  // field unit here, resolved by the resampling): that counts.
  EXPECT_LT(curveSlope, 1e4);
  const cq::FieldSensitivity s = cq::SensitivityToField(tf, scale);
  EXPECT_EQ(s.Color, curveSlope);
  std::printf("[ resample ] %d end steps of slope %.3g left out: colour sensitivity %.3g\n", steps,
    stepSlope, s.Color);
}

// With a midpoint other than 0.5, VTK's opacity curve has a corner at the
// midpoint (slopes 18.4 and 7.9 at x = -0.09 here): the resampling puts a
// point there, so the table holds the tolerance (no halving would land on it:
// 2^20 of them left 1.76e-8 at every tolerance).
TEST(TransferFunctionResample, OpacityMidpointKink)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, true, true, 0.3);
  const double opacityScale = std::min(1.0, p->GetScalarOpacityUnitDistance() / kDiagonal);
  for (double tol : { 1e-6, 1e-8 })
  {
    bool ok = false;
    const Measured m = Measure(p, tol, ok);
    ASSERT_TRUE(ok);
    EXPECT_LE(m.Opacity, 1.2 * tol * opacityScale) << "tol " << tol << " at x = " << m.OpacityAt;
  }
}

// A linear RGB map and a linear opacity are copied node for node: nothing
// resampled, nothing flagged, whatever the tolerance.
TEST(TransferFunctionResample, LinearRGBIsNotResampled)
{
  vtkNew<vtkVolumeProperty> p;
  Configure(p, false, false);
  for (double tol : { 1e-2, 1e-9 })
  {
    cq::TransferFunction tf;
    std::string err;
    ASSERT_TRUE(
      vtkCurvedQuadraticTransferFunction::Convert(p, kRange, kDiagonal, tf, err, 1.0, tol));
    EXPECT_EQ(tf.ColorX.size(), 3u);
    EXPECT_EQ(tf.OpacityX.size(), 2u);
    EXPECT_EQ(std::count(tf.ColorSmooth.begin(), tf.ColorSmooth.end(), 1), 0);
    // Exactly VTK's linear curve.
    vtkColorTransferFunction* ctf = p->GetRGBTransferFunction(0);
    for (int k = 0; k <= 1000; ++k)
    {
      const double x = kRange[0] + (kRange[1] - kRange[0]) * k / 1000.0;
      double want[3], got[3];
      ctf->GetColor(x, want);
      tf.ColorAt(x, got);
      for (int c = 0; c < 3; ++c)
      {
        EXPECT_NEAR(got[c], want[c], 1e-12) << x;
      }
      EXPECT_NEAR(tf.OpacityAt(x), p->GetScalarOpacity(0)->GetValue(x), 1e-12) << x;
    }
  }
  // The same map in RGB space with a non-default midpoint is resampled.
  vtkColorTransferFunction* ctf = p->GetRGBTransferFunction(0);
  double node[6];
  ctf->GetNodeValue(0, node);
  node[4] = 0.3;
  ctf->SetNodeValue(0, node);
  cq::TransferFunction tf;
  std::string err;
  ASSERT_TRUE(
    vtkCurvedQuadraticTransferFunction::Convert(p, kRange, kDiagonal, tf, err, 1.0, 1e-6));
  EXPECT_GT(tf.ColorX.size(), 64u);
}

} // namespace
