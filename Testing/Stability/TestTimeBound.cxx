// SPDX-License-Identifier: BSD-3-Clause
// A time bound per pixel: no input of at most 10 elements takes more than 1 s
// for a 64 x 64 image (2 threads, Release) at any setting inside the
// documented ranges. Swept: meshes of 1 to 10 elements (straight, strongly
// curved, twisted by a quarter and a half turn, a near-constant field
// 1e5 + 1e-11 i, a mesh 1e6 in size, one offset by 1e6, a sliver 1e-6 thick)
// x cameras (every ray through the mesh, or the camera inside it) x transfer
// functions (opacity 0, 1, a ramp, a peak 1e-6 of the range wide; unit
// distances of 1e-300, 1e-12 of the diagonal and 1e300) x the ends of each
// setting's range (EXACT at both tolerances 1e-13 and at loose ones, SAMPLED
// and PAPER at the smallest SampleDistance, PAPER at the largest
// TessellationLevel, no early termination, depth and segment counts on); the
// cutter at 64 x 64 samples.
//
// Why the bound holds: a ray crosses a few segments per element, and each
// costs at most what its setting's range allows: SAMPLED and PAPER take at
// most 1 / kMinimumSampleFraction samples along the diagonal (5000: ~0.3 s),
// PAPER tests at most kMaximumTessellationLevel^2 triangles per curved face
// it meets (64^2: ~0.2 s), EXACT's fit and integral stop at the tolerance
// floor 1e-13, at the field's own rounding and, with no early termination,
// where the rest of the ray is below 1e-3 of its tolerance. The slowest case,
// EXACT at 1e-13 through faint elements that never stop a ray, takes ~0.8 s.
//
// Each case asserts the outcome (no error, finite pixels in [0, 1], coverage
// where the opacity is not 0, none where it is) and the time of one render
// from a fresh filter (the mesh build included): the wall time, or the CPU
// time over the two threads where that is less (other processes on the
// machine). CQ_TIME_BOUND_SWEEP=1 runs the full cross product and prints
// every case (the measurement, ~2 min); by default every mesh, view and
// transfer function at the defaults and the slowest case of each setting.
#include "cqRayCasterTestUtil.h"
#include "cqStabilityUtil.h"
#include "cqTestUtil.h"
#include "vtkCurvedQuadraticCutter.h"
#include "vtkCurvedQuadraticIntake.h"
#include "vtkCurvedQuadraticPaperSource.h"
#include "vtkCurvedQuadraticRayCaster.h"
#include "vtkCurvedQuadraticSceneCache.h"

#include "cqTraceOptions.h"
#include "cqTraceScene.h"

#include "vtkAppendFilter.h"
#include "vtkCamera.h"
#include "vtkCellType.h"
#include "vtkDoubleArray.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"
#include "vtkVolumeProperty.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>

namespace
{
using cq::Vec3;
using Clock = std::chrono::steady_clock;

constexpr int kSize = 64;
constexpr int kThreads = 2;
// The promise is 1 s per 64 x 64 image; the slowest case measured 0.87 s
// (charged) on the project's 2-core VM. Asserted with half as much again, so
// that a noisy shared machine does not fail it and a real regression does.
constexpr double kPromise = 1.0;
constexpr double kBound = 1.5 * kPromise;

bool FullSweep()
{
  const char* e = std::getenv("CQ_TIME_BOUND_SWEEP");
  return e && *e && *e != '0';
}

//------------------------------------------------------------------------------
// Meshes
//------------------------------------------------------------------------------
struct Mesh
{
  std::string Name;
  vtkSmartPointer<vtkUnstructuredGrid> Grid;
  double Diagonal = 1; // the filter's: of the faces' control-point boxes
  int MaxLevel = 1;    // the largest TessellationLevel the range allows here
  double Lo = 0, Hi = 1;
  Vec3 Inside; // the centroid of element 0's corners
  bool Thin = false;
};

/// One quadratic tetrahedron on corners p, edge nodes pushed away from the
/// centroid by `bulge` x the edge length, point field F.
vtkSmartPointer<vtkUnstructuredGrid> Tet(
  const Vec3 p[4], double bulge, const std::function<double(const Vec3&)>& F)
{
  const Vec3 c = 0.25 * (p[0] + p[1] + p[2] + p[3]);
  Vec3 x[10];
  cqstab::StraightTetNodes(p, x);
  for (int e = 0; e < 6 && bulge != 0; ++e)
  {
    x[4 + e] = x[4 + e] +
      bulge * cq::Norm(p[cq::kTetEdge[e][0]] - p[cq::kTetEdge[e][1]]) *
        cq::Normalized(x[4 + e] - c);
  }
  return cqstab::QuadraticTetGrid(x, F);
}

vtkSmartPointer<vtkUnstructuredGrid> Twisted(double angle)
{
  vtkNew<vtkCurvedQuadraticPaperSource> src;
  src->SetSceneToTwistedCubes();
  src->SetResolution(1); // 5 tetrahedra
  src->SetTwistAngle(angle);
  src->Update();
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->DeepCopy(src->GetOutput());
  g->GetPointData()->SetActiveScalars("f");
  return g;
}

vtkSmartPointer<vtkUnstructuredGrid> Shifted(vtkUnstructuredGrid* g, double k, const Vec3& shift)
{
  return cqtest::MapPoints(g,
    [&](const double* p, double* q)
    {
      for (int a = 0; a < 3; ++a)
      {
        q[a] = k * p[a] + shift[a];
      }
    });
}

Mesh Describe(const std::string& name, vtkSmartPointer<vtkUnstructuredGrid> g)
{
  Mesh m;
  m.Name = name;
  m.Grid = g;
  vtkCurvedQuadraticIntake intake;
  std::string err;
  std::vector<std::string> warn;
  EXPECT_TRUE(intake.UpdateMesh(g, cq::MeshOptions(), err, warn)) << name << ": " << err;
  cq::TraceScene scene;
  EXPECT_TRUE(cq::BuildTraceScene(intake.GetMesh(), scene));
  m.Diagonal = scene.Size;
  m.MaxLevel = cq::kMinTessellationLevel;
  for (int level = vtkCurvedQuadraticSceneCache::kMaximumTessellationLevel;
       level >= cq::kMinTessellationLevel; --level)
  {
    if (cq::TessellationBytes(scene, level) <=
      vtkCurvedQuadraticSceneCache::kMaximumTessellationBytes)
    {
      m.MaxLevel = level;
      break;
    }
  }
  vtkDataArray* f = g->GetPointData()->GetScalars();
  double r[2];
  f->GetRange(r);
  m.Lo = r[0];
  m.Hi = r[1];
  vtkNew<vtkIdList> ids;
  g->GetCellPoints(0, ids);
  for (int k = 0; k < 4; ++k)
  {
    double p[3];
    g->GetPoint(ids->GetId(k), p);
    m.Inside = m.Inside + 0.25 * Vec3(p[0], p[1], p[2]);
  }
  return m;
}

std::vector<Mesh> Meshes()
{
  std::vector<Mesh> out;
  const Vec3 reg[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, std::sqrt(3.0) / 2, 0),
    Vec3(0.5, std::sqrt(3.0) / 6, std::sqrt(2.0 / 3.0)) };
  auto quad = [](const Vec3& x) { return 0.2 + 0.5 * x.x * x.x + 0.3 * x.y - 0.2 * x.z * x.y; };
  out.push_back(Describe("straight", Tet(reg, 0, quad)));
  out.push_back(Describe("curved", Tet(reg, 0.2, quad)));
  out.push_back(Describe("twisted5", Twisted(M_PI / 2)));
  auto strong = Twisted(M_PI);
  vtkNew<vtkAppendFilter> two;
  two->AddInputData(strong);
  two->AddInputData(Shifted(strong, 1, Vec3(1.5, 0, 0)));
  two->Update();
  auto ten = vtkSmartPointer<vtkUnstructuredGrid>::New();
  ten->DeepCopy(two->GetOutput());
  ten->GetPointData()->SetActiveScalars("f");
  out.push_back(Describe("twisted10", ten));
  // Solver noise on a constant: 1e5 + 1e-11 i, a range of ~17 ulps.
  auto flat = Twisted(M_PI / 2);
  vtkNew<vtkDoubleArray> noise;
  noise->SetName("noise");
  noise->SetNumberOfTuples(flat->GetNumberOfPoints());
  for (vtkIdType i = 0; i < flat->GetNumberOfPoints(); ++i)
  {
    noise->SetValue(i, 1e5 + 1e-11 * static_cast<double>(i));
  }
  flat->GetPointData()->AddArray(noise);
  flat->GetPointData()->SetActiveScalars("noise");
  out.push_back(Describe("near-constant", flat));
  Vec3 big[4];
  for (int k = 0; k < 4; ++k)
  {
    big[k] = 1e6 * reg[k];
  }
  out.push_back(
    Describe("size-1e6", Tet(big, 0.06, [](const Vec3& x) { return 900 + 1e-4 * x.x; })));
  out.push_back(Describe("offset-1e6", Shifted(Twisted(M_PI / 2), 1, Vec3(1e6, -1e6, 1e6))));
  const Vec3 sliver[4] = { Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, 0.3, 1e-6) };
  out.push_back(Describe("sliver-1e-6", Tet(sliver, 0, quad)));
  out.back().Thin = true;
  return out;
}

//------------------------------------------------------------------------------
// Cameras, transfer functions, settings
//------------------------------------------------------------------------------
struct View
{
  std::string Name;
  std::function<vtkSmartPointer<vtkCamera>(const Mesh&)> Make;
};

std::vector<View> Views()
{
  return {
    { "through", // every ray through element 0, near-parallel, oblique
      [](const Mesh& m)
      {
        const Vec3 d = cq::Normalized(Vec3(1, -0.7, 0.5));
        return cqtest::MakeCamera(m.Inside + 2 * m.Diagonal * d, m.Inside, Vec3(0, 0, 1), 1.0);
      } },
    { "inside", // the camera inside element 0, a wide view
      [](const Mesh& m)
      { return cqtest::MakeCamera(m.Inside, m.Inside + Vec3(1, 0.3, 0.2), Vec3(0, 0, 1), 90); } },
  };
}

struct Transfer
{
  std::string Name;
  enum Coverage
  {
    NONE, // opacity 0 everywhere: nothing may show
    SOME,
    ANY, // alpha below float's smallest number: may show as 0
  } Shows;
  /// A peak uniform samples may step over.
  bool Narrow;
  /// Unit distance: relative to the diagonal when > 0, absolute when < 0.
  double Unit;
  /// (t in [0, 1] of the field's range, opacity).
  std::vector<std::array<double, 2>> Nodes;
};

std::vector<Transfer> Transfers()
{
  // A peak 1e-6 of the range wide (clamped to a few ulps of the values).
  const std::vector<std::array<double, 2>> peak = { { 0, 0 }, { 0.5 - 1e-6, 0 }, { 0.5, 0.8 },
    { 0.5 + 1e-6, 0 }, { 1, 0 } };
  const std::vector<std::array<double, 2>> ramp = { { 0, 0 }, { 1, 1 } };
  return {
    { "ramp", Transfer::SOME, false, 0.1, ramp },
    { "zero", Transfer::NONE, false, 0.1, { { 0, 0 }, { 1, 0 } } },
    { "one", Transfer::SOME, false, 0.1, { { 0, 1 }, { 1, 1 } } },
    { "peak", Transfer::SOME, true, 0.1, peak },
    { "peak-stiff", Transfer::SOME, true, 1e-12, peak },
    { "ramp-stiff", Transfer::SOME, false, 1e-12, ramp },
    { "unit-1e-300", Transfer::SOME, false, -1e-300, ramp },
    { "unit-1e300", Transfer::ANY, false, -1e300, { { 0, 0.5 }, { 1, 0.5 } } },
  };
}

vtkSmartPointer<vtkVolumeProperty> Property(const Transfer& t, const Mesh& m)
{
  vtkNew<vtkPiecewiseFunction> o;
  const double lo = m.Lo, hi = m.Hi;
  double last = -HUGE_VAL;
  for (const auto& n : t.Nodes)
  {
    // Nodes at least an ulp apart: the near-constant field's range is a few ulps.
    double x = lo + n[0] * (hi - lo);
    x = std::max(x, std::nextafter(last, HUGE_VAL));
    o->AddPoint(x, n[1]);
    last = x;
  }
  vtkNew<vtkPiecewiseFunction> gray;
  gray->AddPoint(lo, 0.2);
  gray->AddPoint(std::max(hi, std::nextafter(lo, HUGE_VAL)), 1.0);
  auto p = vtkSmartPointer<vtkVolumeProperty>::New();
  p->SetScalarOpacity(o);
  p->SetColor(gray);
  p->SetScalarOpacityUnitDistance(t.Unit > 0 ? t.Unit * m.Diagonal : -t.Unit);
  p->SetInterpolationTypeToLinear();
  return p;
}

struct Setting
{
  std::string Name;
  std::function<void(vtkCurvedQuadraticRayCaster*, const Mesh&)> Apply;
};

double MinimumSampleDistance(const Mesh& m)
{
  return vtkCurvedQuadraticRayCaster::kMinimumSampleFraction * m.Diagonal * (1 + 1e-9);
}

std::vector<Setting> Settings()
{
  using RC = vtkCurvedQuadraticRayCaster;
  return {
    { "exact-default", [](RC*, const Mesh&) {} },
    { "exact-tol-min",
      [](RC* rc, const Mesh&)
      {
        rc->SetFieldTolerance(RC::kMinimumTolerance);
        rc->SetIntegrationTolerance(RC::kMinimumTolerance);
        rc->SetTerminationTransmittance(0);
      } },
    { "exact-tol-min-all", // no culling, both extra outputs
      [](RC* rc, const Mesh&)
      {
        rc->SetFieldTolerance(RC::kMinimumTolerance);
        rc->SetIntegrationTolerance(RC::kMinimumTolerance);
        rc->SetTerminationTransmittance(0);
        rc->SetComputeDepth(true);
        rc->SetComputeSegmentCounts(true);
      } },
    { "exact-tol-loose",
      [](RC* rc, const Mesh&)
      {
        rc->SetFieldTolerance(0.5);
        rc->SetIntegrationTolerance(0.5);
        rc->SetTerminationTransmittance(0.999);
      } },
    { "sampled-default", [](RC* rc, const Mesh&) { rc->SetMethodToSampled(); } },
    { "sampled-min",
      [](RC* rc, const Mesh& m)
      {
        rc->SetMethodToSampled();
        rc->SetSampleDistance(MinimumSampleDistance(m));
        rc->SetTerminationTransmittance(0);
      } },
    { "paper-default", [](RC* rc, const Mesh&) { rc->SetMethodToPaper(); } },
    { "paper-level-max",
      [](RC* rc, const Mesh& m)
      {
        rc->SetMethodToPaper();
        rc->SetTessellationLevel(m.MaxLevel);
        rc->SetTerminationTransmittance(0);
      } },
    { "paper-min",
      [](RC* rc, const Mesh& m)
      {
        rc->SetMethodToPaper();
        rc->SetTessellationLevel(1);
        rc->SetSampleDistance(MinimumSampleDistance(m));
        rc->SetTerminationTransmittance(0);
      } },
    { "paper-max-min",
      [](RC* rc, const Mesh& m)
      {
        rc->SetMethodToPaper();
        rc->SetTessellationLevel(m.MaxLevel);
        rc->SetSampleDistance(MinimumSampleDistance(m));
        rc->SetTerminationTransmittance(0);
      } },
  };
}

//------------------------------------------------------------------------------
// One render
//------------------------------------------------------------------------------
struct Result
{
  double Seconds = 0;
  double Cpu = 0;         // process CPU seconds (user + system) of the render
  bool Estimated = false; // aborted by the watchdog: Seconds extrapolated
  int Errors = 0;
  std::string Error;
  int Covered = 0; // pixels with alpha > 0
  int Bad = 0;     // non-finite or outside [0, 1]
};

/// Aborts `alg` after `limit` seconds unless stopped first.
class Watchdog
{
public:
  Watchdog(vtkAlgorithm* alg, double limit)
    : Thread(
        [this, alg, limit]()
        {
          std::unique_lock<std::mutex> lock(this->Mutex);
          if (!this->Done.wait_for(
                lock, std::chrono::duration<double>(limit), [this] { return this->Stop; }))
          {
            this->Fired = true;
            alg->SetAbortExecute(1);
          }
        })
  {
  }
  ~Watchdog() { this->Join(); }
  void Join()
  {
    {
      std::lock_guard<std::mutex> lock(this->Mutex);
      this->Stop = true;
    }
    this->Done.notify_all();
    if (this->Thread.joinable())
    {
      this->Thread.join();
    }
  }
  std::atomic<bool> Fired{ false };

private:
  std::mutex Mutex;
  std::condition_variable Done;
  bool Stop = false;
  std::thread Thread;
};

double CpuSeconds()
{
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
    1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Result Render(const Mesh& m, const View& v, const Transfer& t, const Setting& s, double abortAfter)
{
  auto cam = v.Make(m);
  auto prop = Property(t, m);
  auto rc = cqtest::MakeCaster(m.Grid, cam, prop, kSize, kSize);
  s.Apply(rc, m);
  vtkNew<cqtest::MessageObserver> msg;
  msg->Watch(rc);
  Result r;
  const double cpu0 = CpuSeconds();
  const auto t0 = Clock::now();
  {
    Watchdog dog(rc, abortAfter);
    rc->Update();
    dog.Join();
    r.Estimated = dog.Fired;
  }
  r.Seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  r.Cpu = CpuSeconds() - cpu0;
  r.Errors = msg->Errors;
  r.Error = cqtest::MessageText(msg->LastError);
  vtkImageData* out = rc->GetOutput();
  vtkDataArray* rgba = out->GetPointData()->GetArray("RGBA");
  auto* colors = vtkUnsignedCharArray::SafeDownCast(out->GetPointData()->GetArray("Colors"));
  if (!rgba || !colors)
  {
    r.Bad = kSize * kSize;
    return r;
  }
  int rendered = 0;
  for (vtkIdType p = 0; p < rgba->GetNumberOfTuples(); ++p)
  {
    rendered += colors->GetValue(4 * p + 3) == 255; // an abort leaves the rest 0
    for (int c = 0; c < 4; ++c)
    {
      const double x = rgba->GetComponent(p, c);
      r.Bad += !(x >= 0 && x <= 1 + 1e-6);
    }
    r.Covered += rgba->GetComponent(p, 3) > 0;
  }
  if (r.Estimated)
  {
    r.Seconds *= static_cast<double>(kSize * kSize) / std::max(rendered, 1);
    r.Cpu *= static_cast<double>(kSize * kSize) / std::max(rendered, 1);
  }
  return r;
}

/// The time a case is held to: the wall time, or where the machine is shared
/// (other processes on its two cores) the CPU time over the two threads, the
/// wall time the render takes alone (its tiles split evenly between them).
double Charged(const Result& r)
{
  return std::min(r.Seconds, r.Cpu / kThreads);
}

/// Asserts one render's outcome and time.
void Check(
  const std::string& name, const Result& r, const Mesh& m, const Transfer& t, const Setting& s)
{
  EXPECT_EQ(r.Errors, 0) << name << ": " << r.Error;
  EXPECT_EQ(r.Bad, 0) << name << ": pixels not finite or outside [0, 1]";
  // Uniform samples may step over the peak, the exact method may not; across
  // the sliver the field hardly changes, so a ray meets the peak by chance.
  const bool exact = s.Name.rfind("exact", 0) == 0;
  const bool shows = t.Shows == Transfer::SOME && !(t.Narrow && (!exact || m.Thin));
  if (t.Shows == Transfer::NONE)
  {
    EXPECT_EQ(r.Covered, 0) << name;
  }
  else if (shows && !r.Estimated)
  {
    EXPECT_GT(r.Covered, 0) << name;
  }
  EXPECT_LE(Charged(r), kBound * CQ_TIME_GUARD_SCALE)
    << name << ": " << r.Seconds << " s wall, " << r.Cpu << " s CPU";
}

struct Row
{
  std::string Case;
  Result R;
};

void Print(std::vector<Row> rows, size_t n)
{
  std::sort(rows.begin(), rows.end(),
    [](const Row& a, const Row& b) { return Charged(a.R) > Charged(b.R); });
  n = std::min(n, rows.size());
  std::printf("[ time ] %zu renders, the %zu slowest (charged = min(wall, CPU / %d)):\n",
    rows.size(), n, kThreads);
  for (size_t k = 0; k < n; ++k)
  {
    const Result& r = rows[k].R;
    std::printf("[ time ] %7.3f s charged, %7.3f s wall%s, %7.3f s CPU  %-52s covered %4d%s%s\n",
      Charged(r), r.Seconds, r.Estimated ? " (est)" : "", r.Cpu, rows[k].Case.c_str(), r.Covered,
      r.Errors ? "  error: " : "", r.Errors ? r.Error.c_str() : "");
  }
  std::fflush(stdout);
}

template <typename T>
const T& Named(const std::vector<T>& all, const std::string& name)
{
  for (const T& x : all)
  {
    if (x.Name == name)
    {
      return x;
    }
  }
  ADD_FAILURE() << "no case part named " << name;
  return all.front();
}

/// The slowest renders of each setting in the full sweep (mesh, view,
/// transfer function), the 10-element mesh, and PAPER at opacity 0 and 1 (it
/// culls nothing): the extremes the default run keeps.
struct Pick
{
  const char *Mesh, *View, *Transfer, *Setting;
};
const Pick kPicks[] = {
  { "offset-1e6", "through", "unit-1e300", "exact-tol-min" },
  { "near-constant", "through", "ramp", "exact-tol-min" },
  { "curved", "through", "peak", "exact-tol-min" },
  { "size-1e6", "through", "ramp-stiff", "exact-tol-min" },
  { "straight", "inside", "peak-stiff", "exact-tol-min" },
  { "sliver-1e-6", "through", "unit-1e-300", "exact-tol-min" },
  { "twisted10", "through", "ramp", "exact-tol-min-all" },
  { "near-constant", "inside", "peak", "exact-tol-loose" },
  { "offset-1e6", "through", "unit-1e300", "sampled-default" },
  { "curved", "through", "ramp", "sampled-min" },
  { "offset-1e6", "through", "unit-1e300", "sampled-min" },
  { "offset-1e6", "through", "unit-1e300", "paper-default" },
  { "offset-1e6", "through", "unit-1e300", "paper-level-max" },
  { "twisted10", "inside", "one", "paper-level-max" },
  { "straight", "through", "ramp", "paper-min" },
  { "offset-1e6", "through", "unit-1e300", "paper-max-min" },
  { "near-constant", "through", "ramp", "paper-max-min" },
  { "twisted10", "inside", "zero", "paper-max-min" },
};
} // namespace

TEST(TimeBound, RayCaster64x64)
{
  vtkSMPTools::Initialize(kThreads);
  const bool full = FullSweep();
  const std::vector<Mesh> meshes = Meshes();
  const std::vector<View> views = Views();
  const std::vector<Transfer> tfs = Transfers();
  const std::vector<Setting> settings = Settings();
  // A hang guard: a render past it is stopped, its time extrapolated.
  const double abortAfter = full ? 3.0 : 20.0 * CQ_TIME_GUARD_SCALE;
  std::vector<Row> rows;
  auto run = [&](const Mesh& m, const View& v, const Transfer& t, const Setting& s)
  {
    const std::string name = m.Name + "/" + v.Name + "/" + t.Name + "/" + s.Name;
    const Result r = Render(m, v, t, s, abortAfter);
    rows.push_back({ name, r });
    Check(name, r, m, t, s);
  };
  for (const Mesh& m : meshes)
  {
    std::printf("[ time ] %s: %d cells, diagonal %g, largest TessellationLevel %d, field "
                "[%.17g, %.17g]\n",
      m.Name.c_str(), static_cast<int>(m.Grid->GetNumberOfCells()), m.Diagonal, m.MaxLevel, m.Lo,
      m.Hi);
  }
  if (full)
  {
    for (const Mesh& m : meshes)
    {
      for (const View& v : views)
      {
        for (const Transfer& t : tfs)
        {
          for (const Setting& s : settings)
          {
            run(m, v, t, s);
          }
        }
      }
    }
  }
  else
  {
    // Every mesh, view and transfer function once at the defaults, then the picks.
    for (const Mesh& m : meshes)
    {
      for (const View& v : views)
      {
        for (const Transfer& t : tfs)
        {
          run(m, v, t, settings.front());
        }
      }
    }
    for (const Pick& p : kPicks)
    {
      run(Named(meshes, p.Mesh), Named(views, p.View), Named(tfs, p.Transfer),
        Named(settings, p.Setting));
    }
  }
  Print(rows, full ? rows.size() : 20);
}

// The cutter on the same meshes: 64 x 64 samples, one ray per row, EXACT and
// PAPER at the largest TessellationLevel.
TEST(TimeBound, Cutter64x64)
{
  vtkSMPTools::Initialize(kThreads);
  std::vector<Row> rows;
  for (const Mesh& m : Meshes())
  {
    for (int method : { vtkCurvedQuadraticCutter::EXACT, vtkCurvedQuadraticCutter::PAPER })
    {
      vtkNew<vtkCurvedQuadraticCutter> cutter;
      cutter->SetInputData(m.Grid);
      cutter->SetResolution(kSize, kSize);
      cutter->SetMethod(method);
      cutter->SetTessellationLevel(m.MaxLevel);
      vtkNew<cqtest::MessageObserver> msg;
      msg->Watch(cutter);
      Result r;
      const double cpu0 = CpuSeconds();
      const auto t0 = Clock::now();
      cutter->Update();
      r.Seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      r.Cpu = CpuSeconds() - cpu0;
      const std::string name = m.Name + "/cut/" +
        (method == vtkCurvedQuadraticCutter::EXACT ? "exact" : "paper-level-max");
      EXPECT_EQ(msg->Errors, 0) << name << ": " << msg->LastError;
      vtkImageData* out = cutter->GetOutput();
      vtkDataArray* mask = out->GetPointData()->GetArray("vtkValidPointMask");
      vtkDataArray* f = out->GetPointData()->GetScalars() ? out->GetPointData()->GetScalars()
                                                          : out->GetPointData()->GetArray(0);
      ASSERT_NE(mask, nullptr) << name;
      ASSERT_NE(f, nullptr) << name;
      for (vtkIdType i = 0; i < mask->GetNumberOfTuples(); ++i)
      {
        r.Covered += mask->GetComponent(i, 0) != 0;
        r.Bad += !std::isfinite(f->GetComponent(i, 0));
      }
      EXPECT_EQ(r.Bad, 0) << name;
      EXPECT_GT(r.Covered, 0) << name;
      EXPECT_LE(Charged(r), kBound * CQ_TIME_GUARD_SCALE) << name;
      rows.push_back({ name, r });
    }
  }
  Print(rows, 5);
}

// The cases where the exact integrator once returned Inf or NaN, all of them
// (the sweep above runs only the worst of each group): a ray that starts
// inside an element where sigma = -ln(1 - a) / u is ~1e35 / diagonal or more
// (unit distance <= 1e-35 of the diagonal, camera inside), and a
// near-constant field (range ~17 ulps) under a peak one ulp wide with a unit
// distance <= 1e-6 of the diagonal. Finite pixels in [0, 1], in bounded time.
TEST(TimeBound, StiffExtinctionInsideAndUlpWidePeaks)
{
  vtkSMPTools::Initialize(kThreads);
  const std::vector<Mesh> meshes = Meshes();
  const std::vector<View> views = Views();
  const std::vector<Transfer> tfs = Transfers();
  const std::vector<Setting> settings = Settings();
  std::vector<Row> rows;
  for (const Mesh& m : meshes)
  {
    for (const View& v : views)
    {
      for (const Transfer& t : tfs)
      {
        for (const Setting& s : settings)
        {
          const bool exact = s.Name.rfind("exact", 0) == 0;
          const bool twisted =
            m.Name == "twisted5" || m.Name == "twisted10" || m.Name == "offset-1e6";
          if (exact &&
            ((twisted && v.Name == "inside" && t.Name == "unit-1e-300") ||
              (m.Name == "near-constant" && t.Name == "peak-stiff")))
          {
            const std::string name = m.Name + "/" + v.Name + "/" + t.Name + "/" + s.Name;
            const Result r = Render(m, v, t, s, 20.0 * CQ_TIME_GUARD_SCALE);
            rows.push_back({ name, r });
            Check(name, r, m, t, s);
          }
        }
      }
    }
  }
  Print(rows, rows.size());
}
