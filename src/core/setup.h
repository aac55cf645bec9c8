// Turning a scene into the solver's constants and initial particles (written once, used by every
// backend).
#pragma once
#include "backend.h"
#include "swsph/scene.hpp"

namespace swsph {

// Lattice factor: the density sum of the 2D kernel over an infinite lattice of cells
// (ax s) x (az s) with unit masses, times the cell's area (close to 1). A 2D particle of depth d
// gets mass rho0 d (cell area) / factor, so that eq. 3 returns d on the lattice.
float lattice_factor_2d(float spacing, float R, float ax = 1.0f, float az = 1.0f);

// The starting 2D lattice: n columns along each horizontal axis, of spacing_2d stretched by a
// (>= 1) so that they fill the domain's extent (a = 1 where the extent is a whole number of
// spacings). Without the stretch the water along the far walls would start shallow: the gap of
// up to a spacing between the last column and the wall lattice holds no particle.
struct Lattice2D {
  int nx, nz;
  float ax, az;
};
Lattice2D lattice_2d(const SimConst& c);
// poly6 density of a cubic lattice of spacing s with particle mass m (PBF rest density).
float lattice_density_3d(float spacing, float R, float mass);

SimConst make_sim_const(const Scene& scene);
// The 2D arrays' capacity for a scene of n2 initial 2D particles: max_particles_2d where set (at
// least n2, else swsph::Error), else n2 plus room for dry landings (a quarter of n2, at least
// 4096) where they can happen (2D water, and dry_landing on with a 3D capacity or splits_2d), else n2. At most
// kMax2DParticles.
int capacity_2d(const Params& p, int n2);
// Whether 2D particles can split (splitting.h): variable support, split_ratio_2d and
// split_levels_2d above 0.
bool splits_2d(const Params& p);
InitialState make_initial_state(const Scene& scene, const SimConst& c);
// The Courant condition of the 2D step over n particles' depths and velocities (the scene's
// initial water is checked by make_initial_state; a running solver checks its state when dt or
// gravity changes). Throws swsph::Error naming the deepest, fastest water and the dt it allows.
void require_stable_2d(const SimConst& c, const float* depth, const Vec2* u, int n,
                       const std::string& what);

}  // namespace swsph
