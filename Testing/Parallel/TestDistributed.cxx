// SPDX-License-Identifier: BSD-3-Clause
// Distributed ray casting and cutting under mpirun (2, 3 and 4 ranks): every
// rank renders its piece of a mesh partitioned badly on purpose (cells dealt
// out in turn, non-convex blocks, one rank empty), and rank 0's image is
// compared with the one-process image of the whole mesh, which rank 0
// renders alone (SetController(nullptr)) as the reference.
//
// Tolerances: both images are within MaximumError E of the exact integral, so
// they agree to 2 E; at E = 1e-7 that is below 1e-6 (the RGBA output is float,
// ~6e-8 relative). The cutter's pieces work in the whole mesh's frame and
// settle each inversion from a start that does not depend on the row's
// history, so the cut is the one-process cut bit for bit.
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"

#include "cqTestUtil.h"

#include "vtkCallbackCommand.h"
#include "vtkCamera.h"
#include "vtkCellData.h"
#include "vtkColorTransferFunction.h"
#include "vtkContourValues.h"
#include "vtkExecutive.h"
#include "vtkExtractUnstructuredGridPiece.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkMPIController.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"
#include "vtkXMLPUnstructuredGridReader.h"
#include "vtkXMLPUnstructuredGridWriter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace
{
vtkMultiProcessController* Controller()
{
  return vtkMultiProcessController::GetGlobalController();
}
int Rank()
{
  return Controller()->GetLocalProcessId();
}
int Ranks()
{
  return Controller()->GetNumberOfProcesses();
}

/// The cells of `g` that `owner` gives to `rank`, with all points and their data.
vtkSmartPointer<vtkUnstructuredGrid> Piece(
  vtkUnstructuredGrid* g, const std::function<int(vtkIdType)>& owner, int rank)
{
  auto p = vtkSmartPointer<vtkUnstructuredGrid>::New();
  p->SetPoints(g->GetPoints());
  p->GetPointData()->ShallowCopy(g->GetPointData());
  p->Allocate(g->GetNumberOfCells());
  vtkNew<vtkIdList> ids;
  std::vector<vtkIdType> kept;
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    if (owner(c) == rank)
    {
      g->GetCellPoints(c, ids);
      p->InsertNextCell(g->GetCellType(c), ids);
      kept.push_back(c);
    }
  }
  vtkCellData* in = g->GetCellData();
  vtkCellData* out = p->GetCellData();
  out->CopyAllocate(in, static_cast<vtkIdType>(kept.size()));
  for (size_t k = 0; k < kept.size(); ++k)
  {
    out->CopyData(in, kept[k], static_cast<vtkIdType>(k));
  }
  return p;
}

/// The partitions: cells dealt out in turn; non-convex blocks (a
/// checkerboard of the cell centres, so each rank's piece has many parts);
/// and the turns over all ranks but the last, which gets nothing.
enum class Split
{
  Interleaved,
  Checkerboard,
  LastEmpty,
};

std::function<int(vtkIdType)> Owner(vtkUnstructuredGrid* g, Split split)
{
  const int n = Ranks();
  if (split == Split::Interleaved)
  {
    return [n](vtkIdType c) { return static_cast<int>(c % n); };
  }
  if (split == Split::LastEmpty)
  {
    return [n](vtkIdType c) { return static_cast<int>(c % std::max(1, n - 1)); };
  }
  double b[6];
  g->GetBounds(b);
  auto owners = std::make_shared<std::vector<int>>();
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c)
  {
    double cb[6];
    g->GetCell(c)->GetBounds(cb);
    int k = 0;
    for (int i = 0; i < 3; ++i)
    {
      const double x = 0.5 * (cb[2 * i] + cb[2 * i + 1]);
      k += static_cast<int>(std::floor(3 * (x - b[2 * i]) / (b[2 * i + 1] - b[2 * i] + 1e-300)));
    }
    owners->push_back(k % n);
  }
  return [owners](vtkIdType c) { return (*owners)[static_cast<size_t>(c)]; };
}

const char* Name(Split s)
{
  return s == Split::Interleaved ? "interleaved"
    : s == Split::Checkerboard   ? "checkerboard"
                                 : "last rank empty";
}

vtkSmartPointer<vtkUnstructuredGrid> Twisted(int resolution = 4)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(resolution);
  src->Update();
  return src->GetOutput();
}

vtkSmartPointer<vtkUnstructuredGrid> Figure7()
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToFigure7();
  src->Update();
  return src->GetOutput();
}

/// A ramp of colour and opacity over [lo, hi] (every element visible).
vtkSmartPointer<vtkVolumeProperty> Ramp(double lo, double hi)
{
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  vtkNew<vtkColorTransferFunction> c;
  c->AddRGBPoint(lo, 0.1, 0.2, 0.9);
  c->AddRGBPoint(hi, 0.9, 0.5, 0.1);
  vtkNew<vtkPiecewiseFunction> o;
  o->AddPoint(lo, 0.05);
  o->AddPoint(hi, 0.6);
  p->SetColor(c);
  p->SetScalarOpacity(o);
  p->SetScalarOpacityUnitDistance(0.2);
  return p;
}

struct Result
{
  int Status = 0;
  std::vector<double> RGBA, Depth;
  std::vector<int> Counts;
};

std::vector<double> ArrayOf(vtkImageData* img, const char* name)
{
  std::vector<double> v;
  vtkDataArray* a = img ? img->GetPointData()->GetArray(name) : nullptr;
  if (!a)
  {
    return v;
  }
  for (vtkIdType t = 0; t < a->GetNumberOfTuples(); ++t)
  {
    for (int c = 0; c < a->GetNumberOfComponents(); ++c)
    {
      v.push_back(a->GetComponent(t, c));
    }
  }
  return v;
}

/// A ray caster configured by `setup`, rendering `input` with `controller`.
Result Cast(vtkDataObject* input, vtkMultiProcessController* controller,
  const std::function<void(vtkCurvedQuadraticRayCaster*)>& setup)
{
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetController(controller);
  rc->SetInputData(input);
  rc->SetImageSize(96, 80);
  setup(rc);
  Result r;
  r.Status = rc->GetExecutive()->Update();
  vtkImageData* out = rc->GetOutput();
  r.RGBA = ArrayOf(out, "RGBA");
  r.Depth = ArrayOf(out, "Depth");
  for (double d : ArrayOf(out, "SegmentCount"))
  {
    r.Counts.push_back(static_cast<int>(d));
  }
  return r;
}

double MaxDiff(const std::vector<double>& a, const std::vector<double>& b)
{
  if (a.size() != b.size() || a.empty())
  {
    return HUGE_VAL;
  }
  double m = 0;
  for (size_t k = 0; k < a.size(); ++k)
  {
    const double d = std::fabs(a[k] - b[k]);
    m = std::isnan(d) ? HUGE_VAL : std::max(m, d);
  }
  return m;
}

double MaxValue(const std::vector<double>& a)
{
  double m = 0;
  for (double v : a)
  {
    m = std::max(m, v);
  }
  return m;
}

/// Renders the whole mesh alone and each rank's piece together; checks on
/// rank 0 that the two agree to `tol`, that the other ranks' outputs are
/// empty, and returns the distributed result.
Result CheckAgainstOneProcess(vtkUnstructuredGrid* whole, Split split, double tol,
  const std::function<void(vtkCurvedQuadraticRayCaster*)>& setup, const std::string& what)
{
  // The reference on rank 0 only (the others wait in the distributed run's first step).
  const Result one = Rank() == 0 ? Cast(whole, nullptr, setup) : Result{ 1, {}, {}, {} };
  auto piece = Piece(whole, Owner(whole, split), Rank());
  const Result many = Cast(piece, Controller(), setup);
  EXPECT_EQ(one.Status, 1) << what;
  EXPECT_EQ(many.Status, 1) << what << ", " << Name(split);
  if (Rank() == 0)
  {
    EXPECT_GT(MaxValue(one.RGBA), 0.05) << what << ": the scene must show something";
    const double d = MaxDiff(one.RGBA, many.RGBA);
    size_t worst = 0;
    for (size_t k = 0; k < one.RGBA.size() && k < many.RGBA.size(); ++k)
    {
      worst = std::fabs(one.RGBA[k] - many.RGBA[k]) > std::fabs(one.RGBA[worst] - many.RGBA[worst])
        ? k
        : worst;
    }
    EXPECT_LE(d, tol) << what << ", " << Name(split) << ", " << Ranks() << " ranks; worst at pixel "
                      << worst / 4 << " channel " << worst % 4 << ": " << one.RGBA[worst]
                      << " alone, " << many.RGBA[worst] << " distributed";
    std::printf("[ %s, %s, %d ranks: max |RGBA - one process| = %.3g ]\n", what.c_str(),
      Name(split), Ranks(), d);
  }
  else
  {
    EXPECT_TRUE(many.RGBA.empty()) << "the finished image is rank 0's only";
  }
  return many;
}

void OutsideCamera(vtkCurvedQuadraticRayCaster* rc, vtkCamera* cam)
{
  cam->SetPosition(2.2, -2.6, 1.9);
  cam->SetFocalPoint(0.5, 0.5, 0.0);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(30);
  rc->SetCamera(cam);
}

class Distributed : public ::testing::TestWithParam<Split>
{
};

TEST_P(Distributed, CompositeMatchesOneProcess)
{
  auto g = Twisted();
  vtkNew<vtkCamera> cam;
  auto prop = Ramp(0.0, 0.5625);
  for (double E : { 1e-7, 1e-3 })
  {
    CheckAgainstOneProcess(
      g, GetParam(), E < 1e-6 ? 1e-6 : 2 * E,
      [&](vtkCurvedQuadraticRayCaster* rc)
      {
        OutsideCamera(rc, cam);
        rc->SetVolumeProperty(prop);
        rc->SetMaximumError(E);
      },
      "twisted ramp, E " + std::to_string(E));
  }
}

TEST_P(Distributed, PaperScenes)
{
  // Figure 8: the paper's peaks on the twisted mesh; Figure 7: one element,
  // so every rank but one is empty.
  for (int scene : { 1, 0 })
  {
    auto g = scene == 1 ? Twisted() : Figure7();
    vtkNew<vtkCamera> cam;
    vtkCurvedQuadraticPaperSource::ConfigureCamera(scene, cam);
    vtkNew<vtkVolumeProperty> prop;
    vtkCurvedQuadraticPaperSource::ConfigureVolumeProperty(scene, prop);
    CheckAgainstOneProcess(
      g, GetParam(), 1e-6,
      [&](vtkCurvedQuadraticRayCaster* rc)
      {
        rc->SetCamera(cam);
        rc->SetVolumeProperty(prop);
        rc->SetMaximumError(1e-7);
      },
      scene == 1 ? "figure 8" : "figure 7");
  }
}

TEST_P(Distributed, CameraInsideTheMesh)
{
  auto g = Twisted();
  vtkNew<vtkCamera> cam;
  // Deep inside (the mesh is the unit cube about the origin, twisted about z).
  cam->SetPosition(0.1, 0.05, 0.1);
  cam->SetFocalPoint(0.6, 0.4, 0.25);
  cam->SetViewUp(0, 0, 1);
  cam->SetViewAngle(70);
  auto prop = Ramp(0.0, 0.5625);
  CheckAgainstOneProcess(
    g, GetParam(), 1e-6,
    [&](vtkCurvedQuadraticRayCaster* rc)
    {
      rc->SetCamera(cam);
      rc->SetVolumeProperty(prop);
      rc->SetMaximumError(1e-7);
    },
    "camera inside");
  // The surface from inside: the faces between pieces must not show.
  CheckAgainstOneProcess(
    g, GetParam(), 1e-6,
    [&](vtkCurvedQuadraticRayCaster* rc)
    {
      rc->SetCamera(cam);
      rc->SetVolumeProperty(prop);
      rc->SetRepresentation(vtkCurvedQuadraticRayCaster::SURFACE);
      rc->EdgeVisibilityOn();
    },
    "surface, camera inside");
}

TEST_P(Distributed, DepthCountsAndTheOtherLooks)
{
  auto g = Twisted();
  vtkNew<vtkCamera> cam;
  auto prop = Ramp(0.0, 0.5625);
  // Depth and segment counts: every segment reported.
  {
    auto setup = [&](vtkCurvedQuadraticRayCaster* rc)
    {
      OutsideCamera(rc, cam);
      rc->SetVolumeProperty(prop);
      rc->SetMaximumError(1e-7);
      rc->ComputeDepthOn();
      rc->ComputeSegmentCountsOn();
    };
    const Result one = Rank() == 0 ? Cast(g, nullptr, setup) : Result();
    const Result many = CheckAgainstOneProcess(g, GetParam(), 1e-6, setup, "depth and counts");
    if (Rank() == 0)
    {
      EXPECT_LE(MaxDiff(one.Depth, many.Depth), 1e-6) << "Depth";
      EXPECT_EQ(one.Counts, many.Counts) << "SegmentCount";
    }
  }
  // Projections, iso surfaces, the surface, a lit volume.
  struct Look
  {
    const char* Name;
    std::function<void(vtkCurvedQuadraticRayCaster*)> Set;
  };
  vtkNew<vtkVolumeProperty> lit;
  lit->DeepCopy(prop);
  lit->ShadeOn();
  vtkNew<vtkVolumeProperty> isoProp;
  isoProp->DeepCopy(prop);
  isoProp->GetIsoSurfaceValues()->SetValue(0, 0.15);
  isoProp->GetIsoSurfaceValues()->SetValue(1, 0.35);
  const std::vector<Look> looks = {
    { "maximum intensity", [](vtkCurvedQuadraticRayCaster* rc) { rc->SetBlendMode(1); } },
    { "minimum intensity", [](vtkCurvedQuadraticRayCaster* rc) { rc->SetBlendMode(2); } },
    { "average intensity", [](vtkCurvedQuadraticRayCaster* rc) { rc->SetBlendMode(3); } },
    { "iso surfaces",
      [&](vtkCurvedQuadraticRayCaster* rc)
      {
        rc->SetVolumeProperty(isoProp);
        rc->SetBlendMode(5);
      } },
    { "surface with edges",
      [](vtkCurvedQuadraticRayCaster* rc)
      {
        rc->SetRepresentation(vtkCurvedQuadraticRayCaster::SURFACE);
        rc->EdgeVisibilityOn();
      } },
    // Lit at 1e-7 is slow: a smaller image.
    { "lit volume",
      [&](vtkCurvedQuadraticRayCaster* rc)
      {
        rc->SetVolumeProperty(lit);
        rc->SetImageSize(48, 40);
      } },
  };
  for (const Look& look : looks)
  {
    CheckAgainstOneProcess(
      g, GetParam(), 1e-6,
      [&](vtkCurvedQuadraticRayCaster* rc)
      {
        OutsideCamera(rc, cam);
        rc->SetVolumeProperty(prop);
        rc->SetMaximumError(1e-7);
        look.Set(rc);
      },
      look.Name);
  }
}

TEST_P(Distributed, RealMesh)
{
  const std::string path = cqtest::DataDir() + "/ball.2.vtu";
  CQ_REQUIRE_DATA(path);
  auto g = cqtest::ReadGrid(path);
  ASSERT_TRUE(g);
  vtkNew<vtkCamera> cam;
  double b[6];
  g->GetBounds(b);
  const double c[3] = { 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]) };
  const double r =
    0.5 * std::sqrt(std::pow(b[1] - b[0], 2) + std::pow(b[3] - b[2], 2) + std::pow(b[5] - b[4], 2));
  cam->SetFocalPoint(c);
  cam->SetPosition(c[0] + 2.2 * r, c[1] - 2.9 * r, c[2] + 1.7 * r);
  cam->SetViewUp(0, 0, 1);
  const char* name = g->GetPointData()->GetArrayName(0);
  ASSERT_TRUE(name);
  CheckAgainstOneProcess(
    g, GetParam(), 1e-6,
    [&](vtkCurvedQuadraticRayCaster* rc)
    {
      rc->SetCamera(cam);
      rc->SetMaximumError(1e-7);
      rc->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, name);
    },
    std::string("ball.2.vtu, '") + name + "', default transfer function");
}

TEST_P(Distributed, CutterMatchesOneProcessBitForBit)
{
  // The twisted mesh with an explicit rectangle; ball.2.vtu with a plane,
  // whose rectangle covers the whole mesh's bounds.
  const std::string ball = cqtest::DataDir() + "/ball.2.vtu";
  for (int scene = 0; scene < 2; ++scene)
  {
    if (scene == 1 && !cqtest::HaveFile(ball))
    {
      // As the other data tests: without ../shared/data the real file is left out.
      std::printf("[ skipped: shared data file not found: %s ]\n", ball.c_str());
      continue;
    }
    auto g = scene == 0 ? Twisted() : cqtest::ReadGrid(ball);
    vtkNew<vtkPlane> plane;
    plane->SetOrigin(0.01, 0, 0.2);
    plane->SetNormal(1, 0, 0.1);
    auto cut = [&](vtkDataObject* input, vtkMultiProcessController* controller)
    {
      vtkNew<vtkCurvedQuadraticCutter> cutter;
      cutter->SetController(controller);
      cutter->SetInputData(input);
      cutter->SetResolution(83, 71);
      if (scene == 0)
      {
        cutter->SetOrigin(-0.1, -0.2, 0.1);
        cutter->SetPoint1(1.2, -0.2, 0.1);
        cutter->SetPoint2(-0.1, 1.1, 0.1);
      }
      else
      {
        cutter->SetPlane(plane); // its rectangle covers the whole mesh's bounds
      }
      Result r;
      r.Status = cutter->GetExecutive()->Update();
      vtkImageData* out = cutter->GetOutput();
      for (int a = 0; a < out->GetPointData()->GetNumberOfArrays(); ++a)
      {
        const std::vector<double> v = ArrayOf(out, out->GetPointData()->GetArrayName(a));
        r.RGBA.insert(r.RGBA.end(), v.begin(), v.end()); // every array, the mask last
      }
      r.Depth = ArrayOf(out, "vtkValidPointMask");
      return r;
    };
    const Result one = Rank() == 0 ? cut(g, nullptr) : Result();
    auto piece = Piece(g, Owner(g, GetParam()), Rank());
    const Result many = cut(piece, Controller());
    EXPECT_EQ(many.Status, 1);
    if (Rank() == 0)
    {
      ASSERT_FALSE(one.Depth.empty());
      EXPECT_GT(MaxValue(one.Depth), 0.5) << "the cut must meet the mesh";
      EXPECT_EQ(one.Depth, many.Depth) << "vtkValidPointMask";
      size_t same = 0;
      for (size_t k = 0; k < one.RGBA.size() && k < many.RGBA.size(); ++k)
      {
        same += one.RGBA[k] == many.RGBA[k];
      }
      EXPECT_EQ(one.RGBA, many.RGBA) << "every array, bit for bit";
      std::printf(
        "[ cutter, %s, %s, %d ranks: %zu of %zu values bit-identical, max difference %.3g ]\n",
        scene == 0 ? "twisted" : "ball.2.vtu", Name(GetParam()), Ranks(), same, one.RGBA.size(),
        MaxDiff(one.RGBA, many.RGBA));
    }
  }
}

TEST_P(Distributed, BitIdenticalRunToRun)
{
  auto g = Twisted();
  vtkNew<vtkCamera> cam;
  auto prop = Ramp(0.0, 0.5625);
  auto piece = Piece(g, Owner(g, GetParam()), Rank());
  auto setup = [&](vtkCurvedQuadraticRayCaster* rc)
  {
    OutsideCamera(rc, cam);
    rc->SetVolumeProperty(prop);
  };
  const Result a = Cast(piece, Controller(), setup);
  const Result b = Cast(piece, Controller(), setup);
  if (Rank() == 0)
  {
    EXPECT_EQ(a.RGBA, b.RGBA);
  }
}

INSTANTIATE_TEST_SUITE_P(Partitions, Distributed,
  ::testing::Values(Split::Interleaved, Split::Checkerboard, Split::LastEmpty),
  [](const ::testing::TestParamInfo<Split>& info)
  {
    return info.param == Split::Interleaved ? std::string("Interleaved")
      : info.param == Split::Checkerboard   ? std::string("Checkerboard")
                                            : std::string("LastEmpty");
  });

// More fragments than MaximumNumberOfFragments: the farther ones are merged,
// counted and warned about once.
TEST(DistributedFragments, MergedBeyondTheCap)
{
  auto g = Twisted();
  vtkNew<vtkCamera> cam;
  auto prop = Ramp(0.0, 0.5625);
  auto setup = [&](vtkCurvedQuadraticRayCaster* rc)
  {
    OutsideCamera(rc, cam);
    rc->SetVolumeProperty(prop);
    rc->SetMaximumError(1e-7);
  };
  // Cells in turn: runs of one element each, so rays have many fragments.
  auto piece = Piece(g, Owner(g, Split::Interleaved), Rank());
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetController(Controller());
  rc->SetInputData(piece);
  rc->SetImageSize(96, 80);
  setup(rc);
  rc->SetMaximumNumberOfFragments(1);
  vtkNew<cqtest::MessageObserver> seen;
  seen->Watch(rc);
  EXPECT_EQ(rc->GetExecutive()->Update(), 1);
  EXPECT_GT(rc->GetLastNumberOfMergedPixels(), 0);
  EXPECT_EQ(seen->Warnings, 1);
  EXPECT_TRUE(cqtest::Contains(seen->LastWarning, "MaximumNumberOfFragments (1)"))
    << seen->LastWarning;
  EXPECT_GT(rc->GetLastNumberOfBytesSent(), 0);
}

// The pipeline as users build it: a .pvtu reader connected to the filters
// (SetInputConnection, Update). The filters ask their input for this rank's
// piece, so each rank reads its own pieces, not the whole mesh.
TEST(DistributedPipeline, PvtuReaderConnected)
{
  auto g = Twisted();
  const std::string path =
    std::string(CQ_TEST_OUTPUT_DIR) + "/twisted-" + std::to_string(Ranks()) + ".pvtu";
  if (Rank() == 0)
  {
    vtkNew<vtkExtractUnstructuredGridPiece> pieces;
    pieces->SetInputData(g);
    vtkNew<vtkXMLPUnstructuredGridWriter> writer;
    writer->SetController(nullptr); // rank 0 writes every piece alone
    writer->SetInputConnection(pieces->GetOutputPort());
    writer->SetFileName(path.c_str());
    writer->SetNumberOfPieces(Ranks());
    writer->SetStartPiece(0);
    writer->SetEndPiece(Ranks() - 1);
    ASSERT_EQ(writer->Write(), 1);
  }
  Controller()->Barrier();
  // The reference: the whole file read and rendered by rank 0 alone (the
  // piece filter wrote the points as floats: the file, not g, is the mesh).
  vtkSmartPointer<vtkUnstructuredGrid> whole;
  if (Rank() == 0)
  {
    vtkNew<vtkXMLPUnstructuredGridReader> all;
    all->SetFileName(path.c_str());
    all->Update();
    whole = all->GetOutput();
    ASSERT_EQ(whole->GetNumberOfCells(), g->GetNumberOfCells());
  }
  vtkNew<vtkCamera> cam;
  auto prop = Ramp(0.0, 0.5625);
  const Result one = Rank() == 0 ? Cast(whole, nullptr,
                                     [&](vtkCurvedQuadraticRayCaster* rc)
                                     {
                                       OutsideCamera(rc, cam);
                                       rc->SetVolumeProperty(prop);
                                       rc->SetMaximumError(1e-7);
                                     })
                                 : Result();
  vtkNew<vtkXMLPUnstructuredGridReader> reader;
  reader->SetFileName(path.c_str());
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputConnection(reader->GetOutputPort());
  rc->SetImageSize(96, 80);
  OutsideCamera(rc, cam);
  rc->SetVolumeProperty(prop);
  rc->SetMaximumError(1e-7);
  ASSERT_EQ(rc->GetExecutive()->Update(), 1);
  EXPECT_LT(reader->GetOutput()->GetNumberOfCells(), g->GetNumberOfCells())
    << "each rank reads its own pieces";
  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputConnection(reader->GetOutputPort());
  cutter->SetResolution(64, 48);
  ASSERT_EQ(cutter->GetExecutive()->Update(), 1);
  EXPECT_LT(reader->GetOutput()->GetNumberOfCells(), g->GetNumberOfCells());
  if (Rank() == 0)
  {
    const std::vector<double> many = ArrayOf(rc->GetOutput(), "RGBA");
    EXPECT_LE(MaxDiff(one.RGBA, many), 1e-6);
    vtkNew<vtkCurvedQuadraticCutter> alone;
    alone->SetController(nullptr);
    alone->SetInputData(whole);
    alone->SetResolution(64, 48);
    alone->Update();
    // To round-off, not bit for bit: read whole, the pieces' copies of their
    // shared points stay apart, so one process sees other faces there.
    EXPECT_LE(MaxDiff(ArrayOf(alone->GetOutput(), "f"), ArrayOf(cutter->GetOutput(), "f")), 1e-12);
    EXPECT_EQ(ArrayOf(alone->GetOutput(), "vtkValidPointMask"),
      ArrayOf(cutter->GetOutput(), "vtkValidPointMask"));
  }
}

// A bad piece on one rank: every rank fails with the same error, naming it.
TEST(DistributedFaults, BadPieceOnOneRankFailsEverywhere)
{
  auto g = Twisted(2);
  auto piece = Piece(g, Owner(g, Split::Interleaved), Rank());
  const int bad = Ranks() - 1;
  if (Rank() == bad)
  {
    cqtest::InvertCell(piece, 0);
  }
  for (int which = 0; which < 2; ++which)
  {
    vtkNew<cqtest::MessageObserver> seen;
    int status = -1;
    const auto t0 = std::chrono::steady_clock::now();
    if (which == 0)
    {
      vtkNew<vtkCurvedQuadraticRayCaster> rc;
      rc->SetInputData(piece);
      rc->SetImageSize(32, 32);
      seen->Watch(rc);
      status = rc->GetExecutive()->Update();
    }
    else
    {
      vtkNew<vtkCurvedQuadraticCutter> cutter;
      cutter->SetInputData(piece);
      cutter->SetResolution(16, 16);
      seen->Watch(cutter);
      status = cutter->GetExecutive()->Update();
    }
    const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(status, 0) << (which ? "cutter" : "ray caster");
    EXPECT_EQ(seen->Errors, 1) << "one error per rank";
    const std::string expected = "rank " + std::to_string(bad) + " of " + std::to_string(Ranks());
    EXPECT_TRUE(cqtest::Contains(seen->LastError, expected)) << seen->LastError;
    EXPECT_TRUE(cqtest::Contains(seen->LastError, "cell ids 0")) << seen->LastError;
    EXPECT_LT(seconds, 60.0);
  }
}

// An abort on one rank ends the render on all: empty outputs, no error.
TEST(DistributedFaults, AbortOnOneRankEndsAll)
{
  auto g = Twisted();
  auto piece = Piece(g, Owner(g, Split::Interleaved), Rank());
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputData(piece);
  rc->SetImageSize(64, 64);
  vtkNew<cqtest::MessageObserver> seen;
  seen->Watch(rc);
  if (Rank() == Ranks() - 1)
  {
    vtkNew<vtkCallbackCommand> abort;
    abort->SetCallback([](vtkObject* caller, unsigned long, void*, void*)
      { static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1); });
    rc->AddObserver(vtkCommand::ProgressEvent, abort);
  }
  EXPECT_EQ(rc->GetExecutive()->Update(), 1);
  EXPECT_EQ(seen->Errors, 0) << seen->LastError;
  EXPECT_TRUE(ArrayOf(rc->GetOutput(), "RGBA").empty());
}

// SkipInvalidCells leaving a piece with nothing: that rank is empty, not failed.
TEST(DistributedFaults, PieceLeftEmptyBySkipping)
{
  auto g = Twisted();
  auto piece = Piece(g, Owner(g, Split::Checkerboard), Rank());
  const int bad = Ranks() - 1;
  if (Rank() == bad)
  {
    for (vtkIdType c = 0; c < piece->GetNumberOfCells(); ++c)
    {
      cqtest::InvertCell(piece, c);
    }
  }
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputData(piece);
  rc->SetImageSize(32, 32);
  rc->SkipInvalidCellsOn();
  vtkNew<vtkCurvedQuadraticCutter> cutter;
  cutter->SetInputData(piece);
  cutter->SetResolution(16, 16);
  cutter->SkipInvalidCellsOn();
  vtkNew<cqtest::MessageObserver> seen;
  seen->Watch(rc);
  seen->Watch(cutter);
  EXPECT_EQ(rc->GetExecutive()->Update(), 1) << seen->LastError;
  EXPECT_EQ(cutter->GetExecutive()->Update(), 1) << seen->LastError;
  EXPECT_EQ(seen->Errors, 0) << seen->LastError;
  if (Rank() == 0)
  {
    EXPECT_FALSE(ArrayOf(rc->GetOutput(), "RGBA").empty());
    EXPECT_FALSE(ArrayOf(cutter->GetOutput(), "vtkValidPointMask").empty());
  }
}

TEST(DistributedFaults, NoRankHasCells)
{
  vtkNew<vtkUnstructuredGrid> nothing;
  vtkNew<vtkCurvedQuadraticRayCaster> rc;
  rc->SetInputData(nothing);
  vtkNew<cqtest::MessageObserver> seen;
  seen->Watch(rc);
  EXPECT_EQ(rc->GetExecutive()->Update(), 0);
  EXPECT_TRUE(cqtest::Contains(seen->LastError, "no rank has cells")) << seen->LastError;
}
}

int main(int argc, char** argv)
{
  vtkNew<vtkMPIController> controller;
  controller->Initialize(&argc, &argv);
  vtkMultiProcessController::SetGlobalController(controller);
  ::testing::InitGoogleTest(&argc, argv);
  if (controller->GetLocalProcessId() != 0)
  {
    // One report: the other ranks' failures still fail the run (exit code).
    ::testing::TestEventListeners& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int failed = RUN_ALL_TESTS();
  int any = 0;
  controller->AllReduce(&failed, &any, 1, vtkCommunicator::MAX_OP);
  vtkMultiProcessController::SetGlobalController(nullptr);
  controller->Finalize();
  return any;
}
