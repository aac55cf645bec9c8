// Rigid bodies the engine moves (docs/equations.md, "Bodies"), written once for both backends.
//
// A body is a box or an upright cylinder with a pose (centre, rotation about y) and a velocity
// that the caller sets between steps; the engine integrates it from the force and torque the
// water puts on it (Solver::body_force). The water feels it three ways:
// - the 2D layer under its footprint carries a pressure head d (m of water) that keeps the
//   surface from rising above the body's bottom: d_i = kappa max(0, S_i - y_bottom), at most the
//   body's height, kappa = body_stiffness (a penalty: the surface under a floating body stays
//   within 1 / (1 + kappa) of the draft above its bottom). Eq. 5 gains -g grad d, so the body
//   pushes water ahead of it and leaves a trough behind;
// - a 2D particle inside the footprint of a body whose bottom reaches the ground is put back on
//   the footprint's border, its velocity relative to the body's losing its inward part (a moving
//   wall);
// - 3D particles are projected out of the solid (pbf_collide), so they take its motion.
// The force on the body: buoyancy rho0 g A_i (S_i + d_i - y_bottom) over its particles (the head
// S + d is the surface the water would have without the body: Archimedes for any kappa), and the
// reaction of the horizontal push, m_i g grad d_i; the reaction of its walls' pushes on 2D
// particles and of its projections of 3D particles (-m dv / dt); the torque of each about the
// body's centre.
#pragma once
#include "vec.h"

namespace swsph {

constexpr int kMaxBodies = 16;

struct BodySet {
  enum Shape : int { Box = 0, Cylinder = 1 };
  int count;
  int shape[kMaxBodies];
  Vec3 half[kMaxBodies];      // box: half extents along the body's x, y, z; cylinder: radius, half height
  Vec3 center[kMaxBodies];    // world position of the centre
  float cos_yaw[kMaxBodies];  // rotation about y: body x axis = (cos, 0, -sin) in the world
  float sin_yaw[kMaxBodies];
  Vec3 velocity[kMaxBodies];  // of the centre
  float yaw_rate[kMaxBodies]; // rad/s about y

  // world xz -> body frame xz (rotation by -yaw about y)
  SWSPH_HD Vec2 to_body(int k, Vec2 p) const {
    const float dx = p.x - center[k].x, dz = p.z - center[k].z;
    return {cos_yaw[k] * dx - sin_yaw[k] * dz, sin_yaw[k] * dx + cos_yaw[k] * dz};
  }
  SWSPH_HD Vec2 to_world_dir(int k, Vec2 d) const {
    return {cos_yaw[k] * d.x + sin_yaw[k] * d.z, -sin_yaw[k] * d.x + cos_yaw[k] * d.z};
  }
  SWSPH_HD float bottom(int k) const { return center[k].y - half[k].y; }
  SWSPH_HD float top(int k) const { return center[k].y + half[k].y; }
  // Velocity of the body's material at world point p (rotation about the vertical through its centre).
  SWSPH_HD Vec3 velocity_at(int k, Vec3 p) const {
    const float rx = p.x - center[k].x, rz = p.z - center[k].z;
    return {velocity[k].x + yaw_rate[k] * rz, velocity[k].y, velocity[k].z - yaw_rate[k] * rx};
  }
  // If the footprint of body k, grown by `margin`, holds p: true, with the nearest point on the
  // grown footprint's border and its outward normal (world frame).
  SWSPH_HD bool footprint_contact(int k, Vec2 p, float margin, Vec2* out, Vec2* normal) const {
    const Vec2 l = to_body(k, p);
    if (shape[k] == Cylinder) {
      const float r = half[k].x + margin;
      const float l2 = length2(l);
      if (l2 >= r * r) return false;
      const float len = sqrtf(l2);
      const Vec2 n = len > 1e-12f ? (1.0f / len) * l : Vec2{1.0f, 0.0f};
      *normal = to_world_dir(k, n);
      *out = Vec2{center[k].x, center[k].z} + to_world_dir(k, r * n);
      return true;
    }
    const float hx = half[k].x + margin, hz = half[k].z + margin;
    if (fabsf(l.x) >= hx || fabsf(l.z) >= hz) return false;
    Vec2 n, o;
    if (hx - fabsf(l.x) < hz - fabsf(l.z)) {
      n = {l.x >= 0.0f ? 1.0f : -1.0f, 0.0f};
      o = {n.x * hx, l.z};
    } else {
      n = {0.0f, l.z >= 0.0f ? 1.0f : -1.0f};
      o = {l.x, n.z * hz};
    }
    *normal = to_world_dir(k, n);
    *out = Vec2{center[k].x, center[k].z} + to_world_dir(k, o);
    return true;
  }
  SWSPH_HD bool inside_footprint(int k, Vec2 p) const {
    Vec2 o, n;
    return footprint_contact(k, p, 0.0f, &o, &n);
  }
};

// What the water gives a body (or one particle's share of it): force, torque about its centre,
// the water displaced.
struct BodyShare {
  Vec3 force, torque;
  float volume;  // displaced water (m^3): area times the head above the bottom
};
SWSPH_HD BodyShare& operator+=(BodyShare& a, const BodyShare& b) {
  a.force += b.force;
  a.torque += b.torque;
  a.volume += b.volume;
  return a;
}

// The pressure head the bodies put on a 2D particle at xz with surface height S.
SWSPH_HD float body_head(const BodySet& b, float kappa, Vec2 x, float S) {
  float d = 0.0f;
  for (int k = 0; k < b.count; ++k) {
    if (!b.inside_footprint(k, x)) continue;
    const float pen = S - b.bottom(k);
    if (pen > 0.0f) d += fminf(kappa * pen, 2.0f * b.half[k].y);
  }
  return d;
}

// Whether a 2D particle at xz lies under a floating body (its footprint, its bottom above the
// ground there): the water there is under the body's lid, and its compression is the body's
// displacement, not a bore (the shock term leaves such pairs alone, shallow_water.h).
SWSPH_HD bool under_floating_body(const BodySet& b, float r, float ground, Vec2 x) {
  for (int k = 0; k < b.count; ++k)
    if (b.bottom(k) > ground + r && b.inside_footprint(k, x)) return true;
  return false;
}

// A 2D particle inside the footprint of a body that reaches the ground (its bottom within r of
// the terrain there) is put on the footprint's border; its velocity relative to the body loses
// its inward part (slip) or all of it (stop). Returns the body it touched last (-1: none); the
// change of velocity is the body's push on the particle (m du / dt is the force, the body takes
// the opposite).
SWSPH_HD int body_contact_2d(const BodySet& b, float r, float ground, bool slip, Vec2& x, Vec2& u) {
  int hit = -1;
  for (int k = 0; k < b.count; ++k) {
    if (b.bottom(k) > ground + r) continue;  // floating: the pressure head acts instead
    Vec2 o, n;
    if (!b.footprint_contact(k, x, r, &o, &n)) continue;
    x = o;
    hit = k;
    const Vec3 vb = b.velocity_at(k, Vec3{o.x, 0.0f, o.z});
    Vec2 rel = u - Vec2{vb.x, vb.z};
    const float un = dot(rel, n);
    if (un < 0.0f) rel -= un * n;
    if (!slip) rel = {0.0f, 0.0f};
    u = rel + Vec2{vb.x, vb.z};
  }
  return hit;
}

// A 3D particle at p (radius r) projected out of the solids of the bodies: out of the nearest
// side or through the top or bottom face, whichever is nearer. hit(k, dp, q) is called for each
// body k that moved it, by dp, to q.
template <class Hit>
SWSPH_HD Vec3 body_collide_3d(const BodySet& b, float r, Vec3 p, const Hit& hit) {
  for (int k = 0; k < b.count; ++k) {
    const float lo = b.bottom(k) - r, hi = b.top(k) + r;
    if (p.y <= lo || p.y >= hi) continue;
    Vec2 o, n;
    if (!b.footprint_contact(k, Vec2{p.x, p.z}, r, &o, &n)) continue;
    const Vec3 from = p;
    const float side = length(Vec2{o.x - p.x, o.z - p.z});
    const float up = hi - p.y, down = p.y - lo;
    if (side <= up && side <= down) {
      p.x = o.x;
      p.z = o.z;
    } else if (up <= down) {
      p.y = hi;
    } else {
      p.y = lo;
    }
    hit(k, p - from, p);
  }
  return p;
}

// The force and torque on body k of a 3D particle of mass m that it moved by dp to q in a PBF
// step of dt. PBF's velocity is (p - x) / dt, so the move changes the particle's velocity by
// dp / dt within the step: its momentum by m dp / dt, a force m dp / dt^2; the body takes the
// opposite, at q.
SWSPH_HD BodyShare body_impact_share(const BodySet& b, int k, float m, float dt, Vec3 q, Vec3 dp) {
  const Vec3 F = (-m / (dt * dt)) * dp;
  return {F, cross(q - b.center[k], F), 0.0f};
}

// The force and torque on body k of a 2D particle of mass m at x whose velocity the body's wall
// changed by du in a step of dt.
SWSPH_HD BodyShare body_contact_share(const BodySet& b, int k, float m, float dt, Vec2 x, Vec2 du) {
  const Vec3 F{-m * du.x / dt, 0.0f, -m * du.z / dt};
  const Vec3 r{x.x - b.center[k].x, 0.0f, x.z - b.center[k].z};
  return {F, cross(r, F), 0.0f};
}

// What a 2D particle gives body k: force (buoyancy up, the reaction of its push) and the
// torque of both about the centre. total_head = the Shepard mean of S + d around the particle
// (shallow_water.h: body_head_gradient), area = m / rho; push = m g grad d (the particle's
// acceleration from the head is -g grad d, the body takes the opposite).
SWSPH_HD BodyShare body_share(const BodySet& b, int k, float rest_density, float gravity, Vec2 x,
                              float total_head, float area, Vec2 push) {
  BodyShare s{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 0.0f};
  if (!b.inside_footprint(k, x)) return s;
  const float head = fminf(total_head - b.bottom(k), 2.0f * b.half[k].y);
  const float vol = head > 0.0f ? area * head : 0.0f;
  s.volume = vol;
  s.force = {push.x, rest_density * gravity * vol, push.z};
  const Vec3 r{x.x - b.center[k].x, b.bottom(k) - b.center[k].y, x.z - b.center[k].z};
  s.torque = cross(r, s.force);
  return s;
}

}  // namespace swsph
