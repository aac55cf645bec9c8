// A C++ program embedding swsph: an error thrown in the library is caught here as swsph::Error
// (its type crosses the shared library's boundary), and a 2D dam break keeps its mass.
#include <cmath>
#include <cstdio>
#include <numeric>

#include "swsph/swsph.hpp"

int main() {
  try {
    swsph::parse_scene("{ not json", "broken scene");
    std::fprintf(stderr, "consumer_cpp: a broken scene was accepted\n");
    return 1;
  } catch (const swsph::Error& e) {
    std::printf("consumer_cpp: refused as expected: %s\n", e.what());
  }
  const swsph::Scene scene = swsph::parse_scene(
      R"({"name": "consumer dam break", "domain": {"min": [-1, -1, -0.2], "max": [1, 1, 0.2]},
          "params": {"spacing_2d": 0.04, "dt": 0.002, "max_particles_3d": 0},
          "terrain": {"type": "flat", "height": 0},
          "water_2d": [{"shape": "rectangle", "min": [-1, -0.2], "max": [0, 0.2], "depth": 0.3}]})",
      "consumer scene");
  swsph::Solver solver(scene, "cpu");
  auto mass = [&] {
    const swsph::Snapshot s = solver.snapshot();
    return std::accumulate(s.mass2.begin(), s.mass2.end(), 0.0);
  };
  const double m0 = mass();
  solver.run(50);
  const double m1 = mass();
  std::printf("consumer_cpp: %s on %s, %ld 2D particles, mass %.6f -> %.6f kg\n",
              solver.backend_name().c_str(), solver.device_name().c_str(), solver.counters().n2d, m0, m1);
  if (!(m0 > 0) || std::abs(m1 - m0) > 1e-6 * m0) {
    std::fprintf(stderr, "consumer_cpp: mass changed\n");
    return 1;
  }
  return 0;
}
