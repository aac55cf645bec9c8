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

}  // namespace swsph
