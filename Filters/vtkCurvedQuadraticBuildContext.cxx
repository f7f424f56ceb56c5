// SPDX-License-Identifier: BSD-3-Clause
#include "vtkCurvedQuadraticBuildContext.h"

#include "vtkAlgorithm.h"
#include "vtkSMPTools.h"

#include <algorithm>

namespace vtkCurvedQuadraticBuildContext
{
cq::BuildContext Make(vtkAlgorithm* alg, double lo, double hi)
{
  cq::BuildContext ctx;
  ctx.Report = [alg, lo, hi](double done)
  {
    alg->UpdateProgress(lo + (hi - lo) * done);
    return !alg->GetAbortExecute();
  };
  ctx.For = [alg, lo, hi](int64_t n, const cq::BuildContext::Body& body, double a, double b)
  {
    // 16384 elements: ~25 ms of validity proofs on two threads, the longest an
    // abort waits here.
    constexpr int64_t kChunk = 16384;
    for (int64_t j = 0; j < n; j += kChunk)
    {
      if (alg->GetAbortExecute())
      {
        return false;
      }
      const int64_t e = std::min(n, j + kChunk);
      vtkSMPTools::For(j, e, 256, [&](vtkIdType b0, vtkIdType b1) { body(b0, b1); });
      alg->UpdateProgress(lo + (hi - lo) * (a + (b - a) * static_cast<double>(e) / n));
    }
    return !alg->GetAbortExecute();
  };
  return ctx;
}
}
