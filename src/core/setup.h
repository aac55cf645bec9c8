// Turning a scene into the solver's constants and initial particles (written once, used by every
// backend).
#pragma once
#include "backend.h"
#include "swsph/scene.hpp"

namespace swsph {

// Lattice factor: the cubic-spline density sum over an infinite square lattice of spacing s with
// unit masses, times s^2 (close to 1). A 2D particle of depth d gets mass rho0 d s^2 / factor, so
// that eq. 3 returns d on the lattice.
float lattice_factor_2d(float spacing, float R);
// poly6 density of a cubic lattice of spacing s with particle mass m (PBF rest density).
float lattice_density_3d(float spacing, float R, float mass);

SimConst make_sim_const(const Scene& scene);
// The 2D arrays' capacity for a scene of n2 initial 2D particles: max_particles_2d where set (at
// least n2, else swsph::Error), else n2 plus room for dry landings (a quarter of n2, at least
// 4096) where they can happen (dry_landing on, a 3D capacity, 2D water), else n2. At most
// kMax2DParticles.
int capacity_2d(const Params& p, int n2);
InitialState make_initial_state(const Scene& scene, const SimConst& c);
// The Courant condition of the 2D step over n particles' depths and velocities (the scene's
// initial water is checked by make_initial_state; a running solver checks its state when dt or
// gravity changes). Throws swsph::Error naming the deepest, fastest water and the dt it allows.
void require_stable_2d(const SimConst& c, const float* depth, const Vec2* u, int n,
                       const std::string& what);

}  // namespace swsph
