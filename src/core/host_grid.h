// Sort by cell on the host: a stable LSD radix sort of (cell, index) pairs over the bits the cell
// count needs. Stable, so the order is exactly the GPU's stable radix sort of (cell, index). A 2D
// table gets every bucket's range (contiguous ranges, grid.h's GridView2D: O(buckets), a 2D
// table's buckets follow the lattice); a 3D table, at a cost that follows the particles, not the
// cells (a 3D grid over a domain is mostly empty air), the ranges of its occupied buckets only,
// those of the last build's cleared first (empty buckets read [0, 0), as on the GPU). Used by the
// CPU backend's grids and by setup (the boundary particles, sorted once for both backends).
#pragma once
#include <type_traits>
#include <vector>

#include "grid.h"

namespace swsph {

struct HostGrid {
  std::vector<int> cell_start, cell_end;  // one per cell, allocated once
  std::vector<int> order;                 // order[k] = old index of the particle in slot k
  std::vector<unsigned> keys, keys_tmp;
  std::vector<int> order_tmp;
  std::vector<int> filled;  // cells the last build marked
  template <class Geom, class P>
  void build(const Geom& g, const P* pos, int n) {
    const size_t nc = size_t(g.num_buckets());
    if (cell_start.size() != nc) {
      cell_start.assign(nc, 0);
      cell_end.assign(nc, 0);
      filled.clear();
    }
    for (int c : filled) cell_start[size_t(c)] = cell_end[size_t(c)] = 0;
    filled.clear();
    const size_t m = size_t(n);
    keys.resize(m);
    order.resize(m);
    keys_tmp.resize(m);
    order_tmp.resize(m);
    for (int i = 0; i < n; ++i) {
      keys[size_t(i)] = unsigned(g.bucket_of(pos[i]));
      order[size_t(i)] = i;
    }
    int bits = 1;
    while (bits < 32 && ((nc - 1) >> bits) != 0) ++bits;
    constexpr int kDigit = 11;  // two passes cover 4M cells
    constexpr unsigned kMask = (1u << kDigit) - 1u;
    for (int shift = 0; shift < bits; shift += kDigit) {
      size_t count[(1 << kDigit) + 1] = {};
      for (size_t i = 0; i < m; ++i) ++count[((keys[i] >> shift) & kMask) + 1];
      for (int d = 0; d < (1 << kDigit); ++d) count[d + 1] += count[d];
      for (size_t i = 0; i < m; ++i) {
        const size_t at = count[(keys[i] >> shift) & kMask]++;
        keys_tmp[at] = keys[i];
        order_tmp[at] = order[i];
      }
      keys.swap(keys_tmp);
      order.swap(order_tmp);
    }
    if constexpr (std::is_same<Geom, GridGeom2D>::value) {
      size_t k = 0;
      for (size_t c = 0; c < nc; ++c) {
        cell_start[c] = int(k);
        while (k < m && keys[k] == unsigned(c)) ++k;
        cell_end[c] = int(k);
      }
      return;
    }
    for (size_t k = 0; k < m; ++k) {
      const unsigned c = keys[k];
      if (k == 0 || keys[k - 1] != c) {
        cell_start[c] = int(k);
        filled.push_back(int(c));
      }
      if (k + 1 == m || keys[k + 1] != c) cell_end[c] = int(k + 1);
    }
  }
};

}  // namespace swsph
