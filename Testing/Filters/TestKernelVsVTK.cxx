// SPDX-License-Identifier: BSD-3-Clause
// The kernel's element mathematics against VTK's own quadratic tetrahedron:
// the same shape functions and Jacobian, and an inversion that is exact where
// vtkQuadraticTetra::EvaluatePosition stops at about 1e-5.
#include "cqElement.h"

#include "vtkNew.h"
#include "vtkPoints.h"
#include "vtkQuadraticTetra.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace
{
cq::Vec3 RandomInside(std::mt19937_64& rng)
{
  std::uniform_real_distribution<double> u(0, 1);
  for (;;)
  {
    const cq::Vec3 p(u(rng), u(rng), u(rng));
    if (p.x + p.y + p.z <= 1)
    {
      return p;
    }
  }
}

// A curved element: a regular-ish tet with edge nodes moved by up to 8% of the
// edge length (valid: CheckValidity is asserted).
void RandomCurvedNodes(std::mt19937_64& rng, cq::Vec3 nodes[10])
{
  std::uniform_real_distribution<double> u(-1, 1);
  const cq::Vec3 c[4] = { { 0, 0, 0 }, { 1, 0.1, 0 }, { 0.2, 0.9, 0.1 }, { 0.3, 0.2, 1 } };
  for (int k = 0; k < 4; ++k)
  {
    nodes[k] = c[k];
  }
  for (int e = 0; e < 6; ++e)
  {
    const cq::Vec3 a = c[cq::kTetEdge[e][0]], b = c[cq::kTetEdge[e][1]];
    const double len = cq::Norm(b - a);
    nodes[4 + e] = 0.5 * (a + b) + (0.08 * len) * cq::Vec3(u(rng), u(rng), u(rng));
  }
}
} // namespace

TEST(KernelVsVTK, LagrangeShapeFunctionsEqualVTKs)
{
  std::mt19937_64 rng(7);
  double worst = 0;
  for (int trial = 0; trial < 1000; ++trial)
  {
    const cq::Vec3 p = RandomInside(rng);
    double ours[10], vtk[10];
    cq::LagrangeShapeFunctions(p, ours);
    const double pc[3] = { p.x, p.y, p.z };
    vtkQuadraticTetra::InterpolationFunctions(pc, vtk);
    for (int k = 0; k < 10; ++k)
    {
      worst = std::max(worst, std::abs(ours[k] - vtk[k]));
    }
  }
  // Both are the same low-degree polynomials evaluated in double.
  EXPECT_LT(worst, 1e-14);
}

TEST(KernelVsVTK, JacobianEqualsVTKsFromShapeDerivatives)
{
  std::mt19937_64 rng(11);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial)
  {
    cq::Vec3 nodes[10];
    RandomCurvedNodes(rng, nodes);
    const cq::BezierTet tet = cq::LagrangeToBezier(nodes);
    ASSERT_TRUE(cq::CheckValidity(tet).Valid);
    const cq::Vec3 p = RandomInside(rng);
    const double pc[3] = { p.x, p.y, p.z };
    double d[30];
    vtkQuadraticTetra::InterpolationDerivs(pc, d); // d[r * 10 + i] = dN_i / dr
    const cq::Jacobian J = cq::EvalJacobian(tet, p);
    for (int r = 0; r < 3; ++r)
    {
      cq::Vec3 col;
      for (int i = 0; i < 10; ++i)
      {
        col += d[r * 10 + i] * nodes[i];
      }
      worst = std::max(worst, cq::Norm(col - J.Col[r]));
    }
  }
  EXPECT_LT(worst, 1e-13);
}

TEST(KernelVsVTK, InversionIsExactWhereVTKIsNot)
{
  std::mt19937_64 rng(13);
  double oursWorst = 0, vtkWorst = 0;
  int vtkInside = 0;
  vtkNew<vtkQuadraticTetra> cell;
  for (int trial = 0; trial < 300; ++trial)
  {
    cq::Vec3 nodes[10];
    RandomCurvedNodes(rng, nodes);
    for (int k = 0; k < 10; ++k)
    {
      cell->GetPoints()->SetPoint(k, nodes[k].x, nodes[k].y, nodes[k].z);
      cell->GetPointIds()->SetId(k, k);
    }
    const cq::BezierTet tet = cq::LagrangeToBezier(nodes);
    const cq::Vec3 p = RandomInside(rng);
    const cq::Vec3 x = cq::EvalPosition(tet, p);
    const cq::InverseResult r = cq::Invert(tet, x);
    ASSERT_EQ(r.Status, cq::InverseStatus::Inside);
    oursWorst = std::max(oursWorst, cq::Norm(r.Uvw - p));
    double xp[3] = { x.x, x.y, x.z }, closest[3], pc[3], dist2, w[10];
    int subId = 0;
    if (cell->EvaluatePosition(xp, closest, subId, pc, dist2, w) == 1)
    {
      vtkWorst = std::max(vtkWorst, cq::Norm(cq::Vec3(pc[0], pc[1], pc[2]) - p));
      ++vtkInside;
    }
  }
  std::cout << "parameter error: ours " << oursWorst << ", vtkQuadraticTetra " << vtkWorst
            << " (inside for " << vtkInside << " of 300 inside points)\n";
  EXPECT_LT(oursWorst, 1e-12);
  // VTK 9.1's Newton stops at a 1e-6-scale tolerance (1.5e-5 here): the
  // comparison the test's name states, and a check that VTK was exercised.
  EXPECT_GT(vtkInside, 250);
  EXPECT_GT(vtkWorst, 1e3 * std::max(oursWorst, 1e-16));
}
