// Simulation parameters. One table (params_table()) gives every parameter's name, unit, default,
// valid range and description; it drives the scene file's "params" keys, their validation and
// `swsph params`. Defaults follow the paper (dt = 0.005, Table 1's scene-1 column) and Macklin &
// Mueller 2013 for PBF; docs/equations.md (2D), docs/pbf.md (PBF) and docs/hybrid.md (coupling) say why each was chosen.
#pragma once
#include "swsph/export.h"
#include <string>
#include <vector>

namespace swsph {

enum class WallContact { Stop, Slip };   // "stop": paper (velocity set to 0); "slip": normal part only
enum class MassMode { Conserve, Paper };  // spawning/deletion moves mass (conserve) or creates/destroys it
enum class PbfGradient { Poly6, Spiky };  // kernel gradient of the PBF density constraint
// 2D kernel support: fixed (R = kernel_ratio_2d spacing_2d, the paper) or following each
// particle's own density (docs/equations.md, "Variable smoothing length")
enum class Smoothing2D { Fixed, Variable };
// The form of the spawn thresholds (docs/hybrid.md §1): "scaled" (dimensionless, one set for any
// scene size) or "paper" (the paper's gamma_3d in m/s and gamma_top, gamma_steep in m)
enum class SpawnThresholds { Scaled, Paper };

struct Params {
  // --- time and physics ---
  float dt = 0.005f;               // s
  float gravity = 9.81f;           // m/s^2, along -y
  float rest_density = 1000.0f;    // kg/m^3
  float ext_accel_x = 0.0f;        // m/s^2, external horizontal acceleration a_ext
  float ext_accel_z = 0.0f;        // m/s^2

  // --- 2D shallow-water layer (docs/paper.md §1) ---
  float spacing_2d = 0.05f;          // m, lattice spacing the 2D water is filled at
  float kernel_ratio_2d = 4.0f;      // support radius / spacing_2d (Wendland C2)
  float viscosity_2d = 0.01f;        // m^2/s, kinematic viscosity nu of eq. 5
  float speed_limit_2d = 0.0f;       // multiple of sqrt(g h) the speed is clamped to; 0 = off
                                     // (the paper's preset: 1)
  WallContact wall_contact = WallContact::Slip;  // the paper's preset: Stop
  Smoothing2D smoothing_2d = Smoothing2D::Variable;  // the paper's preset: Fixed
  float smoothing_max_2d = 2.0f;     // largest variable support / the fixed support
  float shock_alpha_2d = 1.0f;       // compression-only dissipation coefficient (paper preset: 0)
  float split_ratio_2d = 1.65f;      // a particle whose variable support reaches this many R0
                                     // splits in two (0 = off; never with the fixed support)
  int split_levels_2d = 2;           // times a 2D particle may split (mass down to 2^-levels)

  // --- 3D Position Based Fluids (docs/paper.md §2) ---
  float spacing_3d = 0.05f;          // m, rest spacing of 3D particles
  float kernel_ratio_3d = 2.0f;      // support radius / spacing_3d
  int pbf_iterations = 4;            // constraint iterations per step
  PbfGradient pbf_gradient = PbfGradient::Spiky;  // Macklin & Mueller; docs/pbf.md
  float pbf_relaxation = 2.0f;       // eps in the lambda denominator / rest sum |grad C|^2
  float scorr_k = 0.0f;              // tensile correction strength (off; docs/pbf.md)
  int scorr_n = 4;                   // tensile correction exponent
  float scorr_dq = 0.2f;             // |dq| / support radius
  float xsph_c = 0.05f;              // XSPH viscosity coefficient (Macklin & Mueller: 0.01)
  float vorticity_eps = 0.01f;       // m/s, vorticity confinement: a = eps (N x omega)
  float collision_restitution = 0.0f;// normal restitution at walls, terrain, obstacles
  float collision_friction = 0.0f;   // Coulomb friction of 3D particles at solid contacts
  int max_particles_3d = 200000;     // capacity of the 3D particle arrays
  int grid_buckets = 0;              // most buckets of a neighbour grid's table (0: automatic)
  int cells_per_support_2d = 2;      // 2D grid cells across the support R0 (cell = R0 / this)
  float body_stiffness = 5.0f;       // kappa of the bodies' pressure head (bodies.h)

  // --- spawning (docs/paper.md §3, Table 1; docs/hybrid.md §1) ---
  float alpha_height = 0.0f;         // eq. 8 (Table 1, scene 1: 0.3; the paper's preset keeps it)
  SpawnThresholds spawn_thresholds = SpawnThresholds::Scaled;  // the paper's preset: Paper
  float gamma_3d = 3.0f;             // m/s, depth rise rate that spawns (form "paper")
  float gamma_top = 0.10f;           // m (form "paper")
  float gamma_steep = 0.15f;         // m (form "paper")
  float gamma_3d_ratio = 1.5f;       // rise rate / sqrt(g h) that spawns (form "scaled")
  float gamma_top_ratio = 0.25f;     // hdiff / 2D support radius (form "scaled")
  float gamma_steep_ratio = 0.375f;  // hdiff / 2D support radius (form "scaled")
  float k_top = 0.3f;
  float k_steep = 0.0f;  // eq. 12 (Table 1, scene 1: 0.2; the paper's preset keeps it)
  MassMode mass_mode = MassMode::Conserve;

  // --- deletion (docs/paper.md §4) and dry landing (docs/hybrid.md, "Dry landing") ---
  float delete_radius_ratio = 1.0f;  // l2D / 2D support radius
  bool dry_landing = true;           // 3D water at rest on dry ground joins the 2D layer
                                     // (the paper's preset: off, 3D particles stay 3D)
  float land_speed_ratio = 0.5f;     // at rest: |v_y| below this x sqrt(g spacing_3d)
  int max_particles_2d = 0;          // capacity of the 2D arrays (0: automatic, coupling.h)

  // --- ghost particles (docs/paper.md §5, eq. 15) ---
  bool ghosts = true;
  float k_ghost = 2.0f;
  float gamma_ghost_ratio = 0.5f;    // gamma_ghost / r2D
  float radius_ratio_2d = 0.5f;      // r2D / spacing_2d
  int max_ghosts = 400000;

  // --- screen space meshes (docs/paper.md §5) ---
  float ssm_grid_px = 2.0f;          // px, depth grid spacing
  float ssm_radius_ratio = 1.0f;     // splat radius / particle radius
  float ssm_zmax_ratio = 1.8f;       // z_max / splat radius
  int ssm_filter_passes = 1;
  int ssm_silhouette_passes = 3;

  // derived quantities
  float support_2d() const { return kernel_ratio_2d * spacing_2d; }
  float support_3d() const { return kernel_ratio_3d * spacing_3d; }
  float mass_3d() const { return rest_density * spacing_3d * spacing_3d * spacing_3d; }
  float radius_2d() const { return radius_ratio_2d * spacing_2d; }
  float delete_radius() const { return delete_radius_ratio * support_2d(); }
};

struct ParamInfo {
  enum class Type { Real, Int, Bool, Choice };
  std::string name;
  std::string unit;
  Type type;
  double def, min, max;            // for Choice: index of the default
  std::vector<std::string> choices;
  std::string description;
  bool run_time = false;  // may change between steps of a running solver (Solver::set_param)
};

// The table, in display order.
SWSPH_API const std::vector<ParamInfo>& params_table();
// Sets one parameter from a number (Real/Int/Bool) after validating type and range.
// Throws swsph::Error naming the key and the problem.
SWSPH_API void set_param(Params& p, const std::string& name, double value);
SWSPH_API void set_param_bool(Params& p, const std::string& name, bool value);
SWSPH_API void set_param_choice(Params& p, const std::string& name, const std::string& value);
SWSPH_API double get_param(const Params& p, const std::string& name);
SWSPH_API std::string get_param_string(const Params& p, const std::string& name);
// Sets a parameter from its number as get_param gives it (a choice's index, a boolean's 0 or 1,
// else the value), with set_param's checks.
SWSPH_API void set_param_value(Params& p, const std::string& name, double value);
// The parameters that may change while a solver runs (ParamInfo::run_time), in table order.
SWSPH_API std::vector<std::string> run_time_params();
// Presets: named sets of parameter values a scene starts from (scene key "preset"), before its
// own "params". "default" is Params{}; "paper" is the paper's rules where they differ from the
// defaults: wall_contact "stop" (a 2D particle touching a wall stops) and speed_limit_2d 1 (the
// sqrt(g h) clamp), which the defaults leave off because they change the flow with the channel's
// width and forbid supercritical flow (docs/equations.md, "Walls and the speed clamp"); the
// fixed 2D support without the shock term (smoothing_2d "fixed", shock_alpha_2d 0), where the
// defaults let the support follow the density and hold bores by the shock term; dry_landing
// off (3D water that lands on dry ground stays 3D; docs/hybrid.md, "Dry landing"); and
// spawn_thresholds "paper" (gamma_3d, gamma_top, gamma_steep in m/s and m, set per scene), which
// the defaults replace by the scaled form that one set serves at any scene size (docs/hybrid.md),
// with Table 1's scene-1 alpha_height 0.3 and k_steep 0.2, where the defaults' shared set has 0
// (docs/hybrid.md §5).
SWSPH_API Params preset_params(const std::string& name);
SWSPH_API std::vector<std::string> preset_names();
// Checks relations between parameters (gamma_top <= gamma_steep, ...). Throws swsph::Error.
SWSPH_API void validate(const Params& p);
// The help text of `swsph params`.
SWSPH_API std::string params_help();

}  // namespace swsph
