#include "swsph/solver.hpp"

#include <Eigen/Geometry>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <fstream>
#include <type_traits>

#include "host_grid.h"
#include "output_file.h"
#include "queries.h"
#include "setup.h"
#include "state_file.h"
#include "step_sequence.h"
#include "swsph/error.hpp"

namespace swsph {

namespace {
const BackendFactory* find_factory(const std::string& name) {
  for (const BackendFactory& f : backend_factories())
    if (name == f.name) return &f;
  return nullptr;
}
}  // namespace

std::string cuda_unavailable_reason() {
  const BackendFactory* f = find_factory("cuda");
  if (!f)
    return "this build of swsph has no CUDA backend (configured without a CUDA compiler or with "
           "SWSPH_ENABLE_CUDA=OFF)";
  return f->unavailable_reason(SolverOptions{});
}

std::vector<std::string> available_backends() {
  std::vector<std::string> v;
  for (const BackendFactory& f : backend_factories())
    if (f.unavailable_reason(SolverOptions{}).empty()) v.push_back(f.name);
  return v;
}

namespace {
// "cuda:N" is backend "cuda" on device N.
SolverOptions with_device(SolverOptions o) {
  if (o.cuda_device < -1)
    throw Error("cuda_device " + std::to_string(o.cuda_device) + ": expected -1 (the current device) or a device number");
  const std::string& b = o.backend;
  if (b.compare(0, 5, "cuda:") != 0) return o;
  const std::string n = b.substr(5);
  if (n.empty() || n.size() > 4 || n.find_first_not_of("0123456789") != std::string::npos)
    throw Error("backend '" + b + "': expected cuda:N with N a device number (0, 1, ...)");
  o.backend = "cuda";
  o.cuda_device = std::stoi(n);
  return o;
}

std::unique_ptr<Backend> make_backend(const SolverOptions& options) {
  const SolverOptions o = with_device(options);
  const std::string& which = o.backend;
  if (which == "auto") {  // the first usable one, in the table's order of preference
    for (const BackendFactory& f : backend_factories())
      if (f.unavailable_reason(o).empty()) return f.make(o);
    throw Error("backend 'auto': no backend is usable on this machine");
  }
  const BackendFactory* f = find_factory(which);
  if (!f) {
    if (which == "cuda") throw Error("backend 'cuda' is not available: " + cuda_unavailable_reason());
    std::string names;
    for (const BackendFactory& g : backend_factories()) names += std::string(g.name) + ", ";
    throw Error("unknown backend '" + which + "' (expected " + names + "or auto)");
  }
  const std::string why = f->unavailable_reason(o);
  if (!why.empty()) throw Error("backend '" + which + "' is not available: " + why);
  return f->make(o);
}
}  // namespace

namespace {
void require_run_time(const std::string& name) {
  for (const ParamInfo& i : params_table())
    if (i.name == name) {
      if (i.run_time) return;
      std::string names;
      for (const std::string& n : run_time_params()) names += (names.empty() ? "" : ", ") + n;
      throw Error("set_param: parameter '" + name +
                  "' cannot change while the solver runs (it fixes buffer sizes, grids, particle "
                  "masses or the filled lattice: build a new solver); the run-time parameters are " +
                  names);
    }
  throw Error("set_param: unknown parameter '" + name + "' (see `swsph params`)");
}

// The boundary masses between the solver's order and a state file's (setup.cpp: slot[k] is
// particle k's slot in the file): to the file's where to_file, else back. A count that is not
// the boundary's is left as it is (read_state_file refuses it by name).
std::vector<float> permuted(const std::vector<float>& m, const std::vector<int>& slot,
                            bool to_file) {
  if (m.size() != slot.size()) return m;
  std::vector<float> out(m.size());
  for (size_t k = 0; k < m.size(); ++k) {
    if (to_file)
      out[size_t(slot[k])] = m[k];
    else
      out[k] = m[size_t(slot[k])];
  }
  return out;
}
}  // namespace

// The water queries' own copy of what does not change while the solver runs: the constants
// (terrain pointing at its own height samples) and the boundary particles, sorted by cell, with
// each one's slot in a state file (save and restore).
struct Solver::QueryData {
  SimConst c;
  std::vector<float> height_map;
  std::vector<Vec2> boundary;
  std::vector<int> boundary_start, boundary_end;
  std::vector<int> boundary_file_slot;
  void point_terrain_here() { c.terrain.map = height_map.empty() ? nullptr : height_map.data(); }
};

Solver::Solver(const Scene& scene, const std::string& backend)
    : Solver(scene, [&] {
        SolverOptions o;
        o.backend = backend;
        return o;
      }()) {}

Solver::Solver(const Scene& scene, const SolverOptions& options) : scene_(scene) {
  validate_scene(scene_);
  const SimConst c = make_sim_const(scene_);
  const InitialState init = make_initial_state(scene_, c);
  if (init.x2.empty() && init.x3.empty() && scene_.emitters.empty())
    throw Error("scene '" + scene_.name + "': no water (no 2D or 3D particle was filled)");
  plan_ = std::make_unique<StepPlan>(make_step_plan(c, init.capacity_2d));
  fingerprint_ = scene_fingerprint(scene_);
  built_params_ = scene_.params;
  query_ = std::make_unique<QueryData>();
  query_->c = c;
  query_->height_map = init.height_map;
  query_->point_terrain_here();
  query_->boundary = init.boundary;
  query_->boundary_start = init.boundary_cell_start;
  query_->boundary_end = init.boundary_cell_end;
  query_->boundary_file_slot = init.boundary_file_slot;
  backend_ = make_backend(options);
  const DeviceScope on(*backend_);
  backend_->upload(init, c);
  prime(*backend_);
  backend_->reset_timers();
  // the scene's sources and emitters, checked as the API checks them
  for (size_t k = 0; k < scene_.sources_2d.size(); ++k)
    check_source_2d(scene_.sources_2d[k], "sources_2d[" + std::to_string(k) + "]");
  if (!scene_.sources_2d.empty()) apply_sources_2d(scene_.sources_2d);
  for (size_t k = 0; k < scene_.emitters.size(); ++k) {
    check_emitter(scene_.emitters[k], "emitters[" + std::to_string(k) + "]");
    emitters_.push_back(scene_.emitters[k]);
    emitter_advanced_.push_back(0.0f);
  }
}

Solver::~Solver() = default;

void Solver::step() {
  const DeviceScope on(*backend_);
  emit();
  backend_->run_step([&] { step_sequence(*backend_, *plan_); });
  time_ += scene_.params.dt;
  ++steps_;
}

void Solver::run(int n) {
  for (int k = 0; k < n; ++k) step();
}

std::string Solver::backend_name() const { return backend_->name(); }
std::string Solver::device_name() const { return backend_->device_name(); }
Counters Solver::counters() const {
  const DeviceScope on(*backend_);
  return backend_->counters();
}

MemoryUse Solver::memory_use() const { return backend_->memory_use(); }

Snapshot Solver::snapshot() const {
  Snapshot s;
  const DeviceScope on(*backend_);
  backend_->download(s);
  s.time = time_;
  s.step = steps_;
  return s;
}

namespace {
template <class T>
size_t copy_one_array(const Backend& b, ParticleArray a, T* out, size_t capacity) {
  const bool want_ids = std::is_same<T, int32_t>::value;
  if (particle_array_is_id(a) != want_ids)
    throw Error(std::string("copy_array: ") + particle_array_name(a) + " holds " +
                (particle_array_is_id(a) ? "int32 ids" : "floats") + ", not " +
                (want_ids ? "int32 ids" : "floats"));
  ParticleState s;
  b.read_state(s, parts_of(a));
  const size_t n = particle_count(s, a);
  if (n > capacity)
    throw Error(std::string("copy_array: ") + particle_array_name(a) + " has " +
                std::to_string(n) + " points, the buffer holds " + std::to_string(capacity));
  if (n > 0 && !out) throw Error("copy_array: null buffer");
  if (n > 0) copy_array_values(s, a, out);
  return n;
}
}  // namespace

size_t Solver::array_size(ParticleArray a) const { return particle_count(counters(), a); }

size_t Solver::copy_array(ParticleArray a, float* out, size_t capacity) const {
  const DeviceScope on(*backend_);
  return copy_one_array(*backend_, a, out, capacity);
}

size_t Solver::copy_array(ParticleArray a, int32_t* out, size_t capacity) const {
  const DeviceScope on(*backend_);
  return copy_one_array(*backend_, a, out, capacity);
}

bool Solver::stage_timers_available() const { return backend_->stage_timers_available(); }

std::vector<StageTime> Solver::stage_times() const {
  const DeviceScope on(*backend_);
  const std::vector<double> sec = backend_->stage_seconds();
  std::vector<StageTime> v;
  for (int k = 0; k < kNumStages; ++k) v.push_back({stage_name(k), sec[size_t(k)]});
  return v;
}

void Solver::reset_stage_times() {
  const DeviceScope on(*backend_);
  backend_->reset_timers();
}

void Solver::save(const std::string& path) const {
  ParticleState s;
  const DeviceScope on(*backend_);
  backend_->read_state(s, StateParts{});
  s.boundary_mass = permuted(s.boundary_mass, query_->boundary_file_slot, true);
  StateFileHeader h;
  h.scene_fingerprint = fingerprint_;
  h.time = time_;
  h.steps = steps_;
  h.backend = backend_->name();
  for (const std::string& name : run_time_params())
    h.run_time_params.emplace_back(name, get_param(scene_.params, name));
  h.sources_2d = sources_2d_;
  h.emitters = emitters_;
  h.emitter_advanced = emitter_advanced_;
  h.bodies = bodies_;
  OutputFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary | std::ios::trunc);
    if (!out) throw Error("save: cannot write " + file.temp_path() + ": " + std::strerror(errno));
    write_state_file(out, h, s);
    out.close();
    if (!out) throw Error("save: writing " + file.temp_path() + " failed: " + std::strerror(errno));
  }
  file.commit();
}

void Solver::restore(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("restore: cannot open " + path + ": " + std::strerror(errno));
  StateFileHeader h;
  const StateLimits limits{backend_->capacity_2d(), backend_->count_boundary(),
                           scene_.params.max_particles_3d, scene_.params.max_ghosts};
  ParticleState s = read_state_file(in, fingerprint_, limits, &h, "restore: " + path);
  s.boundary_mass = permuted(s.boundary_mass, query_->boundary_file_slot, false);
  Params p = built_params_;  // the saved run-time parameters, checked before anything changes
  // a file of an earlier build, whose spawn thresholds had the paper's form only, holds no form:
  // it continues under the paper's, as it ran
  p.spawn_thresholds = SpawnThresholds::Paper;
  for (const auto& [name, value] : h.run_time_params) {
    require_run_time(name);
    set_param_value(p, name, value);
  }
  validate(p);
  for (const Source2D& q : h.sources_2d) check_source_2d(q, "restore: " + path);
  for (const Emitter3D& e : h.emitters) check_emitter(e, "restore: " + path);
  for (const Body& b : h.bodies) check_body(b, "restore: " + path);
  if (h.bodies.size() > size_t(kMaxBodies))
    throw Error("restore: " + path + ": more than " + std::to_string(kMaxBodies) + " bodies");
  if (h.sources_2d.size() > size_t(kMaxSources2D))
    throw Error("restore: " + path + ": more than " + std::to_string(kMaxSources2D) + " 2D sources");
  const DeviceScope on(*backend_);
  apply_params(p);           // checks everything before it changes anything
  apply_sources_2d(h.sources_2d);
  emitters_ = h.emitters;
  emitter_advanced_ = h.emitter_advanced;
  apply_bodies(h.bodies);
  backend_->write_state(s);  // the counts were checked by read_state_file
  time_ = h.time;
  steps_ = long(h.steps);
}


// The new constants go to the backend and the step plan follows them (the PBF iteration count).
// Everything is checked first (ranges, relations and, where dt or gravity changes, the Courant
// condition on the current 2D state); then the backend takes the constants and nothing after
// that can fail.
void Solver::apply_params(const Params& p) {
  validate(p);
  Scene next = scene_;
  next.params = p;
  SimConst c = make_sim_const(next);
  c.sources_2d = query_->c.sources_2d;  // the sources and bodies set through the API stay
  StepPlan plan = make_step_plan(c, backend_->capacity_2d());
  plan.bodies = plan_->bodies;
  const DeviceScope on(*backend_);
  if ((p.dt != scene_.params.dt || p.gravity != scene_.params.gravity) && backend_->count_2d() > 0) {
    StateParts parts{field_bit(Field2D::h) | field_bit(Field2D::u), 0u, false, false};
    ParticleState s;
    backend_->read_state(s, parts);
    require_stable_2d(c, s.f2.h.data(), s.f2.u.data(), s.n2, "set_param");
  }
  backend_->set_constants(c);
  *plan_ = plan;  // plain values: cannot throw
  query_->c = c;
  query_->point_terrain_here();
  scene_.params = p;
}

// ---- sources, sinks and emitters (sources.h) ----

namespace {
// An index into one of the solver's lists of sources, emitters or bodies: refused naming what.
void require_index(const char* call, const char* what, int index, size_t count) {
  if (index < 0 || size_t(index) >= count)
    throw Error(std::string(call) + ": no " + what + " " + std::to_string(index) + " (there are " +
                std::to_string(count) + ")");
}
bool finite(std::initializer_list<float> v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}
}  // namespace

void Solver::check_source_2d(const Source2D& s, const std::string& what) const {
  if (!finite({s.center_x, s.center_z, s.radius, s.rate}))
    throw Error(what + ": a 2D source's centre, radius and rate must be finite");
  if (!(s.radius > 0.0f)) throw Error(what + ": a 2D source's radius must be > 0");
  const float* lo = scene_.domain_min.data();
  const float* hi = scene_.domain_max.data();
  if (s.center_x < lo[0] || s.center_x > hi[0] || s.center_z < lo[2] || s.center_z > hi[2])
    throw Error(what + ": the 2D source's centre (" + std::to_string(s.center_x) + ", " +
                std::to_string(s.center_z) + ") is outside the domain");
}

void Solver::check_emitter(const Emitter3D& e, const std::string& what) const {
  const float* p = e.position;
  const float* d = e.direction;
  if (!finite({p[0], p[1], p[2], d[0], d[1], d[2], e.speed, e.radius}))
    throw Error(what + ": an emitter's position, direction, speed and radius must be finite");
  if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 1e-12f)
    throw Error(what + ": an emitter's direction must not be zero");
  if (!(e.speed > 0.0f && e.speed <= 1000.0f))
    throw Error(what + ": an emitter's speed must be in (0, 1000] m/s");
  const float s3 = scene_.params.spacing_3d;
  if (!(e.radius >= 0.5f * s3 && e.radius <= 1000.0f * s3))
    throw Error(what + ": an emitter's radius must be between spacing_3d / 2 and 1000 spacing_3d");
  for (int k = 0; k < 3; ++k)
    if (p[k] < scene_.domain_min[k] || p[k] > scene_.domain_max[k])
      throw Error(what + ": the emitter's position is outside the domain");
  const int layer = emitter_layer_points(e.radius, s3);
  if (layer > scene_.params.max_particles_3d)
    throw Error(what + ": a layer of this emitter holds " + std::to_string(layer) +
                " particles, more than max_particles_3d = " +
                std::to_string(scene_.params.max_particles_3d));
}

void Solver::apply_sources_2d(const std::vector<Source2D>& sources) {
  if (sources.size() > size_t(kMaxSources2D))
    throw Error("add_source_2d: at most " + std::to_string(kMaxSources2D) + " 2D sources");
  SimConst c = query_->c;
  Source2DSet& set = c.sources_2d;
  set = Source2DSet{};
  for (const Source2D& s : sources) {
    if (!s.enabled || s.rate == 0.0f) continue;
    set.center[set.count] = {s.center_x, s.center_z};
    set.radius[set.count] = s.radius;
    set.rate[set.count] = s.rate;
    ++set.count;
  }
  const DeviceScope on(*backend_);
  backend_->set_constants(c);
  query_->c = c;
  query_->point_terrain_here();
  sources_2d_ = sources;
}

int Solver::add_source_2d(const Source2D& s) {
  check_source_2d(s, "add_source_2d");
  std::vector<Source2D> next = sources_2d_;
  next.push_back(s);
  apply_sources_2d(next);
  return int(sources_2d_.size()) - 1;
}

void Solver::set_source_2d(int index, const Source2D& s) {
  require_index("set_source_2d", "2D source", index, sources_2d_.size());
  check_source_2d(s, "set_source_2d");
  std::vector<Source2D> next = sources_2d_;
  next[size_t(index)] = s;
  apply_sources_2d(next);
}

int Solver::add_emitter(const Emitter3D& e) {
  check_emitter(e, "add_emitter");
  emitters_.push_back(e);
  emitter_advanced_.push_back(0.0f);
  return int(emitters_.size()) - 1;
}

void Solver::set_emitter(int index, const Emitter3D& e) {
  require_index("set_emitter", "emitter", index, emitters_.size());
  check_emitter(e, "set_emitter");
  emitters_[size_t(index)] = e;
}

// ---- bodies (bodies.h) ----

void Solver::check_body(const Body& b, const std::string& what) const {
  const float* h = b.half_extents;
  const float* p = b.position;
  const float* v = b.velocity;
  if (!finite({h[0], h[1], h[2], p[0], p[1], p[2], b.yaw, v[0], v[1], v[2], b.yaw_rate}))
    throw Error(what + ": a body's size, pose and velocity must be finite");
  const bool box = b.shape == Body::Shape::Box;
  if (!(h[0] > 0.0f && h[1] > 0.0f && (!box || h[2] > 0.0f)))
    throw Error(what + ": a body's half extents (a cylinder's radius and half height) must be > 0");
  if (b.shape != Body::Shape::Box && b.shape != Body::Shape::Cylinder)
    throw Error(what + ": a body's shape must be Box or Cylinder");
  for (int k = 0; k < 3; ++k)
    if (p[k] < scene_.domain_min[size_t(k)] || p[k] > scene_.domain_max[size_t(k)])
      throw Error(what + ": the body's centre (" + std::to_string(p[0]) + ", " +
                  std::to_string(p[1]) + ", " + std::to_string(p[2]) + ") is outside the domain");
}

void Solver::apply_bodies(const std::vector<Body>& bodies) {
  if (bodies.size() > size_t(kMaxBodies))
    throw Error("add_body: at most " + std::to_string(kMaxBodies) + " bodies");
  BodySet set{};
  for (const Body& b : bodies) {
    const int k = set.count++;
    set.shape[k] = b.shape == Body::Shape::Box ? BodySet::Box : BodySet::Cylinder;
    set.half[k] = {b.half_extents[0], b.half_extents[1],
                   b.shape == Body::Shape::Box ? b.half_extents[2] : b.half_extents[0]};
    set.center[k] = {b.position[0], b.position[1], b.position[2]};
    // the pose's rotation (Eigen): its x axis is (cos yaw, 0, -sin yaw)
    const Eigen::Matrix3f R = Eigen::AngleAxisf(b.yaw, Eigen::Vector3f::UnitY()).toRotationMatrix();
    set.cos_yaw[k] = R(0, 0);
    set.sin_yaw[k] = -R(2, 0);
    set.velocity[k] = {b.velocity[0], b.velocity[1], b.velocity[2]};
    set.yaw_rate[k] = b.yaw_rate;
  }
  const DeviceScope on(*backend_);
  const bool stage = !bodies.empty();
  if (plan_->bodies != stage) {
    plan_->bodies = stage;
    backend_->set_constants(query_->c);  // the step's stages change: a captured graph goes
  }
  backend_->set_bodies(set);
  bodies_ = bodies;
}

int Solver::add_body(const Body& b) {
  check_body(b, "add_body");
  std::vector<Body> next = bodies_;
  next.push_back(b);
  apply_bodies(next);
  return int(bodies_.size()) - 1;
}

void Solver::set_body(int index, const Body& b) {
  require_index("set_body", "body", index, bodies_.size());
  check_body(b, "set_body");
  std::vector<Body> next = bodies_;
  next[size_t(index)] = b;
  apply_bodies(next);
}

BodyForce Solver::body_force(int index) const {
  require_index("body_force", "body", index, bodies_.size());
  std::vector<BodyShare> all(bodies_.size());
  {
    const DeviceScope on(*backend_);
    backend_->body_forces(all.data(), int(all.size()));
  }
  const BodyShare& s = all[size_t(index)];
  BodyForce f;
  f.force[0] = s.force.x;
  f.force[1] = s.force.y;
  f.force[2] = s.force.z;
  f.torque[0] = s.torque.x;
  f.torque[1] = s.torque.y;
  f.torque[2] = s.torque.z;
  f.displaced_volume = s.volume;
  return f;
}

// The emitters' layers of this step, in emitter order, to the backend before the step's stages.
void Solver::emit() {
  if (emitters_.empty()) return;
  std::vector<Vec3> x, v;
  for (size_t k = 0; k < emitters_.size(); ++k) {
    const Emitter3D& e = emitters_[k];
    const Vec3 d{e.direction[0], e.direction[1], e.direction[2]};
    EmitterState st{{e.position[0], e.position[1], e.position[2]}, (1.0f / length(d)) * d,
                    e.speed, e.radius, e.enabled, emitter_advanced_[k]};
    emitter_step(st, scene_.params.spacing_3d, scene_.params.dt, x, v);
    emitter_advanced_[k] = st.advanced;
  }
  if (!x.empty()) backend_->emit_3d(x, v);
}

void Solver::set_param(const std::string& name, double value) {
  require_run_time(name);
  Params p = scene_.params;
  set_param_value(p, name, value);
  apply_params(p);
}

void Solver::set_param(const std::string& name, const std::string& value) {
  require_run_time(name);
  Params p = scene_.params;
  set_param_choice(p, name, value);
  apply_params(p);
}

void Solver::sample_water(const float* xz, size_t n, WaterSample* out) const {
  if (n == 0) return;
  if (!xz || !out) throw Error("sample_water: null buffer");
  for (size_t k = 0; k < 2 * n; ++k)
    if (!std::isfinite(xz[k]))
      throw Error("sample_water: point " + std::to_string(k / 2) + " is not finite");
  const QueryData& q = *query_;
  ParticleState st;
  {
    const DeviceScope on(*backend_);
    StateParts parts{field_bit(Field2D::x) | field_bit(Field2D::u) | field_bit(Field2D::m) |
                         field_bit(Field2D::rho),
                     0u, true, false};
    backend_->read_state(st, parts);
  }
  // the fluid by cell of its current positions (the backend's own grid is of the last step's)
  HostGrid grid;
  grid.build(q.c.grid2d, st.f2.x.data(), st.n2);
  std::vector<Vec2> x(size_t(st.n2)), u(x.size());
  std::vector<float> m(x.size()), rho(x.size());
  for (size_t k = 0; k < x.size(); ++k) {
    const size_t i = size_t(grid.order[k]);
    x[k] = st.f2.x[i];
    u[k] = st.f2.u[i];
    m[k] = st.f2.m[i];
    rho[k] = st.f2.rho[i];
  }
  Fluid2D f{};
  f.x = x.data();
  f.u = u.data();
  f.m = m.data();
  f.rho = rho.data();
  f.n = st.n2;
  std::vector<float> bm = st.boundary_mass;
  const Boundary2D b{q.boundary.data(), bm.data(), int(q.boundary.size())};
  const GridNeighbors2D nb{{q.c.grid2d, grid.cell_start.data(), grid.cell_end.data()}, f.x,
                           q.c.support_2d};
  const GridNeighbors2D bnb{{q.c.grid2d, q.boundary_start.data(), q.boundary_end.data()}, b.x,
                            q.c.support_2d};
#pragma omp parallel for schedule(static)
  for (long k = 0; k < long(n); ++k)
    out[k] = sample_water_at(q.c, nb, f, bnb, b, Vec2{xz[2 * k], xz[2 * k + 1]});
}

HeightField Solver::height_field(int nx, int nz) const {
  if (nx < 2 || nz < 2 || nx > 8192 || nz > 8192)
    throw Error("height_field: " + std::to_string(nx) + " x " + std::to_string(nz) +
                " nodes; each side must be within 2 .. 8192");
  HeightField h;
  h.nx = nx;
  h.nz = nz;
  h.x0 = scene_.domain_min[0];
  h.z0 = scene_.domain_min[2];
  h.dx = (scene_.domain_max[0] - h.x0) / float(nx - 1);
  h.dz = (scene_.domain_max[2] - h.z0) / float(nz - 1);
  const size_t n = size_t(nx) * size_t(nz);
  std::vector<float> xz(2 * n);
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const size_t at = size_t(k) * size_t(nx) + size_t(i);
      const Vec2 p = height_field_node(query_->c, nx, nz, i, k);
      xz[2 * at] = p.x;
      xz[2 * at + 1] = p.z;
    }
  std::vector<WaterSample> w(n);
  sample_water(xz.data(), n, w.data());
  h.surface.resize(n);
  h.depth.resize(n);
  h.vx.resize(n);
  h.vz.resize(n);
  for (size_t k = 0; k < n; ++k) {
    h.surface[k] = w[k].surface;
    h.depth[k] = w[k].depth;
    h.vx[k] = w[k].vx;
    h.vz[k] = w[k].vz;
  }
  return h;
}

void Solver::sample_water_device(const float* xz, size_t n, WaterSample* out) const {
  if (n == 0) return;
  if (!xz || !out) throw Error("sample_water_device: null buffer");
  const DeviceScope on(*backend_);
  if (!backend_->sample_water_device(xz, n, out))
    throw Error("sample_water_device: needs the CUDA backend (this solver runs on " +
                backend_->name() + "; sample_water works on every backend)");
}

void Solver::height_field_device(int nx, int nz, WaterSample* out) const {
  if (nx < 2 || nz < 2 || nx > 8192 || nz > 8192)
    throw Error("height_field_device: " + std::to_string(nx) + " x " + std::to_string(nz) +
                " nodes; each side must be within 2 .. 8192");
  if (!out) throw Error("height_field_device: null buffer");
  const DeviceScope on(*backend_);
  if (!backend_->height_field_device(nx, nz, out))
    throw Error("height_field_device: needs the CUDA backend (this solver runs on " +
                backend_->name() + "; height_field works on every backend)");
}

DeviceArrays Solver::device_arrays() const {
  DeviceArrays d;
  const DeviceScope on(*backend_);
  backend_->device_arrays(&d);
  return d;
}

}  // namespace swsph
