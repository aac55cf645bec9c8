// Inputs shared by the CPU and CUDA Screen Space Mesh tests.
#pragma once
#include <cmath>
#include <random>

#include "swsph/mesh.hpp"

namespace ssm_test {

// A camera of the paper's screen (1280 x 720, 45 degrees).
inline swsph::Camera camera(std::array<float, 3> pos, std::array<float, 3> target) {
  swsph::Camera c;
  c.position = pos;
  c.target = target;
  c.given = true;
  return c;
}

// A splash: a wavy 101 x 101 sheet of 2D surface points (spacing 0.02 m, splat radius 0.02 m)
// spread up to 40 % near the centre by a displacement field, with 4 ghosts per moved point
// along its displacement when asked, plus 20000 splash particles (radius 0.01 m, tag 1) above
// it.
inline swsph::MeshPoints splash_scene(bool ghosts) {
  swsph::MeshPoints p;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  const float s = 0.02f, r2 = 0.02f, r3 = 0.01f;
  for (int j = 0; j <= 100; ++j)
    for (int i = 0; i <= 100; ++i) {
      const float x0 = -1.0f + s * float(i), z0 = -1.0f + s * float(j);
      const float spread = 1.0f + 0.4f * std::exp(-4 * (x0 * x0 + z0 * z0));
      const float x = x0 * spread, z = z0 * spread;
      const float y = 0.05f * std::sin(5 * x) * std::cos(4 * z);
      p.add(x, y - r2, z, r2);
      if (ghosts && (x - x0) * (x - x0) + (z - z0) * (z - z0) > 0.01f * 0.01f)
        for (int m = 1; m <= 4; ++m) {
          const float t = 0.25f * float(m);
          p.add(x + t * (x0 - x), y - r2, z + t * (z0 - z), r2);
        }
    }
  for (int k = 0; k < 20000; ++k)  // tagged 1, as snapshot_points tags 3D particles
    p.add(0.3f * U(rng), 0.25f + 0.2f * U(rng), 0.3f * U(rng), r3, 1.0f);
  return p;
}

inline swsph::Camera splash_camera() { return camera({0.0f, 1.6f, 2.4f}, {0, 0.1f, 0}); }

}  // namespace ssm_test
