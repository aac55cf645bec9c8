#include "setup.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "coupling.h"
#include "host_grid.h"
#include "kernels.h"
#include "pbf.h"
#include "shallow_water.h"
#include "swsph/error.hpp"

namespace swsph {

float lattice_factor_2d(float s, float R, float ax, float az) {
  const int k = int(std::ceil(R / s)) + 1;
  double sum = 0.0;
  for (int i = -k; i <= k; ++i)
    for (int j = -k; j <= k; ++j)
      sum += SwKernel(R).W(s * std::sqrt(float(i * i) * ax * ax + float(j * j) * az * az));
  return float(sum * double(s) * double(s) * double(ax) * double(az));
}

Lattice2D lattice_2d(const SimConst& c) {
  const float s = c.params.spacing_2d;
  auto axis = [s](float extent, int* n, float* stretch) {
    *n = int(std::floor(extent / s + 1e-3f));
    const bool whole = std::fabs(extent - float(*n) * s) <= 1e-3f * s;
    *stretch = whole || *n == 0 ? 1.0f : extent / (float(*n) * s);
  };
  Lattice2D l{};
  axis(c.domain_max.x - c.domain_min.x, &l.nx, &l.ax);
  axis(c.domain_max.z - c.domain_min.z, &l.nz, &l.az);
  return l;
}

float lattice_density_3d(float s, float R, float mass) {
  const int k = int(std::ceil(R / s)) + 1;
  double sum = 0.0;
  for (int i = -k; i <= k; ++i)
    for (int j = -k; j <= k; ++j)
      for (int l = -k; l <= k; ++l) sum += poly6_W<3>(s * s * float(i * i + j * j + l * l), R);
  return float(sum * double(mass));
}

namespace {

// Layers of boundary particles outside the walls: enough for the largest support.
int boundary_layers(const SimConst& c) {
  return int(std::ceil(c.support_max_2d / c.params.spacing_2d));
}
// The farthest a wall particle of lattice l lies beyond the domain, plus a spacing (the 2D
// grid's margin).
float boundary_margin(const SimConst& c, const Lattice2D& l) {
  return float(boundary_layers(c) + 1) * c.params.spacing_2d * std::max(l.ax, l.az);
}

TerrainView make_terrain_view(const TerrainDesc& t) {
  TerrainView v{};
  if (t.type == TerrainDesc::Type::HeightMap) {
    v.type = TerrainView::HeightMap;
    v.nx = t.nx;
    v.nz = t.nz;
    v.x0 = t.map_min_x;
    v.z0 = t.map_min_z;
    v.dx = (t.map_max_x - t.map_min_x) / float(t.nx - 1);
    v.dz = (t.map_max_z - t.map_min_z) / float(t.nz - 1);
    v.map = t.heights.data();  // the backend re-points this at its own copy
    return v;
  }
  v.type = TerrainView::Analytic;
  v.base = t.height;
  v.slope = {t.slope_x, t.slope_z};
  if (t.bumps.size() > size_t(kMaxBumps))
    throw Error("terrain: at most " + std::to_string(kMaxBumps) + " bumps are supported");
  v.num_bumps = int(t.bumps.size());
  for (int k = 0; k < v.num_bumps; ++k) {
    v.bump_center[k] = {t.bumps[size_t(k)].cx, t.bumps[size_t(k)].cz};
    v.bump_radius[k] = t.bumps[size_t(k)].radius;
    v.bump_height[k] = t.bumps[size_t(k)].height;
  }
  return v;
}

ObstacleSet make_obstacles(const std::vector<Obstacle>& obs) {
  ObstacleSet o{};
  if (obs.size() > size_t(kMaxObstacles))
    throw Error("obstacles: at most " + std::to_string(kMaxObstacles) + " are supported");
  o.count = int(obs.size());
  for (int k = 0; k < o.count; ++k) {
    const Obstacle& b = obs[size_t(k)];
    if (b.type == Obstacle::Type::Box) {
      o.type[k] = ObstacleSet::Box;
      o.a[k] = {b.min_x, b.min_z};
      o.b[k] = {b.max_x, b.max_z};
    } else {
      o.type[k] = ObstacleSet::Cylinder;
      o.a[k] = {b.cx, b.cz};
      o.b[k] = {b.radius, 0.0f};
    }
    o.top[k] = b.top;
  }
  return o;
}

}  // namespace

SimConst make_sim_const(const Scene& s) {
  const Params& p = s.params;
  validate(p);
  SimConst c{};
  c.params = p;
  c.ext_accel = {p.ext_accel_x, p.ext_accel_z};
  c.domain_min = {s.domain_min[0], s.domain_min[1], s.domain_min[2]};
  c.domain_max = {s.domain_max[0], s.domain_max[1], s.domain_max[2]};

  c.support_2d = p.support_2d();
  c.radius_2d = p.radius_2d();
  // the area a particle of the starting lattice stands for (its cells may be stretched a little
  // along an axis to fill the domain: lattice_2d)
  const Lattice2D lattice = lattice_2d(c);
  c.boundary_area = p.spacing_2d * p.spacing_2d * lattice.ax * lattice.az /
                    lattice_factor_2d(p.spacing_2d, c.support_2d, lattice.ax, lattice.az);
  c.mass_per_depth = p.rest_density * c.boundary_area;
  const bool variable = p.smoothing_2d == Smoothing2D::Variable;
  c.support_min_2d = variable ? kSupportMinRatio2D * c.support_2d : c.support_2d;
  // the walks take whole rings of 2D cells (R0 / cells_per_support_2d; below): a bound a hair
  // above a whole number of cells is taken as that number, so that no pair within it lies beyond
  // the rings walked
  const float per_r0 = float(p.cells_per_support_2d);
  const float rings_max = std::ceil(p.smoothing_max_2d * per_r0 - 1e-4f) / per_r0;
  c.support_max_2d =
      variable ? std::min(p.smoothing_max_2d, rings_max) * c.support_2d : c.support_2d;
  c.support_area_2d = c.support_2d * c.support_2d / c.boundary_area;
  c.split_support_2d = splits_2d(p) ? p.split_ratio_2d * c.support_2d : 0.0f;

  c.support_3d = p.support_3d();
  c.radius_3d = 0.5f * p.spacing_3d;
  c.mass_3d = p.mass_3d();
  c.pbf_rho0 = lattice_density_3d(p.spacing_3d, c.support_3d, c.mass_3d);
  // eps and s_corr in units of the rest lambda denominator D0 (1/m^2): resolution independent
  const float D0 = pbf_lattice_grad2(p.spacing_3d, c.support_3d, pbf_spiky_gradient(c) ? 1 : 0);
  c.pbf_eps = p.pbf_relaxation * D0;  // 1/m^2
  c.scorr_k_lambda = p.scorr_k / D0;  // m^2 (units of lambda)
  const float dq = p.scorr_dq * c.support_3d;
  c.scorr_w_dq = poly6_W<3>(dq * dq, c.support_3d);

  c.delete_radius = p.delete_radius();
  c.land_speed = p.land_speed_ratio * std::sqrt(p.gravity * p.spacing_3d);
  c.gamma_ghost = p.gamma_ghost_ratio * p.radius_2d();
  c.ghost_spacing = p.radius_2d();

  c.terrain = make_terrain_view(s.terrain);
  c.obstacles = make_obstacles(s.obstacles);

  // 2D grid: the domain plus the boundary layers, cells of the support radius over
  // cells_per_support_2d; the absorption's grid, cells of the support radius.
  const float margin = boundary_margin(c, lattice);
  const float cell2 = c.support_2d / float(p.cells_per_support_2d);
  const float cell2_absorb = c.support_2d;
  // cell counts in double first: a large domain must be refused, not overflow an int
  auto cells_along = [](float lo, float hi, float cell) {
    return std::max(1.0, std::ceil((double(hi) - double(lo)) / double(cell)));
  };
  const double nx2 = cells_along(c.domain_min.x - margin, c.domain_max.x + margin, cell2);
  const double nz2 = cells_along(c.domain_min.z - margin, c.domain_max.z + margin, cell2);
  const double nxa = cells_along(c.domain_min.x - margin, c.domain_max.x + margin, cell2_absorb);
  const double nza = cells_along(c.domain_min.z - margin, c.domain_max.z + margin, cell2_absorb);
  // 3D grid: the domain box; 3D particles are kept inside it.
  const float cell3 = c.support_3d;
  const double nx3 = cells_along(c.domain_min.x, c.domain_max.x, cell3);
  const double ny3 = cells_along(c.domain_min.y, c.domain_max.y, cell3);
  const double nz3 = cells_along(c.domain_min.z, c.domain_max.z, cell3);
  auto count_text = [](double n) {
    std::ostringstream s;
    s << std::setprecision(3) << n;
    return s.str();
  };
  // The limits of the domain (docs/equations.md, "Neighbour search"): cell coordinates are ints,
  // and (below) float positions must resolve a thousandth of a spacing everywhere in it.
  constexpr double kMaxCellsPerAxis = double(1 << 30);
  const double axis_cells[] = {nx2, nz2, nx3, ny3, nz3};
  for (double n : axis_cells)
    if (n > kMaxCellsPerAxis)
      throw Error("domain: " + count_text(n) + " grid cells along one axis (at most 2^30); " +
                  "raise the spacing or shrink the domain");
  // the 2D lattice is walked point by point at setup
  const double layers = 2.0 * boundary_layers(c);
  const double lattice2 =
      (std::floor(double(c.domain_max.x - c.domain_min.x) / c.params.spacing_2d) + layers) *
      (std::floor(double(c.domain_max.z - c.domain_min.z) / c.params.spacing_2d) + layers);
  if (lattice2 > 4.0 * kMax2DParticles)
    throw Error("domain: the 2D lattice would have " + count_text(lattice2) + " points (at most " +
                std::to_string(4 * kMax2DParticles) + "); raise spacing_2d or shrink the domain");
  auto require_resolved = [&](float far, float spacing, const char* what) {
    const float ulp = std::nextafter(far, INFINITY) - far;
    if (ulp > 1e-3f * spacing) {
      std::ostringstream m;
      m << std::setprecision(3) << "domain: float positions " << far << " m from the origin are "
        << ulp << " m apart, more than a thousandth of " << what << " = " << spacing
        << " m; move the domain nearer the origin, shrink it or raise " << what;
      throw Error(m.str());
    }
  };
  float far2 = 0.0f, far3 = 0.0f;
  for (int d = 0; d < 3; ++d) {
    const float far = std::max(std::fabs(s.domain_min[d]), std::fabs(s.domain_max[d]));
    far3 = std::max(far3, far);
    if (d != 1) far2 = std::max(far2, far + margin);
  }
  require_resolved(far2, c.params.spacing_2d, "spacing_2d");
  require_resolved(far3, c.params.spacing_3d, "spacing_3d");
  // The tables: as many buckets as the grid's particles can fill twice over, at least 2^21
  // (16 MiB of cell ranges); grid_buckets sets the cap instead.
  const long long auto_floor = 1ll << 21;
  const long long buckets2 = p.grid_buckets > 0 ? p.grid_buckets
                                                : std::max(auto_floor, (long long)(2.0 * lattice2));
  const long long buckets3 = p.grid_buckets > 0 ? p.grid_buckets
                                                : std::max(auto_floor, 2ll * p.max_particles_3d);
  // a walk takes as many rings of cells as its radius needs (the variable support's up to
  // support_max_2d); the absorption's grid has the table of the 2D grid of cells of R0 that every
  // build had before the cells were finer (the boundary's order in state files: below)
  const int rings2 = int(std::ceil(c.support_max_2d / cell2 - 1e-4f));
  const int rings_r0 = int(std::ceil(c.support_max_2d / cell2_absorb - 1e-4f));
  const Vec2 origin2{c.domain_min.x - margin, c.domain_min.z - margin};
  c.grid2d = make_grid_2d(origin2, cell2, int(nx2), int(nz2), buckets2, std::max(1, rings2));
  c.grid2d_absorb = make_grid_2d(origin2, cell2_absorb, int(nxa), int(nza), buckets2,
                                 std::max(1, rings_r0));
  c.grid3d = make_grid_3d(c.domain_min, cell3, int(nx3), int(ny3), int(nz3), buckets3);
  return c;
}

namespace {
// Courant condition of the explicit 2D step (docs/paper.md §1, eq. 5 integrated with dt): a disturbance
// travels at the shallow-water wave speed sqrt(g d) plus the flow speed |u|, and must not cross
// more than one lattice spacing per step. Beyond that the 2D layer grows unstable (measured on a
// pool with a raised disc: stable at Courant 1.1, oscillations growing at 1.6, blow-up at 2.3).
constexpr double kMaxCourant2D = 1.0;

struct CourantCheck {
  double max_speed = 0.0, depth = 0.0, flow = 0.0;
  void add(const SimConst& c, float depth_m, float vx, float vz) {
    const double flow_speed = std::sqrt(double(vx) * vx + double(vz) * vz);
    const double speed = std::sqrt(double(c.params.gravity) * depth_m) + flow_speed;
    if (speed > max_speed) {
      max_speed = speed;
      depth = depth_m;
      flow = flow_speed;
    }
  }
  void require_stable(const SimConst& c, const std::string& what = "water_2d") const {
    const double courant = max_speed * c.params.dt / c.params.spacing_2d;
    if (courant <= kMaxCourant2D) return;
    std::ostringstream m;
    m << std::setprecision(3) << what << ": the 2D step is unstable: water " << depth
      << " m deep moving at " << flow << " m/s carries waves at " << max_speed
      << " m/s, " << courant << " spacings per step (at most " << kMaxCourant2D
      << "); lower dt to " << kMaxCourant2D * c.params.spacing_2d / max_speed
      << " s or less, raise spacing_2d, or make the water shallower";
    throw Error(m.str());
  }
};

}  // namespace

void require_stable_2d(const SimConst& c, const float* depth, const Vec2* u, int n,
                       const std::string& what) {
  CourantCheck check;
  for (int i = 0; i < n; ++i) check.add(c, depth[i], u[i].x, u[i].z);
  check.require_stable(c, what);
}

namespace {
[[noreturn]] void throw_too_many_3d(double estimate, int cap) {
  std::ostringstream s;
  s << "water_3d: the bodies hold more than max_particles_3d = " << cap << " 3D particles";
  if (estimate > 0) s << " (about " << std::setprecision(3) << estimate << ")";
  s << "; raise max_particles_3d or spacing_3d";
  throw Error(s.str());
}
}  // namespace

bool splits_2d(const Params& p) {
  return p.smoothing_2d == Smoothing2D::Variable && p.split_ratio_2d > 0.0f &&
         p.split_levels_2d > 0;
}

int capacity_2d(const Params& p, int n2) {
  if (p.max_particles_2d > 0) {
    if (p.max_particles_2d < n2)
      throw Error("max_particles_2d = " + std::to_string(p.max_particles_2d) + " is below the " +
                  std::to_string(n2) + " 2D particles the scene's water_2d fills");
    return p.max_particles_2d;
  }
  const bool lands = p.dry_landing && p.max_particles_3d > 0;
  if (!(lands || splits_2d(p)) || n2 == 0) return n2;
  const long long cap = (long long)n2 + std::max(n2 / 4, 4096);
  return int(std::min(cap, (long long)kMax2DParticles));
}

InitialState make_initial_state(const Scene& scene, const SimConst& c) {
  InitialState st;
  if (scene.terrain.type == TerrainDesc::Type::HeightMap) st.height_map = scene.terrain.heights;
  TerrainView terrain = c.terrain;
  if (!st.height_map.empty()) terrain.map = st.height_map.data();

  const Lattice2D lattice = lattice_2d(c);
  const float sx = c.params.spacing_2d * lattice.ax, sz = c.params.spacing_2d * lattice.az;
  const int L = boundary_layers(c), nx = lattice.nx, nz = lattice.nz;
  // lattice coordinate k along an axis: inside for 0 <= k < n, wall layers outside
  auto coord = [&](int k, int n, float lo, float hi, float s) {
    if (k < 0) return lo + (float(k) + 0.5f) * s;
    if (k >= n) return hi + (float(k - n) + 0.5f) * s;
    return lo + (float(k) + 0.5f) * s;
  };
  const float mass_per_depth = c.mass_per_depth;
  CourantCheck courant;
  for (int j = -L; j < nz + L; ++j) {
    for (int i = -L; i < nx + L; ++i) {
      const Vec2 p{coord(i, nx, c.domain_min.x, c.domain_max.x, sx),
                   coord(j, nz, c.domain_min.z, c.domain_max.z, sz)};
      if (i < 0 || i >= nx || j < 0 || j >= nz) {
        st.boundary.push_back(p);
        continue;
      }
      bool in_obstacle = false, near_obstacle = false;
      for (int k = 0; k < c.obstacles.count; ++k) {
        in_obstacle |= c.obstacles.inside_footprint(k, p, 0.0f);
        near_obstacle |= c.obstacles.inside_footprint(k, p, c.radius_2d);
      }
      if (in_obstacle) {
        st.boundary.push_back(p);
        continue;
      }
      if (near_obstacle) continue;
      for (const Water2D& w : scene.water_2d) {
        bool inside;
        if (w.shape == Water2D::Shape::Rectangle)
          inside = p.x >= w.min_x && p.x <= w.max_x && p.z >= w.min_z && p.z <= w.max_z;
        else
          inside = (p.x - w.cx) * (p.x - w.cx) + (p.z - w.cz) * (p.z - w.cz) <= w.radius * w.radius;
        if (!inside) continue;
        const float depth = w.has_surface ? w.surface - terrain.height(p) : w.depth;
        if (depth > 0.0f) {
          if (st.x2.size() >= size_t(kMax2DParticles))
            throw Error("water_2d: more than " + std::to_string(kMax2DParticles) +
                        " 2D particles; raise spacing_2d or shrink the water regions");
          st.x2.push_back(p);
          st.u2.push_back({w.vx, w.vz});
          st.m2.push_back(mass_per_depth * depth);
          courant.add(c, depth, w.vx, w.vz);
        }
        break;  // the first region holding a lattice point fills it
      }
    }
  }

  courant.require_stable(c);

  const float s3 = c.params.spacing_3d;
  for (const Water3D& w : scene.water_3d) {
    Vec3 lo, hi;
    if (w.shape == Water3D::Shape::Block) {
      lo = {w.min[0], w.min[1], w.min[2]};
      hi = {w.max[0], w.max[1], w.max[2]};
    } else {
      lo = {w.center[0] - w.radius, w.center[1] - w.radius, w.center[2] - w.radius};
      hi = {w.center[0] + w.radius, w.center[1] + w.radius, w.center[2] + w.radius};
    }
    const double fx = std::floor((hi.x - lo.x) / s3 + 1e-3f);
    const double fy = std::floor((hi.y - lo.y) / s3 + 1e-3f);
    const double fz = std::floor((hi.z - lo.z) / s3 + 1e-3f);
    // refused before filling: a block's lattice is its particle count (a sphere's is about
    // twice its count, and is refused while filling)
    const double cap = double(c.params.max_particles_3d);
    if (w.shape == Water3D::Shape::Block && double(st.x3.size()) + fx * fy * fz > cap)
      throw_too_many_3d(double(st.x3.size()) + fx * fy * fz, c.params.max_particles_3d);
    if (fx * fy * fz > 2.0 * cap + 8.0)  // a sphere fills pi/6 of its cube
      throw_too_many_3d(fx * fy * fz * (kPi / 6.0), c.params.max_particles_3d);
    const int mx = int(fx), my = int(fy), mz = int(fz);
    for (int k = 0; k < mz; ++k)
      for (int j = 0; j < my; ++j)
        for (int i = 0; i < mx; ++i) {
          const Vec3 p{lo.x + (float(i) + 0.5f) * s3, lo.y + (float(j) + 0.5f) * s3,
                       lo.z + (float(k) + 0.5f) * s3};
          if (w.shape == Water3D::Shape::Sphere) {
            const Vec3 d = p - Vec3{w.center[0], w.center[1], w.center[2]};
            if (length2(d) > w.radius * w.radius) continue;
          }
          if (st.x3.size() >= size_t(c.params.max_particles_3d))
            throw_too_many_3d(0, c.params.max_particles_3d);
          st.x3.push_back(p);
          st.v3.push_back({w.velocity[0], w.velocity[1], w.velocity[2]});
        }
  }

  st.capacity_2d = capacity_2d(c.params, int(st.x2.size()));

  // Boundary particles never move: sorted by cell here, once, for both backends. A state file
  // holds their masses in their order on cells of R0 (grid2d_absorb's), whatever the 2D cell, so
  // files keep their masses across cells_per_support_2d and builds.
  HostGrid gb, g_file;
  gb.build(c.grid2d, st.boundary.data(), int(st.boundary.size()));
  g_file.build(c.grid2d_absorb, st.boundary.data(), int(st.boundary.size()));
  std::vector<int> file_slot_of(st.boundary.size());
  for (size_t k = 0; k < file_slot_of.size(); ++k) file_slot_of[size_t(g_file.order[k])] = int(k);
  std::vector<Vec2> sorted(st.boundary.size());
  st.boundary_file_slot.resize(st.boundary.size());
  for (size_t k = 0; k < sorted.size(); ++k) {
    sorted[k] = st.boundary[size_t(gb.order[k])];
    st.boundary_file_slot[k] = file_slot_of[size_t(gb.order[k])];
  }
  st.boundary.swap(sorted);
  st.boundary_cell_start = std::move(gb.cell_start);
  st.boundary_cell_end = std::move(gb.cell_end);
  return st;
}

}  // namespace swsph
