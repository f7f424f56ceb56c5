// SPDX-License-Identifier: BSD-3-Clause
// Tests of cqElement.h: conversions, evaluation, faces, det J in Bezier form,
// validity proof, classification and inversion. Seeded property tests plus pinned
// regressions with literal coordinates.
#include "cqElement.h"
#include "cqElementOracles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

using namespace cq;

namespace
{

using Rng = std::mt19937_64;

double Uniform(Rng& rng, double a, double b)
{
  return std::uniform_real_distribution<double>(a, b)(rng);
}

Vec3 RandomInBall(Rng& rng, double radius)
{
  for (;;)
  {
    const Vec3 p(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
    if (Dot(p, p) <= 1.0)
    {
      return radius * p;
    }
  }
}

/// Uniform point of the reference tet (all weights >= margin).
Vec3 RandomUvwInside(Rng& rng, double margin = 0.0)
{
  for (;;)
  {
    const Vec3 p(Uniform(rng, 0, 1), Uniform(rng, 0, 1), Uniform(rng, 0, 1));
    double l[4];
    BarycentricWeights(p, l);
    if (*std::min_element(l, l + 4) >= margin)
    {
      return p;
    }
  }
}

/// Rotation matrix rows from a random unit quaternion.
void RandomRotation(Rng& rng, Vec3 R[3])
{
  std::normal_distribution<double> n;
  double q[4] = { n(rng), n(rng), n(rng), n(rng) };
  const double s = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q)
  {
    c *= s;
  }
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = Vec3(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y));
  R[1] = Vec3(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x));
  R[2] = Vec3(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y));
}

/// Positively oriented regular tet with unit edges, centred at the origin.
void RegularTet(Vec3 c[4])
{
  const double s = 1.0 / (2.0 * std::sqrt(2.0));
  c[0] = s * Vec3(1, 1, 1);
  c[1] = s * Vec3(-1, 1, -1);
  c[2] = s * Vec3(1, -1, -1);
  c[3] = s * Vec3(-1, -1, 1);
  if (Det3(c[1] - c[0], c[2] - c[0], c[3] - c[0]) < 0)
  {
    std::swap(c[1], c[2]);
  }
}

/// Nodal (Lagrange) element: a rotated regular tet (corners jittered by 5%) with edge
/// nodes moved off their midpoints by up to `perturb` edge lengths.
void RandomCurvedNodal(Rng& rng, double perturb, Vec3 nodal[10])
{
  Vec3 c[4];
  RegularTet(c);
  Vec3 R[3];
  RandomRotation(rng, R);
  for (int k = 0; k < 4; ++k)
  {
    const Vec3 p = c[k] + RandomInBall(rng, 0.05);
    nodal[k] = Vec3(Dot(R[0], p), Dot(R[1], p), Dot(R[2], p));
  }
  for (int e = 0; e < 6; ++e)
  {
    const Vec3& a = nodal[kTetEdge[e][0]];
    const Vec3& b = nodal[kTetEdge[e][1]];
    nodal[4 + e] = 0.5 * (a + b) + RandomInBall(rng, perturb * Norm(b - a));
  }
}

BezierTet RandomCurvedTet(Rng& rng, double perturb)
{
  Vec3 nodal[10];
  RandomCurvedNodal(rng, perturb, nodal);
  return LagrangeToBezier(nodal);
}

/// Strongly curved (edge nodes moved by up to `perturb` edge lengths) but proven valid:
/// the 15% ball sometimes folds an element, those are drawn again.
BezierTet RandomValidCurvedTet(Rng& rng, double perturb = 0.15)
{
  for (;;)
  {
    const BezierTet b = RandomCurvedTet(rng, perturb);
    if (CheckValidity(b).Valid)
    {
      return b;
    }
  }
}

/// Parameter coordinates of the 10 nodes.
Vec3 NodeUvw(int n)
{
  static const Vec3 corners[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  if (n < 4)
  {
    return corners[n];
  }
  return 0.5 * (corners[kTetEdge[n - 4][0]] + corners[kTetEdge[n - 4][1]]);
}

Vec3 UvwFromBary(const double l[4])
{
  return Vec3(l[1], l[2], l[3]);
}

double MinBary(const Vec3& uvw)
{
  double l[4];
  BarycentricWeights(uvw, l);
  return *std::min_element(l, l + 4);
}

double MaxDiff(const Vec3& a, const Vec3& b)
{
  const Vec3 d = a - b;
  return std::max(std::fabs(d.x), std::max(std::fabs(d.y), std::fabs(d.z)));
}

/// Minimum of det J sampled on a barycentric grid of spacing 1/n, then refined by
/// zooming grids around the best point (independent of CheckValidity).
double SampledMinDet(const BezierTet& b, int n = 24)
{
  double best = 1e300;
  Vec3 arg;
  for (int i = 0; i <= n; ++i)
  {
    for (int j = 0; i + j <= n; ++j)
    {
      for (int k = 0; i + j + k <= n; ++k)
      {
        const Vec3 p(double(i) / n, double(j) / n, double(k) / n);
        const double d = Det(EvalJacobian(b, p));
        if (d < best)
        {
          best = d;
          arg = p;
        }
      }
    }
  }
  double h = 1.0 / n;
  for (int level = 0; level < 30; ++level)
  {
    const Vec3 c = arg;
    for (int i = -4; i <= 4; ++i)
    {
      for (int j = -4; j <= 4; ++j)
      {
        for (int k = -4; k <= 4; ++k)
        {
          Vec3 p = c + (h / 4) * Vec3(i, j, k);
          p.x = std::max(p.x, 0.0);
          p.y = std::max(p.y, 0.0);
          p.z = std::max(p.z, 0.0);
          const double s = p.x + p.y + p.z;
          if (s > 1.0)
          {
            p = (1.0 / s) * p;
          }
          const double d = Det(EvalJacobian(b, p));
          if (d < best)
          {
            best = d;
            arg = p;
          }
        }
      }
    }
    h *= 0.5;
  }
  return best;
}

/// Reference inverse in long double (independent, plain Newton from a close start).
struct LVec
{
  long double v[3];
};

LVec ReferenceInverse(const Vec3 d[10], const Vec3& xl, const Vec3& start)
{
  long double u[3] = { start.x, start.y, start.z };
  for (int it = 0; it < 30; ++it)
  {
    const long double l[4] = { 1.0L - u[0] - u[1] - u[2], u[0], u[1], u[2] };
    long double B[10];
    long double dB[3][10];
    for (int k = 0; k < 4; ++k)
    {
      B[k] = l[k] * l[k];
    }
    for (int e = 0; e < 6; ++e)
    {
      B[4 + e] = 2.0L * l[kTetEdge[e][0]] * l[kTetEdge[e][1]];
    }
    for (int a = 0; a < 3; ++a)
    {
      for (int k = 0; k < 4; ++k)
      {
        dB[a][k] = 2.0L * l[k] * kTetBaryGradient[k][a];
      }
      for (int e = 0; e < 6; ++e)
      {
        const int i = kTetEdge[e][0], j = kTetEdge[e][1];
        dB[a][4 + e] = 2.0L * (kTetBaryGradient[i][a] * l[j] + l[i] * kTetBaryGradient[j][a]);
      }
    }
    long double r[3] = { -(long double)xl.x, -(long double)xl.y, -(long double)xl.z };
    long double J[3][3] = {};
    for (int i = 1; i < 10; ++i)
    {
      for (int c = 0; c < 3; ++c)
      {
        r[c] += B[i] * (long double)d[i][c];
        for (int a = 0; a < 3; ++a)
        {
          J[c][a] += dB[a][i] * (long double)d[i][c];
        }
      }
    }
    // Cramer in long double.
    auto det3 = [](long double m[3][3])
    {
      return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
        m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
        m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    const long double D = det3(J);
    for (int a = 0; a < 3; ++a)
    {
      long double M[3][3];
      for (int rr = 0; rr < 3; ++rr)
      {
        for (int cc = 0; cc < 3; ++cc)
        {
          M[rr][cc] = cc == a ? r[rr] : J[rr][cc];
        }
      }
      u[a] -= det3(M) / D;
    }
  }
  return LVec{ { u[0], u[1], u[2] } };
}

double MaxDiffL(const Vec3& a, const LVec& b)
{
  double m = 0;
  for (int c = 0; c < 3; ++c)
  {
    m = std::max(m, (double)std::fabs((long double)a[c] - b.v[c]));
  }
  return m;
}

BezierTet Transformed(const BezierTet& b, const Vec3& offset, double scale)
{
  BezierTet r;
  for (int i = 0; i < 10; ++i)
  {
    r.P[i] = offset + scale * b.P[i];
  }
  return r;
}

} // namespace

//------------------------------------------------------------------------------
// Conversions
//------------------------------------------------------------------------------

TEST(Conversion, LagrangeBezierRoundTripGeometry)
{
  Rng rng(101);
  for (int n = 0; n < 200; ++n)
  {
    Vec3 nodal[10];
    RandomCurvedNodal(rng, 0.2, nodal);
    const Vec3 offset = RandomInBall(rng, 1e6);
    for (Vec3& p : nodal)
    {
      p += offset;
    }
    const BezierTet b = LagrangeToBezier(nodal);
    Vec3 back[10];
    BezierToLagrange(b, back);
    for (int i = 0; i < 10; ++i)
    {
      // Round-off of a point at 1e6: a few ulps (2.3e-10 each).
      EXPECT_LE(MaxDiff(back[i], nodal[i]), 1e-9) << "node " << i;
    }
    // The Bezier element interpolates the nodes (checked in local coordinates).
    for (int i = 0; i < 10; ++i)
    {
      EXPECT_LE(MaxDiff(EvalPosition(b, NodeUvw(i)) - offset, nodal[i] - offset), 1e-9);
    }
  }
}

TEST(Conversion, PinnedFormula)
{
  Vec3 nodal[10] = { Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 2, 0), Vec3(0, 0, 2), Vec3(1, 0.5, 0),
    Vec3(1, 1, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1) };
  const BezierTet b = LagrangeToBezier(nodal);
  // b_01 = 2 (1, 0.5, 0) - ((0,0,0) + (2,0,0)) / 2 = (1, 1, 0).
  EXPECT_DOUBLE_EQ(b.P[4].x, 1.0);
  EXPECT_DOUBLE_EQ(b.P[4].y, 1.0);
  EXPECT_DOUBLE_EQ(b.P[4].z, 0.0);
  for (int i = 5; i < 10; ++i)
  {
    EXPECT_LE(MaxDiff(b.P[i], nodal[i]), 1e-15) << "straight edge " << i;
  }
}

TEST(Conversion, FieldRoundTrip)
{
  Rng rng(202);
  const int nc = 3;
  for (int n = 0; n < 200; ++n)
  {
    double nodal[10 * nc], bez[10 * nc], back[10 * nc];
    for (double& f : nodal)
    {
      f = Uniform(rng, -5, 5);
    }
    LagrangeToBezierField(nodal, nc, bez);
    BezierToLagrangeField(bez, nc, back);
    for (int i = 0; i < 10 * nc; ++i)
    {
      EXPECT_NEAR(back[i], nodal[i], 1e-14);
    }
    for (int i = 0; i < 10; ++i)
    {
      double out[nc];
      EvalField(bez, nc, NodeUvw(i), out);
      for (int c = 0; c < nc; ++c)
      {
        EXPECT_NEAR(out[c], nodal[i * nc + c], 1e-14);
      }
    }
    // Scalar path == component 0 of the field path.
    double s0[10];
    for (int i = 0; i < 10; ++i)
    {
      s0[i] = bez[i * nc];
    }
    const Vec3 p = RandomUvwInside(rng);
    double out[nc];
    EvalField(bez, nc, p, out);
    EXPECT_NEAR(EvalScalar(s0, p), out[0], 1e-14);
  }
}

TEST(Conversion, LinearTet)
{
  Rng rng(303);
  for (int n = 0; n < 50; ++n)
  {
    Vec3 c[4];
    for (Vec3& p : c)
    {
      p = RandomInBall(rng, 3.0);
    }
    const BezierTet b = LinearTetToBezier(c);
    double f4[4 * 2];
    for (double& f : f4)
    {
      f = Uniform(rng, -1, 1);
    }
    double f10[10 * 2];
    LinearTetFieldToBezier(f4, 2, f10);
    const Vec3 p = RandomUvwInside(rng);
    double l[4];
    BarycentricWeights(p, l);
    const Vec3 affine = l[0] * c[0] + l[1] * c[1] + l[2] * c[2] + l[3] * c[3];
    EXPECT_LE(MaxDiff(EvalPosition(b, p), affine), 1e-14);
    double out[2];
    EvalField(f10, 2, p, out);
    for (int k = 0; k < 2; ++k)
    {
      const double lin = l[0] * f4[k] + l[1] * f4[2 + k] + l[2] * f4[4 + k] + l[3] * f4[6 + k];
      EXPECT_NEAR(out[k], lin, 1e-14);
    }
    EXPECT_TRUE(Classify(b).LinearEdge);
  }
}

//------------------------------------------------------------------------------
// Basis functions
//------------------------------------------------------------------------------

TEST(Basis, PartitionOfUnity)
{
  Rng rng(404);
  for (int n = 0; n < 1000; ++n)
  {
    const Vec3 p(Uniform(rng, -1, 2), Uniform(rng, -1, 2), Uniform(rng, -1, 2));
    double B[10], N[10], dB[3][10];
    BernsteinBasis(p, B);
    LagrangeShapeFunctions(p, N);
    BernsteinDerivatives(p, dB);
    double sb = 0, sn = 0, sd[3] = { 0, 0, 0 };
    for (int i = 0; i < 10; ++i)
    {
      sb += B[i];
      sn += N[i];
      for (int a = 0; a < 3; ++a)
      {
        sd[a] += dB[a][i];
      }
    }
    EXPECT_NEAR(sb, 1.0, 1e-13);
    EXPECT_NEAR(sn, 1.0, 1e-13);
    for (int a = 0; a < 3; ++a)
    {
      EXPECT_NEAR(sd[a], 0.0, 1e-13);
    }
  }
}

TEST(Basis, LagrangeNodalProperty)
{
  for (int j = 0; j < 10; ++j)
  {
    double N[10];
    LagrangeShapeFunctions(NodeUvw(j), N);
    for (int i = 0; i < 10; ++i)
    {
      EXPECT_NEAR(N[i], i == j ? 1.0 : 0.0, 1e-15) << "N_" << i << " at node " << j;
    }
  }
}

TEST(Basis, PinnedValues)
{
  // uvw = (0.1, 0.2, 0.3): l = (0.4, 0.1, 0.2, 0.3).
  double N[10], B[10];
  LagrangeShapeFunctions(Vec3(0.1, 0.2, 0.3), N);
  BernsteinBasis(Vec3(0.1, 0.2, 0.3), B);
  const double expectN[10] = { -0.08, -0.08, -0.12, -0.12, 0.16, 0.08, 0.32, 0.48, 0.12, 0.24 };
  const double expectB[10] = { 0.16, 0.01, 0.04, 0.09, 0.08, 0.04, 0.16, 0.24, 0.06, 0.12 };
  for (int i = 0; i < 10; ++i)
  {
    EXPECT_NEAR(N[i], expectN[i], 1e-15);
    EXPECT_NEAR(B[i], expectB[i], 1e-15);
  }
}

TEST(Basis, BezierEqualsNodalInterpolation)
{
  Rng rng(505);
  for (int n = 0; n < 200; ++n)
  {
    Vec3 nodal[10];
    RandomCurvedNodal(rng, 0.25, nodal);
    const BezierTet b = LagrangeToBezier(nodal);
    double fn[10], fb[10];
    for (double& f : fn)
    {
      f = Uniform(rng, -1, 1);
    }
    LagrangeToBezierField(fn, 1, fb);
    for (int k = 0; k < 5; ++k)
    {
      const Vec3 p(Uniform(rng, -0.5, 1.5), Uniform(rng, -0.5, 1.5), Uniform(rng, -0.5, 1.5));
      double N[10];
      LagrangeShapeFunctions(p, N);
      Vec3 x;
      double f = 0;
      for (int i = 0; i < 10; ++i)
      {
        x += N[i] * nodal[i];
        f += N[i] * fn[i];
      }
      EXPECT_LE(MaxDiff(EvalPosition(b, p), x), 1e-13);
      EXPECT_NEAR(EvalScalar(fb, p), f, 1e-13);
    }
  }
}

//------------------------------------------------------------------------------
// Derivatives
//------------------------------------------------------------------------------

TEST(Derivatives, JacobianAndFieldGradientFiniteDifference)
{
  Rng rng(606);
  // Central differences are exact for quadratics up to round-off ~ eps / h.
  const double h = 1e-4;
  for (int n = 0; n < 200; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.2);
    double f[10];
    for (double& v : f)
    {
      v = Uniform(rng, -1, 1);
    }
    const Vec3 p = RandomUvwInside(rng);
    const Jacobian J = EvalJacobian(b, p);
    const Vec3 g = EvalScalarGradientParam(f, p);
    for (int a = 0; a < 3; ++a)
    {
      Vec3 e;
      e[a] = h;
      const Vec3 fd = (1.0 / (2 * h)) * (EvalPosition(b, p + e) - EvalPosition(b, p - e));
      EXPECT_LE(MaxDiff(J.Col[a], fd), 1e-10);
      const double fdf = (EvalScalar(f, p + e) - EvalScalar(f, p - e)) / (2 * h);
      EXPECT_NEAR(g[a], fdf, 1e-10);
    }
  }
}

TEST(Derivatives, PhysicalGradient)
{
  Rng rng(707);
  for (int n = 0; n < 100; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    double f[10];
    for (double& v : f)
    {
      v = Uniform(rng, -1, 1);
    }
    const Vec3 p = RandomUvwInside(rng, 0.05);
    const Vec3 G = EvalScalarGradient(b, f, p);
    // J^T G == df/duvw (the defining identity).
    const Jacobian J = EvalJacobian(b, p);
    const Vec3 g = EvalScalarGradientParam(f, p);
    for (int a = 0; a < 3; ++a)
    {
      EXPECT_NEAR(Dot(J.Col[a], G), g[a], 1e-12);
    }
    // Central difference in physical space through the inverse map (O(h^2) error).
    const Vec3 x = EvalPosition(b, p);
    const double h = 1e-5;
    for (int c = 0; c < 3; ++c)
    {
      Vec3 e;
      e[c] = h;
      const InverseResult ip = Invert(b, x + e, &p);
      const InverseResult im = Invert(b, x - e, &p);
      ASSERT_NE(ip.Status, InverseStatus::Failed);
      ASSERT_NE(im.Status, InverseStatus::Failed);
      const double fd = (EvalScalar(f, ip.Uvw) - EvalScalar(f, im.Uvw)) / (2 * h);
      EXPECT_NEAR(G[c], fd, 1e-6 * (1 + std::fabs(G[c])));
    }
  }
}

TEST(Derivatives, SolveJacobian)
{
  Jacobian J;
  J.Col[0] = Vec3(2, 0, 1);
  J.Col[1] = Vec3(1, 3, 0);
  J.Col[2] = Vec3(0, 1, 4);
  const Vec3 xTrue(0.5, -1.25, 2.0);
  const Vec3 rhs = xTrue.x * J.Col[0] + xTrue.y * J.Col[1] + xTrue.z * J.Col[2];
  Vec3 x;
  ASSERT_TRUE(SolveJacobian(J, rhs, x));
  EXPECT_LE(MaxDiff(x, xTrue), 1e-15);
  // Singular (third column = sum of the first two) and tiny-but-regular scaling.
  Jacobian S = J;
  S.Col[2] = J.Col[0] + J.Col[1];
  EXPECT_FALSE(SolveJacobian(S, rhs, x));
  Jacobian T;
  for (int a = 0; a < 3; ++a)
  {
    T.Col[a] = 1e-200 * J.Col[a];
  }
  ASSERT_TRUE(SolveJacobian(T, 1e-200 * rhs, x));
  EXPECT_LE(MaxDiff(x, xTrue), 1e-14);
  Jacobian Z;
  EXPECT_FALSE(SolveJacobian(Z, rhs, x));
}

//------------------------------------------------------------------------------
// Faces
//------------------------------------------------------------------------------

TEST(Faces, ParamConsistency)
{
  Rng rng(808);
  for (int n = 0; n < 100; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.25);
    for (int f = 0; f < 4; ++f)
    {
      const BezierTri tri = FaceOf(b, f);
      for (int k = 0; k < 3; ++k)
      {
        EXPECT_LE(MaxDiff(tri.P[k], b.P[kTetFace[f][k]]), 0.0);
      }
      for (int k = 0; k < 5; ++k)
      {
        const double s = Uniform(rng, 0, 1);
        const double t = Uniform(rng, 0, 1 - s);
        const Vec3 uvw = FaceParamToTet(f, s, t);
        EXPECT_LE(MaxDiff(EvalPosition(b, uvw), EvalTri(tri, s, t)), 1e-14);
        // The face point has the opposite corner's weight 0.
        double l[4];
        BarycentricWeights(uvw, l);
        const int opp = 6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2];
        EXPECT_NEAR(l[opp], 0.0, 1e-15);
        // Triangle partials == tet Jacobian applied to d uvw / d(s, t).
        Vec3 dS, dT;
        EvalTriDerivs(tri, s, t, dS, dT);
        const Jacobian J = EvalJacobian(b, uvw);
        const Vec3 us = FaceParamToTet(f, 1, 0) - FaceParamToTet(f, 0, 0);
        const Vec3 ut = FaceParamToTet(f, 0, 1) - FaceParamToTet(f, 0, 0);
        const Vec3 js = us.x * J.Col[0] + us.y * J.Col[1] + us.z * J.Col[2];
        const Vec3 jt = ut.x * J.Col[0] + ut.y * J.Col[1] + ut.z * J.Col[2];
        EXPECT_LE(MaxDiff(dS, js), 1e-13);
        EXPECT_LE(MaxDiff(dT, jt), 1e-13);
        // And against central differences (exact for a quadratic up to round-off).
        const double h = 1e-4;
        const Vec3 fdS = (1.0 / (2 * h)) * (EvalTri(tri, s + h, t) - EvalTri(tri, s - h, t));
        const Vec3 fdT = (1.0 / (2 * h)) * (EvalTri(tri, s, t + h) - EvalTri(tri, s, t - h));
        EXPECT_LE(MaxDiff(dS, fdS), 1e-10);
        EXPECT_LE(MaxDiff(dT, fdT), 1e-10);
      }
    }
  }
}

TEST(Faces, OutwardStraight)
{
  // Reference tet: T is the identity; the outward normals are known exactly.
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  const BezierTet b = LinearTetToBezier(c);
  ASSERT_GT(Det(EvalJacobian(b, Vec3(0.25, 0.25, 0.25))), 0.0);
  const Vec3 expected[4] = { Vec3(0, -1, 0), Normalized(Vec3(1, 1, 1)), Vec3(-1, 0, 0),
    Vec3(0, 0, -1) };
  for (int f = 0; f < 4; ++f)
  {
    Vec3 dS, dT;
    EvalTriDerivs(FaceOf(b, f), 1.0 / 3, 1.0 / 3, dS, dT);
    EXPECT_LE(MaxDiff(Normalized(Cross(dS, dT)), expected[f]), 1e-15) << "face " << f;
  }
  // Random positive straight tets: normal at the centroid points away from the
  // opposite vertex.
  Rng rng(909);
  for (int n = 0; n < 100; ++n)
  {
    Vec3 q[4];
    for (Vec3& p : q)
    {
      p = RandomInBall(rng, 1);
    }
    if (Det3(q[1] - q[0], q[2] - q[0], q[3] - q[0]) < 0)
    {
      std::swap(q[0], q[1]);
    }
    const BezierTet t = LinearTetToBezier(q);
    for (int f = 0; f < 4; ++f)
    {
      const int opp = 6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2];
      Vec3 dS, dT;
      const BezierTri tri = FaceOf(t, f);
      EvalTriDerivs(tri, 1.0 / 3, 1.0 / 3, dS, dT);
      EXPECT_GT(Dot(Cross(dS, dT), EvalTri(tri, 1.0 / 3, 1.0 / 3) - q[opp]), 0.0);
    }
  }
}

TEST(Faces, OutwardCurved)
{
  Rng rng(1010);
  for (int n = 0; n < 100; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.1);
    for (int f = 0; f < 4; ++f)
    {
      const int opp = 6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2];
      const BezierTri tri = FaceOf(b, f);
      Vec3 dS, dT;
      EvalTriDerivs(tri, 1.0 / 3, 1.0 / 3, dS, dT);
      const Vec3 nrm = Cross(dS, dT);
      const Vec3 c = EvalTri(tri, 1.0 / 3, 1.0 / 3);
      EXPECT_GT(Dot(nrm, c - b.P[opp]), 0.0);
      // Stronger: the image of the inward parameter direction (towards the opposite
      // corner) has a negative component along the normal, at several face points.
      for (int k = 0; k < 5; ++k)
      {
        const double s = Uniform(rng, 0, 1);
        const double t = Uniform(rng, 0, 1 - s);
        EvalTriDerivs(tri, s, t, dS, dT);
        const Vec3 uvw = FaceParamToTet(f, s, t);
        const Jacobian J = EvalJacobian(b, uvw);
        const Vec3 in = NodeUvw(opp) - uvw;
        const Vec3 jin = in.x * J.Col[0] + in.y * J.Col[1] + in.z * J.Col[2];
        EXPECT_LT(Dot(Cross(dS, dT), jin), 0.0);
      }
    }
  }
}

//------------------------------------------------------------------------------
// det J in Bezier form
//------------------------------------------------------------------------------

TEST(DetJ, CoefficientsMatchJacobian)
{
  Rng rng(1111);
  for (int n = 0; n < 200; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.4);
    const DetJBezier c = DetJacobianBezier(b);
    double scale = 0;
    for (double v : c.C)
    {
      scale = std::max(scale, std::fabs(v));
    }
    for (int k = 0; k < 4; ++k)
    {
      EXPECT_NEAR(c.C[k], Det(EvalJacobian(b, NodeUvw(k))), 1e-12 * scale);
    }
    for (int k = 0; k < 10; ++k)
    {
      const Vec3 p(Uniform(rng, -0.5, 1.5), Uniform(rng, -0.5, 1.5), Uniform(rng, -0.5, 1.5));
      const double ref = Det(EvalJacobian(b, p));
      EXPECT_NEAR(EvalDetJBezier(c, p), ref, 1e-12 * scale * (1 + std::fabs(ref) / scale));
      double l[4];
      BarycentricWeights(p, l);
      EXPECT_NEAR(BlossomDetJ(c, l, l, l), ref, 1e-12 * scale * (1 + std::fabs(ref) / scale));
    }
  }
}

TEST(DetJ, AffineTetHasConstantCoefficients)
{
  // Pinned: corners (0,0,0), (2,0,0), (0,3,0), (0,0,4): det J = 24 everywhere.
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 3, 0), Vec3(0, 0, 4) };
  const DetJBezier d = DetJacobianBezier(LinearTetToBezier(c));
  for (int g = 0; g < 20; ++g)
  {
    EXPECT_NEAR(d.C[g], 24.0, 1e-13) << "coefficient " << g;
  }
}

TEST(DetJ, BlossomSubdivisionReproducesPolynomial)
{
  // Coefficients over a sub-tet from the blossom define the same cubic there.
  Rng rng(1212);
  for (int n = 0; n < 50; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.3);
    const DetJBezier c = DetJacobianBezier(b);
    double q[4][4];
    for (auto& qk : q)
    {
      const Vec3 p = RandomUvwInside(rng);
      BarycentricWeights(p, qk);
    }
    DetJBezier sub;
    for (int g = 0; g < 20; ++g)
    {
      const int* a = detail::kDetJ.Args[g];
      sub.C[g] = BlossomDetJ(c, q[a[0]], q[a[1]], q[a[2]]);
    }
    for (int k = 0; k < 5; ++k)
    {
      double m[4];
      BarycentricWeights(RandomUvwInside(rng), m);
      double l[4] = { 0, 0, 0, 0 };
      for (int i = 0; i < 4; ++i)
      {
        for (int j = 0; j < 4; ++j)
        {
          l[j] += m[i] * q[i][j];
        }
      }
      EXPECT_NEAR(EvalDetJBezierBary(sub, m), EvalDetJBezierBary(c, l), 1e-12);
    }
  }
}

//------------------------------------------------------------------------------
// Validity
//------------------------------------------------------------------------------

TEST(Validity, SplitTilesParent)
{
  // The 8 children of the red refinement tile the parent: volumes add up, and every
  // random point of the parent lies in exactly one child (away from shared faces).
  Rng rng(1300);
  auto volume = [](const double q[4][4])
  {
    const Vec3 a(q[1][1] - q[0][1], q[1][2] - q[0][2], q[1][3] - q[0][3]);
    const Vec3 b(q[2][1] - q[0][1], q[2][2] - q[0][2], q[2][3] - q[0][3]);
    const Vec3 c(q[3][1] - q[0][1], q[3][2] - q[0][2], q[3][3] - q[0][3]);
    return std::fabs(Det3(a, b, c)) / 6;
  };
  for (int n = 0; n < 50; ++n)
  {
    double Q[4][4];
    for (auto& qk : Q)
    {
      BarycentricWeights(RandomUvwInside(rng), qk);
    }
    double kids[8][4][4];
    detail::SplitParamTet(Q, kids);
    double sum = 0;
    for (auto& kid : kids)
    {
      const double v = volume(kid);
      EXPECT_GT(v, volume(Q) / 8 * 1e-3);
      sum += v;
    }
    EXPECT_NEAR(sum, volume(Q), 1e-14);
    for (int k = 0; k < 20; ++k)
    {
      double m[4];
      BarycentricWeights(RandomUvwInside(rng), m);
      double p[4] = { 0, 0, 0, 0 };
      for (int i = 0; i < 4; ++i)
      {
        for (int c = 0; c < 4; ++c)
        {
          p[c] += m[i] * Q[i][c];
        }
      }
      int inside = 0;
      for (auto& kid : kids)
      {
        // Weights of p relative to the child (solve in uvw).
        Jacobian A;
        for (int a = 0; a < 3; ++a)
        {
          A.Col[a] =
            Vec3(kid[a + 1][1] - kid[0][1], kid[a + 1][2] - kid[0][2], kid[a + 1][3] - kid[0][3]);
        }
        Vec3 r;
        ASSERT_TRUE(
          SolveJacobian(A, Vec3(p[1] - kid[0][1], p[2] - kid[0][2], p[3] - kid[0][3]), r));
        inside += MinBary(r) > 1e-12 ? 1 : 0;
      }
      EXPECT_EQ(inside, 1);
    }
  }
}

namespace
{
/// Reference tet with b01 += a (0, 1, -1) and b23 += b (1, 0, 0), then mapped by the affine
/// x -> off + A x. Exactly: det J = det A (1 + 4 a b (l0 - l1)(l2 - l3)); the corner values
/// stay det A while the minimum det A (1 - |a b|) sits at edge midpoints (those of edges
/// (0,3) and (1,2) for a b > 0), so the element folds without any corner noticing.
BezierTet TwoEdgeFold(double a, double b, const Jacobian* A = nullptr, const Vec3& off = Vec3())
{
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  BezierTet t = LinearTetToBezier(c);
  t.P[4] += a * Vec3(0, 1, -1);
  t.P[9] += b * Vec3(1, 0, 0);
  if (A)
  {
    for (Vec3& p : t.P)
    {
      p = off + (p.x * A->Col[0] + p.y * A->Col[1] + p.z * A->Col[2]);
    }
  }
  return t;
}

/// The element restricted to the parameter sub-tet with corners q (uvw), re-expressed
/// through its 10 nodal points: exact, since a quadratic composed with an affine map is
/// quadratic.
BezierTet Restrict(const BezierTet& b, const Vec3 q[4])
{
  Vec3 nodal[10];
  for (int k = 0; k < 4; ++k)
  {
    nodal[k] = EvalPosition(b, q[k]);
  }
  for (int e = 0; e < 6; ++e)
  {
    nodal[4 + e] = EvalPosition(b, 0.5 * (q[kTetEdge[e][0]] + q[kTetEdge[e][1]]));
  }
  return LagrangeToBezier(nodal);
}

/// Affine map taking the reference tet to the positive regular tet with unit edges.
Jacobian RegularMap()
{
  Vec3 c[4];
  RegularTet(c);
  Jacobian A;
  for (int k = 0; k < 3; ++k)
  {
    A.Col[k] = c[k + 1] - c[0];
  }
  return A;
}

/// A random curved element as straight corners + s * (curving), for bisection on s.
struct CurvedFamily
{
  BezierTet Straight;
  Vec3 Push[6];
  BezierTet At(double s) const
  {
    BezierTet b = Straight;
    for (int e = 0; e < 6; ++e)
    {
      b.P[4 + e] += s * Push[e];
    }
    return b;
  }
};
} // namespace

TEST(Validity, RandomCurvedElementsAreValid)
{
  // Edge nodes moved by up to 10% of the edge length (in a ball): always valid.
  Rng rng(1313);
  int maxSub = 0;
  for (int n = 0; n < 500; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.10);
    const ValidityResult v = CheckValidity(b);
    EXPECT_TRUE(v.Valid) << "element " << n;
    EXPECT_FALSE(v.Inconclusive);
    EXPECT_GT(v.MinDetLowerBound, 0.0);
    EXPECT_LE(v.MinDetLowerBound, v.MinDetUpperBound);
    maxSub = std::max(maxSub, v.Subdivisions);
    if (n < 50)
    {
      // The certified lower bound is below the (independently) sampled minimum.
      EXPECT_LE(v.MinDetLowerBound, SampledMinDet(b, 12) * (1 + 1e-12));
    }
  }
  std::printf("[ info ] max subdivisions over 500 random elements: %d\n", maxSub);
}

TEST(Validity, AgreesWithSampling)
{
  // Up to 25% of the edge length: a mix of valid and invalid elements. Whenever the
  // sampled minimum is clearly negative the element must be invalid; clearly positive,
  // it must be proven valid.
  Rng rng(1314);
  int valid = 0, invalid = 0;
  for (int n = 0; n < 300; ++n)
  {
    const BezierTet b = RandomCurvedTet(rng, 0.25);
    const double m = SampledMinDet(b, 12);
    const ValidityResult v = CheckValidity(b);
    if (m < 0)
    {
      EXPECT_FALSE(v.Valid) << "element " << n << " sampled min " << m;
      EXPECT_LE(v.MinDetLowerBound, m + 1e-12);
      ++invalid;
    }
    else if (m > 1e-3)
    {
      EXPECT_TRUE(v.Valid) << "element " << n << " sampled min " << m;
      EXPECT_LE(v.MinDetLowerBound, m * (1 + 1e-12));
      ++valid;
    }
  }
  EXPECT_GE(valid, 30);
  EXPECT_GE(invalid, 30);
  std::printf("[ info ] 25%% perturbation: %d valid, %d invalid\n", valid, invalid);
}

TEST(Validity, SwappedCornersInvalid)
{
  Vec3 c[4];
  RegularTet(c);
  std::swap(c[1], c[2]);
  const ValidityResult v = CheckValidity(LinearTetToBezier(c));
  EXPECT_FALSE(v.Valid);
  EXPECT_FALSE(v.Inconclusive);
  EXPECT_LT(v.MinDetUpperBound, 0.0);
  // Same for a curved element with two corners (and their edges) swapped.
  Rng rng(1414);
  BezierTet b = RandomCurvedTet(rng, 0.1);
  ASSERT_TRUE(CheckValidity(b).Valid);
  std::swap(b.P[1], b.P[2]);
  std::swap(b.P[kTetPairSlot[0][1]], b.P[kTetPairSlot[0][2]]);
  std::swap(b.P[kTetPairSlot[1][3]], b.P[kTetPairSlot[2][3]]);
  EXPECT_FALSE(CheckValidity(b).Valid);
  // Degenerate (coplanar corners) and non-finite elements are not valid.
  Vec3 flat[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0) };
  EXPECT_FALSE(CheckValidity(LinearTetToBezier(flat)).Valid);
  BezierTet nan = LinearTetToBezier(c);
  nan.P[5].x = std::nan("");
  EXPECT_FALSE(CheckValidity(nan).Valid);
}

TEST(Validity, FoldedInteriorInvalid)
{
  // Pinned literal element (nodal form): reference tet, node of edge (0,1) at
  // (0.5, 0.75, -0.75) and node of edge (2,3) at (0.75, 0.5, 0.5), i.e. TwoEdgeFold(1.5, 1.5):
  // det J = 1 + 9 (l0 - l1)(l2 - l3), = 1 at the corners, -1.25 at the midpoint of edge (0,3).
  const Vec3 nodal[10] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1),
    Vec3(0.5, 0.75, -0.75), Vec3(0.5, 0.5, 0), Vec3(0, 0.5, 0), Vec3(0, 0, 0.5), Vec3(0.5, 0, 0.5),
    Vec3(0.75, 0.5, 0.5) };
  const BezierTet lit = LagrangeToBezier(nodal);
  const BezierTet fold = TwoEdgeFold(1.5, 1.5);
  for (int i = 0; i < 10; ++i)
  {
    EXPECT_LE(MaxDiff(lit.P[i], fold.P[i]), 1e-15);
  }
  for (int k = 0; k < 4; ++k)
  {
    EXPECT_NEAR(Det(EvalJacobian(lit, NodeUvw(k))), 1.0, 1e-14);
  }
  EXPECT_NEAR(Det(EvalJacobian(lit, Vec3(0, 0, 0.5))), -1.25, 1e-14);
  EXPECT_NEAR(Det(EvalJacobian(lit, Vec3(0.25, 0.25, 0.25))), 1.0, 1e-14);
  EXPECT_LT(SampledMinDet(lit), 0.0);
  const ValidityResult v = CheckValidity(lit);
  EXPECT_FALSE(v.Valid);
  EXPECT_FALSE(v.Inconclusive);
  EXPECT_LT(v.MinDetUpperBound, 0.0);
  EXPECT_LE(v.MinDetLowerBound, -1.25);
  // Mapped to a regular tet far from the origin: still invalid.
  const Jacobian A = RegularMap();
  EXPECT_FALSE(CheckValidity(TwoEdgeFold(1.5, 1.5, &A, Vec3(1e6, 2e6, -3e6))).Valid);
}

TEST(Validity, NearEdgeOfValidityAnalytic)
{
  // TwoEdgeFold(t, t): min det J = det A (1 - t^2), exactly known. The minimum sits on an
  // edge with zero tangential derivative: the hardest case for Bernstein bounds.
  const Jacobian A = RegularMap();
  const double detA = Det(A);
  for (double gap : { 1e-2, 1e-4, 1e-6, 1e-7 })
  {
    for (int mapped = 0; mapped < 2; ++mapped)
    {
      const double t = std::sqrt(1.0 - gap);
      const BezierTet b = mapped ? TwoEdgeFold(t, t, &A, Vec3(1e3, -1e3, 5e2)) : TwoEdgeFold(t, t);
      const double minDet = (mapped ? detA : 1.0) * (1 - t * t);
      const double size3 = std::pow(ElementSize(b), 3);
      const ValidityResult v = CheckValidity(b);
      std::printf("[ info ] min det / size^3 = %.3g: valid %d, subdivisions %d, "
                  "bounds / min = [%.6f, %.6f]\n",
        minDet / size3, v.Valid, v.Subdivisions, v.MinDetLowerBound / minDet,
        v.MinDetUpperBound / minDet);
      EXPECT_TRUE(v.Valid) << "gap " << gap << " mapped " << mapped;
      EXPECT_FALSE(v.Inconclusive);
      EXPECT_GT(v.MinDetLowerBound, 0.0);
      // Coordinates rounded at 1e3 move det J by ~1e-13: absolute slack.
      EXPECT_LE(v.MinDetLowerBound, minDet + 1e-11 * size3);
      EXPECT_GE(v.MinDetUpperBound, minDet - 1e-11 * size3);
      // Just past the edge: min det = -gap det A, a thin negative region.
      const double tn = std::sqrt(1.0 + gap);
      const BezierTet bn =
        mapped ? TwoEdgeFold(tn, tn, &A, Vec3(1e3, -1e3, 5e2)) : TwoEdgeFold(tn, tn);
      const ValidityResult vn = CheckValidity(bn);
      EXPECT_FALSE(vn.Valid) << "gap " << -gap << " mapped " << mapped;
      EXPECT_LE(vn.MinDetLowerBound, -gap * (mapped ? detA : 1.0) * (1 - 1e-6));
    }
  }
}

TEST(Validity, NearEdgeOfValidityBisection)
{
  // Random strongly curved elements that are invalid at full curving: bisect the amount of
  // curving s until the sampled minimum of det J is 1e-6 * size^3, then prove validity.
  Rng rng(1315);
  int tested = 0;
  while (tested < 4)
  {
    Vec3 nodal[10];
    RandomCurvedNodal(rng, 0.25, nodal);
    const BezierTet full = LagrangeToBezier(nodal);
    if (SampledMinDet(full, 12) >= 0)
    {
      continue;
    }
    CurvedFamily fam;
    fam.Straight = LinearTetToBezier(full.P);
    for (int e = 0; e < 6; ++e)
    {
      fam.Push[e] = full.P[4 + e] - fam.Straight.P[4 + e];
    }
    const double size3 = std::pow(ElementSize(full), 3);
    const double goal = 1e-6 * size3;
    double lo = 0, hi = 1;
    for (int i = 0; i < 60; ++i)
    {
      const double m = 0.5 * (lo + hi);
      (SampledMinDet(fam.At(m)) > goal ? lo : hi) = m;
    }
    const BezierTet b = fam.At(lo);
    const double m = SampledMinDet(b);
    ASSERT_GT(m, 0.5 * goal);
    ASSERT_LT(m, 2.0 * goal);
    const ValidityResult v = CheckValidity(b);
    std::printf("[ info ] bisection: min det / size^3 = %.3g, valid %d, subdivisions %d, "
                "bounds / min = [%.6f, %.6f]\n",
      m / size3, v.Valid, v.Subdivisions, v.MinDetLowerBound / m, v.MinDetUpperBound / m);
    EXPECT_TRUE(v.Valid);
    EXPECT_LE(v.MinDetLowerBound, m * (1 + 1e-9));
    EXPECT_GE(v.MinDetUpperBound, m * (1 - 1e-9));
    // And just past: the first s with sampled min <= -1e-6 size^3 is invalid.
    lo = 0;
    hi = 1;
    for (int i = 0; i < 60; ++i)
    {
      const double mm = 0.5 * (lo + hi);
      (SampledMinDet(fam.At(mm)) > -goal ? lo : hi) = mm;
    }
    EXPECT_FALSE(CheckValidity(fam.At(hi)).Valid);
    ++tested;
  }
}

TEST(Validity, NearEdgeOfValidityOffGrid)
{
  // TwoEdgeFold(t, t) restricted to a parameter sub-tet with one edge along the old edge
  // (0,3) from w = 0.1234 to w = 0.9: the minimum (old (0, 0, 0.5)) now sits at a
  // non-dyadic point of an edge with zero tangential derivative, so subdivision corners
  // never hit it and the Bernstein gap must shrink (as h^2) below the minimum itself.
  // det J_new = det Q det J_old, so min det J_new = det Q (1 - t^2) exactly.
  const Vec3 q[4] = { Vec3(0, 0, 0.1234), Vec3(0.3, 0, 0.2), Vec3(0, 0.3, 0.2), Vec3(0, 0, 0.9) };
  const double detQ = Det3(q[1] - q[0], q[2] - q[0], q[3] - q[0]);
  for (double gap : { 1e-2, 1e-4, 1e-5, 1e-6 })
  {
    const double t = std::sqrt(1.0 - gap);
    const BezierTet b = Restrict(TwoEdgeFold(t, t), q);
    const double minDet = detQ * (1 - t * t);
    const double size3 = std::pow(ElementSize(b), 3);
    const ValidityResult v = CheckValidity(b);
    std::printf("[ info ] off-grid min det / size^3 = %.3g: valid %d, subdivisions %d, "
                "bounds / min = [%.6f, %.6f]\n",
      minDet / size3, v.Valid, v.Subdivisions, v.MinDetLowerBound / minDet,
      v.MinDetUpperBound / minDet);
    EXPECT_TRUE(v.Valid) << "gap " << gap;
    EXPECT_FALSE(v.Inconclusive);
    EXPECT_GT(v.MinDetLowerBound, 0.0);
    EXPECT_LE(v.MinDetLowerBound, minDet + 1e-13 * size3);
    EXPECT_GE(v.MinDetUpperBound, minDet - 1e-13 * size3);
    const double tn = std::sqrt(1.0 + gap);
    const ValidityResult vn = CheckValidity(Restrict(TwoEdgeFold(tn, tn), q));
    EXPECT_FALSE(vn.Valid) << "gap " << -gap;
    std::printf("[ info ] off-grid min det / size^3 = %.3g: inconclusive %d, subdivisions %d\n",
      -detQ * gap / size3, vn.Inconclusive, vn.Subdivisions);
  }
}

TEST(Validity, BudgetGivesInconclusive)
{
  // A valid element that needs several subdivisions, denied them: "not proven valid".
  const Vec3 q[4] = { Vec3(0, 0, 0.1234), Vec3(0.3, 0, 0.2), Vec3(0, 0.3, 0.2), Vec3(0, 0, 0.9) };
  const double t = std::sqrt(1.0 - 1e-6);
  const BezierTet b = Restrict(TwoEdgeFold(t, t), q);
  const ValidityResult full = CheckValidity(b);
  ASSERT_TRUE(full.Valid);
  ASSERT_GT(full.Subdivisions, 5);
  const ValidityResult v = CheckValidity(b, 0);
  EXPECT_FALSE(v.Valid);
  EXPECT_TRUE(v.Inconclusive);
  EXPECT_EQ(v.Subdivisions, 0);
  const ValidityResult w = CheckValidity(b, 20, 5);
  EXPECT_FALSE(w.Valid);
  EXPECT_TRUE(w.Inconclusive);
  EXPECT_EQ(w.Subdivisions, 5);
  EXPECT_LE(w.MinDetLowerBound, full.MinDetLowerBound);
  EXPECT_GT(w.MinDetUpperBound, 0.0);
}

//------------------------------------------------------------------------------
// Classification
//------------------------------------------------------------------------------

TEST(Classify, Straight)
{
  Vec3 c[4];
  RegularTet(c);
  const ElementShape s = Classify(LinearTetToBezier(c));
  EXPECT_TRUE(s.LinearEdge);
  for (int f = 0; f < 4; ++f)
  {
    EXPECT_TRUE(s.FaceAffine[f]);
    EXPECT_TRUE(s.FacePlanar[f]);
  }
  // Far from the origin, with a perturbation far below the tolerance.
  BezierTet b = LinearTetToBezier(c);
  for (Vec3& p : b.P)
  {
    p += Vec3(1e6, -2e6, 3e6);
  }
  b.P[7].y += 1e-12;
  EXPECT_TRUE(Classify(b).LinearEdge);
}

TEST(Classify, OneCurvedEdge)
{
  Vec3 c[4];
  RegularTet(c);
  for (int e = 0; e < 6; ++e)
  {
    BezierTet b = LinearTetToBezier(c);
    b.P[4 + e] += Vec3(0.01, 0.02, 0.04); // in no face plane
    const ElementShape s = Classify(b);
    EXPECT_FALSE(s.LinearEdge);
    int nonAffine = 0;
    for (int f = 0; f < 4; ++f)
    {
      const int* fc = kTetFace[f];
      const bool contains =
        (fc[0] == kTetEdge[e][0] || fc[1] == kTetEdge[e][0] || fc[2] == kTetEdge[e][0]) &&
        (fc[0] == kTetEdge[e][1] || fc[1] == kTetEdge[e][1] || fc[2] == kTetEdge[e][1]);
      EXPECT_EQ(s.FaceAffine[f], !contains) << "edge " << e << " face " << f;
      EXPECT_EQ(s.FacePlanar[f], !contains) << "edge " << e << " face " << f;
      nonAffine += s.FaceAffine[f] ? 0 : 1;
    }
    EXPECT_EQ(nonAffine, 2);
  }
  // Tolerance: a push of 1e-11 edge lengths is straight, 1e-9 is curved.
  BezierTet b = LinearTetToBezier(c);
  b.P[4].z += 1e-11;
  EXPECT_TRUE(Classify(b).LinearEdge);
  b.P[4].z += 1e-9;
  EXPECT_FALSE(Classify(b).LinearEdge);
}

TEST(Classify, InPlaneCurvedEdge)
{
  // Pinned literal: reference tet; edge (0,1) curved inside the plane z = 0 of face 3
  // (0, 2, 1), out of the plane y = 0 of face 0 (0, 1, 3).
  const Vec3 c[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1) };
  BezierTet b = LinearTetToBezier(c);
  b.P[4] = Vec3(0.5, 0.2, 0.0);
  const ElementShape s = Classify(b);
  EXPECT_FALSE(s.LinearEdge);
  EXPECT_TRUE(s.FacePlanar[3]);
  EXPECT_FALSE(s.FaceAffine[3]);
  EXPECT_FALSE(s.FacePlanar[0]);
  EXPECT_FALSE(s.FaceAffine[0]);
  EXPECT_TRUE(s.FaceAffine[1]);
  EXPECT_TRUE(s.FaceAffine[2]);
  EXPECT_TRUE(CheckValidity(b).Valid); // a curved element with two affine faces
}

//------------------------------------------------------------------------------
// Inversion
//------------------------------------------------------------------------------

TEST(Invert, RandomInsidePoints)
{
  Rng rng(1515);
  int total = 0;
  int maxIt = 0;
  double maxErr = 0;
  for (int n = 0; n < 60; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    ASSERT_TRUE(CheckValidity(b).Valid);
    for (int k = 0; k < 25; ++k)
    {
      const Vec3 uvw = RandomUvwInside(rng, 1e-9);
      const InverseResult r = Invert(b, EvalPosition(b, uvw));
      EXPECT_EQ(r.Status, InverseStatus::Inside);
      const double err = MaxDiff(r.Uvw, uvw);
      EXPECT_LE(err, 1e-12);
      EXPECT_LE(r.Residual, 1e-14);
      maxErr = std::max(maxErr, err);
      maxIt = std::max(maxIt, r.Iterations);
      ++total;
    }
  }
  EXPECT_GE(total, 1000);
  std::printf(
    "[ info ] %d points: max parameter error %.3g, max iterations %d\n", total, maxErr, maxIt);
}

// InvertNear from guesses as far off as the ray tracer's predictor gets
// (1e-8 .. 1e-3 in parameter units): it converges, agrees with the robust
// Invert to 1e-12 (its early stop leaves at most 3.2e-12 even under linear
// convergence, ~1e-16 in the quadratic regime).
// ClipToElement: pinned (the segment from the centre-ish point to one below
// the face w = 0 ends on it at a = 1/3) and seeded: the result lies on the
// segment, in the closed tetrahedron, and is p itself when p is inside.
TEST(Invert, ClipToElement)
{
  const Vec3 c = ClipToElement(Vec3(0.25, 0.25, 0.25), Vec3(1, 0.25, -0.5));
  EXPECT_NEAR(c.x, 0.5, 1e-15);
  EXPECT_NEAR(c.y, 0.25, 1e-15);
  EXPECT_NEAR(c.z, 0.0, 1e-15);
  Rng rng(4);
  for (int k = 0; k < 2000; ++k)
  {
    const Vec3 in = RandomUvwInside(rng, 0);
    const Vec3 p = in + Uniform(rng, 0, 3) * RandomInBall(rng, 1.0);
    const Vec3 q = ClipToElement(in, p);
    EXPECT_GE(MinWeight(q), -1e-15) << k;
    if (MinWeight(p) >= 0)
    {
      EXPECT_EQ(MaxDiff(q, p), 0.0) << k;
    }
    // On the segment from in to p: q - in parallel to p - in, not beyond p.
    const Vec3 d = p - in, e = q - in;
    EXPECT_LE(Norm(Cross(d, e)), 1e-12 * (1 + Norm(d))) << k;
    EXPECT_LE(Dot(e, d), Dot(d, d) * (1 + 1e-15)) << k;
    EXPECT_GE(Dot(e, d), -1e-15) << k;
  }
}

TEST(Invert, NearFromCloseGuesses)
{
  Rng rng(20261217);
  int total = 0, converged = 0;
  double maxDiff = 0;
  for (int n = 0; n < 60; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    for (int k = 0; k < 25; ++k)
    {
      const Vec3 uvw = RandomUvwInside(rng, 1e-3);
      const Vec3 x = EvalPosition(b, uvw);
      const double off = std::pow(10.0, -Uniform(rng, 3, 8));
      const Vec3 guess = uvw + off * RandomInBall(rng, 1.0);
      Vec3 near;
      ++total;
      if (!InvertNear(b, x, guess, near))
      {
        continue;
      }
      ++converged;
      const InverseResult r = Invert(b, x, &guess);
      ASSERT_EQ(r.Status, InverseStatus::Inside);
      maxDiff = std::max(maxDiff, MaxDiff(near, r.Uvw));
      EXPECT_LE(MaxDiff(near, r.Uvw), 1e-12) << "element " << n << " point " << k;
    }
  }
  std::printf(
    "[ info ] %d of %d converged, max difference to Invert %.3g\n", converged, total, maxDiff);
  EXPECT_EQ(converged, total);
}

TEST(Invert, JustOutsideAndJustInside)
{
  Rng rng(1616);
  const double delta = 1e-6;
  for (int n = 0; n < 50; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    for (int k = 0; k < 20; ++k)
    {
      const int f = int(rng() % 4);
      const int opp = 6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2];
      const double s = Uniform(rng, 0.05, 0.9);
      const double t = Uniform(rng, 0.05, 0.95 - s);
      for (double sign : { -1.0, 1.0 })
      {
        double l[4] = { 0, 0, 0, 0 };
        l[kTetFace[f][0]] = (1 - s - t) * (1 - sign * delta);
        l[kTetFace[f][1]] = s * (1 - sign * delta);
        l[kTetFace[f][2]] = t * (1 - sign * delta);
        l[opp] = sign * delta;
        const Vec3 uvw = UvwFromBary(l);
        const InverseResult r = Invert(b, EvalPosition(b, uvw));
        EXPECT_EQ(r.Status, sign < 0 ? InverseStatus::Outside : InverseStatus::Inside);
        EXPECT_LE(MaxDiff(r.Uvw, uvw), 1e-12);
      }
    }
  }
}

TEST(Invert, FarOutside)
{
  Rng rng(1717);
  for (int n = 0; n < 200; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    const Vec3 x = RandomInBall(rng, 50.0) + Vec3(10, 0, 0);
    const InverseResult r = Invert(b, x);
    EXPECT_EQ(r.Status, InverseStatus::Outside);
  }
}

TEST(Invert, OffsetAndScale)
{
  struct Case
  {
    double Offset;
    double Scale;
  };
  const Case cases[] = { { 0, 1 }, { 1e6, 1 }, { 1e9, 1 }, { 0, 1e-6 }, { 0, 1e6 }, { 1e6, 1e-6 },
    { 1e6, 1e6 }, { 1e9, 1e6 } };
  constexpr double eps = std::numeric_limits<double>::epsilon();
  for (const Case& cs : cases)
  {
    Rng rng(1818);
    double maxErr = 0;
    int count = 0;
    for (int n = 0; n < 20; ++n)
    {
      const BezierTet local = RandomValidCurvedTet(rng, 0.15);
      const Vec3 off = cs.Offset * Normalized(Vec3(1, -0.7, 0.3));
      const BezierTet b = Transformed(local, off, cs.Scale);
      // The element is the one stored (rounded) in b; its local form as Invert sees it.
      Vec3 d[10];
      for (int i = 0; i < 10; ++i)
      {
        d[i] = b.P[i] - b.P[0];
      }
      // x rounds to a grid of ulp(offset); outside points must be further out than that.
      const double grid = (std::fabs(cs.Offset) + cs.Scale) * eps / cs.Scale;
      const double delta = std::max(1e-6, 10.0 * grid);
      for (int k = 0; k < 30; ++k)
      {
        Vec3 uvw;
        bool outside = k % 3 == 2;
        if (outside)
        {
          const int f = int(rng() % 4);
          const int opp = 6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2];
          const double s = Uniform(rng, 0.05, 0.9);
          const double t = Uniform(rng, 0.05, 0.95 - s);
          double l[4] = { 0, 0, 0, 0 };
          l[kTetFace[f][0]] = (1 - s - t) * (1 + delta);
          l[kTetFace[f][1]] = s * (1 + delta);
          l[kTetFace[f][2]] = t * (1 + delta);
          l[opp] = -delta;
          uvw = UvwFromBary(l);
        }
        else
        {
          uvw = RandomUvwInside(rng, 1e-3);
        }
        // x in absolute coordinates (rounded), and what Invert sees locally.
        Vec3 xl = EvalPosition(b, uvw) - b.P[0];
        const Vec3 x = b.P[0] + xl;
        xl = x - b.P[0];
        const LVec ref = ReferenceInverse(d, xl, uvw);
        const Vec3 refUvw((double)ref.v[0], (double)ref.v[1], (double)ref.v[2]);
        const InverseResult r = Invert(b, x);
        const double err = MaxDiffL(r.Uvw, ref);
        EXPECT_LE(err, 1e-12) << "offset " << cs.Offset << " scale " << cs.Scale;
        maxErr = std::max(maxErr, err);
        ++count;
        if (outside)
        {
          ASSERT_LT(MinBary(refUvw), -0.5 * delta);
          EXPECT_EQ(r.Status, InverseStatus::Outside);
        }
        else
        {
          EXPECT_EQ(r.Status, InverseStatus::Inside);
        }
      }
    }
    std::printf("[ info ] offset %g scale %g: %d points, max parameter error %.3g\n", cs.Offset,
      cs.Scale, count, maxErr);
  }
}

TEST(Invert, PinnedRegression)
{
  // Literal curved element (nodal form) and a point computed from uvw = (0.2, 0.3, 0.1).
  const Vec3 nodal[10] = { Vec3(0.0, 0.0, 0.0), Vec3(1.0, 0.0, 0.0), Vec3(0.0, 1.0, 0.0),
    Vec3(0.0, 0.0, 1.0), Vec3(0.5, -0.1, 0.05), Vec3(0.55, 0.55, 0.1), Vec3(-0.05, 0.5, 0.1),
    Vec3(0.1, 0.05, 0.5), Vec3(0.5, 0.1, 0.45), Vec3(0.05, 0.5, 0.55) };
  const BezierTet b = LagrangeToBezier(nodal);
  ASSERT_TRUE(CheckValidity(b).Valid);
  const Vec3 x(0.21, 0.296, 0.19); // exact T(0.2, 0.3, 0.1) in decimal
  InverseResult r = Invert(b, x);
  EXPECT_EQ(r.Status, InverseStatus::Inside);
  EXPECT_NEAR(r.Uvw.x, 0.2, 1e-14);
  EXPECT_NEAR(r.Uvw.y, 0.3, 1e-14);
  EXPECT_NEAR(r.Uvw.z, 0.1, 1e-14);
  EXPECT_LE(r.Iterations, 8);
  // The same element offset by (1e6, -1e6, 5e5): local differences are exact there.
  const Vec3 off(1e6, -1e6, 5e5);
  const BezierTet bo = Transformed(b, off, 1.0);
  r = Invert(bo, off + x);
  EXPECT_EQ(r.Status, InverseStatus::Inside);
  EXPECT_NEAR(r.Uvw.x, 0.2, 1e-10); // x itself rounds to ulp(1e6) = 1.2e-10 there
  EXPECT_NEAR(r.Uvw.y, 0.3, 1e-10);
  EXPECT_NEAR(r.Uvw.z, 0.1, 1e-10);
  // A point outside face 3 (w < 0).
  r = Invert(b, Vec3(0.3, 0.3, -0.01));
  EXPECT_EQ(r.Status, InverseStatus::Outside);
  EXPECT_LT(r.Uvw.z, 0.0);
}

TEST(Invert, NeverInsideUnlessConverged)
{
  // One Newton iteration from the affine guess cannot converge on a curved element: the
  // status must be Failed (not Inside), and converge normally with the default budget.
  Rng rng(2020);
  InverseOptions one;
  one.MaxIterations = 1;
  int failed = 0;
  for (int n = 0; n < 100; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.15);
    const Vec3 uvw = RandomUvwInside(rng, 0.05);
    const Vec3 x = EvalPosition(b, uvw);
    const InverseResult r1 = Invert(b, x, nullptr, one);
    EXPECT_NE(r1.Status, InverseStatus::Inside);
    failed += r1.Status == InverseStatus::Failed ? 1 : 0;
    EXPECT_EQ(r1.Iterations, 1);
    const InverseResult r = Invert(b, x, &r1.Uvw);
    EXPECT_EQ(r.Status, InverseStatus::Inside);
    EXPECT_LE(MaxDiff(r.Uvw, uvw), 1e-12);
  }
  EXPECT_EQ(failed, 100);
  // Non-finite input fails cleanly.
  const BezierTet b = RandomValidCurvedTet(rng, 0.1);
  EXPECT_EQ(Invert(b, Vec3(std::nan(""), 0, 0)).Status, InverseStatus::Failed);
}

// LocateInElement: a valid but strongly curved element whose map folds outside
// it. The point x = T(0.2696, 0.6285, 0.0251), all weights >= 0.025, has a second
// preimage at w = -0.267 (pinned below: T maps it onto x), on which Newton from
// the affine guess settles; the restarts find the inside one.
TEST(Invert, LocateInElementPinnedFold)
{
  BezierTet b;
  const Vec3 control[10] = { Vec3(0.3695, 0.3172, 0.3483), Vec3(-0.3936, 0.3734, -0.3425),
    Vec3(0.3470, -0.3410, -0.3637), Vec3(-0.3784, -0.3294, 0.3376), Vec3(0.1256, 0.0757, 0.2590),
    Vec3(0.1077, -0.0776, -0.6448), Vec3(0.0657, -0.1597, -0.1061), Vec3(0.3352, 0.0367, 0.4921),
    Vec3(-0.2149, 0.3071, 0.1590), Vec3(0.0154, -0.1439, -0.1592) };
  std::copy(control, control + 10, b.P);
  ASSERT_TRUE(CheckValidity(b).Valid);
  const Vec3 inside(0.2696, 0.6285, 0.0251);
  const Vec3 x = EvalPosition(b, inside);
  const Vec3 spurious(0.33321075222650182, 0.56736081193908661, -0.26719659976511906);
  EXPECT_LE(Norm(EvalPosition(b, spurious) - x), 1e-12);
  EXPECT_LT(MinWeight(spurious), -0.25);
  const InverseResult affine = Invert(b, x);
  std::printf("[ info ] Newton from the affine guess: status %d, min weight %.3g\n",
    static_cast<int>(affine.Status), MinWeight(affine.Uvw));
  const InverseResult r = LocateInElement(b, x);
  EXPECT_EQ(r.Status, InverseStatus::Inside);
  EXPECT_LE(MaxDiff(r.Uvw, inside), 1e-12);
  // The guess, when given, is the first start; a poor one is recovered the same way.
  const InverseResult g = LocateInElement(b, x, &spurious);
  EXPECT_EQ(g.Status, InverseStatus::Inside);
  EXPECT_LE(MaxDiff(g.Uvw, inside), 1e-12);
}

// Seeded: valid elements with edge nodes moved up to 40 % of the edge. Newton
// from the affine guess alone ends outside for some inside points (asserted, so
// the restarts are exercised); LocateInElement finds every one. Points outside
// stay outside: beyond a face by 1e-6 (moderate curvature, where the map is
// one-to-one near the element) and outside the control points' box.
TEST(Invert, LocateInElementRestarts)
{
  Rng rng(2121);
  int total = 0, affineMisses = 0, misses = 0;
  double maxErr = 0;
  for (int n = 0; n < 600; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.4);
    for (int k = 0; k < 100; ++k)
    {
      const Vec3 uvw = RandomUvwInside(rng, 1e-9);
      const Vec3 x = EvalPosition(b, uvw);
      ++total;
      affineMisses += Invert(b, x).Status == InverseStatus::Inside ? 0 : 1;
      const InverseResult r = LocateInElement(b, x);
      if (r.Status != InverseStatus::Inside)
      {
        ++misses;
        continue;
      }
      maxErr = std::max(maxErr, MaxDiff(r.Uvw, uvw));
    }
  }
  EXPECT_GT(affineMisses, 0);
  EXPECT_EQ(misses, 0);
  EXPECT_LE(maxErr, 1e-10);
  std::printf("[ info ] %d inside points: %d missed from the affine guess alone, %d by "
              "LocateInElement, max parameter error %.3g\n",
    total, affineMisses, misses, maxErr);

  for (int n = 0; n < 100; ++n)
  {
    const BezierTet b = RandomValidCurvedTet(rng, 0.1);
    double l[4];
    const int f = static_cast<int>(rng() % 4);
    const double s = Uniform(rng, 0.05, 0.9), t = Uniform(rng, 0.05, 0.95 - s);
    l[kTetFace[f][0]] = (1 - s - t) * (1 + 1e-6);
    l[kTetFace[f][1]] = s * (1 + 1e-6);
    l[kTetFace[f][2]] = t * (1 + 1e-6);
    l[6 - kTetFace[f][0] - kTetFace[f][1] - kTetFace[f][2]] = -1e-6;
    EXPECT_EQ(LocateInElement(b, EvalPosition(b, UvwFromBary(l))).Status, InverseStatus::Outside);
    // Outside the box: the first run's result, as Invert's.
    const Vec3 farX = RandomInBall(rng, 50.0) + Vec3(10, 0, 0);
    const InverseResult far = LocateInElement(b, farX);
    EXPECT_EQ(far.Status, InverseStatus::Outside);
    EXPECT_EQ(far.Iterations, Invert(b, farX).Iterations);
  }
}

TEST(Invert, AffineElements)
{
  Rng rng(1919);
  for (int n = 0; n < 100; ++n)
  {
    Vec3 c[4];
    RegularTet(c);
    for (Vec3& p : c)
    {
      p = Vec3(1e6, 1e6, 1e6) + 1e-3 * (p + RandomInBall(rng, 0.1));
    }
    const BezierTet b = LinearTetToBezier(c);
    ASSERT_TRUE(Classify(b).LinearEdge);
    const Vec3 uvw = RandomUvwInside(rng, 1e-3);
    // Exact x: corner 0 + a local vector on the ulp grid at 1e6.
    Vec3 xl = EvalPosition(b, uvw) - b.P[0];
    const Vec3 x = b.P[0] + xl;
    xl = x - b.P[0];
    // At 1e6 the stored midpoints are rounded by ulp(1e6) ~ 1e-7 element sizes, so the
    // stored Bezier map (Invert) and the corner-affine map (InvertAffine) differ by that
    // much; each is checked against its own long-double reference.
    Vec3 d[10], dAffine[10];
    for (int i = 0; i < 10; ++i)
    {
      d[i] = b.P[i] - b.P[0];
    }
    for (int i = 0; i < 4; ++i)
    {
      dAffine[i] = d[i];
    }
    for (int e = 0; e < 6; ++e)
    {
      dAffine[4 + e] = 0.5 * (d[kTetEdge[e][0]] + d[kTetEdge[e][1]]);
    }
    const LVec ref = ReferenceInverse(d, xl, uvw);
    const LVec refAffine = ReferenceInverse(dAffine, xl, uvw);
    const InverseResult a = InvertAffine(b, x);
    const InverseResult nw = Invert(b, x);
    EXPECT_EQ(a.Status, InverseStatus::Inside);
    EXPECT_EQ(nw.Status, InverseStatus::Inside);
    EXPECT_LE(MaxDiffL(a.Uvw, refAffine), 1e-12);
    EXPECT_LE(MaxDiffL(nw.Uvw, ref), 1e-12);
    EXPECT_LE(nw.Iterations, 3);
    EXPECT_EQ(InvertAffine(b, b.P[0] + 2.0 * (b.P[1] - b.P[0])).Status, InverseStatus::Outside);
  }
  Vec3 flat[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0) };
  EXPECT_EQ(InvertAffine(LinearTetToBezier(flat), Vec3(0.1, 0.1, 0)).Status, InverseStatus::Failed);
}

// ElementDerivativeBounds: Slope >= |grad_x f| and Curvature >= |f''| along
// every unit line, everywhere in the element (the ray tracer's transparency
// skip relies on both). Pinned on the unit tetrahedron, where both are exact:
// f = x gives |grad f| = 1, f = x^2 (Bezier coefficients x_i x_j: the
// blossom) gives f'' = 2 d_x^2 <= 2. Seeded: random strongly curved valid
// elements (edge nodes moved by up to 0, 5, 10, 15 % of the edge; all those
// up to 5 % must get bounds) at scales 1e-3 .. 1e3 with random fields, against |grad_x f| and a
// central second difference of f along random unit lines through interior
// points (step 1e-3 of the element: truncation ~1e-6 relative, round-off
// ~1e-10; checked with 1e-5 relative slack).
TEST(Derivatives, FieldDerivativeBoundsHold)
{
  const Vec3 corner[4] = { { 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  {
    const BezierTet unit = LinearTetToBezier(corner);
    double fx[10], fx2[10];
    for (int i = 0; i < 10; ++i)
    {
      const int a = i < 4 ? i : kTetEdge[i - 4][0], b = i < 4 ? i : kTetEdge[i - 4][1];
      fx[i] = unit.P[i].x;
      fx2[i] = corner[a].x * corner[b].x;
    }
    const FieldDerivativeBounds lin = ElementDerivativeBounds(unit, fx);
    EXPECT_NEAR(lin.Slope, 1.0, 1e-12);
    EXPECT_NEAR(lin.Curvature, 0.0, 1e-12);
    const FieldDerivativeBounds quad = ElementDerivativeBounds(unit, fx2);
    EXPECT_NEAR(quad.Curvature, 2.0, 1e-10); // 2 + 4e-12: the rounding margins
  }
  Rng rng(2027);
  int bounded = 0, points = 0;
  double tightSlope = 0, tightCurv = 0;
  for (int trial = 0; trial < 200; ++trial)
  {
    const double scale = std::pow(10.0, Uniform(rng, -3, 3));
    const BezierTet b = Transformed(RandomValidCurvedTet(rng, 0.05 * (trial % 4)), Vec3(), scale);
    double c[10];
    for (double& v : c)
    {
      v = Uniform(rng, -1, 1);
    }
    const FieldDerivativeBounds fb = ElementDerivativeBounds(b, c);
    if (!std::isfinite(fb.Curvature))
    {
      EXPECT_FALSE(std::isfinite(fb.Slope)); // both or neither
      EXPECT_GT(trial % 4, 1) << "edge nodes moved by <= 5 % of the edge: bounded";
      continue;
    }
    ++bounded;
    const double h = 1e-3 * ElementSize(b);
    for (int k = 0; k < 40; ++k)
    {
      const Vec3 uvw = RandomUvwInside(rng, 0.02);
      const Vec3 x = EvalPosition(b, uvw);
      const double gx = Norm(EvalScalarGradient(b, c, uvw));
      ASSERT_LE(gx, fb.Slope) << "trial " << trial;
      tightSlope = std::max(tightSlope, gx / fb.Slope);
      const Vec3 d = Normalized(RandomInBall(rng, 1.0) + Vec3(1e-9, 0, 0));
      const InverseResult rp = Invert(b, x + h * d, &uvw), rm = Invert(b, x - h * d, &uvw);
      if (rp.Status != InverseStatus::Inside || rm.Status != InverseStatus::Inside)
      {
        continue; // the line leaves the element within h: no second difference
      }
      const double f0 = EvalScalar(c, uvw);
      const double f2 = (EvalScalar(c, rp.Uvw) - 2 * f0 + EvalScalar(c, rm.Uvw)) / (h * h);
      ASSERT_LE(std::fabs(f2), fb.Curvature * (1 + 1e-5)) << "trial " << trial;
      tightCurv = std::max(tightCurv, std::fabs(f2) / fb.Curvature);
      ++points;
    }
  }
  std::printf("[ derivative bounds ] %d of 200 elements bounded, %d lines, largest |grad f| / "
              "Slope %.3f, |f''| / Curvature %.3f\n",
    bounded, points, tightSlope, tightCurv);
  EXPECT_GT(bounded, 120) << "the bounds should exist for moderately curved elements";
  EXPECT_GT(points, 4000);
  EXPECT_GT(tightSlope, 0.3) << "a bound this loose would skip nothing";
  EXPECT_GT(tightCurv, 0.1) << "a bound this loose would skip nothing";
}
