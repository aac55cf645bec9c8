// 3D water dropped onto a lid: a 0.5 m square tank without a 2D layer, a box reaching past its
// walls with its top 0.25 m up and its centre off the tank's centre, and a 0.2 m deep block of
// 3D water let go 0.1 m above it. Shared by the body-force test and its CUDA parity test.
#pragma once
#include "swsph/swsph.hpp"

namespace swsph_test {

inline swsph::Scene lid_tank() {
  swsph::Scene s;
  s.name = "bodies_lid";
  s.domain_min = {0.0f, 0.0f, 0.0f};
  s.domain_max = {0.5f, 1.0f, 0.5f};
  s.params.spacing_2d = 0.1f;
  s.params.spacing_3d = 0.04f;
  swsph::Water3D w;
  w.shape = swsph::Water3D::Shape::Block;
  w.min = {0.0f, 0.35f, 0.0f};
  w.max = {0.5f, 0.55f, 0.5f};
  s.water_3d.push_back(w);
  return s;
}

// The lid: centre (0.35, 0.2, 0.2), half extents 0.4 x 0.05 x 0.4 (top at 0.25).
inline swsph::Body lid_body() {
  swsph::Body b;
  b.half_extents[0] = 0.4f;
  b.half_extents[1] = 0.05f;
  b.half_extents[2] = 0.4f;
  b.position[0] = 0.35f;
  b.position[1] = 0.2f;
  b.position[2] = 0.2f;
  return b;
}

}  // namespace swsph_test
