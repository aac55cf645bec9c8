// Emitters' layers (sources.h): the 3D rest lattice through the nozzle's disc.
#include "sources.h"

#include <Eigen/Geometry>
#include <cmath>

namespace swsph {

namespace {
// Offsets (i, j) of the disc's lattice points, |(i, j)| spacing <= radius, in row order.
template <class F>
void for_each_disc_point(float radius, float spacing, F&& f) {
  const int m = int(std::floor(radius / spacing));
  for (int j = -m; j <= m; ++j)
    for (int i = -m; i <= m; ++i)
      if (float(i * i + j * j) * spacing * spacing <= radius * radius) f(i, j);
}
}  // namespace

int emitter_layer_points(float radius, float spacing) {
  int n = 0;
  for_each_disc_point(radius, spacing, [&](int, int) { ++n; });
  return n;
}

void emitter_step(EmitterState& e, float spacing, float dt, std::vector<Vec3>& x,
                  std::vector<Vec3>& v) {
  if (!e.enabled || e.speed <= 0.0f) return;
  // the disc's frame: two unit vectors across the nozzle
  const Eigen::Vector3f d(e.direction.x, e.direction.y, e.direction.z);
  const Eigen::Vector3f a = d.unitOrthogonal(), b = d.cross(a);
  const Vec3 e1{a.x(), a.y(), a.z()}, e2{b.x(), b.y(), b.z()};
  const Vec3 vel = e.speed * e.direction;
  e.advanced += e.speed * dt;
  // a layer per spacing travelled (up to float rounding in the sum of the steps)
  const float due = spacing * (1.0f - 1e-5f);
  while (e.advanced >= due) {
    e.advanced -= spacing;
    // this layer left the disc `advanced` metres ago
    const Vec3 c = e.position + e.advanced * e.direction;
    for_each_disc_point(e.radius, spacing, [&](int i, int j) {
      x.push_back(c + (float(i) * spacing) * e1 + (float(j) * spacing) * e2);
      v.push_back(vel);
    });
  }
}

}  // namespace swsph
