// Position Based Fluids (docs/paper.md §2; Macklin & Mueller 2013, "Position Based Fluids", ACM TOG 32(4)),
// the per-particle math of every PBF stage, written once for both backends. docs/pbf.md gives
// the discrete equations, the constants and the collision rules.
//
// Notation: p the predicted positions, m = mass_3d, rho0 = pbf_rho0 (poly6 density of the rest
// lattice, so that the rest lattice has C = 0 exactly), V = m / rho0 the rest volume of a
// particle, R the support radius, W the poly6 kernel, grad W the spiky gradient (Macklin's
// choice, section 3).
//
// Every function is a gather: particle i computes its own result from its neighbours' current
// values, so results depend neither on thread count nor on order (CPU and GPU agree). The
// neighbour set is passed as a visitor `nb(i, f)` that calls f(j) for candidate neighbours j != i;
// every function tests |p_i - p_j| < R itself. Two visitors are given: PbfNeighborList (lists
// built once per step from the predicted positions, Macklin's Algorithm 1 lines 5-7; the CPU
// backend's choice) and PbfGridNeighbors (a walk over the sorted cell grid).
#pragma once
#include "grid.h"
#include "kernels.h"
#include "fields.h"
#include "reduce.h"
#include "sim_const.h"

namespace swsph {

// ---- neighbour visitors ----

// Neighbours of i are index[start[i] .. start[i + 1]) (compressed rows); self excluded.
struct PbfNeighborList {
  const int* start;
  const int* index;
  template <class F>
  SWSPH_HD void operator()(int i, F&& f) const {
    const int e = start[i + 1];
    for (int k = start[i]; k < e; ++k) f(index[k]);
  }
};

// Every particle of the 27 cells around pos[i] (self excluded).
struct PbfGridNeighbors {
  GridView3D grid;
  const Vec3* pos;
  float R;
  template <class F>
  SWSPH_HD void operator()(int i, F&& f) const {
    for_each_neighbor(grid, pos, pos[i], R, [&](int j, Vec3, float) {
      if (j != i) f(j);
    });
  }
};

// ---- constants ----

// Per-call kernel constants (avoids recomputing the normalisations per pair). The density is
// always poly6; the gradient in the constraint is Macklin & Mueller's spiky gradient (the
// default, pbf_gradient = "spiky") or the poly6 gradient, the exact gradient of the density
// (pbf_gradient = "poly6"; docs/pbf.md says why it is not the default).
struct PbfKernel {
  float R, R2, poly6_norm, grad_norm;
  int spiky;
  SWSPH_HD PbfKernel(float support, int spiky_gradient)
      : R(support), R2(support * support), poly6_norm(Poly6<3>::norm(support)),
        grad_norm(spiky_gradient ? 3.0f * Spiky<3>::norm(support)
                                 : 6.0f * Poly6<3>::norm(support)),
        spiky(spiky_gradient) {}
  SWSPH_HD explicit PbfKernel(const SimConst& c) : PbfKernel(c.support_3d, pbf_spiky_gradient(c) ? 1 : 0) {}
  SWSPH_HD float W(float r2) const {
    const float d = R2 - r2;
    return poly6_norm * d * d * d;  // caller guarantees r2 < R2
  }
  // gradient factor g with grad W = g * (p_i - p_j); caller guarantees 0 < r2 < R2
  //   poly6: -6 C6 (R^2 - r^2)^2          spiky: -3 C_s (R - r)^2 / r
  SWSPH_HD float gradf(float r2) const {
    if (!spiky) {
      const float e = R2 - r2;
      return -grad_norm * e * e;
    }
    const float r = sqrtf(r2), d = R - r;
    return -grad_norm * d * d / r;
  }
};

// Sum over the rest lattice (spacing s, support R, V = 1 / sum_j W) of |grad_{p_j} C_i|^2 =
// sum_j |V grad W_ij|^2 (the self gradient sum_j V grad W_ij vanishes by symmetry). This is the
// lambda denominator of a particle at rest; setup scales the relaxation eps and the s_corr
// strength by it so that both are resolution independent (docs/pbf.md).
inline float pbf_lattice_grad2(float s, float R, int spiky_gradient) {
  const int k = int(R / s) + 1;
  const PbfKernel K(R, spiky_gradient);
  double wsum = 0.0, g2 = 0.0;
  for (int a = -k; a <= k; ++a)
    for (int b = -k; b <= k; ++b)
      for (int e = -k; e <= k; ++e) {
        const float r2 = s * s * float(a * a + b * b + e * e);
        if (r2 >= K.R2) continue;
        wsum += K.W(r2);
        if (r2 > 0.0f) {
          const double g = double(K.gradf(r2)) * sqrtf(r2);  // |grad W|
          g2 += g * g;
        }
      }
  return float(g2 / (wsum * wsum));
}

// The walk behind every backend's neighbour list of the PBF passes: f(j, rank) for the
// particles j != i within R of p[i], in grid.h's cell order (ranks 0, 1, ...). Returns their count.
template <class F>
SWSPH_HD int pbf_list_walk(const GridView3D& grid, const Vec3* p, int i, float R, F&& f) {
  int n = 0;
  for_each_neighbor(grid, p, p[i], R, [&](int j, Vec3, float) {
    if (j != i) f(j, n++);
  });
  return n;
}

// Calls f(k, j, d, r2, g) for the neighbours j with 0 < r2 = |d|^2 < R^2, d = p_i - p_j, k the
// rank of j in the visitor's sequence (reduce.h), and g the gradient factor: read from `gfac`
// when given (one entry per visited neighbour, as the density and vorticity passes write them),
// else computed.
template <class Nb, class F>
SWSPH_HD void pbf_pairs(const PbfKernel& K, const Vec3* p, int i, const Nb& nb, const float* gfac,
                        F&& f) {
  const Vec3 pi = p[i];
  int k = 0;
  nb(i, [&](int j) {
    const int rank = k++;
    const Vec3 d = pi - p[j];
    const float r2 = length2(d);
    if (r2 >= K.R2 || r2 <= 0.0f) return;
    f(rank, j, d, r2, gfac ? gfac[rank] : K.gradf(r2));
  });
}

// The writing side: calls f(k, j, d, r2, g) for the neighbours with r2 < R^2 (g = 0 at r2 = 0)
// and, when `gfac` is given, records g for every visited neighbour (0 beyond R).
template <class Nb, class F>
SWSPH_HD void pbf_pairs_record(const PbfKernel& K, const Vec3* p, int i, const Nb& nb,
                               float* gfac, F&& f) {
  const Vec3 pi = p[i];
  int k = 0;
  nb(i, [&](int j) {
    const int rank = k++;
    const Vec3 d = pi - p[j];
    const float r2 = length2(d);
    float g = 0.0f;
    if (r2 < K.R2) {
      if (r2 > 0.0f) g = K.gradf(r2);
      f(rank, j, d, r2, g);
    }
    if (gfac) gfac[rank] = g;
  });
}

// ---- predict (Algorithm 1 lines 2-4) ----

// v += dt (gravity + external acceleration); the predicted position p = x + dt v.
SWSPH_HD Vec3 pbf_external_accel(const SimConst& c) { return {c.ext_accel.x, -c.params.gravity, c.ext_accel.z}; }

// ---- collisions (Algorithm 1 line 13) ----

// Projects p out of the solids: the domain box (particle centres keep r3d from every wall), the
// obstacles (vertical prisms from the ground to `top`, grown by r3d) and the terrain
// (y >= H(x, z) + r3d, pushed along the terrain normal). `x` is the position at the start of the
// step: a particle that was above an obstacle's top lands on it, else it is pushed out of the
// nearer side or top. If `contact` is given, the outward normals of the constraints that are
// active at the result (within `tol` of their limit) are added to it (for restitution).
// body_hit(k, dp, q) is called for each push of a body k (bodies.h, body_collide_3d).
struct NoBodyHits {
  SWSPH_HD void operator()(int, Vec3, Vec3) const {}
};
template <class BodyHit = NoBodyHits>
SWSPH_HD Vec3 pbf_collide(const SimConst& c, Vec3 p, Vec3 x, Vec3* contact = nullptr,
                          float tol = 0.0f, const BodyHit& body_hit = BodyHit{}) {
  const float r = c.radius_3d;
  const Vec3 lo{c.domain_min.x + r, c.domain_min.y + r, c.domain_min.z + r};
  const Vec3 hi{c.domain_max.x - r, c.domain_max.y - r, c.domain_max.z - r};
  Vec3 n_acc{0.0f, 0.0f, 0.0f};
  // Two rounds: an obstacle's push can move a particle onto a wall or the terrain and back.
  for (int round = 0; round < 2; ++round) {
    p.x = clampf(p.x, lo.x, hi.x);
    p.z = clampf(p.z, lo.z, hi.z);
    for (int k = 0; k < c.obstacles.count; ++k) {
      const float top = c.obstacles.top[k] + r;
      if (p.y >= top) continue;
      Vec2 out, n2;
      if (!c.obstacles.footprint_contact(k, Vec2{p.x, p.z}, r, &out, &n2)) continue;
      const float side_pen = length(Vec2{out.x - p.x, out.z - p.z});
      const float top_pen = top - p.y;
      if (x.y >= top || top_pen <= side_pen) {
        p.y = top;
      } else {
        p.x = out.x;
        p.z = out.z;
      }
    }
    if (c.bodies && c.bodies->count > 0) p = body_collide_3d(*c.bodies, r, p, body_hit);
    const Vec2 q{p.x, p.z};
    const float H = c.terrain.height(q);
    if (p.y < H + 4.0f * r) {  // near the ground only (slopes up to ~3.9); skips the gradient
      const Vec2 gH = c.terrain.gradient(q);
      const float inv = 1.0f / sqrtf(1.0f + gH.x * gH.x + gH.z * gH.z);
      const float dist = (p.y - H) * inv;  // first-order distance to the surface
      if (dist < r) {
        const Vec3 n{-gH.x * inv, inv, -gH.z * inv};
        p += (r - dist) * n;
        // curvature: make sure of the vertical clearance at the new footprint
        const float H2 = c.terrain.height(Vec2{p.x, p.z});
        if (p.y < H2 + r * inv) p.y = H2 + r * inv;
      }
    }
  }
  p.x = clampf(p.x, lo.x, hi.x);
  p.z = clampf(p.z, lo.z, hi.z);
  p.y = clampf(p.y, lo.y, hi.y);
  if (contact) {
    if (p.x <= lo.x + tol) n_acc.x += 1.0f;
    if (p.x >= hi.x - tol) n_acc.x -= 1.0f;
    if (p.y <= lo.y + tol) n_acc.y += 1.0f;
    if (p.y >= hi.y - tol) n_acc.y -= 1.0f;
    if (p.z <= lo.z + tol) n_acc.z += 1.0f;
    if (p.z >= hi.z - tol) n_acc.z -= 1.0f;
    const Vec2 q{p.x, p.z};
    const Vec2 gH = c.terrain.gradient(q);
    const float inv = 1.0f / sqrtf(1.0f + gH.x * gH.x + gH.z * gH.z);
    if ((p.y - c.terrain.height(q)) * inv <= r + tol) n_acc += Vec3{-gH.x * inv, inv, -gH.z * inv};
    for (int k = 0; k < c.obstacles.count; ++k) {
      Vec2 out, n2;
      if (!c.obstacles.footprint_contact(k, q, r + tol, &out, &n2)) continue;
      if (p.y <= c.obstacles.top[k] + r + tol && p.y >= c.obstacles.top[k] + r - tol)
        n_acc.y += 1.0f;
      else if (p.y < c.obstacles.top[k] + r)
        n_acc += Vec3{n2.x, 0.0f, n2.z};
    }
    *contact += n_acc;
  }
  return p;
}

// ---- solid boundaries in the density (docs/pbf.md, "Boundary density") ----
//
// Without a solid's share of the density, a particle next to a wall misses a third of its
// neighbours and the fluid collapses onto the walls. A solid is taken as rest-lattice fluid that
// moves with the particle: layers at d + s/2, d + 3s/2, ... beyond a plane at distance d,
// integrated in closed form along the plane (s^-2 particles per unit area):
//   half-space  rho_H(d) = m/s^2 sum_k pi C (R^2 - z_k^2)^4 / 4,            z_k = d + (k + 1/2) s
// (int poly6 dA over a plane at distance z). Where two perpendicular solids meet (wall and wall,
// wall and ground, obstacle and ground) their quarter-space overlap would count twice; it is
// removed with the quarter-space sum, lattice rows integrated along the edge:
//   quarter     rho_Q(d1, d2) = m/s sum_k,l (32/35) C (R^2 - x_k^2 - z_l^2)^(7/2)
// (int poly6 dy along a line). Triple corners are left out (a corner particle is a little under
// dense: the unilateral constraint ignores that).

// rho_H(d) and d rho_H / d d.
struct PbfWallDensity {
  float rho, drho_dd;
};
SWSPH_HD PbfWallDensity pbf_wall_density(const SimConst& c, float d) {
  const float R = c.support_3d, R2 = R * R, s = c.params.spacing_3d;
  const float k = c.mass_3d * kPi * Poly6<3>::norm(R) / (4.0f * s * s);
  PbfWallDensity out{0.0f, 0.0f};
  for (float z = d + 0.5f * s; z < R; z += s) {
    const float e = R2 - z * z, e3 = e * e * e;
    out.rho += k * e3 * e;
    out.drho_dd -= 8.0f * k * z * e3;
  }
  return out;
}

// rho_Q(d1, d2) and its partial derivatives.
struct PbfEdgeDensity {
  float rho, d1, d2;
};
SWSPH_HD PbfEdgeDensity pbf_edge_density(const SimConst& c, float d1, float d2) {
  const float R = c.support_3d, R2 = R * R, s = c.params.spacing_3d;
  const float k = c.mass_3d * (32.0f / 35.0f) * Poly6<3>::norm(R) / s;
  PbfEdgeDensity out{0.0f, 0.0f, 0.0f};
  for (float x = d1 + 0.5f * s; x < R; x += s)
    for (float z = d2 + 0.5f * s; x * x + z * z < R2; z += s) {
      const float e = R2 - x * x - z * z, e5 = e * e * sqrtf(e);  // e^(5/2)
      out.rho += k * e5 * e;
      out.d1 -= 7.0f * k * x * e5;
      out.d2 -= 7.0f * k * z * e5;
    }
  return out;
}

// Nearest point of obstacle k (a vertical prism from -inf up to top) to p: distance and outward
// unit normal; false when p is farther than `range` (or inside: the collisions handle that).
SWSPH_HD bool pbf_obstacle_distance(const ObstacleSet& o, int k, Vec3 p, float range, float* dist,
                                    Vec3* normal) {
  Vec2 q{p.x, p.z};  // nearest point of the footprint
  if (o.type[k] == ObstacleSet::Cylinder) {
    const Vec2 d = q - o.a[k];
    const float l = length(d), rad = o.b[k].x;
    if (l > rad) q = o.a[k] + (rad / l) * d;
  } else {
    q.x = clampf(q.x, o.a[k].x, o.b[k].x);
    q.z = clampf(q.z, o.a[k].z, o.b[k].z);
  }
  const Vec3 n{p.x - q.x, p.y > o.top[k] ? p.y - o.top[k] : 0.0f, p.z - q.z};
  const float l2 = length2(n);
  if (l2 >= range * range || l2 <= 0.0f) return false;
  const float l = sqrtf(l2);
  *dist = l;
  *normal = (1.0f / l) * n;
  return true;
}

struct PbfBoundary {
  float rho;  // density contributed by the solids
  Vec3 grad;  // grad_{p_i} of rho / rho0 (1/m)
};
// The solids within the support radius: the domain walls, the ground (the nearer of the domain
// floor and the terrain, never both: a flat terrain on the floor is one solid) and the
// obstacles. Of two solids facing the same way only the nearer counts; perpendicular pairs
// subtract their overlap; opposite ones do not overlap.
SWSPH_HD PbfBoundary pbf_boundary(const SimConst& c, Vec3 p) {
  constexpr int kMax = 8;
  const float R = c.support_3d;
  float d[kMax];
  Vec3 n[kMax];
  int m = 0;
  auto add = [&](float dist, Vec3 normal) {  // normal: from the solid into the fluid
    if (dist >= R || m == kMax) return;
    d[m] = dist > 0.0f ? dist : 0.0f;
    n[m] = normal;
    ++m;
  };
  add(p.x - c.domain_min.x, {1.0f, 0.0f, 0.0f});
  add(c.domain_max.x - p.x, {-1.0f, 0.0f, 0.0f});
  add(p.z - c.domain_min.z, {0.0f, 0.0f, 1.0f});
  add(c.domain_max.z - p.z, {0.0f, 0.0f, -1.0f});
  add(c.domain_max.y - p.y, {0.0f, -1.0f, 0.0f});
  float dg = p.y - c.domain_min.y;
  Vec3 ng{0.0f, 1.0f, 0.0f};
  const Vec2 q{p.x, p.z};
  const float H = c.terrain.height(q);
  if (p.y - H < R * 4.0f && H > c.domain_min.y) {
    const Vec2 gH = c.terrain.gradient(q);
    const float inv = 1.0f / sqrtf(1.0f + gH.x * gH.x + gH.z * gH.z);
    const float dn = (p.y - H) * inv;
    if (dn < dg) {
      dg = dn;
      ng = {-gH.x * inv, inv, -gH.z * inv};
    }
  }
  add(dg, ng);
  for (int k = 0; k < c.obstacles.count; ++k) {
    float dist;
    Vec3 normal;
    if (pbf_obstacle_distance(c.obstacles, k, p, R, &dist, &normal)) add(dist, normal);
  }
  // same-facing pairs: keep the nearer
  bool on[kMax];
  for (int a = 0; a < m; ++a) on[a] = true;
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b)
      if (on[a] && on[b] && dot(n[a], n[b]) > 0.5f) on[d[a] <= d[b] ? b : a] = false;
  PbfBoundary out{0.0f, {0.0f, 0.0f, 0.0f}};
  for (int a = 0; a < m; ++a) {
    if (!on[a]) continue;
    const PbfWallDensity w = pbf_wall_density(c, d[a]);
    out.rho += w.rho;
    out.grad += w.drho_dd * n[a];
    for (int b = a + 1; b < m; ++b) {
      if (!on[b] || dot(n[a], n[b]) < -0.5f) continue;
      const PbfEdgeDensity e = pbf_edge_density(c, d[a], d[b]);
      out.rho -= e.rho;
      out.grad -= e.d1 * n[a] + e.d2 * n[b];
    }
  }
  out.grad = (1.0f / c.pbf_rho0) * out.grad;
  return out;
}

// ---- density constraint (M&M eq. 1, 2, 8, 9, 11) ----

// C_i = max(rho_i / rho0 - 1, 0): compression only (unilateral), so particles at the free
// surface, which lack neighbours, are not pulled together (no clustering; docs/pbf.md).
SWSPH_HD float pbf_constraint(float rho, float rho0) {
  const float C = rho / rho0 - 1.0f;
  return C > 0.0f ? C : 0.0f;
}

// lambda_i = -C_i / (sum_k |grad_{p_k} C_i|^2 + eps)  (M&M eq. 11), with
//   grad_{p_i} C_i = V sum_j grad W_ij,  grad_{p_j} C_i = -V grad W_ij  (M&M eq. 8).
SWSPH_HD float pbf_lambda(float C, Vec3 grad_i, float sum_grad_j2, float eps) {
  // an isolated particle with eps = 0 has no gradient to move along: no correction
  const float d = length2(grad_i) + sum_grad_j2 + eps;
  return d > 0.0f ? -C / d : 0.0f;
}

struct PbfDensityLambda {
  float rho;     // rho_i = m sum_j W(p_i - p_j), self included (M&M eq. 2), plus the solids' part
  float lambda;  // M&M eq. 11
  Vec3 bgrad;    // the solids' part of grad_{p_i} C_i (pbf_boundary), for pbf_correction
};

// Neighbour sums of pbf_density_lambda.
struct PbfDensitySums {
  float wsum;  // sum_j W(p_i - p_j), self excluded
  Vec3 gi;     // V sum_j grad W_ij
  float g2;    // sum_j |V grad W_ij|^2
};

// If `gfac` is given, the gradient factor of every visited neighbour (0 beyond R) is written
// to it in visiting order, for pbf_correction to reuse (positions do not change in between).
// `sum`: the summing policy (reduce.h), as in every function below.
template <class Nb, class Sum>
SWSPH_HD PbfDensityLambda pbf_density_lambda(const SimConst& c, const Vec3* p, int i,
                                             const Nb& nb, float* gfac,
                                             const Sum& sum) {
  const PbfKernel K(c);
  const float V = c.mass_3d / c.pbf_rho0;
  const Vec3 pi = p[i];
  auto acc = sum.start(PbfDensitySums{0.0f, {0.0f, 0.0f, 0.0f}, 0.0f});
  pbf_pairs_record(K, p, i, nb, gfac, [&](int k, int, Vec3 d, float r2, float g) {
    PbfDensitySums& a = acc.at(k);
    a.wsum += K.W(r2);
    const Vec3 gw = (V * g) * d;
    a.gi += gw;
    a.g2 += length2(gw);
  });
  const PbfDensitySums s = acc.total();
  const PbfBoundary b = pbf_boundary(c, pi);
  const Vec3 gi = s.gi + b.grad;
  PbfDensityLambda out;
  out.rho = c.mass_3d * (K.W(0.0f) + s.wsum) + b.rho;
  out.lambda = pbf_lambda(pbf_constraint(out.rho, c.pbf_rho0), gi, s.g2, c.pbf_eps);
  out.bgrad = b.grad;
  return out;
}

// Tensile correction s_corr = -k (W(p_ij) / W(dq))^n (M&M eq. 13). c.scorr_k_lambda carries the units of
// lambda (m^2): setup sets it to the table's k divided by the rest lambda denominator.
SWSPH_HD float pbf_scorr(const SimConst& c, float w) {
  const float q = w / c.scorr_w_dq;
  float qn = q;
  for (int k = 1; k < c.params.scorr_n; ++k) qn *= q;
  return -c.scorr_k_lambda * qn;
}

// Position correction dp_i = V sum_j (lambda_i + lambda_j + s_corr) grad W_ij (M&M eq. 12 to 14; the
// paper writes 1/rho0 with unit masses, V = m / rho0 here), plus lambda_i times the solids'
// part of grad_{p_i} C_i. The pair term is antisymmetric in (i, j), so corrections of a pair are
// equal and opposite.
// `bgrad_i` is PbfDensityLambda::bgrad of this iteration (positions unchanged since), `gfac`
// (optional) the gradient factors pbf_density_lambda wrote for the same visitor.
template <class Nb, class Sum>
SWSPH_HD Vec3 pbf_correction(const SimConst& c, const Vec3* p, const float* lambda, Vec3 bgrad_i,
                             int i, const Nb& nb, const float* gfac,
                             const Sum& sum) {
  const PbfKernel K(c);
  const float V = c.mass_3d / c.pbf_rho0;
  const bool scorr = c.scorr_k_lambda > 0.0f;
  const float li = lambda[i];
  auto acc = sum.start(Vec3{0.0f, 0.0f, 0.0f});
  pbf_pairs(K, p, i, nb, gfac, [&](int k, int j, Vec3 d, float r2, float g) {
    float s = li + lambda[j];
    if (scorr) s += pbf_scorr(c, K.W(r2));
    acc.at(k) += (s * g) * d;
  });
  const Vec3 dp = acc.total();
  // solids: Delta p_i += lambda_i grad_{p_i} C_i (their part; solids carry no constraint)
  return V * dp + li * bgrad_i;
}

// ---- finalize (Algorithm 1 lines 21-24) ----

// v_i = (p_i - x_i) / dt, then the contact rules at active contacts, where the predicted
// velocity v_pred approached a solid (v_pred . n < 0):
//   restitution e: the normal velocity becomes at least -e v_pred . n;
//   Coulomb friction mu: the tangential velocity loses mu times the normal velocity change
//   (dv_n = v . n - v_pred . n), at most all of it (a particle at rest on the floor under gravity
//   slides with deceleration mu g).
// With e = 0 and mu = 0 (the defaults) nothing changes: the projection already removed the
// approach velocity and slip is free.
SWSPH_HD Vec3 pbf_velocity(const SimConst& c, Vec3 x, Vec3 p, Vec3 v_pred) {
  Vec3 v = (1.0f / c.params.dt) * (p - x);
  if (c.params.collision_restitution > 0.0f || c.params.collision_friction > 0.0f) {
    Vec3 n{0.0f, 0.0f, 0.0f};
    pbf_collide(c, p, x, &n, 1e-4f * c.radius_3d);
    const float l = length(n);
    if (l <= 0.0f) return v;
    n = (1.0f / l) * n;
    const float vin = dot(v_pred, n);
    if (vin >= 0.0f) return v;
    float vn = dot(v, n);
    if (vn < -c.params.collision_restitution * vin) {
      v += (-c.params.collision_restitution * vin - vn) * n;
      vn = dot(v, n);
    }
    const Vec3 vt = v - vn * n;
    const float lt = length(vt);
    if (c.params.collision_friction > 0.0f && lt > 0.0f) v -= (fminf(c.params.collision_friction * (vn - vin), lt) / lt) * vt;
  }
  return v;
}

struct PbfVortXsph {
  Vec3 omega;  // omega_i = V sum_j (v_i - v_j) x grad W_ij, the SPH curl of v (M&M eq. 15)
  Vec3 xsph;   // V sum_j (v_j - v_i) W_ij; XSPH adds c times it to v_i (M&M eq. 17)
};

// `gfac` as in pbf_density_lambda (for pbf_vorticity_accel).
template <class Nb, class Sum>
SWSPH_HD PbfVortXsph pbf_vorticity_xsph(const SimConst& c, const Vec3* p, const Vec3* v, int i,
                                        const Nb& nb, float* gfac,
                                        const Sum& sum) {
  const PbfKernel K(c);
  const float V = c.mass_3d / c.pbf_rho0;
  const Vec3 vi = v[i];
  auto acc = sum.start(PbfVortXsph{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}});
  pbf_pairs_record(K, p, i, nb, gfac, [&](int k, int j, Vec3 d, float r2, float g) {
    PbfVortXsph& a = acc.at(k);
    const Vec3 vij = vi - v[j];
    a.xsph -= K.W(r2) * vij;
    a.omega += cross(vij, g * d);
  });
  const PbfVortXsph s = acc.total();
  return {V * s.omega, V * s.xsph};
}

// What the vorticity pass keeps of particle i: omega, |omega| (in rho: the densities are not read
// after the iterations; the confinement pass's omega_len) and the XSPH velocity change in dp.
SWSPH_HD void store_vorticity_xsph(const SimConst& c, const Fluid3D& f, int i,
                                   const PbfVortXsph& r) {
  f.omega[i] = r.omega;
  f.rho[i] = length(r.omega);
  f.dp[i] = c.params.xsph_c * r.xsph;
}

// Vorticity confinement (M&M eq. 16): eta = grad |omega| ~ sum_j (|omega_j| - |omega_i|) grad W_ij
// (only its direction is used), N = eta / |eta|, acceleration a = eps (N x omega_i) (eps in
// m/s; docs/pbf.md). `omega_len` = |omega| per particle (store_vorticity_xsph); optional `gfac`,
// the factors pbf_vorticity_xsph wrote (positions unchanged since).
template <class Nb, class Sum>
SWSPH_HD Vec3 pbf_vorticity_accel(const SimConst& c, const Vec3* p, const Vec3* omega, int i,
                                  const Nb& nb, const float* omega_len,
                                  const float* gfac, const Sum& sum) {
  const PbfKernel K(c);
  const Vec3 wi = omega[i];
  const float li = omega_len[i];
  auto acc = sum.start(Vec3{0.0f, 0.0f, 0.0f});
  pbf_pairs(K, p, i, nb, gfac, [&](int k, int j, Vec3 d, float, float g) {
    const float lj = omega_len[j];
    acc.at(k) += ((lj - li) * g) * d;
  });
  const Vec3 eta = acc.total();
  const float le = length(eta);
  if (le <= 1e-12f) return {0.0f, 0.0f, 0.0f};  // no gradient of |omega|: no confinement
  return (c.params.vorticity_eps / le) * cross(eta, wi);
}

}  // namespace swsph
