// Everything a per-particle function needs besides particle arrays: constants derived from the
// parameters and the scene, passed by value to both backends' loops and kernels (no globals).
#pragma once
#include "geometry.h"
#include "grid.h"

namespace swsph {

struct SimConst {
  // time and physics
  float dt, g, rho0;
  Vec2 ext_accel;
  // domain walls (xz) and the 3D domain's y range
  Vec3 domain_min, domain_max;
  // 2D layer
  float spacing_2d, R2d;   // lattice spacing, kernel support radius
  float nu;                // kinematic viscosity (eq. 5)
  float speed_limit;       // multiple of sqrt(g h); 0 = off
  int wall_slip;           // 0: paper's stop rule, 1: slip
  float r2d;               // 2D particle radius
  float boundary_area;     // area a boundary particle stands for
  // 3D layer
  float spacing_3d, R3d, mass_3d, pbf_rho0;  // pbf_rho0: poly6 density of the rest lattice
  float pbf_eps, scorr_k, scorr_w_dq, xsph_c, vort_eps, restitution, friction;
  int scorr_n;
  int pbf_spiky;           // 1: spiky gradient in the constraint, 0: poly6 gradient (pbf.h)
  float r3d;               // 3D particle radius (collision distance)
  int max_particles_3d;    // capacity of the 3D arrays
  // spawning and deletion
  float alpha_height, gamma_3d, gamma_top, gamma_steep, k_top, k_steep;
  int conserve_mass;
  float delete_radius;
  // ghosts
  float k_ghost, gamma_ghost, ghost_spacing;
  int max_ghosts;
  // scene geometry
  TerrainView terrain;
  ObstacleSet obstacles;
  GridGeom2D grid2d;
  GridGeom3D grid3d;
};

}  // namespace swsph
