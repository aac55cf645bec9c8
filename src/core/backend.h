// The one kernel interface both backends implement. Each method is a stage of the step; the step
// sequence that calls them is written once (step_sequence.cpp). A backend owns the particle
// arrays in its memory (host vectors or device buffers) and runs the shared per-particle
// functions of src/core over them.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "sim_const.h"
#include "swsph/solver.hpp"

namespace swsph {

// Host-side initial state, built from the scene by initial_state.cpp.
struct InitialState {
  std::vector<Vec2> x2, u2;
  std::vector<float> m2;
  std::vector<Vec2> boundary;
  std::vector<Vec3> x3, v3;
  std::vector<float> height_map;  // samples the TerrainView of SimConst refers to
};

enum Stage : int {
  kGrid2D, kBoundary2D, kDensity2D, kForces2D, kIntegrate2D, kSpawn,
  kPredict3D, kGrid3D, kIterate3D, kFinalize3D, kDeleteCouple, kGhosts, kNumStages
};
const char* stage_name(int stage);

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual std::string device_name() const = 0;

  // Takes the initial particles and constants; sizes every buffer once (3D and ghost arrays at
  // their capacities): nothing is allocated per step.
  virtual void upload(const InitialState& s, const SimConst& c) = 0;
  // Host copy of the particle arrays.
  virtual void download(Snapshot& out) const = 0;
  // Live counts and cumulative counters (may synchronise with a device).
  virtual Counters counters() const = 0;

  // 2D shallow-water layer (SPEC 1)
  virtual void build_grid_2d() = 0;     // sort 2D particles by cell, find cell ranges
  virtual void boundary_mass_2d() = 0;  // boundary particle masses from the water near them
  virtual void density_2d() = 0;        // h_prev = h, s_prev = s; density, depth (eq. 3), surface
  virtual void forces_2d() = 0;         // acceleration (eq. 5)
  virtual void integrate_2d() = 0;      // velocity, speed clamp, position, wall contact

  // 2D -> 3D (SPEC 3) and 3D -> 2D (SPEC 4)
  virtual void spawn_3d() = 0;          // eq. 6 to 13, appended in 2D-particle order
  virtual void delete_and_couple() = 0; // deletion test, eq. 14, stable compaction

  // Position Based Fluids (SPEC 2)
  virtual void pbf_predict() = 0;       // v += dt g, p = x + dt v
  virtual void build_grid_3d() = 0;     // sort 3D particles by the cell of p
  virtual void pbf_iterate() = 0;       // one iteration: density, lambda, correction, collisions
  virtual void pbf_finalize() = 0;      // v = (p - x)/dt, vorticity confinement, XSPH, x = p

  // Rendering support (SPEC 5)
  virtual void ghosts() = 0;            // eq. 15 into the ghost array

  // Runs one step's sequence. The CUDA backend may capture it once as a graph and replay it.
  virtual void run_step(const std::function<void()>& sequence) { sequence(); }
  // Stage timers, accumulated seconds per stage (host clock on the CPU, events on a GPU).
  virtual void timer_begin(int stage) = 0;
  virtual void timer_end(int stage) = 0;
  virtual std::vector<double> stage_seconds() const = 0;
  virtual void reset_timers() = 0;
};

}  // namespace swsph
