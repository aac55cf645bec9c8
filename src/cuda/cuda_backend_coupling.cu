// CUDA coupling stages (docs/paper.md §3, §4, §5): spawning (eq. 6-13), deletion with momentum transfer
// (eq. 14) and ghost particles (eq. 15), over the shared functions of src/core/coupling.h.
// Counts stay on the device: spawns are appended by an exclusive scan in 2D-particle order (the
// CPU's order), deletion is a stable compaction by a scan of the keep flags into the other 3D
// buffer set; the eq. 14 shares are summed in fixed point (coupling.h: DeletionGain), which
// atomics in any order add to the CPU's bits, so the stage is exact and reproducible.
#include <cub/device/device_scan.cuh>

#include <algorithm>

#include "../core/coupling.h"
#include "../core/splitting.h"
#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"
#include "cuda_group.cuh"
#include "cuda_spawn.cuh"

namespace swsph {

namespace {

// ---- spawning ----

// A group of G threads per 2D particle (G = kSumLanes; 1, one thread per particle, where the 2D
// passes take one: thread_2d_): cuda_spawn.cuh.
template <int G>
__global__ void k_spawn_candidates(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                                   cuda::SpawnCandidates out) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  const int i = t.item;
  if (i >= f.n) return;  // whole groups leave together
  if (i < step_count(f))
    cuda::find_spawn_candidate<G>(t, *cp, g, f, i, out);
  else
    cuda::spawn_slot_zero(t, f, i, out);
}

// Appends the accepted spawns at [n3, n3 + accepted) (bookkeeping.h); the last block commits
// the counts once every thread has read them (cuda::last_block).
__global__ void k_spawn_append(const SimConst* __restrict__ cp, Fluid2D f,
                               const int* __restrict__ flag, const int* __restrict__ slot,
                               const Vec3* __restrict__ sx, const Vec3* __restrict__ sv, Fluid3D d,
                               DeviceCounters* kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = f.n;
  const int wanted = slot[n - 1] + flag[n - 1];
  if (i < n && flag[i]) {
    const LiveCounters k = kc->live;
    const int s = slot[i];
    if (spawn_slot_accepted(s, spawns_accepted(k, wanted, d.capacity))) {
      init_particle_3d(d, spawn_index(k, s), sx[i], sv[i], spawn_id(k, s));
      if (conserves_mass(*cp)) f.m[i] -= cp->mass_3d;
    }
  }
  if (cuda::last_block(&kc->ticket) && threadIdx.x == 0)
    commit_spawns(kc->live, wanted, spawns_accepted(kc->live, wanted, d.capacity));
}

// ---- particle splitting (splitting.h) ----

__global__ void k_split_flags(const SimConst* __restrict__ cp, Fluid2D f, GridView2D g,
                              GridView2D gb, Boundary2D b, int* flag) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.n) return;
  flag[i] = i < step_count(f) && split_candidate_2d(*cp, f, g, gb, b, i) ? 1 : 0;
}

// The accepted splits' second halves at [n2, n2 + accepted) (bookkeeping.h); each thread writes
// its own particle and its slot, and reads only the surface points and supports, which no split
// writes. The last block commits the counts (cuda::last_block).
__global__ void k_split_append(Fluid2D f, GridView2D g, GridView2D gb, Boundary2D b,
                               const int* __restrict__ flag, const int* __restrict__ slot,
                               DeviceCounters* kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = f.n;
  const int wanted = slot[n - 1] + flag[n - 1];
  if (i < n && flag[i]) {
    const LiveCounters k = kc->live;
    const int s = slot[i];
    if (spawn_slot_accepted(s, splits_accepted(k, wanted, n)))
      ::swsph::split_2d(f, i, split_index(k, s), split_direction_2d(f, g, gb, b, i),
                        split_id(k, s));
  }
  if (cuda::last_block(&kc->ticket) && threadIdx.x == 0)
    commit_splits(kc->live, wanted, splits_accepted(kc->live, wanted, n));
}

// ---- deletion ----
//
// Each deleted 3D particle adds its eq. 14 shares to its 2D neighbours' gains by 64-bit integer
// atomics (for_each_deletion_gain: the CPU's walk from x_k, the CPU's pair test and shares); the
// integers sum exactly, so any order gives the CPU's sums. k_absorb then applies each 2D
// particle's gain and clears it for the next step.

// Each slot's pair of flags, counted by one exclusive scan: kept in the low 32 bits, wants to
// land (dry ground, coupling.h) in the high 32.
constexpr int kLandShift = 32;
__device__ inline unsigned long long stay_land_flags(bool kept, bool lands) {
  return (kept ? 1ull : 0ull) | ((lands ? 1ull : 0ull) << kLandShift);
}
__device__ inline int kept_part(unsigned long long v) { return int(v & 0xffffffffull); }
__device__ inline int land_part(unsigned long long v) { return int(v >> kLandShift); }

__device__ __forceinline__ void atomic_add_gain(DeletionGain* g, const DeletionGain& d) {
  // (two's complement: unsigned adds give the signed sums)
  auto add = [](long long* a, long long v) {
    if (v != 0)
      atomicAdd(reinterpret_cast<unsigned long long*>(a), static_cast<unsigned long long>(v));
  };
  add(&g->px, d.px);
  add(&g->pz, d.pz);
  add(&g->m, d.m);
}

// A group of G threads per 3D particle (G = kSumLanes; 1 where the 3D passes take one thread a
// particle: thread_3d_, which walks as the CPU does, stopping early): the lanes split the walk
// of the 2D neighbours, merge their tallies by shuffles (exact in any order: DeletionTally), and
// a deleted particle's lanes add their neighbours' gains.
template <int G>
__global__ void k_delete_flags(const SimConst* __restrict__ cp, GridView2D g,
                               const Vec3* __restrict__ s, Fluid3D f, DeviceCounters* kc,
                               unsigned long long* flags, int* nnb, DeletionGain* gain) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const int k = t.item;
  if (k == 0 && t.lane == 0) kc->n2_landing = kc->live.n2;  // (after this step's splits)
  if (k >= f.capacity) return;  // whole groups leave together
  const SimConst& c = *cp;
  int nn = 0;
  if (k < kc->live.n3) {
    const GridView2D gl = g;
    const Vec3 x = f.x[k], v = f.v[k];
    const Vec2 p{x.x, x.z};
    if (G == 1) {
      nn = deletion_neighbours(c, gl, s, x, v);
    } else {
      const float lift = deletion_lift(c, v);
      DeletionTally tally{0, true};
      cuda::group_for_each_neighbor<G>(t, gl, s, p, c.delete_radius, [&](int j, Vec2) {
        tally_neighbour(tally, x.y, s[j].y, lift);
      });
#pragma unroll
      for (int off = G / 2; off > 0; off /= 2) {
        const DeletionTally o{__shfl_xor_sync(t.mask, tally.n, off),
                              __shfl_xor_sync(t.mask, int(tally.below_all), off) != 0};
        tally = merge_tallies(tally, o);
      }
      nn = deletion_from(c, x, v, tally);
    }
    if (nn > 0)  // deleted
      cuda::group_for_each_neighbor<G>(t, gl, s, p, c.delete_radius, [&](int j, Vec2 d) {
        atomic_add_gain(&gain[j], deletion_gain(c, nn, v, d));
      });
  }
  if (t.lane != 0) return;
  flags[k] = stay_land_flags(k < kc->live.n3 && nn == 0, nn == kLands);
  nnb[k] = nn;
}

// Stable compaction of the particles that stay (kept, or their landing refused) into the other
// buffer set, the landings that fit written as 2D particles after this step's (f2), and the new
// counts (bookkeeping.h). Only the last thread writes the counts; the others read where the
// landings append, n2_landing, which stays.
__global__ void k_delete_compact(const SimConst* __restrict__ cp, Fluid3D s, Fluid3D d, Fluid2D f2,
                                 const unsigned long long* __restrict__ flags,
                                 const unsigned long long* __restrict__ before,
                                 const int* __restrict__ nnb, DeviceCounters* kc) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int cap = s.capacity;
  if (k >= cap) return;
  const unsigned long long total = before[cap - 1] + flags[cap - 1];
  const int n2 = kc->n2_landing;
  const int wanted = land_part(total);
  const int accepted = landings_accepted(n2, wanted, f2.n);
  const int kb = kept_part(before[k]), lb = land_part(before[k]);
  if (k == cap - 1)
    commit_deletion(kc->live, stay_slot(kept_part(total), wanted, accepted), wanted, accepted);
  const int nn = nnb[k];
  if (nn == kLands && lb < accepted)
    land_2d(*cp, f2, n2 + lb, s.x[k], s.v[k], s.id[k]);
  else if (kept_part(flags[k]) || nn == kLands)
    copy_state_3d(d, stay_slot(kb, lb, accepted), s, k);
}

// Eq. 14 with each 2D particle's gain, which it clears (the gains start every step at zero).
__global__ void k_absorb(const SimConst* __restrict__ cp, Fluid2D f, DeletionGain* gain) {
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= step_count(f)) return;  // not the particles landed this step
  const DeletionGain g = gain[j];
  if (g.px == 0 && g.pz == 0 && g.m == 0) return;
  gain[j] = DeletionGain{0, 0, 0};
  float m = f.m[j];
  Vec2 u = f.u[j];
  absorb_gain(*cp, m, u, g);
  f.m[j] = m;
  f.u[j] = u;
}

// ---- ghosts ----

__global__ void k_ghost_count(const SimConst* __restrict__ cp, Fluid2D f, int* cnt) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.n) return;
  cnt[i] = i < step_count(f) ? ghost_count(*cp, f.s[i], f.s_prev[i]) : 0;
}

__global__ void k_ghost_write(const SimConst* __restrict__ cp, Fluid2D f,
                              const int* __restrict__ cnt, const int* __restrict__ off, Vec3* gx,
                              int cap, DeviceCounters* kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = f.n;
  if (i >= n) return;
  const int c = cnt[i];
  const long o = off[i];
  if (i == n - 1) commit_ghosts(kc->live, o + c, cap);
  if (c == 0) return;
  const Vec3 s = f.s[i], sp = f.s_prev[i];
  for (int m = 0; m < c && o + m < cap; ++m) gx[o + m] = ghost_position(*cp, s, sp, m + 1);
}

}  // namespace

namespace {
// Emitters (sources.h): the particles that fit are written after the live ones.
__global__ void k_emit_append(const Vec3* __restrict__ x, const Vec3* __restrict__ v, int wanted,
                              int capacity, Fluid3D f3, const DeviceCounters* __restrict__ kc) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const LiveCounters live = kc->live;
  if (k >= spawns_accepted(live, wanted, capacity)) return;
  init_particle_3d(f3, spawn_index(live, k), x[k], v[k], spawn_id(live, k));
}
__global__ void k_emit_commit(int wanted, int capacity, DeviceCounters* kc) {
  commit_emissions(kc->live, wanted, spawns_accepted(kc->live, wanted, capacity));
}
}  // namespace

void CudaBackend::emit_3d(const std::vector<Vec3>& x, const std::vector<Vec3>& v) {
  const int wanted = int(x.size());
  if (wanted == 0) return;
  if (emit_x_.size() < x.size()) {
    SWSPH_CUDA(cudaStreamSynchronize(stream_));  // the old buffers may still be read
    emit_x_.allocate(x.size());
    emit_v_.allocate(x.size());
  }
  // from pageable memory: the copies have taken x and v when they return
  SWSPH_CUDA(cudaMemcpyAsync(emit_x_.get(), x.data(), x.size() * sizeof(Vec3),
                             cudaMemcpyHostToDevice, stream_));
  SWSPH_CUDA(cudaMemcpyAsync(emit_v_.get(), v.data(), v.size() * sizeof(Vec3),
                             cudaMemcpyHostToDevice, stream_));
  SWSPH_LAUNCH(k_emit_append, wanted, emit_x_.get(), emit_v_.get(), wanted, cap3_, f3_[cur3_],
               counters_d_.get());
  k_emit_commit<<<1, 1, 0, stream_>>>(wanted, cap3_, counters_d_.get());
  check_launch("launch of k_emit_commit");
}

void CudaBackend::spawn_3d() {
  if (cap2_ == 0 || cap3_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  // (found by this step's force pass where it could: forces_2d)
  if (!spawns_found_) {
    if (thread_2d_)
      SWSPH_LAUNCH2(stream_, k_spawn_candidates<1>, cap2_, c_d_.get(), grid2d_view(), f,
                    spawn_out());
    else
      SWSPH_LAUNCH_GROUP(k_spawn_candidates<kSumLanes>, cap2_, c_d_.get(), grid2d_view(), f,
                         spawn_out());
  }
  spawns_found_ = false;
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, spawn_flag_.get(),
                                           spawn_slot_.get(), cap2_, stream_));
  SWSPH_LAUNCH2(stream_, k_spawn_append, cap2_, c_d_.get(), f, spawn_flag_.get(),
                spawn_slot_.get(), spawn_x_.get(), spawn_v_.get(), f3_[cur3_], counters_d_.get());
}

void CudaBackend::split_2d() {
  if (cap2_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH2(stream_, k_split_flags, cap2_, c_d_.get(), f, grid2d_view(),
                boundary_grid_view(), boundary_view(), spawn_flag_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, spawn_flag_.get(),
                                           spawn_slot_.get(), cap2_, stream_));
  SWSPH_LAUNCH2(stream_, k_split_append, cap2_, f, grid2d_view(), boundary_grid_view(),
                boundary_view(), spawn_flag_.get(), spawn_slot_.get(), counters_d_.get());
}

void CudaBackend::delete_and_couple() {
  if (cap2_ == 0 || cap3_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  const Fluid3D& src = f3_[cur3_];
  if (thread_3d_)
    SWSPH_LAUNCH3(k_delete_flags<1>, cap3_, c_d_.get(), grid2d_view(), f.s, src,
                  counters_d_.get(), keep3_.get(), del_nn_.get(), gain2_.get());
  else
    SWSPH_LAUNCH_GROUP(k_delete_flags<kSumLanes>, cap3_, c_d_.get(), grid2d_view(), f.s, src,
                       counters_d_.get(), keep3_.get(), del_nn_.get(), gain2_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, keep3_.get(),
                                           keep_slot3_.get(), cap3_, stream_));
  SWSPH_LAUNCH(k_delete_compact, cap3_, c_d_.get(), src, f3_[cur3_ ^ 1], f, keep3_.get(),
               keep_slot3_.get(), del_nn_.get(), counters_d_.get());
  SWSPH_LAUNCH2(stream_, k_absorb, cap2_, c_d_.get(), f, gain2_.get());
  cur3_ ^= 1;
}

void CudaBackend::ghosts() {
  if (cap2_ == 0) return;
  // On the side branch from the stage step_sequence.h names (graph mode), where that stage ran
  // in this step; else (a caller running stages one by one) in order on the main stream.
  const bool side = side_on_ && side_ready_[kSideGhosts];
  if (side) fork_side(ev_side_[kSideGhosts]);
  const cudaStream_t st = work_stream(side);
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH2(st, k_ghost_count, cap2_, c_d_.get(), f, ghost_count_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(side ? cub_temp_side_.get() : cub_temp_.get(), bytes,
                                           ghost_count_.get(), ghost_offset_.get(), cap2_, st));
  SWSPH_LAUNCH2(st, k_ghost_write, cap2_, c_d_.get(), f, ghost_count_.get(), ghost_offset_.get(),
                ghost_x_.get(), capg_, counters_d_.get());
}

}  // namespace swsph
