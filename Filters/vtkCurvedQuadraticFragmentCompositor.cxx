// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticFragmentCompositor.h"

#include "vtkCurvedQuadraticDistributed.h"

#include "vtkMultiProcessController.h"

#include <algorithm>
#include <cstring>
#include <utility>

namespace vtkCurvedQuadraticFragmentCompositor
{
namespace
{
template <typename T>
void Put(std::vector<char>& b, const T& v)
{
  const size_t at = b.size();
  b.resize(at + sizeof(T));
  std::memcpy(b.data() + at, &v, sizeof(T));
}

template <typename T>
T Take(const char*& p)
{
  T v;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return v;
}
}

int64_t Composite(vtkMultiProcessController* controller, const LocalImage& local,
  const Settings& how, float* rgba, unsigned char* colors, float* depth, int* counts)
{
  const int rank = controller->GetLocalProcessId();
  const int nranks = controller->GetNumberOfProcesses();
  const int W = local.Width, H = local.Height;
  const bool projection = how.Projection;
  const std::vector<int>& segCounts = local.SegmentCounts;

  // Direct send: band b of the image rows goes to rank b.
  std::vector<std::vector<char>> send(static_cast<size_t>(nranks));
  for (int b = 0; b < nranks; ++b)
  {
    const vtkIdType p0 = static_cast<vtkIdType>(BandRow(b, nranks, H)) * W;
    const vtkIdType p1 = static_cast<vtkIdType>(BandRow(b + 1, nranks, H)) * W;
    std::vector<char>& buf = send[b];
    if (projection)
    {
      buf.reserve(static_cast<size_t>(p1 - p0) * kProjectionBytes);
      for (vtkIdType p = p0; p < p1; ++p)
      {
        const cq::ProjectionState& st = local.Projection[p];
        Put<uint8_t>(buf, st.Any ? 1 : 0);
        Put(buf, st.Best);
        Put(buf, st.Sum);
        Put(buf, st.Total);
        Put(buf, static_cast<float>(st.FirstHit));
      }
    }
    else
    {
      buf.reserve(static_cast<size_t>(p1 - p0) * 2 +
        static_cast<size_t>(local.Begin[p1] - local.Begin[p0]) * kFragmentBytes);
      for (vtkIdType p = p0; p < p1; ++p)
      {
        Put(buf, local.Count[p]);
      }
      for (vtkIdType k = local.Begin[p0]; k < local.Begin[p1]; ++k)
      {
        const cq::RayFragment& f = local.Fragments[k];
        Put(buf, f.S);
        Put(buf, f.Depth);
        Put(buf, f.RGB[0]);
        Put(buf, f.RGB[1]);
        Put(buf, f.RGB[2]);
        Put(buf, f.Transmittance);
      }
    }
    for (vtkIdType p = p0; !segCounts.empty() && p < p1; ++p)
    {
      Put<int32_t>(buf, segCounts[p]);
    }
  }
  std::vector<std::vector<char>> recv;
  int64_t sent = vtkCurvedQuadraticDistributed::Exchange(controller, send, recv);
  send.clear();

  // This rank's band, composited.
  const int y0 = BandRow(rank, nranks, H), y1 = BandRow(rank + 1, nranks, H);
  const vtkIdType nb = static_cast<vtkIdType>(y1 - y0) * W;
  std::vector<float> bandRGBA(static_cast<size_t>(4 * nb)), bandDepth(static_cast<size_t>(nb));
  std::vector<unsigned char> bandColors(static_cast<size_t>(4 * nb));
  std::vector<int32_t> bandCounts(static_cast<size_t>(nb), 0);
  std::vector<const char*> head(nranks), body(nranks), tail(nranks);
  for (int r = 0; r < nranks; ++r)
  {
    const char* data = recv[r].data();
    head[r] = data;
    body[r] = data + (projection ? 0 : 2 * nb);
    tail[r] = data + recv[r].size() - (segCounts.empty() ? 0 : 4 * nb);
  }
  std::vector<std::pair<double, cq::RayFragment>> list;
  const cq::BlendMode mode = how.Mode;
  for (vtkIdType p = 0; p < nb; ++p)
  {
    double px[4] = { 0, 0, 0, 0 };
    double firstHit = -1;
    if (projection)
    {
      cq::ProjectionState st;
      for (int r = 0; r < nranks; ++r)
      {
        cq::ProjectionState o;
        o.Any = Take<uint8_t>(head[r]) != 0;
        o.Best = Take<double>(head[r]);
        o.Sum = Take<double>(head[r]);
        o.Total = Take<double>(head[r]);
        o.FirstHit = Take<float>(head[r]);
        cq::MergeProjection(mode, st, o);
      }
      cq::FinishProjection(*how.Transfer, mode, st, px);
      firstHit = st.FirstHit;
    }
    else
    {
      list.clear();
      for (int r = 0; r < nranks; ++r)
      {
        const uint16_t n = Take<uint16_t>(head[r]);
        for (uint16_t k = 0; k < n; ++k)
        {
          cq::RayFragment f;
          f.S = Take<double>(body[r]);
          f.Depth = Take<float>(body[r]);
          f.RGB[0] = Take<float>(body[r]);
          f.RGB[1] = Take<float>(body[r]);
          f.RGB[2] = Take<float>(body[r]);
          f.Transmittance = Take<float>(body[r]);
          list.emplace_back(f.S, f);
        }
      }
      // Ranks in order: equal starts (zero-length contacts) keep rank order.
      std::stable_sort(list.begin(), list.end(),
        [](const std::pair<double, cq::RayFragment>& a, const std::pair<double, cq::RayFragment>& b)
        { return a.first < b.first; });
      double T = 1;
      for (const auto& e : list)
      {
        const cq::RayFragment& f = e.second;
        if (f.Depth >= 0 && (firstHit < 0 || f.Depth < firstHit))
        {
          firstHit = f.Depth;
        }
        cq::CompositeFragment(px, T, f);
        if (how.Surface)
        {
          break; // the nearest hit only
        }
      }
    }
    for (int r = 0; r < nranks && !segCounts.empty(); ++r)
    {
      bandCounts[p] += Take<int32_t>(tail[r]);
    }
    for (int c = 0; c < 4; ++c)
    {
      bandRGBA[4 * p + c] = static_cast<float>(px[c]);
    }
    for (int c = 0; c < 3; ++c)
    {
      const double v = std::min(1.0, std::max(0.0, px[c] + (1.0 - px[3]) * how.Background[c]));
      bandColors[4 * p + c] = static_cast<unsigned char>(v * 255.0 + 0.5);
    }
    bandColors[4 * p + 3] = 255;
    bandDepth[p] = static_cast<float>(firstHit);
  }
  recv.clear();

  // The bands on rank 0.
  std::vector<char> band;
  band.reserve(static_cast<size_t>(nb) * 28);
  band.insert(band.end(), reinterpret_cast<const char*>(bandRGBA.data()),
    reinterpret_cast<const char*>(bandRGBA.data() + bandRGBA.size()));
  band.insert(band.end(), reinterpret_cast<const char*>(bandColors.data()),
    reinterpret_cast<const char*>(bandColors.data() + bandColors.size()));
  band.insert(band.end(), reinterpret_cast<const char*>(bandDepth.data()),
    reinterpret_cast<const char*>(bandDepth.data() + bandDepth.size()));
  band.insert(band.end(), reinterpret_cast<const char*>(bandCounts.data()),
    reinterpret_cast<const char*>(bandCounts.data() + bandCounts.size()));
  std::vector<std::vector<char>> bands;
  sent += vtkCurvedQuadraticDistributed::Gather(controller, band, bands, 0);
  if (rank != 0)
  {
    return sent;
  }
  for (int r = 0; r < nranks; ++r)
  {
    const vtkIdType q0 = static_cast<vtkIdType>(BandRow(r, nranks, H)) * W;
    const vtkIdType n = static_cast<vtkIdType>(BandRow(r + 1, nranks, H)) * W - q0;
    const char* b = bands[r].data();
    std::memcpy(rgba + 4 * q0, b, 16 * n);
    std::memcpy(colors + 4 * q0, b + 16 * n, 4 * n);
    if (depth)
    {
      std::memcpy(depth + q0, b + 20 * n, 4 * n);
    }
    if (counts)
    {
      std::memcpy(counts + q0, b + 24 * n, 4 * n);
    }
  }
  return sent;
}
}
