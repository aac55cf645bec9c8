// The paper's five scenes (docs/paper.md §6): each loads, holds Table 2's number of 2D particles within 1%,
// carries Table 1's parameters with the paper's threshold form, and a short run stays finite with
// conserved mass. And the five with one shared set of scaled thresholds instead of Table 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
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
// gtest prints a parameter by this (not as the struct's bytes)
void PrintTo(const PaperColumn& c, std::ostream* os) { *os << c.file; }
}  // namespace

class PaperScene : public ::testing::TestWithParam<PaperColumn> {};

TEST_P(PaperScene, MatchesTablesAndRunsFinite) {
  const PaperColumn& col = GetParam();
  const Scene s = load_scene(swsph_test::scene_path(col.file));
  EXPECT_FLOAT_EQ(s.params.dt, 0.005f);
  EXPECT_EQ(s.params.spawn_thresholds, SpawnThresholds::Paper);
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

// One shared set for all five scenes: each without its Table 1 column, that is with the scaled
// thresholds' defaults (gamma_3d_ratio 1.5, gamma_top_ratio 0.25, gamma_steep_ratio 0.375) and
// the default alpha_height 0, k_top 0.3 and k_steep 0 (a Steep particle leaves the front from
// its surface, forward at sqrt(g h), eq. 11, with no vertical kick). Each runs over the part of
// its run that holds its largest 3D count (measured over the scenes' full runs: docs/hybrid.md
// §5), and the largest count is compared with Table 2: all five land within 1.5x of it.
namespace {
struct SharedRun {
  const char* file;
  int steps;          // the part of the run that holds the largest count
  double table2;      // Table 2's largest 3D count
  double lo, hi;      // the measured count must lie in [lo, hi] x table2
};
const SharedRun kShared[] = {
    // measured (one thread): 17,976 near step 321 (0.73x), the column rising again
    {"paper_scene1.json", 380, 24774, 1 / 1.5, 1.5},
    // 18,271 near step 460 (1.43x), the centre's meeting
    {"paper_scene2.json", 510, 12817, 1 / 1.5, 1.5},
    // 8,016 (1.00x), the drops at the start; their splashes stay smaller
    {"paper_scene3.json", 150, 8000, 1 / 1.5, 1.5},
    // 7,858 (0.98x), the drops at the start
    {"paper_scene4.json", 200, 8000, 1 / 1.5, 1.5},
    // 5,441 near step 131 (1.28x), the reservoir's front; 5,227 near step 463, at the box
    {"paper_scene5.json", 530, 4264, 1 / 1.5, 1.5},
};
// gtest prints a parameter by this (not as the struct's bytes)
void PrintTo(const SharedRun& r, std::ostream* os) { *os << r.file; }
}  // namespace

class PaperSceneShared : public ::testing::TestWithParam<SharedRun> {};

TEST_P(PaperSceneShared, OneScaledSetKeepsTheLargest3DCount) {
  const SharedRun& r = GetParam();
  Scene s = load_scene(swsph_test::scene_path(r.file));
  const Params d;
  ASSERT_EQ(s.params.spawn_thresholds, SpawnThresholds::Paper);  // the scene's own: preset paper
  s.params.spawn_thresholds = SpawnThresholds::Scaled;
  s.params.alpha_height = d.alpha_height;
  s.params.k_top = d.k_top;
  s.params.k_steep = d.k_steep;
  Solver sv(s, "cpu");
  long peak = sv.counters().n3d;
  for (int k = 0; k < r.steps; ++k) {
    sv.step();
    peak = std::max(peak, sv.counters().n3d);
  }
  std::printf("%s: largest 3D count %ld over %d steps (Table 2: %.0f, %.2fx)\n", r.file, peak,
              r.steps, r.table2, double(peak) / r.table2);
  EXPECT_EQ(sv.counters().refused_spawns, 0);
  EXPECT_GE(double(peak), r.lo * r.table2);
  EXPECT_LE(double(peak), r.hi * r.table2);
}

INSTANTIATE_TEST_SUITE_P(Paper, PaperSceneShared, ::testing::ValuesIn(kShared),
                         [](const ::testing::TestParamInfo<SharedRun>& i) {
                           return "scene" + std::to_string(i.index + 1);
                         });
