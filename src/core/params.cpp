#include "swsph/params.hpp"

#include <cmath>
#include <functional>
#include <sstream>

#include "swsph/error.hpp"

namespace swsph {
namespace {

struct Entry {
  ParamInfo info;
  float Params::*f = nullptr;
  int Params::*i = nullptr;
  bool Params::*b = nullptr;
  // Choice parameters are read and written through these two.
  std::function<int(const Params&)> get_choice;
  std::function<void(Params&, int)> set_choice;
};

Entry real(const char* name, const char* unit, float Params::*m, double lo, double hi,
           const char* desc) {
  Entry e;
  Params d;
  e.info = {name, unit, ParamInfo::Type::Real, double(d.*m), lo, hi, {}, desc};
  e.f = m;
  return e;
}
Entry integer(const char* name, const char* unit, int Params::*m, double lo, double hi,
              const char* desc) {
  Entry e;
  Params d;
  e.info = {name, unit, ParamInfo::Type::Int, double(d.*m), lo, hi, {}, desc};
  e.i = m;
  return e;
}
Entry boolean(const char* name, bool Params::*m, const char* desc) {
  Entry e;
  Params d;
  e.info = {name, "", ParamInfo::Type::Bool, d.*m ? 1.0 : 0.0, 0, 1, {}, desc};
  e.b = m;
  return e;
}

// A choice between two values of an enum member, named names[0] and names[1]; its default is
// the index of Params{}'s value.
template <class E>
Entry choice(const char* name, E Params::*m, E first, E second,
             std::vector<std::string> names, const char* desc) {
  Entry e;
  Params d;
  e.info = {name, "", ParamInfo::Type::Choice, d.*m == first ? 0.0 : 1.0, 0, 1, std::move(names),
            desc};
  e.get_choice = [m, first](const Params& p) { return p.*m == first ? 0 : 1; };
  e.set_choice = [m, first, second](Params& p, int v) { p.*m = v == 0 ? first : second; };
  return e;
}

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = [] {
    std::vector<Entry> t;
    using P = Params;
    t.push_back(real("dt", "s", &P::dt, 1e-5, 0.1, "time step (paper: 0.005)"));
    t.push_back(real("gravity", "m/s^2", &P::gravity, 0.0, 100.0, "gravity g, acting along -y"));
    t.push_back(real("rest_density", "kg/m^3", &P::rest_density, 1.0, 1e5,
                     "rest density rho0 of water (eq. 3)"));
    t.push_back(real("ext_accel_x", "m/s^2", &P::ext_accel_x, -100.0, 100.0,
                     "external horizontal acceleration a_ext, x component (eq. 4, 5)"));
    t.push_back(real("ext_accel_z", "m/s^2", &P::ext_accel_z, -100.0, 100.0,
                     "external horizontal acceleration a_ext, z component (eq. 4, 5)"));

    t.push_back(real("spacing_2d", "m", &P::spacing_2d, 1e-4, 100.0,
                     "lattice spacing at which 2D water regions are filled"));
    t.push_back(real("kernel_ratio_2d", "1", &P::kernel_ratio_2d, 1.5, 6.0,
                     "2D kernel support radius in units of spacing_2d"));
    t.push_back(real("viscosity_2d", "m^2/s", &P::viscosity_2d, 0.0, 10.0,
                     "kinematic viscosity nu of the 2D layer (eq. 5)"));
    t.push_back(real("speed_limit_2d", "1", &P::speed_limit_2d, 0.0, 100.0,
                     "2D speed clamp as a multiple of sqrt(g h); 0 turns it off (preset paper: 1)"));
    t.push_back(choice("wall_contact", &P::wall_contact, WallContact::Stop, WallContact::Slip,
                       {"stop", "slip"},
                "2D particle touching a wall or obstacle: slip (normal velocity removed) or stop "
                "(velocity 0; preset paper)"));
    t.push_back(choice("smoothing_2d", &P::smoothing_2d, Smoothing2D::Fixed, Smoothing2D::Variable,
                       {"fixed", "variable"},
                "2D kernel support: variable (each particle's R_i = R0 sqrt(A_i / A0) follows its "
                "density, with the grad-h terms; docs/equations.md) or fixed R0 = kernel_ratio_2d "
                "spacing_2d (preset paper)"));
    t.push_back(real("smoothing_max_2d", "1", &P::smoothing_max_2d, 1.0, 4.0,
                     "largest variable 2D support radius, in units of kernel_ratio_2d spacing_2d "
                     "(thin layers and fronts; the boundary layers and the search follow it)"));
    t.push_back(real("shock_alpha_2d", "1", &P::shock_alpha_2d, 0.0, 10.0,
                     "2D shock capturing: coefficient alpha of the dissipation between approaching "
                     "particles, signal speed sqrt(g h_i) + sqrt(g h_j) (0 = off; preset paper: 0)"));
    t.push_back(real("split_ratio_2d", "1", &P::split_ratio_2d, 0.0, 4.0,
                     "particle splitting: a 2D particle whose variable support reaches "
                     "split_ratio_2d kernel_ratio_2d spacing_2d splits into two halves along its "
                     "sparsest direction (thin water and fronts; docs/equations.md; 0 = off; the "
                     "fixed support never splits)"));
    t.push_back(integer("split_levels_2d", "1", &P::split_levels_2d, 0, 8,
                        "times a 2D particle may split (its mass down to 2^-levels of its own)"));

    t.push_back(real("spacing_3d", "m", &P::spacing_3d, 1e-4, 100.0,
                     "rest spacing of 3D particles; a 3D particle's mass is rho0 spacing_3d^3"));
    t.push_back(real("kernel_ratio_3d", "1", &P::kernel_ratio_3d, 1.5, 5.0,
                     "3D kernel support radius in units of spacing_3d"));
    t.push_back(integer("pbf_iterations", "1", &P::pbf_iterations, 1, 100,
                        "PBF constraint iterations per step"));
    t.push_back(choice("pbf_gradient", &P::pbf_gradient, PbfGradient::Poly6, PbfGradient::Spiky,
                       {"poly6", "spiky"},
                       "kernel gradient in the PBF constraint: spiky (Macklin & Mueller) or poly6 "
                       "(the exact gradient of the density; lets particles clump, docs/pbf.md)"));
    t.push_back(real("pbf_relaxation", "1", &P::pbf_relaxation, 0.0, 100.0,
                     "constraint force mixing eps of the PBF lambda denominator, as a fraction "
                     "of the rest lattice's sum |grad C|^2 (docs/pbf.md)"));
    t.push_back(real("scorr_k", "1", &P::scorr_k, 0.0, 10.0,
                     "tensile correction strength k, in units of the rest lambda (Macklin & Mueller: 0.1; "
                     "0 = off, docs/pbf.md)"));
    t.push_back(integer("scorr_n", "1", &P::scorr_n, 1, 8,
                        "tensile correction exponent n (Macklin & Mueller: 4)"));
    t.push_back(real("scorr_dq", "1", &P::scorr_dq, 0.0, 0.9,
                     "tensile correction |dq| as a fraction of the 3D support radius (0.1 to 0.3)"));
    t.push_back(real("xsph_c", "1", &P::xsph_c, 0.0, 1.0,
                     "XSPH viscosity coefficient c (Macklin & Mueller: 0.01; docs/pbf.md)"));
    t.push_back(real("vorticity_eps", "m/s", &P::vorticity_eps, 0.0, 100.0,
                     "vorticity confinement strength eps: acceleration eps (N x omega)"));
    t.push_back(real("collision_restitution", "1", &P::collision_restitution, 0.0, 1.0,
                     "normal restitution of 3D particles at walls, terrain and obstacles"));
    t.push_back(real("collision_friction", "1", &P::collision_friction, 0.0, 2.0,
                     "Coulomb friction of 3D particles at walls, terrain and obstacles"));
    t.push_back(integer("max_particles_3d", "1", &P::max_particles_3d, 0, 1 << 28,
                        "capacity of the 3D particle arrays; spawns beyond it are refused"));
    t.push_back(real("body_stiffness", "1", &P::body_stiffness, 0.0, 100.0,
                     "kappa of the bodies' pressure head on the 2D layer, kappa x the water above a "
                     "body's bottom (bodies.h; stiffer keeps the surface nearer the bottom, "
                     "needs a smaller dt)"));
    t.push_back(integer("grid_buckets", "1", &P::grid_buckets, 0, 1 << 30,
                        "most buckets of a neighbour grid's table (0: the larger of 2^21 and "
                        "twice the grid's particles); far cells beyond share buckets"));
    t.push_back(integer("cells_per_support_2d", "1", &P::cells_per_support_2d, 1, 4,
                        "2D neighbour grid cells across the support R0 (cell R0 / this): finer "
                        "cells test fewer candidates a neighbour walk, coarser cells walk fewer "
                        "rows; the physics is the same, the sums' rounding is not"));

    t.push_back(real("alpha_height", "1", &P::alpha_height, 0.0, 1.0,
                     "spawn height blend alpha_height of eq. 8 (paper: 0 to 0.3)"));
    t.push_back(choice("spawn_thresholds", &P::spawn_thresholds, SpawnThresholds::Scaled,
                       SpawnThresholds::Paper,
                       {"scaled", "paper"},
                "form of the spawn thresholds: scaled (gamma_3d_ratio, gamma_top_ratio, "
                "gamma_steep_ratio: one set for any scene size) or paper (gamma_3d, gamma_top, "
                "gamma_steep in m/s and m, set per scene; preset paper)"));
    t.push_back(real("gamma_3d", "m/s", &P::gamma_3d, 0.0, 1e6,
                     "spawn_thresholds paper: depth rise rate above which a 2D particle spawns "
                     "(eq. 6)"));
    t.push_back(real("gamma_top", "m", &P::gamma_top, 0.0, 1e6,
                     "spawn_thresholds paper: hdiff at or below which a spawn is a Top particle"));
    t.push_back(real("gamma_steep", "m", &P::gamma_steep, 0.0, 1e6,
                     "spawn_thresholds paper: hdiff at or above which a spawn is a Steep particle"));
    t.push_back(real("gamma_3d_ratio", "1", &P::gamma_3d_ratio, 0.0, 1e3,
                     "spawn_thresholds scaled: depth rise rate above which a 2D particle spawns, "
                     "in units of sqrt(g h), h its depth (eq. 6)"));
    t.push_back(real("gamma_top_ratio", "1", &P::gamma_top_ratio, 0.0, 1e3,
                     "spawn_thresholds scaled: hdiff at or below which a spawn is a Top particle, "
                     "in units of the 2D support radius"));
    t.push_back(real("gamma_steep_ratio", "1", &P::gamma_steep_ratio, 0.0, 1e3,
                     "spawn_thresholds scaled: hdiff at or above which a spawn is a Steep "
                     "particle, in units of the 2D support radius"));
    t.push_back(real("k_top", "1", &P::k_top, 0.0, 100.0, "Top vertical speed coefficient (eq. 10)"));
    t.push_back(real("k_steep", "1", &P::k_steep, 0.0, 100.0,
                     "Steep vertical speed coefficient (eq. 12)"));
    t.push_back(choice("mass_mode", &P::mass_mode, MassMode::Conserve, MassMode::Paper,
                       {"conserve", "paper"},
                "conserve: a spawn takes its mass from the 2D particle and deletion gives it back; "
                "paper: spawning adds water and deletion removes it"));
    t.push_back(real("delete_radius_ratio", "1", &P::delete_radius_ratio, 0.1, 1.0,
                     "deletion neighbourhood radius l2D in units of the 2D support radius"));
    t.push_back(boolean("dry_landing", &P::dry_landing,
                        "3D water at rest on dry ground becomes 2D particles, and at rest just above "
                        "the 2D surface is deleted into it (docs/hybrid.md; preset paper: off)"));
    t.push_back(real("land_speed_ratio", "1", &P::land_speed_ratio, 0.0, 100.0,
                     "a 3D particle is at rest when its vertical speed is below land_speed_ratio "
                     "sqrt(g spacing_3d)"));
    t.push_back(integer("max_particles_2d", "1", &P::max_particles_2d, 0, 1 << 23,
                        "capacity of the 2D arrays; landings and splits beyond it are refused (0: "
                        "the initial 2D count plus a quarter of it, at least 4096, where the scene "
                        "has 2D water and dry_landing is on or particles can split; else the "
                        "initial count)"));

    t.push_back(boolean("ghosts", &P::ghosts, "produce ghost particles for meshing (eq. 15)"));
    t.push_back(real("k_ghost", "1", &P::k_ghost, 0.0, 16.0,
                     "ghosts cover k_ghost times the step's displacement"));
    t.push_back(real("gamma_ghost_ratio", "1", &P::gamma_ghost_ratio, 0.0, 100.0,
                     "displacement threshold gamma_ghost in units of r2D (paper: 0.5)"));
    t.push_back(real("radius_ratio_2d", "1", &P::radius_ratio_2d, 0.05, 4.0,
                     "2D particle radius r2D in units of spacing_2d"));
    t.push_back(integer("max_ghosts", "1", &P::max_ghosts, 0, 1 << 28,
                        "capacity of the ghost array; ghosts beyond it are dropped and counted"));

    t.push_back(real("ssm_grid_px", "px", &P::ssm_grid_px, 1.0, 64.0,
                     "screen space mesh depth grid spacing"));
    t.push_back(real("ssm_radius_ratio", "1", &P::ssm_radius_ratio, 0.1, 10.0,
                     "splat radius in units of the particle radius"));
    t.push_back(real("ssm_zmax_ratio", "1", &P::ssm_zmax_ratio, 0.1, 100.0,
                     "depth jump z_max that makes a silhouette, in units of the splat radius"));
    t.push_back(integer("ssm_filter_passes", "1", &P::ssm_filter_passes, 0, 32,
                        "binomial depth smoothing passes"));
    t.push_back(integer("ssm_silhouette_passes", "1", &P::ssm_silhouette_passes, 0, 32,
                        "silhouette vertex smoothing passes"));
    return t;
  }();
  return table;
}

const Entry& find(const std::string& name) {
  for (const auto& e : entries())
    if (e.info.name == name) return e;
  throw Error("unknown parameter '" + name + "' (see `swsph params`)");
}

std::string range_text(const ParamInfo& i) {
  std::ostringstream s;
  s << "[" << i.min << ", " << i.max << "]";
  return s.str();
}

}  // namespace

// The parameters that may change between steps: they enter a step only through the constants
// (SimConst: Params and what make_sim_const derives from it), never through buffer sizes, grid
// geometry, particle masses, the filled lattice or the set of stages a step runs. The others
// (spacings, kernel ratios, rest density, capacities, ghosts on/off, radius_ratio_2d) fix what
// the solver built; mass_mode too (a 3D particle spawned under one mode and deleted under the
// other would create or lose its mass).
const char* const kRunTimeParams[] = {
    "dt", "gravity", "ext_accel_x", "ext_accel_z", "viscosity_2d", "speed_limit_2d",
    "wall_contact", "shock_alpha_2d", "pbf_iterations", "pbf_gradient", "pbf_relaxation", "scorr_k", "scorr_n",
    "scorr_dq", "xsph_c", "vorticity_eps", "collision_restitution", "collision_friction",
    "alpha_height", "spawn_thresholds", "gamma_3d", "gamma_top", "gamma_steep", "gamma_3d_ratio",
    "gamma_top_ratio", "gamma_steep_ratio", "k_top", "k_steep", "delete_radius_ratio",
    "land_speed_ratio", "k_ghost", "gamma_ghost_ratio", "ssm_grid_px", "ssm_radius_ratio",
    "ssm_zmax_ratio", "ssm_filter_passes", "ssm_silhouette_passes", "body_stiffness"};

const std::vector<ParamInfo>& params_table() {
  static const std::vector<ParamInfo> infos = [] {
    std::vector<ParamInfo> v;
    for (const auto& e : entries()) {
      v.push_back(e.info);
      for (const char* r : kRunTimeParams) v.back().run_time |= e.info.name == r;
    }
    return v;
  }();
  return infos;
}

std::vector<std::string> preset_names() { return {"default", "paper"}; }

Params preset_params(const std::string& name) {
  Params p;
  if (name == "default") return p;
  if (name == "paper") {
    p.wall_contact = WallContact::Stop;
    p.speed_limit_2d = 1.0f;
    p.smoothing_2d = Smoothing2D::Fixed;
    p.shock_alpha_2d = 0.0f;
    p.dry_landing = false;
    p.spawn_thresholds = SpawnThresholds::Paper;
    // Table 1's scene-1 column, as for gamma_3d, gamma_top and gamma_steep; the defaults of
    // these two are the shared set of the scaled form (docs/hybrid.md §5)
    p.alpha_height = 0.3f;
    p.k_steep = 0.2f;
    return p;
  }
  throw Error("unknown preset '" + name + "' (expected default, paper)");
}

std::vector<std::string> run_time_params() {
  std::vector<std::string> v;
  for (const ParamInfo& i : params_table())
    if (i.run_time) v.push_back(i.name);
  return v;
}

void set_param_value(Params& p, const std::string& name, double value) {
  const Entry& e = find(name);
  if (e.info.type == ParamInfo::Type::Bool) {
    if (value != 0.0 && value != 1.0)
      throw Error("parameter '" + name + "': expected 0 or 1, got " + std::to_string(value));
    return set_param_bool(p, name, value == 1.0);
  }
  if (e.info.type == ParamInfo::Type::Choice) {
    const double n = double(e.info.choices.size());
    if (!(value >= 0 && value < n && value == std::floor(value)))
      throw Error("parameter '" + name + "': choice index " + std::to_string(value) + " out of range");
    return e.set_choice(p, int(value));
  }
  set_param(p, name, value);
}

void set_param(Params& p, const std::string& name, double value) {
  const Entry& e = find(name);
  const ParamInfo& i = e.info;
  if (!std::isfinite(value))
    throw Error("parameter '" + name + "': value is not a finite number");
  switch (i.type) {
    case ParamInfo::Type::Choice: {
      std::string c;
      for (const auto& s : i.choices) c += (c.empty() ? "" : ", ") + ("\"" + s + "\"");
      throw Error("parameter '" + name + "': expected one of " + c + ", got a number");
    }
    case ParamInfo::Type::Bool:
      throw Error("parameter '" + name + "': expected true or false, got a number");
    case ParamInfo::Type::Int:
      if (value != std::floor(value))
        throw Error("parameter '" + name + "': expected an integer, got " + std::to_string(value));
      [[fallthrough]];
    case ParamInfo::Type::Real:
      if (value < i.min || value > i.max) {
        std::ostringstream s;
        s << "parameter '" << name << "': " << value << " is out of range " << range_text(i);
        throw Error(s.str());
      }
      if (e.f) p.*(e.f) = float(value);
      if (e.i) p.*(e.i) = int(value);
      return;
  }
}

void set_param_bool(Params& p, const std::string& name, bool value) {
  const Entry& e = find(name);
  if (!e.b) throw Error("parameter '" + name + "': expected a number, got true/false");
  p.*(e.b) = value;
}

void set_param_choice(Params& p, const std::string& name, const std::string& value) {
  const Entry& e = find(name);
  if (e.info.type == ParamInfo::Type::Bool) {
    if (value == "true" || value == "false") return set_param_bool(p, name, value == "true");
  }
  if (e.info.type != ParamInfo::Type::Choice)
    throw Error("parameter '" + name + "': expected a number, got the string \"" + value + "\"");
  for (size_t k = 0; k < e.info.choices.size(); ++k)
    if (e.info.choices[k] == value) return e.set_choice(p, int(k));
  std::string c;
  for (const auto& s : e.info.choices) c += (c.empty() ? "" : ", ") + ("\"" + s + "\"");
  throw Error("parameter '" + name + "': \"" + value + "\" is not one of " + c);
}

double get_param(const Params& p, const std::string& name) {
  const Entry& e = find(name);
  if (e.f) return p.*(e.f);
  if (e.i) return p.*(e.i);
  if (e.b) return p.*(e.b) ? 1.0 : 0.0;
  return e.get_choice(p);
}

std::string get_param_string(const Params& p, const std::string& name) {
  const Entry& e = find(name);
  if (e.info.type == ParamInfo::Type::Choice) return e.info.choices[size_t(e.get_choice(p))];
  if (e.b) return p.*(e.b) ? "true" : "false";
  std::ostringstream s;
  s << get_param(p, name);
  return s.str();
}

void validate(const Params& p) {
  // Per-key ranges (values may have been set directly in code, not through set_param).
  for (const auto& e : entries()) {
    const ParamInfo& i = e.info;
    if (i.type != ParamInfo::Type::Real && i.type != ParamInfo::Type::Int) continue;
    const double v = get_param(p, i.name);
    if (!std::isfinite(v)) throw Error("parameter '" + i.name + "': value is not a finite number");
    // a real parameter is stored as a float: its documented bounds are too (0.1f > 0.1)
    const bool real = i.type == ParamInfo::Type::Real;
    const double lo = real ? double(float(i.min)) : i.min, hi = real ? double(float(i.max)) : i.max;
    if (v < lo || v > hi) {
      std::ostringstream s;
      s << "parameter '" << i.name << "': " << v << " is out of range " << range_text(i);
      throw Error(s.str());
    }
  }
  if (p.gamma_top > p.gamma_steep)
    throw Error("parameters 'gamma_top' and 'gamma_steep': gamma_top must not exceed gamma_steep");
  if (p.gamma_top_ratio > p.gamma_steep_ratio)
    throw Error("parameters 'gamma_top_ratio' and 'gamma_steep_ratio': gamma_top_ratio must not "
                "exceed gamma_steep_ratio");
  if (p.smoothing_2d == Smoothing2D::Variable && p.split_ratio_2d > 0.0f &&
      (p.split_ratio_2d <= 1.0f || p.split_ratio_2d > p.smoothing_max_2d)) {
    std::ostringstream s;
    s << "parameters 'split_ratio_2d' and 'smoothing_max_2d': split_ratio_2d " << p.split_ratio_2d
      << " must lie above 1 and at most smoothing_max_2d " << p.smoothing_max_2d
      << " (the support never reaches it otherwise; 0 turns splitting off)";
    throw Error(s.str());
  }
  if (p.grid_buckets > 0 && p.grid_buckets < 27)
    throw Error("parameter 'grid_buckets': " + std::to_string(p.grid_buckets) +
                " is too few (0 for the automatic size, or at least 27: 3 buckets an axis)");
}

std::string params_help() {
  std::ostringstream s;
  s << "Parameters (scene file key \"params\"; name, unit, default, range, description; [run time]:\n"
       "may change while a solver runs, Solver::set_param):\n\n";
  for (const auto& i : params_table()) {
    s << "  " << i.name;
    if (!i.unit.empty() && i.unit != "1") s << " [" << i.unit << "]";
    if (i.run_time) s << " [run time]";
    s << "\n      default ";
    if (i.type == ParamInfo::Type::Choice) {
      s << "\"" << i.choices[size_t(i.def)] << "\", one of";
      for (const auto& c : i.choices) s << " \"" << c << "\"";
    } else if (i.type == ParamInfo::Type::Bool) {
      s << (i.def != 0 ? "true" : "false");
    } else {
      s << i.def << ", range " << range_text(i);
    }
    s << "\n      " << i.description << "\n";
  }
  return s.str();
}

}  // namespace swsph
