// SPDX-License-Identifier: BSD-3-Clause
/**
 * @file    vtkCurvedQuadraticFragmentCompositor.h
 * @brief   The distributed ray caster's image from every rank's fragments:
 *          direct send by bands of image rows, "over" per pixel, the bands
 *          gathered on rank 0 (docs/design.md, "Distributed runs").
 */
#ifndef vtkCurvedQuadraticFragmentCompositor_h
#define vtkCurvedQuadraticFragmentCompositor_h

#include "CurvedQuadraticFiltersModule.h" // for export macro

#include "cqRayFragments.h"
#include "cqTraceOptions.h"
#include "cqTransferFunction.h"

#include "vtkType.h"

#include <cstdint>
#include <vector>

class vtkMultiProcessController;

namespace vtkCurvedQuadraticFragmentCompositor
{
/// This rank's part of the image, pixel p = j W + i.
struct LocalImage
{
  int Width = 0, Height = 0;
  /// Fragments of pixel p: Fragments[Begin[p] .. Begin[p] + Count[p]), front to back.
  std::vector<uint16_t> Count;
  std::vector<vtkIdType> Begin;
  std::vector<cq::RayFragment> Fragments;
  /// The intensity projections: one state per pixel instead of fragments.
  std::vector<cq::ProjectionState> Projection;
  /// Optional: segments per pixel (summed over the ranks).
  std::vector<int> SegmentCounts;
};

/// How a pixel is finished.
struct Settings
{
  cq::BlendMode Mode = cq::BlendMode::Composite;
  bool Projection = false; ///< LocalImage::Projection, coloured through Transfer
  bool Surface = false;    ///< the nearest fragment only (an opaque hit)
  const cq::TransferFunction* Transfer = nullptr;
  double Background[3] = { 0, 0, 0 };
};

/// The bytes of one fragment and of one projection state on the wire.
constexpr size_t kFragmentBytes = sizeof(double) + 5 * sizeof(float);
constexpr size_t kProjectionBytes = 1 + 3 * sizeof(double) + sizeof(float);

/// Band b of n over H rows starts at this row (bands of H / n rows).
inline int BandRow(int b, int n, int H)
{
  return static_cast<int>(static_cast<int64_t>(b) * H / n);
}

/**
 * Collective. Every rank sends band b of its image to rank b (one gather
 * per destination), composites its own band (fragments sorted by start,
 * ties in rank order, "over"; or projection states merged in rank order)
 * and the bands go to rank 0, which fills rgba and colors (4 per pixel,
 * colors over the background), depth and counts (optional, one per pixel).
 * The arrays are read on rank 0 only (null elsewhere). Returns the bytes this
 * rank sent.
 */
CURVEDQUADRATICFILTERS_EXPORT int64_t Composite(vtkMultiProcessController* controller,
  const LocalImage& local, const Settings& how, float* rgba, unsigned char* colors, float* depth,
  int* counts);
}

#endif
