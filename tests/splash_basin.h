// A basin with a dam of deeper water and a 3D block falling onto the surface, shared by the
// stage-parity and saved-state tests: within tens of steps it exercises every stage (spawning
// where the surface rises, deletion and momentum transfer under the block, ghosts where the
// surface moves fast, PBF collisions with walls and terrain).
#pragma once
#include <cstdio>
#include <string>

#include "swsph/swsph.hpp"

namespace swsph_test {

inline swsph::Scene splash_basin(bool bumps) {
  using namespace swsph;
  Scene s;
  s.name = "splash_basin";
  s.domain_min = {0.0f, -0.2f, 0.0f};
  s.domain_max = {1.6f, 1.5f, 1.0f};
  Water2D dam;
  dam.min_x = 0.0f; dam.max_x = 0.4f; dam.min_z = 0.0f; dam.max_z = 1.0f;
  dam.depth = 0.45f;
  Water2D pool;
  pool.min_x = 0.0f; pool.max_x = 1.6f; pool.min_z = 0.0f; pool.max_z = 1.0f;
  pool.depth = 0.15f;
  s.water_2d = {dam, pool};
  Water3D block;
  block.min = {0.95f, 0.35f, 0.35f};
  block.max = {1.25f, 0.6f, 0.65f};
  block.velocity = {-0.5f, -1.0f, 0.2f};
  s.water_3d = {block};
  if (bumps) {
    s.terrain.type = TerrainDesc::Type::Bumps;
    s.terrain.bumps = {{0.8f, 0.5f, 0.2f, 0.05f}, {1.3f, 0.3f, 0.15f, 0.04f}};
  }
  Params& p = s.params;
  p.spacing_2d = 0.025f;
  p.spacing_3d = 0.025f;
  p.max_particles_3d = 30000;
  p.spawn_thresholds = SpawnThresholds::Paper;
  p.gamma_3d = 1.5f;
  p.gamma_top = 0.02f;
  p.gamma_steep = 0.05f;
  p.k_top = 0.6f;
  p.k_steep = 0.2f;
  p.max_ghosts = 20000;
  return s;
}

// A block of 3D water (10 x 4 x 10 particles at 0.05 m) dropped 0.2 m onto dry ground, in a 2 m
// basin whose 2D water (0.1 m deep) fills only a strip along x < 0.4.
inline swsph::Scene dry_drop() {
  using namespace swsph;
  Scene s;
  s.name = "dry_drop";
  s.domain_min = {0.0f, -0.5f, 0.0f};
  s.domain_max = {2.0f, 2.0f, 2.0f};
  Water2D strip;
  strip.min_x = 0.0f; strip.max_x = 0.4f; strip.min_z = 0.0f; strip.max_z = 2.0f;
  strip.depth = 0.1f;
  s.water_2d.push_back(strip);
  Water3D block;
  block.shape = Water3D::Shape::Block;
  block.min = {1.25f, 0.2f, 0.75f};
  block.max = {1.75f, 0.4f, 1.25f};
  s.water_3d.push_back(block);
  s.params.spacing_2d = 0.05f;
  s.params.spacing_3d = 0.05f;
  s.params.max_particles_3d = 5000;
  s.params.ghosts = false;
  return s;
}

// Two snapshots hold the same particles, bit for bit (ids, positions, velocities, masses, step).
inline bool same_snapshot(const swsph::Snapshot& a, const swsph::Snapshot& b) {
  return a.id2 == b.id2 && a.x2 == b.x2 && a.z2 == b.z2 && a.y2 == b.y2 && a.vx2 == b.vx2 &&
         a.vz2 == b.vz2 && a.mass2 == b.mass2 && a.id3 == b.id3 && a.x3 == b.x3 &&
         a.y3 == b.y3 && a.z3 == b.z3 && a.vx3 == b.vx3 && a.vy3 == b.vy3 && a.vz3 == b.vz3 &&
         a.xg == b.xg && a.time == b.time && a.step == b.step;
}

// `before + after` steps in one run, and `before` steps, save, restore into a fresh solver (which
// took a few steps of its own first), `after` steps; the file is removed.
struct Resumed {
  swsph::Snapshot whole, resumed;
  swsph::Counters whole_counters, resumed_counters;
  long steps_after_restore = -1;  // the restored solver's step count, before it runs on
};
inline Resumed resume_after_save(const swsph::Scene& s, const std::string& backend,
                                 const std::string& path, int before, int after) {
  Resumed r;
  swsph::Solver whole(s, backend);
  whole.run(before + after);
  {
    swsph::Solver first(s, backend);
    first.run(before);
    first.save(path);
  }
  swsph::Solver resumed(s, backend);
  resumed.run(3);  // whatever it did before is replaced
  resumed.restore(path);
  r.steps_after_restore = resumed.steps();
  resumed.run(after);
  r.whole = whole.snapshot();
  r.resumed = resumed.snapshot();
  r.whole_counters = whole.counters();
  r.resumed_counters = resumed.counters();
  std::remove(path.c_str());
  return r;
}

}  // namespace swsph_test
