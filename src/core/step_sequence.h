// The step: which stages run, in which order, and what of it may overlap on a GPU. Written once
// for every backend.
#pragma once
#include "backend.h"

namespace swsph {

struct StepPlan {
  bool layer_2d;        // the scene has 2D particles or room for them (a 2D capacity)
  bool pbf;             // 3D particles can exist (capacity > 0)
  bool coupling;        // spawning and deletion (2D layer present and 3D capacity > 0)
  bool ghosts;          // ghost particles (parameter "ghosts", 2D layer present)
  int pbf_iterations;   // parameter "pbf_iterations"
  bool splitting = false;  // 2D particles can split (splits_2d of setup.h)
  bool bodies = false;  // the body stage (bodies.h): the solver holds at least one body
  bool timers = true;   // stage timers around each stage
};
// The plan of a scene's constants and 2D capacity (capacity_2d of setup.h).
StepPlan make_step_plan(const SimConst& c, long capacity_2d);

// Initial depth, boundary masses and surface points, before the first step.
void prime(Backend& b);
// One time step: every stage in the order of the method.
void step_sequence(Backend& b, const StepPlan& plan);

// ---- the GPU schedule ----
// What each stage reads and writes, in groups of data. A backend that runs work beside the
// step's main sequence (the CUDA backend in graph mode, on a second stream) may do so only as
// declared in kSideWork below; tests/test_step_schedule.cpp checks every declaration against
// these sets, so a new stage (or a stage that starts to read or write more) cannot race unseen.
enum DataGroup : unsigned {
  kData2DPosition = 1u << 0,    // 2D x
  kData2DVelocity = 1u << 1,    // 2D u
  kData2DMass = 1u << 2,        // 2D m, split_level
  kData2DDepth = 1u << 3,       // 2D rho, inv_rho, h, h_prev, support, gradh
  kData2DSurface = 1u << 4,     // 2D s, s_prev
  kData2DAccel = 1u << 5,       // 2D a
  kData2DOrder = 1u << 6,       // the 2D arrays' order and the 2D grid's cell ranges
  kData2DNextOrder = 1u << 7,   // the next step's 2D sort (keys, permutation)
  kDataBoundaryMass = 1u << 8,  // boundary masses
  kData3D = 1u << 9,            // every 3D field, the 3D grid and neighbour lists
  kDataSpawnCounts = 1u << 10,  // n3, next id and the counters (spawns, deletions, sources)
  kDataGhosts = 1u << 11,       // ghost positions, n_ghosts, ghosts dropped
  kData2DAppended = 1u << 12,   // 2D particles after the step's, written by splits and landings
};
struct StageAccess {
  unsigned reads, writes;
};
// Per stage (Stage), what it reads and writes, where the 2D count can grow (dry landing, splits)
// or not: delete_couple writes the 2D particles it lands (coupling.h) and split_2d anything only
// where it can.
StageAccess stage_access(int stage, bool growing_2d = true);

// Work that may run beside the main sequence: it starts once stage `after` has finished, and the
// main sequence waits for it at the end of the step (before anything the next step or a host
// read does).
enum SideWorkKind : int { kSideGhosts, kSideNextSort2D, kNumSideWork };
struct SideWork {
  int kind;
  int after;           // Stage after which it may start
  StageAccess access;  // what it reads and writes
  bool fixed_2d_only;  // only where the 2D count cannot grow (no room for dry landings)
  const char* why;
};
const SideWork& side_work(int kind);
// The side work that may start after `stage` (kNumSideWork where none).
int side_work_after(int stage);
// The main-sequence stages of a step that run after `stage` (in order).
std::vector<int> stages_after(int stage);

}  // namespace swsph
