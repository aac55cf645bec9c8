// Arrays of the 3D particles (PBF, SPEC 2) and of the ghost particles (SPEC 5), as raw-pointer
// views shared by both backends. `n` is the live count; arrays hold `capacity` entries.
#pragma once
#include "vec.h"

namespace swsph {

struct Fluid3D {
  Vec3* x;       // position at the start of the step
  Vec3* v;       // velocity
  Vec3* p;       // predicted position, corrected by the constraint iterations
  Vec3* dp;      // position correction of the current iteration
  float* lambda; // constraint multiplier
  float* rho;    // density of the current iteration
  Vec3* omega;   // vorticity (for confinement)
  int* id;       // persistent particle id
  int n;
  int capacity;
};

struct Ghosts {
  Vec3* x;
  int n;
  int capacity;
};

}  // namespace swsph
