// The C ABI over swsph::Solver (include/swsph/swsph_c.h).
#include "swsph/swsph_c.h"

#include <exception>
#include <memory>
#include <string>

#include "swsph/swsph.hpp"

struct swsph_solver {
  std::unique_ptr<swsph::Solver> solver;
  std::string backend;
};

namespace {
thread_local std::string g_last_error;

swsph_status fail(swsph_status code, const std::string& msg) {
  g_last_error = msg;
  return code;
}

template <class F>
swsph_status guarded(swsph_status code, F&& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    return fail(code, e.what());
  } catch (...) {
    return fail(code, "unknown error");
  }
}
}  // namespace

extern "C" {

int swsph_api_version(void) { return SWSPH_C_API_VERSION; }
size_t swsph_sizeof_counts(void) { return sizeof(swsph_counts); }
size_t swsph_sizeof_options(void) { return sizeof(swsph_options); }
size_t swsph_sizeof_device_arrays(void) { return sizeof(swsph_device_arrays); }
const char* swsph_version(void) { return SWSPH_VERSION; }

}  // extern "C"

namespace {
// A solver for a scene that `load` reads (a file or a text).
template <class Load>
swsph_status create_solver(const char* what, const char* source, const swsph::SolverOptions& options,
                           swsph_solver** out, Load&& load) {
  if (!source || !out)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, std::string(what) + ": null argument");
  *out = nullptr;
  swsph::Scene scene;
  const swsph_status st = guarded(SWSPH_ERROR_SCENE, [&] {
    scene = load(source);
    return SWSPH_OK;
  });
  if (st != SWSPH_OK) return st;
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    auto h = std::make_unique<swsph_solver>();
    h->solver = std::make_unique<swsph::Solver>(scene, options);
    h->backend = h->solver->backend_name();
    *out = h.release();
    return SWSPH_OK;
  });
}
swsph::Scene load_file(const char* p) { return swsph::load_scene(p); }
swsph::Scene load_text(const char* t) { return swsph::parse_scene(t, "scene JSON"); }
}  // namespace

extern "C" {

swsph_status swsph_create(const char* scene_path, const char* backend, swsph_solver** out) {
  if (!backend) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_create: null argument");
  swsph::SolverOptions o;
  o.backend = backend;
  return create_solver("swsph_create", scene_path, o, out, load_file);
}

swsph_status swsph_create_from_json(const char* scene_json, const char* backend,
                                    swsph_solver** out) {
  if (!backend) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_create_from_json: null argument");
  swsph::SolverOptions o;
  o.backend = backend;
  return create_solver("swsph_create_from_json", scene_json, o, out, load_text);
}

swsph_options swsph_default_options(void) {
  swsph_options o;
  o.backend = "auto";
  o.cuda_stream = nullptr;
  o.cuda_graph = 1;
  o.cuda_device = -1;
  return o;
}

swsph_status swsph_create_with_options(const char* scene_path, const char* scene_json,
                                       const swsph_options* options, swsph_solver** out) {
  const char* what = "swsph_create_with_options";
  if (!options || !out || (scene_path == nullptr) == (scene_json == nullptr))
    return fail(SWSPH_ERROR_INVALID_ARGUMENT,
                std::string(what) + ": needs options, out and exactly one of scene_path, scene_json");
  swsph::SolverOptions o;
  o.backend = options->backend ? options->backend : "auto";
  o.cuda_stream = options->cuda_stream;
  o.cuda_graph = options->cuda_graph != 0;
  o.cuda_device = options->cuda_device;
  return scene_path ? create_solver(what, scene_path, o, out, load_file)
                    : create_solver(what, scene_json, o, out, load_text);
}

void swsph_destroy(swsph_solver* s) { delete s; }

swsph_status swsph_step(swsph_solver* s, int steps) {
  if (!s || steps < 0) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_step: bad argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    s->solver->run(steps);
    return SWSPH_OK;
  });
}

swsph_status swsph_get_counts(const swsph_solver* s, swsph_counts* out) {
  if (!s || !out) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_get_counts: null argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    const swsph::Counters c = s->solver->counters();
    *out = {int64_t(c.n2d),     int64_t(c.n3d),     int64_t(c.n_ghosts),       int64_t(c.n_boundary),
            int64_t(c.spawned), int64_t(c.refused_spawns), int64_t(c.deleted), int64_t(c.ghosts_dropped),
            int64_t(c.emitted), int64_t(c.refused_emissions), c.mass_added_2d, c.mass_removed_2d,
            int64_t(c.landed), int64_t(c.refused_landings), int64_t(c.splits),
            int64_t(c.refused_splits)};
    return SWSPH_OK;
  });
}

swsph_status swsph_copy_positions(const swsph_solver* s, int kind, float* xyz, size_t capacity,
                                  size_t* count) {
  if (!s || !count || (!xyz && capacity > 0) || kind < 0 || kind > 2)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_copy_positions: bad argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    const swsph::Snapshot snap = s->solver->snapshot();
    const std::vector<float>* x[3][3] = {{&snap.x2, &snap.y2, &snap.z2},
                                         {&snap.x3, &snap.y3, &snap.z3},
                                         {&snap.xg, &snap.yg, &snap.zg}};
    const size_t n = x[kind][0]->size();
    *count = 0;
    if (n > capacity)
      return fail(SWSPH_ERROR_CAPACITY, "swsph_copy_positions: " + std::to_string(n) +
                                            " points, buffer holds " + std::to_string(capacity));
    for (size_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) xyz[3 * i + size_t(a)] = (*x[kind][a])[i];
    *count = n;
    return SWSPH_OK;
  });
}

swsph_status swsph_copy_array(const swsph_solver* s, int array, void* out, size_t capacity,
                              size_t* count) {
  if (!s || !count || (!out && capacity > 0) || array < 0 || array >= swsph::kNumParticleArrays)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_copy_array: bad argument");
  *count = 0;
  const auto a = swsph::ParticleArray(array);
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    // the capacity check first, so that a short buffer is SWSPH_ERROR_CAPACITY
    const size_t n = s->solver->array_size(a);
    if (n > capacity)
      return fail(SWSPH_ERROR_CAPACITY, std::string("swsph_copy_array: ") +
                                            swsph::particle_array_name(a) + " has " +
                                            std::to_string(n) + " points, the buffer holds " +
                                            std::to_string(capacity));
    *count = swsph::particle_array_is_id(a)
                 ? s->solver->copy_array(a, static_cast<int32_t*>(out), capacity)
                 : s->solver->copy_array(a, static_cast<float*>(out), capacity);
    return SWSPH_OK;
  });
}

swsph_status swsph_sample_water(const swsph_solver* s, const float* xz, size_t n, float* out) {
  if (!s || (n > 0 && (!xz || !out)))
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_sample_water: null argument");
  static_assert(sizeof(swsph::WaterSample) == 4 * sizeof(float), "4 floats a sample");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->sample_water(xz, n, reinterpret_cast<swsph::WaterSample*>(out));
    return SWSPH_OK;
  });
}

swsph_status swsph_sample_water_device(const swsph_solver* s, const float* xz, size_t n,
                                       float* out) {
  if (!s || (n > 0 && (!xz || !out)))
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_sample_water_device: null argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    s->solver->sample_water_device(xz, n, reinterpret_cast<swsph::WaterSample*>(out));
    return SWSPH_OK;
  });
}

swsph_status swsph_height_field_device(const swsph_solver* s, int32_t nx, int32_t nz, float* out) {
  if (!s || !out) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_height_field_device: null argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    s->solver->height_field_device(nx, nz, reinterpret_cast<swsph::WaterSample*>(out));
    return SWSPH_OK;
  });
}

swsph_status swsph_get_device_arrays(const swsph_solver* s, swsph_device_arrays* out) {
  if (!s || !out) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_get_device_arrays: null argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    const swsph::DeviceArrays d = s->solver->device_arrays();
    if (s->backend != "cuda")
      return fail(SWSPH_ERROR_BACKEND, "swsph_get_device_arrays: the '" + s->backend +
                                           "' backend has no device arrays");
    *out = {d.cuda_stream, int64_t(d.n2), d.x2, d.u2, d.surface2, d.depth2, d.mass2, d.id2,
            int64_t(d.capacity3), d.n3, d.x3, d.v3, d.id3, int64_t(d.capacity_ghosts), d.n_ghosts,
            d.ghosts};
    return SWSPH_OK;
  });
}

const char* swsph_backend_name(const swsph_solver* s) { return s ? s->backend.c_str() : ""; }

swsph_status swsph_set_param(swsph_solver* s, const char* name, double value) {
  if (!s || !name) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_set_param: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->set_param(name, value);
    return SWSPH_OK;
  });
}

namespace {
swsph::Source2D source_of(float cx, float cz, float radius, float rate, int32_t enabled) {
  swsph::Source2D q;
  q.center_x = cx;
  q.center_z = cz;
  q.radius = radius;
  q.rate = rate;
  q.enabled = enabled != 0;
  return q;
}
swsph::Emitter3D emitter_of(const float* p, const float* d, float speed, float radius,
                            int32_t enabled) {
  swsph::Emitter3D e;
  for (int k = 0; k < 3; ++k) {
    e.position[k] = p[k];
    e.direction[k] = d[k];
  }
  e.speed = speed;
  e.radius = radius;
  e.enabled = enabled != 0;
  return e;
}
}  // namespace

swsph_status swsph_add_source_2d(swsph_solver* s, float cx, float cz, float radius, float rate,
                                 int32_t enabled, int32_t* index) {
  if (!s) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_add_source_2d: null solver");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    const int k = s->solver->add_source_2d(source_of(cx, cz, radius, rate, enabled));
    if (index) *index = k;
    return SWSPH_OK;
  });
}

swsph_status swsph_set_source_2d(swsph_solver* s, int32_t index, float cx, float cz, float radius,
                                 float rate, int32_t enabled) {
  if (!s) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_set_source_2d: null solver");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->set_source_2d(index, source_of(cx, cz, radius, rate, enabled));
    return SWSPH_OK;
  });
}

swsph_status swsph_add_emitter(swsph_solver* s, const float position[3], const float direction[3],
                               float speed, float radius, int32_t enabled, int32_t* index) {
  if (!s || !position || !direction)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_add_emitter: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    const int k = s->solver->add_emitter(emitter_of(position, direction, speed, radius, enabled));
    if (index) *index = k;
    return SWSPH_OK;
  });
}

swsph_status swsph_set_emitter(swsph_solver* s, int32_t index, const float position[3],
                               const float direction[3], float speed, float radius,
                               int32_t enabled) {
  if (!s || !position || !direction)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_set_emitter: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->set_emitter(index, emitter_of(position, direction, speed, radius, enabled));
    return SWSPH_OK;
  });
}

namespace {
swsph::Body body_of(int32_t shape, const float* h, const float* p, float yaw, const float* v,
                    float yaw_rate) {
  if (shape != 0 && shape != 1)
    throw swsph::Error("a body's shape must be 0 (box) or 1 (cylinder), got " + std::to_string(shape));
  return swsph::make_body(swsph::Body::Shape(shape), h, p, yaw, v, yaw_rate);
}
}  // namespace

swsph_status swsph_add_body(swsph_solver* s, int32_t shape, const float half_extents[3],
                            const float position[3], float yaw, const float velocity[3],
                            float yaw_rate, int32_t* index) {
  if (!s || !half_extents || !position || !velocity)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_add_body: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    const int k = s->solver->add_body(body_of(shape, half_extents, position, yaw, velocity, yaw_rate));
    if (index) *index = k;
    return SWSPH_OK;
  });
}

swsph_status swsph_set_body(swsph_solver* s, int32_t index, int32_t shape, const float half_extents[3],
                            const float position[3], float yaw, const float velocity[3],
                            float yaw_rate) {
  if (!s || !half_extents || !position || !velocity)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_set_body: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->set_body(index, body_of(shape, half_extents, position, yaw, velocity, yaw_rate));
    return SWSPH_OK;
  });
}

swsph_status swsph_body_force(const swsph_solver* s, int32_t index, float force[3], float torque[3],
                              float* displaced_volume) {
  if (!s || !force) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_body_force: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    const swsph::BodyForce f = s->solver->body_force(index);
    for (int k = 0; k < 3; ++k) {
      force[k] = f.force[k];
      if (torque) torque[k] = f.torque[k];
    }
    if (displaced_volume) *displaced_volume = f.displaced_volume;
    return SWSPH_OK;
  });
}

swsph_status swsph_set_param_text(swsph_solver* s, const char* name, const char* value) {
  if (!s || !name || !value)
    return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_set_param_text: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    s->solver->set_param(name, std::string(value));
    return SWSPH_OK;
  });
}

swsph_status swsph_get_param(const swsph_solver* s, const char* name, double* value) {
  if (!s || !name || !value) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_get_param: null argument");
  return guarded(SWSPH_ERROR_INVALID_ARGUMENT, [&] {
    *value = swsph::get_param(s->solver->params(), name);
    return SWSPH_OK;
  });
}

swsph_status swsph_save(const swsph_solver* s, const char* path) {
  if (!s || !path) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_save: null argument");
  return guarded(SWSPH_ERROR_BACKEND, [&] {
    s->solver->save(path);
    return SWSPH_OK;
  });
}

swsph_status swsph_restore(swsph_solver* s, const char* path) {
  if (!s || !path) return fail(SWSPH_ERROR_INVALID_ARGUMENT, "swsph_restore: null argument");
  return guarded(SWSPH_ERROR_SCENE, [&] {
    s->solver->restore(path);
    return SWSPH_OK;
  });
}

const char* swsph_last_error(void) { return g_last_error.c_str(); }

}  // extern "C"
