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
// nb.within(p, Rs, hit, f) calls f(j, d, r2) only for the particles within Rs of p that pass
// hit(j, r2), ranked among those (the variable smoothing length's pairs: hit tests the pair's own
// radius, Rs bounds every pair's radius). R then plays no part.
struct GridNeighbors2D {
  GridView2D grid;
  const Vec2* x;
  float R;
  template <class F>
  SWSPH_HD void operator()(Vec2 p, F&& f) const {
    for_each_neighbor(grid, x, p, R, f);
  }
  template <class Hit, class F>
  SWSPH_HD void within(Vec2 p, float Rs, Hit&& hit, F&& f) const {
    for_each_neighbor(grid, x, p, Rs, hit, f);
  }
  // nb.within(p, Rs, hit, f, own): the same, for pairs within max(own, R_j) (hit's test). A
  // visitor may skip the cells farther from p than max(own, the bucket's reach) where the grid
  // holds them (the GPU's); this one walks every cell within Rs.
  template <class Hit, class F>
  SWSPH_HD void within(Vec2 p, float Rs, Hit&& hit, F&& f, float) const {
    for_each_neighbor(grid, x, p, Rs, hit, f);
  }
};
// The largest support among the particles sorted into bucket c (0 for none): the bucket's reach
// for the force pass's walk (GridView2D::reach).
SWSPH_HD float bucket_reach(const GridView2D& g, const float* support, int c) {
  float r = 0.0f;
  for (int j = g.cell_start[c]; j < g.cell_end[c]; ++j) r = fmaxf(r, support[j]);
  return r;
}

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

// ---- variable smoothing length (docs/equations.md, "Variable smoothing length") ----
// The support a particle of mass m has at 2D density rho: R = R0 sqrt(A / A0), A = m / rho the
// area it stands for, A0 the lattice's (Rodriguez-Paz & Bonet 2005; Vacondio et al. 2012), within
// [support_min_2d, support_max_2d]; R0 before any density.
SWSPH_HD float support_of(const SimConst& c, float m, float rho) {
  if (!(rho > 0.0f)) return c.support_2d;
  const float R = sqrtf(c.support_area_2d * m / rho);
  return fminf(fmaxf(R, c.support_min_2d), c.support_max_2d);  // (NaN: the lower bound)
}

// Boundary mass with the variable support: each fluid particle spreads its depth over its own
// support, h_b = sum V_j h_j W(r, R_j) / sum V_j W(r, R_j) over fluid j with r < R_j (Rs: a bound
// of the R_j), then m_b = rho0 h_b A_b. R_j is the boundary pass's guess (f.support).
template <class FluidNb, class Sum>
SWSPH_HD float boundary_mass_variable(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                                      Vec2 xb, float Rs, const Sum& sum) {
  auto acc = sum.start(BoundaryMassSums{0.0f, 0.0f});
  int k = 0;
  fluid_nb.within(
      xb, Rs, [&](int j, float r2) { return r2 < f.support[j] * f.support[j]; },
      [&](int j, Vec2, float r2) {
        BoundaryMassSums& a = acc.at(k++);
        const float w = wendland_W<2>(sqrtf(r2), f.support[j]) * f.m[j] / f.rho[j];
        a.num += w * f.h[j];
        a.den += w;
      });
  const BoundaryMassSums s = acc.total();
  return s.den > 0.0f ? c.params.rest_density * (s.num / s.den) * c.boundary_area : 0.0f;
}

// The density and support of particle i, solved together: rho_i(R) = sum_j m_j W(r_ij, R) over
// fluid and boundary particles within R, and R = sqrt(support_area_2d m_i / rho), by Newton steps
// on F(R) = rho_i(R) - support_area_2d m_i / R^2 from the guess f.support[i] (the last density's
// support). kSupportNewtonSteps steps, then the density at the last R: that density and R are
// what the particle has (so rho_i is exactly the kernel sum at R_i). A step that would move R by
// at most kSupportTolerance R is not taken: the guess and its sums stand. The grad-h factor
// Omega_i = 1 - (dR/drho) sum_j m_j dW/dR = 1 + R sum_j m_j dW/dR / (2 rho) (dR/drho = -R/(2 rho)
// in 2D), 1 where R sits on a bound (R no longer follows rho), and at least kGradhMin.
constexpr int kSupportNewtonSteps = 1;
constexpr float kSupportTolerance = 1e-3f;
constexpr float kGradhMin = 0.25f;
struct alignas(8) DensitySupportSums {  // (aligned: a partial loads and stores as one)
  float rho, drho;
};
struct DensitySupport {
  float rho, R, omega;
};
template <class FluidNb, class BoundaryNb, class Sum>
SWSPH_HD DensitySupport density_support_2d(const SimConst& c, const FluidNb& fluid_nb,
                                           const Fluid2D& f, const BoundaryNb& bnd_nb,
                                           const Boundary2D& b, int i, const Sum& sum) {
  const Vec2 xi = f.x[i];
  const float area_m = c.support_area_2d * f.m[i];
  float R = f.support[i];
  DensitySupportSums s{0.0f, 0.0f};
  for (int step = 0;; ++step) {
    const SwKernel K(R);
    auto acc = sum.start(DensitySupportSums{0.0f, 0.0f});
    int k = 0;
    fluid_nb.within(xi, R, AnyPair{}, [&](int j, Vec2, float r2) {
      DensitySupportSums& a = acc.at(k++);
      const auto w = K.W_and_dW_dR(sqrtf(r2));
      a.rho += f.m[j] * w.W;
      a.drho += f.m[j] * w.dW_dR;
    });
    k = 0;
    bnd_nb.within(xi, R, AnyPair{}, [&](int j, Vec2, float r2) {
      DensitySupportSums& a = acc.at(k++);
      const auto w = K.W_and_dW_dR(sqrtf(r2));
      a.rho += b.m[j] * w.W;
      a.drho += b.m[j] * w.dW_dR;
    });
    s = acc.total();
    if (step == kSupportNewtonSteps) break;
    const float rho_R = area_m / (R * R);  // the density R stands for
    const float F = s.rho - rho_R, dF = s.drho + 2.0f * rho_R / R;
    // Newton where F is increasing, else the fixed-point step R = sqrt(area m / rho); at most a
    // factor 2 either way, within the bounds
    float Rn = dF > 0.0f ? R - F / dF : sqrtf(area_m / fmaxf(s.rho, 1e-30f));
    Rn = fminf(fmaxf(Rn, 0.5f * R), 2.0f * R);
    Rn = fminf(fmaxf(Rn, c.support_min_2d), c.support_max_2d);
    // converged: the guess stands (and the sums are its own), no second walk
    if (fabsf(Rn - R) <= kSupportTolerance * R) break;
    R = Rn;
  }
  const bool bound = R <= c.support_min_2d || R >= c.support_max_2d;
  const float omega = bound || !(s.rho > 0.0f) ? 1.0f : 1.0f + R * s.drho / (2.0f * s.rho);
  return {s.rho, R, fmaxf(omega, kGradhMin)};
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
// The long-wave speed sqrt(g h) of depth h (0 where h <= 0): the shock term's signal speed and
// the speed clamp's bound.
SWSPH_HD float wave_speed(const SimConst& c, float h) {
  return sqrtf(c.params.gravity * fmaxf(h, 0.0f));
}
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
  f.wave_speed[i] = wave_speed(c, h);
  f.s[i] = s;
}
// The same with the variable support: also R_i, 1 / R_i and grad_norm(R_i) / Omega_i (fields.h).
SWSPH_HD void store_density_support_2d(const SimConst& c, const Fluid2D& f, int i,
                                       const DensitySupport& d) {
  store_density_2d(c, f, i, d.rho);
  const SwKernel K(d.R);
  f.support[i] = d.R;
  f.inv_support[i] = K.inv_R;
  f.grad_scale[i] = K.grad_norm / d.omega;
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

// The acceleration with the variable support (or the shock term), the grad-h form of eq. 5
// (Price 2012; Vacondio et al. 2012), for the equivalent 2D gas p = g rho^2 / (2 rho0):
//   a_i = -(g / (2 rho0)) sum_j m_j (grad W(r_ij, R_i) / Omega_i + grad W(r_ij, R_j) / Omega_j)
//         - (g / rho0) sum_b m_b grad W(r_ib, R_i) / Omega_i         (boundary particles)
//         - sum_j m_j Pi_ij gbar_ij x_ij + nu sum_j 2 V_ij gbar_ij (u_i - u_j)
//         - g grad H(x_i) + a_ext,
// over fluid j with r_ij < max(R_i, R_j) (Rs bounds every R_j), gbar_ij x_ij the mean of the two
// grad W / Omega. Shock capturing (Monaghan 1997, signal-speed form): between approaching
// particles (w_ij = u_ij . x_ij / r_ij < 0)
//   Pi_ij = -alpha v_sig w_ij / (rho_i + rho_j),  v_sig = sqrt(g h_i) + sqrt(g h_j),
// alpha = shock_alpha_2d, i.e. alpha v_sig |w| / (2 rho_bar); 0 apart. Every fluid pair term is
// antisymmetric in i, j (m_i times it), so momentum is conserved. With the fixed support R_i = R_j
// = R0 and Omega = 1: acceleration_2d plus the shock term.
template <class FluidNb, class BoundaryNb, class Sum>
SWSPH_HD Vec2 acceleration_2d_gradh(const SimConst& c, const FluidNb& fluid_nb, const Fluid2D& f,
                                    const BoundaryNb& bnd_nb, const Boundary2D& b, int i, float Rs,
                                    const Sum& sum) {
  const bool var = variable_smoothing(c);
  const Vec2 xi = f.x[i], ui = f.u[i];
  const float Ri = var ? f.support[i] : c.support_2d;
  const float inv_rhoi = f.inv_rho[i], rhoi = f.rho[i];
  const float g = c.params.gravity, kp = -0.5f * g / c.params.rest_density;
  const float alpha = c.params.shock_alpha_2d, nu = c.params.viscosity_2d;
  const float ci = f.wave_speed[i];
  // no shock term under a floating body (bodies.h: under_floating_body)
  const bool any_bodies = c.bodies && c.bodies->count > 0;
  auto lidded = [&](Vec2 x) {
    return any_bodies && under_floating_body(*c.bodies, c.radius_2d, c.terrain.height(x), x);
  };
  const bool lid_i = lidded(xi);
  const SwKernel Ki(Ri);
  // grad W(r, R_i) / Omega_i: Ki's factor over Omega_i = grad_norm(R_i) / grad_scale_i
  const float inv_Oi = var ? f.grad_scale[i] / Ki.grad_norm : 1.0f;
  auto grad_i = [&](float r) { return Ki.gradf(r) * inv_Oi; };
  auto acc = sum.start(Vec2{0.0f, 0.0f});
  int k = 0;
  fluid_nb.within(
      xi, Rs,
      [&](int j, float r2) {
        const float Rj = var ? f.support[j] : Ri;
        return r2 < Ri * Ri || r2 < Rj * Rj;
      },
      [&](int j, Vec2 d, float r2) {
        Vec2& a = acc.at(k++);
        const float r = sqrtf(r2);
        const float gi = grad_i(r);
        const float gj = var ? wendland_gradf_scaled(r, f.inv_support[j], f.grad_scale[j]) : gi;
        const float gbar = 0.5f * (gi + gj);
        const float mj = f.m[j];
        float coef = kp * mj * (gi + gj);
        const Vec2 du = ui - f.u[j];
        const float w = dot(du, d);
        if (alpha > 0.0f && w < 0.0f && r > 0.0f && !lid_i && !lidded(f.x[j])) {
          // - m_j Pi_ij gbar with Pi_ij = -alpha v_sig (w / r) / (rho_i + rho_j), one division
          const float vsig = ci + f.wave_speed[j];
          coef += (mj * alpha * vsig * w * gbar) / (r * (rhoi + f.rho[j]));
        }
        const float vij = 0.5f * mj * (inv_rhoi + f.inv_rho[j]);
        a += coef * d + (nu * 2.0f * vij * gbar) * du;
      },
      Ri);
  k = 0;
  bnd_nb.within(xi, Ri, AnyPair{}, [&](int j, Vec2 d, float r2) {
    acc.at(k++) += (2.0f * kp * b.m[j] * grad_i(sqrtf(r2))) * d;
  });
  const Vec2 gH = c.terrain.gradient(xi);
  return acc.total() - g * gH + c.ext_accel;
}

// The gradient of the bodies' pressure head at particle i (bodies.h), in the difference form
// grad d_i = sum_j V_j (d_j - d_i) grad W_ij, V_j = m_j / rho_j, over fluid neighbours (zero for
// a uniform head, so the still water around a body feels nothing); and, over the same
// neighbours, the Shepard mean of the total head T = S + d that the body's buoyancy takes,
// T_i = sum_j V_j T_j W_ij / sum_j V_j W_ij (docs/equations.md, "Bodies").
// With the variable support, over the neighbours within the particle's own R_i.
struct BodyHeadSums {
  Vec2 grad;
  float head_num, head_den;
};
struct BodyHeadField {
  Vec2 grad;
  float total_head;
};
template <class FluidNb, class Sum>
SWSPH_HD BodyHeadField body_head_gradient(const SimConst& c, const FluidNb& fluid_nb,
                                          const Fluid2D& f, int i, const Sum& sum) {
  const bool var = variable_smoothing(c);
  const float R = var ? f.support[i] : c.support_2d;
  const SwKernel K(R);
  const float di = f.body_head[i];
  auto acc = sum.start(BodyHeadSums{{0.0f, 0.0f}, 0.0f, 0.0f});
  int k = 0;
  auto term = [&](int j, Vec2 d, float r2) {
    BodyHeadSums& a = acc.at(k++);
    const float r = sqrtf(r2), Vj = f.m[j] * f.inv_rho[j];
    a.grad += (Vj * (f.body_head[j] - di) * K.gradf(r)) * d;
    const float w = Vj * K.W(r);
    a.head_num += w * (f.s[j].y + f.body_head[j]);
    a.head_den += w;
  };
  if (var)
    fluid_nb.within(f.x[i], R, [&](int, float r2) { return r2 < R * R; }, term);
  else
    fluid_nb(f.x[i], term);
  const BodyHeadSums s = acc.total();
  const float T = s.head_den > 0.0f ? s.head_num / s.head_den : f.s[i].y + di;
  return {s.grad, T};
}

// The body stage's per-particle end (bodies.h): eq. 5 gains -g grad d; the bodies take the
// reaction, m g grad d, and the buoyancy of the total head.
SWSPH_HD void apply_body_head(const SimConst& c, const Fluid2D& f, int i, const BodyHeadField& h) {
  f.a[i] -= c.params.gravity * h.grad;
  f.body_push[i] = (f.m[i] * c.params.gravity) * h.grad;
  f.body_total_head[i] = h.total_head;
}

// Long-wave speed clamp |u| <= k sqrt(g h) (docs/paper.md §1; the original's 3.1.2).
SWSPH_HD Vec2 clamp_speed(const SimConst& c, Vec2 u, float h) {
  if (c.params.speed_limit_2d <= 0.0f) return u;
  const float umax = c.params.speed_limit_2d * wave_speed(c, h);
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
