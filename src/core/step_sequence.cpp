// The step sequence, written once for every backend (docs/paper.md, "Idea"): 2D step (§1),
// spawn (§3), 3D step (§2), delete and couple (§4), ghost particles (§5).
#include "step_sequence.h"

#include "swsph/error.hpp"

namespace swsph {

const char* stage_name(int stage) {
  static const char* names[kNumStages] = {
      "grid_2d",   "boundary_2d", "density_2d", "forces_2d",  "integrate_2d", "spawn",
      "predict_3d", "grid_3d",    "iterate_3d", "finalize_3d", "delete_couple", "ghosts",
      "bodies_2d", "split_2d"};
  return (stage >= 0 && stage < kNumStages) ? names[stage] : "?";
}

namespace {

// The order of the stages in a step (spawning reads this step's accelerations and depths before
// integrate_2d moves the particles; the 3D step runs on the spawned particles; deletion reads the
// surface points of this step's grid; ghosts read this step's and the last step's surfaces).
constexpr int kStageOrder[kNumStages] = {kGrid2D,    kBoundary2D, kDensity2D,  kForces2D,
                                         kBodies2D,  kSpawn,      kIntegrate2D, kSplit2D,
                                         kPredict3D, kGrid3D,     kIterate3D,   kFinalize3D,
                                         kDeleteCouple, kGhosts};

bool runs(const StepPlan& p, int stage) {
  switch (stage) {
    case kGrid2D: case kBoundary2D: case kDensity2D: case kForces2D: case kIntegrate2D:
      return p.layer_2d;
    case kSpawn: case kDeleteCouple:
      return p.coupling;
    case kPredict3D: case kGrid3D: case kIterate3D: case kFinalize3D:
      return p.pbf;
    case kGhosts:
      return p.ghosts;
    case kBodies2D:  // also without a 2D layer: it starts the bodies' sums of the step
      return p.bodies;
    case kSplit2D:
      return p.splitting;
  }
  return false;
}

void run_stage(Backend& b, const StepPlan& p, int stage) {
  switch (stage) {
    case kGrid2D: b.build_grid_2d(); break;
    case kBoundary2D: b.boundary_mass_2d(); break;
    case kDensity2D: b.density_2d(); break;
    case kForces2D: b.forces_2d(); break;
    case kSpawn: b.spawn_3d(); break;
    case kIntegrate2D: b.integrate_2d(); break;
    case kPredict3D: b.pbf_predict(); break;
    case kGrid3D: b.build_grid_3d(); break;
    case kIterate3D:
      for (int k = 0; k < p.pbf_iterations; ++k) b.pbf_iterate();
      break;
    case kFinalize3D: b.pbf_finalize(); break;
    case kDeleteCouple: b.delete_and_couple(); break;
    case kGhosts: b.ghosts(); break;
    case kBodies2D: b.bodies_2d(); break;
    case kSplit2D: b.split_2d(); break;
  }
}

// What each stage reads and writes (step_sequence.h), by Stage.
constexpr unsigned k2DState = kData2DPosition | kData2DVelocity | kData2DMass | kData2DDepth |
                              kData2DSurface;
const StageAccess kAccess[kNumStages] = {
    /* grid_2d: reorders the 2D state (with the particles landed last step), from the side
       branch's sort where it ran */
    {k2DState | kData2DAppended | kData2DOrder | kData2DNextOrder,
     k2DState | kData2DOrder | kData2DNextOrder},
    /* boundary_2d: with the variable support, also every particle's support guess */
    {kData2DPosition | kData2DMass | kData2DDepth | kData2DOrder, kDataBoundaryMass | kData2DDepth},
    /* density_2d */
    {kData2DPosition | kData2DMass | kData2DDepth | kData2DSurface | kDataBoundaryMass | kData2DOrder,
     kData2DDepth | kData2DSurface},
    /* forces_2d */
    {kData2DPosition | kData2DVelocity | kData2DMass | kData2DDepth | kDataBoundaryMass | kData2DOrder,
     kData2DAccel},
    /* integrate_2d: then the 2D sources and sinks (sources.h) */
    {kData2DPosition | kData2DVelocity | kData2DAccel | kData2DDepth | kData2DMass | kDataSpawnCounts,
     kData2DPosition | kData2DVelocity | kData2DMass | kDataSpawnCounts},
    /* spawn */
    {kData2DDepth | kData2DSurface | kData2DMass | kData2DAccel | kData2DOrder | kData3D | kDataSpawnCounts,
     kData2DMass | kData3D | kDataSpawnCounts},
    /* predict_3d */ {kData3D | kDataSpawnCounts, kData3D},
    /* grid_3d */ {kData3D | kDataSpawnCounts, kData3D | kDataSpawnCounts},
    /* iterate_3d */ {kData3D | kDataSpawnCounts, kData3D},
    /* finalize_3d */ {kData3D | kDataSpawnCounts, kData3D},
    /* delete_couple: and the 2D particles it lands, where the 2D count can grow */
    {kData2DSurface | kData2DOrder | kData2DMass | kData2DVelocity | kData3D | kDataSpawnCounts,
     kData2DMass | kData2DVelocity | kData2DAppended | kData3D | kDataSpawnCounts},
    /* ghosts */ {kData2DSurface, kDataGhosts},
    /* bodies_2d: the head and its push (scratch of the acceleration group), added to a */
    {kData2DPosition | kData2DMass | kData2DDepth | kData2DSurface | kData2DAccel | kData2DOrder,
     kData2DAccel},
    /* split_2d: the supports, this step's grid and surface points; the halves (positions,
       masses, levels) and the particles appended after the step's, with the count and ids */
    {kData2DPosition | kData2DMass | kData2DDepth | kData2DSurface | kData2DOrder | kDataSpawnCounts,
     kData2DPosition | kData2DMass | kData2DAppended | kDataSpawnCounts},
};

// What delete_couple writes only where it lands 3D particles as 2D ones.
constexpr unsigned kLandingWrites = kData2DAppended;

const SideWork kSideWork[kNumSideWork] = {
    {kSideGhosts, kDensity2D, kAccess[kGhosts], false,
     "the ghosts read only the surface points of this step's 2D particles, which density_2d "
     "writes last in a step (landed particles come after them)"},
    {kSideNextSort2D, kIntegrate2D,
     {kData2DPosition | kData2DAppended | kData2DOrder, kData2DNextOrder}, true,
     "the next step's 2D sort keys need only the positions, which integrate_2d writes last "
     "where no dry landing adds 2D particles after it"},
};

}  // namespace

StageAccess stage_access(int stage, bool growing_2d) {
  if (stage < 0 || stage >= kNumStages) throw Error("stage_access: no stage " + std::to_string(stage));
  StageAccess a = kAccess[stage];
  if (stage == kDeleteCouple && !growing_2d) a.writes &= ~kLandingWrites;
  if (stage == kSplit2D && !growing_2d) a.writes = kDataSpawnCounts;  // no room: refusals only
  return a;
}

const SideWork& side_work(int kind) {
  if (kind < 0 || kind >= kNumSideWork) throw Error("side_work: no kind " + std::to_string(kind));
  return kSideWork[kind];
}

int side_work_after(int stage) {
  for (const SideWork& w : kSideWork)
    if (w.after == stage) return w.kind;
  return kNumSideWork;
}

std::vector<int> stages_after(int stage) {
  std::vector<int> v;
  bool seen = false;
  for (int s : kStageOrder) {
    if (seen) v.push_back(s);
    seen |= s == stage;
  }
  return v;
}

StepPlan make_step_plan(const SimConst& c, long capacity_2d) {
  const bool has_2d = capacity_2d > 0;
  StepPlan p;
  p.pbf = c.params.max_particles_3d > 0;
  p.layer_2d = has_2d;
  p.coupling = p.pbf && has_2d;
  p.ghosts = c.params.ghosts && has_2d;
  p.splitting = has_2d && c.split_support_2d > 0.0f;
  p.pbf_iterations = c.params.pbf_iterations;
  p.bodies = false;  // the solver turns it on with its first body
  return p;
}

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
  for (int stage : kStageOrder) {
    if (!runs(plan, stage)) continue;
    if (plan.timers) b.timer_begin(stage);
    run_stage(b, plan, stage);
    if (plan.timers) b.timer_end(stage);
    b.stage_done(stage);
  }
}

}  // namespace swsph
