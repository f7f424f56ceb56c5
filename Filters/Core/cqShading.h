// SPDX-License-Identifier: BSD-3-Clause
// Blinn-Phong shading under one directional light, the model of VTK's volume
// property (Ambient, Diffuse, Specular, SpecularPower): the colour of curved
// surfaces, iso surfaces and lit volume samples.
#ifndef cqShading_h
#define cqShading_h

#include "cqTypes.h"

#include <cmath>

namespace cq
{

/// The light and the material. ToLight is the unit direction towards the
/// light (a headlight: minus the camera's view direction).
struct Lighting
{
  double Ambient = 0.1;
  double Diffuse = 0.7;
  double Specular = 0.2;
  double SpecularPower = 10;
  Vec3 ToLight{ 0, 0, 1 };
};

/// The two terms of Shade: rgb = base Gain + Specular.
struct LightTerms
{
  double Gain = 0;
  double Specular = 0;
};

/// Shade's terms for the normal n (any length) seen along toViewer.
inline LightTerms ShadeTerms(const Lighting& L, Vec3 n, const Vec3& toViewer)
{
  LightTerms t;
  const double len = Norm(n);
  double diffuse = 0;
  if (len > 0 && std::isfinite(len))
  {
    n = (1.0 / len) * n;
    if (Dot(n, toViewer) < 0)
    {
      n = -n;
    }
    diffuse = std::max(0.0, Dot(n, L.ToLight));
    const Vec3 h = L.ToLight + toViewer;
    const double hl = Norm(h);
    const double nh = hl > 0 ? std::max(0.0, Dot(n, h) / hl) : 0.0;
    t.Specular = (L.Specular > 0 && nh > 0) ? L.Specular * std::pow(nh, L.SpecularPower) : 0.0;
  }
  t.Gain = L.Ambient + L.Diffuse * diffuse;
  return t;
}

/// The shaded colour of a surface point of colour base with unit normal n,
/// seen along the unit direction toViewer (from the point to the eye):
/// base (Ambient + Diffuse max(0, n.l)) + Specular max(0, n.h)^SpecularPower
/// with h = (l + v) / |l + v|, the specular white. Two-sided, as VTK's
/// volume shading: n is first turned to face the viewer. A zero n (a
/// degenerate gradient) gets the ambient term alone.
inline void Shade(
  const Lighting& L, const double base[3], Vec3 n, const Vec3& toViewer, double out[3])
{
  const LightTerms t = ShadeTerms(L, n, toViewer);
  for (int c = 0; c < 3; ++c)
  {
    out[c] = base[c] * t.Gain + t.Specular;
  }
}

} // namespace cq

#endif
