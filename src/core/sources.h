// Sources and sinks (docs/equations.md, "Sources and sinks"), written once for both backends.
//
// A 2D source (sink) adds (removes) water over a disc of the 2D layer at a volume rate q (m^3/s;
// negative for a sink): each 2D particle inside the disc gains
//   dm_i = rho0 q dt A_i / (pi r^2),   A_i = m_i / rho_i   (the area the particle stands for),
// so a disc covered by water gains rho0 q dt a step. A sink leaves every particle at least
// kSinkFloorDepth of water (no particle loses its mass altogether).
//
// A 3D emitter (a nozzle) sends the 3D rest lattice through a disc: every time the column has
// advanced one spacing at the nozzle speed, a layer of the disc's lattice points leaves it with
// the nozzle velocity, about pi r^2 speed m^3/s (emitter_layer_points, sources.cpp).
#pragma once
#include <vector>

#include "kernels.h"
#include "vec.h"

namespace swsph {

constexpr int kMaxSources2D = 16;
constexpr float kSinkFloorDepth = 1e-3f;  // m: the least water a sink leaves on a particle

struct Source2DSet {
  int count;
  Vec2 center[kMaxSources2D];
  float radius[kMaxSources2D];
  float rate[kMaxSources2D];  // m^3/s, negative for a sink; 0 where turned off
};

// The mass particle i gains this step (negative: loses) from every source whose disc holds x.
// mass_per_depth: the mass of a particle standing for 1 m of water (rho0 times its lattice area).
SWSPH_HD float source_mass_change(const Source2DSet& s, float rest_density, float dt,
                                  float mass_per_depth, Vec2 x, float m, float inv_rho) {
  float dm = 0.0f;
  for (int k = 0; k < s.count; ++k) {
    const float r = s.radius[k];
    if (length2(x - s.center[k]) >= r * r) continue;
    dm += rest_density * s.rate[k] * dt * (m * inv_rho) / (kPi * r * r);
  }
  const float floor = mass_per_depth * kSinkFloorDepth;
  if (dm < 0.0f && m + dm < floor) dm = m > floor ? floor - m : 0.0f;
  return dm;
}

// One emitter as the solver holds it: the nozzle and how far the column has advanced since its
// last layer left.
struct EmitterState {
  Vec3 position, direction;  // direction: unit
  float speed, radius;
  bool enabled;
  float advanced;  // m since the last layer
};

// The layers an emitter sends in a step of dt, appended to x and v (positions and velocities),
// in time order, each in the disc's lattice order; advances e.advanced.
void emitter_step(EmitterState& e, float spacing, float dt, std::vector<Vec3>& x,
                  std::vector<Vec3>& v);
// The disc's lattice points of an emitter (layer size), for the capacity check.
int emitter_layer_points(float radius, float spacing);

}  // namespace swsph
