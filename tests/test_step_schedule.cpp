// The step's declared GPU schedule (src/core/step_sequence.h) against the stages' declared reads
// and writes: side work that may run beside the main sequence must not touch what any stage
// after its fork point writes, nor write what such a stage reads. Also the step plan's choices.
#include <gtest/gtest.h>

#include <string>

#include "core/setup.h"
#include "core/step_sequence.h"
#include "swsph/swsph.hpp"

namespace {

using namespace swsph;

std::string data_names(unsigned bits) {
  static const char* names[] = {"2D position", "2D velocity", "2D mass", "2D depth",
                                "2D surface", "2D acceleration", "2D order", "next 2D order",
                                "boundary mass", "3D state", "spawn counts", "ghosts",
                                "appended 2D particles"};
  std::string s;
  for (int k = 0; k < 13; ++k)
    if (bits & (1u << k)) s += std::string(s.empty() ? "" : ", ") + names[k];
  return s;
}

TEST(StepSchedule, SideWorkDoesNotRaceTheStagesAfterItsForkPoint) {
  for (int kind = 0; kind < kNumSideWork; ++kind) {
    const SideWork& w = side_work(kind);
    EXPECT_EQ(w.kind, kind);
    const std::vector<int> later = stages_after(w.after);
    ASSERT_FALSE(later.empty()) << "side work " << kind << " forks after the last stage";
    for (int st : later) {
      if (kind == kSideGhosts && st == kGhosts) continue;  // the side work itself
      const StageAccess a = stage_access(st, !w.fixed_2d_only);
      const unsigned raw = a.writes & w.access.reads, war = a.reads & w.access.writes,
                     waw = a.writes & w.access.writes;
      EXPECT_EQ(raw, 0u) << stage_name(st) << " writes " << data_names(raw)
                         << " which side work " << kind << " reads (" << w.why << ")";
      EXPECT_EQ(war, 0u) << stage_name(st) << " reads " << data_names(war)
                         << " which side work " << kind << " writes";
      EXPECT_EQ(waw, 0u) << stage_name(st) << " and side work " << kind << " both write "
                         << data_names(waw);
    }
  }
}

TEST(StepSchedule, TheCheckFindsARace) {
  // A stage after density_2d that wrote the surface points would race the ghosts: the sets say so.
  const SideWork& g = side_work(kSideGhosts);
  EXPECT_NE(stage_access(kDensity2D).writes & g.access.reads, 0u);
  EXPECT_NE(stage_access(kGrid2D).writes & g.access.reads, 0u);  // next step: joined before
  const std::vector<int> later = stages_after(kDensity2D);
  EXPECT_EQ(later.front(), int(kForces2D));
  EXPECT_EQ(later.back(), int(kGhosts));
  EXPECT_EQ(side_work_after(kDensity2D), int(kSideGhosts));
  EXPECT_EQ(side_work_after(kIntegrate2D), int(kSideNextSort2D));
  EXPECT_EQ(side_work_after(kForces2D), int(kNumSideWork));
  // Where dry landings add 2D particles after integrate_2d, the next step's sort must wait.
  const SideWork& sort = side_work(kSideNextSort2D);
  EXPECT_TRUE(sort.fixed_2d_only);
  EXPECT_NE(stage_access(kDeleteCouple, true).writes & sort.access.reads, 0u);
  EXPECT_EQ(stage_access(kDeleteCouple, false).writes & sort.access.reads, 0u);
}

TEST(StepSchedule, EveryStageDeclaresWhatItWrites) {
  for (int st = 0; st < kNumStages; ++st) EXPECT_NE(stage_access(st).writes, 0u) << stage_name(st);
  EXPECT_EQ(stages_after(kGhosts).size(), 0u);
  EXPECT_EQ(stages_after(kGrid2D).size(), size_t(kNumStages - 1));
}

TEST(StepPlan, FollowsTheParameters) {
  Scene s;
  s.domain_min = {0, 0, 0};
  s.domain_max = {1, 1, 1};
  s.params.pbf_iterations = 7;
  s.params.ghosts = false;
  SimConst c = make_sim_const(s);
  StepPlan p = make_step_plan(c, true);
  EXPECT_EQ(p.pbf_iterations, 7);
  EXPECT_FALSE(p.ghosts);
  EXPECT_TRUE(p.coupling);
  p = make_step_plan(c, false);
  EXPECT_FALSE(p.layer_2d);
  EXPECT_FALSE(p.coupling);
  s.params.max_particles_3d = 0;
  c = make_sim_const(s);
  p = make_step_plan(c, true);
  EXPECT_FALSE(p.pbf);
  EXPECT_FALSE(p.coupling);
}

}  // namespace
