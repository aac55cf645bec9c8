// Water queries (Solver::sample_water, Solver::height_field; src/core/queries.h): the depth at a
// particle is that particle's depth, still water reads its depth and rest, the height field holds
// the layer's mass, moving water reads its velocity, dry and outside points read dry.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "sw_fixtures.h"
#include "swsph/swsph.hpp"
#include "test_util.h"

using namespace swsph;

namespace {
Scene pool(float depth) {
  Scene s;
  s.name = "query pool";
  s.domain_min = {0, -0.5f, 0};
  s.domain_max = {2, 1, 1};
  s.water_2d.push_back(swsph_test::water_rectangle(0, 0, 2, 1, depth));
  s.params.spacing_2d = 0.04f;
  s.params.dt = 0.002f;
  s.params.max_particles_3d = 0;
  return s;
}
}  // namespace

// At a particle's own position the query is the same SPH sum as that particle's depth (eq. 3).
TEST(Queries, DepthAtAParticleIsItsDepth) {
  Solver sv(pool(0.2f), "cpu");
  const Snapshot s = sv.snapshot();
  std::vector<float> xz;
  for (size_t i = 0; i < s.x2.size(); i += 37) xz.insert(xz.end(), {s.x2[i], s.z2[i]});
  std::vector<WaterSample> w(xz.size() / 2);
  sv.sample_water(xz.data(), w.size(), w.data());
  for (size_t k = 0; k < w.size(); ++k) {
    const size_t i = 37 * k;
    EXPECT_NEAR(w[k].depth, s.depth2[i], 1e-5f * s.depth2[i]) << "particle " << i;
    EXPECT_NEAR(w[k].surface, s.y2[i], 1e-5f);
  }
}

TEST(Queries, StillWaterReadsItsDepthAndRest) {
  Solver sv(pool(0.2f), "cpu");
  sv.run(20);
  const float pts[] = {1.0f, 0.5f, 0.3f, 0.7f, 1.77f, 0.21f,   // inside
                       0.01f, 0.5f, 1.0f, 0.99f,                 // at the walls
                       3.0f, 0.5f, -1.0f, -1.0f};                // outside the domain
  WaterSample w[7];
  sv.sample_water(pts, 7, w);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(w[k].depth, 0.2f, 0.01f) << k;
    EXPECT_NEAR(w[k].surface, 0.2f, 0.01f) << k;
    EXPECT_NEAR(std::hypot(w[k].vx, w[k].vz), 0.0f, 0.01f) << k;
  }
  for (int k = 3; k < 5; ++k) EXPECT_NEAR(w[k].depth, 0.2f, 0.02f) << "wall point " << k;
  for (int k = 5; k < 7; ++k) {
    EXPECT_EQ(w[k].depth, 0.0f);
    EXPECT_EQ(w[k].vx, 0.0f);
  }
}

// The height field of still water integrates to the layer's mass; a dam break's flow reads the
// velocity of the particles around each node.
TEST(Queries, HeightFieldHoldsTheMassAndTheFlow) {
  Solver sv(pool(0.2f), "cpu");
  const HeightField h = sv.height_field(101, 51);
  ASSERT_EQ(h.nx, 101);
  ASSERT_EQ(h.depth.size(), size_t(101 * 51));
  EXPECT_NEAR(h.dx, 0.02f, 1e-6f);
  double volume = 0;
  for (int k = 0; k < h.nz; ++k)
    for (int i = 0; i < h.nx; ++i) {
      const double wx = (i == 0 || i == h.nx - 1) ? 0.5 : 1.0, wz = (k == 0 || k == h.nz - 1) ? 0.5 : 1.0;
      volume += wx * wz * h.depth[size_t(k * h.nx + i)] * h.dx * h.dz;
    }
  double mass = 0;
  for (float m : sv.snapshot().mass2) mass += m;
  EXPECT_NEAR(1000.0 * volume, mass, 0.03 * mass);

  Solver dam(swsph_test::ritter_channel(0.3f, 0.02f, 1.0f, 0.2f, 0.0f), "cpu");
  dam.run(40);
  const Snapshot s = dam.snapshot();
  const float pts[] = {-0.2f, 0.1f, 0.1f, 0.1f};
  WaterSample w[2];
  dam.sample_water(pts, 2, w);
  for (int k = 0; k < 2; ++k) {
    const double u = swsph_test::strip_mean(s, pts[2 * k], 0.03, [&](size_t i) { return s.vx2[i]; });
    EXPECT_GT(u, 0.2);
    EXPECT_NEAR(w[k].vx, u, 0.1 * u) << "at x = " << pts[2 * k];
    EXPECT_NEAR(w[k].vz, 0.0f, 0.05f * u);
  }
}

TEST(Queries, BadInputIsRefused) {
  Solver sv(pool(0.2f), "cpu");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float pts[] = {0.5f, 0.5f, nan, 0.5f};
  WaterSample w[2];
  swsph_test::expect_error([&] { sv.sample_water(pts, 2, w); }, "point 1 is not finite");
  swsph_test::expect_error([&] { sv.height_field(1, 10); }, "within 2 .. 8192");
  swsph_test::expect_error([&] { sv.sample_water(nullptr, 2, w); }, "null buffer");
  // the device queries need device memory
  swsph_test::expect_error([&] { sv.sample_water_device(pts, 2, w); }, "needs the CUDA backend");
  swsph_test::expect_error([&] { sv.height_field_device(8, 8, w); }, "needs the CUDA backend");
  swsph_test::expect_error([&] { sv.height_field_device(8, 9000, w); }, "within 2 .. 8192");
}
