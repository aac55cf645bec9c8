// Position Based Fluids (docs/paper.md §2) on the CPU backend: the per-particle functions of
// src/core/pbf.h on hand-built configurations, then whole-solver scenes (resting tank, iteration
// convergence, Martin & Moyce dam break, collisions with terrain and obstacles).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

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

// Median distance of a particle to its nearest neighbour (brute force).
float median_nearest(const std::vector<Vec3>& p) {
  std::vector<float> nn(p.size(), 1e30f);
#pragma omp parallel for
  for (int i = 0; i < int(p.size()); ++i)
    for (size_t j = 0; j < p.size(); ++j)
      if (j != size_t(i)) nn[size_t(i)] = std::min(nn[size_t(i)], length(p[size_t(i)] - p[j]));
  std::nth_element(nn.begin(), nn.begin() + long(nn.size() / 2), nn.end());
  return nn[nn.size() / 2];
}

double kinetic_energy(const Snapshot& s, float m) {
  double e = 0.0;
  for (size_t i = 0; i < s.vx3.size(); ++i)
    e += 0.5 * m * (s.vx3[i] * s.vx3[i] + s.vy3[i] * s.vy3[i] + s.vz3[i] * s.vz3[i]);
  return e;
}

// Sorted copy of a point set with its cell ranges (a counting sort, as the backends do).
struct HostGridForTest {
  std::vector<Vec3> sorted;
  std::vector<int> start, end;
  void build(const GridGeom3D& g, const std::vector<Vec3>& p) {
    const int nc = g.num_buckets();
    std::vector<int> count(static_cast<size_t>(nc) + 1, 0);
    for (const Vec3& q : p) ++count[size_t(g.bucket_of(q)) + 1];
    for (int k = 0; k < nc; ++k) count[size_t(k) + 1] += count[size_t(k)];
    start.assign(count.begin(), count.end() - 1);
    end.assign(count.begin() + 1, count.end());
    sorted.resize(p.size());
    std::vector<int> fill = start;
    for (const Vec3& q : p) sorted[size_t(fill[size_t(g.bucket_of(q))]++)] = q;
  }
};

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
  const PbfDensityLambda r = pbf_density_lambda(c, p.data(), centre, AllNeighbors{int(p.size())}, nullptr, SerialSum{});
  EXPECT_NEAR(r.rho / c.pbf_rho0, 1.0f, 1e-5f);  // float sums of ~30 terms
  EXPECT_EQ(r.lambda, 0.0f);
  // pbf_rho0 close to the physical rest density (the lattice sum approximates the integral)
  EXPECT_NEAR(c.pbf_rho0 / 1000.0f, 1.0f, 0.1f);
}

TEST(PbfStages, TwoParticles) {
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.0f);
  const float R = c.support_3d;
  std::vector<Vec3> p{{0, 0, 0}, {0.4f * R, 0.1f * R, -0.05f * R}};
  const AllNeighbors nb{2};
  // Two particles are far below rest density: the unilateral constraint is inactive, lambda = 0
  // (no attraction at a free surface).
  const PbfDensityLambda r0 = pbf_density_lambda(c, p.data(), 0, nb, nullptr, SerialSum{});
  const PbfDensityLambda r1 = pbf_density_lambda(c, p.data(), 1, nb, nullptr, SerialSum{});
  EXPECT_LT(r0.rho, c.pbf_rho0);
  EXPECT_FLOAT_EQ(r0.rho, r1.rho);
  EXPECT_EQ(r0.lambda, 0.0f);
  // lambda has the opposite sign of C (M&M eq. 11).
  EXPECT_LT(pbf_lambda(0.1f, {1, 0, 0}, 2.0f, c.pbf_eps), 0.0f);
  EXPECT_EQ(pbf_lambda(0.0f, {1, 0, 0}, 2.0f, c.pbf_eps), 0.0f);
  // an isolated particle without relaxation (pbf_relaxation = 0): no gradient, no correction
  EXPECT_EQ(pbf_lambda(0.0f, {0, 0, 0}, 0.0f, 0.0f), 0.0f);
  EXPECT_EQ(pbf_lambda(0.5f, {0, 0, 0}, 0.0f, 0.0f), 0.0f);
  // With negative lambdas (compression) the pair is pushed apart along the line of centres;
  // the corrections are equal and opposite (M&M eq. 12 is antisymmetric in i, j).
  std::vector<float> lambda{-1e-3f, -3e-3f};
  const Vec3 d0 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 0, nb, nullptr, SerialSum{});
  const Vec3 d1 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 1, nb, nullptr, SerialSum{});
  const Vec3 sum = d0 + d1;
  EXPECT_LT(length(sum), 1e-6f * length(d0));
  const Vec3 u = p[0] - p[1];
  EXPECT_GT(dot(d0, u), 0.0f);                                        // 0 moves away from 1
  EXPECT_NEAR(length(cross(d0, u)), 0.0f, 1e-5f * length(d0) * length(u));  // along the line
  // Positive lambdas (a stretched constraint, if one were allowed) pull the pair together.
  std::vector<float> pos{1e-3f, 1e-3f};
  EXPECT_LT(dot(pbf_correction(c, p.data(), pos.data(), Vec3{0, 0, 0}, 0, nb, nullptr, SerialSum{}), u), 0.0f);
}

TEST(PbfStages, ScorrIsRepulsiveAndSymmetric) {
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.1f);
  std::vector<Vec3> p{{0, 0, 0}, {0.25f * c.support_3d, 0, 0}};
  std::vector<float> lambda{0.0f, 0.0f};
  const AllNeighbors nb{2};
  const Vec3 d0 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 0, nb, nullptr, SerialSum{});
  const Vec3 d1 = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, 1, nb, nullptr, SerialSum{});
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
    const PbfDensityLambda r = pbf_density_lambda(c, p.data(), i, nb, nullptr, SerialSum{});
    EXPECT_GT(r.rho, c.pbf_rho0) << i;
    EXPECT_LT(r.lambda, 0.0f) << i;
    lambda[size_t(i)] = r.lambda;
  }
  std::vector<Vec3> dp(static_cast<size_t>(n));
  Vec3 total{0, 0, 0};
  float scale = 0.0f;
  for (int i = 0; i < n; ++i) {
    dp[size_t(i)] = pbf_correction(c, p.data(), lambda.data(), Vec3{0, 0, 0}, i, nb, nullptr, SerialSum{});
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
  const float r = c.radius_3d;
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

TEST(PbfStages, RestitutionReflectsTheNormalVelocity) {
  Scene sc = box_scene({0, 0, 0}, {1, 1, 1});
  sc.params.collision_restitution = 0.5f;
  sc.water_3d.push_back(block({0.4f, 0.4f, 0.4f}, {0.5f, 0.5f, 0.5f}));
  const SimConst c = make_sim_const(sc);
  // a particle that would pass 1 cm through the floor, projected back onto it
  const Vec3 x{0.5f, c.radius_3d + 0.005f, 0.5f}, v_pred{0.3f, -3.0f, 0.0f};
  const Vec3 p = pbf_collide(c, x + c.params.dt * v_pred, x);
  EXPECT_FLOAT_EQ(p.y, c.radius_3d);
  const Vec3 v = pbf_velocity(c, x, p, v_pred);
  EXPECT_NEAR(v.y, 1.5f, 1e-4f);  // -e v_pred . n
  EXPECT_NEAR(v.x, 0.3f, 1e-5f);  // tangential slip
  // e = 0 (the default): the velocity is the projection's, (p - x) / dt
  SimConst c0 = c;
  c0.params.collision_restitution = 0.0f;
  EXPECT_NEAR(pbf_velocity(c0, x, p, v_pred).y, -0.005f / c.params.dt, 1e-4f);
}

TEST(PbfStages, GridVisitorMatchesBruteForce) {
  // PbfGridNeighbors over a sorted grid visits the same pairs as brute force: the same density,
  // lambda and correction on a jittered block (to float rounding: the sums run in other orders).
  const float s = 0.05f;
  const SimConst c = stage_const(s, 0.0f);
  std::vector<Vec3> p;
  unsigned seed = 7;
  auto jitter = [&] {
    seed = seed * 1664525u + 1013904223u;
    return (float(seed >> 8) / float(1u << 24) - 0.5f) * 0.4f * s;
  };
  for (int a = 0; a < 8; ++a)
    for (int b = 0; b < 8; ++b)
      for (int e = 0; e < 8; ++e) {
        const float qx = a * 0.9f * s + jitter(), qy = b * 0.9f * s + jitter();
        p.push_back({qx, qy, e * 0.9f * s + jitter()});
      }
  const int n = int(p.size());
  GridGeom3D g = make_grid_3d({-0.1f, -0.1f, -0.1f}, c.support_3d, 8, 8, 8, 1 << 21);
  HostGridForTest grid;
  grid.build(g, p);
  const GridView3D view{g, grid.start.data(), grid.end.data()};
  const PbfGridNeighbors gn{view, grid.sorted.data(), c.support_3d};
  const AllNeighbors all{n};
  std::vector<float> l_all(static_cast<size_t>(n)), l_grid(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const PbfDensityLambda a = pbf_density_lambda(c, grid.sorted.data(), k, all, nullptr, SerialSum{});
    const PbfDensityLambda b = pbf_density_lambda(c, grid.sorted.data(), k, gn, nullptr, SerialSum{});
    EXPECT_NEAR(a.rho, b.rho, 1e-5f * a.rho);
    l_all[size_t(k)] = a.lambda;
    l_grid[size_t(k)] = b.lambda;
  }
  for (int k = 0; k < n; ++k) {
    const Vec3 a = pbf_correction(c, grid.sorted.data(), l_all.data(), Vec3{0, 0, 0}, k, all, nullptr, SerialSum{});
    const Vec3 b = pbf_correction(c, grid.sorted.data(), l_grid.data(), Vec3{0, 0, 0}, k, gn, nullptr, SerialSum{});
    EXPECT_LT(length(a - b), 1e-4f * s);
  }
}

// ---------------------------------------------------------------------------------------------
// whole solver

// The solver tests run on one thread: their few thousand particles stay below the PBF loops'
// parallel threshold anyway, and on a shared machine the fork-joins of the (empty) 2D stages
// would dominate the run time. ThreadCountDoesNotMatter covers the parallel path.
class OneThread : public ::testing::Environment {
 public:
  void SetUp() override {
#ifdef _OPENMP
    omp_set_num_threads(1);
#endif
  }
};
const ::testing::Environment* const one_thread =
    ::testing::AddGlobalTestEnvironment(new OneThread);

TEST(PbfSolver, ThreadCountDoesNotMatter) {
  // 24 x 24 x 16 = 9216 particles (above the parallel threshold), a few steps of a dam break on
  // 1 and on 2 threads: every loop is a gather, so the results are bitwise equal.
  const float s = 0.02f;
  Scene sc = box_scene({0, 0, 0}, {1.2f, 0.6f, 0.32f});
  sc.params.spacing_3d = s;
  sc.params.dt = 0.002f;
  sc.params.max_particles_3d = 10000;
  sc.water_3d.push_back(block({0, 0, 0}, {24 * s, 24 * s, 16 * s}, {0.5f, 0, 0}));
  auto run = [&](int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    Solver solver(sc, "cpu");
    solver.run(5);
#ifdef _OPENMP
    omp_set_num_threads(1);
#endif
    return solver.snapshot();
  };
  const Snapshot a = run(1), b = run(2);
  ASSERT_EQ(a.x3.size(), size_t(24 * 24 * 16));
  EXPECT_EQ(a.x3, b.x3);
  EXPECT_EQ(a.y3, b.y3);
  EXPECT_EQ(a.z3, b.z3);
  EXPECT_EQ(a.vx3, b.vx3);
  EXPECT_EQ(a.id3, b.id3);
}

struct TankResult {
  DensityError err;
  double ke_peak, ke_last;  // J: the largest over the run, the largest over its last 100 steps
  int n;
  bool inside;
  float nearest;  // median nearest-neighbour distance, m
};

// 12 x 16 x 12 particles at the default spacing (0.05 m) in a 0.6 x 1 x 0.6 m box, default time
// step (5 ms) and constants.
TankResult run_tank(int iterations, int steps) {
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
    const double ke = kinetic_energy(solver.snapshot(), c.mass_3d);
    out.ke_peak = std::max(out.ke_peak, ke);
    if (k >= steps - 100) out.ke_last = std::max(out.ke_last, ke);
  }
  const std::vector<Vec3> p = positions(solver.snapshot());
  out.n = int(p.size());
  out.inside = true;
  for (const Vec3& q : p)
    out.inside &= q.x >= 0 && q.x <= 0.6f && q.y >= 0 && q.y <= 1.0f && q.z >= 0 && q.z <= 0.6f;
  out.err = density_error(c, p);
  out.nearest = median_nearest(p);
  return out;
}

TEST(PbfSolver, RestingTank) {
  const TankResult t = run_tank(4, 600);
  const double mass = 12 * 16 * 12 * 1000.0 * 0.05 * 0.05 * 0.05;
  std::printf("resting tank (4 iterations, 3 s): density error mean %.3f%% max %.3f%%; KE peak "
              "%.3g J, last 0.5 s at most %.3g J (rms speed %.3g m/s); nearest neighbour %.2f s\n",
              100 * t.err.mean, 100 * t.err.max, t.ke_peak, t.ke_last,
              std::sqrt(2 * t.ke_last / mass), t.nearest / 0.05f);
  EXPECT_EQ(t.n, 12 * 16 * 12);
  EXPECT_TRUE(t.inside);
  // The bound on the mean. The maximum sits at the bottom, where the fixed iteration
  // count leaves the hydrostatic compression of 16 layers (measured about 1.5%): 5% bounds it.
  EXPECT_LT(t.err.mean, 0.01);
  EXPECT_LT(t.err.max, 0.05);
  // The settling motion (the column sinks by its compression) decays: over the last 0.5 s the
  // kinetic energy stays below 2% of its peak (measured: about 1%, the residual sloshing of the
  // settled column, which moves with rounding), and the rms speed below 5% of the speed of a
  // fall through one spacing, sqrt(2 g s) = 0.99 m/s.
  EXPECT_LT(t.ke_last, 0.02 * t.ke_peak);
  EXPECT_LT(std::sqrt(2 * t.ke_last / mass), 0.05);
  // the lattice spacing survives: no clumping, no voids
  EXPECT_GT(t.nearest, 0.9f * 0.05f);
}

TEST(PbfSolver, DensityErrorFallsWithIterations) {
  double prev = 1.0;
  for (int it : {1, 2, 4, 8}) {
    const TankResult t = run_tank(it, 150);
    std::printf("%d iterations: density error mean %.4f%% max %.3f%%\n", it, 100 * t.err.mean,
                100 * t.err.max);
    EXPECT_LT(t.err.mean, prev) << it << " iterations";
    EXPECT_TRUE(t.inside);
    prev = t.err.mean;
  }
}

// Martin & Moyce 1952, a = 2.25 in, docs/references.md section 3: the points up to Z = 4 (and the
// next, Z = 4.134). With a frictionless floor the simulated front leads the experiment by up to
// 12% (+9.9%, +12.3%, +9.2%, +7.7%, +5.9%), and the lead grows with resolution: PBF has no
// resistance in the thin tongue at the front, where the real flow's is largest (Dressler 1952's
// frictional dam break; the experiment's gate lift adds to the early lag). With Coulomb floor
// friction mu = 0.5 (collision_friction, docs/pbf.md) the front stays within the 10%
// (measured +6.7%, +8.3%, +4.9%, +3.9%, +1.6%).
TEST(PbfSolver, DamBreakFollowsMartinMoyce) {
  const double T_mm[] = {0.832, 1.219, 1.997, 2.547, 3.345};
  const double Z_mm[] = {1.217, 1.474, 2.292, 2.995, 4.134};
  // Column a = 0.2 m wide and 2a high, 16 x 32 x 4 particles (s = a / 16), in a tank 6a long
  // with slip walls; dt = 1 ms keeps the front below a third of a spacing per step.
  const float a = 0.2f, s = a / 16;
  Scene sc = box_scene({0, 0, 0}, {6 * a, 3 * a, 4 * s});
  sc.params.spacing_2d = 2 * s;
  sc.params.spacing_3d = s;
  sc.params.dt = 0.001f;
  sc.params.max_particles_3d = 4000;
  sc.params.collision_friction = 0.5f;
  sc.water_3d.push_back(block({0, 0, 0}, {a, 2 * a, 4 * s}));
  Solver solver(sc, "cpu");
  const long n0 = solver.counters().n3d;
  const double Tscale = std::sqrt(2.0 * 9.81 / a);
  // front: the leading particle's edge (centre + s/2), so that Z(0) = 1
  auto front = [&] {
    const Snapshot snap = solver.snapshot();
    return (*std::max_element(snap.x3.begin(), snap.x3.end()) + 0.5f * s) / a;
  };
  double T0 = 0.0, Z0 = front();
  for (int k = 0; k < 5; ++k) {
    double T1 = T0, Z1 = Z0;
    while (T1 < T_mm[k]) {
      T0 = T1;
      Z0 = Z1;
      solver.step();
      T1 = solver.time() * Tscale;
      Z1 = front();
    }
    const double Z = Z0 + (Z1 - Z0) * (T_mm[k] - T0) / (T1 - T0);  // at T_mm exactly
    std::printf("T = %.3f: Z = %.3f, Martin & Moyce %.3f (%+.1f%%)\n", T_mm[k], Z, Z_mm[k],
                100 * (Z / Z_mm[k] - 1));
    EXPECT_NEAR(Z / Z_mm[k], 1.0, 0.10) << "T = " << T_mm[k];
    T0 = T1;
    Z0 = Z1;
  }
  EXPECT_EQ(solver.counters().n3d, n0);
  // Spacing stays even (the poly6 gradient, which vanishes at r = 0, lets particles pair up:
  // median nearest-neighbour distance 0.25 s there; the spiky gradient keeps about 0.8 s).
  const float nn = median_nearest(positions(solver.snapshot()));
  std::printf("median nearest-neighbour distance %.2f s\n", nn / s);
  EXPECT_GT(nn, 0.6f * s);
}

// Coulomb floor friction: a lone particle sliding on the floor at v0 decelerates at mu g
// (v = v0 - mu g t) until it stops, and never turns back; without friction it keeps v0.
TEST(PbfSolver, FloorFrictionDeceleratesAtMuG) {
  for (const float mu : {0.0f, 0.5f}) {
    const float s = 0.05f, v0 = 2.0f;
    Scene sc = box_scene({0, 0, 0}, {4, 1, 4 * s});
    sc.params.spacing_3d = s;
    sc.params.dt = 0.001f;
    sc.params.max_particles_3d = 10;
    sc.params.collision_friction = mu;
    sc.water_3d.push_back(block({0.5f, 0, s}, {0.5f + s, s, 2 * s}, {v0, 0, 0}));
    Solver solver(sc, "cpu");
    ASSERT_EQ(solver.counters().n3d, 1);
    for (int k = 0; k < 200; ++k) solver.step();
    const double t = solver.time();
    const Snapshot a = solver.snapshot();
    const double expect = v0 - mu * 9.81 * t;
    std::printf("mu = %.1f: v after %.3f s = %.4f m/s (v0 - mu g t = %.4f)\n", mu, t, a.vx3[0],
                expect);
    EXPECT_NEAR(a.vx3[0], expect, 0.01 * v0);
    for (int k = 0; k < 300; ++k) solver.step();  // past the stop at v0 / (mu g) = 0.41 s
    const Snapshot b = solver.snapshot();
    if (mu > 0.0f) {
      EXPECT_NEAR(b.vx3[0], 0.0f, 1e-6f);
      EXPECT_NEAR(b.x3[0], a.x3[0] + expect * expect / (2 * mu * 9.81), 0.02 * s + 1e-3);
    } else {
      EXPECT_NEAR(b.vx3[0], v0, 1e-4f);
    }
  }
}

// A block dropped onto bumpy terrain and onto a box and a cylinder standing on it.
TEST(PbfSolver, DropOnTerrainAndObstacles) {
  const float s = 0.04f;
  Scene sc = box_scene({0, 0, 0}, {1.2f, 1.2f, 0.8f});
  sc.terrain.type = TerrainDesc::Type::Bumps;
  sc.terrain.height = 0.05f;
  sc.terrain.bumps.push_back({0.3f, 0.4f, 0.15f, 0.12f});
  sc.terrain.bumps.push_back({0.8f, 0.2f, 0.1f, 0.08f});
  Obstacle box;
  box.type = Obstacle::Type::Box;
  box.min_x = 0.55f; box.max_x = 0.75f; box.min_z = 0.3f; box.max_z = 0.5f; box.top = 0.3f;
  Obstacle cyl;
  cyl.type = Obstacle::Type::Cylinder;
  cyl.cx = 0.95f; cyl.cz = 0.55f; cyl.radius = 0.1f; cyl.top = 0.25f;
  sc.obstacles = {box, cyl};
  sc.params.spacing_3d = s;
  sc.params.spacing_2d = 0.05f;
  sc.params.dt = 0.004f;
  sc.params.max_particles_3d = 4000;
  sc.water_3d.push_back(block({0.2f, 0.45f, 0.2f}, {1.0f, 0.65f, 0.6f}, {0.3f, -0.5f, 0.0f}));
  Solver solver(sc, "cpu");
  const long n0 = solver.counters().n3d;
  ASSERT_GE(n0, 1000);
  int below = 0, inside = 0, outside = 0, on_box_max = 0;
  for (int k = 0; k < 300; ++k) {
    solver.step();
    if (k % 5 != 4) continue;
    const Snapshot snap = solver.snapshot();
    ASSERT_EQ(long(snap.x3.size()), n0);
    int on_box = 0;
    for (size_t i = 0; i < snap.x3.size(); ++i) {
      const float x = snap.x3[i], y = snap.y3[i], z = snap.z3[i];
      on_box += x > box.min_x && x < box.max_x && z > box.min_z && z < box.max_z &&
                y < box.top + 2 * s;
      below += y < terrain_height(sc.terrain, x, z);
      outside += x < 0 || x > 1.2f || y < 0 || y > 1.2f || z < 0 || z > 0.8f;
      const float rx = x - cyl.cx, rz = z - cyl.cz;
      inside += (x > box.min_x && x < box.max_x && z > box.min_z && z < box.max_z && y < box.top) ||
                (rx * rx + rz * rz < cyl.radius * cyl.radius && y < cyl.top);
    }
    on_box_max = std::max(on_box_max, on_box);
  }
  EXPECT_EQ(below, 0);
  EXPECT_EQ(inside, 0);
  EXPECT_EQ(outside, 0);
  // the tops were hit: water landed on the box (it flows off later: the walls are slip)
  EXPECT_GT(on_box_max, 20);
}

}  // namespace
