// The paper's five scenes (docs/paper.md §6): each loads, holds Table 2's number of 2D particles within 1%,
// carries Table 1's parameters, and a short run stays finite with conserved mass.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "swsph/swsph.hpp"
#include "test_util.h"

using namespace swsph;

namespace {
struct PaperColumn {
  const char* file;
  long particles_2d;
  float alpha_height, gamma_3d, gamma_top, gamma_steep, k_top, k_steep;
  bool drops;  // the scene starts with 3D particles (scenes 3, 4)
};
// Tables 1 and 2 of the paper (docs/paper.md, Tables 1 and 2).
const PaperColumn kColumns[] = {
    {"paper_scene1.json", 13700, 0.3f, 3.0f, 0.10f, 0.15f, 0.3f, 0.2f, false},
    {"paper_scene2.json", 11200, 0.3f, 5.0f, 0.13f, 0.15f, 0.3f, 0.1f, false},
    {"paper_scene3.json", 10800, 0.3f, 1.5f, 0.15f, 0.20f, 0.6f, 0.2f, true},
    {"paper_scene4.json", 10800, 0.0f, 3.0f, 0.07f, 0.15f, 0.5f, 0.5f, true},
    {"paper_scene5.json", 24600, 0.3f, 4.0f, 0.10f, 0.20f, 0.1f, 0.0f, false},
};
}  // namespace

class PaperScene : public ::testing::TestWithParam<PaperColumn> {};

TEST_P(PaperScene, MatchesTablesAndRunsFinite) {
  const PaperColumn& col = GetParam();
  const Scene s = load_scene(swsph_test::scene_path(col.file));
  EXPECT_FLOAT_EQ(s.params.dt, 0.005f);
  EXPECT_FLOAT_EQ(s.params.alpha_height, col.alpha_height);
  EXPECT_FLOAT_EQ(s.params.gamma_3d, col.gamma_3d);
  EXPECT_FLOAT_EQ(s.params.gamma_top, col.gamma_top);
  EXPECT_FLOAT_EQ(s.params.gamma_steep, col.gamma_steep);
  EXPECT_FLOAT_EQ(s.params.k_top, col.k_top);
  EXPECT_FLOAT_EQ(s.params.k_steep, col.k_steep);
  EXPECT_EQ(s.params.mass_mode, MassMode::Conserve);

  Solver sv(s, "cpu");
  const Counters c0 = sv.counters();
  EXPECT_NEAR(double(c0.n2d), double(col.particles_2d), 0.01 * col.particles_2d);
  if (col.drops) {
    EXPECT_NEAR(double(c0.n3d), 8000.0, 0.05 * 8000.0);  // Table 2: 8,000 3D particles at most
  } else {
    EXPECT_EQ(c0.n3d, 0);
  }
  const double m0 = swsph_test::total_mass(sv);
  sv.run(20);
  const Snapshot sn = sv.snapshot();
  ASSERT_EQ(long(sn.x2.size()), c0.n2d);
  for (size_t i = 0; i < sn.x2.size(); ++i)
    ASSERT_TRUE(std::isfinite(sn.x2[i]) && std::isfinite(sn.y2[i]) && std::isfinite(sn.z2[i]) &&
                std::isfinite(sn.vx2[i]) && std::isfinite(sn.vz2[i]))
        << "2D particle " << i;
  for (size_t k = 0; k < sn.x3.size(); ++k)
    ASSERT_TRUE(std::isfinite(sn.x3[k]) && std::isfinite(sn.y3[k]) && std::isfinite(sn.z3[k]))
        << "3D particle " << k;
  EXPECT_LE(long(sn.x3.size()), long(s.params.max_particles_3d));
  EXPECT_NEAR(swsph_test::total_mass(sv), m0, 1e-5 * m0);
}

INSTANTIATE_TEST_SUITE_P(Paper, PaperScene, ::testing::ValuesIn(kColumns),
                         [](const ::testing::TestParamInfo<PaperColumn>& i) {
                           return "scene" + std::to_string(i.index + 1);
                         });
