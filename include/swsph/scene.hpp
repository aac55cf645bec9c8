// A scene: domain, terrain, obstacles, initial water (2D layer and 3D particles), camera and
// parameters. Loaded from JSON (schema: docs/scene-format.md); every problem is reported as a
// swsph::Error naming the key and what is wrong.
#pragma once
#include "swsph/export.h"
#include <array>
#include <string>
#include <vector>

#include "swsph/params.hpp"

namespace swsph {

struct Bump {  // Gaussian bump: height * exp(-|xz - center|^2 / radius^2)
  float cx, cz, radius, height;
};

struct TerrainDesc {
  enum class Type { Flat, Slope, Bumps, HeightMap };
  Type type = Type::Flat;
  float height = 0.0f;                 // base height (m)
  float slope_x = 0.0f, slope_z = 0.0f;  // dH/dx, dH/dz of the plane (slope)
  std::vector<Bump> bumps;             // bumps (type Bumps), added to the plane
  // Height map: heights[j * nx + i] at x = min_x + i * (max_x - min_x) / (nx - 1), likewise z.
  std::string file;
  float map_min_x = 0, map_min_z = 0, map_max_x = 0, map_max_z = 0;
  float height_scale = 1.0f;           // m per unit of the file's values (PNG: per 65535)
  int nx = 0, nz = 0;
  std::vector<float> heights;          // m, after scale and base height are applied
};

struct Obstacle {  // a solid standing on the ground from y = -inf up to y = top
  enum class Type { Box, Cylinder };
  Type type = Type::Box;
  float min_x = 0, min_z = 0, max_x = 0, max_z = 0;  // box
  float cx = 0, cz = 0, radius = 0;                   // cylinder
  float top = 0;                                      // m
};

struct Water2D {  // a 2D water region filled at spacing_2d
  enum class Shape { Rectangle, Disc };
  Shape shape = Shape::Rectangle;
  float min_x = 0, min_z = 0, max_x = 0, max_z = 0;  // rectangle
  float cx = 0, cz = 0, radius = 0;                   // disc
  bool has_surface = false;  // depth given as a surface height y instead of a depth
  float depth = 0;           // m
  float surface = 0;         // m
  float vx = 0, vz = 0;      // m/s
};

struct Water3D {  // a 3D water body filled at spacing_3d
  enum class Shape { Block, Sphere };
  Shape shape = Shape::Block;
  std::array<float, 3> min{}, max{};  // block
  std::array<float, 3> center{};      // sphere
  float radius = 0;
  std::array<float, 3> velocity{};
};

struct Camera {
  std::array<float, 3> position{0, 5, 10};
  std::array<float, 3> target{0, 0, 0};
  float fov_deg = 45.0f;  // vertical field of view
  int width = 1280, height = 720;
  bool given = false;     // false: a default camera framing the domain is used
};

// A 2D source or sink (Solver::add_source_2d): water added to (rate > 0) or removed from
// (rate < 0) the 2D layer over a disc, rate in m^3/s. Each 2D particle in the disc gains its share
// by the area it stands for, so a disc covered by water gains rate x dt a step; water is added
// only where the layer has particles, and a sink leaves each particle 1 mm of water
// (docs/equations.md, "Sources and sinks"). Counters::mass_added_2d/_removed_2d say what was.
struct Source2D {
  float center_x = 0, center_z = 0;
  float radius = 0;  // m, > 0
  float rate = 0;    // m^3/s
  bool enabled = true;
};

// A 3D emitter (Solver::add_emitter): a nozzle at `position` facing `direction` (any length but
// 0) sends 3D particles at `speed` through a disc of `radius`: the 3D rest lattice, one layer of
// the disc's lattice points each time the column advances spacing_3d, about
// pi radius^2 speed m^3/s. Particles that do not fit max_particles_3d are refused and counted
// (near the capacity a layer may be cut short).
struct Emitter3D {
  float position[3] = {0, 0, 0};
  float direction[3] = {0, -1, 0};
  float speed = 1;      // m/s, > 0
  float radius = 0.1f;  // m, at least half of spacing_3d
  bool enabled = true;
};

// A rigid body the engine moves (Solver::add_body; docs/equations.md, "Bodies"): a box or an
// upright cylinder, its pose (centre, rotation about y) and velocity set between steps. The 2D
// layer under it carries the pressure that keeps its surface at the body's bottom (a floating
// body displaces water, a moving one pushes it ahead and leaves a wake); a body reaching the
// ground is a moving wall to the 2D layer; 3D particles collide with its solid. The engine
// integrates it from Solver::body_force.
struct Body {
  enum class Shape : int { Box = 0, Cylinder = 1 };
  Shape shape = Shape::Box;
  float half_extents[3] = {0.5f, 0.5f, 0.5f};  // box: half sizes along its x, y, z; cylinder:
                                               // radius, half height, (unused)
  float position[3] = {0, 0, 0};  // centre, world
  float yaw = 0;                  // rotation about y (rad): the body's x axis is (cos, 0, -sin)
  float velocity[3] = {0, 0, 0};  // of the centre (m/s)
  float yaw_rate = 0;             // rad/s about y
};

// A Body from plain arrays (what the C ABI and Python hand over).
SWSPH_API Body make_body(Body::Shape shape, const float half_extents[3], const float position[3],
                         float yaw, const float velocity[3], float yaw_rate);

struct Scene {
  std::string name;
  std::string description;
  std::string path;                    // file the scene came from ("" if built in code)
  std::array<float, 3> domain_min{0, 0, 0}, domain_max{1, 1, 1};  // walls; y range bounds 3D particles
  TerrainDesc terrain;
  std::vector<Obstacle> obstacles;
  std::vector<Water2D> water_2d;
  std::vector<Water3D> water_3d;
  std::vector<Source2D> sources_2d;  // added when a solver is built (Solver::add_source_2d)
  std::vector<Emitter3D> emitters;   // likewise (Solver::add_emitter)
  Camera camera;
  Params params;
  int default_steps = 400;             // steps `swsph run` / `swsph bench` take unless told
};

// Parses and validates a scene file. Throws swsph::Error("FILE: key: problem").
SWSPH_API Scene load_scene(const std::string& path);
// Parses from text; `origin` names the source in messages and resolves relative paths.
SWSPH_API Scene parse_scene(const std::string& json_text, const std::string& origin);
// Checks a scene built in code (the loader calls it too). Throws swsph::Error.
SWSPH_API void validate_scene(const Scene& s);
// Terrain height H(x, z) of a scene (obstacles excluded).
SWSPH_API float terrain_height(const TerrainDesc& t, float x, float z);

}  // namespace swsph
