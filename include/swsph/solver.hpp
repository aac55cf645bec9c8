// The solver: built from a scene and a backend choice ("cpu", "cuda" or "auto"), it advances the
// hybrid 2D shallow-water + 3D PBF simulation one step at a time.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "swsph/scene.hpp"

namespace swsph {

enum ParticleKind : int { kSurface2D = 0, kFluid3D = 1, kGhost = 2 };

// Host copy of the particle arrays (structure of arrays).
struct Snapshot {
  // 2D particles: position (x, z), surface height y = h + H, velocity, depth, mass, id
  std::vector<float> x2, y2, z2, vx2, vz2, depth2, mass2;
  std::vector<int> id2;
  // 3D particles
  std::vector<float> x3, y3, z3, vx3, vy3, vz3;
  std::vector<int> id3;
  // ghost particles (positions only; for meshing)
  std::vector<float> xg, yg, zg;
  double time = 0.0;
  long step = 0;
};

struct Counters {
  long n2d = 0, n3d = 0, n_ghosts = 0, n_boundary = 0;
  long spawned = 0;         // 3D particles created since the start
  long refused_spawns = 0;  // spawns refused because max_particles_3d was reached
  long deleted = 0;         // 3D particles deleted back into the 2D layer
  long ghosts_dropped = 0;  // ghosts beyond max_ghosts
};

struct StageTime {
  std::string stage;
  double seconds;  // accumulated since the last reset
};

// Backends compiled in and usable now ("cpu" always; "cuda" where built and a device exists).
std::vector<std::string> available_backends();
// Why "cuda" is not available ("" when it is).
std::string cuda_unavailable_reason();

class Backend;

class Solver {
 public:
  // backend: "cpu", "cuda" or "auto" (cuda where usable, else cpu). Throws swsph::Error.
  Solver(const Scene& scene, const std::string& backend = "auto");
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  void step();
  void run(int steps);

  std::string backend_name() const;   // "cpu" or "cuda"
  std::string device_name() const;    // CPU model / GPU model
  const Scene& scene() const { return scene_; }
  double time() const { return time_; }
  long steps() const { return steps_; }
  Counters counters() const;
  Snapshot snapshot() const;
  std::vector<StageTime> stage_times() const;
  void reset_stage_times();

  // Totals over 2D and 3D particles (host copies; for tests and diagnostics).
  double total_mass() const;

 private:
  Scene scene_;
  std::unique_ptr<Backend> backend_;
  bool has_coupling_ = true;
  double time_ = 0.0;
  long steps_ = 0;
};

}  // namespace swsph
