// SPDX-License-Identifier: BSD-3-Clause
// A finalized cq::TransferFunction from literal node lists, for the kernel
// tests (TestIntegrate, TestRayTrace).
#ifndef cqTestTransferFunction_h
#define cqTestTransferFunction_h

#include "cqTransferFunction.h"

#include <gtest/gtest.h>

#include <vector>

namespace cqtest
{
/// Opacity nodes (ox, oa), unit distance, colour nodes (cx; r, g, b); the
/// default colour is one constant (0.2, 0.4, 0.6). Finalize() is expected to
/// succeed (a failure is reported at the caller's test).
inline cq::TransferFunction SimpleTF(std::vector<double> ox, std::vector<double> oa,
  double unit = 1.0, std::vector<double> cx = { 0.5 }, std::vector<double> r = { 0.2 },
  std::vector<double> g = { 0.4 }, std::vector<double> b = { 0.6 })
{
  cq::TransferFunction tf;
  tf.OpacityX = ox;
  tf.Opacity = oa;
  tf.ColorX = cx;
  tf.R = r;
  tf.G = g;
  tf.B = b;
  tf.UnitDistance = unit;
  EXPECT_TRUE(tf.Finalize());
  return tf;
}
} // namespace cqtest

#endif
