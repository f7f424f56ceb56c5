// SPDX-License-Identifier: BSD-3-Clause
// What the integrator reads of a lit volume along one piece: the exact
// gradient of the field as a polynomial in the piece's parameter (fitted by
// FitSegmentLight, cqVolumeShading.h), from which every quadrature node gets
// its normal, its shading and its gradient opacity.
#ifndef cqSegmentLight_h
#define cqSegmentLight_h

#include "cqBernstein.h"
#include "cqShading.h"
#include "cqTransferFunction.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace cq
{

/// The gradient opacity: a piecewise linear function of |grad f| (field
/// units per world length), clamped to its end values outside its nodes.
struct GradientOpacityFunction
{
  std::vector<double> X, Y;
  bool Active() const { return !this->X.empty(); }
  double operator()(double g) const { return detail::PwlEval(this->X, this->Y, g); }
  /// The largest |slope| between nodes (0 for one node).
  double MaxSlope() const
  {
    double s = 0;
    for (size_t i = 1; i < this->X.size(); ++i)
    {
      const double dx = this->X[i] - this->X[i - 1];
      if (dx > 0)
      {
        s = std::max(s, std::fabs(this->Y[i] - this->Y[i - 1]) / dx);
      }
    }
    return s;
  }
};

/// The light of one piece: grad f(t) = (Gx, Gy, Gz)(t), t in [0, 1].
struct SegmentLight
{
  const Lighting* Light = nullptr;                      ///< shading, else unlit emission
  const GradientOpacityFunction* GradOpacity = nullptr; ///< else no gradient opacity
  Vec3 ToViewer;
  BernsteinPoly Gx, Gy, Gz;
  double MaxGain = 1; ///< bounds of the shading gain D and the specular S
  double MaxSpecular = 0;
};

/// At one node: the emission gain D, the specular S (c D + S is emitted) and
/// the gradient opacity's factor G in [0, 1].
struct LightSample
{
  double D = 1, S = 0, G = 1;
};

/// Shade's model (two-sided Blinn-Phong) for a unit white base and the
/// gradient grad: D = Ambient + Diffuse max(0, n.l), S = Specular
/// max(0, n.h)^SpecularPower; a zero gradient gives D = Ambient, S = 0.
inline LightSample SampleLight(
  const Lighting* light, const GradientOpacityFunction* gop, const Vec3& grad, const Vec3& toViewer)
{
  LightSample r;
  if (light)
  {
    // Shade's terms for a white base, in one pass (this runs at every
    // quadrature node of a lit volume).
    const LightTerms t = ShadeTerms(*light, grad, toViewer);
    r.D = t.Gain;
    r.S = t.Specular;
  }
  if (gop)
  {
    const double g = (*gop)(Norm(grad));
    r.G = g <= 0 ? 0.0 : (g >= 1 ? 1.0 : g);
  }
  return r;
}

inline LightSample LightAt(const SegmentLight& L, double t)
{
  const Vec3 g(Eval(L.Gx, t), Eval(L.Gy, t), Eval(L.Gz, t));
  return SampleLight(L.Light, L.GradOpacity, g, L.ToViewer);
}

} // namespace cq

#endif
