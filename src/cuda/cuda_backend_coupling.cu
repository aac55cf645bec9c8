// CUDA coupling stages (SPEC 3, 4, 5): spawning (eq. 6-13), deletion with momentum transfer
// (eq. 14) and ghost particles (eq. 15), over the shared functions of src/core/coupling.h.
// Counts stay on the device: spawns are appended by an exclusive scan in 2D-particle order (the
// CPU's order), deletion is a stable compaction by a scan of the keep flags into the other 3D
// buffer set; the eq. 14 shares are gathered with atomics (their sum order differs from the CPU's
// serial gather, within float rounding).
#include <cub/device/device_scan.cuh>

#include "../core/coupling.h"
#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"

namespace swsph {

#define SWSPH_LAUNCH(kernel, n, ...)                                                       \
  do {                                                                                     \
    kernel<<<cuda::blocks_for(n), cuda::kBlock, 0, stream_>>>(__VA_ARGS__);                \
    check_launch("launch of " #kernel);                                                    \
  } while (0)

namespace {

// ---- spawning ----

__global__ void k_spawn_candidates(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                                   int* flag, Vec3* sx, Vec3* sv) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const Fluid2D f = fv;
  if (i >= f.n) return;
  const GridView2D gl = g;
  SpawnCandidate sc;
  const bool yes = spawn_candidate(*cp, gl, f, i, &sc);
  flag[i] = yes ? 1 : 0;
  if (yes) {
    sx[i] = sc.x;
    sv[i] = sc.v;
  }
}

// Appends the accepted spawns at [n3, n3 + accepted); the count itself is committed by the
// next kernel (every thread here reads n3).
__global__ void k_spawn_append(const SimConst* __restrict__ cp, Fluid2D f,
                               const int* __restrict__ flag, const int* __restrict__ slot,
                               const Vec3* __restrict__ sx, const Vec3* __restrict__ sv, Fluid3D d,
                               DeviceCounters* kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = f.n;
  if (i >= n) return;
  const int wanted = slot[n - 1] + flag[n - 1];
  const int base = kc->n3;
  const int room = d.capacity - base;
  const int accepted = wanted < room ? wanted : room;
  if (i == n - 1) {
    kc->spawn_new = accepted;
    kc->spawned += (unsigned long long)accepted;
    kc->refused_spawns += (unsigned long long)(wanted - accepted);
  }
  if (!flag[i]) return;
  const int s = slot[i];
  if (s >= accepted) return;
  const int k = base + s;
  const Vec3 x = sx[i];
  d.x[k] = x;
  d.p[k] = x;
  d.v[k] = sv[i];
  d.dp[k] = Vec3{0, 0, 0};
  d.omega[k] = Vec3{0, 0, 0};
  d.lambda[k] = 0.0f;
  d.rho[k] = 0.0f;
  d.id[k] = kc->next_id3 + s;
  if (cp->conserve_mass) f.m[i] -= cp->mass_3d;
}

__global__ void k_spawn_commit(DeviceCounters* kc) {
  kc->n3 += kc->spawn_new;
  kc->next_id3 += kc->spawn_new;
  kc->spawn_new = 0;
}

// ---- deletion ----

__global__ void k_delete_flags(const SimConst* __restrict__ cp, GridView2D g,
                               const Vec3* __restrict__ s, Fluid3D f,
                               const DeviceCounters* __restrict__ kc, int* keep, Vec2* gain_p,
                               float* gain_m) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= f.capacity) return;
  if (k >= kc->n3) {
    keep[k] = 0;
    return;
  }
  const SimConst& c = *cp;
  const GridView2D gl = g;
  const Vec3 x = f.x[k];
  const int nn = deletion_neighbours(c, gl, s, x);
  keep[k] = nn == 0 ? 1 : 0;
  if (nn == 0) return;
  for_each_deletion_share(c, gl, s, x, f.v[k], nn, [&](int j, Vec2 dp, float dm) {
    atomicAdd(&gain_p[j].x, dp.x);
    atomicAdd(&gain_p[j].z, dp.z);
    if (dm != 0.0f) atomicAdd(&gain_m[j], dm);
  });
}

__global__ void k_absorb(Fluid2D f, Vec2* gain_p, float* gain_m) {
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= f.n) return;
  const Vec2 P = gain_p[j];
  const float M = gain_m[j];
  if (P.x != 0.0f || P.z != 0.0f || M != 0.0f) {
    float m = f.m[j];
    Vec2 u = f.u[j];
    absorb_deletion(m, u, P, M);
    f.m[j] = m;
    f.u[j] = u;
    gain_p[j] = Vec2{0.0f, 0.0f};  // zero again for the next step
    gain_m[j] = 0.0f;
  }
}

__global__ void k_delete_compact(Fluid3D s, Fluid3D d, const int* __restrict__ keep,
                                 const int* __restrict__ slot, DeviceCounters* kc) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int cap = s.capacity;
  if (k >= cap) return;
  if (k == cap - 1) {  // no other thread of this kernel reads n3
    const int total = slot[k] + keep[k];
    kc->deleted += (unsigned long long)(kc->n3 - total);
    kc->n3 = total;
  }
  if (!keep[k]) return;
  const int w = slot[k];
  d.x[w] = s.x[k]; d.v[w] = s.v[k]; d.p[w] = s.p[k]; d.dp[w] = s.dp[k];
  d.omega[w] = s.omega[k]; d.lambda[w] = s.lambda[k]; d.rho[w] = s.rho[k]; d.id[w] = s.id[k];
}

// ---- ghosts ----

__global__ void k_ghost_count(const SimConst* __restrict__ cp, Fluid2D f, int* cnt) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.n) return;
  cnt[i] = ghost_count(*cp, f.s[i], f.s_prev[i]);
}

__global__ void k_ghost_write(const SimConst* __restrict__ cp, Fluid2D f,
                              const int* __restrict__ cnt, const int* __restrict__ off, Vec3* gx,
                              int cap, DeviceCounters* kc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = f.n;
  if (i >= n) return;
  const int c = cnt[i];
  const long o = off[i];
  if (i == n - 1) {
    const long total = o + c;
    const long written = total < cap ? total : cap;
    kc->n_ghosts = int(written);
    kc->ghosts_dropped += (unsigned long long)(total - written);
  }
  if (c == 0) return;
  const Vec3 s = f.s[i], sp = f.s_prev[i];
  for (int m = 0; m < c && o + m < cap; ++m) gx[o + m] = ghost_position(*cp, s, sp, m + 1);
}

}  // namespace

void CudaBackend::spawn_3d() {
  if (n2_ == 0 || cap3_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH(k_spawn_candidates, n2_, c_d_.get(), grid2d_view(), f, spawn_flag_.get(),
               spawn_x_.get(), spawn_v_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, spawn_flag_.get(),
                                           spawn_slot_.get(), n2_, stream_));
  SWSPH_LAUNCH(k_spawn_append, n2_, c_d_.get(), f, spawn_flag_.get(), spawn_slot_.get(),
               spawn_x_.get(), spawn_v_.get(), f3_[cur3_], counters_d_.get());
  k_spawn_commit<<<1, 1, 0, stream_>>>(counters_d_.get());
  check_launch("launch of k_spawn_commit");
}

void CudaBackend::delete_and_couple() {
  if (n2_ == 0 || cap3_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH(k_delete_flags, cap3_, c_d_.get(), grid2d_view(), f.s, f3_[cur3_],
               counters_d_.get(), keep3_.get(), gain_p_.get(), gain_m_.get());
  SWSPH_LAUNCH(k_absorb, n2_, f, gain_p_.get(), gain_m_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, keep3_.get(),
                                           keep_slot3_.get(), cap3_, stream_));
  SWSPH_LAUNCH(k_delete_compact, cap3_, f3_[cur3_], f3_[cur3_ ^ 1], keep3_.get(),
               keep_slot3_.get(), counters_d_.get());
  cur3_ ^= 1;
}

void CudaBackend::ghosts() {
  if (n2_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH(k_ghost_count, n2_, c_d_.get(), f, ghost_count_.get());
  size_t bytes = cub_temp_bytes_;
  SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(cub_temp_.get(), bytes, ghost_count_.get(),
                                           ghost_offset_.get(), n2_, stream_));
  SWSPH_LAUNCH(k_ghost_write, n2_, c_d_.get(), f, ghost_count_.get(), ghost_offset_.get(),
               ghost_x_.get(), capg_, counters_d_.get());
}

}  // namespace swsph
