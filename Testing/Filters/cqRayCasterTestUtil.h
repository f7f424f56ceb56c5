// SPDX-License-Identifier: BSD-3-Clause
// Helpers shared by the vtkCurvedQuadraticRayCaster tests (TestRayCaster and
// TestRayCasterPaperScenes): timing, a seeded generator, the rays of docs/design.md
// built independently of the filter's camera code, reading and comparing the
// "RGBA" output, transfer functions given once for the property and the
// reference, cameras, and the independent marcher of cqReference.h. One copy, so
// the two tests check the filter against the same yardstick.
#ifndef cqRayCasterTestUtil_h
#define cqRayCasterTestUtil_h

#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqIntegrate.h"
#include "cqReference.h"
#include "cqTypes.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace cqtest
{
using Clock = std::chrono::steady_clock;

inline double Seconds(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Deterministic 64-bit generator (splitmix64), so seeds give the same meshes
/// and pixels everywhere.
struct Rng
{
  uint64_t State;
  explicit Rng(uint64_t seed)
    : State(seed)
  {
  }
  uint64_t Next()
  {
    uint64_t z = (State += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; } // [0, 1)
  void UnitVector(double v[3])
  {
    for (;;)
    {
      double n2 = 0;
      for (int k = 0; k < 3; ++k)
      {
        v[k] = 2 * Uniform() - 1;
        n2 += v[k] * v[k];
      }
      if (n2 > 0.01 && n2 <= 1)
      {
        const double n = std::sqrt(n2);
        for (int k = 0; k < 3; ++k)
        {
          v[k] /= n;
        }
        return;
      }
    }
  }
};

/// Rays of the contract's camera frame (docs/design.md, "The ray contract"),
/// in world coordinates, unit directions. Written from the contract, not
/// through the filter's camera code (vtkCurvedQuadraticCamera), so a slip
/// there shows up as an image error.
struct ContractRays
{
  cq::Vec3 P, F, R, U;
  bool Parallel = false;
  double TanHalf = 0, Scale = 0, Aspect = 1;
  int W = 1, H = 1;

  ContractRays(vtkCamera* cam, int w, int h)
    : W(w)
    , H(h)
  {
    double p[3], f[3], u[3];
    cam->GetPosition(p);
    cam->GetFocalPoint(f);
    cam->GetViewUp(u);
    P = cq::Vec3(p[0], p[1], p[2]);
    F = cq::Normalized(cq::Vec3(f[0], f[1], f[2]) - P);
    R = cq::Normalized(cq::Cross(F, cq::Vec3(u[0], u[1], u[2])));
    U = cq::Cross(R, F);
    Parallel = cam->GetParallelProjection() != 0;
    TanHalf = std::tan(cam->GetViewAngle() * M_PI / 360.0);
    Scale = cam->GetParallelScale();
    Aspect = static_cast<double>(w) / h;
  }
  cq::Ray Pixel(int i, int j) const
  {
    const double x = (i + 0.5) / W * 2 - 1;
    const double y = (j + 0.5) / H * 2 - 1;
    cq::Ray r;
    if (Parallel)
    {
      r.Origin = P + (x * Scale * Aspect) * R + (y * Scale) * U;
      r.Direction = F;
    }
    else
    {
      r.Origin = P;
      r.Direction = cq::Normalized(F + (x * TanHalf * Aspect) * R + (y * TanHalf) * U);
    }
    return r;
  }
};

//------------------------------------------------------------------------------
// Rendering and image comparison
//------------------------------------------------------------------------------
struct Image
{
  int W = 0, H = 0;
  std::vector<double> RGBA; // 4 per pixel, i fastest, j = 0 the bottom row
  double At(int i, int j, int c) const { return RGBA[4 * (static_cast<size_t>(j) * W + i) + c]; }
};

/// The "RGBA" output of the last update, in doubles (the array is float).
inline Image Grab(vtkCurvedQuadraticRayCaster* rc)
{
  Image img;
  vtkImageData* out = rc->GetOutput();
  int dims[3];
  out->GetDimensions(dims);
  img.W = dims[0];
  img.H = dims[1];
  vtkDataArray* a = out->GetPointData()->GetArray("RGBA");
  if (!a || a->GetNumberOfComponents() != 4)
  {
    ADD_FAILURE() << "no RGBA array in the output";
    return img;
  }
  img.RGBA.resize(static_cast<size_t>(4 * a->GetNumberOfTuples()));
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    for (int c = 0; c < 4; ++c)
    {
      img.RGBA[4 * t + c] = a->GetComponent(t, c);
    }
  }
  return img;
}

/// Updates and grabs; `seconds`, if given, gets the time of Update alone.
inline Image Render(vtkCurvedQuadraticRayCaster* rc, double* seconds = nullptr)
{
  const auto t0 = Clock::now();
  rc->Update();
  if (seconds)
  {
    *seconds = Seconds(t0);
  }
  return Grab(rc);
}

struct ErrorStats
{
  double Max = 0, Rms = 0;
  int WorstPixel = -1, WorstChannel = -1;
};

/// Max and RMS of |a - b| over all pixels and channels; a NaN counts as worst.
inline ErrorStats Compare(const Image& a, const Image& b)
{
  ErrorStats e;
  if (a.RGBA.size() != b.RGBA.size() || a.RGBA.empty())
  {
    ADD_FAILURE() << "images differ in size: " << a.RGBA.size() << " vs " << b.RGBA.size();
    e.Max = HUGE_VAL;
    return e;
  }
  double s = 0;
  for (size_t k = 0; k < a.RGBA.size(); ++k)
  {
    const double d = std::fabs(a.RGBA[k] - b.RGBA[k]);
    s += d * d;
    if (!(d <= e.Max))
    {
      e.Max = d;
      e.WorstPixel = static_cast<int>(k / 4);
      e.WorstChannel = static_cast<int>(k % 4);
    }
  }
  e.Rms = std::sqrt(s / a.RGBA.size());
  return e;
}

/// " at pixel (i, j) channel c" of the worst difference, for failure messages.
inline std::string Where(const Image& img, const ErrorStats& e)
{
  if (e.WorstPixel < 0 || img.W == 0)
  {
    return "";
  }
  return " at pixel (" + std::to_string(e.WorstPixel % img.W) + ", " +
    std::to_string(e.WorstPixel / img.W) + ") channel " + std::to_string(e.WorstChannel);
}

/// Guards against passing a test on an (almost) empty image.
inline double MaxAlpha(const Image& img)
{
  double m = 0;
  for (size_t k = 3; k < img.RGBA.size(); k += 4)
  {
    m = std::max(m, img.RGBA[k]);
  }
  return m;
}

inline vtkSmartPointer<vtkCurvedQuadraticRayCaster> MakeCaster(
  vtkUnstructuredGrid* g, vtkCamera* cam, vtkVolumeProperty* prop, int w, int h)
{
  auto rc = vtkSmartPointer<vtkCurvedQuadraticRayCaster>::New();
  rc->SetInputData(g);
  rc->SetCamera(cam);
  rc->SetVolumeProperty(prop);
  rc->SetImageSize(w, h);
  return rc;
}

//------------------------------------------------------------------------------
// Independent marcher on the intake's element table (cqReference.h): point
// location, exact inversion and the midpoint rule, sharing no ray-tracing code
// with the filter.
//------------------------------------------------------------------------------
struct Marcher
{
  vtkCurvedQuadraticIntake Intake;
  cq::PointLocator Locator;
  cq::TransferFunction TF;
  bool Ok = false;

  /// `tf` is the transfer function built independently of the pipeline
  /// utility. Ok stays false (after a failure is reported) if intake fails.
  Marcher(vtkUnstructuredGrid* g, vtkDataArray* scalars, bool cellData, int vectorMode,
    int component, const cq::TransferFunction& tf)
  {
    cq::MeshOptions opt;
    std::string err;
    std::vector<std::string> warn;
    if (!Intake.UpdateMesh(g, opt, err, warn))
    {
      ADD_FAILURE() << "intake: " << err;
      return;
    }
    if (!Intake.UpdateField(scalars, cellData, vectorMode, component, err))
    {
      ADD_FAILURE() << "intake field: " << err;
      return;
    }
    Locator.Build(Intake.GetMesh());
    TF = tf;
    Ok = true;
  }
  /// The world ray in the element table's local frame (world = Origin + local).
  cq::Ray Local(const cq::Ray& world) const
  {
    cq::Ray r = world;
    r.Origin = world.Origin - Intake.GetMesh().Origin;
    return r;
  }
  /// rgba of the world ray `world` (unit direction) marched with `step`.
  void March(const cq::Ray& world, double step, double rgba[4]) const
  {
    const cq::Ray r = Local(world);
    cq::MarchRay(Locator, Intake.GetField().data(), TF, r, cq::RayExtent(Locator, r), step, rgba);
  }
};
//------------------------------------------------------------------------------
// Transfer functions, given once and turned into both a vtkVolumeProperty and
// an independent cq::TransferFunction (not through the pipeline utility).
//------------------------------------------------------------------------------
struct TFSpec
{
  std::vector<std::array<double, 2>> Opacity; // (x, a)
  std::vector<std::array<double, 4>> Color;   // (x, r, g, b)
  double Unit = 1;
};

inline vtkSmartPointer<vtkVolumeProperty> MakeProperty(const TFSpec& s)
{
  vtkNew<vtkPiecewiseFunction> o;
  for (const auto& n : s.Opacity)
  {
    o->AddPoint(n[0], n[1]);
  }
  vtkNew<vtkColorTransferFunction> c;
  c->SetColorSpaceToRGB();
  for (const auto& n : s.Color)
  {
    c->AddRGBPoint(n[0], n[1], n[2], n[3]);
  }
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  p->SetScalarOpacity(o);
  p->SetColor(c);
  p->SetScalarOpacityUnitDistance(s.Unit);
  p->SetInterpolationTypeToLinear();
  p->ShadeOff();
  return p;
}

inline cq::TransferFunction MakeCqTF(const TFSpec& s)
{
  cq::TransferFunction tf;
  for (const auto& n : s.Opacity)
  {
    tf.OpacityX.push_back(n[0]);
    tf.Opacity.push_back(n[1]);
  }
  for (const auto& n : s.Color)
  {
    tf.ColorX.push_back(n[0]);
    tf.R.push_back(n[1]);
    tf.G.push_back(n[2]);
    tf.B.push_back(n[3]);
  }
  tf.UnitDistance = s.Unit;
  EXPECT_TRUE(tf.Finalize());
  return tf;
}

inline TFSpec ConstantTF(double a, const double c[3])
{
  TFSpec s;
  s.Opacity = { { 0.0, a }, { 1.0, a } };
  s.Color = { { 0.0, c[0], c[1], c[2] }, { 1.0, c[0], c[1], c[2] } };
  s.Unit = 0.25;
  return s;
}

/// Ray (unit direction) against the box [lo, hi] (per axis), clipped to s >= 0.
inline bool BoxChord(
  const cq::Ray& r, const cq::Vec3& lo, const cq::Vec3& hi, double& s0, double& s1)
{
  s0 = 0;
  s1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k)
  {
    const double o = r.Origin[k], d = r.Direction[k];
    if (d == 0)
    {
      if (o < lo[k] || o > hi[k])
      {
        return false;
      }
      continue;
    }
    double a = (lo[k] - o) / d, b = (hi[k] - o) / d;
    if (a > b)
    {
      std::swap(a, b);
    }
    s0 = std::max(s0, a);
    s1 = std::min(s1, b);
  }
  return s1 > s0;
}

/// Ray (unit direction) against the box [lo, hi]^3, clipped to s >= 0.
inline bool Slab(const cq::Ray& r, double lo, double hi, double& s0, double& s1)
{
  return BoxChord(r, cq::Vec3(lo, lo, lo), cq::Vec3(hi, hi, hi), s0, s1);
}

inline vtkSmartPointer<vtkCamera> MakeCamera(const cq::Vec3& pos, const cq::Vec3& focal,
  const cq::Vec3& up, double angle = 30, bool parallel = false, double scale = 1)
{
  auto c = vtkSmartPointer<vtkCamera>::New();
  c->SetPosition(pos.x, pos.y, pos.z);
  c->SetFocalPoint(focal.x, focal.y, focal.z);
  c->SetViewUp(up.x, up.y, up.z);
  c->SetViewAngle(angle);
  c->SetParallelProjection(parallel);
  c->SetParallelScale(scale);
  return c;
}

/// Reference settings: the exact method at tight tolerances, no early stop.
/// 1e-9 (the default here) is converged to ~1e-8 (TestRayCasterPaperScenes
/// asserts 1e-9 against 1e-11 within 1e-5 and prints ~1e-8), far below the
/// 1e-3 these tests ask of the defaults, at a fraction of the cost of 1e-11.
inline void SetReferenceAccuracy(vtkCurvedQuadraticRayCaster* rc, double tol = 1e-9)
{
  rc->SetMethodToExact();
  rc->SetFieldTolerance(tol);
  rc->SetIntegrationTolerance(tol);
  rc->SetTerminationTransmittance(0);
}

/// Checks `img` against the marcher at `pixels`, with steps h and h/2.
/// Returns the largest |img - march(h/2)| and the largest |march(h) - march(h/2)|.
inline void MarchCheck(const Marcher& m, const ContractRays& rays, const Image& img,
  const std::vector<std::array<int, 2>>& pixels, double h, double& maxErr, double& maxConv)
{
  maxErr = maxConv = 0;
  for (const auto& p : pixels)
  {
    const cq::Ray r = rays.Pixel(p[0], p[1]);
    double coarse[4], fine[4];
    m.March(r, h, coarse);
    m.March(r, h / 2, fine);
    for (int c = 0; c < 4; ++c)
    {
      maxConv = std::max(maxConv, std::fabs(coarse[c] - fine[c]));
      maxErr = std::max(maxErr, std::fabs(img.At(p[0], p[1], c) - fine[c]));
    }
  }
}

inline std::vector<std::array<int, 2>> SpreadPixels(int w, int h, int n, uint64_t seed)
{
  Rng rng(seed);
  std::vector<std::array<int, 2>> out;
  for (int k = 0; k < n; ++k)
  {
    out.push_back({ static_cast<int>(rng.Uniform() * w), static_cast<int>(rng.Uniform() * h) });
  }
  return out;
}

} // namespace cqtest

#endif
