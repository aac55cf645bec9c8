// The particle state as one host structure (src/core/state.h, from the field table of fields.h):
// a backend's state read and written back continues bit for bit, bad states are refused by name,
// and the generated operations follow the table's roles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/setup.h"
#include "core/state_file.h"
#include "splash_basin.h"
#include "test_util.h"
#include "core/step_sequence.h"
#include "cpu/cpu_backend.h"
#include "swsph/swsph.hpp"

namespace {

using namespace swsph;

Scene basin() { return swsph_test::splash_basin(false); }

struct CpuRun {
  SimConst c;
  InitialState init;
  StepPlan plan;
  CpuBackend b;
  explicit CpuRun(const Scene& s)
      : c(make_sim_const(s)), init(make_initial_state(s, c)), plan(make_step_plan(c, init.capacity_2d)) {
    plan.timers = false;
    b.upload(init, c);
    prime(b);
  }
  void steps(int n) {
    for (int k = 0; k < n; ++k) step_sequence(b, plan);
  }
};

}  // namespace
namespace swsph {
bool operator==(Vec2 a, Vec2 b) { return a.x == b.x && a.z == b.z; }
bool operator==(Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }
}  // namespace swsph
namespace {

void expect_same_state(const ParticleState& a, const ParticleState& b) {
  ASSERT_EQ(a.n2, b.n2);
  ASSERT_EQ(a.n3, b.n3);
  visit_fields_2d([&](FieldInfo fi, const auto& x, const auto& y) {
    if (fi.role == kState) EXPECT_TRUE(x == y) << "2D field " << fi.name;
  }, a.f2, b.f2);
  visit_fields_3d([&](FieldInfo fi, const auto& x, const auto& y) {
    if (fi.role == kState) EXPECT_TRUE(x == y) << "3D field " << fi.name;
  }, a.f3, b.f3);
  EXPECT_TRUE(a.ghosts == b.ghosts);
  EXPECT_EQ(a.counters.spawned, b.counters.spawned);
  EXPECT_EQ(a.counters.deleted, b.counters.deleted);
  EXPECT_EQ(a.counters.next_id, b.counters.next_id);
}

TEST(ParticleState, WrittenBackIntoAFreshBackendContinuesBitForBit) {
  const Scene s = basin();
  CpuRun a(s);
  a.steps(60);
  ParticleState mid;
  a.b.read_state(mid, StateParts{});
  ASSERT_GT(mid.n3, 0);
  ASSERT_GT(mid.counters.spawned + mid.counters.deleted, 0u) << "the scene should couple";
  CpuRun b(s);  // a fresh solver of the same scene, then the state
  b.b.write_state(mid);
  a.steps(40);
  b.steps(40);
  ParticleState ea, eb;
  a.b.read_state(ea, StateParts{});
  b.b.read_state(eb, StateParts{});
  expect_same_state(ea, eb);
}

// A state read in the middle of a step, after its splits appended particles, and written into a
// second backend resumes that step exactly: the appended halves join at the next 2D grid build
// on both (ParticleState::n2_step), so the ghost stage counts the same particles. (Written back
// as all n2 of the step, the halves' surface points of one step before would count as risen.)
TEST(ParticleState, WrittenBackMidStepResumesThatStep) {
  const Scene s = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  CpuRun a(s), b(s);
  ASSERT_TRUE(a.plan.splitting && a.plan.ghosts);
  a.steps(20);
  long appended = 0;
  auto copy = [&] {
    ParticleState st;
    a.b.read_state(st, StateParts{});
    b.b.write_state(st);
  };
  for (int k = 0; k < 3; ++k) {
    copy(); a.b.build_grid_2d(); b.b.build_grid_2d();
    copy(); a.b.boundary_mass_2d(); b.b.boundary_mass_2d();
    copy(); a.b.density_2d(); b.b.density_2d();
    copy(); a.b.forces_2d(); b.b.forces_2d();
    copy(); a.b.integrate_2d(); b.b.integrate_2d();
    const int before = a.b.live_counters().n2;
    copy(); a.b.split_2d(); b.b.split_2d();
    appended += a.b.live_counters().n2 - before;
    copy(); a.b.ghosts(); b.b.ghosts();
    ParticleState ea, eb;
    a.b.read_state(ea, StateParts{});
    b.b.read_state(eb, StateParts{});
    EXPECT_EQ(ea.n2_step, eb.n2_step) << "step " << k;
    expect_same_state(ea, eb);
  }
  EXPECT_GT(appended, 0) << "the compared steps split nothing";
  EXPECT_GT(a.b.live_counters().n_ghosts, 0) << "no ghosts to compare";
}

TEST(ParticleState, AStateThatDoesNotFitIsRefusedByName) {
  const Scene s = basin();
  CpuRun a(s);
  a.steps(5);
  ParticleState st;
  a.b.read_state(st, StateParts{});
  auto refused = [&](const ParticleState& bad, const std::string& words) {
    swsph_test::expect_error([&] { a.b.write_state(bad); }, words);
  };
  ParticleState two = st;
  two.resize(int(a.b.capacity_2d()) + 1, st.n3);
  two.counters.n2 = two.n2;
  refused(two, "2D capacity");
  ParticleState n2off = st;
  n2off.counters.n2 += 1;
  refused(n2off, "counters");
  ParticleState many = st;
  many.resize(st.n2, s.params.max_particles_3d + 1);
  many.counters.n3 = many.n3;
  refused(many, "max_particles_3d");
  ParticleState counts = st;
  counts.counters.n3 += 1;
  refused(counts, "counters");
  ParticleState bmass = st;
  bmass.boundary_mass.pop_back();
  refused(bmass, "boundary");
  ParticleState step = st;
  step.n2_step = st.n2 + 1;
  refused(step, "step's 2D count");
  // where the 2D count cannot grow, the step's count is all of it
  ParticleState fixed = st;
  fixed.n2_step = st.n2 - 1;
  swsph_test::expect_error(
      [&] { check_state_fits(fixed, {long(st.n2), long(st.boundary_mass.size()),
                                     long(s.params.max_particles_3d), long(s.params.max_ghosts),
                                     true}); },
      "cannot grow");
  ParticleState ragged = st;
  ragged.f2.h.pop_back();
  refused(ragged, "length");
  // nothing of the refused states went in: the backend continues as if untouched
  ParticleState after;
  a.b.read_state(after, StateParts{});
  expect_same_state(st, after);
}

std::string temp_path(const std::string& name) {
  return (::testing::TempDir().empty() ? std::string("/tmp/") : ::testing::TempDir()) + name;
}

void expect_same_snapshot(const Snapshot& a, const Snapshot& b) {
  EXPECT_TRUE(swsph_test::same_snapshot(a, b));
}

TEST(SaveRestore, StepsEqualStepsSaveRestoreSteps) {
  const swsph_test::Resumed r =
      swsph_test::resume_after_save(basin(), "cpu", temp_path("swsph_state_a.bin"), 30, 40);
  expect_same_snapshot(r.whole, r.resumed);
  EXPECT_EQ(r.steps_after_restore, 30);
  EXPECT_EQ(r.resumed.step, 70);
  EXPECT_GT(r.whole_counters.spawned, 0);
  EXPECT_EQ(r.whole_counters.spawned, r.resumed_counters.spawned);
  EXPECT_EQ(r.whole_counters.deleted, r.resumed_counters.deleted);
  EXPECT_EQ(r.whole_counters.n3d, r.resumed_counters.n3d);
}

TEST(SaveRestore, ABadFileIsRefusedByNameAndChangesNothing) {
  const Scene s = basin();
  const std::string path = temp_path("swsph_state_b.bin");
  Solver src(s, "cpu");
  src.run(20);
  src.save(path);
  std::ifstream in(path, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(good.size(), 1000u);

  Solver dst(s, "cpu");
  dst.run(5);
  const Snapshot before = dst.snapshot();
  auto refused = [&](const std::string& bytes, const std::string& words) {
    const std::string p = temp_path("swsph_state_bad.bin");
    std::ofstream(p, std::ios::binary) << bytes;
    swsph_test::expect_error([&] { dst.restore(p); }, words);
    std::remove(p.c_str());
  };
  refused("not a state at all, just text", "not a swsph state file");
  refused(good.substr(0, good.size() / 2), "truncated");
  refused(good.substr(0, 30), "truncated");
  std::string v = good;
  v[8] = char(99);  // the version after the 8-byte magic
  refused(v, "format version 99");
  expect_same_snapshot(before, dst.snapshot());
  EXPECT_EQ(dst.steps(), 5);

  Scene other = s;
  other.params.gamma_3d = 1.25f;
  Solver elsewhere(other, "cpu");
  swsph_test::expect_error([&] { elsewhere.restore(path); }, "another scene");
  swsph_test::expect_error([&] { dst.restore(temp_path("no_such_state_file.bin")); }, "cannot open");
  std::remove(path.c_str());
}

// A state file holds the boundary masses in the boundary's order on cells of R0 (setup.cpp), so a
// file saved on one 2D cell restores on another with every mass on its own particle: the water
// sampled along the walls of a dam break (wet on the left, dry on the right, so masses put on the
// wrong particles would move it) is the same after the restore to float rounding (the cells
// change the order of the sums), on cells of R0 from cells of R0 / 2 and back.
TEST(SaveRestore, BoundaryMassesKeepTheirParticlesAcrossTheTwoDCell) {
  Scene fine = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  fine.params.split_ratio_2d = 0.0f;
  fine.params.cells_per_support_2d = 2;
  Scene coarse = fine;
  coarse.params.cells_per_support_2d = 1;
  std::vector<float> xz;  // along the left wall and the bottom and top walls of the wet half
  for (int k = 0; k < 24; ++k) {
    const float t = float(k) / 23.0f;
    xz.insert(xz.end(), {-1.985f, 0.02f + 0.46f * t, -1.9f + 1.6f * t, 0.012f,
                         -1.9f + 1.6f * t, 0.488f});
  }
  const size_t n = xz.size() / 2;
  const std::string path = temp_path("swsph_state_cells.bin");
  for (const auto& [from, to] : {std::make_pair(fine, coarse), std::make_pair(coarse, fine)}) {
    Solver a(from, "cpu");
    a.run(20);
    std::vector<WaterSample> before(n), after(n);
    a.sample_water(xz.data(), n, before.data());
    a.save(path);
    Solver b(to, "cpu");
    b.restore(path);
    b.sample_water(xz.data(), n, after.data());
    double worst = 0.0, least = 1e9;
    for (size_t i = 0; i < n; ++i) {
      worst = std::max(worst, std::fabs(double(after[i].depth) - before[i].depth));
      least = std::min(least, double(before[i].depth));
    }
    EXPECT_GT(least, 0.1) << "the samples are in the water";
    EXPECT_LT(worst, 1e-5) << "cells_per_support_2d " << from.params.cells_per_support_2d
                           << " -> " << to.params.cells_per_support_2d;
  }
  std::remove(path.c_str());
}

// Files of earlier builds restore: the scene fingerprints they hold are those of this build.
// The values are those of the build before the spawn threshold forms were added (the scaled
// ratios count only away from their defaults, the form not at all).
TEST(SaveRestore, FingerprintsOfEarlierBuildsAreKept) {
  const Scene paper = load_scene(swsph_test::scene_path("paper_scene1.json"));
  const Scene plain = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  EXPECT_EQ(scene_fingerprint(paper), 0xe3ae791cb3762b72ull);
  // The default scene now runs other physics than earlier builds did (variable support, shock
  // term, dry landing, spawns at the surface without a vertical kick): their files are refused;
  // with those set as they ran, they restore.
  Scene earlier = plain;
  earlier.params.smoothing_2d = Smoothing2D::Fixed;
  earlier.params.shock_alpha_2d = 0.0f;
  earlier.params.dry_landing = false;
  earlier.params.alpha_height = 0.3f;
  earlier.params.k_steep = 0.2f;
  EXPECT_EQ(scene_fingerprint(earlier), 0x321111bf7693b8deull);
  EXPECT_NE(scene_fingerprint(plain), scene_fingerprint(earlier));
  Scene other = plain;  // either form restores the files of earlier builds
  other.params.spawn_thresholds = SpawnThresholds::Paper;
  EXPECT_EQ(scene_fingerprint(other), scene_fingerprint(plain));
  other.params.gamma_3d_ratio = 2.0f;  // away from its default it counts
  EXPECT_NE(scene_fingerprint(other), scene_fingerprint(plain));
}

TEST(FieldTable, RolesDriveCopyAndReset) {
  Fluid3DArrays<HostVector> a;
  a.resize(2);
  const Fluid3D f = a.view(2, 2);
  init_particle_3d(f, 0, {1, 2, 3}, {4, 5, 6}, 7);
  EXPECT_EQ(f.x[0].y, 2.0f);
  EXPECT_EQ(f.p[0].z, 3.0f);  // the predicted position starts at x
  EXPECT_EQ(f.v[0].x, 4.0f);
  EXPECT_EQ(f.id[0], 7);
  EXPECT_EQ(f.lambda[0], 0.0f);
  f.lambda[0] = 9.0f;  // scratch
  f.rho[1] = 5.0f;
  copy_state_3d(f, 1, f, 0);
  EXPECT_EQ(f.x[1].x, 1.0f);
  EXPECT_EQ(f.id[1], 7);
  EXPECT_EQ(f.lambda[1], 0.0f) << "scratch fields are not copied";
  EXPECT_EQ(f.rho[1], 5.0f);
  size_t b3 = 0, n3 = 0;
  visit_fields_3d([&](FieldInfo fi) {
    b3 += fi.bytes;
    EXPECT_EQ(fi.index, int(n3));
    ++n3;
  });
  EXPECT_EQ(n3, size_t(Field3D::kCount));
  EXPECT_EQ(b3, field_bytes_3d());
  EXPECT_EQ(field_bytes_3d(), 4 * sizeof(Vec3) + 2 * sizeof(float) + sizeof(int) + sizeof(Vec3));
}

}  // namespace
