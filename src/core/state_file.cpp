#include "state_file.h"

#include "setup.h"

#include <cstring>
#include <istream>
#include <ostream>
#include <vector>

#include "swsph/error.hpp"
#include "swsph/params.hpp"

namespace swsph {

namespace {

// The file is little-endian, written and read in the host's byte order.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "state files are little-endian");

constexpr char kMagic[8] = {'S', 'W', 'S', 'P', 'H', 'S', 'T', '\n'};

// FNV-1a over the bytes of values fed one by one (no struct padding is ever hashed).
struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t k = 0; k < n; ++k) h = (h ^ c[k]) * 1099511628211ull;
  }
  template <class T>
  void add(const T& v) {
    bytes(&v, sizeof v);
  }
  void add_floats(std::initializer_list<float> v) {
    for (float x : v) add(x);
  }
};

struct Writer {
  std::ostream& o;
  void bytes(const void* p, size_t n) { o.write(static_cast<const char*>(p), std::streamsize(n)); }
  template <class T>
  void put(const T& v) {
    bytes(&v, sizeof v);
  }
  void text(const std::string& s) {
    put(uint32_t(s.size()));
    bytes(s.data(), s.size());
  }
  template <class T>
  void array(const char* name, const std::vector<T>& a) {
    text(name);
    put(uint32_t(sizeof(T)));
    put(uint64_t(a.size()));
    bytes(a.data(), a.size() * sizeof(T));
  }
};

struct Reader {
  std::istream& i;
  const std::string& what;
  [[noreturn]] void fail(const std::string& why) const { throw Error(what + ": " + why); }
  void bytes(void* p, size_t n, const char* item) {
    i.read(static_cast<char*>(p), std::streamsize(n));
    if (size_t(i.gcount()) != n) fail(std::string("truncated (ends inside ") + item + ")");
  }
  template <class T>
  T get(const char* item) {
    T v;
    bytes(&v, sizeof v, item);
    return v;
  }
  std::string text(const char* item) {
    const uint32_t n = get<uint32_t>(item);
    if (n > 4096) fail(std::string("corrupt (") + item + " of " + std::to_string(n) + " bytes)");
    std::string s(n, '\0');
    bytes(&s[0], n, item);
    return s;
  }
  std::string pending;  // a field name read ahead (a scratch field the file does not have)
  // An array saved under `name` with elements of sizeof(T), `count` of them. A scratch field
  // (written before it is read) that a file of an older build lacks reads as zeros.
  template <class T>
  void array(const char* name, std::vector<T>& a, uint64_t count, bool optional = false) {
    const std::string got = pending.empty() ? text("a field name") : pending;
    pending.clear();
    if (got != name && optional) {
      pending = got;
      a.assign(size_t(count), T{});
      return;
    }
    if (got != name) fail("field '" + got + "' where this build has '" + name + "'");
    const uint32_t es = get<uint32_t>(name);
    if (es != sizeof(T))
      fail("field '" + got + "' has " + std::to_string(es) + "-byte elements, this build " +
           std::to_string(sizeof(T)));
    const uint64_t n = get<uint64_t>(name);
    if (n != count)
      fail("field '" + got + "' holds " + std::to_string(n) + " entries, expected " +
           std::to_string(count));
    a.resize(size_t(n));
    bytes(a.data(), size_t(n) * sizeof(T), name);
  }
};

}  // namespace

uint64_t scene_fingerprint(const Scene& s) {
  Fnv f;
  // Parameters added with format version 3 count only where they differ from their defaults, so
  // a scene keeps the fingerprint that files of earlier builds hold. spawn_thresholds does not
  // count at all: earlier builds had the paper's form only, which the paper's preset keeps and
  // the default replaces, so files of earlier builds restore into scenes of either form and
  // continue under the paper's form (Solver::restore); a file of this build carries the form
  // among its run-time parameters, and the restored solver takes it.
  static const Params defaults;
  for (const ParamInfo& p : params_table()) {
    if (p.name == "spawn_thresholds") continue;
    // the 2D grid's cell changes no physics (only the rounding of the neighbour sums): a file
    // restores into the same scene on any grid
    if (p.name == "cells_per_support_2d") continue;
    const bool added_in_v3 = p.name == "grid_buckets" || p.name == "body_stiffness" ||
                             p.name == "gamma_3d_ratio" || p.name == "gamma_top_ratio" ||
                             p.name == "gamma_steep_ratio";
    if (added_in_v3 && get_param(s.params, p.name) == get_param(defaults, p.name)) continue;
    // The variable smoothing length, the shock term and dry landing came later still, as
    // defaults: they count only where they change what earlier builds ran (the fixed support, no
    // shock term, no landing, the 2D count as capacity), so a file of an earlier build restores
    // where the physics is the same (the paper preset) and is refused where it is not.
    const bool fixed = s.params.smoothing_2d == Smoothing2D::Fixed;
    if (p.name == "smoothing_2d" && fixed) continue;
    if (p.name == "smoothing_max_2d" && fixed) continue;
    // splitting came with version 5: it counts only where particles can split
    if ((p.name == "split_ratio_2d" || p.name == "split_levels_2d") && !splits_2d(s.params))
      continue;
    if (p.name == "shock_alpha_2d" && s.params.shock_alpha_2d == 0.0f) continue;
    const bool landing = s.params.dry_landing;
    if ((p.name == "dry_landing" || p.name == "land_speed_ratio") && !landing) continue;
    if (p.name == "max_particles_2d" && s.params.max_particles_2d == 0) continue;
    f.bytes(p.name.data(), p.name.size());
    f.add(get_param(s.params, p.name));
  }
  for (int k = 0; k < 3; ++k) f.add_floats({s.domain_min[size_t(k)], s.domain_max[size_t(k)]});
  const TerrainDesc& t = s.terrain;
  f.add(int(t.type));
  f.add(t.nx);
  f.add(t.nz);
  f.add(uint64_t(t.bumps.size()));
  f.add(uint64_t(t.heights.size()));
  f.add(uint64_t(s.obstacles.size()));
  f.add(uint64_t(s.water_2d.size()));
  f.add(uint64_t(s.water_3d.size()));
  f.add_floats({t.height, t.slope_x, t.slope_z, t.map_min_x, t.map_min_z, t.map_max_x,
                t.map_max_z, t.height_scale});
  for (const Bump& b : t.bumps) f.add_floats({b.cx, b.cz, b.radius, b.height});
  for (float h : t.heights) f.add(h);
  for (const Obstacle& o : s.obstacles) {
    f.add(int(o.type));
    f.add_floats({o.min_x, o.min_z, o.max_x, o.max_z, o.cx, o.cz, o.radius, o.top});
  }
  for (const Water2D& w : s.water_2d) {
    f.add(int(w.shape));
    f.add(w.has_surface);
    f.add_floats({w.min_x, w.min_z, w.max_x, w.max_z, w.cx, w.cz, w.radius, w.depth, w.surface,
                  w.vx, w.vz});
  }
  for (const Water3D& w : s.water_3d) {
    f.add(int(w.shape));
    for (int k = 0; k < 3; ++k)
      f.add_floats({w.min[size_t(k)], w.max[size_t(k)], w.center[size_t(k)], w.velocity[size_t(k)]});
    f.add(w.radius);
  }
  return f.h;
}

void write_state_file(std::ostream& out, const StateFileHeader& h, const ParticleState& s) {
  Writer w{out};
  w.bytes(kMagic, sizeof kMagic);
  w.put(kStateFileVersion);
  w.put(h.scene_fingerprint);
  w.put(h.time);
  w.put(h.steps);
  w.text(h.backend);
  w.put(uint32_t(h.run_time_params.size()));
  for (const auto& [name, value] : h.run_time_params) {
    w.text(name);
    w.put(value);
  }
  w.put(uint32_t(h.sources_2d.size()));
  for (const Source2D& q : h.sources_2d) {
    for (float v : {q.center_x, q.center_z, q.radius, q.rate}) w.put(v);
    w.put(uint8_t(q.enabled));
  }
  w.put(uint32_t(h.emitters.size()));
  for (size_t k = 0; k < h.emitters.size(); ++k) {
    const Emitter3D& e = h.emitters[k];
    for (float v : e.position) w.put(v);
    for (float v : e.direction) w.put(v);
    for (float v : {e.speed, e.radius, h.emitter_advanced[k]}) w.put(v);
    w.put(uint8_t(e.enabled));
  }
  w.put(uint32_t(h.bodies.size()));
  for (const Body& b : h.bodies) {
    w.put(int32_t(b.shape));
    for (float v : b.half_extents) w.put(v);
    for (float v : b.position) w.put(v);
    w.put(b.yaw);
    for (float v : b.velocity) w.put(v);
    w.put(b.yaw_rate);
  }
  w.put(int64_t(s.n2));
  w.put(int64_t(s.n3));
  w.put(int64_t(s.boundary_mass.size()));
  w.put(int64_t(s.ghosts.size()));
  const LiveCounters& k = s.counters;
  w.put(int64_t(k.next_id));
  for (unsigned long long c : {k.spawned, k.refused_spawns, k.deleted, k.ghosts_dropped,
                               k.emitted, k.refused_emissions})
    w.put(uint64_t(c));
  w.put(k.mass_added_2d);
  w.put(k.mass_removed_2d);
  w.put(uint64_t(k.landed));
  w.put(uint64_t(k.refused_landings));
  w.put(uint64_t(k.splits));
  w.put(uint64_t(k.refused_splits));
  visit_fields_2d([&](FieldInfo fi, const auto& a) { w.array(fi.name, a); }, s.f2);
  visit_fields_3d([&](FieldInfo fi, const auto& a) { w.array(fi.name, a); }, s.f3);
  w.array("boundary_mass", s.boundary_mass);
  w.array("ghosts", s.ghosts);
  w.bytes(kMagic, sizeof kMagic);  // end marker
  if (!out) throw Error("writing the state failed (disk full or not writable?)");
}

ParticleState read_state_file(std::istream& in, uint64_t fingerprint, const StateLimits& limits,
                              StateFileHeader* hp, const std::string& what) {
  Reader r{in, what, {}};
  char magic[sizeof kMagic];
  in.read(magic, sizeof magic);
  if (size_t(in.gcount()) != sizeof magic || std::memcmp(magic, kMagic, sizeof magic) != 0)
    r.fail("not a swsph state file");
  const uint32_t version = r.get<uint32_t>("the version");
  if (version < 1 || version > kStateFileVersion)
    r.fail("format version " + std::to_string(version) + ", this build reads versions 1 to " +
           std::to_string(kStateFileVersion));
  StateFileHeader h;
  h.scene_fingerprint = r.get<uint64_t>("the header");
  if (h.scene_fingerprint != fingerprint)
    r.fail("saved from another scene (its parameters, domain, terrain, obstacles or water differ "
           "from this solver's)");
  h.time = r.get<double>("the header");
  h.steps = r.get<int64_t>("the header");
  h.backend = r.text("the header");
  if (version >= 2) {
    const uint32_t n = r.get<uint32_t>("the run-time parameters");
    if (n > 1000) r.fail("corrupt (" + std::to_string(n) + " run-time parameters)");
    for (uint32_t k = 0; k < n; ++k) {
      std::string name = r.text("the run-time parameters");
      const double value = r.get<double>("the run-time parameters");
      h.run_time_params.emplace_back(std::move(name), value);
    }
  }
  if (version >= 3) {
    const uint32_t ns = r.get<uint32_t>("the sources");
    if (ns > 1000) r.fail("corrupt (" + std::to_string(ns) + " sources)");
    for (uint32_t k = 0; k < ns; ++k) {
      Source2D q;
      for (float* v : {&q.center_x, &q.center_z, &q.radius, &q.rate}) *v = r.get<float>("the sources");
      q.enabled = r.get<uint8_t>("the sources") != 0;
      h.sources_2d.push_back(q);
    }
    const uint32_t ne = r.get<uint32_t>("the emitters");
    if (ne > 100000) r.fail("corrupt (" + std::to_string(ne) + " emitters)");
    for (uint32_t k = 0; k < ne; ++k) {
      Emitter3D e;
      for (float& v : e.position) v = r.get<float>("the emitters");
      for (float& v : e.direction) v = r.get<float>("the emitters");
      e.speed = r.get<float>("the emitters");
      e.radius = r.get<float>("the emitters");
      h.emitter_advanced.push_back(r.get<float>("the emitters"));
      e.enabled = r.get<uint8_t>("the emitters") != 0;
      h.emitters.push_back(e);
    }
    const uint32_t nb = r.get<uint32_t>("the bodies");
    if (nb > 1000) r.fail("corrupt (" + std::to_string(nb) + " bodies)");
    for (uint32_t k = 0; k < nb; ++k) {
      Body b;
      const int32_t shape = r.get<int32_t>("the bodies");
      if (shape != 0 && shape != 1) r.fail("corrupt (a body of shape " + std::to_string(shape) + ")");
      b.shape = Body::Shape(shape);
      for (float& v : b.half_extents) v = r.get<float>("the bodies");
      for (float& v : b.position) v = r.get<float>("the bodies");
      b.yaw = r.get<float>("the bodies");
      for (float& v : b.velocity) v = r.get<float>("the bodies");
      b.yaw_rate = r.get<float>("the bodies");
      h.bodies.push_back(b);
    }
  }
  const int64_t n2 = r.get<int64_t>("the counts"), n3 = r.get<int64_t>("the counts");
  const int64_t nb = r.get<int64_t>("the counts"), ng = r.get<int64_t>("the counts");
  check_counts_fit(what, long(n2), long(nb), long(n3), long(ng), limits);
  ParticleState s;
  s.n2 = int(n2);
  s.n3 = int(n3);
  s.counters.n2 = int(n2);
  s.counters.n3 = int(n3);
  s.counters.n_ghosts = int(ng);
  s.counters.next_id = int(r.get<int64_t>("the counters"));
  s.counters.spawned = r.get<uint64_t>("the counters");
  s.counters.refused_spawns = r.get<uint64_t>("the counters");
  s.counters.deleted = r.get<uint64_t>("the counters");
  s.counters.ghosts_dropped = r.get<uint64_t>("the counters");
  if (version >= 3) {
    s.counters.emitted = r.get<uint64_t>("the counters");
    s.counters.refused_emissions = r.get<uint64_t>("the counters");
    s.counters.mass_added_2d = r.get<double>("the counters");
    s.counters.mass_removed_2d = r.get<double>("the counters");
  }
  if (version >= 4) {
    s.counters.landed = r.get<uint64_t>("the counters");
    s.counters.refused_landings = r.get<uint64_t>("the counters");
  }
  if (version >= 5) {
    s.counters.splits = r.get<uint64_t>("the counters");
    s.counters.refused_splits = r.get<uint64_t>("the counters");
  }
  visit_fields_2d(
      [&](FieldInfo fi, auto& a) {
        // split_level came with version 5: an older state's particles were never split
        const bool optional = fi.role == kScratch || (version < 5 && fi.index == Field2D::split_level);
        r.array(fi.name, a, uint64_t(n2), optional);
      },
      s.f2);
  visit_fields_3d(
      [&](FieldInfo fi, auto& a) { r.array(fi.name, a, uint64_t(n3), fi.role == kScratch); }, s.f3);
  if (version == 1) {  // version 1 numbered 3D particles from 0; ids now follow the 2D ones
    for (int& id : s.f3.id) id = initial_id_3d(s.n2, id);
    s.counters.next_id = initial_id_3d(s.n2, s.counters.next_id);
  }
  r.array("boundary_mass", s.boundary_mass, uint64_t(nb));
  r.array("ghosts", s.ghosts, uint64_t(ng));
  char end[sizeof kMagic];
  r.bytes(end, sizeof end, "the end marker");
  if (std::memcmp(end, kMagic, sizeof end) != 0) r.fail("corrupt (no end marker)");
  if (hp) *hp = h;
  return s;
}

}  // namespace swsph
