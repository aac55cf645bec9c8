// Particle splitting of the 2D layer (src/core/splitting.h, docs/equations.md "Particle
// splitting"): the split itself keeps mass, momentum and the centre of mass, its direction is the
// sparse one, and in a run the count grows by exactly the splits counted, within the capacity.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <algorithm>

#include "core/fields.h"
#include "core/grid.h"
#include "core/host_grid.h"
#include "core/setup.h"
#include "core/splitting.h"
#include "sw_fixtures.h"
#include "swsph/error.hpp"
#include "swsph/solver.hpp"

using namespace swsph;

namespace {

// A column lattice in a 2 m x 2 m domain: columns d apart along x, particles s apart along z
// within each, around the middle (particle 0 there), sorted by cell as the backends sort them;
// surface points at the positions. No boundary particles.
struct Columns {
  SimConst c;
  Fluid2DArrays<HostVector> a;
  HostGrid grid, no_boundary;
  Fluid2D f;
  int n = 0;  // particles placed
  Columns(float s, float d, float R, int capacity, bool along_z = false) {
    Scene sc;
    sc.name = "columns";
    sc.domain_min = {0.0f, -1.0f, 0.0f};
    sc.domain_max = {2.0f, 1.0f, 2.0f};
    sc.params.spacing_2d = 0.025f;  // R0 = 0.1 m
    sc.params.max_particles_3d = 0;
    c = make_sim_const(sc);
    std::vector<Vec2> x{{1.0f, 1.0f}};
    for (int ix = -3; ix <= 3; ++ix)
      for (int iz = -24; iz <= 24; ++iz)
        if (ix != 0 || iz != 0) {
          const float dx = float(ix) * d, dz = float(iz) * s;
          x.push_back(along_z ? Vec2{1.0f + dz, 1.0f + dx} : Vec2{1.0f + dx, 1.0f + dz});
        }
    grid.build(c.grid2d, x.data(), int(x.size()));
    no_boundary.build(c.grid2d, static_cast<const Vec2*>(nullptr), 0);
    n = int(x.size());
    a.resize(size_t(capacity));
    f = a.view(capacity);
    for (size_t k = 0; k < x.size(); ++k) {
      const size_t o = size_t(grid.order[k]);
      f.x[k] = x[o];
      f.s[k] = Vec3{x[o].x, 0.1f, x[o].z};
      f.u[k] = Vec2{0.5f, -0.25f};
      f.m[k] = 2.0f;
      f.rho[k] = 100.0f;
      f.h[k] = 0.1f;
      f.support[k] = R;
      f.id[k] = int(o);
    }
  }
  GridView2D fluid() const { return {c.grid2d, grid.cell_start.data(), grid.cell_end.data()}; }
  GridView2D walls() const {
    return {c.grid2d, no_boundary.cell_start.data(), no_boundary.cell_end.data()};
  }
  int slot_of(int id) const {
    for (int k = 0;; ++k)
      if (f.id[k] == id) return k;
  }
};

}  // namespace

// Columns 0.12 m apart along x, particles 0.01 m apart along z, a support of 1.8 R0 = 0.18 m (the
// walk takes two rings of cells; the columns part by two thirds of it): the sparse direction is x.
TEST(Splitting, DirectionIsTheSparseOne) {
  const Boundary2D b{nullptr, nullptr, 0};
  Columns c(0.01f, 0.12f, 0.18f, 400);
  const Vec2 e = split_direction_2d(c.f, c.fluid(), c.walls(), b, c.slot_of(0));
  EXPECT_NEAR(std::abs(e.x), 1.0, 1e-5);
  EXPECT_NEAR(e.z, 0.0, 1e-3);
  // turned: rows along x, sparse along z
  Columns r(0.01f, 0.12f, 0.18f, 400, true);
  const Vec2 e2 = split_direction_2d(r.f, r.fluid(), r.walls(), b, r.slot_of(0));
  EXPECT_NEAR(std::abs(e2.z), 1.0, 1e-5);
  EXPECT_NEAR(e2.x, 0.0, 1e-3);
}

// One split: two halves of the mass, at +-kSplitOffset R_i e around the mother's position, with
// her velocity and state; the second half takes the id given, both the next level.
TEST(Splitting, SplitKeepsMassMomentumAndCentreOfMass) {
  Columns c(0.01f, 0.12f, 0.18f, 400);
  const int i = c.slot_of(0), k = c.n;
  const Vec2 x0 = c.f.x[i], u0 = c.f.u[i];
  const float m0 = c.f.m[i];
  const Vec2 e{0.6f, 0.8f};
  split_2d(c.f, i, k, e, 777);
  EXPECT_EQ(c.f.m[i] + c.f.m[k], m0);
  EXPECT_EQ(c.f.m[i], c.f.m[k]);
  const Vec2 com = 0.5f * (c.f.x[i] + c.f.x[k]);
  EXPECT_NEAR(com.x, x0.x, 1e-6);
  EXPECT_NEAR(com.z, x0.z, 1e-6);
  const Vec2 d = c.f.x[k] - c.f.x[i];
  EXPECT_NEAR(length(d), 2.0 * kSplitOffset * 0.18, 1e-6);
  EXPECT_NEAR(d.x / length(d), e.x, 1e-5);
  EXPECT_EQ(c.f.u[k].x, u0.x);
  EXPECT_EQ(c.f.u[k].z, u0.z);
  EXPECT_EQ(c.f.u[i].x, u0.x);
  EXPECT_EQ(c.f.h[k], c.f.h[i]);
  EXPECT_EQ(c.f.rho[k], c.f.rho[i]);
  EXPECT_EQ(c.f.split_level[i], 1);
  EXPECT_EQ(c.f.split_level[k], 1);
  EXPECT_EQ(c.f.id[k], 777);
  EXPECT_EQ(c.f.id[i], 0);
  EXPECT_EQ(c.f.id[k], 777);
}

// Ritter's dry bed with the defaults: the thin water splits; the 2D count grows by exactly the
// splits counted, the total mass stays (halving is exact in floating point), no particle splits
// more than split_levels_2d times, and with a capacity below the wanted splits the rest are
// refused.
TEST(Splitting, DamBreakCountsMassAndCapacity) {
  Scene sc = swsph_test::ritter_channel(0.3f, 0.02f, 2.0f, 0.1f, 0.0f);
  sc.params.dt = 0.002f;
  Solver sv(sc, "cpu");
  const Snapshot s0 = sv.snapshot();
  double mass0 = 0.0;
  for (float m : s0.mass2) mass0 += m;
  sv.run(150);
  const Snapshot sn = sv.snapshot();
  const Counters k = sv.counters();
  EXPECT_GT(k.splits, 20);
  EXPECT_EQ(k.refused_splits, 0);
  EXPECT_EQ(long(sn.x2.size()), long(s0.x2.size()) + k.splits);
  double mass = 0.0;
  float lightest = 1e30f;
  for (float m : sn.mass2) {
    mass += m;
    lightest = std::min(lightest, m);
  }
  EXPECT_NEAR(mass, mass0, 1e-9 * mass0);
  float heaviest0 = 0.0f;
  for (float m : s0.mass2) heaviest0 = std::max(heaviest0, m);
  EXPECT_GE(lightest, std::ldexp(heaviest0, -sc.params.split_levels_2d) * 0.999f)
      << "a particle split more than split_levels_2d times";

  Scene small = sc;
  small.params.max_particles_2d = int(s0.x2.size()) + 10;
  Solver full(small, "cpu");
  full.run(150);
  EXPECT_EQ(full.counters().splits, 10);
  EXPECT_GT(full.counters().refused_splits, 0);
  EXPECT_EQ(full.counters().n2d, small.params.max_particles_2d);

  Scene off = sc;
  off.params.split_ratio_2d = 0.0f;
  Solver none(off, "cpu");
  none.run(150);
  EXPECT_EQ(none.counters().splits, 0);
  EXPECT_EQ(none.counters().n2d, long(s0.x2.size()));
}

// A split ratio the support cannot reach is refused by name.
TEST(Splitting, ImpossibleRatioIsRefused) {
  Scene sc = swsph_test::ritter_channel(0.3f, 0.02f, 2.0f, 0.1f, 0.0f);
  sc.params.split_ratio_2d = 2.5f;  // above smoothing_max_2d 2
  try {
    Solver sv(sc, "cpu");
    FAIL() << "accepted split_ratio_2d above smoothing_max_2d";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("split_ratio_2d"), std::string::npos) << e.what();
  }
  sc.params.split_ratio_2d = 0.8f;
  EXPECT_THROW(Solver(sc, "cpu"), Error);
}
