// Particle splitting of the 2D layer (docs/equations.md, "Particle splitting"), written once for
// both backends. Where the water thins out, the variable support R_i grows until it meets its
// bound and the thin water is under-resolved along the direction it is stretched in (Ritter's
// front ran 10 to 18% ahead). A particle whose support reaches split_ratio_2d R0 (and that has
// split fewer than split_levels_2d times) becomes two halves placed along the direction in which
// its neighbourhood is sparsest:
//
//   M_i = sum_k W(r_ik, R_i) x_ik x_ik^T      (fluid k at this step's surface points, and the
//                                              boundary particles: walls count as neighbours)
//   e_i = the unit eigenvector of M_i's smaller eigenvalue ((1, 0) where M_i is isotropic)
//   x_i -> x_i - kSplitOffset R_i e_i,   x_new = x_i + kSplitOffset R_i e_i,
//   m_i -> m_i / 2 = m_new,   u_new = u_i,   every other state field copied.
//
// Mass, momentum and the centre of mass are kept exactly (to the rounding of the two positions).
// A split whose halves would land on a wall or in an obstacle's footprint (grown by r2D) is not
// made this step. The stage runs after integrate_2d: the directions are of this step's grid and
// surface points, which no split changes, so the result does not depend on the order the
// candidates are taken in (the CPU loops, the GPU runs them in parallel).
#pragma once
#include "fields.h"
#include "grid.h"
#include "shallow_water.h"

namespace swsph {

// The halves' distance from the mother's position, in units of her support R_i. Measured on
// Ritter's dry bed (tests/test_shallow_water.cpp, spacing 0.01 and 0.02 m, t = 0.3 and 0.5 s):
// 0.2 puts the wet front within 2.6% and the depth at the dam within 7.4% at spacing 0.02 m;
// 0.15 to 0.3 put the front within 4% at 0.01 m, the dam's depth 7.5 to 8.8% high at 0.02 m
// (docs/equations.md, "Particle splitting").
constexpr float kSplitOffset = 0.2f;

// Whether particle i splits this step (before the room and placement tests).
SWSPH_HD bool wants_split_2d(const SimConst& c, const Fluid2D& f, int i) {
  return c.split_support_2d > 0.0f && f.support[i] >= c.split_support_2d &&
         f.split_level[i] < c.params.split_levels_2d;
}

// The unit direction along which particle i's neighbourhood is sparsest (M_i above).
SWSPH_HD Vec2 split_direction_2d(const Fluid2D& f, const GridView2D& fluid_grid,
                                 const GridView2D& boundary_grid, const Boundary2D& b, int i) {
  const float R = f.support[i];
  const SwKernel K(R);
  const Vec2 p{f.s[i].x, f.s[i].z};
  float mxx = 0.0f, mxz = 0.0f, mzz = 0.0f;
  auto add = [&](int, Vec2 d, float r2) {
    const float w = K.W(sqrtf(r2));
    mxx += w * d.x * d.x;
    mxz += w * d.x * d.z;
    mzz += w * d.z * d.z;
  };
  // (the rings of cells that cover R_i, above R0 too)
  for_each_neighbor(fluid_grid, f.s, p, R, add);
  for_each_neighbor(boundary_grid, b.x, p, R, add);
  const float half = 0.5f * (mxx - mzz);
  const float lo = 0.5f * (mxx + mzz) - sqrtf(half * half + mxz * mxz);
  // (M - lo I) e = 0: either row gives e; the longer one is the better conditioned
  const Vec2 e1{mxz, lo - mxx}, e2{lo - mzz, mxz};
  const Vec2 e = length2(e1) >= length2(e2) ? e1 : e2;
  const float n = length(e);
  return n > 0.0f ? (1.0f / n) * e : Vec2{1.0f, 0.0f};
}

// The offset of the second half from the mother's position (the first half moves by -offset).
SWSPH_HD Vec2 split_offset_2d(const Fluid2D& f, int i, Vec2 e) {
  return (kSplitOffset * f.support[i]) * e;
}

// Whether a half at x is clear of the walls and obstacles (the contact rule's distance r2D).
SWSPH_HD bool split_position_clear(const SimConst& c, Vec2 x) {
  const float r = c.radius_2d;
  if (x.x < c.domain_min.x + r || x.x > c.domain_max.x - r || x.z < c.domain_min.z + r ||
      x.z > c.domain_max.z - r)
    return false;
  for (int k = 0; k < c.obstacles.count; ++k)
    if (c.obstacles.inside_footprint(k, x, r)) return false;
  return true;
}

// Whether particle i splits this step: it wants to, and both halves are clear.
SWSPH_HD bool split_candidate_2d(const SimConst& c, const Fluid2D& f, const GridView2D& fluid_grid,
                                 const GridView2D& boundary_grid, const Boundary2D& b, int i) {
  if (!wants_split_2d(c, f, i)) return false;
  const Vec2 o = split_offset_2d(f, i, split_direction_2d(f, fluid_grid, boundary_grid, b, i));
  return split_position_clear(c, f.x[i] - o) && split_position_clear(c, f.x[i] + o);
}

// Splits particle i of view d (which holds the 2D capacity) into itself and slot k with id `id`.
// Writes only particle i's position, mass and level, and slot k.
SWSPH_HD void split_2d(const Fluid2D& d, int i, int k, Vec2 e, int id) {
  const Vec2 o = split_offset_2d(d, i, e);
  copy_state_2d(d, k, d, i);
  const Vec2 x = d.x[i];
  d.x[i] = x - o;
  d.x[k] = x + o;
  d.m[i] = 0.5f * d.m[i];
  d.m[k] = d.m[i];
  d.split_level[i] += 1;
  d.split_level[k] = d.split_level[i];
  d.id[k] = id;
}

}  // namespace swsph
