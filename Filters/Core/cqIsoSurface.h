// SPDX-License-Identifier: BSD-3-Clause
// Exact iso surfaces along one ray segment: every crossing of the field
// f(xi(s)) = c, found on the segment's field polynomial and polished on the
// exact field (inversion, Newton in s), with the exact gradient normal
// grad f = J^-T grad_xi f.
#ifndef cqIsoSurface_h
#define cqIsoSurface_h

#include "cqBernstein.h"
#include "cqMesh.h"
#include "cqSegments.h"
#include "cqTypes.h"

namespace cq
{

/// The field polynomial of an iso render is fitted to this fraction of the
/// field's range: it only brackets the crossings, each is then polished on
/// the exact field. A crossing pair it can miss lies where the field stays
/// within this of c between the two, a grazing touch of the surface.
constexpr double kIsoFitTolerance = 1e-6;
/// Newton iterations of one crossing on the exact field (bisection
/// safeguarded; 3-4 are typical from the polynomial's root).
constexpr int kIsoMaxIterations = 40;

/// One crossing of an iso value.
struct IsoCrossing
{
  double S = 0; ///< ray parameter (units of |Direction|)
  double Value = 0;
  Vec3 Gradient; ///< grad_x f there (world units), (0, 0, 0) where J is singular
};

/// The crossings of the ascending levels along one segment piece whose field
/// is poly (t in [0, 1] over [piece.S0, piece.S1]) to within fitTol, sorted
/// by S; returns how many there are (at most maxOut are written).
/// - Brackets: poly's extrema cut [0, 1] into monotone pieces; where a level
///   lies within 2 fitTol of the polynomial at a cut, the exact field there
///   decides on which side it is, so a level the polynomial only touches is
///   crossed twice or not at all as the exact field says.
/// - Each bracket with a sign change holds one crossing: Newton on poly for a
///   start, then on the exact field, f - c and its slope grad f . Direction,
///   bisection-safeguarded, until the step is below sTol (ray units) or
///   kIsoMaxIterations.
int IsoCrossings(const Mesh& m, const double* coeffs, const Ray& ray, const RaySegment& piece,
  const BernsteinPoly& poly, double fitTol, const double* levels, int nLevels, double sTol,
  IsoCrossing out[], int maxOut);

/// The exact field and its gradient at ray parameter s in element e,
/// inverted from the guess (updated to the parameters found).
bool ExactFieldAt(const Mesh& m, int32_t e, const double* coeffs, const Ray& ray, double s,
  Vec3& uvw, double& f, Vec3& grad);

} // namespace cq

#endif
