// Sort-by-cell on the host: a stable counting sort of particle indices by cell, producing the
// permutation and the cell ranges of grid.h. Stable, so the order matches a stable radix sort of
// (cell, index) pairs on the GPU.
#pragma once
#include <vector>

#include "../core/grid.h"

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

// dst[k] = src[order[k]]
template <class T>
void gather(std::vector<T>& a, const std::vector<int>& order, std::vector<T>& scratch) {
  scratch.resize(order.size());
  for (size_t k = 0; k < order.size(); ++k) scratch[k] = a[size_t(order[k])];
  a.swap(scratch);
}

}  // namespace swsph
