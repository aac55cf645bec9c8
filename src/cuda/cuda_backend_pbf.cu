// CUDA PBF stages (docs/paper.md §2) over the shared functions of src/core/pbf.h.
//
// Neighbours: the CPU builds a CSR list from the predicted positions at the grid build. The GPU
// walks the sorted grid over a copy p0 of those same positions, which gives exactly the CPU
// list's candidates in its order (cells in z, y, x order, ascending index within a cell,
// |p0_i - p0_j| < R); every pbf.h function re-tests the distance on the current p. The first
// pass of a step that needs neighbours records them while it walks (RecordingNeighbors) into a
// row-major list of up to kListK per particle; later passes read the list (ListNeighbors). A
// particle with more neighbours than kListK walks the grid again in every pass: slower, never
// wrong, nothing overflows. Each neighbour kernel gives a particle a group of G threads
// (cuda_group.cuh) that split its neighbours and sum with warp shuffles.
//
// Kernels run over the capacity and read the live count from device memory.
#include <cub/device/device_radix_sort.cuh>

#include <utility>

#include "../core/pbf.h"
#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"
#include "cuda_group.cuh"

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
        auto candidates = [&](int b, int e) {
          rank.range(b, e, [&](int j) { return j != i && length2(p - pos[j]) < R2; });
        };
        cuda::RangeRun run;
        for_each_cell(grid.g, neighbor_block(grid.g, p),
                      [&](int c) { run.add(grid.cell_start[c], grid.cell_end[c], candidates); });
        run.finish(candidates);
      },
      own);
}

// The first neighbour pass of a step walks the cells and records the neighbours: the lane
// that owns rank k writes slot k of particle i's row (up to kListK, row-major idx[i * K + k]);
// the count is always the true one.
struct RecordingNeighbors {
  GridView3D grid;
  const Vec3* pos;  // p0
  float R;
  int* cnt;
  int* idx;
  int K;
  cuda::GroupIndex t;
  template <class F>
  __device__ void operator()(int i, F&& f) const {
    const int n = walk_cells_3d(grid, pos, R, i, t, [&](int j, int k) {
      if (k < K) idx[size_t(i) * K + k] = j;
      f(j);
    });
    if (t.lane == 0) cnt[i] = n;
  }
};

// Later passes: entries lane, lane + G, ... of the recorded row; a particle with more than K
// neighbours walks the cells again (the same ranks): slower, never wrong.
struct ListNeighbors {
  GridView3D grid;
  const Vec3* pos;  // p0
  float R;
  const int* cnt;
  const int* idx;
  int K;
  cuda::GroupIndex t;
  template <class F>
  __device__ void operator()(int i, F&& f) const {
    const int n = cnt[i];
    if (n > K) {
      walk_cells_3d(grid, pos, R, i, t, [&](int j, int) { f(j); });
      return;
    }
    const int* row = idx + size_t(i) * K;
    for (int k = t.lane; k < n; k += G) f(row[k]);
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

// What the neighbour visitors of a pass need (the step's grid over p0 and its list).
struct PbfListArgs {
  GridView3D grid;
  const Vec3* p0;
  float R;
  int* cnt;
  int* idx;
  int K;
};
__device__ __forceinline__ ListNeighbors list_nb(const PbfListArgs& a, const cuda::GroupIndex& t) {
  return {a.grid, a.p0, a.R, a.cnt, a.idx, a.K, t};
}
__device__ __forceinline__ RecordingNeighbors recording_nb(const PbfListArgs& a,
                                                           const cuda::GroupIndex& t) {
  return {a.grid, a.p0, a.R, a.cnt, a.idx, a.K, t};
}

// Density and lambda; the step's first neighbour pass records the list on the way.
template <bool kRecord>
__global__ void k_pbf_density_lambda(const SimConst* __restrict__ cp, Fluid3D f, PbfListArgs la,
                                     const DeviceCounters* __restrict__ kc, Vec3* bgrad) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const int i = t.item;
  if (i >= f.capacity || i >= live3(kc)) return;
  const cuda::GroupSum<G> sum{t.mask};
  PbfDensityLambda r;
  if (kRecord)
    r = pbf_density_lambda(*cp, f.p, i, recording_nb(la, t), nullptr, sum);
  else
    r = pbf_density_lambda(*cp, f.p, i, list_nb(la, t), nullptr, sum);
  if (t.lane != 0) return;
  f.rho[i] = r.rho;
  f.lambda[i] = r.lambda;
  bgrad[i] = r.bgrad;
}

// Correction and collision in one pass: the corrected position goes to the dp buffer (the CPU's
// dp_i then p_i = collide(p_i + dp_i)), and the host swaps the p and dp views afterwards.
__global__ void k_pbf_correct(const SimConst* __restrict__ cp, Fluid3D f, PbfListArgs la,
                              const DeviceCounters* __restrict__ kc,
                              const Vec3* __restrict__ bgrad, BodyShare* bodies_out) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const int i = t.item;
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  const Vec3 dp = pbf_correction(c, f.p, f.lambda, bgrad[i], i, list_nb(la, t), nullptr,
                                 cuda::GroupSum<G>{t.mask});
  const cuda::ImpactAtomics hits{*c.bodies, c.mass_3d, c.params.dt, bodies_out};
  if (t.lane == 0) f.dp[i] = pbf_collide(c, f.p[i] + dp, f.x[i], nullptr, 0.0f, hits);
}

__global__ void k_pbf_velocity(const SimConst* __restrict__ cp, Fluid3D f,
                               const DeviceCounters* __restrict__ kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.capacity || i >= live3(kc)) return;
  f.v[i] = pbf_velocity(*cp, f.x[i], f.p[i], f.v[i]);
}

template <bool kRecord>
__global__ void k_pbf_vort_xsph(const SimConst* __restrict__ cp, Fluid3D f, PbfListArgs la,
                                const DeviceCounters* __restrict__ kc) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const int i = t.item;
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  const cuda::GroupSum<G> sum{t.mask};
  PbfVortXsph r;
  if (kRecord)
    r = pbf_vorticity_xsph(c, f.p, f.v, i, recording_nb(la, t), nullptr, sum);
  else
    r = pbf_vorticity_xsph(c, f.p, f.v, i, list_nb(la, t), nullptr, sum);
  if (t.lane != 0) return;
  f.omega[i] = r.omega;
  f.dp[i] = c.params.xsph_c * r.xsph;  // dv, as on the CPU
}

__global__ void k_pbf_apply(const SimConst* __restrict__ cp, Fluid3D f, PbfListArgs la,
                            const DeviceCounters* __restrict__ kc) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const int i = t.item;
  if (i >= f.capacity || i >= live3(kc)) return;
  const SimConst& c = *cp;
  Vec3 d = f.dp[i];
  if (c.params.vorticity_eps > 0.0f)  // uniform: the whole group walks or none
    d += c.params.dt * pbf_vorticity_accel(c, f.p, f.omega, i, list_nb(la, t), nullptr, nullptr,
                                    cuda::GroupSum<G>{t.mask});
  if (t.lane != 0) return;
  f.v[i] += d;
  f.x[i] = f.p[i];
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
  SWSPH_CUDA(cub::DeviceRadixSort::SortPairs(cub_temp_.get(), bytes, keys3_[0].get(),
                                             keys3_[1].get(), order3_[0].get(), order3_[1].get(),
                                             cap3_, 0, bits3_, stream_));
  const Fluid3D& dst = f3_[cur3_ ^ 1];
  SWSPH_LAUNCH3(k_gather_3d, cap3_, src, dst, p0_3_.get(), order3_[1].get(), keys3_[1].get(),
                counters_d_.get(), cs3_.get(), ce3_.get(), cell3_.get());
  cur3_ ^= 1;
  list_ready_ = false;  // the next neighbour pass records the list of this grid
}

void CudaBackend::pbf_iterate() {
  if (cap3_ == 0) return;
  const PbfListArgs la{grid3d_view(), p0_3_.get(), c_.support_3d, nbr_cnt_.get(), nbr_idx_.get(), kListK};
  // the first neighbour pass of the step records the list
  if (!list_ready_)
    SWSPH_LAUNCH_GROUP(k_pbf_density_lambda<true>, cap3_, c_d_.get(), f3_[cur3_], la,
                       counters_d_.get(), bgrad3_.get());
  else
    SWSPH_LAUNCH_GROUP(k_pbf_density_lambda<false>, cap3_, c_d_.get(), f3_[cur3_], la,
                       counters_d_.get(), bgrad3_.get());
  list_ready_ = true;
  SWSPH_LAUNCH_GROUP(k_pbf_correct, cap3_, c_d_.get(), f3_[cur3_], la, counters_d_.get(),
                     bgrad3_.get(), body_out_d_.get());
  swap_p_dp(cur3_);
}

void CudaBackend::pbf_finalize() {
  if (cap3_ == 0) return;
  const PbfListArgs la{grid3d_view(), p0_3_.get(), c_.support_3d, nbr_cnt_.get(), nbr_idx_.get(), kListK};
  SWSPH_LAUNCH3(k_pbf_velocity, cap3_, c_d_.get(), f3_[cur3_], counters_d_.get());
  if (!list_ready_)
    SWSPH_LAUNCH_GROUP(k_pbf_vort_xsph<true>, cap3_, c_d_.get(), f3_[cur3_], la,
                       counters_d_.get());
  else
    SWSPH_LAUNCH_GROUP(k_pbf_vort_xsph<false>, cap3_, c_d_.get(), f3_[cur3_], la,
                       counters_d_.get());
  list_ready_ = true;
  SWSPH_LAUNCH_GROUP(k_pbf_apply, cap3_, c_d_.get(), f3_[cur3_], la, counters_d_.get());
}

}  // namespace swsph
