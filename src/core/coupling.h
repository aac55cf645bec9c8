// The coupling of the 2D shallow-water layer and the 3D PBF particles (docs/paper.md §3, §4, §5):
// spawning (eq. 6 to 13), deletion with momentum transfer (eq. 14) and ghost particles (eq. 15).
// Every per-particle formula is written here once, over plain values and the POD views, and
// called by both backends. docs/hybrid.md gives the discrete equations and the interpretations.
//
// Heights: the 2D particle's surface point is s = (x, h + H(x), z). Eq. 8 and hdiff use the
// surface height y = h + H (docs/paper.md §3, Interpretation); the rise rate of eq. 6 uses the depth h.
// Neighbour queries of the 2D layer use the surface points s, which match the 2D grid of the
// step (the 2D positions x move in integrate_2d after the grid was built).
#pragma once
#include <cmath>

#include "shallow_water.h"

namespace swsph {

// ---------------------------------------------------------------------------------------------
// Spawning (docs/paper.md §3)

enum SpawnKind : int { kSpawnTop = 0, kSpawnSplash = 1, kSpawnSteep = 2 };

// The three spawn thresholds of a 2D particle of depth h, in m/s and m (docs/hybrid.md §1):
// rise for eq. 6, top and steep for the classification by hdiff and eq. 13's weight.
// spawn_thresholds "paper": the paper's gamma_3d, gamma_top and gamma_steep as they are (Table 1,
// set per scene). "scaled": gamma_3d_ratio sqrt(g h), gamma_top_ratio R2D and
// gamma_steep_ratio R2D (R2D the 2D support radius), the same for any scene size: a scene scaled
// by L in every length, with dt scaled by sqrt(L) (Froude similarity), has rise rates scaled by
// sqrt(L) and hdiff by L, as are these thresholds, so it spawns at the same places.
struct SpawnLimits {
  float rise, top, steep;
};
SWSPH_HD SpawnLimits spawn_limits(const SimConst& c, float h) {
  const Params& p = c.params;
  if (p.spawn_thresholds == SpawnThresholds::Paper) return {p.gamma_3d, p.gamma_top, p.gamma_steep};
  return {p.gamma_3d_ratio * wave_speed(c, h), p.gamma_top_ratio * c.support_2d,
          p.gamma_steep_ratio * c.support_2d};
}

// Eq. 6: the depth's rise rate (h_i - hprev_i) / dt, and the spawn test rate > the rise threshold.
SWSPH_HD float rise_rate(const SimConst& c, float h, float h_prev) { return (h - h_prev) / c.params.dt; }
SWSPH_HD bool rises_fast(const SpawnLimits& t, float rate) { return rate > t.rise; }

// Classification by hdiff = max_j y_j - min_j y_j: Top for hdiff <= top, Steep for
// hdiff >= steep, Splash strictly between. Where top = steep = hdiff both rules hold; Top is
// tested first and wins.
SWSPH_HD int classify_spawn(const SpawnLimits& t, float hdiff) {
  if (hdiff <= t.top) return kSpawnTop;
  if (hdiff >= t.steep) return kSpawnSteep;
  return kSpawnSplash;
}

// Eq. 13's interpolation weight alpha_splash = (hdiff - top) / (steep - top), clamped to [0, 1]
// (it lies inside for a Splash particle, where top < steep).
SWSPH_HD float splash_weight(const SpawnLimits& t, float hdiff) {
  const float w = t.steep - t.top;
  return w > 0.0f ? clampf((hdiff - t.top) / w, 0.0f, 1.0f) : 1.0f;
}

// Eq. 9 and 10: Top particles rise vertically, u = (0, k_top rate, 0).
SWSPH_HD Vec3 velocity_top(const SimConst& c, float rate) { return {0.0f, c.params.k_top * rate, 0.0f}; }

// Eq. 11 and 12: Steep particles leave along the 2D acceleration at the long-wave speed,
// u_xz = a_xz / |a_xz| sqrt(g h_i), u_y = k_steep rate. Where a_xz = 0 the direction is undefined
// and u_xz = 0.
SWSPH_HD Vec3 velocity_steep(const SimConst& c, float rate, Vec2 a_xz, float h) {
  const float la = length(a_xz);
  const float speed = wave_speed(c, h);
  const Vec2 u = la > 0.0f ? (speed / la) * a_xz : Vec2{0.0f, 0.0f};
  return {u.x, c.params.k_steep * rate, u.z};
}

// Initial velocity of each kind; Splash is eq. 13, u = a u_steep + (1 - a) u_top.
SWSPH_HD Vec3 spawn_velocity(const SimConst& c, const SpawnLimits& t, int kind, float hdiff,
                             float rate, Vec2 a_xz, float h) {
  if (kind == kSpawnTop) return velocity_top(c, rate);
  const Vec3 us = velocity_steep(c, rate, a_xz, h);
  if (kind == kSpawnSteep) return us;
  const float w = splash_weight(t, hdiff);
  return w * us + (1.0f - w) * velocity_top(c, rate);
}

// Eq. 7 and 8: x_xz = x2D_xz, y = (1 - alpha_height) y_i + alpha_height max_j y_j.
SWSPH_HD Vec3 spawn_position(const SimConst& c, Vec3 s_i, float max_y) {
  return {s_i.x, (1.0f - c.params.alpha_height) * s_i.y + c.params.alpha_height * max_y, s_i.z};
}

// Lowest and highest surface height over the 2D neighbours j of point p within the 2D support
// radius (the particle itself included: it is its own neighbour at distance 0). Min, max and
// count are exact in any order, so a walk split over several threads (the GPU's groups) merges
// its parts to the same range.
struct HeightRange {
  float min_y, max_y;
  int count;
};
SWSPH_HD HeightRange no_heights() { return {3.0e38f, -3.0e38f, 0}; }
SWSPH_HD void add_height(HeightRange& r, float y) {
  r.min_y = fminf(r.min_y, y);
  r.max_y = fmaxf(r.max_y, y);
  ++r.count;
}
SWSPH_HD HeightRange merge_heights(const HeightRange& a, const HeightRange& b) {
  return {fminf(a.min_y, b.min_y), fmaxf(a.max_y, b.max_y), a.count + b.count};
}
SWSPH_HD HeightRange neighbour_heights(const SimConst& c, const GridView2D& grid, const Vec3* s,
                                       Vec2 p) {
  HeightRange r = no_heights();
  for_each_neighbor(grid, s, p, c.support_2d, [&](int j, Vec2, float) { add_height(r, s[j].y); });
  return r;
}

// Conserving mode: a 2D particle only spawns while it holds at least two 3D particles' worth of
// mass, so that after giving m3D it keeps at least m3D (its mass stays positive and its depth
// meaningful). A particle with less water does not spawn at all (this is no capacity refusal).
SWSPH_HD bool has_mass_to_spawn(const SimConst& c, float m2) {
  return !conserves_mass(c) || m2 >= 2.0f * c.mass_3d;
}

struct SpawnCandidate {
  int kind;
  Vec3 x, v;
};

// The spawn decision of 2D particle i (eq. 6 to 13) in two parts: whether it spawns (it rises
// fast enough and has the mass), then, from the heights r of its neighbours
// (neighbour_heights), the new particle's kind, position and velocity.
SWSPH_HD bool spawn_wanted(const SimConst& c, const Fluid2D& f, int i) {
  const float rate = rise_rate(c, f.h[i], f.h_prev[i]);
  return rises_fast(spawn_limits(c, f.h[i]), rate) && has_mass_to_spawn(c, f.m[i]);
}
SWSPH_HD SpawnCandidate spawn_from(const SimConst& c, const Fluid2D& f, int i,
                                   const HeightRange& r) {
  const float rate = rise_rate(c, f.h[i], f.h_prev[i]);
  const SpawnLimits t = spawn_limits(c, f.h[i]);
  const Vec3 si = f.s[i];
  const float hdiff = r.count > 0 ? r.max_y - r.min_y : 0.0f;
  const float max_y = r.count > 0 ? r.max_y : si.y;
  SpawnCandidate out;
  out.kind = classify_spawn(t, hdiff);
  out.x = spawn_position(c, si, max_y);
  out.v = spawn_velocity(c, t, out.kind, hdiff, rate, f.a[i], f.h[i]);
  return out;
}
// The whole decision: true with the new particle in *out when particle i spawns.
SWSPH_HD bool spawn_candidate(const SimConst& c, const GridView2D& grid, const Fluid2D& f, int i,
                              SpawnCandidate* out) {
  if (!spawn_wanted(c, f, i)) return false;
  const Vec3 si = f.s[i];
  *out = spawn_from(c, f, i, neighbour_heights(c, grid, f.s, Vec2{si.x, si.z}));
  return true;
}

// ---------------------------------------------------------------------------------------------
// Deletion and momentum transfer (docs/paper.md §4, Fig. 4)

// Dry landing (docs/hybrid.md, "Dry landing"): a 3D particle is at rest when its vertical speed
// is below land_speed = land_speed_ratio sqrt(g spacing_3d) and dry_landing is on.
SWSPH_HD bool at_rest_3d(const SimConst& c, Vec3 v) {
  return c.params.dry_landing && fabsf(v.y) < c.land_speed;
}

// What deletion_neighbours returns for a 3D particle at rest on dry ground: no 2D neighbour
// within l2D and less than spacing_3d above the terrain. It becomes a 2D particle (land_2d).
constexpr int kLands = -1;

// The deletion test of a 3D particle at x with velocity v. The paper's rule: the number N of 2D
// neighbours j with |s_j,xz - x_xz| < l2D when x lies below the surface of every one of them
// (y < y_j), else 0. A particle at rest is also deleted when it lies less than spacing_3d above
// every neighbour's surface (3D water settled on a thin 2D layer), and lands (kLands) where it
// rests on dry ground. Without dry landing a splash over dry land stays a 3D particle.
// In parts: the neighbours' tally (their count, and whether x lies below every surface lifted by
// deletion_lift: exact in any order, so a walk split over threads merges its parts to the same
// tally), then the decision from it (deletion_from).
struct DeletionTally {
  int n;
  bool below_all;
};
SWSPH_HD float deletion_lift(const SimConst& c, Vec3 v) {
  return at_rest_3d(c, v) ? c.params.spacing_3d : 0.0f;
}
SWSPH_HD void tally_neighbour(DeletionTally& t, float y, float surface_y, float lift) {
  t.below_all = t.below_all && y < surface_y + lift;
  ++t.n;
}
SWSPH_HD DeletionTally merge_tallies(const DeletionTally& a, const DeletionTally& b) {
  return {a.n + b.n, a.below_all && b.below_all};
}
SWSPH_HD int deletion_from(const SimConst& c, Vec3 x, Vec3 v, const DeletionTally& t) {
  if (t.n == 0)
    return at_rest_3d(c, v) && x.y - c.terrain.height(Vec2{x.x, x.z}) < c.params.spacing_3d
               ? kLands
               : 0;
  return t.below_all ? t.n : 0;
}
SWSPH_HD int deletion_neighbours(const SimConst& c, const GridView2D& grid, const Vec3* s, Vec3 x,
                                 Vec3 v) {
  const float lift = deletion_lift(c, v);
  DeletionTally t{0, true};
  // Stops at the first neighbour whose surface is not above x (most 3D particles are in the
  // air): the count is then short, but the decision is 0 all the same.
  for_each_neighbor(grid, s, Vec2{x.x, x.z}, c.delete_radius, [&](int j, Vec2, float) {
    tally_neighbour(t, x.y, s[j].y, lift);
    return t.below_all;
  });
  return deletion_from(c, x, v, t);
}

// The 2D particle a landed 3D particle (x, v, id) becomes in slot k: its mass m3D, its horizontal
// velocity (the vertical momentum goes into the ground, as in a collision with restitution 0), its
// id, and the density of its own mass alone (so that the boundary pass before its first density
// pass divides by no zero). Its depth is 0 until that density pass, which then also takes the new
// depth as the previous one (store_density_2d): a landing is no rise (eq. 6).
SWSPH_HD void land_2d(const SimConst& c, const Fluid2D& d, int k, Vec3 x, Vec3 v, int id) {
  visit_fields_2d([&](FieldInfo, auto* a) { a[k] = {}; }, d);
  d.x[k] = Vec2{x.x, x.z};
  d.u[k] = Vec2{v.x, v.z};
  d.m[k] = c.mass_3d;
  d.rho[k] = c.mass_3d * SwKernel(c.support_2d).W(0.0f);
  d.s[k] = Vec3{x.x, c.terrain.height(Vec2{x.x, x.z}), x.z};
  d.id[k] = id;
}

// Eq. 14's share for one neighbour: momentum (m3D / N) (u3D_xz + |u3D_y| r_xz / |r_xz|), with
// r_xz = s_j,xz - x_xz the xz vector from the 3D particle to the neighbour (no radial part for a
// neighbour straight below, |r_xz| = 0).
SWSPH_HD Vec2 deletion_momentum_share(float m3, int n_neigh, Vec3 v3, Vec2 r_xz) {
  const float l = length(r_xz);
  const Vec2 radial = l > 0.0f ? (fabsf(v3.y) / l) * r_xz : Vec2{0.0f, 0.0f};
  return (m3 / float(n_neigh)) * (Vec2{v3.x, v3.z} + radial);
}

// Mass each neighbour absorbs: m3D / N in the conserving mode, 0 in the paper's mode.
SWSPH_HD float deletion_mass_share(const SimConst& c, int n_neigh) {
  return conserves_mass(c) ? c.mass_3d / float(n_neigh) : 0.0f;
}

// The shares a 2D particle gathers in a step, summed in fixed point (docs/hybrid.md, "Sums in
// fixed point"): each share is rounded to a whole number of gain units, 2^-32 m3D for the mass
// and 2^-32 m3D m/s for the momentum, and the integers add exactly, in any order. So both backends
// get the same sums whatever order their deletions add in (the GPU's by atomics). A share is held
// to kGainLimit units (2^20 m3D m/s, far beyond any flow), so that a sum of fewer than 2^11 shares
// (one from each 3D particle deleted within l2D of the 2D particle in a step) cannot overflow
// even at the limit.
struct DeletionGain {
  long long px, pz, m;  // momentum (x, z) and mass, in gain units
};
constexpr float kGainUnitsPerMass3D = 4294967296.0f;  // 2^32
constexpr float kGainLimit = 4503599627370496.0f;     // 2^52
SWSPH_HD float gain_units_per_kg(const SimConst& c) { return kGainUnitsPerMass3D / c.mass_3d; }
// A share in gain units: rounded to the nearest (ties to even, as both backends' conversion),
// held within +-kGainLimit (NaN: -kGainLimit).
SWSPH_HD long long gain_fixed(float share, float units_per_kg) {
  const float q = fminf(fmaxf(share * units_per_kg, -kGainLimit), kGainLimit);
#if defined(__CUDA_ARCH__)
  return __float2ll_rn(q);
#else
  return std::llrint(q);
#endif
}
SWSPH_HD float gain_value(long long units, float units_per_kg) {
  return float(double(units) / double(units_per_kg));
}

// The gain of the neighbour at d = x_xz - s_j,xz of a deleted 3D particle with velocity v and N
// neighbours: its eq. 14 momentum share and (conserving mode) its mass share, in gain units.
SWSPH_HD DeletionGain deletion_gain(const SimConst& c, int n_neigh, Vec3 v, Vec2 d) {
  const float units = gain_units_per_kg(c);
  const Vec2 dp = deletion_momentum_share(c.mass_3d, n_neigh, v, -d);
  return {gain_fixed(dp.x, units), gain_fixed(dp.z, units),
          gain_fixed(deletion_mass_share(c, n_neigh), units)};
}
// Calls add(j, gain) for each 2D neighbour j of a deleted 3D particle (x, v) with N neighbours.
template <class Add>
SWSPH_HD void for_each_deletion_gain(const SimConst& c, const GridView2D& grid, const Vec3* s,
                                     Vec3 x, Vec3 v, int n_neigh, Add&& add) {
  for_each_neighbor(grid, s, Vec2{x.x, x.z}, c.delete_radius,
                    [&](int j, Vec2 d, float) { add(j, deletion_gain(c, n_neigh, v, d)); });
}

// Eq. 14 applied with the shares P, M a 2D particle gathered from every 3D particle deleted this
// step: u = (m u + P) / (m + M), m += M. With M = 0 (paper mode) the denominator is m2D_j, with
// M = m3D / N (conserving mode) it is m2D_j + m3D / N (docs/paper.md §4, Interpretation).
SWSPH_HD void absorb_deletion(float& m, Vec2& u, Vec2 P, float M) {
  const float m_new = m + M;
  u = (1.0f / m_new) * (m * u + P);
  m = m_new;
}
// The same from a particle's gathered gain g (nothing where it gathered none).
SWSPH_HD void absorb_gain(const SimConst& c, float& m, Vec2& u, const DeletionGain& g) {
  if (g.px == 0 && g.pz == 0 && g.m == 0) return;
  const float units = gain_units_per_kg(c);
  absorb_deletion(m, u, Vec2{gain_value(g.px, units), gain_value(g.pz, units)},
                  gain_value(g.m, units));
}

// ---------------------------------------------------------------------------------------------
// Ghost particles (docs/paper.md §5, eq. 15)

// The ghosts of one 2D particle and step are capped, and so is the 2D particle count (checked at
// setup), so that the ghost scans of both backends, in int offsets, cannot overflow:
// kMaxGhostsPerParticle * kMax2DParticles < 2^31. A surface point that moved 255 ghost spacings
// in one step has left the method's range anyway.
constexpr int kMaxGhostsPerParticle = 255;
constexpr int kMax2DParticles = 1 << 23;
static_assert(double(kMaxGhostsPerParticle) * kMax2DParticles < 2147483648.0, "int ghost offsets");

// Number of ghosts of a 2D particle whose surface point moved from s_prev to s: none unless
// |s - s_prev| > gamma_ghost, else floor(k_ghost |s - s_prev| / spacing), at most
// kMaxGhostsPerParticle.
SWSPH_HD int ghost_count(const SimConst& c, Vec3 s, Vec3 s_prev) {
  const float d = length(s - s_prev);
  if (!(d > c.gamma_ghost) || !(c.ghost_spacing > 0.0f)) return 0;
  const float n = floorf(c.params.k_ghost * d / c.ghost_spacing);
  return n < float(kMaxGhostsPerParticle) ? int(n) : kMaxGhostsPerParticle;
}

// Ghost m (1 <= m <= ghost_count) on the segment of eq. 15. The paper orders the two points:
// when x_prev < x the segment runs from x to x + k (x_prev - x), else from x_prev to
// x_prev + k (x - x_prev). "<" of points is read on the height y (docs/hybrid.md): the segment
// starts at the higher of the two points and runs k_ghost times the displacement downwards
// through the other, so ghosts fill the water below a fast-moving surface, never above it.
// Ghosts sit at distances m * spacing from the start.
SWSPH_HD Vec3 ghost_position(const SimConst& c, Vec3 s, Vec3 s_prev, int m) {
  const Vec3 d = s - s_prev;
  const float l = length(d);
  const bool rising = s_prev.y <= s.y;  // the paper's x_prev < x
  const Vec3 start = rising ? s : s_prev;
  const Vec3 dir = (rising ? -1.0f : 1.0f) / l * d;
  return start + (float(m) * c.ghost_spacing) * dir;
}

}  // namespace swsph
