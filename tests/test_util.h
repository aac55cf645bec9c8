// Helpers shared by the tests.
#pragma once
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "swsph/error.hpp"
#include "swsph/scene.hpp"
#include "swsph/solver.hpp"

namespace swsph_test {
// The source tree (scenes/, docs/): $SWSPH_SOURCE_DIR when set (a copied tree, e.g. on a GPU
// machine), else the tree the tests were configured from.
inline std::string source_dir() {
  const char* env = std::getenv("SWSPH_SOURCE_DIR");
  return env && *env ? std::string(env) : std::string(SWSPH_SOURCE_DIR);
}
inline std::string scene_path(const std::string& name) { return source_dir() + "/scenes/" + name; }

// A rectangle of 2D water, depth `depth`, over [x0, x1] x [z0, z1].
inline swsph::Water2D water_rectangle(float x0, float z0, float x1, float z1, float depth) {
  swsph::Water2D w;
  w.shape = swsph::Water2D::Shape::Rectangle;
  w.min_x = x0;
  w.min_z = z0;
  w.max_x = x1;
  w.max_z = z1;
  w.depth = depth;
  return w;
}

// Water mass over the 2D and 3D particles of a solver's state (a host copy).
inline double total_mass(const swsph::Solver& solver) {
  const swsph::Snapshot s = solver.snapshot();
  double m = 0.0;
  for (float v : s.mass2) m += v;
  return m + double(s.x3.size()) * double(solver.scene().params.mass_3d());
}
// Two snapshots hold the same particles to the bit (ids, positions, velocities, masses).
inline void expect_same_particles(const swsph::Snapshot& a, const swsph::Snapshot& b) {
  EXPECT_EQ(a.id2, b.id2);
  EXPECT_EQ(a.x2, b.x2);
  EXPECT_EQ(a.z2, b.z2);
  EXPECT_EQ(a.vx2, b.vx2);
  EXPECT_EQ(a.mass2, b.mass2);
  EXPECT_EQ(a.id3, b.id3);
  EXPECT_EQ(a.x3, b.x3);
  EXPECT_EQ(a.y3, b.y3);
  EXPECT_EQ(a.z3, b.z3);
  EXPECT_EQ(a.vy3, b.vy3);
}
// f() must throw swsph::Error with `words` in its message.
template <class F>
void expect_error(F&& f, const std::string& words) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one saying '" << words << "'";
  } catch (const swsph::Error& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

}  // namespace swsph_test
