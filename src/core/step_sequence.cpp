// The step sequence, written once for every backend (SPEC.md "Idea"): 2D step (section 1),
// spawn (3), 3D step (2), delete and couple (4), ghost particles (5).
#include "step_sequence.h"

namespace swsph {

const char* stage_name(int stage) {
  static const char* names[kNumStages] = {
      "grid_2d",   "boundary_2d", "density_2d", "forces_2d",  "integrate_2d", "spawn",
      "predict_3d", "grid_3d",    "iterate_3d", "finalize_3d", "delete_couple", "ghosts"};
  return (stage >= 0 && stage < kNumStages) ? names[stage] : "?";
}

namespace {
template <class F>
void timed(Backend& b, bool timers, int stage, F&& f) {
  if (timers) b.timer_begin(stage);
  f();
  if (timers) b.timer_end(stage);
}
}  // namespace

void prime(Backend& b) {
  // Depth, boundary masses and surface points of the initial state. Boundary masses follow the
  // depth next to them and the depth counts the boundary masses: a fixed point, reached by
  // alternating the two (the wall depth error shrinks about 2.7x a pass, so 12 passes take a
  // 0.15 m start error under a micrometre). Without it the walls' first steps look like a fast
  // rise and spawn spurious 3D particles. The last passes leave h_prev, s_prev equal to h, s.
  b.build_grid_2d();
  for (int k = 0; k < 12; ++k) {
    b.boundary_mass_2d();
    b.density_2d();
  }
}

void step_sequence(Backend& b, const StepPlan& plan) {
  const bool t = plan.timers;
  if (plan.layer_2d) {
    timed(b, t, kGrid2D, [&] { b.build_grid_2d(); });
    timed(b, t, kBoundary2D, [&] { b.boundary_mass_2d(); });
    timed(b, t, kDensity2D, [&] { b.density_2d(); });
    timed(b, t, kForces2D, [&] { b.forces_2d(); });
    if (plan.coupling) timed(b, t, kSpawn, [&] { b.spawn_3d(); });
    timed(b, t, kIntegrate2D, [&] { b.integrate_2d(); });
  }
  if (plan.pbf) {
    timed(b, t, kPredict3D, [&] { b.pbf_predict(); });
    timed(b, t, kGrid3D, [&] { b.build_grid_3d(); });
    timed(b, t, kIterate3D, [&] {
      for (int k = 0; k < plan.pbf_iterations; ++k) b.pbf_iterate();
    });
    timed(b, t, kFinalize3D, [&] { b.pbf_finalize(); });
  }
  if (plan.coupling) timed(b, t, kDeleteCouple, [&] { b.delete_and_couple(); });
  if (plan.ghosts) timed(b, t, kGhosts, [&] { b.ghosts(); });
}

}  // namespace swsph
