// Terrain height field H(x, z) with its gradient, and solid obstacles, as POD views that both
// backends pass by value to their per-particle functions. The height map's samples live in
// backend memory (host vector or device buffer); `map` points at them.
#pragma once
#include "vec.h"

namespace swsph {

constexpr int kMaxBumps = 32;
constexpr int kMaxObstacles = 32;

struct TerrainView {
  enum Type : int { Analytic = 0, HeightMap = 1 };
  int type;
  // Analytic: H = base + slope.x x + slope.z z + sum_k a_k exp(-|xz - c_k|^2 / s_k^2)
  float base;
  Vec2 slope;
  int num_bumps;
  Vec2 bump_center[kMaxBumps];
  float bump_radius[kMaxBumps];
  float bump_height[kMaxBumps];
  // HeightMap: bilinear over nx x nz samples, map[j * nx + i] at (x0 + i dx, z0 + j dz).
  int nx, nz;
  float x0, z0, dx, dz;
  const float* map;

  // H(x) and grad H(x) (eq. 2, 4, 5).
  SWSPH_HD float height(Vec2 p) const {
    if (type == HeightMap) return sample(p, nullptr);
    float H = base + slope.x * p.x + slope.z * p.z;
    for (int k = 0; k < num_bumps; ++k) {
      const Vec2 d = p - bump_center[k];
      const float s2 = bump_radius[k] * bump_radius[k];
      H += bump_height[k] * expf(-length2(d) / s2);
    }
    return H;
  }
  SWSPH_HD Vec2 gradient(Vec2 p) const {
    if (type == HeightMap) {
      Vec2 g;
      sample(p, &g);
      return g;
    }
    Vec2 g = slope;
    for (int k = 0; k < num_bumps; ++k) {
      const Vec2 d = p - bump_center[k];
      const float s2 = bump_radius[k] * bump_radius[k];
      const float e = bump_height[k] * expf(-length2(d) / s2);
      g += (-2.0f * e / s2) * d;
    }
    return g;
  }

 private:
  // Bilinear interpolation, clamped to the map's extent; writes the gradient of the bilinear
  // patch when asked (zero outside the map along the clamped direction).
  SWSPH_HD float sample(Vec2 p, Vec2* grad) const {
    float fx = (p.x - x0) / dx, fz = (p.z - z0) / dz;
    const bool out_x = fx < 0.0f || fx > float(nx - 1);
    const bool out_z = fz < 0.0f || fz > float(nz - 1);
    fx = clampf(fx, 0.0f, float(nx - 1));
    fz = clampf(fz, 0.0f, float(nz - 1));
    const int i = clampi(int(floorf(fx)), 0, nx - 2);
    const int j = clampi(int(floorf(fz)), 0, nz - 2);
    const float tx = fx - float(i), tz = fz - float(j);
    const float h00 = map[j * nx + i], h10 = map[j * nx + i + 1];
    const float h01 = map[(j + 1) * nx + i], h11 = map[(j + 1) * nx + i + 1];
    if (grad) {
      grad->x = out_x ? 0.0f : ((1 - tz) * (h10 - h00) + tz * (h11 - h01)) / dx;
      grad->z = out_z ? 0.0f : ((1 - tx) * (h01 - h00) + tx * (h11 - h10)) / dz;
    }
    return (1 - tz) * ((1 - tx) * h00 + tx * h10) + tz * ((1 - tx) * h01 + tx * h11);
  }
};

// Solid obstacles: vertical prisms (boxes, cylinders) from the ground up to `top`.
struct ObstacleSet {
  enum Type : int { Box = 0, Cylinder = 1 };
  int count;
  int type[kMaxObstacles];
  Vec2 a[kMaxObstacles];  // box: min corner; cylinder: centre
  Vec2 b[kMaxObstacles];  // box: max corner; cylinder: (radius, unused)
  float top[kMaxObstacles];

  // If the footprint of obstacle k, grown by `margin`, holds p: true, with the nearest point
  // on the grown footprint's border and its outward normal.
  SWSPH_HD bool footprint_contact(int k, Vec2 p, float margin, Vec2* out, Vec2* normal) const {
    if (type[k] == Cylinder) {
      const float r = b[k].x + margin;
      const Vec2 d = p - a[k];
      const float l2 = length2(d);
      if (l2 >= r * r) return false;
      const float l = sqrtf(l2);
      const Vec2 n = l > 1e-12f ? (1.0f / l) * d : Vec2{1.0f, 0.0f};
      *out = a[k] + r * n;
      *normal = n;
      return true;
    }
    const float x0 = a[k].x - margin, z0 = a[k].z - margin;
    const float x1 = b[k].x + margin, z1 = b[k].z + margin;
    if (p.x <= x0 || p.x >= x1 || p.z <= z0 || p.z >= z1) return false;
    // nearest side
    float d = p.x - x0;
    Vec2 o{x0, p.z}, n{-1.0f, 0.0f};
    if (x1 - p.x < d) { d = x1 - p.x; o = {x1, p.z}; n = {1.0f, 0.0f}; }
    if (p.z - z0 < d) { d = p.z - z0; o = {p.x, z0}; n = {0.0f, -1.0f}; }
    if (z1 - p.z < d) { o = {p.x, z1}; n = {0.0f, 1.0f}; }
    *out = o;
    *normal = n;
    return true;
  }
  SWSPH_HD bool inside_footprint(int k, Vec2 p, float margin) const {
    Vec2 o, n;
    return footprint_contact(k, p, margin, &o, &n);
  }
};

}  // namespace swsph
