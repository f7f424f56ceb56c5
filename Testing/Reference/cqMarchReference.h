// SPDX-License-Identifier: BSD-3-Clause
/**
 * cqref::MarchReference: an independent image reference for the benchmark.
 *
 * It computes the emission-absorption integral of docs/design.md ("The
 * ray contract", "The compositing contract") along a ray through a mesh of
 * tetrahedra (VTK_TETRA, VTK_QUADRATIC_TETRA, 10-node VTK_LAGRANGE_TETRAHEDRON
 * and VTK_BEZIER_TETRAHEDRON) and shares no code with the filters, so that a
 * bug in their intake, face intersection or compositing cannot hide in the
 * scores. The method is deliberately plain:
 *
 * 1. Point location: a uniform grid over the elements' control-point boxes
 *    (conservative: a quadratic element lies in the convex hull of its Bezier
 *    control points) gives candidates; a point farther than 1.5 x the largest
 *    edge-node offset from a face plane of the corner tetrahedron is outside
 *    (a rigorous bound); otherwise Newton on the nodal quadratic map decides,
 *    from the previous sample's preimage, the linear-tet guess, the centroid
 *    and four points toward the corners (the next start is tried when Newton
 *    fails or ends more than 1/2 outside, where a spurious root of the
 *    extended map could hide an inside one). Inside: all four barycentrics >=
 *    -InsideTolerance (1e-14) at a preimage of residual <= 1e-14 of the
 *    element size, polished by one more Newton step.
 * 2. Element intervals: the ray, clipped to the box of all control points, is
 *    located at Samples + 1 equally spaced points; every change of element in
 *    between is found by bisection on the location to 1e-14 of the mesh
 *    diagonal (recursing where a midpoint is in a third element). Then every
 *    element whose box the ray crosses and that the samples did not see is
 *    searched for a piece between them (a corner cut, a grazed curved face, a
 *    sliver): the largest min-barycentric of the preimage along the ray in the
 *    element's box, 16 samples refined by golden-section search (concave for
 *    a straight element, nearly so for a curved one); where it reaches the
 *    element, bisection gives the piece's ends.
 * 3. Integration: per interval, the field along the ray by inversion. f' is
 *    scanned for extrema (4 + the interval's share of Samples points), and on
 *    each monotone stretch the crossings of every transfer-function
 *    breakpoint (nodes, midpoint/sharpness kinks, the white point of a
 *    diverging colour map, where the clamped opacity reaches 0 or 1) are
 *    found by safeguarded Newton, so the integrand is
 *    smooth on every piece between them. Each piece is integrated by
 *    composite 4-stage Gauss-Legendre collocation (order 8) of tau' = sigma,
 *    RGB' = exp(-tau) c sigma on base panels of optical depth <= 1/2 (so no
 *    panel is stiff at any unit distance; geometric toward a point where
 *    a reaches 1, where sigma is log-singular), every base panel split into
 *    2^k, k = 1, 2, ..., until the piece's RGBA (times the transmittance
 *    entering it) changes by at most Tolerance from k - 1 to k, k >= 2. The
 *    result is the finer one, whose error is ~1/256 of that change on smooth
 *    pieces. Sums in long double. Where the clamped opacity reaches 1 the ray
 *    stops and adds T c there (the contract's "a = 1 is opaque", also at a
 *    single field value, as the filters read it). The only cut-off is a
 *    transmittance below 1e-40, where nothing left can change a double.
 * 4. Self-convergence: every pixel is computed with Samples and 2 x Samples
 *    location samples (and scan points); both results and their largest
 *    difference are given.
 * 5. Lit volumes (the filters' model: a headlight, two-sided Blinn-Phong),
 *    read from the property only when it asks for them, so that without
 *    Shade and without a gradient opacity every result is the unlit one bit
 *    for bit. The gradient is the exact one of the nodal maps, grad f =
 *    J^-T grad_xi f at the preimage the field is evaluated at (0 in an
 *    element of one field value). With a gradient opacity
 *    (HasGradientOpacity(0) and not GetDisableGradientOpacity(0)) the opacity
 *    is a(f) clamp(g(|grad f|), 0, 1); with Shade(0) the emitted colour is
 *    c(f) D + S, n = grad f / |grad f| turned to face the viewer (n.v >= 0,
 *    v = -ray direction), D = Ambient + Diffuse max(0, n.l), S = Specular
 *    max(0, n.h)^SpecularPower (white; 0 where n.h <= 0, which also settles
 *    0^0), h = (l + v) / |l + v|, and |grad f| = 0 gives D = Ambient, S = 0.
 *    The light l is Options::ToLight. The integrand's new corners and steps
 *    are split at as the transfer functions' are: where n turns (grad f . v
 *    = -f' = 0: the extrema of f the scan of 3. finds; a step in D and S
 *    wherever n.l or n.h is not 0 there, which panel doubling alone does not
 *    converge on), where n.l and n.h cross 0 (sign changes on the same scan
 *    points, a dead band of 1e-12 in the cosine, bisected to 1e-13 of the
 *    interval) and where |grad f| crosses a breakpoint of g (likewise). Left
 *    to the convergence check (and SelfDifference): a pair of such crossings
 *    between two scan points, and a near-zero |grad f| inside an element,
 *    where n turns fast.
 *
 * The transfer functions are VTK's own, evaluated by calling them
 * (vtkPiecewiseFunction::GetValue, vtkColorTransferFunction::GetColor), on
 * copies made by Build and per thread (they are not thread-safe); the copies
 * keep AllowDuplicateScalars, which VTK 9.1's DeepCopy drops (merging steps).
 *
 * What it cannot see: a second piece of an element the samples already saw
 * (a ray leaving a strongly curved element and coming back) when that piece
 * lies between two samples, and a piece of an element whose min-barycentric
 * along the ray has a second, higher maximum away from the best of its 16
 * samples; SelfDifference shows where sampling still matters. Inverted
 * elements are not checked.
 */
#ifndef cqMarchReference_h
#define cqMarchReference_h

#include <memory> // for std::unique_ptr
#include <string> // for std::string
#include <vector> // for std::vector

class vtkCamera;
class vtkDataArray;
class vtkUnstructuredGrid;
class vtkVolumeProperty;

namespace cqref
{

struct Options
{
  int Samples = 512; ///< location samples along a ray (the check uses 2x), >= 1
  /// Absolute RGBA change per smooth piece, > 0. 1e-13: at 1e-11 two
  /// successive doublings can agree by accident while a ray's sum is still
  /// 1e-7 off (the twisted mesh under a diverging map, seen against our
  /// filters at MaximumError 1e-8 and the reference at 1e-13).
  double Tolerance = 1e-13;
  int MaxDoublings = 16; ///< panel doublings per piece before giving up, >= 2
  /// With Shade: the unit direction towards the (directional) light, normalised
  /// by Build (finite, non-zero). The filters use a headlight, minus the
  /// camera's central ray direction: MarchReference::Headlight gives it.
  double ToLight[3] = { 0, 0, 1 };
};

/// One element's stretch of a ray: distances from the ray origin.
struct Interval
{
  long long Cell; ///< cell id in the input grid
  double T0, T1;
};

struct PixelResult
{
  double RGBA[4];        ///< premultiplied, with 2 x Samples location samples
  double Coarse[4];      ///< the same with Samples location samples
  double SelfDifference; ///< max |RGBA - Coarse| over the four channels
  bool Converged;        ///< every piece met Tolerance and every inversion converged
  long long Evaluations; ///< field inversions along the intervals, both runs
};

class MarchReference
{
public:
  MarchReference();
  ~MarchReference();
  MarchReference(const MarchReference&) = delete;
  MarchReference& operator=(const MarchReference&) = delete;

  /// Barycentric slack of "inside": above the ~1e-15 round-off of a polished
  /// Newton preimage, so neighbours sharing a face leave no gap (a gap would
  /// only be an empty sliver), while a mesh boundary moves by at most 1e-14 of
  /// the element's height.
  static constexpr double InsideTolerance = 1e-14;

  /**
   * grid: the mesh (cells of dimension < 3 are ignored; other non-tetrahedral
   * 3D cells are an error); field: a 1-component array of point data
   * (cellData false) or cell data (true), or nullptr for the constant field 0;
   * property: component 0's colour (RGB, or gray with one colour channel),
   * scalar opacity and unit distance, copied now, and (see 5.) its gradient
   * opacity, Shade and material. Returns false and sets err on
   * input it does not accept.
   */
  bool Build(vtkUnstructuredGrid* grid, vtkDataArray* field, bool cellData,
    vtkVolumeProperty* property, const Options& o, std::string& err);

  /// The element pieces of the ray origin + t direction, t >= 0, with the
  /// given number of location samples (direction is normalized here, so t is
  /// a distance), in ray order.
  std::vector<Interval> Intervals(
    const double origin[3], const double direction[3], int samples) const;

  /// One ray: the integral with Samples and 2 x Samples location samples.
  PixelResult Ray(const double origin[3], const double direction[3]) const;

  /// The contract's ray of pixel (i, j) of a w x h image, j = 0 the bottom row.
  static void PixelRay(
    vtkCamera* cam, int w, int h, int i, int j, double origin[3], double direction[3]);

  /// The filters' headlight for a w x h image: minus the unit direction of the
  /// contract's ray through NDC (0, 0), the middle of the image.
  static void Headlight(vtkCamera* cam, int w, int h, double toLight[3]);

  /// Pixels j * w + i, results in the same order; threaded with vtkSMPTools,
  /// each pixel computed alone, so the bits do not depend on the thread count.
  std::vector<PixelResult> Pixels(
    vtkCamera* cam, int w, int h, const std::vector<int>& pixels) const;

  /// The first element (in id order among the grid's candidates) whose
  /// closure holds x; xi its parametric coordinates (r, s, t). False outside.
  bool Locate(const double x[3], long long& cell, double xi[3]) const;

  /// The field of cell at parametric coordinates xi (cell data: its value).
  double Field(long long cell, const double xi[3]) const;

  /// The world gradient of the field of cell at xi (0 for cell data or one
  /// nodal value); false for a cell it does not hold or a singular map.
  bool Gradient(long long cell, const double xi[3], double grad[3]) const;

private:
  struct Impl;
  std::unique_ptr<Impl> P;
};

}

#endif
