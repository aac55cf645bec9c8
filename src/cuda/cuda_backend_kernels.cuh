// Launch helpers shared by the CUDA backend's translation units (device code only here).
#pragma once
#include <cuda_runtime.h>

#include "../core/bodies.h"
#include "../core/grid.h"

namespace swsph {
namespace cuda {

// Small blocks: at the paper's sizes (10^4 particles) the neighbour loops are latency bound and
// a 256-thread block would leave most of the 132 SMs idle; kernels over the live prefix of the
// 3D arrays (launched over the capacity) use the smallest blocks so the live ones spread out.
constexpr int kBlock = 64;
constexpr int kBlock3 = 32;
constexpr int kBlock3Wide = 256;  // the same kernels at millions of 3D slots (block3_)
constexpr int kBlock2Wide = 256;  // the 2D layer's one-thread kernels at millions of slots (block2_)
inline unsigned blocks_for(long n, int block = kBlock) {
  return unsigned(n > 0 ? (n + block - 1) / block : 1);
}

// The register cap of the neighbour passes that run one thread a particle at scale: 48 a thread
// (blocks of up to 128 threads, at least 10 of them resident on an SM), so an SM holds 40 warps of
// them. With the lane partials in shared memory (cuda_thread.cuh) they spill little there; at
// scale_4m (H100) 48 ran 3.3% faster than 64 (145.4 against 140.7 steps/s), 40 (12 blocks) 0.8%
// slower than 64. Turing (sm_75) holds 1,024 threads an SM, so 8 blocks there (10 drew a ptxas
// warning and was ignored).
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ == 750
#define SWSPH_PASS_BOUNDS __launch_bounds__(128, 8)
#else
#define SWSPH_PASS_BOUNDS __launch_bounds__(128, 10)
#endif

// Bits a radix sort needs for keys 0..max_key.
inline int bits_for(unsigned max_key) {
  int b = 1;
  while (b < 32 && (max_key >> b) != 0u) ++b;
  return b;
}

// After a stable sort of cell keys: the cell ranges of the occupied cells, from the boundaries
// between equal keys (cell_start/cell_end were cleared to 0 before the sort, so empty cells stay
// [0, 0); the 3D grid and the deleted particles' cells).
__device__ __forceinline__ void mark_cell_range(const unsigned* keys, int k, int n, int* cs,
                                                int* ce) {
  const unsigned key = keys[k];
  if (k == 0 || keys[k - 1] != key) cs[key] = k;
  if (k == n - 1 || keys[k + 1] != key) ce[key] = k + 1;
}

// A 2D table's contiguous ranges (grid.h, GridView2D) from keys sorted ascending, the first n
// below nc: bucket b starts at the first key not below b (a binary search); thread b writes that
// start and the end of bucket b - 1, the last bucket's thread also its own end, n.
__device__ __forceinline__ void contiguous_range(const unsigned* __restrict__ keys, int n, int b,
                                                 int nc, int* cs, int* ce) {
  int lo = 0, hi = n;
  while (lo < hi) {
    const int mid = int((unsigned(lo) + unsigned(hi)) >> 1);
    if (keys[mid] < unsigned(b))
      lo = mid + 1;
    else
      hi = mid;
  }
  cs[b] = lo;
  if (b > 0) ce[b - 1] = lo;
  if (b == nc - 1) ce[b] = n;
}

// Whether this block is the last of its grid to arrive here. Every thread of every block calls
// it once, after its last read of what the last block then writes (a count's commit, run as the
// kernel's tail instead of a one-thread kernel after it: one graph node fewer). The ticket is
// back at 0 when the kernel ends.
__device__ __forceinline__ bool last_block(unsigned* ticket) {
  __shared__ bool last;
  __syncthreads();  // this block's reads are done
  if (threadIdx.x == 0) {
    __threadfence();
    last = atomicAdd(ticket, 1u) == gridDim.x - 1;
    if (last) *ticket = 0u;
  }
  __syncthreads();
  if (last) __threadfence();  // the other blocks' writes before the tail's reads
  return last;
}

// Adds a share to a body's totals (atomics: the totals' last bits depend on the order of the
// additions, the particles do not).
__device__ __forceinline__ void atomic_add_share(BodyShare* out, const BodyShare& s) {
  atomicAdd(&out->force.x, s.force.x);
  atomicAdd(&out->force.y, s.force.y);
  atomicAdd(&out->force.z, s.force.z);
  atomicAdd(&out->torque.x, s.torque.x);
  atomicAdd(&out->torque.y, s.torque.y);
  atomicAdd(&out->torque.z, s.torque.z);
  if (s.volume != 0.0f) atomicAdd(&out->volume, s.volume);
}

// The bodies' projections of a 3D particle (pbf_collide's body_hit), added to their totals.
struct ImpactAtomics {
  const BodySet& bodies;
  float m, dt;
  BodyShare* out;  // one a body
  __device__ void operator()(int k, Vec3 dp, Vec3 q) const {
    atomic_add_share(&out[k], body_impact_share(bodies, k, m, dt, q, dp));
  }
};

}  // namespace cuda
}  // namespace swsph

// Launches over n threads on the backend's stream and checks the launch (inside CudaBackend's
// member functions); SWSPH_LAUNCH3 is for kernels over the capacity of the 3D arrays, of which
// only the live prefix works.
#define SWSPH_LAUNCH(kernel, n, ...)                                                         \
  do {                                                                                       \
    kernel<<<cuda::blocks_for(n), cuda::kBlock, 0, stream_>>>(__VA_ARGS__);                  \
    check_launch("launch of " #kernel);                                                      \
  } while (0)
#define SWSPH_LAUNCH3(kernel, n, ...)                                                        \
  do {                                                                                       \
    kernel<<<cuda::blocks_for(n, block3_), block3_, 0, stream_>>>(__VA_ARGS__);              \
    check_launch("launch of " #kernel);                                                      \
  } while (0)
// SWSPH_LAUNCH2 is for the 2D layer's kernels of one thread a particle that need no shared memory
// of kBlock threads (every one but the one-thread neighbour passes), on stream st.
#define SWSPH_LAUNCH2(st, kernel, n, ...)                                                    \
  do {                                                                                       \
    kernel<<<cuda::blocks_for(n, block2_), block2_, 0, st>>>(__VA_ARGS__);                   \
    check_launch("launch of " #kernel);                                                      \
  } while (0)
