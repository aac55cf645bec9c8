// Groups of threads per particle for the neighbour stages (device code only).
//
// At the paper's sizes (10^4 particles) one thread per particle leaves most of the GPU idle and
// every neighbour loop latency-bound. Each particle of a neighbour stage gets a group of
// G = kSumLanes threads of one warp. The group walks the candidates G at a time; a ballot ranks
// the neighbours found in the order of the sequential walk, they wait in a buffer in shared
// memory, and the neighbour of rank k goes to lane k mod G, which adds its term. The lanes'
// partial sums are combined by a butterfly of shuffles. That is exactly the summation order of
// src/core/reduce.h, which the CPU backend follows on one thread: the two backends agree to the
// last bit.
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

// Hits a group holds before it hands them to their lanes (a multiple of G, at least 2 G): in
// shared memory, kGroupHits ints per group of a block of kGroupBlock threads.
constexpr int kGroupHits = 128;
template <int G>
__device__ __forceinline__ int* group_hit_buffer() {
  static_assert(kGroupHits % G == 0 && kGroupHits >= 2 * G, "kGroupHits: a multiple of 2 G");
  __shared__ int hits[kGroupBlock / G * kGroupHits];
  return hits + (threadIdx.x / G) * kGroupHits;
}

// Ranks the hits among candidate ranges walked by the whole group (every lane calls add() with
// the same bounds, in the same order, then flush()) and keeps those of ranks first .. first +
// kGroupHits - 1 in the group's buffer; hand_over(own) then calls own(j, rank) on lane rank mod
// G, in rank order on each lane, for each kept hit j.
// The group tests G candidates a round and only writes its hits down; the lanes evaluate them
// afterwards, G at a time, so a term costs one round of the group whatever the rounds' hit
// counts (a quarter to a half of the candidates hit), and the candidate loop does not hold the
// terms' registers. A round takes the next G candidates of the walk across its ranges (each lane
// holds its candidate of the round being filled), so a walk of c candidates takes ceil(c / G)
// rounds however its rows or cells cut them. A walk with more hits than the buffer holds walks
// again for the next ones (walk_ranked): slower, never wrong.
template <int G>
struct GroupRanker {
  int lane;
  unsigned mask;
  int first;  // the rank of buf[0] (a multiple of G)
  int* buf = group_hit_buffer<G>();
  int n = 0;     // hits so far (the same on every lane)
  int fill = 0;  // candidates of the round being filled (the same on every lane)
  int mine = 0;  // this lane's candidate of that round, where lane < fill
  __device__ __forceinline__ GroupRanker(int lane_, unsigned mask_, int first_)
      : lane(lane_), mask(mask_), first(first_) {
    __syncwarp(mask);  // the buffer's last walk has read it
  }
  // candidates [b, e), after those added so far
  template <class Hit>
  __device__ __forceinline__ void add(int b, int e, Hit&& hit) {
    if (b >= e) return;
    if (fill > 0) {  // top up the round being filled
      const int take = min(e - b, G - fill);
      if (lane >= fill && lane < fill + take) mine = b + lane - fill;
      fill += take;
      b += take;
      if (fill < G) return;
      round(mine, true, hit);
      fill = 0;
    }
    for (; b + G <= e; b += G) round(b + lane, true, hit);
    if (b < e) {
      fill = e - b;
      if (lane < fill) mine = b + lane;
    }
  }
  // the last round, however full
  template <class Hit>
  __device__ __forceinline__ void flush(Hit&& hit) {
    if (fill > 0) round(mine, lane < fill, hit);
    fill = 0;
  }
  template <class Own>
  __device__ __forceinline__ void hand_over(Own&& own) {
    __syncwarp(mask);
    const int kept = min(n - first, kGroupHits);
    for (int k = lane; k < kept; k += G) own(buf[k], first + k);
  }
  // every hit handed over (else the walk goes again from first + kGroupHits)
  __device__ __forceinline__ bool complete() const { return n <= first + kGroupHits; }

 private:
  // one round: lane order is the walk's order, so a hit's rank is the hits before it
  template <class Hit>
  __device__ __forceinline__ void round(int j, bool valid, Hit& hit) {
    const unsigned below = (1u << (threadIdx.x & 31)) - 1u;  // the warp's lanes before this one
    const bool h = valid && hit(j);
    const unsigned bits = __ballot_sync(mask, h) & mask;
    const int k = n + __popc(bits & below) - first;
    if (h && k >= 0 && k < kGroupHits) buf[k] = j;
    n += __popc(bits);
  }
};

// The whole ranked walk: walk(rank) calls rank.add(...) over the candidate ranges and then
// rank.flush(...); own(j, rank) follows for every hit, on lane rank mod G. Returns the hit count.
template <int G, class Walk, class Own>
__device__ __forceinline__ int walk_ranked(const GroupIndex& t, Walk&& walk, Own&& own) {
  for (int first = 0;; first += kGroupHits) {
    GroupRanker<G> rank(t.lane, t.mask, first);
    walk(rank);
    rank.hand_over(own);
    if (rank.complete()) return rank.n;
  }
}

// for_each_row_run's runs, their rows trimmed in parallel: lane l takes rows z0 + l, z0 + l + G,
// ... of block b (for_each_run_of_row) and loads their ranges; then range(start, end) follows on
// every lane for each run in for_each_row_run's order, the ranges handed round by shuffles. The
// same ranges in the same order as every lane walking every row, at a G-th of the trimming and
// the range loads' latency once per G rows.
template <int G, class Reach, class F>
__device__ __forceinline__ void group_row_ranges(const GroupIndex& t, const GridView2D& grid,
                                                 const CellBlock2D& b, Vec2 p,
                                                 const Reach& reach, F&& range) {
  for (int z = b.z0; z <= b.z1; z += G) {
    int s0 = 0, e0 = 0, s1 = 0, e1 = 0;
    if (z + t.lane <= b.z1) {
      bool second = false;
      for_each_run_of_row(grid.g, b, p, reach, z + t.lane, [&](int first, int last) {
        (second ? s1 : s0) = grid.cell_start[first];
        (second ? e1 : e0) = grid.cell_end[last];
        second = true;
      });
    }
    const int rows = min(G, b.z1 - z + 1);
    for (int k = 0; k < rows; ++k) {
      range(__shfl_sync(t.mask, s0, k, G), __shfl_sync(t.mask, e0, k, G));
      const int s = __shfl_sync(t.mask, s1, k, G), e = __shfl_sync(t.mask, e1, k, G);
      if (s < e) range(s, e);
    }
  }
}

// for_each_cell's cells of 3D block b (at most 27), their ranges loaded at once: lane l loads
// those of cells l, l + G, ... of the block (block_cell: for_each_cell's order); then
// range(start, end) follows on every lane for each cell in that order, the ranges handed round by
// shuffles. The same ranges in the same order as a walk of for_each_cell, with the range loads'
// latency once, not once per cell.
template <int G, class F>
__device__ __forceinline__ void group_cell_ranges(const GroupIndex& t, const GridView3D& grid,
                                                  const CellBlock3D& b, F&& range) {
  constexpr int kChunks = (27 + G - 1) / G;
  const int n = block_cells(b);
  int s[kChunks], e[kChunks];
#pragma unroll
  for (int k = 0; k < kChunks; ++k) {
    const int q = k * G + t.lane;
    s[k] = e[k] = 0;
    if (q < n) {
      const int c = block_cell(grid.g, b, q);
      s[k] = grid.cell_start[c];
      e[k] = grid.cell_end[c];
    }
  }
#pragma unroll
  for (int k = 0; k < kChunks; ++k)
    for (int l = 0; l < G && k * G + l < n; ++l)
      range(__shfl_sync(t.mask, s[k], l, G), __shfl_sync(t.mask, e[k], l, G));
}

// The 2D visitor of a group thread (shallow_water.h's GridNeighbors2D, split over the group):
// f(j, p - x_j, r^2) for this lane's ranks among the neighbours within R of p.
template <int G>
struct GroupNeighbors2D {
  GridView2D grid;
  const Vec2* x;
  float R;
  GroupIndex t;
  template <class F>
  __device__ __forceinline__ void operator()(Vec2 p, F&& f) const {
    within(p, R, AnyPair{}, f);
  }
  // f for this lane's ranks among the particles within Rs of p that pass hit(j, r^2)
  // (shallow_water.h's GridNeighbors2D::within)
  template <class Hit, class F>
  __device__ __forceinline__ void within(Vec2 p, float Rs, Hit&& hit, F&& f) const {
    walk(p, Rs, hit, f, FixedReach{Rs});
  }
  // The same for pairs within max(own, R_j) (hit's test): where the grid holds each bucket's
  // largest support, a row is trimmed to the cells nearer p than max(own, that support).
  template <class Hit, class F>
  __device__ __forceinline__ void within(Vec2 p, float Rs, Hit&& hit, F&& f, float own) const {
    if (!grid.reach) return within(p, Rs, hit, f);
    walk(p, Rs, hit, f, NearReach{grid.reach, own});
  }
  // the rows of the block under [p - Rs, p + Rs], trimmed by reach (grid.h, for_each_row_run)
  template <class Hit, class F, class Reach>
  __device__ __forceinline__ void walk(Vec2 p, float Rs, Hit&& hit, F&& f,
                                       const Reach& reach) const {
    const float R2 = Rs * Rs;
    walk_ranked<G>(
        t,
        [&](GroupRanker<G>& rank) {
          auto test = [&](int j) {
            const float r2 = length2(p - x[j]);
            return r2 < R2 && hit(j, r2);
          };
          group_row_ranges<G>(t, grid, neighbor_block_within(grid.g, p, Rs), p, reach,
                              [&](int s, int e) { rank.add(s, e, test); });
          rank.flush(test);
        },
        [&](int j, int) {
          const Vec2 d = p - x[j];
          f(j, d, length2(d));
        });
  }
};

// f(j, d) for this lane's share of the points j within R of p in the xz plane, d = p - x_j
// (pos: Vec2 positions or Vec3 surface points): every G-th candidate of each row's range, not
// ranked, for reductions whose result does not depend on which lane sees which point (min, max,
// counts). The rows and ranges are for_each_neighbor's (grid.h).
template <int G, class P, class F>
__device__ __forceinline__ void group_for_each_neighbor(const GroupIndex& t, const GridView2D& grid,
                                                        const P* pos, Vec2 p, float R, F&& f) {
  const float R2 = R * R;
  group_row_ranges<G>(t, grid, neighbor_block_within(grid.g, p, R), p, FixedReach{R},
                      [&](int s, int e) {
                        for (int j = s + t.lane; j < e; j += G) {
                          const Vec2 d = p - detail::xz_of(pos[j]);
                          if (length2(d) < R2) f(j, d);
                        }
                      });
}

}  // namespace cuda
}  // namespace swsph

// Launches a group kernel over n items of G threads each (inside CudaBackend's members).
#define SWSPH_LAUNCH_GROUP(kernel, n, ...)                                                    \
  do {                                                                                        \
    kernel<<<cuda::blocks_for(long(n) * kSumLanes, cuda::kGroupBlock), cuda::kGroupBlock, 0,  \
             stream_>>>(__VA_ARGS__);                                                         \
    check_launch("launch of " #kernel);                                                       \
  } while (0)
