// SPDX-License-Identifier: BSD-3-Clause
// Helpers shared by the vtkCurvedQuadraticRayCaster tests (TestRayCaster and
// TestRayCasterPaperScenes): timing, a seeded generator, DESIGN.md's rays
// built independently of the filter's camera code, reading and comparing the
// "RGBA" output, and the independent marcher of cqReference.h. One copy, so
// the two tests check the filter against the same yardstick.
#ifndef cqRayCasterTestUtil_h
#define cqRayCasterTestUtil_h

#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqIntegrate.h"
#include "cqReference.h"
#include "cqTypes.h"

#include "vtkCamera.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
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

/// Rays of DESIGN.md's contract, in world coordinates, unit directions.
/// Written from the contract, not through vtkCurvedQuadraticPipelineUtil, so a
/// contract slip in the filter's camera code shows up as an image error.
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
} // namespace cqtest

#endif
