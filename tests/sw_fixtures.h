// Scenes built in code for the 2D shallow-water tests.
#pragma once
#include <cmath>
#include <vector>

#include "swsph/swsph.hpp"

namespace swsph_test {

// A straight channel along x (walls all round), still water of depth h0 for x < x_dam.
inline swsph::Scene ritter_channel(float h0, float spacing, float half_length, float width,
                                   float speed_limit) {
  swsph::Scene s;
  s.name = "ritter";
  s.domain_min = {-half_length, -1.0f, 0.0f};
  s.domain_max = {half_length, 2.0f, width};
  swsph::Water2D w;
  w.min_x = -half_length; w.max_x = 0.0f; w.min_z = 0.0f; w.max_z = width;
  w.depth = h0;
  s.water_2d.push_back(w);
  s.params.spacing_2d = spacing;
  s.params.max_particles_3d = 0;
  s.params.ghosts = false;
  s.params.speed_limit_2d = speed_limit;
  return s;
}

// Mean of `value` over 2D particles with |x - x0| < half_width.
template <class F>
double strip_mean(const swsph::Snapshot& s, double x0, double half_width, F value) {
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < s.x2.size(); ++i)
    if (std::abs(s.x2[i] - x0) < half_width) {
      sum += value(i);
      ++n;
    }
  return n ? sum / n : 0.0;
}

}  // namespace swsph_test
