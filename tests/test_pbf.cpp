// Position Based Fluids (SPEC 2) on the CPU backend: the per-particle functions of
// src/core/pbf.h on hand-built configurations, then whole-solver scenes (resting tank, iteration
// convergence, Martin & Moyce dam break, collisions with terrain and obstacles).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/pbf.h"
#include "core/setup.h"
#include "swsph/solver.hpp"

namespace {

using namespace swsph;

// ---------------------------------------------------------------------------------------------
// helpers

// Visits every other particle (brute force; hand-built configurations are small).
struct AllNeighbors {
  int n;
  template <class F>
  void operator()(int i, F&& f) const {
    for (int j = 0; j < n; ++j)
      if (j != i) f(j);
  }
};

Scene box_scene(Vec3 lo, Vec3 hi) {
  Scene s;
  s.name = "pbf_test";
  s.domain_min = {lo.x, lo.y, lo.z};
  s.domain_max = {hi.x, hi.y, hi.z};
  s.terrain.type = TerrainDesc::Type::Flat;
  s.terrain.height = lo.y;
  s.params.spacing_2d = 0.1f;  // no 2D water; keeps the 2D wall lattice small
  return s;
}

Water3D block(Vec3 lo, Vec3 hi, Vec3 v = {0, 0, 0}) {
  Water3D w;
  w.shape = Water3D::Shape::Block;
  w.min = {lo.x, lo.y, lo.z};
  w.max = {hi.x, hi.y, hi.z};
  w.velocity = {v.x, v.y, v.z};
  return w;
}

std::vector<Vec3> positions(const Snapshot& s) {
  std::vector<Vec3> p(s.x3.size());
  for (size_t i = 0; i < p.size(); ++i) p[i] = {s.x3[i], s.y3[i], s.z3[i]};
  return p;
}

struct DensityError {
  double mean, max;  // of max(rho/rho0 - 1, 0), the constraint the solver enforces
};
// Poly6 density of every particle at the snapshot's positions (brute force over the cells of a
// sorted copy would be faster; a few thousand particles take milliseconds this way).
DensityError density_error(const SimConst& c, const std::vector<Vec3>& p) {
  const int n = int(p.size());
  const PbfKernel K(c);
  double sum = 0.0, mx = 0.0;
#pragma omp parallel for reduction(+ : sum) reduction(max : mx)
  for (int i = 0; i < n; ++i) {
    double w = 0.0;
    for (int j = 0; j < n; ++j) {
      const float r2 = length2(p[size_t(i)] - p[size_t(j)]);
      if (r2 < K.R2) w += K.W(r2);
    }
    const double e = std::max(0.0, c.mass_3d * w / c.pbf_rho0 - 1.0);
    sum += e;
    mx = std::max(mx, e);
  }
  return {sum / std::max(n, 1), mx};
}

double kinetic_energy(const Snapshot& s, float m) {
  double e = 0.0;
  for (size_t i = 0; i < s.vx3.size(); ++i)
    e += 0.5 * m * (s.vx3[i] * s.vx3[i] + s.vy3[i] * s.vy3[i] + s.vz3[i] * s.vz3[i]);
  return e;
}

// A constants struct for hand-built configurations: the defaults at spacing s, support 2s.
SimConst stage_const(float s, float scorr_k) {
  Scene sc = box_scene({-1, -1, -1}, {1, 1, 1});
  sc.params.spacing_3d = s;
  sc.params.scorr_k = scorr_k;
  sc.water_3d.push_back(block({0, 0, 0}, {s, s, s}));
  return make_sim_const(sc);
}

// ---------------------------------------------------------------------------------------------
// stage functions on hand-built configurations

TEST(PbfStages, RestLatticeHasZeroConstraint) {
  // An interior particle of the rest lattice has rho = pbf_rho0 (pbf_rho0 is defined as that
  // lattice sum), so C = 0 and lambda = 0: a block at rest starts in equilibrium.
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.1f);
  std::vector<Vec3> p;
  for (int a = -3; a <= 3; ++a)
    for (int b = -3; b <= 3; ++b)
      for (int e = -3; e <= 3; ++e) p.push_back({a * s, b * s, e * s});
  const int centre = int(p.size()) / 2;
  const PbfDensityLambda r = pbf_density_lambda(c, p.data(), centre, AllNeighbors{int(p.size())});
  EXPECT_NEAR(r.rho / c.pbf_rho0, 1.0f, 1e-5f);  // float sums of ~30 terms
  EXPECT_EQ(r.lambda, 0.0f);
  // pbf_rho0 close to the physical rest density (the lattice sum approximates the integral)
  EXPECT_NEAR(c.pbf_rho0 / 1000.0f, 1.0f, 0.1f);
}

TEST(PbfStages, TwoParticles) {
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.0f);
  const float R = c.R3d;
  std::vector<Vec3> p{{0, 0, 0}, {0.4f * R, 0.1f * R, -0.05f * R}};
  const AllNeighbors nb{2};
  // Two particles are far below rest density: the unilateral constraint is inactive, lambda = 0
  // (no attraction at a free surface).
  const PbfDensityLambda r0 = pbf_density_lambda(c, p.data(), 0, nb);
  const PbfDensityLambda r1 = pbf_density_lambda(c, p.data(), 1, nb);
  EXPECT_LT(r0.rho, c.pbf_rho0);
  EXPECT_FLOAT_EQ(r0.rho, r1.rho);
  EXPECT_EQ(r0.lambda, 0.0f);
  // lambda has the opposite sign of C (eq. 11).
  EXPECT_LT(pbf_lambda(0.1f, {1, 0, 0}, 2.0f, c.pbf_eps), 0.0f);
  EXPECT_EQ(pbf_lambda(0.0f, {1, 0, 0}, 2.0f, c.pbf_eps), 0.0f);
  // With negative lambdas (compression) the pair is pushed apart along the line of centres;
  // the corrections are equal and opposite (eq. 12 is antisymmetric in i, j).
  std::vector<float> lambda{-1e-3f, -3e-3f};
  const Vec3 d0 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 0, nb);
  const Vec3 d1 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 1, nb);
  const Vec3 sum = d0 + d1;
  EXPECT_LT(length(sum), 1e-6f * length(d0));
  const Vec3 u = p[0] - p[1];
  EXPECT_GT(dot(d0, u), 0.0f);                                        // 0 moves away from 1
  EXPECT_NEAR(length(cross(d0, u)), 0.0f, 1e-5f * length(d0) * length(u));  // along the line
  // Positive lambdas (a stretched constraint, if one were allowed) pull the pair together.
  std::vector<float> pos{1e-3f, 1e-3f};
  EXPECT_LT(dot(pbf_correction(c, p.data(), pos.data(), Vec3{0, 0, 0}, 0, nb), u), 0.0f);
}

TEST(PbfStages, ScorrIsRepulsiveAndSymmetric) {
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.1f);
  std::vector<Vec3> p{{0, 0, 0}, {0.25f * c.R3d, 0, 0}};
  std::vector<float> lambda{0.0f, 0.0f};
  const AllNeighbors nb{2};
  const Vec3 d0 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 0, nb);
  const Vec3 d1 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 1, nb);
  EXPECT_LT(d0.x, 0.0f);  // pushed apart: 0 towards -x, 1 towards +x
  EXPECT_GT(d1.x, 0.0f);
  EXPECT_NEAR(d0.x, -d1.x, 1e-6f * std::fabs(d0.x));
  // A push that separates the pair without overshooting: each moves under a quarter of the
  // separation per iteration.
  EXPECT_LT(length(d0), 0.25f * length(p[1] - p[0]));
}

TEST(PbfStages, CompressedLattice) {
  // A 3x3x3 lattice compressed to 0.7 s: every particle is over-dense (C > 0, lambda < 0); the
  // centre's correction vanishes by symmetry, the others point outward, mirror images get
  // mirrored corrections and, without s_corr, the corrections sum to zero (momentum).
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.0f);
  const float h = 0.7f * s;
  std::vector<Vec3> p;
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      for (int e = -1; e <= 1; ++e) p.push_back({a * h, b * h, e * h});
  const int n = int(p.size());
  const AllNeighbors nb{n};
  std::vector<float> lambda(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const PbfDensityLambda r = pbf_density_lambda(c, p.data(), i, nb);
    EXPECT_GT(r.rho, c.pbf_rho0) << i;
    EXPECT_LT(r.lambda, 0.0f) << i;
    lambda[size_t(i)] = r.lambda;
  }
  std::vector<Vec3> dp(static_cast<size_t>(n));
  Vec3 total{0, 0, 0};
  float scale = 0.0f;
  for (int i = 0; i < n; ++i) {
    dp[size_t(i)] = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, i, nb);
    total += dp[size_t(i)];
    scale = std::max(scale, length(dp[size_t(i)]));
  }
  ASSERT_GT(scale, 0.0f);
  EXPECT_LT(length(dp[13]), 1e-5f * scale);  // centre
  EXPECT_LT(length(total), 1e-5f * scale * n);
  for (int i = 0; i < n; ++i) {
    if (i == 13) continue;
    EXPECT_GT(dot(dp[size_t(i)], p[size_t(i)]), 0.0f) << i;  // outward
    const int mirror = n - 1 - i;                            // p[mirror] = -p[i]
    EXPECT_LT(length(dp[size_t(i)] + dp[size_t(mirror)]), 1e-5f * scale) << i;
  }
}

TEST(PbfStages, CollisionsKeepParticlesOut) {
  Scene sc = box_scene({0, 0, 0}, {1, 1, 1});
  sc.terrain.type = TerrainDesc::Type::Bumps;
  sc.terrain.height = 0.1f;
  sc.terrain.bumps.push_back({0.3f, 0.3f, 0.15f, 0.2f});
  Obstacle o;
  o.type = Obstacle::Type::Cylinder;
  o.cx = 0.7f; o.cz = 0.7f; o.radius = 0.1f; o.top = 0.5f;
  sc.obstacles.push_back(o);
  sc.water_3d.push_back(block({0.4f, 0.6f, 0.4f}, {0.5f, 0.7f, 0.5f}));
  const SimConst c = make_sim_const(sc);
  const float r = c.r3d;
  // below the bump: lifted above it
  Vec3 q = pbf_collide(c, {0.3f, 0.05f, 0.3f}, {0.3f, 0.5f, 0.3f});
  EXPECT_GE(q.y, terrain_height(sc.terrain, q.x, q.z) + 0.5f * r);
  // inside the cylinder, coming from above: lands on the top
  q = pbf_collide(c, {0.7f, 0.45f, 0.72f}, {0.7f, 0.6f, 0.72f});
  EXPECT_NEAR(q.y, 0.5f + r, 1e-6f);
  // inside the cylinder near its side, coming from the side: pushed out radially
  q = pbf_collide(c, {0.79f, 0.3f, 0.7f}, {0.85f, 0.3f, 0.7f});
  EXPECT_NEAR(q.x, 0.7f + 0.1f + r, 1e-5f);
  EXPECT_NEAR(q.z, 0.7f, 1e-6f);
  // outside the box: back inside, r from the walls
  q = pbf_collide(c, {-0.2f, 1.3f, 1.01f}, {0.1f, 0.9f, 0.9f});
  EXPECT_FLOAT_EQ(q.x, r);
  EXPECT_FLOAT_EQ(q.y, 1.0f - r);
  EXPECT_FLOAT_EQ(q.z, 1.0f - r);
}

// ---------------------------------------------------------------------------------------------
// whole solver

struct TankResult {
  DensityError err;
  double ke_peak, ke_end;  // J, over the run and at its end
  int n;
  bool inside;
};

TankResult run_tank(int iterations, int steps) {
  // 12 x 16 x 12 particles at the default spacing (0.05 m) in a 0.6 x 1 x 0.6 m box, default
  // time step 5 ms.
  const float s = 0.05f;
  Scene sc = box_scene({0, 0, 0}, {0.6f, 1.0f, 0.6f});
  sc.params.pbf_iterations = iterations;
  sc.params.max_particles_3d = 4000;
  sc.water_3d.push_back(block({0, 0, 0}, {0.6f, 16 * s, 0.6f}));
  Solver solver(sc, "cpu");
  const SimConst c = make_sim_const(sc);
  TankResult out{};
  for (int k = 0; k < steps; ++k) {
    solver.step();
    const Snapshot snap = solver.snapshot();
    const double ke = kinetic_energy(snap, c.mass_3d);
    out.ke_peak = std::max(out.ke_peak, ke);
    out.ke_end = ke;
  }
  const Snapshot snap = solver.snapshot();
  const std::vector<Vec3> p = positions(snap);
  out.n = int(p.size());
  out.inside = true;
  for (const Vec3& q : p)
    out.inside &= q.x >= 0 && q.x <= 0.6f && q.y >= 0 && q.y <= 1.0f && q.z >= 0 && q.z <= 0.6f;
  out.err = density_error(c, p);
  return out;
}

TEST(PbfSolver, RestingTank) {
  const TankResult t = run_tank(4, 300);
  std::printf("resting tank (4 iterations, 1.5 s): density error mean %.4f%% max %.3f%%, "
              "KE peak %.3g J end %.3g J\n",
              100 * t.err.mean, 100 * t.err.max, t.ke_peak, t.ke_end);
  EXPECT_EQ(t.n, 12 * 16 * 12);
  EXPECT_TRUE(t.inside);
  EXPECT_LT(t.err.mean, 0.01);
  EXPECT_LT(t.err.max, 0.05);
  EXPECT_LT(t.ke_end, 0.1 * t.ke_peak);
}

}  // namespace
