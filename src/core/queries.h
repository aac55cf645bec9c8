// Water queries (Solver::sample_water, Solver::height_field): the 2D layer's water at any point,
// one function for every backend. The depth is eq. 3's SPH density evaluated at the point (over
// fluid and boundary particles, the same sum a particle's depth is), h = rho / rho0; the surface
// is H(x) + h; the velocity is the Shepard average of the fluid velocities,
// u = sum V_j u_j W / sum V_j W with V_j = m_j / rho_j. Where no fluid particle is within the
// support the point is dry: depth 0, velocity 0, surface H(x).
#pragma once
#include "reduce.h"
#include "shallow_water.h"

namespace swsph {

struct WaterSampleSums {
  float w;
  Vec2 wu;
};

template <class FluidNb, class BoundaryNb>
SWSPH_HD WaterSample sample_water(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                                  const BoundaryNb& bnd_nb, const Boundary2D& b, Vec2 p) {
  const SwKernel K(c.support_2d);
  WaterSampleSums s{0.0f, {0.0f, 0.0f}};
  fluid_nb(p, [&](int j, Vec2, float r2) {
    const float w = K.W(sqrtf(r2)) * f.m[j] / f.rho[j];
    s.w += w;
    s.wu = s.wu + w * f.u[j];
  });
  WaterSample out;
  const float H = c.terrain.height(p);
  if (!(s.w > 0.0f)) {
    out.surface = H;
    out.depth = 0.0f;
    out.vx = out.vz = 0.0f;
    return out;
  }
  const float h = depth_from_density(c, density_2d(c, fluid_nb, f, bnd_nb, b, p, SerialSum{}));
  const Vec2 u = (1.0f / s.w) * s.wu;
  out.surface = H + h;
  out.depth = h;
  out.vx = u.x;
  out.vz = u.z;
  return out;
}

// A query point as Solver::sample_water answers it on every backend: outside the domain, not
// finite or without any fluid, dry at the terrain's height; else sample_water.
template <class FluidNb, class BoundaryNb>
SWSPH_HD WaterSample sample_water_at(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                                     const BoundaryNb& bnd_nb, const Boundary2D& b, Vec2 p) {
  const bool inside = p.x >= c.domain_min.x && p.x <= c.domain_max.x && p.z >= c.domain_min.z &&
                      p.z <= c.domain_max.z;  // false for NaN
  if (!inside || step_count(f) == 0) {
    WaterSample dry;
    const bool finite_p = fabsf(p.x) < 1e30f && fabsf(p.z) < 1e30f;  // false for NaN
    dry.surface = finite_p ? c.terrain.height(p) : 0.0f;
    dry.depth = dry.vx = dry.vz = 0.0f;
    return dry;
  }
  return sample_water(c, fluid_nb, f, bnd_nb, b, p);
}

// Node (i, k) of a height field of nx x nz nodes spanning the domain's xz extent (the last node
// exactly on the far wall).
SWSPH_HD Vec2 height_field_node(const SimConst& c, int nx, int nz, int i, int k) {
  const float dx = (c.domain_max.x - c.domain_min.x) / float(nx - 1);
  const float dz = (c.domain_max.z - c.domain_min.z) / float(nz - 1);
  return {i + 1 == nx ? c.domain_max.x : c.domain_min.x + float(i) * dx,
          k + 1 == nz ? c.domain_max.z : c.domain_min.z + float(k) * dz};
}

}  // namespace swsph
