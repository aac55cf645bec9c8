// The CPU reference backend: host vectors laid out by the field table (fields.h), OpenMP loops
// over the shared per-particle functions.
#pragma once
#include <chrono>
#include <vector>

#include "../core/backend.h"
#include "../core/coupling.h"
#include "../core/host_grid.h"
#include "../core/shallow_water.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace swsph {

// The calling thread's number in an OpenMP team, and the most threads a team has.
inline int thread_index() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int thread_count() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

class CpuBackend final : public Backend {
 public:
  std::string name() const override { return "cpu"; }
  std::string device_name() const override;

  void upload(const InitialState& s, const SimConst& c) override;
  void set_constants(const SimConst& c) override;
  void read_state(ParticleState& out, const StateParts& parts) const override;
  void write_state(const ParticleState& s) override;
  LiveCounters live_counters() const override { return counters_; }
  long count_2d() const override { return counters_.n2; }
  long capacity_2d() const override { return cap2_; }
  long count_boundary() const override { return long(xb_.size()); }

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

  void timer_begin(int stage) override;
  void timer_end(int stage) override;
  std::vector<double> stage_seconds() const override { return seconds_; }
  MemoryUse memory_use() const override;
  void emit_3d(const std::vector<Vec3>& x, const std::vector<Vec3>& v) override;
  void set_bodies(const BodySet& b) override;
  void bodies_2d() override;
  void body_forces(BodyShare* out, int count) const override;
  void reset_timers() override { seconds_.assign(kNumStages, 0.0); }

  // Views over the arrays, for the per-particle functions (and for tests).
  Fluid2D fluid2d() { return f2_.view(n2_); }
  Boundary2D boundary2d() { return {xb_.data(), mb_.data(), int(xb_.size())}; }
  Fluid3D fluid3d() { return f3_.view(counters_.n3, cap3_); }
  GridView2D grid2d_view() const;
  GridView2D boundary_grid_view() const;
  GridView3D grid3d_view() const;
  const SimConst& sim() const { return c_; }

 private:
  SimConst c_{};
  // 2D fluid: the arrays hold cap2_ entries, the first counters_.n2 live; n2_ are this step's
  // (a dry landing appends after the step's 2D stages)
  int n2_ = 0, cap2_ = 0;
  bool grow2_ = false;  // the capacity leaves room for landings
  Fluid2DArrays<HostVector> f2_;
  HostGrid grid2_;
  // fluid neighbour lists recorded by density_2d, replayed by forces_2d (one buffer per thread)
  std::vector<std::vector<int>> nb_lists_;
  std::vector<int> nb_thread_, nb_begin_, nb_count_;
  // the largest support of the last density pass (variable smoothing length): bounds the force
  // pass's pairs (the largest possible until a density pass has run)
  float support_bound_ = 1e30f;
  // boundary (sorted by cell at setup)
  std::vector<Vec2> xb_;
  std::vector<float> mb_;
  std::vector<int> cs_b_, ce_b_;
  // 3D fluid, sized to capacity at upload (PBF stages: cpu_pbf.cpp)
  int cap3_ = 0;
  Fluid3DArrays<HostVector> f3_;
  HostGrid grid3_;
  // PBF neighbour lists (compressed rows over the sorted 3D particles, built by build_grid_3d
  // from the predicted positions and kept for the step's iterations and finalize; the search
  // writes fixed-stride rows into nb_rows3_ first)
  std::vector<int> nb_start3_, nb_index3_, nb_rows3_, nb_count3_;
  std::vector<float> nb_gfac3_;  // per-pair kernel gradient factors, density -> correction pass
  int nb_stride3_ = 48;
  std::vector<Vec3> bgrad3_;  // solids' part of grad C_i, density pass -> correction pass
  void build_neighbors_3d();
  // spawning / deletion scratch (coupling stages: cpu_coupling.cpp)
  std::vector<int> spawn_flag_, spawn_slot_;
  std::vector<int> delete_flag_;
  std::vector<Vec3> spawn_x_, spawn_v_;  // candidate of each 2D particle (valid where flagged)
  std::vector<DeletionGain> gain_;       // eq. 14 shares gathered by each 2D particle
  std::vector<int> ghost_count_, ghost_offset_;
  // ghosts
  std::vector<Vec3> ghosts_;
  // terrain height map samples (SimConst::terrain.map points here)
  std::vector<float> height_map_;
  LiveCounters counters_{};
  // bodies (bodies.h): the set the steps see and what each got in the last step
  BodySet bodies_{};
  std::vector<BodyShare> body_totals_;
  // A loop's shares of the bodies (integrate_2d's wall pushes, the PBF collisions' impacts),
  // summed per thread in particle order (body_sums_[thread][body]), then over the threads in
  // order into body_totals_; kept between steps (no allocation on the step's path).
  std::vector<std::vector<BodyShare>> body_sums_;
  void clear_body_sums();
  void add_body_sums();
  // timers
  std::vector<double> seconds_ = std::vector<double>(kNumStages, 0.0);
  std::chrono::steady_clock::time_point t0_[kNumStages];
};

}  // namespace swsph
