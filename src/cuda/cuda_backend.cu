// CUDA backend: buffers, upload/download, the 2D shallow-water stages, timers and graph replay.
// The 3D stages are in cuda_backend_pbf.cu, the coupling stages in cuda_backend_coupling.cu.
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_scan.cuh>
#include <cub/device/device_segmented_radix_sort.cuh>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "../core/snapshot.h"
#include "../cpu/host_grid.h"
#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"
#include "cuda_group.cuh"
#include "swsph/error.hpp"

namespace swsph {

void cuda_fail(cudaError_t e, const char* call, const char* file, int line) {
  const char* base = std::strrchr(file, '/');
  throw Error(std::string("CUDA error in ") + call + ": " + cudaGetErrorName(e) + " (" +
              cudaGetErrorString(e) + ") at " + (base ? base + 1 : file) + ":" +
              std::to_string(line));
}

void cuda_fail_alloc(cudaError_t e, size_t bytes) {
  cudaGetLastError();
  size_t free_b = 0, total_b = 0;
  cudaMemGetInfo(&free_b, &total_b);
  throw Error(std::string("CUDA error in cudaMalloc of ") + std::to_string(bytes) + " bytes: " +
              cudaGetErrorName(e) + " (" + cudaGetErrorString(e) + "); the device has " +
              std::to_string(free_b >> 20) + " of " + std::to_string(total_b >> 20) +
              " MiB free");
}

void CudaBackend::check_launch(const char* kernel) const {
  const cudaError_t e = cudaGetLastError();
  if (e != cudaSuccess) cuda_fail(e, kernel, "kernel launch", 0);
}

// ---------------------------------------------------------------------------------------------
// kernels of the 2D layer: one thread per particle, each a call of the shared function

namespace {
using cuda::kBlock;

__global__ void k_keys_2d(const SimConst* __restrict__ c, const Vec2* __restrict__ x, int n,
                          unsigned* keys, int* idx, int* cs, int* ce, int nc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < n) {
    keys[i] = unsigned(c->grid2d.cell_of(x[i]));
    idx[i] = i;
  }
  if (i < nc) {
    cs[i] = 0;
    ce[i] = 0;
  }
}

__global__ void k_gather_2d(Fluid2D s, Fluid2D d, const int* __restrict__ order,
                            const unsigned* __restrict__ keys, int n, int* cs, int* ce) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const int o = order[k];
  d.x[k] = s.x[o]; d.u[k] = s.u[o]; d.a[k] = s.a[o]; d.m[k] = s.m[o]; d.rho[k] = s.rho[o];
  d.h[k] = s.h[o]; d.h_prev[k] = s.h_prev[o]; d.s[k] = s.s[o]; d.s_prev[k] = s.s_prev[o];
  d.id[k] = s.id[o];
  cuda::mark_cell_range(keys, k, n, cs, ce);
}

// The neighbour stages: a group of kSumLanes threads per particle (cuda_group.cuh), summing in
// the order of src/core/reduce.h; the group's first thread writes.
constexpr int G = kSumLanes;

__global__ void k_boundary_mass(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                                Boundary2D b) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  if (t.item >= b.n) return;  // whole groups leave together
  const SimConst& c = *cp;
  const Fluid2D f = fv;
  const cuda::GroupNeighbors2D<G> nb{g, f.x, c.R2d, t};
  const float m = boundary_mass(c, nb, f, b.x[t.item], cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) b.m[t.item] = m;
}

__global__ void k_density_2d(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                             GridView2D gb, Boundary2D bv) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  const int i = t.item;
  if (i >= f.n) return;
  const SimConst& c = *cp;
  const Boundary2D b = bv;
  const Vec2 xi = f.x[i];
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.R2d, t}, bnb{gb, b.x, c.R2d, t};
  const float rho = ::swsph::density_2d(c, fnb, f, bnb, b, xi, cuda::GroupSum<G>{t.mask});
  if (t.lane != 0) return;
  f.h_prev[i] = f.h[i];
  f.s_prev[i] = f.s[i];
  const float h = depth_from_density(c, rho);
  f.rho[i] = rho;
  f.h[i] = h;
  f.s[i] = surface_point(c, xi, h);
}

__global__ void k_forces_2d(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                            GridView2D gb, Boundary2D bv) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  if (t.item >= f.n) return;
  const SimConst& c = *cp;
  const Boundary2D b = bv;
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.R2d, t}, bnb{gb, b.x, c.R2d, t};
  const Vec2 a = acceleration_2d(c, fnb, f, bnb, b, t.item, cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) f.a[t.item] = a;
}

__global__ void k_integrate_2d(const SimConst* __restrict__ cp, Fluid2D f) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= f.n) return;
  Vec2 x = f.x[i], u = f.u[i];
  ::swsph::integrate_2d(*cp, x, u, f.a[i], f.h[i]);
  f.x[i] = x;
  f.u[i] = u;
}

bool env_flag_off(const char* name) {
  const char* v = std::getenv(name);
  return v && (std::strcmp(v, "0") == 0 || std::strcmp(v, "off") == 0 ||
               std::strcmp(v, "OFF") == 0 || std::strcmp(v, "false") == 0);
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// construction, buffers

CudaBackend::CudaBackend(const CudaOptions& opt) {
  SWSPH_CUDA(cudaGetDevice(&device_));
  if (opt.stream) {
    stream_ = opt.stream;
  } else {
    SWSPH_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    own_stream_ = true;
  }
  graph_on_ = opt.graph && !env_flag_off("SWSPH_CUDA_GRAPH");
  side_on_ = graph_on_;  // with plain stream launches everything stays in order on one stream
  if (side_on_) SWSPH_CUDA(cudaStreamCreateWithFlags(&side_, cudaStreamNonBlocking));
  SWSPH_CUDA(cudaEventCreateWithFlags(&ev_density_, cudaEventDisableTiming));
  SWSPH_CUDA(cudaEventCreateWithFlags(&ev_fork_, cudaEventDisableTiming));
  SWSPH_CUDA(cudaEventCreateWithFlags(&ev_join_, cudaEventDisableTiming));
}

void CudaBackend::fork_side(cudaEvent_t after) {
  if (!side_on_) return;
  if (!after) {
    SWSPH_CUDA(cudaEventRecord(ev_fork_, stream_));
    after = ev_fork_;
  }
  SWSPH_CUDA(cudaStreamWaitEvent(side_, after, 0));
  side_pending_ = true;
}

void CudaBackend::join_side() const {
  if (!side_pending_) return;
  SWSPH_CUDA(cudaEventRecord(ev_join_, side_));
  SWSPH_CUDA(cudaStreamWaitEvent(stream_, ev_join_, 0));
  side_pending_ = false;
}

CudaBackend::~CudaBackend() {
  // No throwing here: errors while tearing down are ignored.
  if (side_) cudaStreamSynchronize(side_);
  if (stream_) cudaStreamSynchronize(stream_);
  for (GraphEntry& g : graphs_) cudaGraphExecDestroy(g.exec);
  for (cudaEvent_t e : {ev_density_, ev_fork_, ev_join_})
    if (e) cudaEventDestroy(e);
  if (side_) cudaStreamDestroy(side_);
  auto destroy = [](std::vector<TimerPair>& v) {
    for (TimerPair& t : v) {
      cudaEventDestroy(t.begin);
      cudaEventDestroy(t.end);
    }
  };
  destroy(timer_free_);
  destroy(timer_pending_);
  for (int s = 0; s < kNumStages; ++s)
    if (timer_is_open_[s]) {
      cudaEventDestroy(timer_open_[s].begin);
      cudaEventDestroy(timer_open_[s].end);
    }
  if (pinned_) cudaFreeHost(pinned_);
  if (pinned_counters_) cudaFreeHost(pinned_counters_);
  if (own_stream_) cudaStreamDestroy(stream_);
}

std::string CudaBackend::device_name() const {
  cudaDeviceProp p{};
  SWSPH_CUDA(cudaGetDeviceProperties(&p, device_));
  return std::string(p.name) + " (sm_" + std::to_string(p.major) + std::to_string(p.minor) + ", " +
         std::to_string(p.multiProcessorCount) + " SMs, " +
         std::to_string(long(p.totalGlobalMem >> 20)) + " MiB)";
}

void CudaBackend::alloc_fluid2d(int k, size_t n) {
  x2_[k].allocate(n); u2_[k].allocate(n); a2_[k].allocate(n); m2_[k].allocate(n);
  rho2_[k].allocate(n); h2_[k].allocate(n); hprev2_[k].allocate(n); s2_[k].allocate(n);
  sprev2_[k].allocate(n); id2_[k].allocate(n); keys2_[k].allocate(n); order2_[k].allocate(n);
  f2_[k] = Fluid2D{x2_[k].get(),   u2_[k].get(),     a2_[k].get(), m2_[k].get(),
                   rho2_[k].get(), h2_[k].get(),     hprev2_[k].get(), s2_[k].get(),
                   sprev2_[k].get(), id2_[k].get(), int(n)};
}

void CudaBackend::alloc_fluid3d(int k, size_t cap) {
  x3_[k].allocate(cap); v3_[k].allocate(cap); p3_[k].allocate(cap); dp3_[k].allocate(cap);
  omega3_[k].allocate(cap); lambda3_[k].allocate(cap); rho3_[k].allocate(cap);
  id3_[k].allocate(cap); keys3_[k].allocate(cap); order3_[k].allocate(cap);
  f3_[k] = Fluid3D{x3_[k].get(),      v3_[k].get(),   p3_[k].get(),     dp3_[k].get(),
                   lambda3_[k].get(), rho3_[k].get(), omega3_[k].get(), id3_[k].get(),
                   int(cap),          int(cap)};
}

void CudaBackend::upload(const InitialState& s, const SimConst& c) {
  join_side();
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  for (GraphEntry& g : graphs_) SWSPH_CUDA(cudaGraphExecDestroy(g.exec));
  presorted_ = false;
  graphs_.clear();
  graph_nodes_ = 0;
  c_ = c;
  cur2_ = cur3_ = 0;

  // terrain samples
  height_map_.allocate(s.height_map.size());
  if (!s.height_map.empty())
    SWSPH_CUDA(cudaMemcpy(height_map_.get(), s.height_map.data(),
                          s.height_map.size() * sizeof(float), cudaMemcpyHostToDevice));
  c_.terrain.map = height_map_.get();
  c_d_.allocate(1);
  SWSPH_CUDA(cudaMemcpy(c_d_.get(), &c_, sizeof(SimConst), cudaMemcpyHostToDevice));

  // 2D fluid
  n2_ = int(s.x2.size());
  const size_t n2 = size_t(n2_);
  for (int k = 0; k < 2; ++k) alloc_fluid2d(k, n2);
  const int nc2 = c_.grid2d.num_cells();
  for (int k = 0; k < 2; ++k) {
    cs2_[k].allocate(size_t(nc2));
    ce2_[k].allocate(size_t(nc2));
    SWSPH_CUDA(cudaMemset(cs2_[k].get(), 0, size_t(nc2) * sizeof(int)));
    SWSPH_CUDA(cudaMemset(ce2_[k].get(), 0, size_t(nc2) * sizeof(int)));
  }
  bits2_ = cuda::bits_for(unsigned(std::max(nc2 - 1, 0)));
  {
    std::vector<int> ids(n2);
    for (size_t i = 0; i < n2; ++i) ids[i] = int(i);
    const Fluid2D& f = f2_[0];
    if (n2) {
      SWSPH_CUDA(cudaMemcpy(f.x, s.x2.data(), n2 * sizeof(Vec2), cudaMemcpyHostToDevice));
      SWSPH_CUDA(cudaMemcpy(f.u, s.u2.data(), n2 * sizeof(Vec2), cudaMemcpyHostToDevice));
      SWSPH_CUDA(cudaMemcpy(f.m, s.m2.data(), n2 * sizeof(float), cudaMemcpyHostToDevice));
      SWSPH_CUDA(cudaMemcpy(f.id, ids.data(), n2 * sizeof(int), cudaMemcpyHostToDevice));
      for (int k = 0; k < 2; ++k) {
        const Fluid2D& g = f2_[k];
        SWSPH_CUDA(cudaMemset(g.a, 0, n2 * sizeof(Vec2)));
        SWSPH_CUDA(cudaMemset(g.rho, 0, n2 * sizeof(float)));
        SWSPH_CUDA(cudaMemset(g.h, 0, n2 * sizeof(float)));
        SWSPH_CUDA(cudaMemset(g.h_prev, 0, n2 * sizeof(float)));
        SWSPH_CUDA(cudaMemset(g.s, 0, n2 * sizeof(Vec3)));
        SWSPH_CUDA(cudaMemset(g.s_prev, 0, n2 * sizeof(Vec3)));
      }
    }
  }

  // boundary particles: sorted by cell once, on the host, exactly as the CPU backend does
  {
    HostGrid gb;
    gb.build(c_.grid2d, s.boundary.data(), int(s.boundary.size()));
    std::vector<Vec2> xb(s.boundary.size());
    for (size_t k = 0; k < xb.size(); ++k) xb[k] = s.boundary[size_t(gb.order[k])];
    nb_ = int(xb.size());
    xb_.allocate(xb.size());
    mb_.allocate(xb.size());
    csb_.allocate(size_t(nc2));
    ceb_.allocate(size_t(nc2));
    if (nb_) {
      SWSPH_CUDA(cudaMemcpy(xb_.get(), xb.data(), xb.size() * sizeof(Vec2), cudaMemcpyHostToDevice));
      SWSPH_CUDA(cudaMemset(mb_.get(), 0, xb.size() * sizeof(float)));
    }
    SWSPH_CUDA(cudaMemcpy(csb_.get(), gb.cell_start.data(), size_t(nc2) * sizeof(int),
                          cudaMemcpyHostToDevice));
    SWSPH_CUDA(cudaMemcpy(ceb_.get(), gb.cell_end.data(), size_t(nc2) * sizeof(int),
                          cudaMemcpyHostToDevice));
  }

  // 3D fluid at capacity
  cap3_ = c_.max_particles_3d;
  if (s.x3.size() > size_t(cap3_))
    throw Error("scene holds " + std::to_string(s.x3.size()) +
                " 3D particles, more than max_particles_3d = " + std::to_string(cap3_));
  const size_t cap = size_t(cap3_);
  for (int k = 0; k < 2; ++k) {
    alloc_fluid3d(k, cap);
    const Fluid3D& f = f3_[k];
    if (cap) {
      SWSPH_CUDA(cudaMemset(f.x, 0, cap * sizeof(Vec3)));
      SWSPH_CUDA(cudaMemset(f.v, 0, cap * sizeof(Vec3)));
      SWSPH_CUDA(cudaMemset(f.p, 0, cap * sizeof(Vec3)));
      SWSPH_CUDA(cudaMemset(f.dp, 0, cap * sizeof(Vec3)));
      SWSPH_CUDA(cudaMemset(f.omega, 0, cap * sizeof(Vec3)));
      SWSPH_CUDA(cudaMemset(f.lambda, 0, cap * sizeof(float)));
      SWSPH_CUDA(cudaMemset(f.rho, 0, cap * sizeof(float)));
      SWSPH_CUDA(cudaMemset(f.id, 0xff, cap * sizeof(int)));
    }
  }
  n3_host_init_ = int(s.x3.size());
  if (n3_host_init_) {
    std::vector<int> ids(s.x3.size());
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = int(i);
    const size_t n = s.x3.size();
    SWSPH_CUDA(cudaMemcpy(f3_[0].x, s.x3.data(), n * sizeof(Vec3), cudaMemcpyHostToDevice));
    SWSPH_CUDA(cudaMemcpy(f3_[0].p, s.x3.data(), n * sizeof(Vec3), cudaMemcpyHostToDevice));
    SWSPH_CUDA(cudaMemcpy(f3_[0].v, s.v3.data(), n * sizeof(Vec3), cudaMemcpyHostToDevice));
    SWSPH_CUDA(cudaMemcpy(f3_[0].id, ids.data(), n * sizeof(int), cudaMemcpyHostToDevice));
  }
  const int nc3 = c_.grid3d.num_cells();
  cs3_.allocate(size_t(nc3));
  ce3_.allocate(size_t(nc3));
  p0_3_.allocate(cap);
  cell3_.allocate(cap);
  nbr_cnt_.allocate(cap);
  bgrad3_.allocate(cap);
  nbr_idx_.allocate(cap * size_t(kListK));
  list_ready_ = false;
  pswap_[0] = pswap_[1] = 0;
  SWSPH_CUDA(cudaMemset(cs3_.get(), 0, size_t(nc3) * sizeof(int)));
  SWSPH_CUDA(cudaMemset(ce3_.get(), 0, size_t(nc3) * sizeof(int)));
  bits3_ = cuda::bits_for(unsigned(nc3));  // key nc3 marks a free slot (sorts last)

  // coupling scratch
  spawn_flag_.allocate(n2); spawn_slot_.allocate(n2); spawn_x_.allocate(n2); spawn_v_.allocate(n2);
  dcs_.allocate(size_t(nc2)); dce_.allocate(size_t(nc2));
  ghost_count_.allocate(n2); ghost_offset_.allocate(n2);
  if (n2) {
    SWSPH_CUDA(cudaMemset(spawn_flag_.get(), 0, n2 * sizeof(int)));
  }
  keep3_.allocate(cap); keep_slot3_.allocate(cap); del_nn_.allocate(cap);
  bits_del_ = cuda::bits_for(unsigned(std::max(nc2 - 1, 0)));
  seg_.allocate(2);
  SWSPH_CUDA(cudaMemset(seg_.get(), 0, 2 * sizeof(int)));
  capg_ = std::max(c_.max_ghosts, 0);
  ghost_x_.allocate(size_t(capg_));

  DeviceCounters k0{};
  k0.n3 = n3_host_init_;
  k0.next_id3 = n3_host_init_;
  counters_d_.allocate(1);
  SWSPH_CUDA(cudaMemcpy(counters_d_.get(), &k0, sizeof k0, cudaMemcpyHostToDevice));

  // CUB temporary storage: one allocation large enough for every CUB call of a step
  size_t need = 0, b = 0;
  if (n2) {
    SWSPH_CUDA(cub::DeviceRadixSort::SortPairs(nullptr, b, keys2_[0].get(), keys2_[1].get(),
                                               order2_[0].get(), order2_[1].get(), n2_, 0,
                                               bits2_, stream_));
    need = std::max(need, b);
    SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, b, spawn_flag_.get(), spawn_slot_.get(),
                                             n2_, stream_));
    need = std::max(need, b);
  }
  if (cap3_) {
    SWSPH_CUDA(cub::DeviceRadixSort::SortPairs(nullptr, b, keys3_[0].get(), keys3_[1].get(),
                                               order3_[0].get(), order3_[1].get(), cap3_, 0,
                                               bits3_, stream_));
    need = std::max(need, b);
    SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, b, keep3_.get(), keep_slot3_.get(), cap3_,
                                             stream_));
    need = std::max(need, b);
    SWSPH_CUDA(cub::DeviceSegmentedRadixSort::SortPairs(
        nullptr, b, keys3_[0].get(), keys3_[1].get(), order3_[0].get(), order3_[1].get(), cap3_,
        1, seg_.get(), seg_.get() + 1, 0, bits_del_, stream_));
    need = std::max(need, b);
  }
  cub_temp_bytes_ = std::max<size_t>(need, 16);
  cub_temp_.allocate(cub_temp_bytes_);
  cub_temp_side_.allocate(side_on_ ? cub_temp_bytes_ : 0);
  SWSPH_CUDA(cudaDeviceSynchronize());
}

GridView2D CudaBackend::grid2d_view() const {
  return {c_.grid2d, cs2_[cur2_].get(), ce2_[cur2_].get()};
}
GridView2D CudaBackend::boundary_grid_view() const { return {c_.grid2d, csb_.get(), ceb_.get()}; }
GridView3D CudaBackend::grid3d_view() const { return {c_.grid3d, cs3_.get(), ce3_.get()}; }
Boundary2D CudaBackend::boundary_view() const { return {xb_.get(), mb_.get(), nb_}; }

// ---------------------------------------------------------------------------------------------
// host copies: asynchronous copies into pinned staging, one synchronisation

void CudaBackend::download(Snapshot& o) const {
  const size_t n2 = size_t(n2_), cap = size_t(cap3_), capg = size_t(capg_);
  const size_t bytes = n2 * (2 * sizeof(Vec2) + sizeof(Vec3) + 2 * sizeof(float) + sizeof(int)) +
                       cap * (2 * sizeof(Vec3) + sizeof(int)) + capg * sizeof(Vec3) +
                       sizeof(DeviceCounters) + 64;
  if (pinned_bytes_ < bytes) {
    if (pinned_) SWSPH_CUDA(cudaFreeHost(pinned_));
    pinned_ = nullptr;
    SWSPH_CUDA(cudaMallocHost(&pinned_, bytes));
    pinned_bytes_ = bytes;
  }
  char* p = static_cast<char*>(pinned_);
  size_t off = 0;
  join_side();
  auto stage = [&](const void* src, size_t nbytes) {
    void* dst = p + off;
    if (nbytes) SWSPH_CUDA(cudaMemcpyAsync(dst, src, nbytes, cudaMemcpyDeviceToHost, stream_));
    off += (nbytes + 15) & ~size_t(15);
    return dst;
  };
  const Fluid2D& f = f2_[cur2_];
  const Fluid3D& g = f3_[cur3_];
  auto* kc = static_cast<DeviceCounters*>(stage(counters_d_.get(), sizeof(DeviceCounters)));
  auto* x2 = static_cast<Vec2*>(stage(f.x, n2 * sizeof(Vec2)));
  auto* u2 = static_cast<Vec2*>(stage(f.u, n2 * sizeof(Vec2)));
  auto* s2 = static_cast<Vec3*>(stage(f.s, n2 * sizeof(Vec3)));
  auto* h2 = static_cast<float*>(stage(f.h, n2 * sizeof(float)));
  auto* m2 = static_cast<float*>(stage(f.m, n2 * sizeof(float)));
  auto* id2 = static_cast<int*>(stage(f.id, n2 * sizeof(int)));
  auto* x3 = static_cast<Vec3*>(stage(g.x, cap * sizeof(Vec3)));
  auto* v3 = static_cast<Vec3*>(stage(g.v, cap * sizeof(Vec3)));
  auto* id3 = static_cast<int*>(stage(g.id, cap * sizeof(int)));
  auto* xg = static_cast<Vec3*>(stage(ghost_x_.get(), capg * sizeof(Vec3)));
  SWSPH_CUDA(cudaStreamSynchronize(stream_));

  const size_t n3 = size_t(std::min(std::max(kc->n3, 0), cap3_));
  const size_t ng = size_t(std::min(std::max(kc->n_ghosts, 0), capg_));
  fill_snapshot({x2, u2, s2, h2, m2, id2, n2, x3, v3, id3, n3, xg, ng}, o);
}

Counters CudaBackend::counters() const {
  join_side();
  if (!pinned_counters_)
    SWSPH_CUDA(cudaMallocHost(reinterpret_cast<void**>(&pinned_counters_), sizeof(DeviceCounters)));
  SWSPH_CUDA(cudaMemcpyAsync(pinned_counters_, counters_d_.get(), sizeof(DeviceCounters),
                             cudaMemcpyDeviceToHost, stream_));
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  const DeviceCounters d = *pinned_counters_;
  Counters k;
  k.n2d = n2_;
  k.n3d = d.n3;
  k.n_ghosts = d.n_ghosts;
  k.n_boundary = nb_;
  k.spawned = long(d.spawned);
  k.refused_spawns = long(d.refused_spawns);
  k.deleted = long(d.deleted);
  k.ghosts_dropped = long(d.ghosts_dropped);
  return k;
}

std::vector<Vec2> CudaBackend::debug_accel_2d() const { return copy_to_host(f2_[cur2_].a, size_t(n2_)); }
std::vector<float> CudaBackend::debug_rho_2d() const { return copy_to_host(f2_[cur2_].rho, size_t(n2_)); }
std::vector<float> CudaBackend::debug_hprev_2d() const {
  return copy_to_host(f2_[cur2_].h_prev, size_t(n2_));
}
std::vector<float> CudaBackend::debug_boundary_mass() const { return copy_to_host(mb_.get(), size_t(nb_)); }
std::vector<Vec3> CudaBackend::debug_ghosts() const {
  const Counters k = counters();
  return copy_to_host(ghost_x_.get(), size_t(k.n_ghosts));
}

void CudaBackend::debug_load_state(const HostState& h) {
  auto put = [&](auto* d, const auto& v, size_t n, const char* what) {
    if (v.size() != n) throw Error(std::string("debug_load_state: ") + what + " has the wrong size");
    if (n) SWSPH_CUDA(cudaMemcpy(d, v.data(), n * sizeof(v[0]), cudaMemcpyHostToDevice));
  };
  join_side();
  presorted_ = false;
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  const size_t n2 = size_t(n2_);
  const Fluid2D& f = f2_[cur2_];
  put(f.x, h.x2, n2, "x2"); put(f.u, h.u2, n2, "u2"); put(f.a, h.a2, n2, "a2");
  put(f.m, h.m2, n2, "m2"); put(f.rho, h.rho2, n2, "rho2"); put(f.h, h.h2, n2, "h2");
  put(f.h_prev, h.hprev2, n2, "hprev2"); put(f.s, h.s2, n2, "s2");
  put(f.s_prev, h.sprev2, n2, "sprev2"); put(f.id, h.id2, n2, "id2");
  put(mb_.get(), h.mb, size_t(nb_), "mb");
  const size_t n3 = h.x3.size();
  if (n3 > size_t(cap3_)) throw Error("debug_load_state: more 3D particles than the capacity");
  const Fluid3D& g = f3_[cur3_];
  put(g.x, h.x3, n3, "x3"); put(g.v, h.v3, n3, "v3"); put(g.p, h.p3, n3, "p3");
  put(g.dp, h.dp3, n3, "dp3"); put(g.omega, h.omega3, n3, "omega3");
  put(g.lambda, h.lambda3, n3, "lambda3"); put(g.rho, h.rho3, n3, "rho3"); put(g.id, h.id3, n3, "id3");
  const int n3i = int(n3);
  SWSPH_CUDA(cudaMemcpy(&counters_d_.get()->n3, &n3i, sizeof n3i, cudaMemcpyHostToDevice));
}

// ---------------------------------------------------------------------------------------------
// 2D shallow-water stages

// Cell keys of the current positions and their stable radix sort into keys2_[1], order2_[1];
// clears the cell ranges of the other buffer set, which the gather fills.
void CudaBackend::sort_keys_2d(cudaStream_t st, unsigned char* temp, size_t temp_bytes) {
  const int nc = c_.grid2d.num_cells();
  const int other = cur2_ ^ 1;
  k_keys_2d<<<cuda::blocks_for(std::max(n2_, nc)), cuda::kBlock, 0, st>>>(
      c_d_.get(), f2_[cur2_].x, n2_, keys2_[0].get(), order2_[0].get(), cs2_[other].get(),
      ce2_[other].get(), nc);
  check_launch("launch of k_keys_2d");
  size_t bytes = temp_bytes;
  SWSPH_CUDA(cub::DeviceRadixSort::SortPairs(temp, bytes, keys2_[0].get(), keys2_[1].get(),
                                             order2_[0].get(), order2_[1].get(), n2_, 0, bits2_,
                                             st));
}

void CudaBackend::build_grid_2d() {
  if (n2_ == 0) return;
  if (presorted_)
    join_side();  // the sort of these positions ran on the side branch after integrate_2d
  else
    sort_keys_2d(stream_, cub_temp_.get(), cub_temp_bytes_);
  presorted_ = false;
  const int other = cur2_ ^ 1;
  SWSPH_LAUNCH(k_gather_2d, n2_, f2_[cur2_], f2_[other], order2_[1].get(), keys2_[1].get(), n2_,
               cs2_[other].get(), ce2_[other].get());
  cur2_ = other;
}

void CudaBackend::boundary_mass_2d() {
  if (nb_ == 0) return;
  SWSPH_LAUNCH_GROUP(k_boundary_mass, nb_, c_d_.get(), grid2d_view(), f2_[cur2_],
                     boundary_view());
}

void CudaBackend::density_2d() {
  if (n2_ == 0) return;
  SWSPH_LAUNCH_GROUP(k_density_2d, n2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                     boundary_grid_view(), boundary_view());
  if (side_on_) SWSPH_CUDA(cudaEventRecord(ev_density_, stream_));  // the ghosts' fork point
}

void CudaBackend::forces_2d() {
  if (n2_ == 0) return;
  SWSPH_LAUNCH_GROUP(k_forces_2d, n2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                     boundary_grid_view(), boundary_view());
}

void CudaBackend::integrate_2d() {
  if (n2_ == 0) return;
  SWSPH_LAUNCH(k_integrate_2d, n2_, c_d_.get(), f2_[cur2_]);
  if (side_on_) {  // the next step's sort of these positions, beside the 3D stages
    fork_side(nullptr);
    sort_keys_2d(side_, cub_temp_side_.get(), cub_temp_bytes_);
    presorted_ = true;
  }
}

// ---------------------------------------------------------------------------------------------
// step replay as a CUDA graph

void CudaBackend::run_step(const std::function<void()>& sequence) {
  if (!graph_on_) {
    sequence();
    join_side();
    poll_timers(false);
    return;
  }
  const int pre = buffer_state();
  for (const GraphEntry& g : graphs_) {
    if (g.pre_state != pre) continue;
    SWSPH_CUDA(cudaGraphLaunch(g.exec, stream_));
    set_buffer_state(g.post_state);
    return;
  }
  // First step from this buffer state: capture the sequence (kernels read counts from device
  // memory, so the captured launches are valid for every later step from the same state).
  cudaGraph_t graph = nullptr;
  SWSPH_CUDA(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
  capturing_ = true;
  try {
    sequence();
    join_side();
  } catch (...) {
    side_pending_ = false;
    capturing_ = false;
    cudaGraph_t g = nullptr;
    cudaStreamEndCapture(stream_, &g);
    if (g) cudaGraphDestroy(g);
    cudaGetLastError();
    set_buffer_state(pre);
    throw;
  }
  capturing_ = false;
  SWSPH_CUDA(cudaStreamEndCapture(stream_, &graph));
  GraphEntry e{pre, buffer_state(), nullptr};
  size_t nodes = 0;
  SWSPH_CUDA(cudaGraphGetNodes(graph, nullptr, &nodes));
  const cudaError_t ie = cudaGraphInstantiate(&e.exec, graph, 0);
  cudaGraphDestroy(graph);
  SWSPH_CUDA(ie);
  graph_nodes_ = nodes;
  graphs_.push_back(e);
  if (std::getenv("SWSPH_CUDA_VERBOSE"))
    std::fprintf(stderr, "swsph cuda: captured a step graph of %zu nodes (buffer state %d)\n",
                 nodes, pre);
  SWSPH_CUDA(cudaGraphLaunch(e.exec, stream_));
}

// ---------------------------------------------------------------------------------------------
// stage timers (events; inside a captured graph they are off)

void CudaBackend::timer_begin(int stage) {
  if (capturing_ || stage < 0 || stage >= kNumStages) return;
  if (timer_is_open_[stage]) return;
  TimerPair t;
  if (!timer_free_.empty()) {
    t = timer_free_.back();
    timer_free_.pop_back();
  } else {
    if (timer_pending_.size() > 4096) poll_timers(true);
    SWSPH_CUDA(cudaEventCreate(&t.begin));
    SWSPH_CUDA(cudaEventCreate(&t.end));
  }
  t.stage = stage;
  SWSPH_CUDA(cudaEventRecord(t.begin, stream_));
  timer_open_[stage] = t;
  timer_is_open_[stage] = true;
}

void CudaBackend::timer_end(int stage) {
  if (capturing_ || stage < 0 || stage >= kNumStages || !timer_is_open_[stage]) return;
  TimerPair t = timer_open_[stage];
  timer_is_open_[stage] = false;
  SWSPH_CUDA(cudaEventRecord(t.end, stream_));
  timer_pending_.push_back(t);
}

void CudaBackend::poll_timers(bool wait) {
  size_t keep = 0;
  for (size_t k = 0; k < timer_pending_.size(); ++k) {
    TimerPair t = timer_pending_[k];
    if (wait) {
      SWSPH_CUDA(cudaEventSynchronize(t.end));
    } else {
      const cudaError_t q = cudaEventQuery(t.end);
      if (q == cudaErrorNotReady) {
        if (cudaPeekAtLastError() == cudaErrorNotReady) cudaGetLastError();
        timer_pending_[keep++] = t;
        continue;
      }
      SWSPH_CUDA(q);
    }
    float ms = 0.0f;
    SWSPH_CUDA(cudaEventElapsedTime(&ms, t.begin, t.end));
    seconds_[size_t(t.stage)] += double(ms) * 1e-3;
    timer_free_.push_back(t);
  }
  timer_pending_.resize(keep);
}

std::vector<double> CudaBackend::stage_seconds() const {
  const_cast<CudaBackend*>(this)->poll_timers(true);
  return seconds_;
}

void CudaBackend::reset_timers() {
  poll_timers(true);
  seconds_.assign(kNumStages, 0.0);
}

}  // namespace swsph
