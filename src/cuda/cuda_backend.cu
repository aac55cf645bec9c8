// CUDA backend: buffers, upload/download, the 2D shallow-water stages, timers and graph replay.
// The 3D stages are in cuda_backend_pbf.cu, the coupling stages in cuda_backend_coupling.cu.
#include <cub/device/device_scan.cuh>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "cuda_backend.h"
#include "cuda_backend_kernels.cuh"
#include "cuda_group.cuh"
#include "cuda_spawn.cuh"
#include "cuda_thread.cuh"
#include "../core/queries.h"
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

// Keys of the first n of cap positions (n = *n_live where the 2D count can grow, else cap; the
// other slots are keyed nc, past the last bucket, and sort last). n_step, where given, takes n:
// the count this step's 2D stages run over.
__global__ void k_keys_2d(const SimConst* __restrict__ c, const Vec2* __restrict__ x, int cap,
                          const int* n_live, int* n_step, unsigned* keys, int* idx, int nc) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = n_live ? *n_live : cap;
  if (i == 0 && n_step) *n_step = n;
  if (i < cap) {
    keys[i] = i < n ? unsigned(c->grid2d.bucket_of(x[i])) : unsigned(nc);
    idx[i] = i;
  }
}

// The gather of the sorted order (k < n) and every bucket's range (k < nc; contiguous ranges,
// grid.h): one kernel over max(cap, nc).
__global__ void k_gather_2d(Fluid2D s, Fluid2D d, const int* __restrict__ order,
                            const unsigned* __restrict__ keys, int* cs, int* ce, int nc) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = step_count(s);
  if (k < nc) cuda::contiguous_range(keys, n, k, nc, cs, ce);
  if (k < n) copy_state_2d(d, k, s, order[k]);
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
  const cuda::GroupNeighbors2D<G> nb{g, f.x, c.support_2d, t};
  // (the variable support's: over the supports' bound, which gives the sums of any other bound)
  const float m = variable_smoothing(c)
                      ? boundary_mass_variable(c, nb, f, b.x[t.item], c.support_max_2d,
                                               cuda::GroupSum<G>{t.mask})
                      : boundary_mass(c, nb, f, b.x[t.item], cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) b.m[t.item] = m;
}

// The variable support's guess for every particle from its last density (shallow_water.h).
__global__ void k_support_guess(const SimConst* __restrict__ cp, Fluid2D f) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < step_count(f)) f.support[i] = support_of(*cp, f.m[i], f.rho[i]);
}

// Density and support solved together; the largest support into *bound (its float bits as an
// int: supports are positive, so their bits order as they do), the force pass's bound.
__global__ void k_density_support_2d(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                                     GridView2D gb, Boundary2D bv, float* bound) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  const int i = t.item;
  if (i >= step_count(f)) return;
  const SimConst& c = *cp;
  const Boundary2D b = bv;
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.support_2d, t}, bnb{gb, b.x, c.support_2d, t};
  const DensitySupport d = density_support_2d(c, fnb, f, bnb, b, i, cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) {
    store_density_support_2d(c, f, i, d);
    atomicMax(reinterpret_cast<int*>(bound), __float_as_int(d.R));
  }
}

// Each bucket's reach: the largest support of its particles (shallow_water.h, bucket_reach).
__global__ void k_bucket_reach(GridView2D g, const float* __restrict__ support, float* reach,
                               int nc) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c < nc) reach[c] = bucket_reach(g, support, c);
}

// The grad-h force pass's bound on the pairs' radii: the largest support of this step's density
// pass (*bound, at most support_max_2d) with the variable support, else R0.
__device__ __forceinline__ float gradh_pair_bound(const SimConst& c, const float* bound) {
  return variable_smoothing(c) ? fminf(*bound, c.support_max_2d) : c.support_2d;
}

// The same two passes with one thread per particle: the CPU's sequential walk (shallow_water.h's
// GridNeighbors2D, plus the bucket-reach skip of the force pass) and LaneSum's partition kept in
// shared memory (cuda_thread.cuh: SharedLaneSum), so the sums are the CPU's to the bit. At
// millions of particles one thread per particle fills the GPU as well as a group does, with none
// of the group's rounds: at 4.2M 2D particles (scale_4m, H100) the step ran 1.44x faster (87.6
// against 60.8 steps/s). The backend takes them from kThread2DFrom 2D slots on (cuda_backend.h).
struct ThreadNeighbors2D : GridNeighbors2D {
  using GridNeighbors2D::within;
  template <class Hit, class F>
  __device__ void within(Vec2 p, float Rs, Hit&& hit, F&& f, float own) const {
    if (!grid.reach) return GridNeighbors2D::within(p, Rs, hit, f);
    for_each_neighbor_near(grid, x, p, Rs, own, hit, f);
  }
};
using ThreadSum = cuda::SharedLaneSum<kSumLanes>;

// One thread per particle of the step: pass(c, fluid visitor, f, boundary visitor, b, i), one of
// the four passes below.
template <class Pass>
__global__ void SWSPH_PASS_BOUNDS k_pass_2d_thread(const SimConst* __restrict__ cp, GridView2D g,
                                                   Fluid2D f, GridView2D gb, Boundary2D b,
                                                   Pass pass) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= step_count(f)) return;
  const SimConst& c = *cp;
  const ThreadNeighbors2D fnb{{g, f.x, c.support_2d}}, bnb{{gb, b.x, c.support_2d}};
  pass(c, fnb, f, bnb, b, i);
}
// the variable support's density and support, the largest support into *bound (as
// k_density_support_2d)
struct DensitySupportPass {
  float* bound;
  __device__ void operator()(const SimConst& c, const ThreadNeighbors2D& fnb, const Fluid2D& f,
                             const ThreadNeighbors2D& bnb, const Boundary2D& b, int i) const {
    const DensitySupport d = density_support_2d(c, fnb, f, bnb, b, i, ThreadSum{});
    store_density_support_2d(c, f, i, d);
    atomicMax(reinterpret_cast<int*>(bound), __float_as_int(d.R));
  }
};
// the grad-h force pass (variable support, or the shock term)
struct GradhForcePass {
  const float* bound;
  __device__ void operator()(const SimConst& c, const ThreadNeighbors2D& fnb, const Fluid2D& f,
                             const ThreadNeighbors2D& bnb, const Boundary2D& b, int i) const {
    f.a[i] = acceleration_2d_gradh(c, fnb, f, bnb, b, i, gradh_pair_bound(c, bound), ThreadSum{});
  }
};
// the fixed support's density and force passes
struct DensityPass {
  __device__ void operator()(const SimConst& c, const ThreadNeighbors2D& fnb, const Fluid2D& f,
                             const ThreadNeighbors2D& bnb, const Boundary2D& b, int i) const {
    store_density_2d(c, f, i, ::swsph::density_2d(c, fnb, f, bnb, b, f.x[i], ThreadSum{}));
  }
};
struct ForcePass {
  __device__ void operator()(const SimConst& c, const ThreadNeighbors2D& fnb, const Fluid2D& f,
                             const ThreadNeighbors2D& bnb, const Boundary2D& b, int i) const {
    f.a[i] = acceleration_2d(c, fnb, f, bnb, b, i, ThreadSum{});
  }
};

__global__ void k_density_2d(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv,
                             GridView2D gb, Boundary2D bv) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  const int i = t.item;
  if (i >= step_count(f)) return;
  const SimConst& c = *cp;
  const Boundary2D b = bv;
  const Vec2 xi = f.x[i];
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.support_2d, t}, bnb{gb, b.x, c.support_2d, t};
  const float rho = ::swsph::density_2d(c, fnb, f, bnb, b, xi, cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) store_density_2d(c, f, i, rho);
}

// The group force passes: the fixed support's acceleration_2d, or (kGradh: the variable support,
// or the shock term) the grad-h form over the pairs within the largest support of this step's
// density pass (*bound), or within R0 with the fixed support. kSpawn: then the spawn candidates
// of the same particles (cuda_spawn.cuh; the backend asks for them where no stage changes the
// accelerations before the spawn stage), one kernel less on the step's chain (docs/cuda.md, "The
// spawn candidates in the force pass"). The kernels with the candidates keep the plain passes'
// register counts (64 and 84: 8 and 6 blocks an SM) by their launch bounds.
template <bool kGradh, bool kSpawn>
__device__ __forceinline__ void forces_2d_group(const SimConst* __restrict__ cp, GridView2D g,
                                                const Fluid2D f, GridView2D gb, const Boundary2D b,
                                                const float* __restrict__ bound,
                                                const cuda::SpawnCandidates& spawns) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  if (t.item >= step_count(f)) {
    if (kSpawn) cuda::spawn_slot_zero(t, f, t.item, spawns);
    return;
  }
  const SimConst& c = *cp;
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.support_2d, t}, bnb{gb, b.x, c.support_2d, t};
  Vec2 a;
  if constexpr (kGradh) {
    const float Rs = gradh_pair_bound(c, bound);
    a = acceleration_2d_gradh(c, fnb, f, bnb, b, t.item, Rs, cuda::GroupSum<G>{t.mask});
  } else {
    a = acceleration_2d(c, fnb, f, bnb, b, t.item, cuda::GroupSum<G>{t.mask});
  }
  if (t.lane == 0) f.a[t.item] = a;
  if (kSpawn) cuda::find_spawn_candidate<G>(t, c, g, f, t.item, spawns);
}
__global__ void k_forces_2d(const SimConst* __restrict__ cp, GridView2D g, Fluid2D f,
                            GridView2D gb, Boundary2D b) {
  forces_2d_group<false, false>(cp, g, f, gb, b, nullptr, {});
}
__global__ void __launch_bounds__(cuda::kGroupBlock, 8)
    k_forces_2d_spawn(const SimConst* __restrict__ cp, GridView2D g, Fluid2D f, GridView2D gb,
                      Boundary2D b, cuda::SpawnCandidates spawns) {
  forces_2d_group<false, true>(cp, g, f, gb, b, nullptr, spawns);
}
__global__ void k_forces_2d_gradh(const SimConst* __restrict__ cp, GridView2D g, Fluid2D f,
                                  GridView2D gb, Boundary2D b, const float* __restrict__ bound) {
  forces_2d_group<true, false>(cp, g, f, gb, b, bound, {});
}
__global__ void __launch_bounds__(cuda::kGroupBlock, 6)
    k_forces_2d_gradh_spawn(const SimConst* __restrict__ cp, GridView2D g, Fluid2D f,
                            GridView2D gb, Boundary2D b, const float* __restrict__ bound,
                            cuda::SpawnCandidates spawns) {
  forces_2d_group<true, true>(cp, g, f, gb, b, bound, spawns);
}

__global__ void k_integrate_2d(const SimConst* __restrict__ cp, Fluid2D f, DeviceCounters* kc,
                               BodyShare* bodies_out) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= step_count(f)) return;
  const SimConst& c = *cp;
  Vec2 x = f.x[i], u = f.u[i], du;
  const int k = ::swsph::integrate_2d(c, x, u, f.a[i], f.h[i], &du);
  f.x[i] = x;
  f.u[i] = u;
  if (k >= 0)  // a body's wall pushed it: the body takes the opposite
    cuda::atomic_add_share(&bodies_out[k], body_contact_share(*c.bodies, k, f.m[i], c.params.dt, x, du));
  if (c.sources_2d.count == 0) return;
  // sources and sinks at the new position (sources.h); the counters by atomics (their last bits
  // depend on the order, the particles' masses do not)
  const float dm = source_mass_change(c.sources_2d, c.params.rest_density, c.params.dt,
                                      c.mass_per_depth, x, f.m[i], f.inv_rho[i]);
  if (dm == 0.0f) return;
  f.m[i] += dm;
  double added = 0.0, removed = 0.0;
  count_source_mass(added, removed, dm);
  if (added != 0.0) atomicAdd(&kc->live.mass_added_2d, added);
  if (removed != 0.0) atomicAdd(&kc->live.mass_removed_2d, removed);
}

// Whether an environment variable says off: 0, off, OFF or false.
bool env_flag_off(const char* name) {
  const char* v = std::getenv(name);
  return v && (std::strcmp(v, "0") == 0 || std::strcmp(v, "off") == 0 ||
               std::strcmp(v, "OFF") == 0 || std::strcmp(v, "false") == 0);
}
// 1 where it says on (1, on, ON, true), 0 where it says off, -1 where unset or neither.
int env_switch(const char* name) {
  const char* v = std::getenv(name);
  if (!v) return -1;
  if (std::strcmp(v, "1") == 0 || std::strcmp(v, "on") == 0 || std::strcmp(v, "ON") == 0 ||
      std::strcmp(v, "true") == 0)
    return 1;
  return env_flag_off(name) ? 0 : -1;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// construction, buffers

namespace {
// Puts the calling thread's current device back at the end of a scope.
struct RestoreDevice {
  int device;
  ~RestoreDevice() { cudaSetDevice(device); }
};
}  // namespace

CudaBackend::CudaBackend(const CudaOptions& opt) {
  int previous = 0;
  SWSPH_CUDA(cudaGetDevice(&previous));
  device_ = opt.device >= 0 ? opt.device : previous;
  SWSPH_CUDA(cudaSetDevice(device_));
  const RestoreDevice restore{previous};  // the caller's device again when the constructor ends
  SWSPH_CUDA(cudaDeviceGetAttribute(&sms_, cudaDevAttrMultiProcessorCount, device_));
  if (opt.stream) {
    stream_ = opt.stream;
  } else {
    SWSPH_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    own_stream_ = true;
  }
  graph_on_ = opt.graph && !env_flag_off("SWSPH_CUDA_GRAPH");
  force_thread_2d_ = env_switch("SWSPH_CUDA_THREAD_2D");
  force_thread_3d_ = env_switch("SWSPH_CUDA_THREAD_3D");
  spawn_in_forces_ = !env_flag_off("SWSPH_CUDA_SPAWN_IN_FORCES");
  if (const char* r = std::getenv("SWSPH_CUDA_LIST_REACH"))
    list_reach_ = std::min(std::max(std::atoi(r), 0), kNeighborOffsetReach);
  side_on_ = graph_on_;  // with plain stream launches everything stays in order on one stream
  if (side_on_) SWSPH_CUDA(cudaStreamCreateWithFlags(&side_, cudaStreamNonBlocking));
  for (cudaEvent_t& e : ev_side_) SWSPH_CUDA(cudaEventCreateWithFlags(&e, cudaEventDisableTiming));
  SWSPH_CUDA(cudaEventCreateWithFlags(&ev_join_, cudaEventDisableTiming));
}

void CudaBackend::fork_side(cudaEvent_t after) {
  if (!side_on_) return;
  SWSPH_CUDA(cudaStreamWaitEvent(side_, after, 0));
  side_pending_ = true;
}

// After each stage: the side work declared to start after it (step_sequence.h) gets its event;
// the next step's 2D sort is queued on the side branch right away (the ghosts wait for their
// own stage, which may not run).
void CudaBackend::stage_done(int stage) {
  if (!side_on_) return;
  const int kind = side_work_after(stage);
  if (kind == kNumSideWork) return;
  SWSPH_CUDA(cudaEventRecord(ev_side_[kind], stream_));
  side_ready_[kind] = true;
  // (not where dry landings can add 2D particles after integrate_2d: grid_2d sorts them then)
  if (kind == kSideNextSort2D && cap2_ > 0 && !grow2_) {
    fork_side(ev_side_[kind]);
    sort_keys_2d(side_, cub_temp_side_.get(), cub_temp_bytes_);
    presorted_ = true;
  }
}

void CudaBackend::join_side() const {
  for (bool& r : side_ready_) r = false;  // fork points belong to the step that recorded them
  if (!side_pending_) return;
  SWSPH_CUDA(cudaEventRecord(ev_join_, side_));
  SWSPH_CUDA(cudaStreamWaitEvent(stream_, ev_join_, 0));
  side_pending_ = false;
}

CudaBackend::~CudaBackend() {
  // No throwing here: errors while tearing down are ignored.
  int previous = device_;
  cudaGetDevice(&previous);
  cudaSetDevice(device_);
  const RestoreDevice restore{previous};
  if (side_) cudaStreamSynchronize(side_);
  if (stream_) cudaStreamSynchronize(stream_);
  for (GraphEntry& g : graphs_) cudaGraphExecDestroy(g.exec);
  for (cudaEvent_t e : ev_side_)
    if (e) cudaEventDestroy(e);
  if (ev_join_) cudaEventDestroy(ev_join_);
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

int CudaBackend::enter_device() const {
  int previous = 0;
  SWSPH_CUDA(cudaGetDevice(&previous));
  if (previous != device_) SWSPH_CUDA(cudaSetDevice(device_));
  return previous;
}

void CudaBackend::leave_device(int previous) const noexcept {
  if (previous >= 0 && previous != device_) cudaSetDevice(previous);
}

std::string CudaBackend::device_name() const {
  cudaDeviceProp p{};
  SWSPH_CUDA(cudaGetDeviceProperties(&p, device_));
  return std::string(p.name) + " (sm_" + std::to_string(p.major) + std::to_string(p.minor) + ", " +
         std::to_string(p.multiProcessorCount) + " SMs, " +
         std::to_string(long(p.totalGlobalMem >> 20)) + " MiB)";
}

// Finishes the work in flight and forgets the captured step graphs (the next step captures anew).
void CudaBackend::drop_graphs() {
  join_side();
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  for (GraphEntry& g : graphs_) SWSPH_CUDA(cudaGraphExecDestroy(g.exec));
  graphs_.clear();
  graph_nodes_ = 0;
}

// The kernels read the constants through c_d_, but the host decides launches from c_ (the PBF
// iteration count, ...): the graphs captured under the old values go.
void CudaBackend::set_constants(const SimConst& c) {
  SimConst next = c;
  next.terrain.map = c_.terrain.map;
  next.bodies = c_.bodies;
  drop_graphs();
  spawns_found_ = false;
  SWSPH_CUDA(cudaMemcpy(c_d_.get(), &next, sizeof(SimConst), cudaMemcpyHostToDevice));
  c_ = next;
}

void CudaBackend::upload(const InitialState& s, const SimConst& c) {
  drop_graphs();
  presorted_ = false;
  spawns_found_ = false;  // (a force pass's candidates belong to the state before)
  c_ = c;
  cur2_ = cur3_ = 0;
  pswap_[0] = pswap_[1] = 0;

  // terrain samples
  // the bytes of each kind (MemoryUse), counted as they are allocated
  size_t bytes_2d = 0, bytes_3d = 0, bytes_grids = 0, bytes_other = 0;
  CountBytes count_other(&bytes_other);
  height_map_.allocate(s.height_map.size());
  if (!s.height_map.empty())
    SWSPH_CUDA(cudaMemcpy(height_map_.get(), s.height_map.data(),
                          s.height_map.size() * sizeof(float), cudaMemcpyHostToDevice));
  c_.terrain.map = height_map_.get();
  bodies_d_.allocate(1);
  body_out_d_.allocate(kMaxBodies);
  support_bound_d_.allocate(1);
  bodies_host_ = BodySet{};
  SWSPH_CUDA(cudaMemset(bodies_d_.get(), 0, sizeof(BodySet)));
  SWSPH_CUDA(cudaMemset(body_out_d_.get(), 0, kMaxBodies * sizeof(BodyShare)));
  // (the largest possible until a density pass has run)
  SWSPH_CUDA(cudaMemcpy(support_bound_d_.get(), &c_.support_max_2d, sizeof(float),
                        cudaMemcpyHostToDevice));
  c_.bodies = bodies_d_.get();
  c_d_.allocate(1);
  SWSPH_CUDA(cudaMemcpy(c_d_.get(), &c_, sizeof(SimConst), cudaMemcpyHostToDevice));

  // 2D fluid, two buffer sets of every field, at the 2D capacity. Where dry landings can add
  // particles (capacity above the count), kernels run over the capacity and read this step's
  // count on the device (Fluid2D::n_step).
  counters_d_.allocate(1);
  SWSPH_CUDA(cudaMemset(counters_d_.get(), 0, sizeof(DeviceCounters)));
  n2_ = int(s.x2.size());
  cap2_ = s.capacity_2d;
  grow2_ = cap2_ > n2_;
  const size_t n2 = size_t(cap2_);
  {
    CountBytes count(&bytes_2d);
    for (int k = 0; k < 2; ++k) {
      a2_[k].resize(n2);
      f2_[k] = a2_[k].view(cap2_);
      if (grow2_) f2_[k].n_step = &counters_d_.get()->n2_step;
      keys2_[k].allocate(n2);
      order2_[k].allocate(n2);
    }
    spawn_flag_.allocate(n2); spawn_slot_.allocate(n2); spawn_x_.allocate(n2); spawn_v_.allocate(n2);
    ghost_count_.allocate(n2); ghost_offset_.allocate(n2);
    gain2_.allocate(n2);
  }
  // the grids' bucket tables
  const int nc2 = c_.grid2d.num_buckets();
  CountBytes count_grids(&bytes_grids);
  for (int k = 0; k < 2; ++k) {
    cs2_[k].allocate(size_t(nc2));
    ce2_[k].allocate(size_t(nc2));
    SWSPH_CUDA(cudaMemset(cs2_[k].get(), 0, size_t(nc2) * sizeof(int)));
    SWSPH_CUDA(cudaMemset(ce2_[k].get(), 0, size_t(nc2) * sizeof(int)));
  }
  // the variable support's reach of each bucket (the force pass's cell walk)
  if (variable_smoothing(c_)) reach2_.allocate(size_t(nc2));
  // key nc2 marks a free slot where the 2D count can grow
  bits2_ = cuda::bits_for(unsigned(std::max(grow2_ ? nc2 : nc2 - 1, 0)));

  csb_.allocate(size_t(nc2));
  ceb_.allocate(size_t(nc2));
  const int nc3 = c_.grid3d.num_buckets();
  cs3_.allocate(size_t(nc3));
  ce3_.allocate(size_t(nc3));
  {
    // boundary particles, sorted by cell at setup
    CountBytes count(&bytes_other);
    nb_ = int(s.boundary.size());
    xb_.allocate(s.boundary.size());
    mb_.allocate(s.boundary.size());
  }
  if (nb_)
    SWSPH_CUDA(cudaMemcpy(xb_.get(), s.boundary.data(), s.boundary.size() * sizeof(Vec2),
                          cudaMemcpyHostToDevice));
  SWSPH_CUDA(cudaMemcpy(csb_.get(), s.boundary_cell_start.data(), size_t(nc2) * sizeof(int),
                        cudaMemcpyHostToDevice));
  SWSPH_CUDA(cudaMemcpy(ceb_.get(), s.boundary_cell_end.data(), size_t(nc2) * sizeof(int),
                        cudaMemcpyHostToDevice));

  // 3D fluid at capacity, two buffer sets
  cap3_ = c_.params.max_particles_3d;
  thread_2d_ = force_thread_2d_ >= 0 ? force_thread_2d_ == 1 : cap2_ >= kThread2DFrom;
  thread_3d_ = force_thread_3d_ >= 0 ? force_thread_3d_ == 1 : cap3_ >= kThread3DFrom;
  // the wide blocks go with the one-thread passes (so the tests that force those run them too)
  block3_ = thread_3d_ ? cuda::kBlock3Wide : cuda::kBlock3;
  block2_ = thread_2d_ ? cuda::kBlock2Wide : cuda::kBlock;
  const size_t cap = size_t(cap3_);
  {
    CountBytes count(&bytes_3d);
    for (int k = 0; k < 2; ++k) {
      a3_[k].resize(cap);
      f3_[k] = a3_[k].view(cap3_, cap3_);
      keys3_[k].allocate(cap);
      order3_[k].allocate(cap);
    }
    p0_3_.allocate(cap);
    cell3_.allocate(cap);
    nbr_cnt_.allocate(cap);
    bgrad3_.allocate(cap);
    nbr_idx_.allocate(cap * size_t(kListK));
    keep3_.allocate(cap); keep_slot3_.allocate(cap); del_nn_.allocate(cap);
  }
  list_ready_ = false;
  SWSPH_CUDA(cudaMemset(cs3_.get(), 0, size_t(nc3) * sizeof(int)));
  SWSPH_CUDA(cudaMemset(ce3_.get(), 0, size_t(nc3) * sizeof(int)));
  bits3_ = cuda::bits_for(unsigned(nc3));  // key nc3 marks a free slot (sorts last)

  // coupling scratch (allocated above with the 2D, 3D and grid arrays)
  CountBytes count_rest(&bytes_other);
  if (n2) {
    SWSPH_CUDA(cudaMemset(spawn_flag_.get(), 0, n2 * sizeof(int)));
    SWSPH_CUDA(cudaMemset(gain2_.get(), 0, n2 * sizeof(DeletionGain)));
  }
  capg_ = std::max(c_.params.max_ghosts, 0);
  ghost_x_.allocate(size_t(capg_));

  // CUB temporary storage: one allocation large enough for every CUB call of a step
  size_t need = 0, b = 0;
  if (n2) {
    sort2_ = cuda::sort_tile_for(cap2_, sms_);
    SWSPH_CUDA(cuda::sort_cell_keys(sort2_, nullptr, b, keys2_[0].get(), keys2_[1].get(),
                                    order2_[0].get(), order2_[1].get(), cap2_, bits2_, stream_));
    need = std::max(need, b);
    SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, b, spawn_flag_.get(), spawn_slot_.get(),
                                             cap2_, stream_));
    need = std::max(need, b);
  }
  if (cap3_) {
    sort3_ = cuda::sort_tile_for(cap3_, sms_);
    SWSPH_CUDA(cuda::sort_cell_keys(sort3_, nullptr, b, keys3_[0].get(), keys3_[1].get(),
                                    order3_[0].get(), order3_[1].get(), cap3_, bits3_, stream_));
    need = std::max(need, b);
    SWSPH_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, b, keep3_.get(), keep_slot3_.get(), cap3_,
                                             stream_));
    need = std::max(need, b);
  }
  cub_temp_bytes_ = std::max<size_t>(need, 16);
  cub_temp_.allocate(cub_temp_bytes_);
  cub_temp_side_.allocate(side_on_ ? cub_temp_bytes_ : 0);
  // every field of both buffer sets starts zero (free 3D slots and scratch fields included)
  for (int k = 0; k < 2; ++k) {
    visit_fields_2d([&](FieldInfo fi, auto* d) {
      if (n2) SWSPH_CUDA(cudaMemset(d, 0, n2 * fi.bytes));
    }, f2_[k]);
    visit_fields_3d([&](FieldInfo fi, auto* d) {
      if (cap) SWSPH_CUDA(cudaMemset(d, 0, cap * fi.bytes));
    }, f3_[k]);
  }
  SWSPH_CUDA(cudaDeviceSynchronize());
  memory_ = memory_use_of(bytes_2d, cap2_, bytes_3d, cap3_, bytes_grids, bytes_other);

  write_state(initial_particle_state(s));
}

GridView2D CudaBackend::grid2d_view() const {
  return {c_.grid2d, cs2_[cur2_].get(), ce2_[cur2_].get()};
}
GridView2D CudaBackend::boundary_grid_view() const { return {c_.grid2d, csb_.get(), ceb_.get()}; }
GridView3D CudaBackend::grid3d_view() const { return {c_.grid3d, cs3_.get(), ce3_.get()}; }
Boundary2D CudaBackend::boundary_view() const { return {xb_.get(), mb_.get(), nb_}; }

// ---------------------------------------------------------------------------------------------
// host copies: asynchronous copies through pinned staging, one synchronisation per direction

char* CudaBackend::pinned(size_t bytes) const {
  if (pinned_bytes_ < bytes) {
    if (pinned_) SWSPH_CUDA(cudaFreeHost(pinned_));
    pinned_ = nullptr;
    pinned_bytes_ = 0;
    SWSPH_CUDA(cudaMallocHost(&pinned_, bytes));
    pinned_bytes_ = bytes;
  }
  return static_cast<char*>(pinned_);
}

namespace {
size_t staged_bytes(size_t n) { return (n + 15) & ~size_t(15); }
}  // namespace

void CudaBackend::read_state(ParticleState& o, const StateParts& parts) const {
  const LiveCounters k = live_counters();  // joins the side branch, synchronises
  const int n2 = std::min(std::max(k.n2, 0), cap2_);
  const int n3 = std::min(std::max(k.n3, 0), cap3_);
  const int ng = parts.ghosts ? std::min(std::max(k.n_ghosts, 0), capg_) : 0;
  const Fluid2D& f = f2_[cur2_];
  const Fluid3D& g = f3_[cur3_];
  size_t bytes = 0;
  visit_fields_2d([&](FieldInfo fi, auto*) {
    if (parts.fields_2d & field_bit(fi.index)) bytes += staged_bytes(size_t(n2) * fi.bytes);
  }, f);
  visit_fields_3d([&](FieldInfo fi, auto*) {
    if (parts.fields_3d & field_bit(fi.index)) bytes += staged_bytes(size_t(n3) * fi.bytes);
  }, g);
  if (parts.boundary) bytes += staged_bytes(size_t(nb_) * sizeof(float));
  bytes += staged_bytes(size_t(ng) * sizeof(Vec3));
  char* p = pinned(bytes + 16);
  size_t off = 0;
  auto stage = [&](const void* src, size_t nbytes) {
    if (nbytes) SWSPH_CUDA(cudaMemcpyAsync(p + off, src, nbytes, cudaMemcpyDeviceToHost, stream_));
    off += staged_bytes(nbytes);
  };
  visit_fields_2d([&](FieldInfo fi, auto* d) {
    if (parts.fields_2d & field_bit(fi.index)) stage(d, size_t(n2) * fi.bytes);
  }, f);
  visit_fields_3d([&](FieldInfo fi, auto* d) {
    if (parts.fields_3d & field_bit(fi.index)) stage(d, size_t(n3) * fi.bytes);
  }, g);
  if (parts.boundary) stage(mb_.get(), size_t(nb_) * sizeof(float));
  stage(ghost_x_.get(), size_t(ng) * sizeof(Vec3));
  SWSPH_CUDA(cudaStreamSynchronize(stream_));

  o.resize(n2, n3, parts.fields_2d, parts.fields_3d);
  // on the device where the 2D count can grow (live_counters above copied all the counters)
  o.n2_step = grow2_ ? pinned_counters_->n2_step : n2_;
  off = 0;
  auto take = [&](void* dst, size_t nbytes) {
    if (nbytes) std::memcpy(dst, p + off, nbytes);
    off += staged_bytes(nbytes);
  };
  visit_fields_2d([&](FieldInfo fi, auto& a) {
    if (parts.fields_2d & field_bit(fi.index)) take(a.data(), size_t(n2) * fi.bytes);
  }, o.f2);
  visit_fields_3d([&](FieldInfo fi, auto& a) {
    if (parts.fields_3d & field_bit(fi.index)) take(a.data(), size_t(n3) * fi.bytes);
  }, o.f3);
  o.boundary_mass.assign(parts.boundary ? size_t(nb_) : 0, 0.0f);
  if (parts.boundary) take(o.boundary_mass.data(), size_t(nb_) * sizeof(float));
  o.ghosts.resize(size_t(ng));
  take(o.ghosts.data(), size_t(ng) * sizeof(Vec3));
  o.counters = k;
}

void CudaBackend::write_state(const ParticleState& s) {
  check_state_fits(s, {cap2_, nb_, cap3_, capg_, !grow2_});
  join_side();
  // a restored state has no body stage of its own yet
  SWSPH_CUDA(cudaMemsetAsync(body_out_d_.get(), 0, kMaxBodies * sizeof(BodyShare), stream_));
  presorted_ = false;
  spawns_found_ = false;  // (a force pass's candidates belong to the state before)
  list_ready_ = false;
  velocity_done_ = false;
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  const Fluid2D& f = f2_[cur2_];
  const Fluid3D& g = f3_[cur3_];
  auto put = [&](void* dst, const void* src, size_t nbytes) {
    if (nbytes) SWSPH_CUDA(cudaMemcpy(dst, src, nbytes, cudaMemcpyHostToDevice));
  };
  visit_fields_2d([&](FieldInfo fi, auto* d, const auto& a) { put(d, a.data(), a.size() * fi.bytes); },
                  f, s.f2);
  visit_fields_3d([&](FieldInfo fi, auto* d, const auto& a) { put(d, a.data(), a.size() * fi.bytes); },
                  g, s.f3);
  put(mb_.get(), s.boundary_mass.data(), s.boundary_mass.size() * sizeof(float));
  put(ghost_x_.get(), s.ghosts.data(), s.ghosts.size() * sizeof(Vec3));
  DeviceCounters k{};
  k.live = s.counters;
  k.n2_step = s.step_count_2d();
  n2_ = k.n2_step;
  // the 3D grid's cell ranges are cleared from the cells of the last build: keep that count
  SWSPH_CUDA(cudaMemcpy(&k.n3_built, &counters_d_.get()->n3_built, sizeof(int),
                        cudaMemcpyDeviceToHost));
  put(counters_d_.get(), &k, sizeof k);
  // cudaMemcpy from pageable memory may return before the copy lands; the backend's stream is
  // non-blocking: nothing may run on it before the state is complete
  SWSPH_CUDA(cudaDeviceSynchronize());
}

LiveCounters CudaBackend::live_counters() const {
  join_side();
  if (!pinned_counters_)
    SWSPH_CUDA(cudaMallocHost(reinterpret_cast<void**>(&pinned_counters_), sizeof(DeviceCounters)));
  SWSPH_CUDA(cudaMemcpyAsync(pinned_counters_, counters_d_.get(), sizeof(DeviceCounters),
                             cudaMemcpyDeviceToHost, stream_));
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  return pinned_counters_->live;
}

bool CudaBackend::device_arrays(DeviceArrays* out) const {
  const Fluid2D& f = f2_[cur2_];
  const Fluid3D& g = f3_[cur3_];
  out->cuda_stream = stream_;
  out->n2 = int(count_2d());
  out->x2 = reinterpret_cast<const float*>(f.x);
  out->u2 = reinterpret_cast<const float*>(f.u);
  out->surface2 = reinterpret_cast<const float*>(f.s);
  out->depth2 = f.h;
  out->mass2 = f.m;
  out->id2 = f.id;
  out->capacity3 = cap3_;
  out->n3 = &counters_d_.get()->live.n3;
  out->x3 = reinterpret_cast<const float*>(g.x);
  out->v3 = reinterpret_cast<const float*>(g.v);
  out->id3 = g.id;
  out->capacity_ghosts = capg_;
  out->n_ghosts = &counters_d_.get()->live.n_ghosts;
  out->ghosts = reinterpret_cast<const float*>(ghost_x_.get());
  return true;
}

// ---------------------------------------------------------------------------------------------
// 2D shallow-water stages

// Cell keys of the current positions and their stable radix sort into keys2_[1], order2_[1]
// (the gather then writes the cell ranges of the other buffer set).
void CudaBackend::sort_keys_2d(cudaStream_t st, unsigned char* temp, size_t temp_bytes) {
  const int nc = c_.grid2d.num_buckets();
  DeviceCounters* kc = grow2_ ? counters_d_.get() : nullptr;
  SWSPH_LAUNCH2(st, k_keys_2d, cap2_, c_d_.get(), f2_[cur2_].x, cap2_,
                kc ? &kc->live.n2 : nullptr, kc ? &kc->n2_step : nullptr, keys2_[0].get(),
                order2_[0].get(), nc);
  size_t bytes = temp_bytes;
  SWSPH_CUDA(cuda::sort_cell_keys(sort2_, temp, bytes, keys2_[0].get(), keys2_[1].get(),
                                  order2_[0].get(), order2_[1].get(), cap2_, bits2_, st));
}

void CudaBackend::build_grid_2d() {
  if (cap2_ == 0) return;
  if (presorted_)
    join_side();  // the sort of these positions ran on the side branch after integrate_2d
  else
    sort_keys_2d(stream_, cub_temp_.get(), cub_temp_bytes_);
  presorted_ = false;
  const int other = cur2_ ^ 1;
  const int nc = c_.grid2d.num_buckets();
  SWSPH_LAUNCH2(stream_, k_gather_2d, std::max(cap2_, nc), f2_[cur2_], f2_[other],
                order2_[1].get(), keys2_[1].get(), cs2_[other].get(), ce2_[other].get(), nc);
  cur2_ = other;
}

void CudaBackend::boundary_mass_2d() {
  if (variable_smoothing(c_) && cap2_ > 0)
    SWSPH_LAUNCH2(stream_, k_support_guess, cap2_, c_d_.get(), f2_[cur2_]);
  if (nb_ == 0) return;
  SWSPH_LAUNCH_GROUP(k_boundary_mass, nb_, c_d_.get(), grid2d_view(), f2_[cur2_],
                     boundary_view());
}

void CudaBackend::density_2d() {
  if (cap2_ == 0) return;
  if (variable_smoothing(c_)) {
    SWSPH_CUDA(cudaMemsetAsync(support_bound_d_.get(), 0, sizeof(float), stream_));
    if (thread_2d_)
      SWSPH_LAUNCH(k_pass_2d_thread, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                   boundary_grid_view(), boundary_view(),
                   DensitySupportPass{support_bound_d_.get()});
    else
      SWSPH_LAUNCH_GROUP(k_density_support_2d, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                         boundary_grid_view(), boundary_view(), support_bound_d_.get());
    const int nc = c_.grid2d.num_buckets();
    SWSPH_LAUNCH2(stream_, k_bucket_reach, nc, grid2d_view(), f2_[cur2_].support, reach2_.get(),
                  nc);
    return;
  }
  if (thread_2d_)
    SWSPH_LAUNCH(k_pass_2d_thread, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                 boundary_grid_view(), boundary_view(), DensityPass{});
  else
    SWSPH_LAUNCH_GROUP(k_density_2d, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                       boundary_grid_view(), boundary_view());
}

void CudaBackend::forces_2d() {
  if (cap2_ == 0) return;
  // The group passes find the spawn candidates too where the spawn stage follows with these
  // accelerations: 3D capacity (the coupling stages run) and no bodies (bodies_2d adds their push
  // to the accelerations in between: step_sequence.h).
  spawns_found_ = spawn_in_forces_ && !thread_2d_ && cap3_ > 0 && bodies_host_.count == 0;
  if (variable_smoothing(c_) || c_.params.shock_alpha_2d > 0.0f) {
    GridView2D g = grid2d_view();
    g.reach = reach2_.get();  // (null with the fixed support)
    if (thread_2d_)
      SWSPH_LAUNCH(k_pass_2d_thread, cap2_, c_d_.get(), g, f2_[cur2_], boundary_grid_view(),
                   boundary_view(), GradhForcePass{support_bound_d_.get()});
    else if (spawns_found_)
      SWSPH_LAUNCH_GROUP(k_forces_2d_gradh_spawn, cap2_, c_d_.get(), g, f2_[cur2_],
                         boundary_grid_view(), boundary_view(), support_bound_d_.get(),
                         spawn_out());
    else
      SWSPH_LAUNCH_GROUP(k_forces_2d_gradh, cap2_, c_d_.get(), g, f2_[cur2_],
                         boundary_grid_view(), boundary_view(), support_bound_d_.get());
    return;
  }
  if (thread_2d_)
    SWSPH_LAUNCH(k_pass_2d_thread, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                 boundary_grid_view(), boundary_view(), ForcePass{});
  else if (spawns_found_)
    SWSPH_LAUNCH_GROUP(k_forces_2d_spawn, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                       boundary_grid_view(), boundary_view(), spawn_out());
  else
    SWSPH_LAUNCH_GROUP(k_forces_2d, cap2_, c_d_.get(), grid2d_view(), f2_[cur2_],
                       boundary_grid_view(), boundary_view());
}

// ---- bodies (bodies.h) ----

namespace {
__global__ void k_body_head(const SimConst* __restrict__ cp, Fluid2D f) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= step_count(f)) return;
  const SimConst& c = *cp;
  f.body_head[i] = body_head(*c.bodies, c.params.body_stiffness, f.x[i], f.s[i].y);
}

__global__ void k_body_gradient(const SimConst* __restrict__ cp, GridView2D g, Fluid2D fv) {
  const cuda::GroupIndex t = cuda::group_index<G>();
  const Fluid2D f = fv;
  if (t.item >= step_count(f)) return;
  const SimConst& c = *cp;
  const cuda::GroupNeighbors2D<G> fnb{g, f.x, c.support_2d, t};
  const BodyHeadField h = body_head_gradient(c, fnb, f, t.item, cuda::GroupSum<G>{t.mask});
  if (t.lane == 0) apply_body_head(c, f, t.item, h);
}

// kBodyBlocks blocks per body slot (the slots beyond the count leave at once, their count read
// on the device, so a captured graph serves any number of bodies): each block sums its
// particles' shares by a tree in shared memory and adds its sum to the body's (atomics: the
// force's last bits depend on the order, the particles do not).
constexpr int kBodyBlock = 256, kBodyBlocks = 64;
__global__ void k_body_forces(const SimConst* __restrict__ cp, Fluid2D f, BodyShare* out) {
  const int k = blockIdx.y;
  const SimConst& c = *cp;
  const BodySet& b = *c.bodies;
  if (k >= b.count) return;  // the whole block
  BodyShare acc{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 0.0f};
  const int n = step_count(f);
  for (int i = blockIdx.x * kBodyBlock + threadIdx.x; i < n; i += kBodyBlocks * kBodyBlock) {
    acc += body_share(b, k, c.params.rest_density, c.params.gravity, f.x[i],
                      f.body_total_head[i], f.m[i] * f.inv_rho[i], f.body_push[i]);
  }
  __shared__ BodyShare part[kBodyBlock];
  part[threadIdx.x] = acc;
  __syncthreads();
  for (int w = kBodyBlock / 2; w > 0; w /= 2) {
    if (int(threadIdx.x) < w) part[threadIdx.x] += part[threadIdx.x + w];
    __syncthreads();
  }
  if (threadIdx.x == 0) cuda::atomic_add_share(&out[k], part[0]);
}
}  // namespace

void CudaBackend::set_bodies(const BodySet& b) {
  bodies_host_ = b;
  // from pageable memory: the copy has taken bodies_host_ when it returns; in stream order, so
  // the next step (a replayed graph included) sees the new set
  SWSPH_CUDA(cudaMemcpyAsync(bodies_d_.get(), &bodies_host_, sizeof(BodySet),
                             cudaMemcpyHostToDevice, stream_));
}

void CudaBackend::bodies_2d() {
  // the step's totals start here (the 2D walls and the 3D collisions add to them later)
  SWSPH_CUDA(cudaMemsetAsync(body_out_d_.get(), 0, kMaxBodies * sizeof(BodyShare), stream_));
  if (cap2_ == 0) return;
  const Fluid2D& f = f2_[cur2_];
  SWSPH_LAUNCH2(stream_, k_body_head, cap2_, c_d_.get(), f);
  SWSPH_LAUNCH_GROUP(k_body_gradient, cap2_, c_d_.get(), grid2d_view(), f);
  k_body_forces<<<dim3(kBodyBlocks, kMaxBodies), kBodyBlock, 0, stream_>>>(c_d_.get(), f,
                                                                          body_out_d_.get());
  check_launch("launch of k_body_forces");
}

void CudaBackend::body_forces(BodyShare* out, int count) const {
  if (count <= 0) return;
  SWSPH_CUDA(cudaStreamSynchronize(stream_));
  SWSPH_CUDA(cudaMemcpy(out, body_out_d_.get(), size_t(std::min(count, kMaxBodies)) * sizeof(BodyShare),
                        cudaMemcpyDeviceToHost));
}

void CudaBackend::integrate_2d() {
  if (cap2_ == 0) return;
  SWSPH_LAUNCH2(stream_, k_integrate_2d, cap2_, c_d_.get(), f2_[cur2_], counters_d_.get(),
                body_out_d_.get());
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

// ---------------------------------------------------------------------------------------------
// water queries on the device (src/core/queries.h): a grid of the current 2D positions of its
// own (the step's grid is of the positions before integrate_2d moved them, and the next step's
// sort may be pending on the side branch), then one thread per point

namespace {
__global__ void k_query_gather(Fluid2D s, const int* __restrict__ order,
                               const unsigned* __restrict__ keys, Fluid2D q, int* cs, int* ce,
                               int nc) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int n = step_count(s);
  if (k < nc) cuda::contiguous_range(keys, n, k, nc, cs, ce);
  if (k >= n) return;
  const int j = order[k];
  q.x[k] = s.x[j];
  q.u[k] = s.u[j];
  q.m[k] = s.m[j];
  q.rho[k] = s.rho[j];
}

// Point i: xz[2i], xz[2i + 1], or node (i mod nx, i / nx) of a height field where xz is null.
__global__ void k_sample_water(const SimConst* __restrict__ cp, GridView2D qg, Fluid2D q,
                               GridView2D bg, Boundary2D b, const float* __restrict__ xz, long n,
                               int nx, int nz, WaterSample* out) {
  const long i = long(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const SimConst& c = *cp;
  const Vec2 p = xz ? Vec2{xz[2 * i], xz[2 * i + 1]}
                    : height_field_node(c, nx, nz, int(i % nx), int(i / nx));
  const GridNeighbors2D nb{qg, q.x, c.support_2d}, bnb{bg, b.x, c.support_2d};
  out[i] = sample_water_at(c, nb, q, bnb, b, p);
}
}  // namespace

void CudaBackend::sample_on_device(const float* xz, long n, int nx, int nz, WaterSample* out) const {
  if (n <= 0) return;
  join_side();
  const int nc = c_.grid2d.num_buckets();
  if (q_x_.size() < size_t(std::max(cap2_, 1))) {
    const size_t m = size_t(std::max(cap2_, 1));
    q_keys_[0].allocate(m);
    q_keys_[1].allocate(m);
    q_order_[0].allocate(m);
    q_order_[1].allocate(m);
    q_x_.allocate(m);
    q_u_.allocate(m);
    q_m_.allocate(m);
    q_rho_.allocate(m);
    q_cs_.allocate(size_t(nc));
    q_ce_.allocate(size_t(nc));
  }
  Fluid2D q{};
  q.x = q_x_.get();
  q.u = q_u_.get();
  q.m = q_m_.get();
  q.rho = q_rho_.get();
  // every live 2D particle: where the count can grow, the live count on the device
  const int* n_live = grow2_ ? &counters_d_.get()->live.n2 : nullptr;
  q.n = cap2_;
  q.n_step = n_live;
  if (cap2_ > 0) {
    k_keys_2d<<<cuda::blocks_for(cap2_, block2_), block2_, 0, stream_>>>(
        c_d_.get(), f2_[cur2_].x, cap2_, n_live, nullptr, q_keys_[0].get(), q_order_[0].get(),
        nc);
    check_launch("launch of k_keys_2d (queries)");
    size_t bytes = cub_temp_bytes_;
    SWSPH_CUDA(cuda::sort_cell_keys(sort2_, cub_temp_.get(), bytes, q_keys_[0].get(),
                                    q_keys_[1].get(), q_order_[0].get(), q_order_[1].get(), cap2_,
                                    bits2_, stream_));
    Fluid2D from = f2_[cur2_];
    from.n_step = n_live;
    SWSPH_LAUNCH2(stream_, k_query_gather, std::max(cap2_, nc), from, q_order_[1].get(),
                  q_keys_[1].get(), q, q_cs_.get(), q_ce_.get(), nc);
  }
  const GridView2D qg{c_.grid2d, q_cs_.get(), q_ce_.get()};
  SWSPH_LAUNCH(k_sample_water, n, c_d_.get(), qg, q, boundary_grid_view(), boundary_view(), xz, n,
               nx, nz, out);
}

bool CudaBackend::sample_water_device(const float* xz, size_t n, WaterSample* out) const {
  sample_on_device(xz, long(n), 0, 0, out);
  return true;
}

bool CudaBackend::height_field_device(int nx, int nz, WaterSample* out) const {
  sample_on_device(nullptr, long(nx) * long(nz), nx, nz, out);
  return true;
}

}  // namespace swsph
