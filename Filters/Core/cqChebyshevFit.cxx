// SPDX-License-Identifier: BSD-3-Clause
#include "cqChebyshevFit.h"

#include <algorithm>
#include <cmath>

namespace cq
{

namespace detail
{
ChebyshevTables::ChebyshevTables()
{
  const long double pi = 3.141592653589793238462643383279502884L;
  long double binom[2 * kMaxPolyDegree + 1][2 * kMaxPolyDegree + 1] = {};
  for (int a = 0; a <= 2 * kMaxPolyDegree; ++a)
  {
    binom[a][0] = 1;
    for (int b = 1; b <= a; ++b)
    {
      binom[a][b] = binom[a - 1][b - 1] + (b <= a - 1 ? binom[a - 1][b] : 0.0L);
    }
  }
  Nodes[0][0] = 0.5;
  D[0][0][0] = 1;
  M[0][0][0] = 1;
  for (int n = 1; n <= kMaxPolyDegree; ++n)
  {
    for (int j = 0; 2 * j <= n; ++j)
    {
      const long double sj = std::sin(j * pi / (2 * n));
      Nodes[n][j] = static_cast<double>(sj * sj);
      Nodes[n][n - j] = static_cast<double>(1.0L - sj * sj);
    }
    if (n % 2 == 0)
    {
      Nodes[n][n / 2] = 0.5;
    }
    // x_j = 2 t_j - 1 = -cos(j pi / n): T_k(x_j) = (-1)^k cos(k j pi / n).
    for (int k = 0; k <= n; ++k)
    {
      for (int j = 0; j <= n; ++j)
      {
        long double d = (2.0L / n) * std::cos(pi * ((k * j) % (2 * n)) / n);
        d *= (k % 2) ? -1.0L : 1.0L;
        if (j == 0 || j == n)
        {
          d *= 0.5L;
        }
        if (k == 0 || k == n)
        {
          d *= 0.5L;
        }
        D[n][k][j] = static_cast<double>(d);
      }
    }
    for (int i = 0; i <= n; ++i)
    {
      for (int k = 0; k <= n; ++k)
      {
        long double s = 0;
        for (int j = std::max(0, i + k - n); j <= std::min(i, k); ++j)
        {
          const long double term = binom[2 * k][2 * j] * binom[n - k][i - j];
          s += ((k - j) % 2) ? -term : term;
        }
        M[n][i][k] = static_cast<double>(s / binom[n][i]);
      }
    }
  }
}
} // namespace detail

} // namespace cq
