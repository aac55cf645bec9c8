// The 2D SPH shallow-water layer (docs/paper.md §1), one function per particle and stage,
// shared by the CPU and CUDA backends. Kernel: the 2D Wendland C2 of support R (kernels.h); see
// docs/equations.md for why (the cubic spline clumps at the support radius the dry front needs).
#pragma once
#include "fields.h"
#include "kernels.h"
#include "reduce.h"
#include "sim_const.h"

namespace swsph {

// The kernel of the 2D layer, used for density, gradient and viscosity alike.
using SwKernel = WendlandKernel<2>;

// Neighbours of a point on a 2D grid: nb(p, f) calls f(j, x_p - x_j, r^2) for every particle j
// within the support radius (fluid or boundary particles, by the grid and positions given).
// The CPU backend also replays a list it recorded in the density pass (same neighbours, same
// order, so the same sums to the last bit); a CUDA group thread's visitor calls back only for
// its own ranks (reduce.h).
struct GridNeighbors2D {
  GridView2D grid;
  const Vec2* x;
  float R;
  template <class F>
  SWSPH_HD void operator()(Vec2 p, F&& f) const {
    for_each_neighbor(grid, x, p, R, f);
  }
};

// Boundary mass: Shepard average of the neighbouring fluid depth, h_b = sum V_j h_j W / sum V_j W
// with V_j = m_j / rho_j, then m_b = rho0 h_b A_b.
struct BoundaryMassSums {
  float num, den;
};
template <class FluidNb, class Sum>
SWSPH_HD float boundary_mass(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f, Vec2 xb,
                             const Sum& sum) {
  const SwKernel K(c.support_2d);
  auto acc = sum.start(BoundaryMassSums{0.0f, 0.0f});
  int k = 0;
  fluid_nb(xb, [&](int j, Vec2, float r2) {
    BoundaryMassSums& a = acc.at(k++);
    const float w = K.W(sqrtf(r2)) * f.m[j] / f.rho[j];
    a.num += w * f.h[j];
    a.den += w;
  });
  const BoundaryMassSums s = acc.total();
  return s.den > 0.0f ? c.params.rest_density * (s.num / s.den) * c.boundary_area : 0.0f;
}

// 2D density rho_i = sum_j m_j W2D(x_i - x_j) over fluid and boundary particles (docs/paper.md §1).
// Fluid and boundary neighbours are two sequences (ranks restart at 0 for the boundary).
template <class FluidNb, class BoundaryNb, class Sum>
SWSPH_HD float density_2d(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                          const BoundaryNb& bnd_nb, const Boundary2D& b, Vec2 xi,
                          const Sum& sum) {
  const SwKernel K(c.support_2d);
  auto acc = sum.start(0.0f);
  int k = 0;
  fluid_nb(xi, [&](int j, Vec2, float r2) { acc.at(k++) += f.m[j] * K.W(sqrtf(r2)); });
  k = 0;
  bnd_nb(xi, [&](int j, Vec2, float r2) { acc.at(k++) += b.m[j] * K.W(sqrtf(r2)); });
  return acc.total();
}

// Depth (eq. 3) and surface point y = h + H(x).
SWSPH_HD float depth_from_density(const SimConst& c, float rho) { return rho / c.params.rest_density; }
SWSPH_HD Vec3 surface_point(const SimConst& c, Vec2 x, float h) {
  return {x.x, h + c.terrain.height(x), x.z};
}

// What the density pass writes for particle i from its density rho: the last step's depth and
// surface point, then density, 1/density, depth and surface point. A particle of depth 0 has no
// last step (a landed 3D particle, coupling.h: land_2d; every other particle's depth holds at
// least its own mass): its last depth and surface are the new ones.
SWSPH_HD void store_density_2d(const SimConst& c, const Fluid2D& f, int i, float rho) {
  const float h = depth_from_density(c, rho);
  const Vec3 s = surface_point(c, f.x[i], h);
  const bool fresh = !(f.h[i] > 0.0f);
  f.h_prev[i] = fresh ? h : f.h[i];
  f.s_prev[i] = fresh ? s : f.s[i];
  f.rho[i] = rho;
  f.inv_rho[i] = 1.0f / rho;
  f.h[i] = h;
  f.s[i] = s;
}

// Acceleration, eq. 5 with rho0 in the denominator:
//   a_i = -(g/rho0) grad rho_i - g grad H(x_i) + nu lap u_i + a_ext,
//   grad rho_i = sum_j m_j grad W_ij (fluid and boundary particles). Multiplied by m_i this is
//   antisymmetric in i, j: it is the symmetric SPH pressure force of the equivalent 2D gas with
//   p = g rho^2 / (2 rho0), so the fluid-fluid part conserves momentum exactly.
//   lap u_i = sum_j 2 V_ij (u_i - u_j) (x_ij . grad W_ij) / r_ij^2 (Brookshaw),
//   V_ij = m_j (1/rho_i + 1/rho_j) / 2 (symmetric, so m_i V_ij = m_j V_ji: the viscous forces
//   are pairwise equal and opposite), over fluid neighbours (free slip along walls).
struct Accel2DSums {
  Vec2 grad_rho, lap_u;
};
template <class FluidNb, class BoundaryNb, class Sum>
SWSPH_HD Vec2 acceleration_2d(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                              const BoundaryNb& bnd_nb, const Boundary2D& b, int i,
                              const Sum& sum) {
  const Vec2 xi = f.x[i], ui = f.u[i];
  const float inv_rhoi = f.inv_rho[i];
  const SwKernel K(c.support_2d);
  auto acc = sum.start(Accel2DSums{{0.0f, 0.0f}, {0.0f, 0.0f}});
  int k = 0;
  fluid_nb(xi, [&](int j, Vec2 d, float r2) {
    Accel2DSums& a = acc.at(k++);
    const float gw = K.gradf(sqrtf(r2));
    a.grad_rho += (f.m[j] * gw) * d;
    // Brookshaw's (x_ij . grad W_ij) / r^2 is gw itself for grad W = gw x (bounded at r = 0 for
    // Wendland C2, so no regularisation is needed)
    const float vij = 0.5f * f.m[j] * (inv_rhoi + f.inv_rho[j]);
    a.lap_u += (2.0f * vij * gw) * (ui - f.u[j]);
  });
  k = 0;
  bnd_nb(xi, [&](int j, Vec2 d, float r2) {
    acc.at(k++).grad_rho += (b.m[j] * K.gradf(sqrtf(r2))) * d;
  });
  const Accel2DSums s = acc.total();
  const Vec2 gH = c.terrain.gradient(xi);
  return (-c.params.gravity / c.params.rest_density) * s.grad_rho - c.params.gravity * gH + c.params.viscosity_2d * s.lap_u + c.ext_accel;
}

// The gradient of the bodies' pressure head at particle i (bodies.h), in the difference form
// grad d_i = sum_j V_j (d_j - d_i) grad W_ij, V_j = m_j / rho_j, over fluid neighbours (zero for
// a uniform head, so the still water around a body feels nothing).
template <class FluidNb, class Sum>
SWSPH_HD Vec2 body_head_gradient(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                                 int i, const Sum& sum) {
  const SwKernel K(c.support_2d);
  const float di = f.body_head[i];
  auto acc = sum.start(Vec2{0.0f, 0.0f});
  int k = 0;
  fluid_nb(f.x[i], [&](int j, Vec2 d, float r2) {
    acc.at(k++) += (f.m[j] * f.inv_rho[j] * (f.body_head[j] - di) * K.gradf(sqrtf(r2))) * d;
  });
  return acc.total();
}

// The body stage's per-particle end (bodies.h): eq. 5 gains -g grad d; the bodies take the
// reaction, m g grad d.
SWSPH_HD void apply_body_head(const SimConst& c, const Fluid2D& f, int i, Vec2 grad) {
  f.a[i] -= c.params.gravity * grad;
  f.body_push[i] = (f.m[i] * c.params.gravity) * grad;
}

// Long-wave speed clamp |u| <= k sqrt(g h) (docs/paper.md §1; the original's 3.1.2).
SWSPH_HD Vec2 clamp_speed(const SimConst& c, Vec2 u, float h) {
  if (c.params.speed_limit_2d <= 0.0f) return u;
  const float umax = c.params.speed_limit_2d * sqrtf(c.params.gravity * fmaxf(h, 0.0f));
  const float s = length(u);
  return s > umax ? (umax / s) * u : u;
}

// Contact with walls and obstacles: a particle closer than r2D to a wall or inside an obstacle's
// footprint grown by r2D is put back on that border; its velocity becomes 0 ("stop", paper) or
// loses its component into the wall ("slip").
// Returns the body whose wall the particle touched (-1: none; bodies.h).
SWSPH_HD int wall_contact_2d(const SimConst& c, Vec2& x, Vec2& u) {
  const float r = c.radius_2d;
  const float lo_x = c.domain_min.x + r, hi_x = c.domain_max.x - r;
  const float lo_z = c.domain_min.z + r, hi_z = c.domain_max.z - r;
  bool hit = false;
  if (x.x < lo_x) { x.x = lo_x; hit = true; if (u.x < 0.0f) u.x = 0.0f; }
  if (x.x > hi_x) { x.x = hi_x; hit = true; if (u.x > 0.0f) u.x = 0.0f; }
  if (x.z < lo_z) { x.z = lo_z; hit = true; if (u.z < 0.0f) u.z = 0.0f; }
  if (x.z > hi_z) { x.z = hi_z; hit = true; if (u.z > 0.0f) u.z = 0.0f; }
  for (int k = 0; k < c.obstacles.count; ++k) {
    Vec2 o, n;
    if (c.obstacles.footprint_contact(k, x, r, &o, &n)) {
      x = o;
      hit = true;
      const float un = dot(u, n);
      if (un < 0.0f) u -= un * n;
    }
  }
  if (hit && !walls_slip(c)) u = {0.0f, 0.0f};
  // bodies that reach the ground: moving walls (bodies.h)
  if (c.bodies && c.bodies->count > 0)
    return body_contact_2d(*c.bodies, r, c.terrain.height(x), walls_slip(c), x, u);
  return -1;
}

// Symplectic Euler: u += dt a, clamp, x += dt u, then the contact rule. Returns the body whose
// wall the particle touched (-1: none), with the velocity change its wall made in *du.
SWSPH_HD int integrate_2d(const SimConst& c, Vec2& x, Vec2& u, Vec2 a, float h, Vec2* du) {
  u = clamp_speed(c, u + c.params.dt * a, h);
  x = x + c.params.dt * u;
  const Vec2 u0 = u;
  const int body = wall_contact_2d(c, x, u);
  if (body >= 0) *du = u - u0;  // (with a fixed wall's share where both touched: rare)
  return body;
}

}  // namespace swsph
