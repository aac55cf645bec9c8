// Everything a per-particle function needs besides particle arrays, passed by value or pointer to
// both backends' loops and kernels (no globals). The parameters travel whole and keep their
// scene-file names (c.params.gamma_3d is the scene's "gamma_3d"); what is computed from them and
// from the scene is below, each value named for what it is and computed once, in
// make_sim_const (setup.cpp).
#pragma once
#include "geometry.h"
#include "grid.h"
#include "bodies.h"
#include "sources.h"
#include "swsph/params.hpp"

namespace swsph {

// The smallest variable 2D support, in units of R0: the support grows freely where the water
// thins out and shrinks at most to 0.9 R0 where it is compressed. (Shrinking it further, as behind
// a bore, leaves the kernel a few rows of a lattice squeezed along the flow only: Stoker's plateau
// came out 5% low at 0.25 R0, 2.4% at 0.8 R0, 1.35% at 0.9 R0. A bound at R0 itself puts still
// water on the bound's kink: a flat lake then drifts by 5e-4 of its depth; docs/equations.md.)
constexpr float kSupportMinRatio2D = 0.9f;

struct SimConst {
  Params params;  // every parameter, as the scene set it (params.hpp, `swsph params`)

  // derived from the parameters (Params' member functions, docs/equations.md, docs/pbf.md)
  Vec2 ext_accel;        // (ext_accel_x, ext_accel_z)
  float support_2d;      // 2D kernel support radius R0 = kernel_ratio_2d spacing_2d (the fixed one,
                         // and the variable one's at the lattice's rest density)
  float support_min_2d;  // bounds of the variable support R_i (docs/equations.md): R0 and
  float support_max_2d;  // smoothing_max_2d R0 (both R0 with the fixed support)
  float support_area_2d; // R0^2 / A0, A0 = boundary_area: R_i = sqrt(support_area_2d m_i / rho_i)
  float split_support_2d; // a variable support at least this splits its particle (splitting.h):
                          //   split_ratio_2d R0; 0 where nothing splits (fixed support, off)
  float radius_2d;       // 2D particle radius r2D = radius_ratio_2d spacing_2d
  float boundary_area;   // area a boundary particle stands for
  float mass_per_depth;  // mass of a 2D particle standing for 1 m of water = rest_density boundary_area
  float support_3d;      // 3D kernel support radius
  float radius_3d;       // 3D particle radius (collision distance) = spacing_3d / 2
  float mass_3d;         // rest_density spacing_3d^3
  float pbf_rho0;        // poly6 density of the rest lattice (the constraint's rest density)
  float pbf_eps;         // lambda denominator's eps (1/m^2) = pbf_relaxation * rest sum |grad C|^2
  float scorr_k_lambda;  // tensile correction strength in units of lambda (m^2) = scorr_k / that sum
  float scorr_w_dq;      // poly6 W(scorr_dq * support_3d)
  float delete_radius;   // l2D = delete_radius_ratio support_2d
  float land_speed;      // a 3D particle is at rest below this vertical speed (coupling.h)
                         //   = land_speed_ratio sqrt(g spacing_3d)
  float gamma_ghost;     // ghost displacement threshold = gamma_ghost_ratio r2D
  float ghost_spacing;   // distance between ghosts on a segment = r2D

  // scene geometry
  Vec3 domain_min, domain_max;  // domain walls (xz) and the 3D domain's y range
  TerrainView terrain;
  ObstacleSet obstacles;
  Source2DSet sources_2d;  // 2D sources and sinks (Solver::add_source_2d; changed between steps)
  const BodySet* bodies;   // the bodies (Solver::add_body): the backend's own copy, set between
                           // steps without touching the rest (null before upload)
  GridGeom2D grid2d;
  // the 2D domain in cells of the support R0, the 3 x 3 around a point holding its neighbours
  // within l2D <= R0: the grid of the deleted 3D particles that the GPU's absorption walks
  GridGeom2D grid2d_absorb;
  GridGeom3D grid3d;
};

// The choices of the parameter table, as the formulas test them.
SWSPH_HD bool conserves_mass(const SimConst& c) { return c.params.mass_mode == MassMode::Conserve; }
SWSPH_HD bool walls_slip(const SimConst& c) { return c.params.wall_contact == WallContact::Slip; }
SWSPH_HD bool variable_smoothing(const SimConst& c) {
  return c.params.smoothing_2d == Smoothing2D::Variable;
}
SWSPH_HD bool pbf_spiky_gradient(const SimConst& c) {
  return c.params.pbf_gradient == PbfGradient::Spiky;
}

}  // namespace swsph
