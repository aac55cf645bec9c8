// Diagnostics of a depth grid, for the mesher's tests and benchmarks (not part of the public API).
#pragma once
#include "swsph/mesh.hpp"

namespace swsph {

// Holes: uncovered nodes that no path of uncovered nodes (4-neighbours) joins to the grid's
// border, i.e. uncovered nodes inside the silhouette; `regions` counts their connected groups.
struct HoleStats {
  long covered_nodes = 0;
  long hole_nodes = 0;
  long regions = 0;
};
HoleStats count_holes(const DepthGrid& g);

}  // namespace swsph
