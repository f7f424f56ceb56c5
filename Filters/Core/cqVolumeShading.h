// SPDX-License-Identifier: BSD-3-Clause
// Lit volumes: the exact gradient of the field along one segment piece as a
// polynomial in the piece's parameter t, fitted through exact inversions
// (grad f = J^-T grad_xi f). The gradient is analytic inside an element (no
// kinks: those of the shading, where n.l or n.h cross 0, are evaluated at
// every quadrature node, where the integrator's bisection resolves them).
#ifndef cqVolumeShading_h
#define cqVolumeShading_h

#include "cqMesh.h"
#include "cqSegmentLight.h"
#include "cqSegments.h"
#include "cqTypes.h"

namespace cq
{

/// What the fit did.
struct LightFit
{
  bool Converged = true; ///< within the tolerance at fresh samples
  int Evaluations = 0;   ///< exact gradients taken
};

/// Highest degree of the gradient fits: degrees 2, 4, 8, 16 are tried, each
/// checked at the fresh nodes of the next Lobatto grid (at the top, at the
/// grid's midpoints): 33 gradients at most per piece.
constexpr int kLightMaxDegree = 16;

/// Fits grad f along piece (element coefficients coeffs) so that the
/// shading and the gradient opacity it gives are within tol: with gMin the
/// smallest |grad f| sampled (at least 1e-2 of the largest), a gradient error
/// e turns the normal by at most 2 e / gMin, which moves D by Diffuse and S
/// by Specular SpecularPower times that, and G by its largest slope times e. out.Light,
/// out.GradOpacity and out.ToViewer are set by the caller. Not converged: the piece is to be
/// halved; out then holds the top-degree fit.
LightFit FitSegmentLight(const Mesh& m, const double* coeffs, const Ray& ray,
  const RaySegment& piece, double tol, SegmentLight& out);

} // namespace cq

#endif
