// Groups of threads per particle for the neighbour stages (device code only).
//
// At the paper's sizes (10^4 particles) one thread per particle leaves most of the GPU idle and
// every neighbour loop latency-bound. Each particle of a neighbour stage gets a group of
// G = kSumLanes threads of one warp. The group walks the candidates G at a time; a ballot ranks
// the neighbours found in the order of the sequential walk, and the neighbour of rank k is
// handed (by a shuffle) to lane k mod G, which adds its term. The lanes' partial sums are
// combined by a butterfly of shuffles. That is exactly the summation order of src/core/reduce.h,
// which the CPU backend follows on one thread: the two backends agree to the last bit.
#pragma once
#include <cuda_runtime.h>

#include "../core/grid.h"
#include "../core/reduce.h"

namespace swsph {
namespace cuda {

constexpr int kGroupBlock = 128;  // threads per block of the group kernels

struct GroupIndex {
  int item;       // the particle of this group
  int lane;       // 0..G-1 within the group
  unsigned mask;  // the group's lanes within the warp
};

template <int G>
__device__ __forceinline__ GroupIndex group_index() {
  static_assert(G >= 1 && G <= 32 && (G & (G - 1)) == 0, "G: a power of two up to 32");
  const int t = blockIdx.x * blockDim.x + threadIdx.x;
  const int warp_lane = threadIdx.x & 31;
  const unsigned ones = G == 32 ? 0xffffffffu : ((1u << G) - 1u);
  return {t / G, t % G, ones << (warp_lane & ~(G - 1))};
}

// The summing policy of a group thread (reduce.h): one partial sum (the visitor hands this
// lane only its own ranks), combined over the group by the butterfly.
template <class T, int G>
struct GroupAccumulator {
  T v;
  unsigned mask;
  __device__ __forceinline__ T& at(int) { return v; }
  __device__ __forceinline__ T total() const {
    constexpr int n = int(sizeof(T) / sizeof(float));
    float a[n];
    memcpy(a, &v, sizeof(T));
#pragma unroll
    for (int off = G / 2; off > 0; off /= 2)
#pragma unroll
      for (int k = 0; k < n; ++k) a[k] += __shfl_xor_sync(mask, a[k], off);
    T out;
    memcpy(&out, a, sizeof(T));
    return out;
  }
};
template <int G>
struct GroupSum {
  unsigned mask;
  template <class T>
  __device__ __forceinline__ GroupAccumulator<T, G> start(const T& zero) const {
    return {zero, mask};
  }
};

// Ranks the hits among candidate ranges walked by the whole group (every lane calls range()
// with the same bounds, in the same order) and calls own(j, rank) on lane rank mod G, in rank
// order, for each hit j.
template <int G>
struct GroupRanker {
  int lane;
  unsigned mask;
  int n = 0;  // hits so far (the same on every lane)
  template <class Hit, class Own>
  __device__ __forceinline__ void range(int begin, int end, Hit&& hit, Own&& own) {
    for (int base = begin; base < end; base += G) {
      const int j = base + lane;
      const bool h = j < end && hit(j);
      const unsigned bits = __ballot_sync(mask, h) & mask;
      const int c = __popc(bits);
      // this round's hits have ranks n .. n + c - 1; this lane owns offset r if r < c
      const int r = (lane - n) & (G - 1);
      unsigned b = bits;
      for (int t = 0; t < r; ++t) b &= b - 1;  // drop the r lowest hits
      const int src = b ? __ffs(b) - 1 : int(threadIdx.x & 31);
      const int jj = __shfl_sync(mask, j, src);
      if (r < c) own(jj, n + r);
      n += c;
    }
  }
};

// The 2D visitor of a group thread (shallow_water.h's GridNeighbors2D, split over the group):
// f(j, p - x_j, r^2) for this lane's ranks among the neighbours within R of p.
template <int G>
struct GroupNeighbors2D {
  GridView2D grid;
  const Vec2* x;
  float R;
  GroupIndex t;
  template <class F>
  __device__ __forceinline__ void operator()(Vec2 p, F&& f) const {  // (R <= the cell)
    const CellBlock2D block = neighbor_block(grid.g, p);
    walk(p, R, [](int, float) { return true; }, f,
         [&](auto&& cell) { for_each_cell(grid.g, block, cell); });
  }
  // f for this lane's ranks among the particles within Rs of p that pass hit(j, r^2)
  // (shallow_water.h's GridNeighbors2D::within)
  template <class Hit, class F>
  __device__ __forceinline__ void within(Vec2 p, float Rs, Hit&& hit, F&& f) const {
    const CellBlock2D block = neighbor_block_within(grid.g, p, Rs);
    walk(p, Rs, hit, f, [&](auto&& cell) { for_each_cell(grid.g, block, cell); });
  }
  // The same for pairs within max(own, R_j) (hit's test): where the grid holds each bucket's
  // largest support, a cell is walked only if it is nearer p than max(own, that support).
  template <class Hit, class F>
  __device__ __forceinline__ void within(Vec2 p, float Rs, Hit&& hit, F&& f, float own) const {
    if (!grid.reach) return within(p, Rs, hit, f);
    const CellBlock2D block = neighbor_block_within(grid.g, p, Rs);
    const float* reach = grid.reach;
    walk(p, Rs, hit, f, [&](auto&& cell) {
      for_each_cell_near(grid.g, block, p, [&](int c) { return fmaxf(own, reach[c]); }, cell);
    });
  }
  // cells(cell) calls cell(c) for the cells to walk, in order
  template <class Hit, class F, class Cells>
  __device__ __forceinline__ void walk(Vec2 p, float Rs, Hit&& hit, F&& f, Cells&& cells) const {
    const float R2 = Rs * Rs;
    GroupRanker<G> rank{t.lane, t.mask};
    cells([&](int c) {
      rank.range(
          grid.cell_start[c], grid.cell_end[c],
          [&](int j) {
            const float r2 = length2(p - x[j]);
            return r2 < R2 && hit(j, r2);
          },
          [&](int j, int) {
            const Vec2 d = p - x[j];
            f(j, d, length2(d));
          });
    });
  }
};

}  // namespace cuda
}  // namespace swsph

// Launches a group kernel over n items of G threads each (inside CudaBackend's members).
#define SWSPH_LAUNCH_GROUP(kernel, n, ...)                                                    \
  do {                                                                                        \
    kernel<<<cuda::blocks_for(long(n) * kSumLanes, cuda::kGroupBlock), cuda::kGroupBlock, 0,  \
             stream_>>>(__VA_ARGS__);                                                         \
    check_launch("launch of " #kernel);                                                       \
  } while (0)
