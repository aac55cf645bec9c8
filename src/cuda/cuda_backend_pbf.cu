// CUDA PBF stages (docs/paper.md §2) over the shared functions of src/core/pbf.h.
//
// Neighbours: the CPU builds a CSR list from the predicted positions at the grid build. The GPU
// walks the sorted grid over a copy p0 of those same positions, which gives exactly the CPU list's
// candidates in its order (cells in z, y, x order, ascending index within a cell, |p0_i - p0_j| <
// R); every pbf.h function re-tests the distance on the current p. The first pass of a step that
// needs neighbours records them as it walks (the visitors' kRecord; one thread a particle then
// takes its terms from the list) into a list of up to kListK per particle, as 16-bit offsets in the
// sorted order; later passes read the list. A particle with more neighbours than kListK, or one
// farther than an offset reaches, walks the grid again in every pass: slower, never wrong, nothing
// overflows. Each neighbour kernel gives a particle either a group of G threads (cuda_group.cuh)
// that split its neighbours and sum with warp shuffles, the list row-major (idx[i * K + k], a
// group's lanes read neighbouring entries), or one thread that walks them in order and keeps
// LaneSum's partition in shared memory (cuda_thread.cuh), the list column-major (idx[k * cap + i],
// neighbouring threads read neighbouring entries). Both give the CPU's sums to the bit; the backend
// picks one for all the 3D passes of a scene (thread_3d_).
//
// Kernels run over the capacity and read the live count from device memory.

#include <utility>

#include "../core/pbf.h"
#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"
#include "cuda_group.cuh"
#include "cuda_thread.cuh"

namespace swsph {

namespace {

constexpr int G = kSumLanes;

// The group's walk over the 27 cells around p0_i: own(j, rank) on lane rank mod G for the
// neighbours j != i with |p0_i - p0_j| < R, ranked in the CPU list's order. Returns their count.
template <class Own>
__device__ __forceinline__ int walk_cells_3d(const GridView3D& grid, const Vec3* pos, float R,
                                              int i, const cuda::GroupIndex& t, Own&& own) {
  const Vec3 p = pos[i];
  const float R2 = R * R;
  return cuda::walk_ranked<G>(
      t,
      [&](cuda::GroupRanker<G>& rank) {
        auto test = [&](int j) { return j != i && length2(p - pos[j]) < R2; };
        // every cell of the 27: skipping the far ones (for_each_cell_within, each lane testing
        // each cell) made the paper scenes up to 1.6% slower (docs/cuda.md)
        cuda::group_cell_ranges<G>(t, grid, neighbor_block(grid.g, p),
                                   [&](int s, int e) { rank.add(s, e, test); });
        rank.flush(test);
      },
      own);
}

}  // namespace

namespace cuda {
// What the neighbour visitors of a pass need (the step's grid over p0 and its list;
// CudaBackend::pbf_list_args). The list keeps each neighbour j of particle i as the offset j - i
// in 16 bits (NeighborOffset: half the bytes of an index); a particle with a neighbour farther
// than that in the sorted order gets the count of a full list (list_count) and walks the grid
// again in every pass, as one with more than K neighbours does.
struct PbfListArgs {
  GridView3D grid;
  const Vec3* p0;
  float R;
  int* cnt;
  NeighborOffset* idx;
  int K;
  int reach;  // the largest |j - i| kept (kNeighborOffsetReach; less under a test hook)
  __device__ bool fits(int i, int j) const { return j - i >= -reach && j - i <= reach; }
};
}  // namespace cuda

namespace {
using cuda::PbfListArgs;
// The count a recording pass stores: the true one, or past K where an offset did not fit.
__device__ __forceinline__ int list_count(int n, bool far, int K) {
  return far && n <= K ? K + 1 : n;
}

// A group per particle. The first neighbour pass of a step (kRecord) walks the cells and
// records the neighbours: the lane that owns rank k writes slot k of particle i's row (up to K,
// row-major idx[i * K + k]); the count is always the true one. Later passes read entries lane,
// lane + G, ... of the row; a particle with more than K neighbours walks the cells again (the
// same ranks): slower, never wrong.
template <bool kRecord>
struct GroupNeighbors3D {
  PbfListArgs a;
  cuda::GroupIndex t;
  template <class F>
  __device__ void operator()(int i, F&& f) const {
    if (kRecord) {
      bool far = false;
      const int n = walk_cells_3d(a.grid, a.p0, a.R, i, t, [&](int j, int k) {
        if (k < a.K) {
          far |= !a.fits(i, j);
          a.idx[size_t(i) * a.K + k] = NeighborOffset(j - i);
        }
        f(j);
      });
      far = __any_sync(t.mask, far);
      if (t.lane == 0) a.cnt[i] = list_count(n, far, a.K);
      return;
    }
    const int n = a.cnt[i];
    if (n > a.K) {
      walk_cells_3d(a.grid, a.p0, a.R, i, t, [&](int j, int) { f(j); });
      return;
    }
    const NeighborOffset* row = a.idx + size_t(i) * a.K;
    for (int k = t.lane; k < n; k += G) f(i + row[k]);
  }
};

// One thread per particle: the CPU's walk (pbf_list_walk over p0), recording the neighbours
// column-major (idx[k * cap + i]) when kRecord, else reading them back. The recording pass walks
// first and evaluates the terms afterwards from the list it has just written, as a later pass
// does (a particle whose list does not hold its neighbours walks again): a term inside the walk
// ran wherever any thread of the warp hit, and a candidate hits about one time in five
// (docs/cuda.md, "The recording pass's terms from its list").
template <bool kRecord>
struct ThreadNeighbors3D {
  PbfListArgs a;
  int cap;  // the column length
  template <class F>
  __device__ void operator()(int i, F&& f) const {
    int n;
    if (kRecord) {
      bool far = false;
      n = pbf_list_walk(a.grid, a.p0, i, a.R, [&](int j, int k) {
        if (k < a.K) {
          far |= !a.fits(i, j);
          a.idx[size_t(k) * cap + i] = NeighborOffset(j - i);
        }
      });
      n = list_count(n, far, a.K);
      a.cnt[i] = n;
    } else {
      n = a.cnt[i];
    }
    if (n > a.K) {
      pbf_list_walk(a.grid, a.p0, i, a.R, [&](int j, int) { f(j); });
      return;
    }
#pragma unroll 4  // the loads of four neighbours issued together: 0.4% at scale_4m (H100)
    for (int k = 0; k < n; ++k) f(i + a.idx[size_t(k) * cap + i]);
  }
};

__device__ __forceinline__ int live3(const DeviceCounters* kc) { return kc->live.n3; }

__global__ void k_pbf_predict(const SimConst* __restrict__ cp, Fluid3D f,
                              const DeviceCounters* __restrict__ kc, BodyShare* bodies_out) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  const Vec3 a = pbf_external_accel(c);
  const Vec3 x = f.x[i];
  const Vec3 v = f.v[i] + c.params.dt * a;
  f.v[i] = v;
  const cuda::ImpactAtomics hits{*c.bodies, c.mass_3d, c.params.dt, bodies_out};
  f.p[i] = pbf_collide(c, x + c.params.dt * v, x, nullptr, 0.0f, hits);
}

// Cell keys of the live particles' predicted positions; free slots get key nc (sorted last).
// The ranges of the cells the last build filled are cleared here (O(particles), not O(cells)).
__global__ void k_keys_3d(const SimConst* __restrict__ cp, const Vec3* __restrict__ p, int cap,
                          const DeviceCounters* __restrict__ kc, unsigned* keys, int* idx,
                          const unsigned* __restrict__ old_cell, int* cs, int* ce, int nc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= cap) return;
  keys[i] = i < live3(kc) ? unsigned(cp->grid3d.bucket_of(p[i])) : unsigned(nc);
  idx[i] = i;
  if (i < kc->n3_built) {
    const unsigned c = old_cell[i];
    cs[c] = 0;
    ce[c] = 0;
  }
}

// The 3D state moves to the cell order (the scratch fields are recomputed before they are read).
__global__ void k_gather_3d(Fluid3D s, Fluid3D d, Vec3* p0, const int* __restrict__ order,
                            const unsigned* __restrict__ keys, DeviceCounters* kc, int* cs,
                            int* ce, unsigned* cell) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = live3(kc);
  if (k == 0) kc->n3_built = n;  // read only by the next k_keys_3d
  if (k >= s.capacity || k >= n) return;
  const int o = order[k];
  copy_state_3d(d, k, s, o);
  p0[k] = s.p[o];
  cell[k] = keys[k];
  // keys beyond n hold the free-slot key, which differs from every cell's
  cuda::mark_cell_range(keys, k, s.capacity, cs, ce);
}

// Who works on a particle in a neighbour pass: PassGroup (G threads) or PassThread (one). item()
// is the particle, writer() the thread that stores the results, sum() the summing policy,
// nb<kRecord>(a) the neighbour visitor (recording the list in the step's first pass).
struct PassGroup {
  cuda::GroupIndex t = cuda::group_index<G>();
  __device__ explicit PassGroup(const Fluid3D&) {}
  __device__ int item() const { return t.item; }
  __device__ bool writer() const { return t.lane == 0; }
  __device__ cuda::GroupSum<G> sum() const { return {t.mask}; }
  template <bool kRecord>
  __device__ GroupNeighbors3D<kRecord> nb(const PbfListArgs& a) const {
    return {a, t};
  }
};
struct PassThread {
  int i = blockIdx.x * blockDim.x + threadIdx.x;
  int cap;  // the 3D capacity (the list's column length)
  __device__ explicit PassThread(const Fluid3D& f) : cap(f.capacity) {}
  __device__ int item() const { return i; }
  __device__ bool writer() const { return true; }
  __device__ cuda::SharedLaneSum<G> sum() const { return {}; }
  template <bool kRecord>
  __device__ ThreadNeighbors3D<kRecord> nb(const PbfListArgs& a) const {
    return {a, cap};
  }
};

// Density and lambda; the step's first neighbour pass records the list on the way.
template <bool kRecord, class Pass>
__global__ void SWSPH_PASS_BOUNDS k_pbf_density_lambda(const SimConst* __restrict__ cp, Fluid3D f,
                                                       PbfListArgs la,
                                                       const DeviceCounters* __restrict__ kc,
                                                       Vec3* bgrad) {
  const Pass w(f);
  const int i = w.item();
  if (i >= f.capacity || i >= live3(kc)) return;
  const PbfDensityLambda r =
      pbf_density_lambda(*cp, f.p, i, w.template nb<kRecord>(la), nullptr, w.sum());
  if (!w.writer()) return;
  f.rho[i] = r.rho;
  f.lambda[i] = r.lambda;
  bgrad[i] = r.bgrad;
}

// Correction and collision in one pass: the corrected position goes to the dp buffer (the CPU's
// dp_i then p_i = collide(p_i + dp_i)), and the host swaps the p and dp views afterwards. In the
// step's last iteration (kVelocity) the pass also takes the particle's velocity from it, as
// pbf_finalize's first pass would (pbf_velocity: particle i's own x, p and v only).
template <class Pass, bool kVelocity>
__global__ void SWSPH_PASS_BOUNDS k_pbf_correct(const SimConst* __restrict__ cp, Fluid3D f,
                                                PbfListArgs la,
                                                const DeviceCounters* __restrict__ kc,
                                                const Vec3* __restrict__ bgrad,
                                                BodyShare* bodies_out) {
  const Pass w(f);
  const int i = w.item();
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  const Vec3 dp = pbf_correction(c, f.p, f.lambda, bgrad[i], i, w.template nb<false>(la), nullptr, w.sum());
  const cuda::ImpactAtomics hits{*c.bodies, c.mass_3d, c.params.dt, bodies_out};
  if (!w.writer()) return;
  const Vec3 q = pbf_collide(c, f.p[i] + dp, f.x[i], nullptr, 0.0f, hits);
  f.dp[i] = q;
  if (kVelocity) f.v[i] = pbf_velocity(c, f.x[i], q, f.v[i]);
}

__global__ void k_pbf_velocity(const SimConst* __restrict__ cp, Fluid3D f,
                               const DeviceCounters* __restrict__ kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.capacity || i >= live3(kc)) return;
  f.v[i] = pbf_velocity(*cp, f.x[i], f.p[i], f.v[i]);
}

template <bool kRecord, class Pass>
__global__ void SWSPH_PASS_BOUNDS k_pbf_vort_xsph(const SimConst* __restrict__ cp, Fluid3D f,
                                                  PbfListArgs la,
                                                  const DeviceCounters* __restrict__ kc) {
  const Pass w(f);
  const int i = w.item();
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  const PbfVortXsph r =
      pbf_vorticity_xsph(c, f.p, f.v, i, w.template nb<kRecord>(la), nullptr, w.sum());
  if (!w.writer()) return;
  store_vorticity_xsph(c, f, i, r);
}

template <class Pass>
__global__ void SWSPH_PASS_BOUNDS k_pbf_apply(const SimConst* __restrict__ cp, Fluid3D f,
                                              PbfListArgs la,
                                              const DeviceCounters* __restrict__ kc) {
  const Pass w(f);
  const int i = w.item();
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  Vec3 d = f.dp[i];
  if (c.params.vorticity_eps > 0.0f)  // uniform: the whole group walks or none
    d += c.params.dt * pbf_vorticity_accel(c, f.p, f.omega, i, w.template nb<false>(la), f.rho,
                                           nullptr, w.sum());
  if (!w.writer()) return;
  f.v[i] += d;
  f.x[i] = f.p[i];
}

// Launches a neighbour pass over the 3D capacity: by_thread with one thread a particle, else
// by_group with a group of G (the same kernel with PassThread or PassGroup).
template <class... P, class... A>
void launch_pass3(bool thread, void (*by_thread)(P...), void (*by_group)(P...), int cap,
                  cudaStream_t stream, A&&... args) {
  if (thread)
    by_thread<<<cuda::blocks_for(cap), cuda::kBlock, 0, stream>>>(std::forward<A>(args)...);
  else
    by_group<<<cuda::blocks_for(long(cap) * G, cuda::kGroupBlock), cuda::kGroupBlock, 0,
               stream>>>(std::forward<A>(args)...);
}

}  // namespace

void CudaBackend::swap_p_dp(int set) {
  std::swap(f3_[set].p, f3_[set].dp);
  pswap_[set] ^= 1;
}

void CudaBackend::set_buffer_state(int s) {
  cur2_ = s & 1;
  cur3_ = (s >> 1) & 1;
  presorted_ = ((s >> 4) & 1) != 0;
  for (int k = 0; k < 2; ++k)
    if (pswap_[k] != ((s >> (2 + k)) & 1)) swap_p_dp(k);
}

void CudaBackend::pbf_predict() {
  iterations_done_ = 0;
  velocity_done_ = false;
  if (cap3_ == 0) return;
  SWSPH_LAUNCH3(k_pbf_predict, cap3_, c_d_.get(), f3_[cur3_], counters_d_.get(), body_out_d_.get());
}

void CudaBackend::build_grid_3d() {
  if (cap3_ == 0) return;
  const int nc = c_.grid3d.num_buckets();
  const Fluid3D& src = f3_[cur3_];
  SWSPH_LAUNCH(k_keys_3d, cap3_, c_d_.get(), src.p, cap3_, counters_d_.get(), keys3_[0].get(),
               order3_[0].get(), cell3_.get(), cs3_.get(), ce3_.get(), nc);
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cuda::sort_cell_keys(sort3_, cub_temp_.get(), bytes, keys3_[0].get(),
                                  keys3_[1].get(), order3_[0].get(), order3_[1].get(), cap3_,
                                  bits3_, stream_));
  const Fluid3D& dst = f3_[cur3_ ^ 1];
  SWSPH_LAUNCH3(k_gather_3d, cap3_, src, dst, p0_3_.get(), order3_[1].get(), keys3_[1].get(),
                counters_d_.get(), cs3_.get(), ce3_.get(), cell3_.get());
  cur3_ ^= 1;
  list_ready_ = false;  // the next neighbour pass records the list of this grid
}

cuda::PbfListArgs CudaBackend::pbf_list_args() const {
  return {grid3d_view(), p0_3_.get(), c_.support_3d, nbr_cnt_.get(), nbr_idx_.get(), kListK,
          list_reach_};
}

void CudaBackend::pbf_iterate() {
  if (cap3_ == 0) return;
  const PbfListArgs la = pbf_list_args();
  // the first neighbour pass of the step records the list
  if (!list_ready_)
    launch_pass3(thread_3d_, k_pbf_density_lambda<true, PassThread>,
                 k_pbf_density_lambda<true, PassGroup>, cap3_, stream_, c_d_.get(), f3_[cur3_],
                 la, counters_d_.get(), bgrad3_.get());
  else
    launch_pass3(thread_3d_, k_pbf_density_lambda<false, PassThread>,
                 k_pbf_density_lambda<false, PassGroup>, cap3_, stream_, c_d_.get(), f3_[cur3_],
                 la, counters_d_.get(), bgrad3_.get());
  check_launch("launch of k_pbf_density_lambda");
  list_ready_ = true;
  velocity_done_ = ++iterations_done_ == c_.params.pbf_iterations;
  launch_pass3(thread_3d_,
               velocity_done_ ? k_pbf_correct<PassThread, true> : k_pbf_correct<PassThread, false>,
               velocity_done_ ? k_pbf_correct<PassGroup, true> : k_pbf_correct<PassGroup, false>,
               cap3_, stream_, c_d_.get(), f3_[cur3_], la, counters_d_.get(), bgrad3_.get(),
               body_out_d_.get());
  check_launch("launch of k_pbf_correct");
  swap_p_dp(cur3_);
}

void CudaBackend::pbf_finalize() {
  if (cap3_ == 0) return;
  const PbfListArgs la = pbf_list_args();
  if (!velocity_done_)
    SWSPH_LAUNCH3(k_pbf_velocity, cap3_, c_d_.get(), f3_[cur3_], counters_d_.get());
  velocity_done_ = false;
  if (!list_ready_)
    launch_pass3(thread_3d_, k_pbf_vort_xsph<true, PassThread>, k_pbf_vort_xsph<true, PassGroup>,
                 cap3_, stream_, c_d_.get(), f3_[cur3_], la, counters_d_.get());
  else
    launch_pass3(thread_3d_, k_pbf_vort_xsph<false, PassThread>,
                 k_pbf_vort_xsph<false, PassGroup>, cap3_, stream_, c_d_.get(), f3_[cur3_], la,
                 counters_d_.get());
  check_launch("launch of k_pbf_vort_xsph");
  list_ready_ = true;
  launch_pass3(thread_3d_, k_pbf_apply<PassThread>, k_pbf_apply<PassGroup>, cap3_, stream_,
               c_d_.get(), f3_[cur3_], la, counters_d_.get());
  check_launch("launch of k_pbf_apply");
}

}  // namespace swsph
