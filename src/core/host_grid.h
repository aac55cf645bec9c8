// Sort-by-cell on the host: a stable counting sort of particle indices by cell, producing the
// permutation and the cell ranges of grid.h. Stable, so the order matches a stable radix sort of
// (cell, index) pairs on the GPU. Used by the CPU backend's grids and by setup (the boundary
// particles, sorted once for both backends). Empty cells get empty ranges at their place in the
// order (cell_start == cell_end == the next cell's start), so a run of x-adjacent cells is one
// index range (grid.h, for_each_cell_row).
#pragma once
#include <vector>

#include "grid.h"

namespace swsph {

struct HostGrid {
  std::vector<int> cell_start, cell_end;
  std::vector<int> order;  // order[k] = old index of the particle that goes to slot k
  std::vector<int> cell_of;

  template <class Geom, class P>
  void build(const Geom& g, const P* pos, int n) {
    const int nc = g.num_cells();
    cell_start.assign(size_t(nc), 0);
    cell_end.assign(size_t(nc), 0);
    cell_of.resize(size_t(n));
    order.resize(size_t(n));
    for (int i = 0; i < n; ++i) {
      cell_of[size_t(i)] = g.cell_of(pos[i]);
      ++cell_end[size_t(cell_of[size_t(i)])];  // counts for now
    }
    int sum = 0;
    for (int c = 0; c < nc; ++c) {
      const int cnt = cell_end[size_t(c)];
      cell_start[size_t(c)] = sum;
      cell_end[size_t(c)] = sum;  // running insert position, ends at the cell's end
      sum += cnt;
    }
    for (int i = 0; i < n; ++i) order[size_t(cell_end[size_t(cell_of[size_t(i)])]++)] = i;
  }
};

// Sort by cell at a cost that follows the particles, not the cells (a 3D grid over a domain is
// mostly empty air): a stable LSD radix sort of (cell, index) pairs over the bits the cell count
// needs, cell ranges marked for the occupied cells only, the ranges of the last build's cells
// cleared first. The order is the counting sort's (both are stable sorts by cell). Empty cells
// read [0, 0), as on the GPU, so walks over it go cell by cell (grid.h, for_each_cell).
struct HostSparseGrid {
  std::vector<int> cell_start, cell_end;  // one per cell, allocated once
  std::vector<int> order;                 // order[k] = old index of the particle in slot k
  std::vector<unsigned> keys, keys_tmp;
  std::vector<int> order_tmp;
  std::vector<int> filled;  // cells the last build marked

  template <class Geom, class P>
  void build(const Geom& g, const P* pos, int n) {
    const size_t nc = size_t(g.num_cells());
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
      keys[size_t(i)] = unsigned(g.cell_of(pos[i]));
      order[size_t(i)] = i;
    }
    int bits = 1;
    while (bits < 32 && ((nc - 1) >> bits) != 0) ++bits;
    constexpr int kDigit = 8;
    for (int shift = 0; shift < bits; shift += kDigit) {
      size_t count[(1 << kDigit) + 1] = {};
      for (size_t i = 0; i < m; ++i) ++count[((keys[i] >> shift) & 0xffu) + 1];
      for (int d = 0; d < (1 << kDigit); ++d) count[d + 1] += count[d];
      for (size_t i = 0; i < m; ++i) {
        const size_t at = count[(keys[i] >> shift) & 0xffu]++;
        keys_tmp[at] = keys[i];
        order_tmp[at] = order[i];
      }
      keys.swap(keys_tmp);
      order.swap(order_tmp);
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
