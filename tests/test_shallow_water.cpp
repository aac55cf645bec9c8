// Physics of the 2D SPH shallow-water layer (docs/paper.md §1) against analytic solutions
// (docs/references.md sections 1 and 2) and the lake at rest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sw_fixtures.h"
#include "test_util.h"

using namespace swsph;
using namespace swsph_test;

namespace {
constexpr double g = 9.81;

double ritter_depth(double x, double t, double h0) {
  const double c0 = std::sqrt(g * h0);
  if (x <= -c0 * t) return h0;
  if (x >= 2 * c0 * t) return 0.0;
  const double a = 2 * c0 - x / t;
  return a * a / (9 * g);
}

double max_speed(const Snapshot& s) {
  double v = 0.0;
  for (size_t i = 0; i < s.x2.size(); ++i)
    v = std::max(v, std::hypot(double(s.vx2[i]), double(s.vz2[i])));
  return v;
}
}  // namespace

// Ritter's dry dam break (docs/references.md section 1). h0 = 0.3 m, spacing 0.02 m, support 0.08 m, t = 0.3 s.
// The paper's sqrt(g h) clamp is switched off: downstream of the dam the exact flow is
// supercritical (u > sqrt(g h)), which the clamp forbids (docs/equations.md).
class Ritter : public ::testing::Test {
 protected:
  static constexpr float h0 = 0.3f, s = 0.02f, width = 0.2f;
  static void SetUpTestSuite() {
    Scene sc = ritter_channel(h0, s, 2.0f, width, 0.0f);
    solver_ = new Solver(sc, "cpu");
    mass0_ = 0.0;
    for (float m : solver_->snapshot().mass2) mass0_ += m;
    solver_->run(60);
    snap_ = new Snapshot(solver_->snapshot());
  }
  static void TearDownTestSuite() {
    delete snap_;
    delete solver_;
  }
  static double depth_at(double x) {
    // mean over a strip 3 spacings wide (particles stretch along x in the fan)
    return strip_mean(*snap_, x, 1.5 * s, [](size_t i) { return snap_->depth2[i]; });
  }
  static Solver* solver_;
  static Snapshot* snap_;
  static double mass0_;
};
Solver* Ritter::solver_ = nullptr;
Snapshot* Ritter::snap_ = nullptr;
double Ritter::mass0_ = 0.0;

TEST_F(Ritter, DepthAtTheDamIsFourNinthsOfH0) {
  const double h = depth_at(0.0);
  std::printf("depth at the dam %.4f m, Ritter %.4f m\n", h, 4.0 * h0 / 9.0);
  // 4 h0 / 9 = 0.1333 m; measured 0.135 m. 5% allows for the kernel's smoothing of the fan.
  EXPECT_NEAR(h, 4.0 * h0 / 9.0, 0.05 * 4.0 * h0 / 9.0);
}

TEST_F(Ritter, DepthProfileOverTheRarefactionFan) {
  const double t = solver_->time();
  const double xa = -std::sqrt(g * h0) * t;
  double sq = 0.0, worst = 0.0;
  int n = 0;
  for (double x = xa; x <= 0.0; x += 0.05) {
    const double e = depth_at(x) - ritter_depth(x, t, h0);
    sq += e * e;
    worst = std::max(worst, std::abs(e));
    ++n;
  }
  const double rms = std::sqrt(sq / n);
  std::printf("fan: rms error %.4f m, worst %.4f m (h0 = %.2f m)\n", rms, worst, double(h0));
  // measured: rms under 3% of h0, worst 5.3% (at the head, where the kernel rounds the corner)
  EXPECT_LT(rms, 0.03 * h0);
  EXPECT_LT(worst, 0.065 * h0);
}

TEST_F(Ritter, RarefactionHeadPosition) {
  const double t = solver_->time();
  const double xa = -std::sqrt(g * h0) * t;  // -0.515 m
  // head: first x (from the still water) where the depth has dropped by 2%
  double head = 0.0;
  for (double x = -1.5; x < 0.0; x += 0.005)
    if (depth_at(x) < 0.98 * h0) {
      head = x;
      break;
    }
  // within one support radius (0.08 m) of the analytic head
  EXPECT_NEAR(head, xa, 4.0 * s);
}

TEST_F(Ritter, MassIsConservedAndTheDamFluxIsRitters) {
  double mass = 0.0, downstream = 0.0;
  for (size_t i = 0; i < snap_->x2.size(); ++i) {
    mass += snap_->mass2[i];
    if (snap_->x2[i] > 0.0f) downstream += snap_->mass2[i];
  }
  EXPECT_EQ(mass, mass0_);  // particle masses never change in the 2D layer alone
  // Mass through the dam: rho0 * (4/9 h0)(2/3 sqrt(g h0)) * t * width.
  const double expected = 1000.0 * (4.0 / 9.0) * h0 * (2.0 / 3.0) * std::sqrt(g * h0) *
                          solver_->time() * width;
  EXPECT_NEAR(downstream, expected, 0.05 * expected);
}

// Stoker's wet-bed dam break (docs/references.md section A): h0 = 1 m for x < 0, hr = 0.1 m for
// x > 0, at t = 1 s. Exact: plateau hm = 0.396175 m moving at um = 2.321355 m/s, bore at
// S t = 3.105134 m. Measured over a channel `width` wide (walls all round), from the parameters of
// `preset` (the defaults, or the paper's rules).
struct StokerRun {
  double plateau, speed, bore;
};
StokerRun stoker(const std::string& preset, float width, float spacing) {
  Scene s;
  s.name = "stoker";
  s.params = preset_params(preset);
  s.domain_min = {-4.5f, -1.0f, 0.0f};
  s.domain_max = {4.5f, 2.0f, width};
  s.water_2d.push_back(water_rectangle(-4.5f, 0.0f, 0.0f, width, 1.0f));
  s.water_2d.push_back(water_rectangle(0.0f, 0.0f, 4.5f, width, 0.1f));
  s.params.spacing_2d = spacing;
  s.params.dt = 0.002f * spacing / 0.02f;
  s.params.max_particles_3d = 0;
  s.params.ghosts = false;
  Solver sv(s, "cpu");
  sv.run(int(std::lround(1.0 / s.params.dt)));
  const Snapshot sn = sv.snapshot();
  StokerRun r{};
  // the plateau: between the rarefaction's tail (0.35 m) and the bore (3.1 m), away from both
  r.plateau = strip_mean(sn, 1.7, 0.9, [&](size_t i) { return sn.depth2[i]; });
  r.speed = strip_mean(sn, 1.7, 0.9, [&](size_t i) { return sn.vx2[i]; });
  // the bore: the first strip from downstream whose depth passes half way from hr to hm
  r.bore = 4.5;
  for (double x = 4.4; x > 0.5; x -= 0.25 * spacing)
    if (strip_mean(sn, x, spacing, [&](size_t i) { return sn.depth2[i]; }) > 0.5 * (0.1 + 0.396175)) {
      r.bore = x;
      break;
    }
  std::printf("stoker (%s, width %.2f m, spacing %.3f m): plateau %.4f m (exact 0.3962), speed %.3f "
              "m/s (2.321), bore %.3f m (3.105)\n",
              preset.c_str(), width, spacing, r.plateau, r.speed, r.bore);
  return r;
}

// With the defaults (free-slip walls, no speed clamp) the wet-bed dam break has Stoker's plateau,
// speed and bore, and the channel's width does not change it. The paper's rules (a particle
// touching a wall stops; the sqrt(g h) clamp) slow the supercritical plateau and let the width
// decide how much: why they are a preset and not the default.
TEST(Stoker, DefaultsFollowTheWetBedDamBreakAtAnyWidth) {
  const StokerRun a = stoker("default", 0.2f, 0.02f);
  EXPECT_NEAR(a.plateau, 0.396175, 0.02 * 0.396175);
  EXPECT_NEAR(a.speed, 2.321355, 0.02 * 2.321355);
  EXPECT_NEAR(a.bore, 3.105134, 0.025 * 3.105134);
  const StokerRun w = stoker("default", 0.8f, 0.02f);
  EXPECT_NEAR(w.plateau, a.plateau, 0.02 * a.plateau) << "the width changed the flow";
  EXPECT_NEAR(w.bore, a.bore, 0.02 * a.bore);
  const StokerRun p = stoker("paper", 0.2f, 0.02f);
  EXPECT_GT(std::abs(p.speed - 2.321355), 0.3 * 2.321355) << "the paper's rules were meant to slow it";
}

// Linear long waves travel at sqrt(g h) (docs/references.md section 2): a closed basin of length L = 1 m and
// depth 0.1 m sloshes with period T1 = 2 L / sqrt(g h) = 2.0193 s. A small depth step (+-2.5%)
// at the middle excites the odd modes, whose periods T1/n all divide T1: the centre of mass
// oscillates with period T1.
TEST(LongWaves, BasinSloshingPeriod) {
  Scene s;
  s.domain_min = {0.0f, -1.0f, 0.0f};
  s.domain_max = {1.0f, 1.0f, 0.1f};
  Water2D left, right;
  left.min_x = 0.0f; left.max_x = 0.5f; left.min_z = 0.0f; left.max_z = 0.1f; left.depth = 0.1025f;
  right = left;
  right.min_x = 0.5f; right.max_x = 1.0f; right.depth = 0.0975f;
  s.water_2d = {left, right};
  s.params.spacing_2d = 0.01f;
  s.params.max_particles_3d = 0;
  s.params.ghosts = false;
  s.params.wall_contact = WallContact::Slip;  // a sloshing basin has free-slip walls
  Solver solver(s, "cpu");
  std::vector<double> xc;
  const int steps = 1000;  // 5 s, about 2.5 periods
  for (int k = 0; k <= steps; ++k) {
    const Snapshot sn = solver.snapshot();
    double mx = 0.0, m = 0.0;
    for (size_t i = 0; i < sn.x2.size(); ++i) {
      mx += double(sn.mass2[i]) * sn.x2[i];
      m += sn.mass2[i];
    }
    xc.push_back(mx / m);
    if (k < steps) solver.step();
  }
  const double mean = 0.5;  // the basin is symmetric about x = 0.5
  std::vector<double> crossings;
  for (size_t k = 1; k < xc.size(); ++k) {
    const double a = xc[k - 1] - mean, b = xc[k] - mean;
    if ((a < 0) != (b < 0)) crossings.push_back(0.005 * (double(k - 1) + a / (a - b)));
  }
  ASSERT_GE(crossings.size(), 5u);
  // two crossings a period: the period from crossings 1 and 5 (two full periods)
  const double T = 0.5 * (crossings[4] - crossings[0]);
  const double T1 = 2.0 / std::sqrt(g * 0.1);
  std::printf("sloshing period %.4f s, analytic %.4f s\n", T, T1);
  EXPECT_NEAR(T, T1, 0.03 * T1);
}

namespace {
// A lake filling a 2 x 2 m basin to the surface level `level`, on a terrain.
Scene lake(const TerrainDesc& terrain, float level) {
  Scene s;
  s.domain_min = {-1.0f, -1.0f, -1.0f};
  s.domain_max = {1.0f, 2.0f, 1.0f};
  s.terrain = terrain;
  Water2D w;
  w.min_x = -1.0f; w.max_x = 1.0f; w.min_z = -1.0f; w.max_z = 1.0f;
  w.has_surface = true;
  w.surface = level;
  s.water_2d.push_back(w);
  s.params.spacing_2d = 0.04f;
  s.params.max_particles_3d = 0;
  s.params.ghosts = false;
  return s;
}

struct LakeResult {
  double max_speed, max_dev, mean_depth;
};

LakeResult run_lake(const Scene& s, float level, int steps) {
  Solver solver(s, "cpu");
  solver.run(steps);
  const Snapshot sn = solver.snapshot();
  LakeResult r{max_speed(sn), 0.0, 0.0};
  for (size_t i = 0; i < sn.x2.size(); ++i) {
    r.max_dev = std::max(r.max_dev, std::abs(double(sn.y2[i]) - level));
    r.mean_depth += sn.depth2[i];
  }
  r.mean_depth /= double(sn.x2.size());
  std::printf("lake: max speed %.2e m/s, max surface deviation %.2e m, mean depth %.3f m\n",
              r.max_speed, r.max_dev, r.mean_depth);
  return r;
}
}  // namespace

// Lake at rest, flat terrain: the lattice with depth-following boundary particles is an
// equilibrium. After 1000 steps: speed under 1e-4 sqrt(g h) and surface flat to 1e-4 of the
// depth (measured: 8e-6 m/s and 1.5e-7 m, the float rounding of the start-up's fixed point).
TEST(LakeAtRest, FlatTerrain) {
  TerrainDesc flat;
  const float level = 0.2f;
  const LakeResult r = run_lake(lake(flat, level), level, 1000);
  const double c = std::sqrt(g * 0.2);
  EXPECT_LT(r.max_speed, 1e-4 * c);
  EXPECT_LT(r.max_dev, 1e-4 * 0.2);
}

// Lake at rest on a sloped, bumpy terrain. The initial masses follow the local depth, but eq. 3
// returns the kernel-smoothed depth, so the surface starts off flat by O(R^2 curvature) and the
// lake relaxes; the viscosity damps the motion. After 1000 steps (5 s): speed under 1% of
// sqrt(g h) and the surface flat to 2% of the mean depth (measured: 1.8e-3 m/s = 0.1% of
// sqrt(g h), 7e-4 m = 0.25% of the depth).
TEST(LakeAtRest, SlopedBumpyTerrain) {
  TerrainDesc t;
  t.type = TerrainDesc::Type::Bumps;
  t.slope_x = 0.05f;
  t.bumps = {{0.3f, 0.2f, 0.3f, 0.08f}, {-0.4f, -0.3f, 0.25f, -0.05f}};
  const float level = 0.3f;
  const LakeResult r = run_lake(lake(t, level), level, 1000);
  const double c = std::sqrt(g * r.mean_depth);
  EXPECT_LT(r.max_speed, 0.01 * c);
  EXPECT_LT(r.max_dev, 0.02 * r.mean_depth);
}
