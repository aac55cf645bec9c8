// Host arrays of a step (structure of POD vectors, as both backends hold or stage them) into the
// public Snapshot. Written once for both backends' download().
#pragma once
#include <cstddef>

#include "particles3d.h"
#include "shallow_water.h"
#include "swsph/solver.hpp"

namespace swsph {

struct HostArrays {
  // 2D particles: position, velocity, surface point, depth, mass, id
  const Vec2 *x2, *u2;
  const Vec3* s2;
  const float *h2, *m2;
  const int* id2;
  size_t n2;
  // 3D particles
  const Vec3 *x3, *v3;
  const int* id3;
  size_t n3;
  // ghosts
  const Vec3* xg;
  size_t ng;
};

void fill_snapshot(const HostArrays& a, Snapshot& o);

}  // namespace swsph
