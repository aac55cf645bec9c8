// The CPU reference backend: host vectors, OpenMP loops over the shared per-particle functions.
#pragma once
#include <chrono>
#include <vector>

#include "../core/backend.h"
#include "../core/particles3d.h"
#include "../core/shallow_water.h"
#include "host_grid.h"

namespace swsph {

class CpuBackend final : public Backend {
 public:
  std::string name() const override { return "cpu"; }
  std::string device_name() const override;

  void upload(const InitialState& s, const SimConst& c) override;
  void download(Snapshot& out) const override;
  Counters counters() const override;

  void build_grid_2d() override;
  void boundary_mass_2d() override;
  void density_2d() override;
  void forces_2d() override;
  void integrate_2d() override;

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
  void reset_timers() override { seconds_.assign(kNumStages, 0.0); }

  // Views over the arrays, for the per-particle functions (and for tests).
  Fluid2D fluid2d();
  Boundary2D boundary2d();
  Fluid3D fluid3d();
  GridView2D grid2d_view() const;
  GridView2D boundary_grid_view() const;
  GridView3D grid3d_view() const;
  const SimConst& sim() const { return c_; }

 private:
  SimConst c_{};
  // 2D fluid
  std::vector<Vec2> x2_, u2_, a2_;
  std::vector<float> m2_, rho2_, h2_, hprev2_;
  std::vector<Vec3> s2_, sprev2_;
  std::vector<int> id2_;
  HostGrid grid2_;
  // fluid neighbour lists recorded by density_2d, replayed by forces_2d (one buffer per thread)
  std::vector<std::vector<int>> nb_lists_;
  std::vector<int> nb_thread_, nb_begin_, nb_count_;
  // boundary (sorted once at upload)
  std::vector<Vec2> xb_;
  std::vector<float> mb_;
  HostGrid gridb_;
  // 3D fluid, sized to capacity at upload (PBF stages: cpu_pbf.cpp)
  std::vector<Vec3> x3_, v3_, p3_, dp3_, omega3_;
  std::vector<float> lambda3_, rho3_;
  std::vector<int> id3_;
  int n3_ = 0;
  int next_id3_ = 0;
  HostGrid grid3_;
  // PBF neighbour lists (compressed rows over the sorted 3D particles, built by build_grid_3d
  // from the predicted positions and kept for the step's iterations and finalize; the search
  // writes fixed-stride rows into nb_rows3_ first)
  std::vector<int> nb_start3_, nb_index3_, nb_rows3_, nb_count3_;
  std::vector<float> nb_gfac3_;  // per-pair kernel gradient factors, density -> correction pass
  int nb_stride3_ = 48;
  std::vector<Vec3> bgrad3_;  // solids' part of grad C_i, density pass -> correction pass
  std::vector<int> sort_scratch_id3_;  // for reordering the ids by cell
  void build_neighbors_3d();
  // spawning / deletion scratch (coupling stages: cpu_coupling.cpp)
  std::vector<int> spawn_flag_, spawn_slot_;
  std::vector<int> delete_flag_;
  std::vector<Vec3> spawn_x_, spawn_v_;  // candidate of each 2D particle (valid where flagged)
  std::vector<Vec2> gain_p_;             // eq. 14 momentum gathered by each 2D particle
  std::vector<float> gain_m_;            // mass gathered (conserving mode)
  std::vector<int> ghost_count_, ghost_offset_;
  // ghosts
  std::vector<Vec3> ghosts_;
  int n_ghosts_ = 0;
  // terrain height map samples (SimConst::terrain.map points here)
  std::vector<float> height_map_;
  Counters counters_{};
  // timers
  std::vector<double> seconds_ = std::vector<double>(kNumStages, 0.0);
  std::chrono::steady_clock::time_point t0_[kNumStages];

  template <class T>
  void permute(std::vector<T>& a, const std::vector<int>& order, size_t n);
};

}  // namespace swsph
