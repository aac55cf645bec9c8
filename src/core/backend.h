// The one kernel interface both backends implement. Each stage method is a stage of the step;
// the step sequence that calls them, and what of it may overlap on a GPU, is written once
// (step_sequence.h). A backend owns the particle arrays in its memory (host vectors or device
// buffers, laid out by the field table of fields.h) and runs the shared per-particle functions of
// src/core over them. The core knows the backends only through the factory table (src/backends.cpp).
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sim_const.h"
#include "state.h"
#include "swsph/solver.hpp"

namespace swsph {

// Host-side initial state, built from the scene by make_initial_state (setup.cpp).
struct InitialState {
  std::vector<Vec2> x2, u2;
  std::vector<float> m2;
  std::vector<Vec2> boundary;                 // sorted by 2D cell
  std::vector<int> boundary_cell_start;       // its cell ranges (grid.h), one per 2D cell
  std::vector<int> boundary_cell_end;
  std::vector<int> boundary_file_slot;        // each one's slot in a state file (setup.cpp)
  std::vector<Vec3> x3, v3;
  std::vector<float> height_map;  // samples the TerrainView of SimConst refers to
  int capacity_2d = 0;            // entries of the 2D arrays, at least x2.size() (capacity_2d)
};

enum Stage : int {
  kGrid2D, kBoundary2D, kDensity2D, kForces2D, kIntegrate2D, kSpawn,
  kPredict3D, kGrid3D, kIterate3D, kFinalize3D, kDeleteCouple, kGhosts, kBodies2D, kSplit2D,
  kNumStages
};
const char* stage_name(int stage);

// MemoryUse from the bytes of each kind: b2 over n2 2D particles, b3 over a 3D capacity of cap3.
inline MemoryUse memory_use_of(size_t b2, long n2, size_t b3, long cap3, size_t grids,
                               size_t other) {
  MemoryUse m;
  m.bytes_per_2d = n2 > 0 ? double(b2) / double(n2) : 0.0;
  m.bytes_per_3d = cap3 > 0 ? double(b3) / double(cap3) : 0.0;
  m.grids = grids;
  m.other = other;
  m.total = b2 + b3 + grids + other;
  return m;
}

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  virtual std::string device_name() const = 0;

  // Takes the constants and sizes every buffer once (3D and ghost arrays at their capacities:
  // nothing is allocated per step), then writes initial_particle_state(s).
  virtual void upload(const InitialState& s, const SimConst& c) = 0;
  // New constants between steps (run-time parameters, Solver::set_param): the same scene, so the
  // same sizes and grids; only values change. The backend keeps its own device pointers in them.
  virtual void set_constants(const SimConst& c) = 0;
  // Host copy of the parts of the particle state asked for (state.h).
  virtual void read_state(ParticleState& out, const StateParts& parts) const = 0;
  // Sets the whole particle state (every field, boundary masses, ghosts, counters): a saved
  // state, or another backend's. The 2D and boundary counts must be this backend's; the 3D
  // count at most its capacity. Throws swsph::Error naming what does not fit.
  virtual void write_state(const ParticleState& s) = 0;
  // Live counts and cumulative counters (may synchronise with a device).
  virtual LiveCounters live_counters() const = 0;
  virtual long count_2d() const = 0;     // live 2D particles (may synchronise with a device)
  virtual long capacity_2d() const = 0;  // entries of the 2D arrays (InitialState::capacity_2d)
  virtual long count_boundary() const = 0;

  // The public snapshot (kSnapshotParts of read_state) and counters, for every backend.
  void download(Snapshot& out) const;
  Counters counters() const {
    return public_counters(live_counters(), count_boundary());
  }

  // 2D shallow-water layer (docs/paper.md §1)
  virtual void build_grid_2d() = 0;     // sort 2D particles by cell, find cell ranges
  virtual void boundary_mass_2d() = 0;  // boundary particle masses from the water near them
  virtual void density_2d() = 0;        // h_prev = h, s_prev = s; density, depth (eq. 3), surface
  virtual void forces_2d() = 0;         // acceleration (eq. 5)
  virtual void integrate_2d() = 0;      // velocity, speed clamp, position, wall contact
  virtual void split_2d() = 0;          // particle splitting (splitting.h), appended in 2D order

  // 2D -> 3D (§3) and 3D -> 2D (§4)
  virtual void spawn_3d() = 0;          // eq. 6 to 13, appended in 2D-particle order
  virtual void delete_and_couple() = 0; // deletion test, eq. 14, stable compaction

  // Position Based Fluids (§2)
  virtual void pbf_predict() = 0;       // v += dt (g + a_ext), p = collide(x + dt v)
  virtual void build_grid_3d() = 0;     // sort 3D particles by the cell of p
  virtual void pbf_iterate() = 0;       // one iteration: density, lambda, correction, collisions
  virtual void pbf_finalize() = 0;      // v = (p - x)/dt, vorticity confinement, XSPH, x = p

  // Rendering support (§5)
  virtual void ghosts() = 0;            // eq. 15 into the ghost array
  // Bodies (bodies.h): the set the next steps see (poses and velocities change between steps;
  // no captured step is invalidated), the body stage (it starts the step's sums: the head,
  // eq. 5's -g grad head, the shares of each body; integrate_2d's walls and the 3D collisions
  // of pbf_predict and pbf_iterate add theirs later) and the force, torque and displaced volume
  // each body got in the last step (out: count entries).
  virtual void set_bodies(const BodySet& b) = 0;
  virtual void bodies_2d() = 0;
  virtual void body_forces(BodyShare* out, int count) const = 0;
  // Water queries on the device (queries.h): xz and out are device pointers, worked on in the
  // backend's stream order; the height field's nodes as height_field_node. False where the
  // backend has no device memory (the CPU).
  virtual bool sample_water_device(const float* /*xz*/, size_t /*n*/, WaterSample* /*out*/) const {
    return false;
  }
  virtual bool height_field_device(int /*nx*/, int /*nz*/, WaterSample* /*out*/) const {
    return false;
  }
  // Emitters (sources.h), before a step: x.size() new 3D particles (positions x, velocities v)
  // appended after the live ones, as many as fit the capacity (the rest refused and counted).
  virtual void emit_3d(const std::vector<Vec3>& x, const std::vector<Vec3>& v) = 0;

  // Called by the step sequence after each stage it ran (the GPU forks its side branch here,
  // step_sequence.h).
  virtual void stage_done(int /*stage*/) {}
  // Runs one step's sequence. The CUDA backend may capture it once as a graph and replay it.
  virtual void run_step(const std::function<void()>& sequence) { sequence(); }
  // Stage timers, accumulated seconds per stage (host clock on the CPU, events on a GPU).
  // Unavailable (and reading zero) where a step runs as one captured graph.
  virtual bool stage_timers_available() const { return true; }
  // The bytes this backend holds, by what they grow with (MemoryUse in solver.hpp).
  virtual MemoryUse memory_use() const = 0;
  virtual void timer_begin(int stage) = 0;
  virtual void timer_end(int stage) = 0;
  virtual std::vector<double> stage_seconds() const = 0;
  virtual void reset_timers() = 0;

  // Raw device pointers for embedding (false and nothing filled on a host backend).
  virtual bool device_arrays(DeviceArrays* /*out*/) const { return false; }
  // Makes the backend's device the calling thread's current one and returns the one that was
  // (DeviceScope; nothing to do on the CPU, -1), and puts that one back.
  virtual int enter_device() const { return -1; }
  virtual void leave_device(int /*previous*/) const noexcept {}
};

// The Solver's calls run inside one: a solver on device N may be driven from any thread, and the
// caller's current device is as it was afterwards.
class DeviceScope {
 public:
  explicit DeviceScope(const Backend& b) : b_(b), previous_(b.enter_device()) {}
  ~DeviceScope() { b_.leave_device(previous_); }
  DeviceScope(const DeviceScope&) = delete;
  DeviceScope& operator=(const DeviceScope&) = delete;

 private:
  const Backend& b_;
  int previous_;
};

// The backends this build holds, in the order "auto" prefers them (src/backends.cpp).
struct BackendFactory {
  const char* name;
  std::string (*unavailable_reason)(const SolverOptions& options);  // "" where usable here
  std::unique_ptr<Backend> (*make)(const SolverOptions& options);
};
const std::vector<BackendFactory>& backend_factories();

}  // namespace swsph
