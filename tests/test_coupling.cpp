// The coupling of the 2D layer and the 3D particles (docs/paper.md §3, §4, §5): the shared per-particle
// functions of core/coupling.h on hand-built neighbourhoods, the CPU stages on a backend driven
// stage by stage, and whole scene runs (mass conservation, a drop settling, capacity).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/coupling.h"
#include "core/setup.h"
#include "core/step_sequence.h"
#include "cpu/cpu_backend.h"
#include "core/host_grid.h"
#include "splash_basin.h"
#include "test_util.h"
#include "swsph/swsph.hpp"

using namespace swsph;

namespace {

// A square pool of still water, walls all round.
Scene pool(float size, float depth, float spacing, int capacity) {
  Scene s;
  s.name = "pool";
  s.domain_min = {0.0f, -0.5f, 0.0f};
  s.domain_max = {size, 3.5f, size};
  Water2D w;
  w.min_x = 0.0f; w.max_x = size; w.min_z = 0.0f; w.max_z = size;
  w.depth = depth;
  s.water_2d.push_back(w);
  s.params.spacing_2d = spacing;
  s.params.spacing_3d = 0.5f * spacing;
  s.params.max_particles_3d = capacity;
  return s;
}

// Table 1, scene 1 column, and the paper's dt (the paper's threshold form).
SimConst table1_const() {
  SimConst c = make_sim_const(pool(1.0f, 0.2f, 0.05f, 100));
  c.params.dt = 0.005f;
  c.params.spawn_thresholds = SpawnThresholds::Paper;
  c.params.alpha_height = 0.3f;
  c.params.gamma_3d = 3.0f;
  c.params.gamma_top = 0.10f;
  c.params.gamma_steep = 0.15f;
  c.params.k_top = 0.3f;
  c.params.k_steep = 0.2f;
  return c;
}

// A hand-built neighbourhood: particle 0 at p0 with depth h, h_prev and acceleration a; the other
// particles on a ring of radius r around it with surface heights y[k]. Sorted by cell as the
// backend does; `self` is particle 0's index after sorting.
struct Hood {
  Fluid2DArrays<HostVector> f;  // every field of the table (fields.h)
  HostGrid grid;
  int self = 0;
  Fluid2D view() { return f.view(int(f.x.size())); }
  GridView2D grid_view(const SimConst& c) const {
    return {c.grid2d, grid.cell_start.data(), grid.cell_end.data()};
  }
};

Hood make_hood(const SimConst& c, Vec2 p0, float h, float h_prev, Vec2 a, float ring,
               const std::vector<float>& y) {
  std::vector<Vec2> x{p0};
  std::vector<float> ys{h};
  for (size_t k = 0; k < y.size(); ++k) {
    const float t = 2.0f * kPi * float(k) / float(y.size());
    x.push_back({p0.x + ring * std::cos(t), p0.z + ring * std::sin(t)});
    ys.push_back(y[k]);
  }
  Hood hd;
  hd.grid.build(c.grid2d, x.data(), int(x.size()));
  hd.f.resize(x.size());  // every field zero
  const Fluid2D f = hd.view();
  for (int k = 0; k < f.n; ++k) {
    const int o = hd.grid.order[size_t(k)];
    f.x[k] = x[size_t(o)];
    f.s[k] = f.s_prev[k] = {x[size_t(o)].x, ys[size_t(o)], x[size_t(o)].z};
    f.h[k] = o == 0 ? h : ys[size_t(o)];
    f.h_prev[k] = o == 0 ? h_prev : ys[size_t(o)];
    f.a[k] = o == 0 ? a : Vec2{0, 0};
    f.m[k] = f.rho[k] = f.inv_rho[k] = 1.0f;
    f.id[k] = o;
    if (o == 0) hd.self = k;
  }
  return hd;
}

double norm3(Vec3 v) { return std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z); }

void expect_vec3_near(Vec3 got, double ex, double ey, double ez, double tol) {
  EXPECT_NEAR(got.x, ex, tol);
  EXPECT_NEAR(got.y, ey, tol);
  EXPECT_NEAR(got.z, ez, tol);
}

}  // namespace

// ---- classification and the rise test ----

TEST(Spawn, ClassificationAtAndAroundThresholds) {
  SimConst c = table1_const();  // gamma_top 0.10, gamma_steep 0.15
  SpawnLimits t = spawn_limits(c, 0.2f);
  EXPECT_EQ(classify_spawn(t, 0.0f), kSpawnTop);
  EXPECT_EQ(classify_spawn(t, c.params.gamma_top), kSpawnTop);  // hdiff <= gamma_top
  EXPECT_EQ(classify_spawn(t, std::nextafter(c.params.gamma_top, 1.0f)), kSpawnSplash);
  EXPECT_EQ(classify_spawn(t, 0.125f), kSpawnSplash);
  EXPECT_EQ(classify_spawn(t, std::nextafter(c.params.gamma_steep, 0.0f)), kSpawnSplash);
  EXPECT_EQ(classify_spawn(t, c.params.gamma_steep), kSpawnSteep);  // gamma_steep <= hdiff
  EXPECT_EQ(classify_spawn(t, 1.0f), kSpawnSteep);
  // Equal thresholds: no Splash band; the value itself is Top (tested first).
  c.params.gamma_top = c.params.gamma_steep = 0.15f;
  t = spawn_limits(c, 0.2f);
  EXPECT_EQ(classify_spawn(t, 0.15f), kSpawnTop);
  EXPECT_EQ(classify_spawn(t, std::nextafter(0.15f, 1.0f)), kSpawnSteep);
  // alpha_splash runs from 0 at gamma_top to 1 at gamma_steep
  const SpawnLimits d = spawn_limits(table1_const(), 0.2f);
  EXPECT_FLOAT_EQ(splash_weight(d, 0.10f), 0.0f);
  EXPECT_NEAR(splash_weight(d, 0.125f), 0.5f, 1e-6);
  EXPECT_FLOAT_EQ(splash_weight(d, 0.15f), 1.0f);
}

TEST(Spawn, RiseRateTestIsStrict) {
  const SimConst c = table1_const();  // gamma_3d = 3 m/s, dt = 0.005
  const SpawnLimits t = spawn_limits(c, 0.2f);
  EXPECT_FALSE(rises_fast(t, 3.0f));
  EXPECT_TRUE(rises_fast(t, std::nextafter(3.0f, 4.0f)));
  EXPECT_FLOAT_EQ(rise_rate(c, 0.22f, 0.2f), (0.22f - 0.2f) / 0.005f);
  // a falling or still surface never spawns
  EXPECT_FALSE(rises_fast(t, rise_rate(c, 0.2f, 0.2f)));
  EXPECT_FALSE(rises_fast(t, rise_rate(c, 0.1f, 0.2f)));
}

// The paper's form takes Table 1's numbers as they are, at any depth; the scaled form is
// gamma_3d_ratio sqrt(g h) and gamma_top_ratio, gamma_steep_ratio times the 2D support radius.
TEST(Spawn, ThresholdsOfBothForms) {
  SimConst c = table1_const();
  for (float h : {0.0f, 0.2f, 3.0f}) {
    const SpawnLimits t = spawn_limits(c, h);
    EXPECT_EQ(t.rise, 3.0f);
    EXPECT_EQ(t.top, 0.10f);
    EXPECT_EQ(t.steep, 0.15f);
  }
  c.params.spawn_thresholds = SpawnThresholds::Scaled;
  c.params.gamma_3d_ratio = 0.8f;
  c.params.gamma_top_ratio = 0.2f;
  c.params.gamma_steep_ratio = 0.5f;
  const double R = 4.0 * 0.05;  // the pool's support: 4 spacings of 0.05 m
  ASSERT_FLOAT_EQ(c.support_2d, float(R));
  for (double h : {0.05, 0.5, 2.0}) {
    const SpawnLimits t = spawn_limits(c, float(h));
    EXPECT_NEAR(t.rise, 0.8 * std::sqrt(9.81 * h), 1e-6 * t.rise);
    EXPECT_NEAR(t.top, 0.2 * R, 1e-7);
    EXPECT_NEAR(t.steep, 0.5 * R, 1e-7);
  }
  EXPECT_EQ(spawn_limits(c, -1.0f).rise, 0.0f);  // no depth: any rise spawns
  // a rise of 1.1 sqrt(g h) spawns at ratio 1 and not at ratio 1.2, at every depth
  for (float h : {0.01f, 0.3f, 5.0f}) {
    const float rate = 1.1f * std::sqrt(9.81f * h);
    c.params.gamma_3d_ratio = 1.0f;
    EXPECT_TRUE(rises_fast(spawn_limits(c, h), rate)) << h;
    c.params.gamma_3d_ratio = 1.2f;
    EXPECT_FALSE(rises_fast(spawn_limits(c, h), rate)) << h;
  }
}

// Each kind on a hand-built neighbourhood: eq. 7 to 13 evaluated by hand.
TEST(Spawn, InitialPositionAndVelocityOfEachKind) {
  const SimConst c = table1_const();
  const float h = 0.2f, hp = 0.18f;  // rate 4 m/s > gamma_3d
  const double rate = (double(h) - double(hp)) / 0.005;
  const Vec2 a{3.0f, -4.0f};        // direction (0.6, -0.8)
  const Vec2 p0{0.5f, 0.5f};
  const double g = c.params.gravity;
  struct Case { float hdiff; int kind; };
  for (const Case cs : {Case{0.05f, kSpawnTop}, Case{0.095f, kSpawnTop}, Case{0.12f, kSpawnSplash},
                        Case{0.14f, kSpawnSplash}, Case{0.155f, kSpawnSteep}, Case{0.30f, kSpawnSteep}}) {
    // ring heights: one neighbour at h + hdiff, one at h - 0 (flat), the rest at h
    std::vector<float> y(8, h);
    y[3] = h + cs.hdiff;
    Hood hd = make_hood(c, p0, h, hp, a, 0.5f * c.support_2d, y);
    SpawnCandidate sc;
    ASSERT_TRUE(spawn_candidate(c, hd.grid_view(c), hd.view(), hd.self, &sc));
    const double hdiff = double(h + cs.hdiff) - double(h);
    EXPECT_EQ(sc.kind, cs.kind) << "hdiff " << cs.hdiff;
    // eq. 7, 8
    expect_vec3_near(sc.x, p0.x, (1 - 0.3) * h + 0.3 * double(h + cs.hdiff), p0.z, 1e-6);
    // eq. 9 to 13
    const double top_y = 0.3 * rate;
    const double ss = std::sqrt(g * h);
    const double st_x = 0.6 * ss, st_z = -0.8 * ss, st_y = 0.2 * rate;
    double ex, ey, ez;
    if (cs.kind == kSpawnTop) {
      ex = 0; ey = top_y; ez = 0;
    } else if (cs.kind == kSpawnSteep) {
      ex = st_x; ey = st_y; ez = st_z;
    } else {
      const double w = (hdiff - 0.10) / (0.15 - 0.10);
      ex = w * st_x; ey = w * st_y + (1 - w) * top_y; ez = w * st_z;
    }
    expect_vec3_near(sc.v, ex, ey, ez, 2e-4 * std::max(1.0, norm3(sc.v)));
  }
}

TEST(Spawn, NoSpawnBelowTheRiseRate) {
  const SimConst c = table1_const();
  Hood hd = make_hood(c, {0.5f, 0.5f}, 0.2f, 0.19f, {1, 0}, 0.05f, std::vector<float>(6, 0.2f));
  SpawnCandidate sc;
  EXPECT_FALSE(spawn_candidate(c, hd.grid_view(c), hd.view(), hd.self, &sc));  // 2 m/s < 3 m/s
}

TEST(Spawn, SteepWithoutAccelerationLeavesVertically) {
  const SimConst c = table1_const();
  const Vec3 v = velocity_steep(c, 4.0f, {0.0f, 0.0f}, 0.2f);
  EXPECT_EQ(v.x, 0.0f);
  EXPECT_EQ(v.z, 0.0f);
  EXPECT_FLOAT_EQ(v.y, 0.2f * 4.0f);
}

TEST(Spawn, ConservingModeNeedsTheMass) {
  SimConst c = table1_const();
  c.params.mass_mode = MassMode::Conserve;
  EXPECT_FALSE(has_mass_to_spawn(c, 1.99f * c.mass_3d));
  EXPECT_TRUE(has_mass_to_spawn(c, 2.0f * c.mass_3d));
  c.params.mass_mode = MassMode::Paper;
  EXPECT_TRUE(has_mass_to_spawn(c, 0.0f));
}

// ---- deletion test ----

TEST(Delete, BelowEveryNeighbourOnly) {
  const SimConst c = table1_const();
  std::vector<float> y(8, 0.2f);
  Hood hd = make_hood(c, {0.5f, 0.5f}, 0.2f, 0.2f, {0, 0}, 0.5f * c.delete_radius, y);
  const GridView2D g = hd.grid_view(c);
  const Vec3 falling{0.0f, -2.0f, 0.0f};  // not at rest: the paper's rule alone
  EXPECT_EQ(deletion_neighbours(c, g, hd.f.s.data(), {0.5f, 0.1f, 0.5f}, falling), 9);
  EXPECT_EQ(deletion_neighbours(c, g, hd.f.s.data(), {0.5f, 0.2f, 0.5f}, falling), 0);  // equal
  // one neighbour lower than the particle: kept
  hd.f.s[size_t(hd.self == 0 ? 1 : 0)].y = 0.05f;
  EXPECT_EQ(deletion_neighbours(c, g, hd.f.s.data(), {0.5f, 0.1f, 0.5f}, falling), 0);
  // no neighbour at all (dry land): kept
  EXPECT_EQ(deletion_neighbours(c, g, hd.f.s.data(), {0.1f, -0.4f, 0.1f}, falling), 0);
}

// Dry landing (docs/hybrid.md): a 3D particle at rest (|v_y| < land_speed) is deleted where it
// lies less than spacing_3d above every neighbour's surface, and lands where it rests on dry
// ground; the paper's preset keeps the paper's rule.
TEST(Delete, AtRestOnAThinLayerOrOnDryGround) {
  SimConst c = table1_const();
  ASSERT_TRUE(c.params.dry_landing);
  std::vector<float> y(8, 0.2f);
  Hood hd = make_hood(c, {0.5f, 0.5f}, 0.2f, 0.2f, {0, 0}, 0.5f * c.delete_radius, y);
  const GridView2D g = hd.grid_view(c);
  const Vec3* s = hd.f.s.data();
  const float s3 = c.params.spacing_3d;
  const Vec3 rest{1.0f, 0.9f * c.land_speed, 0.0f}, moving{0.0f, 1.1f * c.land_speed, 0.0f};
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.5f, 0.2f + 0.9f * s3, 0.5f}, rest), 9);
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.5f, 0.2f + 1.1f * s3, 0.5f}, rest), 0);
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.5f, 0.2f + 0.9f * s3, 0.5f}, moving), 0);
  // no 2D neighbour: lands where it rests on the terrain (flat, at 0), not above it
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.1f, 0.9f * s3, 0.1f}, rest), kLands);
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.1f, 1.1f * s3, 0.1f}, rest), 0);
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.1f, 0.9f * s3, 0.1f}, moving), 0);
  c.params.dry_landing = false;
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.5f, 0.2f + 0.9f * s3, 0.5f}, rest), 0);
  EXPECT_EQ(deletion_neighbours(c, g, s, {0.1f, 0.9f * s3, 0.1f}, rest), 0);
  EXPECT_EQ(preset_params("paper").dry_landing, false);
}

TEST(Delete, ShareIsEquation14) {
  const Vec3 v{1.0f, -2.0f, 0.5f};
  const Vec2 r{3.0f, 4.0f};
  const Vec2 dp = deletion_momentum_share(0.5f, 4, v, r);
  EXPECT_FLOAT_EQ(dp.x, 0.125f * (1.0f + 2.0f * 0.6f));
  EXPECT_FLOAT_EQ(dp.z, 0.125f * (0.5f + 2.0f * 0.8f));
  const Vec2 d0 = deletion_momentum_share(0.5f, 4, v, {0.0f, 0.0f});  // straight below
  EXPECT_FLOAT_EQ(d0.x, 0.125f);
  EXPECT_FLOAT_EQ(d0.z, 0.125f * 0.5f);
}

// The shares sum in fixed point (DeletionGain): the same bits in any order, each share within
// half a gain unit, NaN and huge shares held to the limit rather than overflowing.
TEST(Delete, GainsSumToTheSameBitsInAnyOrder) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 16);
  const SimConst c = make_sim_const(s);
  const float units = gain_units_per_kg(c);
  EXPECT_FLOAT_EQ(units * c.mass_3d, 4294967296.0f);
  // shares of very different sizes, whose float sums depend on the order
  std::vector<float> shares;
  for (int k = 0; k < 200; ++k)
    shares.push_back(c.mass_3d * (k % 3 == 0 ? 1e3f : 1e-4f) * std::sin(0.7f * float(k) + 0.1f));
  auto fixed_sum = [&](const std::vector<float>& v) {
    long long t = 0;
    for (float x : v) t += gain_fixed(x, units);
    return t;
  };
  auto float_sum = [](const std::vector<float>& v) {
    float t = 0.0f;
    for (float x : v) t += x;
    return t;
  };
  std::vector<float> reversed(shares.rbegin(), shares.rend()), sorted = shares;
  std::sort(sorted.begin(), sorted.end());
  ASSERT_NE(float_sum(shares), float_sum(sorted)) << "the float sums were meant to differ";
  EXPECT_EQ(fixed_sum(shares), fixed_sum(reversed));
  EXPECT_EQ(fixed_sum(shares), fixed_sum(sorted));
  double exact = 0.0;
  for (float x : shares) {
    const long long q = gain_fixed(x, units);
    EXPECT_LE(std::abs(double(q) - double(x) * double(units)), 0.5) << x;  // rounded to nearest
    exact += x;
  }
  EXPECT_NEAR(gain_value(fixed_sum(shares), units), exact, 1e-6 * std::abs(exact));
  EXPECT_EQ(gain_fixed(1e30f, units), (long long)kGainLimit);
  EXPECT_EQ(gain_fixed(-1e30f, units), -(long long)kGainLimit);
  EXPECT_EQ(gain_fixed(std::nanf(""), units), -(long long)kGainLimit);
  // no gain, no change; a gain applies eq. 14
  float m = 2.0f;
  Vec2 u{0.5f, -0.25f};
  absorb_gain(c, m, u, DeletionGain{0, 0, 0});
  EXPECT_EQ(m, 2.0f);
  EXPECT_EQ(u.x, 0.5f);
  const DeletionGain g{gain_fixed(1.0f, units), gain_fixed(-0.5f, units), gain_fixed(0.5f, units)};
  absorb_gain(c, m, u, g);
  EXPECT_FLOAT_EQ(m, 2.5f);
  EXPECT_FLOAT_EQ(u.x, (2.0f * 0.5f + 1.0f) / 2.5f);
  EXPECT_FLOAT_EQ(u.z, (2.0f * -0.25f - 0.5f) / 2.5f);
}

// ---- the CPU stages, driven one by one ----

namespace {
struct Staged {
  SimConst c;
  InitialState init;
  CpuBackend b;
};

// A pool with extra 3D particles: below the surface (deleted), above (kept), half above.
void stage_pool(Staged& st, bool conserve) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 64);
  s.params.mass_mode = conserve ? MassMode::Conserve : MassMode::Paper;
  st.c = make_sim_const(s);
  st.init = make_initial_state(s, st.c);
  const Vec3 xs[] = {{0.31f, 0.05f, 0.42f}, {0.52f, 0.12f, 0.50f}, {0.50f, 0.60f, 0.50f},
                     {0.73f, 0.02f, 0.28f}, {0.55f, 0.10f, 0.53f}, {0.20f, 0.90f, 0.70f}};
  const Vec3 vs[] = {{0.4f, -1.5f, -0.2f}, {-1.0f, -0.3f, 0.8f}, {0.0f, -2.0f, 0.0f},
                     {2.0f, 3.0f, 1.0f}, {0.1f, -0.7f, -0.9f}, {0.0f, 0.0f, 0.0f}};
  for (int k = 0; k < 6; ++k) {
    st.init.x3.push_back(xs[k]);
    st.init.v3.push_back(vs[k]);
  }
  st.b.upload(st.init, st.c);
  prime(st.b);
}
}  // namespace

class DeletionModes : public ::testing::TestWithParam<bool> {};

TEST_P(DeletionModes, MomentumGainedIsExactlyEquation14) {
  const bool conserve = GetParam();
  Staged st;
  stage_pool(st, conserve);
  Snapshot a;
  st.b.download(a);
  ASSERT_EQ(a.x3.size(), 6u);
  // Expected transfer, by brute force over the 2D particles (surface points match x after prime).
  const double R = st.c.delete_radius, m3 = st.c.mass_3d;
  std::vector<double> px(a.x2.size(), 0.0), pz(a.x2.size(), 0.0), pm(a.x2.size(), 0.0);
  std::vector<int> kept;
  double tx = 0, tz = 0;
  for (size_t k = 0; k < a.x3.size(); ++k) {
    std::vector<size_t> nb;
    bool below = true;
    for (size_t j = 0; j < a.x2.size(); ++j) {
      const double dx = a.x2[j] - a.x3[k], dz = a.z2[j] - a.z3[k];
      if (dx * dx + dz * dz < R * R) {
        nb.push_back(j);
        below = below && a.y3[k] < a.y2[j];
      }
    }
    if (nb.empty() || !below) {
      kept.push_back(a.id3[k]);
      continue;
    }
    const double N = double(nb.size());
    for (size_t j : nb) {
      const double rx = a.x2[j] - a.x3[k], rz = a.z2[j] - a.z3[k];
      const double l = std::sqrt(rx * rx + rz * rz);
      const double ax = m3 / N * (a.vx3[k] + (l > 0 ? std::abs(a.vy3[k]) * rx / l : 0.0));
      const double az = m3 / N * (a.vz3[k] + (l > 0 ? std::abs(a.vy3[k]) * rz / l : 0.0));
      px[j] += ax; pz[j] += az; tx += ax; tz += az;
      if (conserve) pm[j] += m3 / N;
    }
  }
  ASSERT_EQ(kept.size(), 2u) << "the scene was meant to delete four particles";

  st.b.delete_and_couple();
  Snapshot b;
  st.b.download(b);
  EXPECT_EQ(st.b.counters().deleted, 4);
  ASSERT_EQ(b.id3.size(), kept.size());
  for (size_t k = 0; k < kept.size(); ++k) EXPECT_EQ(b.id3[k], kept[k]);  // stable compaction

  double gx = 0, gz = 0, gm = 0, scale = 0, mass_touched = 0;
  for (size_t j = 0; j < a.x2.size(); ++j) {
    ASSERT_EQ(a.id2[j], b.id2[j]);
    const double dpx = double(b.mass2[j]) * b.vx2[j] - double(a.mass2[j]) * a.vx2[j];
    const double dpz = double(b.mass2[j]) * b.vz2[j] - double(a.mass2[j]) * a.vz2[j];
    const double dm = double(b.mass2[j]) - double(a.mass2[j]);
    const double tol = 1e-6 * (std::abs(a.mass2[j]) + m3) * 4.0;
    EXPECT_NEAR(dpx, px[j], tol) << j;
    EXPECT_NEAR(dpz, pz[j], tol) << j;
    EXPECT_NEAR(dm, pm[j], 1e-6 * a.mass2[j]) << j;
    if (pm[j] != 0.0 || px[j] != 0.0 || pz[j] != 0.0) mass_touched += a.mass2[j];
    gx += dpx; gz += dpz; gm += dm;
    scale += std::abs(px[j]) + std::abs(pz[j]);
  }
  ASSERT_GT(scale, 0.0);
  EXPECT_NEAR(gx, tx, 1e-5 * scale);
  EXPECT_NEAR(gz, tz, 1e-5 * scale);
  // float rounding of each m2D + m3D / N
  EXPECT_NEAR(gm, conserve ? 4.0 * m3 : 0.0, 1e-7 * mass_touched);
}

INSTANTIATE_TEST_SUITE_P(Coupling, DeletionModes, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) {
                           return i.param ? std::string("conserve") : std::string("paper");
                         });

namespace {
// Raises the water in a disc suddenly (mass x 1.5), so that the next density pass sees a fast
// rise there and spawn_3d has candidates.
void raise_disc(CpuBackend& b, Vec2 c, float r) {
  Fluid2D f = b.fluid2d();
  for (int i = 0; i < f.n; ++i)
    if (length(f.x[i] - c) < r) f.m[i] *= 1.5f;
  b.boundary_mass_2d();
  b.density_2d();
}
double mass_2d(const Snapshot& s) {
  double m = 0;
  for (float v : s.mass2) m += v;
  return m;
}
}  // namespace

TEST(SpawnStage, CapacityRefusesAndCountsInOrder) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 10000);
  s.params.spawn_thresholds = SpawnThresholds::Paper;
  s.params.gamma_3d = 1.0f;
  const SimConst c_big = make_sim_const(s);
  s.params.max_particles_3d = 25;
  const SimConst c_small = make_sim_const(s);
  const InitialState init = make_initial_state(s, c_big);
  CpuBackend big, small;
  big.upload(init, c_big);
  small.upload(init, c_small);
  for (CpuBackend* b : {&big, &small}) {
    prime(*b);
    raise_disc(*b, {0.5f, 0.5f}, 0.2f);
  }
  Snapshot s0;
  small.download(s0);
  const double total0 = mass_2d(s0);
  big.spawn_3d();
  small.spawn_3d();
  const Counters cb = big.counters(), cs = small.counters();
  ASSERT_GT(cb.spawned, 25) << "the raised disc was meant to want more spawns than capacity";
  EXPECT_EQ(cb.refused_spawns, 0);
  EXPECT_EQ(cs.n3d, 25);
  EXPECT_EQ(cs.spawned, 25);
  EXPECT_EQ(cs.refused_spawns, cb.spawned - 25);
  Snapshot a, b;
  big.download(a);
  small.download(b);
  for (size_t k = 0; k < 25; ++k) {  // the first spawns in 2D-particle order are the ones kept
    EXPECT_EQ(a.x3[k], b.x3[k]);
    EXPECT_EQ(a.y3[k], b.y3[k]);
    EXPECT_EQ(a.vy3[k], b.vy3[k]);
    EXPECT_EQ(b.id3[k], int(b.x2.size() + k));  // ids follow the 2D ids (bookkeeping.h)
  }
  // conserving mode (the default): 2D mass went into the accepted 3D particles only
  EXPECT_NEAR(mass_2d(b) + 25.0 * c_small.mass_3d, total0, 1e-5 * total0);
  // full: a second spawning pass refuses every candidate and changes nothing
  small.density_2d();
  raise_disc(small, {0.5f, 0.5f}, 0.2f);
  const long before = small.counters().refused_spawns;
  small.spawn_3d();
  EXPECT_EQ(small.counters().n3d, 25);
  EXPECT_GT(small.counters().refused_spawns, before);
}

TEST(SpawnStage, PaperModeAddsWater) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 10000);
  s.params.spawn_thresholds = SpawnThresholds::Paper;
  s.params.gamma_3d = 1.0f;
  s.params.mass_mode = MassMode::Paper;
  const SimConst c = make_sim_const(s);
  CpuBackend b;
  b.upload(make_initial_state(s, c), c);
  prime(b);
  raise_disc(b, {0.5f, 0.5f}, 0.2f);
  Snapshot s0, s1;
  b.download(s0);
  b.spawn_3d();
  b.download(s1);
  EXPECT_GT(s1.x3.size(), 0u);
  EXPECT_EQ(mass_2d(s0), mass_2d(s1));
}

// ---- ghosts ----

TEST(Ghosts, CountAndSegment) {
  SimConst c = table1_const();
  c.params.k_ghost = 2.0f;
  c.ghost_spacing = 0.025f;
  c.gamma_ghost = 0.0125f;
  const Vec3 o{0.3f, 0.2f, 0.4f};
  EXPECT_EQ(ghost_count(c, o + Vec3{0.0125f, 0, 0}, o), 0);  // |d| = gamma_ghost: none
  EXPECT_EQ(ghost_count(c, o + Vec3{0.013f, 0, 0}, o), 1);
  // rising by 0.1: from the current point down through the previous one, 2 x 0.1 long
  const Vec3 up = o + Vec3{0.0f, 0.1f, 0.0f};
  ASSERT_EQ(ghost_count(c, up, o), 8);
  for (int m = 1; m <= 8; ++m)
    expect_vec3_near(ghost_position(c, up, o, m), o.x, up.y - 0.025 * m, o.z, 1e-6);
  // falling by 0.1: from the previous (higher) point down through the current one
  for (int m = 1; m <= 8; ++m)
    expect_vec3_near(ghost_position(c, o, up, m), o.x, up.y - 0.025 * m, o.z, 1e-6);
  // level move of (0.06, 0, -0.08): trailing from the current point back through the previous
  const Vec3 cur = o + Vec3{0.06f, 0.0f, -0.08f};
  ASSERT_EQ(ghost_count(c, cur, o), 8);
  for (int m = 1; m <= 8; ++m)
    expect_vec3_near(ghost_position(c, cur, o, m), cur.x - 0.6 * 0.025 * m, o.y,
                     cur.z + 0.8 * 0.025 * m, 1e-6);
  // a surface point thrown far in one step (or to inf) gets at most kMaxGhostsPerParticle
  EXPECT_EQ(ghost_count(c, o + Vec3{0.0f, 1e4f, 0.0f}, o), kMaxGhostsPerParticle);
  EXPECT_EQ(ghost_count(c, Vec3{0.0f, INFINITY, 0.0f}, o), kMaxGhostsPerParticle);
  EXPECT_EQ(ghost_count(c, Vec3{0.0f, NAN, 0.0f}, o), 0);
}

TEST(GhostStage, OnlyWhereTheSurfaceMovedFar) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 16);
  const SimConst c = make_sim_const(s);
  CpuBackend b;
  b.upload(make_initial_state(s, c), c);
  prime(b);
  b.density_2d();  // s_prev = s: the surface has not moved
  b.ghosts();
  EXPECT_EQ(b.counters().n_ghosts, 0);  // still water: no ghost
  Snapshot s0;
  b.download(s0);
  // move three particles by known displacements (one below the threshold)
  Fluid2D f = b.fluid2d();
  const Vec2 moves[] = {{0.04f, 0.0f}, {0.0f, -0.03f}, {0.005f, 0.0f}};
  const int who[] = {f.n / 2, f.n / 3, f.n / 4};
  for (int k = 0; k < 3; ++k) f.x[who[k]] += moves[k];
  b.density_2d();
  b.ghosts();
  Snapshot s1;
  b.download(s1);
  // Expected: eq. 15 evaluated in double for every particle, in 2D-particle order.
  std::vector<double> ex, ey, ez;
  for (size_t i = 0; i < s0.x2.size(); ++i) {
    const double dx = s1.x2[i] - s0.x2[i], dy = s1.y2[i] - s0.y2[i], dz = s1.z2[i] - s0.z2[i];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (!(d > c.gamma_ghost)) continue;
    const int n = int(std::floor(c.params.k_ghost * d / c.ghost_spacing));
    const bool rising = s0.y2[i] <= s1.y2[i];
    for (int m = 1; m <= n; ++m) {
      const double t = m * c.ghost_spacing / d * (rising ? -1 : 1);
      const double bx = rising ? s1.x2[i] : s0.x2[i], by = rising ? s1.y2[i] : s0.y2[i],
                   bz = rising ? s1.z2[i] : s0.z2[i];
      ex.push_back(bx + t * dx); ey.push_back(by + t * dy); ez.push_back(bz + t * dz);
    }
  }
  ASSERT_GE(ex.size(), 5u);  // the two far moves: floor(2 |d| / r2D) = 3 and 2 ghosts
  ASSERT_EQ(s1.xg.size(), ex.size());
  for (size_t k = 0; k < ex.size(); ++k) {
    EXPECT_NEAR(s1.xg[k], ex[k], 1e-5);
    EXPECT_NEAR(s1.yg[k], ey[k], 1e-5);
    EXPECT_NEAR(s1.zg[k], ez[k], 1e-5);
  }
  EXPECT_EQ(b.counters().ghosts_dropped, 0);
}

TEST(GhostStage, CapacityDropsAndCounts) {
  Scene s = pool(1.0f, 0.2f, 0.05f, 16);
  s.params.max_ghosts = 3;
  const SimConst c = make_sim_const(s);
  CpuBackend b;
  b.upload(make_initial_state(s, c), c);
  prime(b);
  Fluid2D f = b.fluid2d();
  f.x[f.n / 2] += Vec2{0.1f, 0.0f};  // about 8 ghosts wanted
  b.density_2d();
  b.ghosts();
  EXPECT_EQ(b.counters().n_ghosts, 3);
  EXPECT_GE(b.counters().ghosts_dropped, 5);
}

// ---- whole runs (need the PBF stages) ----

namespace {
// Paper scene 3 in small: one drop of about 900 3D particles falls 1.7 m onto a 3 m pool of
// still water 0.5 m deep (Table 1's scene-3 parameters). It reaches the surface near step 80.
Scene drop_on_pool(int capacity) {
  Scene s = pool(3.0f, 0.5f, 0.1f, capacity);
  s.params.spacing_3d = 0.05f;
  s.params.delete_radius_ratio = 0.5f;
  s.params.spawn_thresholds = SpawnThresholds::Paper;
  s.params.gamma_3d = 1.5f;
  s.params.gamma_top = 0.15f;
  s.params.gamma_steep = 0.2f;
  s.params.k_top = 0.6f;
  s.params.k_steep = 0.2f;
  Water3D d;
  d.shape = Water3D::Shape::Sphere;
  d.center = {1.5f, 2.5f, 1.5f};
  d.radius = 0.3f;
  d.velocity = {0.0f, -2.0f, 0.0f};
  s.water_3d.push_back(d);
  return s;
}
}  // namespace

TEST(Run, ConservingModeKeepsTotalMassAndDropSettles) {
  Solver sv(drop_on_pool(20000), "cpu");
  const double m0 = swsph_test::total_mass(sv);
  const long n0 = sv.counters().n3d;
  ASSERT_GT(n0, 500);
  long spawned_before_impact = 0;
  for (int k = 1; k <= 500; ++k) {
    sv.step();
    const Counters c = sv.counters();
    if (k == 50) {
      spawned_before_impact = c.spawned;  // the still surface's own start-up, if any
      const Snapshot sn = sv.snapshot();  // the drop's particles have the ids after the 2D ones
      const long first = long(sn.x2.size());
      EXPECT_EQ(std::count_if(sn.id3.begin(), sn.id3.end(),
                              [&](int id) { return id >= first && id < first + n0; }),
                n0)
          << "the drop was meant to be still in the air";
    }
    if (k % 50 == 0) EXPECT_NEAR(swsph_test::total_mass(sv), m0, 2e-5 * m0) << "step " << k;
  }
  const Counters c = sv.counters();
  EXPECT_GT(c.spawned - spawned_before_impact, 20) << "the impact spawned no splash";
  EXPECT_GE(c.deleted, n0) << "the drop was not absorbed";
  EXPECT_LT(c.n3d, n0 / 20) << "3D particles left after settling";
  EXPECT_NEAR(swsph_test::total_mass(sv), m0, 2e-5 * m0);
  // the water is back in the 2D layer
  const Snapshot s = sv.snapshot();
  double m2 = 0;
  for (float v : s.mass2) m2 += v;
  EXPECT_NEAR(m2, m0 - double(c.n3d) * sv.scene().params.mass_3d(), 2e-5 * m0);
  for (size_t i = 0; i < s.x2.size(); ++i)
    ASSERT_TRUE(std::isfinite(s.y2[i]) && std::isfinite(s.vx2[i]) && std::isfinite(s.vz2[i]));
}

TEST(Run, CapacityReachedRunsToTheEnd) {
  // A collapsing column (scene 1 in small) spawns hundreds of 3D particles; the arrays hold 40.
  Scene s = pool(3.0f, 0.3f, 0.1f, 40);
  Water2D column;
  column.shape = Water2D::Shape::Disc;
  column.cx = 1.5f; column.cz = 1.5f; column.radius = 0.5f;
  column.depth = 1.5f;
  s.water_2d.insert(s.water_2d.begin(), column);  // the first region holding a point fills it
  const int cap = 40;
  Solver sv(s, "cpu");
  const double m0 = swsph_test::total_mass(sv);
  for (int k = 0; k < 250; ++k) {
    sv.step();
    ASSERT_LE(sv.counters().n3d, cap);
  }
  const Counters c = sv.counters();
  EXPECT_GT(c.refused_spawns, 0);
  EXPECT_NEAR(swsph_test::total_mass(sv), m0, 2e-5 * m0);
  const Snapshot sn = sv.snapshot();
  std::vector<int> ids = sn.id3;  // ids are unique across kinds (bookkeeping.h)
  ids.insert(ids.end(), sn.id2.begin(), sn.id2.end());
  std::sort(ids.begin(), ids.end());
  EXPECT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end()) << "duplicate ids";
  for (size_t k = 0; k < sn.x3.size(); ++k)
    ASSERT_TRUE(std::isfinite(sn.x3[k]) && std::isfinite(sn.y3[k]) && std::isfinite(sn.z3[k]));
  for (size_t i = 0; i < sn.x2.size(); ++i) ASSERT_TRUE(std::isfinite(sn.y2[i]));
}

// ---- dry landing (docs/hybrid.md, "Dry landing") ----

namespace {
double mass_of(const Snapshot& sn, float m3) {
  double m = 0.0;
  for (float v : sn.mass2) m += v;
  return m + double(sn.x3.size()) * m3;
}
}  // namespace

// The drop lands on the dry floor and ends as 2D particles: the 3D count goes to zero, the 2D
// count grows by as many as landed (ids kept), and the total mass holds to float rounding. The
// water that lands on the first landed particles is deleted into them (eq. 14) and, where their
// depth rises fast, spawns again (eq. 6): it all ends in the 2D layer.
TEST(DryLanding, ADropOnDryGroundEndsAs2DParticles) {
  Solver sv(swsph_test::dry_drop(), "cpu");
  const Snapshot s0 = sv.snapshot();
  const float m3 = sv.scene().params.mass_3d();
  const double m0 = mass_of(s0, m3);
  const long n2_0 = long(s0.x2.size()), n3_0 = long(s0.x3.size());
  ASSERT_EQ(n3_0, 400);
  sv.run(300);  // 1.5 s: the drop falls 0.2 m in 0.2 s and spreads
  const Counters c = sv.counters();
  const Snapshot s1 = sv.snapshot();
  std::printf("dry drop: %ld landed, %ld deleted into 2D water, %ld left in 3D; 2D %ld -> %ld\n",
              c.landed, c.deleted, c.n3d, n2_0, c.n2d);
  EXPECT_EQ(c.n3d, 0) << "3D water left on the floor";
  EXPECT_GE(c.landed, n3_0 / 4) << "the bottom layer was meant to land";
  EXPECT_EQ(c.landed + c.deleted - c.spawned, n3_0);
  EXPECT_EQ(c.n2d, n2_0 + c.landed + c.splits);  // the thin water splits too (splitting.h)
  EXPECT_EQ(c.refused_landings, 0);
  EXPECT_NEAR(mass_of(s1, m3), m0, 1e-6 * m0);
  // ids stay unique; the 2D particles with 3D ids (those from n2_0 on) are the landed ones
  std::vector<int> ids2 = s1.id2;
  std::sort(ids2.begin(), ids2.end());
  EXPECT_TRUE(std::adjacent_find(ids2.begin(), ids2.end()) == ids2.end());
  for (size_t i = 0; i < s1.x2.size(); ++i)
    ASSERT_TRUE(std::isfinite(s1.y2[i]) && std::isfinite(s1.vx2[i]) && std::isfinite(s1.vz2[i]));
  // The landed water stays where it fell: its 2D particles are away from the strip. (Without
  // splitting: a split's second half takes a new id too, so the landed ones could not be told by
  // their ids.)
  Scene unsplit = swsph_test::dry_drop();
  unsplit.params.split_ratio_2d = 0.0f;
  Solver su(unsplit, "cpu");
  su.run(300);
  const Snapshot s2 = su.snapshot();
  EXPECT_EQ(su.counters().n2d, n2_0 + su.counters().landed);
  double cx = 0.0;
  long nl = 0;
  for (size_t i = 0; i < s2.x2.size(); ++i)
    if (s2.id2[i] >= int(n2_0)) {
      cx += s2.x2[i];
      ++nl;
    }
  EXPECT_EQ(nl, su.counters().landed);
  ASSERT_GT(nl, 0);
  EXPECT_NEAR(cx / double(nl), 1.5, 0.25) << "the landed water moved off";
}

// One 3D particle resting on dry ground with a horizontal velocity becomes one 2D particle with
// its mass, id and horizontal velocity (momentum kept); in the paper's preset it stays 3D.
TEST(DryLanding, OneParticleKeepsItsMassIdAndHorizontalMomentum) {
  Scene s = swsph_test::dry_drop();
  s.water_3d[0].min = {1.5f, 0.0f, 1.0f};
  s.water_3d[0].max = {1.55f, 0.05f, 1.05f};
  s.water_3d[0].velocity = {0.4f, 0.0f, -0.2f};
  Solver sv(s, "cpu");
  const Snapshot s0 = sv.snapshot();
  ASSERT_EQ(s0.x3.size(), 1u);
  sv.step();
  const Snapshot s1 = sv.snapshot();
  ASSERT_EQ(s1.x3.size(), 0u);
  ASSERT_EQ(s1.x2.size(), s0.x2.size() + 1);
  size_t k = s1.x2.size();
  for (size_t i = 0; i < s1.x2.size(); ++i)
    if (s1.id2[i] == s0.id3[0]) k = i;
  ASSERT_LT(k, s1.x2.size()) << "the landed particle lost its id";
  EXPECT_EQ(s1.mass2[k], sv.scene().params.mass_3d());
  // the step's PBF finalize changes the velocity by gravity only (no neighbours, no friction)
  EXPECT_NEAR(s1.vx2[k], 0.4f, 1e-4f);
  EXPECT_NEAR(s1.vz2[k], -0.2f, 1e-4f);
  EXPECT_EQ(sv.counters().landed, 1);

  Scene paper = s;
  paper.params.dry_landing = false;
  Solver sp(paper, "cpu");
  sp.run(20);
  EXPECT_EQ(sp.counters().n3d, 1);
  EXPECT_EQ(sp.counters().landed, 0);
}

// A 2D capacity with room for 10 landings: 10 land, the rest are refused, counted and stay 3D.
TEST(DryLanding, CapacityRefusesAndCounts) {
  Scene s = swsph_test::dry_drop();
  Solver probe(s, "cpu");
  const long n2_0 = probe.counters().n2d;
  s.params.max_particles_2d = int(n2_0) + 10;
  Solver sv(s, "cpu");
  const double m0 = mass_of(sv.snapshot(), s.params.mass_3d());
  sv.run(120);
  const Counters c = sv.counters();
  EXPECT_EQ(c.landed, 10);
  EXPECT_EQ(c.n2d, n2_0 + 10);
  EXPECT_GT(c.refused_landings, 0);
  EXPECT_GT(c.n3d, 0);
  EXPECT_NEAR(mass_of(sv.snapshot(), s.params.mass_3d()), m0, 1e-6 * m0);
  s.params.max_particles_2d = int(n2_0) - 1;
  try {
    Solver bad(s, "cpu");
    FAIL() << "a 2D capacity below the scene's 2D water was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_particles_2d"), std::string::npos) << e.what();
  }
}

// ---- the scaled spawn thresholds (docs/hybrid.md §1) ----

namespace {
// A dam of 0.4 m over a 0.1 m pool in a 1.6 m x 0.8 m basin, released: the bore spawns where it
// runs up the far wall. Every length times L, the time step times sqrt(L) (Froude similarity:
// the flow of the big basin is the small one's, seen L times larger and sqrt(L) times slower),
// and with them the 2D viscosity (m^2/s, times L^1.5) and the vorticity confinement (m/s, times
// sqrt(L)).
Scene dam_basin(float L, SpawnThresholds form) {
  Scene s;
  s.name = "dam_basin";
  s.domain_min = {0.0f, -0.2f * L, 0.0f};
  s.domain_max = {1.6f * L, 1.5f * L, 0.8f * L};
  s.water_2d = {swsph_test::water_rectangle(0.0f, 0.0f, 0.4f * L, 0.8f * L, 0.4f * L),
                swsph_test::water_rectangle(0.0f, 0.0f, 1.6f * L, 0.8f * L, 0.1f * L)};
  Params& p = s.params;
  p.spacing_2d *= 0.5f * L;  // 0.025 m at L = 1
  p.spacing_3d *= 0.5f * L;
  p.dt *= std::sqrt(L);
  p.viscosity_2d *= L * std::sqrt(L);
  p.vorticity_eps *= std::sqrt(L);
  p.ghosts = false;
  p.spawn_thresholds = form;  // "paper": Table 1's scene-1 numbers, the defaults
  return s;
}

struct SpawnPattern {
  long spawned = 0;
  double cx = 0, cz = 0, cy = 0;  // mean position of the 3D particles, in units of L
  std::vector<long> per_x;        // the 3D particles in each tenth of the basin's length
};

SpawnPattern spawn_pattern(float L, SpawnThresholds form, int steps) {
  Solver sv(dam_basin(L, form), "cpu");
  SpawnPattern r;
  r.per_x.assign(10, 0);
  long n = 0;
  for (int k = 0; k < steps; ++k) {
    sv.step();
    const Snapshot sn = sv.snapshot();
    for (size_t i = 0; i < sn.x3.size(); ++i) {
      r.cx += sn.x3[i] / L;
      r.cy += sn.y3[i] / L;
      r.cz += sn.z3[i] / L;
      ++r.per_x[size_t(std::min(9, int(10.0f * sn.x3[i] / (1.6f * L))))];
    }
    n += long(sn.x3.size());
  }
  r.spawned = sv.counters().spawned;
  if (n > 0) r.cx /= double(n), r.cy /= double(n), r.cz /= double(n);
  return r;
}
}  // namespace

// The same basin at 1x and 4x: with the scaled thresholds it spawns the same number of 3D
// particles at the same places (in units of L); with the paper's thresholds in m/s and m it
// does not (its rise rates are twice as fast at 4x, so the same gamma_3d passes far more).
TEST(Run, ScaledThresholdsSpawnTheSamePatternAtAnyScale) {
  const int steps = 300;
  const SpawnPattern a = spawn_pattern(1.0f, SpawnThresholds::Scaled, steps);
  const SpawnPattern b = spawn_pattern(4.0f, SpawnThresholds::Scaled, steps);
  ASSERT_GT(a.spawned, 100) << "the bore was meant to spawn";
  EXPECT_NEAR(double(b.spawned), double(a.spawned), 0.02 * double(a.spawned));
  EXPECT_NEAR(b.cx, a.cx, 0.01);
  EXPECT_NEAR(b.cy, a.cy, 0.01);
  EXPECT_NEAR(b.cz, a.cz, 0.01);
  long total = 0, differ = 0;
  for (size_t k = 0; k < a.per_x.size(); ++k) {
    total += a.per_x[k];
    differ += std::abs(a.per_x[k] - b.per_x[k]);
  }
  EXPECT_LE(double(differ), 0.02 * double(total)) << "the particles are elsewhere along the basin";
  // the paper's dimensional rule: far more spawns at 4x than at 1x
  const SpawnPattern pa = spawn_pattern(1.0f, SpawnThresholds::Paper, steps);
  const SpawnPattern pb = spawn_pattern(4.0f, SpawnThresholds::Paper, steps);
  std::printf("spawned: scaled %ld (1x) %ld (4x), paper %ld (1x) %ld (4x)\n", a.spawned,
              b.spawned, pa.spawned, pb.spawned);
  EXPECT_GT(double(pb.spawned), 2.0 * double(pa.spawned) + 100.0);
}
