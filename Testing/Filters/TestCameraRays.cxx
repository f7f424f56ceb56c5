// SPDX-License-Identifier: BSD-3-Clause
// The rays of vtkCurvedQuadraticCamera against VTK's own projection: a point
// on the ray of pixel (i, j) projects, through the matrices VTK uses, onto
// the centre of that pixel, for every camera setting (WindowCenter,
// ViewShear, UseHorizontalViewAngle, off-axis and explicit projections, user,
// user-view and model transforms), perspective and parallel. The renderer's
// WorldToDisplay is the reference where it applies: it ignores the model
// transform (VTK's OpenGL camera applies it, GetKeyMatrices), so that case
// is checked against projection x model-view. For an ordinary camera the rays
// equal the contract's frame form (ContractRays) to round-off.
#include "cqRayCasterTestUtil.h"
#include "vtkCurvedQuadraticCamera.h"

#include "vtkCamera.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkTransform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace
{
constexpr int kW = 64, kH = 40;

vtkSmartPointer<vtkCamera> BaseCamera(bool parallel)
{
  auto cam = vtkSmartPointer<vtkCamera>::New();
  cam->SetPosition(0.3, -2.0, 4.0);
  cam->SetFocalPoint(0.5, 0.4, 0.5);
  cam->SetViewUp(0.1, 1, 0.2);
  cam->SetViewAngle(35);
  cam->SetClippingRange(0.5, 20);
  cam->SetParallelProjection(parallel);
  cam->SetParallelScale(1.3);
  return cam;
}

// Display coordinates of world point p through a vtkRenderer of kW x kH
// pixels (pixel (i, j)'s centre is (i + 0.5, j + 0.5)).
void RendererDisplay(vtkCamera* cam, const cq::Vec3& p, double& dx, double& dy)
{
  vtkNew<vtkRenderWindow> window; // never rendered: only its size is read
  window->SetSize(kW, kH);
  vtkNew<vtkRenderer> ren;
  window->AddRenderer(ren);
  ren->SetActiveCamera(cam);
  ren->SetWorldPoint(p.x, p.y, p.z, 1.0);
  ren->WorldToDisplay();
  double d[3];
  ren->GetDisplayPoint(d);
  dx = d[0];
  dy = d[1];
}

// Display coordinates through projection x model-view (the matrices VTK's
// OpenGL camera draws with).
void KeyMatrixDisplay(vtkCamera* cam, const cq::Vec3& p, double& dx, double& dy)
{
  double m[16];
  vtkMatrix4x4::Multiply4x4(cam->GetProjectionTransformMatrix(double(kW) / kH, -1, 1)->GetData(),
    cam->GetModelViewTransformMatrix()->GetData(), m);
  const double in[4] = { p.x, p.y, p.z, 1 };
  double c[4];
  vtkMatrix4x4::MultiplyPoint(m, in, c);
  dx = (c[0] / c[3] + 1) * kW / 2;
  dy = (c[1] / c[3] + 1) * kH / 2;
}

struct Setting
{
  std::string Name;
  std::function<void(vtkCamera*)> Apply;
  bool ModelTransform = false;
};

std::vector<Setting> Settings()
{
  std::vector<Setting> s;
  s.push_back({ "plain", [](vtkCamera*) {} });
  s.push_back({ "WindowCenter", [](vtkCamera* c) { c->SetWindowCenter(0.3, -0.2); } });
  s.push_back({ "ViewShear", [](vtkCamera* c) { c->SetViewShear(0.25, -0.1, 1.5); } });
  s.push_back({ "UseHorizontalViewAngle", [](vtkCamera* c) { c->UseHorizontalViewAngleOn(); } });
  s.push_back({ "UseOffAxisProjection",
    [](vtkCamera* c)
    {
      c->UseOffAxisProjectionOn();
      c->SetScreenBottomLeft(-0.6, -0.3, -1.0);
      c->SetScreenBottomRight(0.8, -0.3, -1.0);
      c->SetScreenTopRight(0.8, 0.5, -1.0);
      double eye[3] = { 0.1, 0.05, 0.3 };
      c->SetEyePosition(eye);
    } });
  s.push_back({ "UseExplicitProjectionTransformMatrix",
    [](vtkCamera* c)
    {
      vtkNew<vtkMatrix4x4> p;
      // An oblique frustum: left -0.3, right 0.5, bottom -0.2, top 0.4, near 1, far 10.
      const double l = -0.3, r = 0.5, b = -0.2, t = 0.4, n = 1, f = 10;
      const double e[16] = { 2 * n / (r - l), 0, (r + l) / (r - l), 0, 0, 2 * n / (t - b),
        (t + b) / (t - b), 0, 0, 0, -(f + n) / (f - n), -2 * f * n / (f - n), 0, 0, -1, 0 };
      p->DeepCopy(e);
      c->SetExplicitProjectionTransformMatrix(p);
      c->UseExplicitProjectionTransformMatrixOn();
    } });
  s.push_back({ "UserTransform",
    [](vtkCamera* c)
    {
      vtkNew<vtkTransform> t;
      t->Scale(1.2, 0.8, 1.0);
      t->Translate(0.05, -0.1, 0);
      c->SetUserTransform(t);
    } });
  s.push_back({ "UserViewTransform",
    [](vtkCamera* c)
    {
      vtkNew<vtkTransform> t;
      t->RotateZ(12);
      t->Translate(0.2, 0.1, -0.3);
      c->SetUserViewTransform(t);
    } });
  Setting model{ "ModelTransformMatrix",
    [](vtkCamera* c)
    {
      vtkNew<vtkTransform> t;
      t->RotateX(20);
      t->Scale(1.0, 1.5, 0.7); // not a similarity
      t->Translate(0.1, 0, 0.2);
      c->SetModelTransformMatrix(t->GetMatrix());
    } };
  model.ModelTransform = true;
  s.push_back(model);
  return s;
}
} // namespace

// Points along every checked ray project onto the pixel's centre to 1e-9 of a
// pixel: the rays are the pixels' lines of sight through VTK's matrices.
TEST(CameraRays, EverySettingLandsOnItsPixel)
{
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pi(0, kW - 1), pj(0, kH - 1);
  std::uniform_real_distribution<double> ps(0.5, 8.0);
  const double bounds[6] = { 0, 1, 0, 1, 0, 1 };
  for (bool parallel : { false, true })
  {
    for (const Setting& setting : Settings())
    {
      if (parallel && setting.Name == "UseExplicitProjectionTransformMatrix")
      {
        continue; // the explicit matrix is a perspective one
      }
      auto cam = BaseCamera(parallel);
      setting.Apply(cam);
      cq::CameraRays rays;
      std::string error;
      ASSERT_TRUE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), rays, error))
        << setting.Name << ": " << error;
      EXPECT_EQ(rays.Parallel, parallel) << setting.Name;
      double worst = 0;
      for (int k = 0; k < 40; ++k)
      {
        const int i = k == 0 ? 0 : (k == 1 ? kW - 1 : pi(rng));
        const int j = k == 0 ? 0 : (k == 1 ? kH - 1 : pj(rng));
        const cq::Ray r = rays.PixelRay(i, j);
        ASSERT_NEAR(cq::Norm(r.Direction), 1.0, 1e-14);
        const cq::Vec3 p = r.Origin + ps(rng) * r.Direction;
        double dx, dy;
        if (setting.ModelTransform)
        {
          KeyMatrixDisplay(cam, p, dx, dy);
        }
        else
        {
          RendererDisplay(cam, p, dx, dy);
        }
        worst = std::max({ worst, std::abs(dx - (i + 0.5)), std::abs(dy - (j + 0.5)) });
      }
      EXPECT_LE(worst, 1e-9) << setting.Name << (parallel ? " (parallel)" : " (perspective)");
    }
  }
}

// Rays point away from the camera, into the view: a point in front of the
// camera (between the near and far planes) is reached with s > 0; parallel
// rays start on the plane through the position normal to the view direction.
TEST(CameraRays, OriginsAndDirectionsOfAnOrdinaryCameraFollowTheFrameForm)
{
  const double bounds[6] = { 0, 1, 0, 1, 0, 1 };
  for (bool parallel : { false, true })
  {
    auto cam = BaseCamera(parallel);
    cq::CameraRays rays;
    std::string error;
    ASSERT_TRUE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), rays, error))
      << error;
    const cqtest::ContractRays contract(cam, kW, kH);
    double worstO = 0, worstD = 0;
    for (int j = 0; j < kH; j += 3)
    {
      for (int i = 0; i < kW; i += 3)
      {
        const cq::Ray a = rays.PixelRay(i, j), b = contract.Pixel(i, j);
        worstO = std::max(worstO, cq::Norm(a.Origin - b.Origin));
        worstD = std::max(worstD, cq::Norm(a.Direction - b.Direction));
      }
    }
    // Round-off of the matrix inversion (condition ~ far / near = 40).
    EXPECT_LE(worstO, 1e-12) << (parallel ? "parallel" : "perspective");
    EXPECT_LE(worstD, 1e-12) << (parallel ? "parallel" : "perspective");
  }
}

// A shift moves the origins only (the mesh-local frame); the directions stay
// the same to round-off (the shift is composed into the matrix).
TEST(CameraRays, ShiftMovesOriginsOnly)
{
  const double bounds[6] = { 0, 1, 0, 1, 0, 1 };
  const cq::Vec3 shift(1e3, -2e3, 5e2);
  for (bool parallel : { false, true })
  {
    auto cam = BaseCamera(parallel);
    cq::CameraRays a, b;
    std::string error;
    ASSERT_TRUE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), a, error));
    ASSERT_TRUE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, shift, b, error));
    for (int j : { 0, kH - 1 })
    {
      for (int i : { 0, kW / 2, kW - 1 })
      {
        const cq::Ray ra = a.PixelRay(i, j), rb = b.PixelRay(i, j);
        EXPECT_LE(cq::Norm(ra.Origin - shift - rb.Origin), 1e-12 * 2e3);
        EXPECT_LE(cq::Norm(ra.Direction - rb.Direction), 1e-12);
      }
    }
  }
}

// Degenerate cameras are refused with the reason.
TEST(CameraRays, DegenerateCamerasAreRefused)
{
  const double bounds[6] = { 0, 1, 0, 1, 0, 1 };
  cq::CameraRays rays;
  std::string error;
  {
    auto cam = BaseCamera(false);
    cam->SetViewUp(cam->GetDirectionOfProjection());
    EXPECT_FALSE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), rays, error));
    EXPECT_NE(error.find("view-up"), std::string::npos) << error;
  }
  {
    auto cam = BaseCamera(false);
    vtkNew<vtkMatrix4x4> zero;
    zero->Zero();
    cam->SetExplicitProjectionTransformMatrix(zero);
    cam->UseExplicitProjectionTransformMatrixOn();
    EXPECT_FALSE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), rays, error));
    EXPECT_NE(error.find("singular"), std::string::npos) << error;
  }
}

// Depth-buffer lengths: the point a depth value shows lies on the pixel's ray
// at the returned length; the cleared depth gives no limit.
TEST(CameraRays, RayLengthsFromDepthReachTheShownPoint)
{
  for (bool parallel : { false, true })
  {
    auto cam = BaseCamera(parallel);
    cam->SetWindowCenter(0.1, 0.2);
    std::vector<float> depth(kW * kH, 1.0f), lengths;
    for (size_t k = 0; k < depth.size(); k += 2)
    {
      depth[k] = 0.2f + 0.6f * float(k) / depth.size();
    }
    std::string error;
    ASSERT_TRUE(
      vtkCurvedQuadraticCamera::RayLengthsFromDepth(cam, kW, kH, depth.data(), lengths, error))
      << error;
    const double bounds[6] = { 0, 1, 0, 1, 0, 1 };
    cq::CameraRays rays;
    ASSERT_TRUE(vtkCurvedQuadraticCamera::MakeRays(cam, bounds, kW, kH, cq::Vec3(), rays, error));
    for (int j = 0; j < kH; ++j)
    {
      for (int i = 0; i < kW; ++i)
      {
        const size_t k = size_t(j) * kW + i;
        if (depth[k] == 1.0f)
        {
          EXPECT_EQ(lengths[k], vtkCurvedQuadraticCamera::kNoGeometry);
          continue;
        }
        const cq::Ray r = rays.PixelRay(i, j);
        const cq::Vec3 p = r.Origin + double(lengths[k]) * r.Direction;
        double dx, dy;
        KeyMatrixDisplay(cam, p, dx, dy);
        // float lengths: 6e-8 relative along the ray.
        EXPECT_NEAR(dx, i + 0.5, 1e-4);
        EXPECT_NEAR(dy, j + 0.5, 1e-4);
        EXPECT_GT(lengths[k], 0.0f);
      }
    }
  }
}
