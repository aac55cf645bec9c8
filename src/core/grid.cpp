// The neighbour grids' tables (grid.h): every axis capped at one bucket count T.
#include <algorithm>

#include "grid.h"

namespace swsph {
namespace {

// The largest T >= lo with prod_d min(n_d, T) <= max_buckets (T = the longest axis when the
// whole domain fits), by bisection: the product grows with T.
template <int D>
int table_cap(const int (&n)[D], long long max_buckets, long long lo = 3) {
  auto buckets = [&](long long T) {
    long long prod = 1;
    for (int d = 0; d < D; ++d) prod *= std::min<long long>(n[d], T);
    return prod;
  };
  const int longest = *std::max_element(n, n + D);
  if (buckets(longest) <= max_buckets) return longest;
  long long hi = longest;  // buckets(lo) <= max_buckets (max_buckets >= 27) < buckets(hi)
  if (lo >= hi) return longest;
  if (buckets(lo) > max_buckets) return int(lo);
  while (hi - lo > 1) {
    const long long mid = (lo + hi) / 2;
    (buckets(mid) <= max_buckets ? lo : hi) = mid;
  }
  return int(lo);
}

}  // namespace

GridGeom2D make_grid_2d(Vec2 origin, float cell, int nx, int nz, long long max_buckets,
                        int max_rings) {
  const int n[2] = {nx, nz};
  const int T = table_cap(n, max_buckets, 2ll * max_rings + 1);
  return {origin, cell, nx, nz, std::min(nx, T), std::min(nz, T), max_rings};
}

GridGeom3D make_grid_3d(Vec3 origin, float cell, int nx, int ny, int nz, long long max_buckets) {
  const int n[3] = {nx, ny, nz};
  const int T = table_cap(n, max_buckets);
  return {origin, cell, nx, ny, nz, std::min(nx, T), std::min(ny, T), std::min(nz, T)};
}

}  // namespace swsph
