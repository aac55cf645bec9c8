// Run-time parameters (Solver::set_param): refused ones name themselves and change nothing; the
// accepted ones act from the next step with the physics they stand for; saved states carry them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "splash_basin.h"
#include "swsph/swsph.hpp"
#include "test_util.h"

using namespace swsph;
using swsph_test::expect_error;

namespace {
// Still water 0.2 m deep in a 2 m x 1 m box (no 3D particles).
Scene still_pool() {
  Scene s;
  s.name = "still pool";
  s.domain_min = {0, -0.5f, 0};
  s.domain_max = {2, 1, 1};
  s.water_2d.push_back(swsph_test::water_rectangle(0, 0, 2, 1, 0.2f));
  s.params.spacing_2d = 0.04f;
  s.params.dt = 0.002f;
  s.params.max_particles_3d = 0;
  return s;
}

// A ball of 3D water in the air over a dry floor.
Scene falling_ball() {
  Scene s;
  s.name = "falling ball";
  s.domain_min = {0, 0, 0};
  s.domain_max = {1, 3, 1};
  Water3D b;
  b.shape = Water3D::Shape::Sphere;
  b.center = {0.5f, 2.0f, 0.5f};
  b.radius = 0.15f;
  s.water_3d.push_back(b);
  s.params.spacing_3d = 0.05f;
  s.params.dt = 0.004f;
  return s;
}

double mean(const std::vector<float>& v) {
  double m = 0;
  for (float x : v) m += x;
  return v.empty() ? 0.0 : m / double(v.size());
}
}  // namespace

TEST(RunTimeParams, RefusedOnesNameThemselvesAndChangeNothing) {
  const Scene s = swsph_test::splash_basin(false);
  Solver a(s, "cpu"), b(s, "cpu");
  a.run(5);
  b.run(5);
  expect_error([&] { a.set_param("spacing_2d", 0.1); }, "parameter 'spacing_2d' cannot change");
  expect_error([&] { a.set_param("max_particles_3d", 10); }, "the run-time parameters are dt, gravity");
  expect_error([&] { a.set_param("gravitty", 1.0); }, "unknown parameter 'gravitty'");
  expect_error([&] { a.set_param("gravity", -1.0); }, "out of range");
  expect_error([&] { a.set_param("gravity", std::nan("")); }, "not a finite number");
  expect_error([&] { a.set_param("gamma_top", 100.0); }, "gamma_top");  // above gamma_steep
  expect_error([&] { a.set_param("wall_contact", "glue"); }, "not one of");
  EXPECT_EQ(a.params().gravity, s.params.gravity);
  a.run(10);
  b.run(10);
  EXPECT_TRUE(swsph_test::same_snapshot(a.snapshot(), b.snapshot())) << "a refusal changed the run";
  // the table marks them, and `swsph params` says so
  EXPECT_FALSE(run_time_params().empty());
  EXPECT_NE(params_help().find("gravity [m/s^2] [run time]"), std::string::npos);
}

// Wind (a_ext of eq. 4, 5) switched on over still water: at first the whole layer accelerates at
// a_ext (the walls have not yet felt the water piling up), so the mean velocity is a_ext t.
TEST(RunTimeParams, WindSwitchedOnAcceleratesTheLayer) {
  Solver sv(still_pool(), "cpu");
  // a time step the 2D layer cannot take is refused as it would be at construction
  expect_error([&] { sv.set_param("dt", 0.1); }, "set_param: the 2D step is unstable");
  EXPECT_EQ(sv.params().dt, 0.002f);
  sv.run(20);
  EXPECT_LT(std::abs(mean(sv.snapshot().vx2)), 1e-3);
  sv.set_param("ext_accel_x", 0.5);
  const int steps = 25;  // 0.05 s
  sv.run(steps);
  const double expected = 0.5 * steps * 0.002;
  EXPECT_NEAR(mean(sv.snapshot().vx2), expected, 0.15 * expected);
  EXPECT_EQ(sv.params().ext_accel_x, 0.5f);
}

// Gravity switched off in mid-air: the falling ball keeps the speed it had.
TEST(RunTimeParams, GravityOffLeavesTheBallCoasting) {
  Solver sv(falling_ball(), "cpu");
  sv.run(25);  // 0.1 s of free fall: v = -0.98 m/s
  const double v0 = mean(sv.snapshot().vy3);
  EXPECT_NEAR(v0, -9.81 * 0.1, 0.05);
  sv.set_param("gravity", 0.0);
  sv.run(25);
  EXPECT_NEAR(mean(sv.snapshot().vy3), v0, 0.01 * std::abs(v0));
  sv.set_param("gravity", 9.81);
  sv.run(25);
  EXPECT_NEAR(mean(sv.snapshot().vy3), v0 - 9.81 * 0.1, 0.05);
}

// A choice by name and a count that changes the stages a step runs (PBF iterations).
TEST(RunTimeParams, ChoicesAndIterationCounts) {
  const Scene s = swsph_test::splash_basin(false);
  Solver a(s, "cpu"), b(s, "cpu"), c(s, "cpu");
  for (Solver* v : {&a, &b, &c}) v->run(10);
  a.set_param("pbf_iterations", 8);
  b.set_param("pbf_iterations", 8.0);
  a.set_param("wall_contact", "slip");
  b.set_param("wall_contact", 1.0);  // the choice's index
  EXPECT_EQ(a.params().pbf_iterations, 8);
  EXPECT_EQ(a.params().wall_contact, WallContact::Slip);
  for (Solver* v : {&a, &b, &c}) v->run(10);
  EXPECT_TRUE(swsph_test::same_snapshot(a.snapshot(), b.snapshot()));
  EXPECT_FALSE(swsph_test::same_snapshot(a.snapshot(), c.snapshot())) << "the change did nothing";
}

// A saved state carries the run-time parameters: restored into a solver built from the scene as
// it was, the run continues with the changed values, bit for bit.
TEST(RunTimeParams, SavedStatesCarryThem) {
  const Scene s = swsph_test::splash_basin(false);
  const std::string path = testing::TempDir() + "/run_time_params.state";
  Solver a(s, "cpu");
  a.run(10);
  a.set_param("gravity", 5.0);
  a.set_param("viscosity_2d", 0.05);
  a.run(5);
  a.save(path);
  a.run(10);
  Solver b(s, "cpu");
  b.restore(path);
  EXPECT_EQ(b.params().gravity, 5.0f);
  EXPECT_EQ(b.params().viscosity_2d, 0.05f);
  b.run(10);
  EXPECT_TRUE(swsph_test::same_snapshot(a.snapshot(), b.snapshot()));
  std::remove(path.c_str());
}
