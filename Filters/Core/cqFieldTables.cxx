// SPDX-License-Identifier: BSD-3-Clause
#include "cqFieldTables.h"

#include <algorithm>

namespace cq
{

void ElementFieldBounds(const std::vector<double>& coeffs, std::vector<double>& bounds)
{
  const size_t ne = coeffs.size() / 10;
  ReserveTable(bounds, 2 * ne);
  bounds.resize(2 * ne);
  for (size_t e = 0; e < ne; ++e)
  {
    const auto c = coeffs.begin() + 10 * e;
    bounds[2 * e] = *std::min_element(c, c + 10);
    bounds[2 * e + 1] = *std::max_element(c, c + 10);
  }
}

bool BuildFieldTables(
  const Mesh& m, const std::vector<double>& coeffs, FieldTables& tables, BuildContext* ctx)
{
  BuildContext serial;
  BuildContext& run = ctx ? *ctx : serial;
  ElementFieldBounds(coeffs, tables.Bounds);
  ReserveTable(tables.Derivatives, static_cast<size_t>(m.NumElements()));
  tables.Derivatives.resize(static_cast<size_t>(m.NumElements()));
  const bool done = run.Run(
    m.NumElements(),
    [&](int64_t begin, int64_t end)
    {
      for (int64_t e = begin; e < end; ++e)
      {
        tables.Derivatives[e] = ElementDerivativeBounds(m.Element(e), coeffs.data() + 10 * e);
      }
    },
    0.0, 1.0);
  if (!done)
  {
    tables.Derivatives.clear();
  }
  return done;
}

} // namespace cq
