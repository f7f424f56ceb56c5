// SPDX-License-Identifier: BSD-3-Clause
// vtkCurvedQuadraticVolumeMapper's looks besides the emission-absorption
// volume, in offscreen render windows (run under xvfb-run): the blend modes
// (maximum, minimum and average intensity, iso surfaces) and the SURFACE
// representation with its edges, forwarded to the ray caster. Opaque looks
// (the surface, an iso surface of opacity 1) must composite with opaque
// actors as geometry does: an actor in front hides them, they hide an actor
// behind them, and the actor shows where their rays miss. Where each pixel
// stands is known independently of the mapper: the ray caster's own "Depth"
// of the same rays and the actors' closed-form hits.
//
// Images are 128 x 96. One ray per pixel: the mapper's rays are the ray
// caster's bit for bit (TestVolumeMapper.cxx), so its pixels differ from the
// caster's "Colors" only by the colour buffer's 8-bit rounding (1 level).
#include "cqMapperTestUtil.h"
#include "cqTestUtil.h"

#include "vtkCellData.h"
#include "vtkContourValues.h"
#include "vtkCubeSource.h"
#include "vtkFloatArray.h"
#include "vtkUnsignedCharArray.h"

#include <cstring>
#include <functional>
#include <sstream>
#include <string>

namespace
{
constexpr int kWidth = 128;
constexpr int kHeight = 96;
/// The paper mesh's field f spans [0, 0.5625]; an iso value inside it.
constexpr double kIso = 0.3;

using cqmaptest::ChannelDiff;
using cqmaptest::CountDiffering;
using cqmaptest::CountLit;
using cqmaptest::Pixel;
using MessageCounter = cqtest::MessageObserver;

/// The twisted mesh, 128 x 96; `ramp`: cqrender's smooth ramp transfer
/// function (the projections read it as a plain opacity), else the paper's peaks.
struct Scene : cqmaptest::MapperScene
{
  explicit Scene(bool ramp = false)
    : MapperScene(kWidth, kHeight, ramp)
  {
  }

  /// Iso surfaces at `values`, every layer of opacity `opacity` (the scalar
  /// opacity made that constant; the colour map stays).
  void SetIso(std::initializer_list<double> values, double opacity)
  {
    vtkNew<vtkPiecewiseFunction> flat;
    flat->AddPoint(-1, opacity);
    flat->AddPoint(2, opacity);
    this->Property->SetScalarOpacity(flat);
    vtkContourValues* iso = this->Property->GetIsoSurfaceValues();
    iso->SetNumberOfContours(static_cast<int>(values.size()));
    int k = 0;
    for (double v : values)
    {
      iso->SetValue(k++, v);
    }
    this->Mapper->SetBlendModeToIsoSurface();
  }
};

const unsigned char* Colors(vtkImageData* cast, int i, int j)
{
  auto* c = vtkArrayDownCast<vtkUnsignedCharArray>(cast->GetPointData()->GetArray("Colors"));
  return c->GetPointer(4 * (static_cast<vtkIdType>(j) * kWidth + i));
}

/// Largest RGB difference between a window image and a cast's "Colors", and
/// the cast's pixels that are not black.
void CompareToCast(vtkImageData* image, vtkImageData* cast, int& worst, int& lit)
{
  worst = 0;
  lit = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const unsigned char* c = Colors(cast, i, j);
      worst = std::max(worst, ChannelDiff(c, Pixel(image, i, j)));
      lit += c[0] + c[1] + c[2] > 0;
    }
  }
}

/// An axis-aligned box.
struct Box
{
  double Min[3], Max[3];
  /// The box grown (f > 0) or shrunk (f < 0) by f of its size on every side.
  Box Scaled(double f) const
  {
    Box b = *this;
    for (int a = 0; a < 3; ++a)
    {
      const double g = f * (this->Max[a] - this->Min[a]);
      b.Min[a] -= g;
      b.Max[a] += g;
    }
    return b;
  }
};

/// First hit of a ray (unit direction) with a box from outside, -1 on a miss
/// (the slab method).
double BoxHit(const double o[3], const double d[3], const Box& b)
{
  double t0 = 0, t1 = 1e300;
  for (int a = 0; a < 3; ++a)
  {
    if (d[a] == 0)
    {
      if (o[a] < b.Min[a] || o[a] > b.Max[a])
      {
        return -1;
      }
      continue;
    }
    double ta = (b.Min[a] - o[a]) / d[a], tb = (b.Max[a] - o[a]) / d[a];
    if (ta > tb)
    {
      std::swap(ta, tb);
    }
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 ? t0 : -1;
}

/// An opaque, unlit box actor: its pixels are `rgb` exactly (up to the
/// colour buffer's rounding).
vtkSmartPointer<vtkActor> MakeBox(const Box& b, const double rgb[3])
{
  vtkNew<vtkCubeSource> cube;
  cube->SetBounds(b.Min[0], b.Max[0], b.Min[1], b.Max[1], b.Min[2], b.Max[2]);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(cube->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
  actor->GetProperty()->LightingOff();
  return actor;
}

/// What CheckOpaqueLook counted and measured.
struct OpaqueLookReport
{
  int SphereInFront = 0, SphereHidesLook = 0, LookInFront = 0, BoxHidden = 0;
  int BoxHiddenVisibly = 0, BoxSeen = 0, Background = 0, Missed = 0;
  int WorstSphereInFront = 0, WorstLookInFront = 0, WorstMissed = 0, WorstBoxColour = 0;
  int BoxNotBehind = 0;
  std::string Text() const
  {
    std::ostringstream s;
    s << "sphere in front " << SphereInFront << " (hiding the look visibly " << SphereHidesLook
      << ", worst " << WorstSphereInFront << "), look in front " << LookInFront << " (worst "
      << WorstLookInFront << "; over the box " << BoxHidden << ", visibly " << BoxHiddenVisibly
      << "), missed " << Missed << " (worst " << WorstMissed << "; box " << BoxSeen
      << ", its colour worst " << WorstBoxColour << "; background " << Background << ")";
    return s.str();
  }
};

/// An opaque look (set up by `configure`) between a sphere actor in front of
/// part of the mesh and a box actor behind all of it: every pixel is the
/// sphere's where the sphere is in front of the look's first opaque hit (the
/// cast's "Depth"), the cast's colour where that hit is in front of the
/// sphere (the box behind hidden), and what the geometry alone shows where
/// the rays miss the look (the box, in its colour where it is surely hit).
OpaqueLookReport CheckOpaqueLook(const std::function<void(Scene&)>& configure)
{
  Scene scene;
  configure(scene);
  vtkCamera* camera = scene.Camera();
  double position[3], focal[3];
  camera->GetPosition(position);
  camera->GetFocalPoint(focal);
  double toCamera[3] = { position[0] - focal[0], position[1] - focal[1], position[2] - focal[2] };
  vtkMath::Normalize(toCamera);
  double right[3], up[3];
  camera->GetViewUp(up);
  vtkMath::Cross(up, toCamera, right); // the image's +x
  vtkMath::Normalize(right);
  // The mesh, [-1/2, 1/2]^3 twisted about z, lies within 0.9 of the origin
  // (the focal point) and within |y| <= 0.71: a sphere of radius 0.25 at 1.2
  // towards the camera is in front of it, moved right so that it covers part
  // of the mesh's image; a wall at y in [1.4, 1.5] is behind all of it (the
  // camera is at y = -2.4 and every ray runs towards +y) and shows around
  // its silhouette.
  double centre[3];
  for (int a = 0; a < 3; ++a)
  {
    centre[a] = focal[a] + 1.2 * toCamera[a] + 0.25 * right[a];
  }
  const double radius = 0.25;
  const Box box = { { -2.5, 1.4, -2.0 }, { 0.5, 1.5, 0.0 } };
  const double boxColour[3] = { 0.2, 0.8, 0.3 };
  const unsigned char boxBytes[3] = { 51, 204, 77 };
  scene.Renderer->AddActor(cqmaptest::MakeSphere(centre, radius));
  scene.Renderer->AddActor(MakeBox(box, boxColour));

  scene.Volume->VisibilityOff();
  auto geometry = scene.Grab();
  scene.Volume->VisibilityOn();
  auto both = scene.Grab();
  auto cast = scene.RayCast(true);
  vtkDataArray* depth = cast->GetPointData()->GetArray("Depth");
  OpaqueLookReport r;
  EXPECT_NE(depth, nullptr);
  if (!depth)
  {
    return r;
  }
  // Depths compared with a margin far above the 24-bit depth buffer's
  // resolution here (~1e-6 at distances of 2 to 6) and the ray caster's
  // round-off; the polygons of the sphere lie between radii 0.99 r and r,
  // and 1% of the box's side absorbs the rasterisation at its edges.
  constexpr double kMargin = 1e-3;
  const Box surelyBox = box.Scaled(-0.01), maybeBox = box.Scaled(0.01);
  const unsigned char black[3] = { 0, 0, 0 };
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      double o[3], d[3];
      cqmaptest::PixelRay(camera, i, j, kWidth, kHeight, o, d);
      const double look = depth->GetComponent(j * kWidth + i, 0);
      const double sphereFar = cqmaptest::SphereHit(o, d, centre, 0.99 * radius);
      const double sphereNear = cqmaptest::SphereHit(o, d, centre, radius);
      const double boxHit = BoxHit(o, d, surelyBox);
      const unsigned char* b = Pixel(both, i, j);
      const unsigned char* g = Pixel(geometry, i, j);
      const unsigned char* c = Colors(cast, i, j);
      if (look >= 0 && sphereFar >= 0 && sphereFar < look - kMargin)
      {
        // The sphere's polygons are hit before the look: the sphere alone.
        ++r.SphereInFront;
        r.SphereHidesLook += ChannelDiff(c, g) > 8;
        r.WorstSphereInFront = std::max(r.WorstSphereInFront, ChannelDiff(b, g));
      }
      else if (look >= 0 && (sphereNear < 0 || sphereNear > look + kMargin))
      {
        // The look is hit first and is opaque: its colour, whatever is behind.
        ++r.LookInFront;
        r.WorstLookInFront = std::max(r.WorstLookInFront, ChannelDiff(b, c));
        if (boxHit >= 0 && sphereNear < 0)
        {
          ++r.BoxHidden;
          r.BoxHiddenVisibly += ChannelDiff(g, c) > 8;
          r.BoxNotBehind += boxHit <= look;
        }
      }
      else if (look < 0)
      {
        // No opaque hit: the volume leaves the pixel as the geometry drew it.
        ++r.Missed;
        r.WorstMissed = std::max(r.WorstMissed, ChannelDiff(b, g));
        if (boxHit >= 0 && sphereNear < 0)
        {
          ++r.BoxSeen;
          r.WorstBoxColour = std::max(r.WorstBoxColour, ChannelDiff(g, boxBytes));
        }
        else if (BoxHit(o, d, maybeBox) < 0 && sphereNear < 0)
        {
          ++r.Background;
          r.WorstBoxColour = std::max(r.WorstBoxColour, ChannelDiff(g, black));
        }
      }
    }
  }
  return r;
}

void ExpectOpaqueLook(const OpaqueLookReport& r)
{
  // Enough pixels of every kind for the checks to mean something.
  EXPECT_GT(r.SphereInFront, 300) << r.Text();
  EXPECT_GT(r.SphereHidesLook, 200) << r.Text();
  EXPECT_GT(r.LookInFront, 1000) << r.Text();
  EXPECT_GT(r.BoxHiddenVisibly, 500) << r.Text();
  EXPECT_GT(r.BoxSeen, 500) << r.Text();
  EXPECT_GT(r.Background, 200) << r.Text();
  EXPECT_EQ(r.BoxNotBehind, 0) << "the box must lie behind the look: " << r.Text();
  // The sphere's pixels come back unchanged; the look's are the caster's to
  // the colour buffer's rounding; missed pixels are copied back untouched.
  EXPECT_LE(r.WorstSphereInFront, 0) << r.Text();
  EXPECT_LE(r.WorstLookInFront, 1) << r.Text();
  EXPECT_LE(r.WorstMissed, 0) << r.Text();
  // The geometry is where it was put (unlit box colour, black background).
  EXPECT_LE(r.WorstBoxColour, 1) << r.Text();
}
}

//------------------------------------------------------------------------------
// The surface: opaque, hides the box behind it, hidden by the sphere in front.
TEST(VolumeMapperLooks, SurfaceCompositesWithOpaqueGeometry)
{
  const OpaqueLookReport r =
    CheckOpaqueLook([](Scene& scene) { scene.Mapper->SetRepresentationToSurface(); });
  ExpectOpaqueLook(r);
  std::cout << "surface: " << r.Text() << "\n";
}

// The same with element edges drawn on it (still opaque).
TEST(VolumeMapperLooks, SurfaceWithEdgesCompositesWithOpaqueGeometry)
{
  const OpaqueLookReport r = CheckOpaqueLook(
    [](Scene& scene)
    {
      scene.Mapper->SetRepresentationToSurface();
      scene.Mapper->EdgeVisibilityOn();
      scene.Mapper->SetEdgeWidth(1.5);
      scene.Mapper->SetEdgeColor(1, 1, 0);
    });
  ExpectOpaqueLook(r);
}

// An iso surface of opacity 1: the first crossing ends the ray.
TEST(VolumeMapperLooks, OpaqueIsoSurfaceCompositesWithOpaqueGeometry)
{
  const OpaqueLookReport r = CheckOpaqueLook([](Scene& scene) { scene.SetIso({ kIso }, 1.0); });
  ExpectOpaqueLook(r);
  std::cout << "iso: " << r.Text() << "\n";
}

//------------------------------------------------------------------------------
// Every look reaches the ray caster: with nothing else in the renderer the
// window is the caster's own image of that look, and each differs from the
// emission-absorption volume.
TEST(VolumeMapperLooks, EveryLookMatchesTheRayCaster)
{
  Scene composite(true);
  auto reference = composite.Grab();
  ASSERT_GT(CountLit(reference), 2000);
  const char* names[] = { "maximum intensity", "minimum intensity", "average intensity",
    "nested iso surfaces", "surface", "surface with edges" };
  for (int look = 0; look < 6; ++look)
  {
    Scene scene(true);
    vtkNew<MessageCounter> messages;
    messages->Watch(scene.Mapper);
    vtkCurvedQuadraticVolumeMapper* m = scene.Mapper;
    switch (look)
    {
      case 0:
        m->SetBlendModeToMaximumIntensity();
        break;
      case 1:
        m->SetBlendModeToMinimumIntensity();
        break;
      case 2:
        m->SetBlendModeToAverageIntensity();
        break;
      case 3:
        scene.SetIso({ 0.15, kIso, 0.45 }, 0.4);
        break;
      case 4:
        m->SetRepresentationToSurface();
        break;
      default:
        m->SetRepresentationToSurface();
        m->EdgeVisibilityOn();
        m->SetEdgeWidth(2);
        m->SetEdgeColor(1, 0, 0);
        break;
    }
    auto image = scene.Grab();
    auto cast = scene.RayCast();
    int worst = 0, lit = 0;
    CompareToCast(image, cast, worst, lit);
    EXPECT_GT(lit, 2000) << names[look];
    EXPECT_LE(worst, 1) << names[look];
    EXPECT_GT(CountDiffering(image, reference, 8), 1000) << names[look] << " looks like the volume";
    EXPECT_EQ(messages->Errors, 0) << names[look] << ": " << messages->LastError;
    EXPECT_EQ(messages->Warnings, 0) << names[look] << ": " << messages->LastWarning;
    EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 1) << names[look];
  }
}

//------------------------------------------------------------------------------
// Blend modes the mapper does not draw (vtkVolumeMapper's ADDITIVE_BLEND 4,
// SLICE_BLEND 6, values of no mode): one error, however many frames, nothing
// drawn; a new bad value is said again, a good one draws.
TEST(VolumeMapperLooks, BadBlendModeIsOneError)
{
  Scene scene;
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  scene.Mapper->SetBlendMode(4);
  for (int k = 0; k < 3; ++k)
  {
    scene.Camera()->Azimuth(5);
    EXPECT_EQ(CountLit(scene.Grab()), 0);
  }
  EXPECT_EQ(messages->Errors, 1) << messages->LastError;
  EXPECT_NE(messages->LastError.find("BlendMode 4 is not supported: use vtkVolumeMapper's "
                                     "COMPOSITE_BLEND (0), MAXIMUM_INTENSITY_BLEND (1), "
                                     "MINIMUM_INTENSITY_BLEND (2), AVERAGE_INTENSITY_BLEND (3) "
                                     "or ISOSURFACE_BLEND (5)"),
    std::string::npos)
    << messages->LastError;
  EXPECT_EQ(scene.Mapper->GetNumberOfRayCasts(), 0);
  for (int bad : { 6, -1, 42 })
  {
    scene.Mapper->SetBlendMode(bad);
    scene.Grab();
    scene.Grab();
  }
  EXPECT_EQ(messages->Errors, 4) << messages->LastError;
  EXPECT_NE(messages->LastError.find("BlendMode 42 is not supported"), std::string::npos)
    << messages->LastError;
  // The surface does not use the blend mode, but a bad one is still refused
  // (as the ray caster refuses it).
  scene.Mapper->SetRepresentationToSurface();
  scene.Grab();
  EXPECT_EQ(messages->Errors, 5) << messages->LastError;
  scene.Mapper->SetRepresentationToVolume();
  scene.SetIso({ kIso }, 1.0);
  EXPECT_GT(CountLit(scene.Grab()), 1000);
  EXPECT_EQ(messages->Errors, 5) << messages->LastError;
  EXPECT_EQ(messages->Warnings, 0) << messages->LastWarning;
}

//------------------------------------------------------------------------------
// Two mappers render the same look bit for bit, and one mapper changed and
// changed back renders its first image again.
TEST(VolumeMapperLooks, BitIdenticalRendersTwiceInARow)
{
  const std::function<void(Scene&)> looks[] = {
    [](Scene& s)
    {
      s.Mapper->SetRepresentationToSurface();
      s.Mapper->EdgeVisibilityOn();
    },
    [](Scene& s) {
      s.SetIso({ 0.15, kIso, 0.45 }, 0.4);
    },
    [](Scene& s) { s.Mapper->SetBlendModeToMaximumIntensity(); },
  };
  for (int look = 0; look < 3; ++look)
  {
    Scene a(true), b(true);
    looks[look](a);
    looks[look](b);
    auto first = a.Grab();
    auto second = b.Grab();
    EXPECT_GT(CountLit(first), 1000) << "look " << look;
    EXPECT_EQ(CountDiffering(first, second, 0), 0) << "look " << look;
    auto castA = a.LastCast(), castB = b.LastCast();
    auto* ra = vtkArrayDownCast<vtkFloatArray>(castA->GetPointData()->GetArray("RGBA"));
    auto* rb = vtkArrayDownCast<vtkFloatArray>(castB->GetPointData()->GetArray("RGBA"));
    ASSERT_NE(ra, nullptr);
    ASSERT_NE(rb, nullptr);
    ASSERT_EQ(ra->GetNumberOfValues(), rb->GetNumberOfValues());
    EXPECT_EQ(std::memcmp(ra->GetPointer(0), rb->GetPointer(0),
                sizeof(float) * static_cast<size_t>(ra->GetNumberOfValues())),
      0)
      << "look " << look;

    // Changed (the camera turned) and back: cast three times, the last
    // image the first one.
    a.Camera()->Azimuth(20);
    EXPECT_GT(CountDiffering(first, a.Grab(), 8), 500) << "look " << look;
    a.Camera()->Azimuth(-20);
    auto back = a.Grab();
    EXPECT_EQ(a.Mapper->GetNumberOfRayCasts(), 3) << "look " << look;
    EXPECT_LE(CountDiffering(first, back, 0), 0) << "look " << look;
  }
}

//------------------------------------------------------------------------------
// Every look setting re-casts when it changes (and the image shows it) and
// only then; the surface of a mesh without scalars is drawn in SurfaceColor.
TEST(VolumeMapperLooks, SettingsReCastOnlyWhenTheyChange)
{
  Scene scene;
  scene.Source->Update();
  vtkNew<vtkUnstructuredGrid> bare; // the mesh without any array
  bare->ShallowCopy(scene.Source->GetOutput());
  bare->GetPointData()->Initialize();
  bare->GetCellData()->Initialize();
  scene.Mapper->SetInputData(bare);
  vtkNew<MessageCounter> messages;
  messages->Watch(scene.Mapper);
  vtkCurvedQuadraticVolumeMapper* m = scene.Mapper;
  m->SetRepresentationToSurface();
  auto last = scene.Grab();
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;
  EXPECT_GT(CountLit(last), 2000);
  vtkIdType casts = m->GetNumberOfRayCasts();
  EXPECT_EQ(casts, 1);
  // A white surface without scalars: lit gray levels, R = G = B everywhere.
  int colouredPixels = 0;
  for (int j = 0; j < kHeight; ++j)
  {
    for (int i = 0; i < kWidth; ++i)
    {
      const unsigned char* p = Pixel(last, i, j);
      colouredPixels += p[0] != p[1] || p[1] != p[2];
    }
  }
  EXPECT_EQ(colouredPixels, 0);

  // Setting what is already set: no change, no cast.
  const vtkMTimeType before = m->GetMTime();
  m->SetRepresentationToSurface();
  m->SetSurfaceColor(1, 1, 1);
  m->SetEdgeVisibility(false);
  m->SetEdgeWidth(1);
  m->SetEdgeColor(0, 0, 0);
  EXPECT_EQ(m->GetMTime(), before);
  EXPECT_EQ(CountDiffering(last, scene.Grab(), 0), 0);
  EXPECT_EQ(m->GetNumberOfRayCasts(), casts);

  // Each change: one more cast, a different picture.
  const std::pair<const char*, std::function<void()>> changes[] = {
    { "SurfaceColor", [m] { m->SetSurfaceColor(0.9, 0.3, 0.2); } },
    { "EdgeVisibility", [m] { m->EdgeVisibilityOn(); } },
    { "EdgeWidth", [m] { m->SetEdgeWidth(3); } },
    { "EdgeColor", [m] { m->SetEdgeColor(0.2, 0.3, 1); } },
  };
  for (const auto& change : changes)
  {
    change.second();
    auto image = scene.Grab();
    EXPECT_EQ(m->GetNumberOfRayCasts(), ++casts) << change.first;
    EXPECT_GT(CountDiffering(last, image, 8), 100) << change.first;
    last = image;
  }
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;

  // Back on the field: the volume's settings move it too.
  scene.Mapper->SetInputConnection(scene.Source->GetOutputPort());
  m->SetRepresentationToVolume();
  m->SetBlendModeToIsoSurface();
  scene.SetIso({ kIso }, 1.0);
  last = scene.Grab();
  EXPECT_EQ(m->GetNumberOfRayCasts(), ++casts);
  scene.Property->GetIsoSurfaceValues()->SetValue(0, 0.2);
  auto moved = scene.Grab();
  EXPECT_EQ(m->GetNumberOfRayCasts(), ++casts) << "a new iso value";
  EXPECT_GT(CountDiffering(last, moved, 8), 300) << "a new iso value";
  m->SetBlendModeToMinimumIntensity();
  last = scene.Grab();
  EXPECT_EQ(m->GetNumberOfRayCasts(), ++casts) << "a new blend mode";
  // Edge settings do not change the volume: no cast.
  m->SetEdgeWidth(5);
  m->SetEdgeColor(1, 1, 1);
  EXPECT_EQ(CountDiffering(last, scene.Grab(), 0), 0);
  EXPECT_EQ(m->GetNumberOfRayCasts(), casts) << "edges changed nothing the volume shows";
  EXPECT_EQ(messages->Errors, 0) << messages->LastError;

  std::ostringstream printed;
  m->Print(printed);
  for (const char* what : { "Representation: VOLUME", "SurfaceColor: 0.9, 0.3, 0.2",
         "EdgeVisibility: 1", "EdgeWidth: 5", "EdgeColor: 1, 1, 1", "BlendMode: 2" })
  {
    EXPECT_NE(printed.str().find(what), std::string::npos) << what << " in\n" << printed.str();
  }
}

//------------------------------------------------------------------------------
// ShadeOn lights the emission-absorption volume (the ray caster's lit
// volumes), with no warning, and the picture changes; the projections are
// not lit (as in VTK) and do not change.
TEST(VolumeMapperLooks, ShadeOnLightsTheCompositeVolume)
{
  for (int look = 0; look < 2; ++look)
  {
    Scene unlit, lit;
    lit.Property->ShadeOn();
    vtkNew<MessageCounter> messages;
    messages->Watch(lit.Mapper);
    if (look == 1)
    {
      unlit.Mapper->SetBlendModeToMaximumIntensity();
      lit.Mapper->SetBlendModeToMaximumIntensity();
    }
    auto a = unlit.Grab();
    auto b = lit.Grab();
    EXPECT_EQ(messages->Errors, 0) << messages->LastError;
    EXPECT_EQ(messages->Warnings, 0) << messages->LastWarning;
    const int differing = cqmaptest::CountDiffering(a, b, 2);
    if (look == 0)
    {
      EXPECT_GT(differing, cqmaptest::CountLit(a) / 4) << "the lit volume looks unlit";
    }
    else
    {
      EXPECT_EQ(differing, 0) << "a projection changed with ShadeOn";
    }
  }
}
