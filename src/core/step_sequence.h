#pragma once
#include "backend.h"

namespace swsph {

struct StepPlan {
  bool layer_2d = true;   // the scene has 2D particles (their number never changes)
  bool pbf = true;        // 3D particles can exist (capacity > 0)
  bool coupling = true;   // spawning and deletion (2D layer present and 3D capacity > 0)
  bool ghosts = true;
  bool timers = true;
  int pbf_iterations = 4;
};

// Initial depth, boundary masses and surface points, before the first step.
void prime(Backend& b);
// One time step: every stage in the order of the method.
void step_sequence(Backend& b, const StepPlan& plan);

}  // namespace swsph
