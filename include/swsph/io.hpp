// Frame export: binary little-endian PLY with named per-vertex properties that ParaView, Blender
// and Houdini read: x y z (position), vx vy vz (velocity), depth (2D particles; 0 otherwise),
// kind (0 surface 2D particle, 1 3D particle, 2 ghost), id.
#pragma once
#include <string>

#include "swsph/solver.hpp"

namespace swsph {
void write_ply(const std::string& path, const Snapshot& s, bool with_ghosts);
}
