// The CUDA backend: device buffers for every particle array, thin kernels over the shared
// per-particle functions of src/core, neighbour search by a CUB radix sort on the cell index,
// particle counts in device memory (kernels run over capacity and read them), so that a step
// needs no host synchronisation and is captured once as a CUDA graph and replayed (docs/cuda.md).
//
// This header is internal (src/); it includes cuda_runtime.h but no CUB or device code, so plain
// C++ files (the tests) can include it.
#pragma once
#include <cuda_runtime.h>

#include <string>
#include <vector>

#include "../core/backend.h"
#include "../core/bookkeeping.h"
#include "../core/coupling.h"
#include "../core/step_sequence.h"
#include "../core/shallow_water.h"
#include "cuda_sort.h"

namespace swsph {

// A PBF neighbour list entry: the neighbour's index less the particle's, within
// +-kNeighborOffsetReach (cuda_backend_pbf.cu).
using NeighborOffset = short;
constexpr int kNeighborOffsetReach = 32767;

namespace cuda {
struct PbfListArgs;  // the PBF passes' grid and neighbour list (cuda_backend_pbf.cu)
// Where a step's spawns are found (cuda_spawn.cuh): each 2D slot's flag (1: it spawns) and, for
// those, the new 3D particle's position and velocity.
struct SpawnCandidates {
  int* flag;
  Vec3* x;
  Vec3* v;
};
}  // namespace cuda

// Every CUDA call goes through this: a failure throws swsph::Error naming the call and place.
[[noreturn]] void cuda_fail(cudaError_t e, const char* call, const char* file, int line);
inline void cuda_check(cudaError_t e, const char* call, const char* file, int line) {
  if (e != cudaSuccess) cuda_fail(e, call, file, line);
}
#define SWSPH_CUDA(call) ::swsph::cuda_check((call), #call, __FILE__, __LINE__)
// cudaMalloc failed: the error names the size asked for and the device's free memory.
[[noreturn]] void cuda_fail_alloc(cudaError_t e, size_t bytes);

// While set, every DeviceArray allocation adds its bytes here (CudaBackend::upload counts its
// memory by kind with CountBytes).
inline thread_local size_t* alloc_tally = nullptr;
struct CountBytes {
  size_t* previous;
  explicit CountBytes(size_t* into) : previous(alloc_tally) { alloc_tally = into; }
  ~CountBytes() { alloc_tally = previous; }
  CountBytes(const CountBytes&) = delete;
  CountBytes& operator=(const CountBytes&) = delete;
};

// Owning device allocation (cudaMalloc), sized once; never resized inside a step.
template <class T>
class DeviceArray {
 public:
  DeviceArray() = default;
  DeviceArray(const DeviceArray&) = delete;
  DeviceArray& operator=(const DeviceArray&) = delete;
  ~DeviceArray() { release(); }
  void resize(size_t n) { allocate(n); }  // the field table's storage interface (fields.h)
  void allocate(size_t n) {
    release();
    n_ = n;
    if (!n) return;
    const cudaError_t e = cudaMalloc(reinterpret_cast<void**>(&p_), n * sizeof(T));
    if (e != cudaSuccess) {
      p_ = nullptr;
      n_ = 0;
      cuda_fail_alloc(e, n * sizeof(T));
    }
    if (alloc_tally) *alloc_tally += n * sizeof(T);
  }
  void release() {
    if (p_) cudaFree(p_);  // no throw from destructors
    p_ = nullptr;
    n_ = 0;
  }
  T* get() const { return p_; }
  T* data() const { return p_; }
  size_t size() const { return n_; }

 private:
  T* p_ = nullptr;
  size_t n_ = 0;
};

// The live counts and counters (bookkeeping.h), in device memory, and the GPU's own count.
struct DeviceCounters {
  LiveCounters live;
  int n3_built;    // 3D particles at the last 3D grid build (their cells are cleared next time)
  int n2_step;     // the 2D particles of this step (live.n2 at its 2D sort; Fluid2D::n_step)
  int n2_landing;  // where this step's landings append: live.n2 after its splits (k_delete_flags)
  unsigned ticket;  // blocks done of the kernel running cuda::last_block (0 between kernels)
};

struct CudaOptions {
  int device = -1;                // the CUDA device (-1: the thread's current one)
  cudaStream_t stream = nullptr;  // the caller's stream; null: the backend creates its own
  bool graph = true;              // capture the step once, replay it (SWSPH_CUDA_GRAPH=0: off)
};

class CudaBackend final : public Backend {
 public:
  explicit CudaBackend(const CudaOptions& opt = CudaOptions{});
  ~CudaBackend() override;

  std::string name() const override { return "cuda"; }
  std::string device_name() const override;

  void upload(const InitialState& s, const SimConst& c) override;
  void set_constants(const SimConst& c) override;
  void read_state(ParticleState& out, const StateParts& parts) const override;
  void write_state(const ParticleState& s) override;
  LiveCounters live_counters() const override;
  // where dry landings can add 2D particles, the live count is on the device: a synchronisation
  long count_2d() const override { return grow2_ ? live_counters().n2 : n2_; }
  long capacity_2d() const override { return cap2_; }
  long count_boundary() const override { return nb_; }

  void build_grid_2d() override;
  void boundary_mass_2d() override;
  void density_2d() override;
  void forces_2d() override;
  void integrate_2d() override;
  void split_2d() override;

  void spawn_3d() override;
  void delete_and_couple() override;

  void pbf_predict() override;
  void build_grid_3d() override;
  void pbf_iterate() override;
  void pbf_finalize() override;

  void ghosts() override;
  void emit_3d(const std::vector<Vec3>& x, const std::vector<Vec3>& v) override;
  void set_bodies(const BodySet& b) override;
  void bodies_2d() override;
  void body_forces(BodyShare* out, int count) const override;
  bool sample_water_device(const float* xz, size_t n, WaterSample* out) const override;
  bool height_field_device(int nx, int nz, WaterSample* out) const override;

  void stage_done(int stage) override;
  void run_step(const std::function<void()>& sequence) override;
  int enter_device() const override;
  void leave_device(int previous) const noexcept override;
  bool stage_timers_available() const override { return !graph_on_; }
  MemoryUse memory_use() const override { return memory_; }
  void timer_begin(int stage) override;
  void timer_end(int stage) override;
  std::vector<double> stage_seconds() const override;
  void reset_timers() override;
  bool device_arrays(DeviceArrays* out) const override;

  // ---- embedding ----
  cudaStream_t stream() const { return stream_; }
  bool graph_enabled() const { return graph_on_; }
  // Nodes of the captured step graph (0 before the first captured step or with graphs off).
  size_t graph_nodes() const { return graph_nodes_; }

 private:
  struct GraphEntry {
    int pre_state, post_state;
    cudaGraphExec_t exec;
  };
  // Host-side buffer choices a captured step depends on: the current 2D and 3D sets and, per 3D
  // set, whether its p and dp views are swapped (an iteration writes the corrected positions
  // into the dp buffer, then the two trade places).
  int buffer_state() const {
    return cur2_ | (cur3_ << 1) | (pswap_[0] << 2) | (pswap_[1] << 3) | (int(presorted_) << 4);
  }
  void set_buffer_state(int s);
  void swap_p_dp(int set);
  // Side branch (graph mode only): the side work that step_sequence.h declares (the ghosts after
  // density_2d, the next step's 2D sort after integrate_2d) runs on a second stream from the
  // stage it follows; the branch joins the main stream at the end of the step and before any
  // host read.
  cudaStream_t work_stream(bool side) const { return side && side_on_ ? side_ : stream_; }
  void fork_side(cudaEvent_t after);
  void join_side() const;
  void drop_graphs();
  void sort_keys_2d(cudaStream_t st, unsigned char* temp, size_t temp_bytes);
  void poll_timers(bool wait);
  void check_launch(const char* kernel) const;
  GridView2D grid2d_view() const;
  GridView2D boundary_grid_view() const;
  GridView3D grid3d_view() const;
  Boundary2D boundary_view() const;
  // pinned host staging of at least `bytes`, reused between calls
  char* pinned(size_t bytes) const;

  cudaStream_t stream_ = nullptr;
  bool own_stream_ = false;
  cudaStream_t side_ = nullptr;
  bool side_on_ = false;
  mutable bool side_pending_ = false;
  cudaEvent_t ev_side_[kNumSideWork]{};  // where each kind of side work may start
  mutable bool side_ready_[kNumSideWork]{};  // its event was recorded in this step
  cudaEvent_t ev_join_ = nullptr;
  DeviceArray<unsigned char> cub_temp_side_;
  bool graph_on_ = true;
  // One thread per particle, else a group of kSumLanes, in the variable support's 2D density
  // and force passes (cuda_backend.cu) and in the 3D neighbour passes (cuda_backend_pbf.cu):
  // chosen at upload by the capacities (kThread2DFrom, kThread3DFrom: the scale_1m scene's,
  // where one thread a particle ran 1.34x faster on an H200, docs/cuda.md), or forced by
  // SWSPH_CUDA_THREAD_2D / SWSPH_CUDA_THREAD_3D = 1 or 0 (force_*: -1 where not set).
  static constexpr long kThread2DFrom = 1000000;
  static constexpr long kThread3DFrom = 500000;
  int force_thread_2d_ = -1, force_thread_3d_ = -1;
  bool thread_2d_ = false;
  bool thread_3d_ = false;
  // Threads a block of the kernels over the 3D capacity (SWSPH_LAUNCH3): cuda::kBlock3 (one
  // warp, so a live prefix of 10^4 spreads over the SMs), cuda::kBlock3Wide with the one-thread
  // 3D passes (thread_3d_: from kThread3DFrom on), where one-warp blocks ran at 11 to 13% of the
  // SMs' warps (ncu, scale_4m).
  int block3_ = 0;
  // Threads a block of the 2D layer's one-thread kernels without shared partials (SWSPH_LAUNCH2):
  // cuda::kBlock, cuda::kBlock2Wide with the one-thread 2D passes (thread_2d_: from
  // kThread2DFrom 2D slots on), where blocks of 64 threads held those kernels near 50 us each at
  // 5M slots, however little each thread did (ncu, scale_4m, H200: the blocks' launch, not the
  // bytes, bound them; docs/cuda.md).
  int block2_ = 0;
  bool capturing_ = false;
  int device_ = 0;
  int sms_ = 1;  // the device's multiprocessors (the sorts' tiles, cuda_sort.h)

  SimConst c_{};                // host copy (terrain.map points at the device height map)
  DeviceArray<SimConst> c_d_;   // the same on the device, passed to every kernel by pointer
  DeviceArray<float> height_map_;

  // 2D fluid, double-buffered: the grid build gathers set cur2_ into the other one. The arrays
  // hold cap2_ entries; where that is more than the count (grow2_: dry landings can add 2D
  // particles) the count lives on the device and n2_ is the one of the last write_state.
  int n2_ = 0, cap2_ = 0, cur2_ = 0;
  bool grow2_ = false;
  Fluid2D f2_[2]{};
  Fluid2DArrays<DeviceArray> a2_[2];
  DeviceArray<unsigned> keys2_[2];
  DeviceArray<int> order2_[2];
  DeviceArray<int> cs2_[2], ce2_[2];  // cell ranges of the 2D fluid, one per buffer set
  bool presorted_ = false;           // keys2_[1], order2_[1] hold the sort of the current x
  int bits2_ = 1;                // radix-sort bits covering the 2D cell count
  cuda::SortTile sort2_ = cuda::SortTile::kCub;  // the 2D sorts' tile (cuda_sort.h)

  // boundary particles (sorted by cell once, at upload)
  int nb_ = 0;
  DeviceArray<Vec2> xb_;
  DeviceArray<float> mb_;
  DeviceArray<int> csb_, ceb_;

  // 3D fluid, double-buffered, sized to capacity
  int cap3_ = 0, cur3_ = 0;
  MemoryUse memory_;  // counted by kind at upload
  Fluid3D f3_[2]{};
  Fluid3DArrays<DeviceArray> a3_[2];
  DeviceArray<unsigned> keys3_[2];
  DeviceArray<int> order3_[2];
  DeviceArray<int> cs3_, ce3_;
  DeviceArray<Vec3> p0_3_;  // predicted positions at the grid build (the neighbour search's)
  DeviceArray<unsigned> cell3_;  // cell of each sorted particle at the last build
  int pswap_[2] = {0, 0};
  static constexpr int kListK = 64;  // neighbours kept per particle in the list (more: grid walk)
  DeviceArray<int> nbr_cnt_;
  DeviceArray<NeighborOffset> nbr_idx_;  // j - i (cuda_backend_pbf.cu, PbfListArgs)
  int list_reach_ = kNeighborOffsetReach;  // SWSPH_CUDA_LIST_REACH=r keeps less (tests)
  cuda::PbfListArgs pbf_list_args() const;  // the step's grid over p0 and its list
  DeviceArray<Vec3> bgrad3_;  // solids' part of grad C_i, density pass -> correction pass
  bool list_ready_ = false;  // the list holds this step's neighbours
  // The iterations since the last prediction; the step's last one (pbf_iterations) also takes
  // the velocities (velocity_done_), so that pbf_finalize does not launch a pass for them.
  int iterations_done_ = 0;
  bool velocity_done_ = false;
  int bits3_ = 1;
  cuda::SortTile sort3_ = cuda::SortTile::kCub;

  // coupling scratch
  DeviceArray<int> spawn_flag_, spawn_slot_;
  DeviceArray<Vec3> spawn_x_, spawn_v_;
  cuda::SpawnCandidates spawn_out() const {
    return {spawn_flag_.get(), spawn_x_.get(), spawn_v_.get()};
  }
  // This step's force pass found the spawn candidates (forces_2d; spawn_3d then takes them; a
  // state written in between, write_state or upload, clears it)
  bool spawns_found_ = false;
  bool spawn_in_forces_ = true;  // SWSPH_CUDA_SPAWN_IN_FORCES=0: the spawn stage's kernel (tests)
  DeviceArray<Vec3> emit_x_, emit_v_;  // an emission's particles (grown on demand)
  DeviceArray<BodySet> bodies_d_;      // the bodies the kernels see (SimConst::bodies)
  BodySet bodies_host_{};              // its host copy (the source of the last upload)
  DeviceArray<BodyShare> body_out_d_;  // each body's totals of the last body stage
  DeviceArray<float> support_bound_d_;  // the largest 2D support of the last density pass
  DeviceArray<float> reach2_;           // per bucket: the largest support (GridView2D::reach)
  // water queries: their own grid of the current 2D positions (allocated by the first query)
  mutable DeviceArray<unsigned> q_keys_[2];
  mutable DeviceArray<int> q_order_[2], q_cs_, q_ce_;
  mutable DeviceArray<Vec2> q_x_, q_u_;
  mutable DeviceArray<float> q_m_, q_rho_;
  void sample_on_device(const float* xz, long n, int nx, int nz, WaterSample* out) const;
  DeviceArray<unsigned long long> keep3_, keep_slot3_;  // stay and land flags, their prefix counts
  DeviceArray<int> del_nn_;      // 2D neighbours of each deleted 3D particle (0: kept)
  DeviceArray<DeletionGain> gain2_;  // eq. 14 shares gathered by each 2D particle (zero between steps)
  DeviceArray<int> ghost_count_, ghost_offset_;
  int capg_ = 0;
  DeviceArray<Vec3> ghost_x_;

  // counters and CUB temporary storage (sized once for every CUB call of the step)
  DeviceArray<DeviceCounters> counters_d_;
  DeviceArray<unsigned char> cub_temp_;
  size_t cub_temp_bytes_ = 0;

  // pinned staging for read_state() and live_counters(), allocated on first use
  mutable void* pinned_ = nullptr;
  mutable size_t pinned_bytes_ = 0;
  mutable DeviceCounters* pinned_counters_ = nullptr;

  // stage timers: pairs of events, resolved without blocking when they complete
  struct TimerPair {
    cudaEvent_t begin, end;
    int stage;
  };
  std::vector<TimerPair> timer_free_, timer_pending_;
  TimerPair timer_open_[kNumStages]{};
  bool timer_is_open_[kNumStages]{};
  mutable std::vector<double> seconds_ = std::vector<double>(kNumStages, 0.0);

  // captured steps, keyed by the buffer state at the start of the step
  std::vector<GraphEntry> graphs_;
  size_t graph_nodes_ = 0;
};

}  // namespace swsph
