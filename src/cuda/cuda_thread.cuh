// One thread per particle for the neighbour passes at millions of particles (device code only).
//
// The summing rule (src/core/reduce.h) sends the neighbour of rank k to partial sum k mod G
// (G = kSumLanes). A thread that walks its neighbours alone must pick that partial at every
// neighbour, and the rank is known only at run time. Registers cannot be picked by a run-time
// index: held there, the partials had to turn at every neighbour so that the next one was
// always first, G moves of the whole partial (and the walk's predicated terms paid them at
// every candidate). SharedLaneSum keeps them in shared memory, where partial k mod G is an
// address: a load, the add and a store. At scale_4m (H100) that took the 2D density and force
// passes from 1.32 and 2.15 ms to 1.05 and 1.58 ms, a 3D list pass from 238 to 208 us.
//
// (Handing the neighbours over in rounds of G calls written out one after another makes every
// index known when compiled, and keeps the partials in registers; but a walk that stops at each
// round's end left the warps' threads apart, 4 to 17 of 32 active: the 2D passes ran 1.6 to 6
// times slower, scale_4m 1.4 to 3.6 times. See docs/cuda.md, "Performance".)
#pragma once
#include <cuda_runtime.h>

#include "../core/reduce.h"
#include "cuda_backend_kernels.cuh"

namespace swsph {
namespace cuda {

// A thread's G partials of a T, part l at [l * kBlock + threadIdx.x] of one array of the kernel
// (the threads of a warp touch consecutive Ts, whatever partial each adds to), and LaneSum's
// butterfly over them. For kernels of kBlock threads a block; the array is one per T and kernel,
// so a kernel's sums of one T follow each other (as the shared functions' do), never nest.
template <class T, int G>
struct SharedLaneAccumulator {
  T* part;  // this thread's partial 0
  __device__ __forceinline__ T& at(int k) { return part[(k & (G - 1)) * kBlock]; }
  __device__ __forceinline__ T total() const {
    LaneAccumulator<T, G> a;
#pragma unroll
    for (int l = 0; l < G; ++l) a.part[l] = part[l * kBlock];
    return a.total();
  }
};
namespace detail {
template <class T, int G>
__device__ __forceinline__ T* shared_partials() {
  __shared__ alignas(16) unsigned char bytes[G * kBlock * sizeof(T)];
  return reinterpret_cast<T*>(bytes) + threadIdx.x;
}
}  // namespace detail
template <int G>
struct SharedLaneSum {
  template <class T>
  __device__ __forceinline__ SharedLaneAccumulator<T, G> start(const T& zero) const {
    T* p = detail::shared_partials<T, G>();
#pragma unroll
    for (int l = 0; l < G; ++l) p[l * kBlock] = zero;
    return {p};
  }
};

}  // namespace cuda
}  // namespace swsph
