// SPDX-License-Identifier: BSD-3-Clause
// Validity of a quadratic tetrahedron: det J as a cubic in Bernstein-Bezier form,
// its blossom, and CheckValidity, the proof that det J > 0 over the whole element
// by subdivision of the parameter tetrahedron.
#ifndef cqValidity_h
#define cqValidity_h

#include "cqTypes.h"

namespace cq
{

/// Multi-indices gamma (exponents of l0..l3, |gamma| = 3) of the 20 coefficients of
/// DetJBezier, in this order:
///   0..3    corners: 3 e_k (these coefficients are the values det J(corner k));
///   4..15   per edge e = (i, j) of kTetEdge: slot 4 + 2e is 2 e_i + e_j, slot 5 + 2e is
///           e_i + 2 e_j;
///   16..19  per face f of kTetFace: e_a + e_b + e_c.
/// Basis: B_gamma = 3! / gamma! l^gamma.
constexpr int kDetJMultiIndex[20][4] = {
  { 3, 0, 0, 0 }, { 0, 3, 0, 0 }, { 0, 0, 3, 0 }, { 0, 0, 0, 3 }, // corners
  { 2, 1, 0, 0 }, { 1, 2, 0, 0 }, { 0, 2, 1, 0 }, { 0, 1, 2, 0 }, // edges 0, 1
  { 1, 0, 2, 0 }, { 2, 0, 1, 0 }, { 2, 0, 0, 1 }, { 1, 0, 0, 2 }, // edges 2, 3
  { 0, 2, 0, 1 }, { 0, 1, 0, 2 }, { 0, 0, 2, 1 }, { 0, 0, 1, 2 }, // edges 4, 5
  { 1, 1, 0, 1 }, { 0, 1, 1, 1 }, { 1, 0, 1, 1 }, { 1, 1, 1, 0 }, // faces 0..3
};

/// Exact Bernstein-Bezier coefficients of det J (degree 3), order kDetJMultiIndex.
struct DetJBezier
{
  double C[20];
};

namespace detail
{
struct DetJTables
{
  int Triple[4][4][4]; // index of the multi-index e_i + e_j + e_k
  int Args[20][3];     // gamma expanded into three corner indices (blossom arguments)
  double Weight[20];   // 3! / gamma!
};

/// The index tables of kDetJMultiIndex (built at compile time in cqValidity.cxx).
extern const DetJTables kDetJ;
} // namespace detail

/// det J(uvw) = sum_gamma C_gamma B_gamma. Each column of J is linear in the
/// barycentric weights, col_a = sum_i l_i a_i (a, b, c for u, v, w), so
/// det = sum_{i,j,k} l_i l_j l_k det(a_i, b_j, c_k) and
/// C_gamma = gamma!/3! * sum over ordered (i, j, k) with multiset gamma of det(a_i, b_j, c_k).
DetJBezier DetJacobianBezier(const BezierTet& b);

/// Value of the cubic at barycentric weights l (need not sum to 1: homogeneous form).
double EvalDetJBezierBary(const DetJBezier& c, const double l[4]);

/// Value of the cubic at parameters uvw.
double EvalDetJBezier(const DetJBezier& c, const Vec3& uvw);

/// Blossom (polar form) F(x, y, z) of the cubic, x, y, z barycentric 4-vectors:
/// three de Casteljau steps with different points. F(x, x, x) = det J(x); the
/// coefficients over a sub-tetrahedron with corners q_k are F(q_a, q_b, q_c) for
/// the expanded multi-index (a, b, c). All weights are >= 0 inside the element,
/// so no cancellation is introduced.
double BlossomDetJ(const DetJBezier& c, const double x[4], const double y[4], const double z[4]);

struct ValidityResult
{
  bool Valid;              ///< det J > 0 proven over the whole element
  double MinDetLowerBound; ///< certified lower bound of min det J (det J units)
  double MinDetUpperBound; ///< smallest det J actually evaluated (an upper bound of the min)
  int Subdivisions;        ///< number of pieces that were subdivided (0: proven at once)
  bool Inconclusive;       ///< neither proven valid nor shown invalid; Valid is false then
};

/// Relative round-off threshold of CheckValidity (det J normalised by ElementSize^3):
/// coefficients are computed with an error of a few ulps of their largest magnitude,
/// so a coefficient below kDetRoundoff * max(1, max |C|) cannot certify positivity and
/// a corner value below it cannot be told from a degenerate (zero) Jacobian.
constexpr double kDetRoundoff = 1e-12;

/// Default subdivision depth of CheckValidity. Pieces shrink by 2 per level and the gap
/// between Bernstein coefficients and values by 4. Measured on a minimum with zero
/// tangential derivative at a non-dyadic point (Validity.NearEdgeOfValidityOffGrid):
/// min det J / size^3 = 6e-7 needs depth 7, 8e-8 depth 10, 6e-9 depth 11, 9e-10 depth 13.
/// 12 thus proves the 1e-6 target with a wide margin and keeps the worst case bounded.
constexpr int kValidityMaxDepth = 12;

/// Default budget of subdivided pieces (each creates 8 children). A smooth isolated
/// minimum needs one to a few subdivisions per level (about 10 in total for min det J /
/// size^3 ~ 5e-8 in the tests); the budget stops pathological cases (det J ~ 0 along a
/// whole curve or surface) after 4096 * 8 piece evaluations, about 25 ms on one core
/// (a subdivision costs ~6 us; an element proven at once ~0.4 us).
constexpr int kValidityMaxSubdivisions = 4096;

namespace detail
{
/// Red refinement of a tetrahedron given by 4 corner points with 4 coordinates each
/// (here barycentric weights): the 4 corner children and the central octahedron split
/// along its shortest diagonal (measured on coordinates 1..3, i.e. in uvw), which keeps
/// the children's shapes from degenerating over many levels. Children tile the parent.
void SplitParamTet(const double Q[4][4], double kids[8][4][4]);
} // namespace detail

/// Prove det J > 0 over the whole element.
/// - Work in normalised local coordinates ((P_i - P0) / ElementSize), so thresholds are
///   relative: scale = ElementSize^3; bounds are reported in det J units.
/// - A piece (sub-tetrahedron of the parameter tet) whose 20 coefficients all exceed the
///   threshold is proven; a piece with a corner value (= a coefficient) <= 0 makes the
///   element invalid (corner value in (0, threshold]: invalid and Inconclusive); otherwise
///   it is split into 8 by its edge midpoints (SplitParamTet) and only inconclusive
///   children are kept, breadth first.
/// - Degenerate (ElementSize 0) or non-finite input: Valid = false, Inconclusive = false,
///   bounds 0.
/// - Sub-piece coefficients come from the blossom of the root cubic (exact, no
///   re-interpolation, orientation-free).
/// - Pieces still inconclusive at maxDepth, or when maxSubdivisions pieces have been
///   subdivided: Valid = false, Inconclusive = true. Callers treat "not proven valid" as
///   invalid.
/// Cost: at most min(maxSubdivisions, sum_{d<maxDepth} 8^d) subdivisions, 8 piece
/// evaluations (20 blossoms of ~60 flops) each; a typical curved element is proven with
/// 0 subdivisions.
ValidityResult CheckValidity(const BezierTet& b, int maxDepth = kValidityMaxDepth,
  int maxSubdivisions = kValidityMaxSubdivisions);

} // namespace cq

#endif
