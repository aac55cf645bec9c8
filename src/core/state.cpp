#include "state.h"

#include "backend.h"
#include "swsph/error.hpp"

namespace swsph {

ParticleState initial_particle_state(const InitialState& s) {
  ParticleState st;
  st.resize(int(s.x2.size()), int(s.x3.size()));
  const Fluid2D f = st.view2d();  // value-initialised: every field zero
  for (int i = 0; i < f.n; ++i) {
    f.x[i] = s.x2[size_t(i)];
    f.u[i] = s.u2[size_t(i)];
    f.m[i] = s.m2[size_t(i)];
    f.id[i] = initial_id_2d(i);
  }
  const Fluid3D g = st.view3d();
  for (int i = 0; i < g.n; ++i) init_particle_3d(g, i, s.x3[size_t(i)], s.v3[size_t(i)], initial_id_3d(f.n, i));
  st.boundary_mass.assign(s.boundary.size(), 0.0f);
  st.counters = initial_counters(st.n2, st.n3);
  return st;
}

void check_counts_fit(const std::string& what, long n2, long n_boundary, long n3, long n_ghosts,
                      const StateLimits& lim) {
  auto refuse = [&](const std::string& why) { throw Error(what + ": " + why); };
  if (n2 < 0 || n2 > lim.capacity_2d)
    refuse("holds " + std::to_string(n2) + " 2D particles, more than the solver's 2D capacity " +
           std::to_string(lim.capacity_2d) + " (max_particles_2d)");
  if (lim.fixed_2d && n2 != lim.capacity_2d)
    refuse("holds " + std::to_string(n2) + " 2D particles, the solver " +
           std::to_string(lim.capacity_2d) + " (its 2D count cannot change)");
  if (n_boundary != lim.n_boundary)
    refuse("holds " + std::to_string(n_boundary) + " boundary masses, the solver has " +
           std::to_string(lim.n_boundary) + " boundary particles");
  if (n3 < 0 || n3 > lim.capacity_3d)
    refuse("holds " + std::to_string(n3) + " 3D particles, more than max_particles_3d = " +
           std::to_string(lim.capacity_3d));
  if (n_ghosts < 0 || n_ghosts > lim.capacity_ghosts)
    refuse("holds " + std::to_string(n_ghosts) + " ghosts, more than max_ghosts = " +
           std::to_string(lim.capacity_ghosts));
}

void check_state_fits(const ParticleState& s, const StateLimits& lim) {
  const std::string what = "particle state";
  check_counts_fit(what, s.n2, long(s.boundary_mass.size()), s.n3, long(s.ghosts.size()), lim);
  if (s.counters.n2 != s.n2 || s.counters.n3 != s.n3 || s.counters.n_ghosts != int(s.ghosts.size()))
    throw Error(what + ": its counters do not match its particle counts");
  if (s.n2_step < -1 || s.n2_step > s.n2 || (lim.fixed_2d && s.n2_step >= 0 && s.n2_step != s.n2))
    throw Error(what + ": its step's 2D count " + std::to_string(s.n2_step) +
                (lim.fixed_2d ? " is neither -1 nor its 2D count " + std::to_string(s.n2) +
                                    " (the 2D count cannot grow here)"
                              : " lies outside [-1, " + std::to_string(s.n2) + "]"));
  bool sized = true;
  visit_fields_2d([&](FieldInfo, const auto& a) { sized &= long(a.size()) == long(s.n2); }, s.f2);
  visit_fields_3d([&](FieldInfo, const auto& a) { sized &= long(a.size()) == long(s.n3); }, s.f3);
  if (!sized) throw Error(what + ": a field array's length differs from its particle count");
}

namespace {
struct ArrayInfo {
  const char* name;
  int kind;        // 0: 2D particles, 1: 3D particles, 2: ghosts
  int components;  // values per point
  bool id;         // int32 ids (else floats)
  StateParts parts;
};
constexpr unsigned kNone = 0;
// Indexed by ParticleArray.
const ArrayInfo kArrays[kNumParticleArrays] = {
    {"Position2D", 0, 3, false, {field_bit(Field2D::x) | field_bit(Field2D::s), kNone, false, false}},
    {"Velocity2D", 0, 3, false, {field_bit(Field2D::u), kNone, false, false}},
    {"Depth2D", 0, 1, false, {field_bit(Field2D::h), kNone, false, false}},
    {"Mass2D", 0, 1, false, {field_bit(Field2D::m), kNone, false, false}},
    {"Id2D", 0, 1, true, {field_bit(Field2D::id), kNone, false, false}},
    {"Position3D", 1, 3, false, {kNone, field_bit(Field3D::x), false, false}},
    {"Velocity3D", 1, 3, false, {kNone, field_bit(Field3D::v), false, false}},
    {"Id3D", 1, 1, true, {kNone, field_bit(Field3D::id), false, false}},
    {"Ghosts", 2, 3, false, {kNone, kNone, false, true}},
};
const ArrayInfo& info(ParticleArray a) {
  const int k = int(a);
  if (k < 0 || k >= kNumParticleArrays)
    throw Error("particle array " + std::to_string(k) + " does not exist (0 to " +
                std::to_string(kNumParticleArrays - 1) + ")");
  return kArrays[k];
}
}  // namespace

int particle_array_components(ParticleArray a) { return info(a).components; }
bool particle_array_is_id(ParticleArray a) { return info(a).id; }
const char* particle_array_name(ParticleArray a) { return info(a).name; }
StateParts parts_of(ParticleArray a) { return info(a).parts; }

size_t particle_count(const ParticleState& s, ParticleArray a) {
  const int kind = info(a).kind;
  return kind == 0 ? size_t(s.n2) : kind == 1 ? size_t(s.n3) : s.ghosts.size();
}

size_t particle_count(const Counters& c, ParticleArray a) {
  const int kind = info(a).kind;
  return size_t(kind == 0 ? c.n2d : kind == 1 ? c.n3d : c.n_ghosts);
}

void copy_array_values(const ParticleState& s, ParticleArray a, float* out) {
  const size_t n = particle_count(s, a);
  auto put3 = [&](size_t i, float x, float y, float z) {
    out[3 * i] = x;
    out[3 * i + 1] = y;
    out[3 * i + 2] = z;
  };
  for (size_t i = 0; i < n; ++i) switch (a) {
      case ParticleArray::Position2D: put3(i, s.f2.x[i].x, s.f2.s[i].y, s.f2.x[i].z); break;
      case ParticleArray::Velocity2D: put3(i, s.f2.u[i].x, 0.0f, s.f2.u[i].z); break;
      case ParticleArray::Depth2D: out[i] = s.f2.h[i]; break;
      case ParticleArray::Mass2D: out[i] = s.f2.m[i]; break;
      case ParticleArray::Position3D: put3(i, s.f3.x[i].x, s.f3.x[i].y, s.f3.x[i].z); break;
      case ParticleArray::Velocity3D: put3(i, s.f3.v[i].x, s.f3.v[i].y, s.f3.v[i].z); break;
      case ParticleArray::Ghosts: put3(i, s.ghosts[i].x, s.ghosts[i].y, s.ghosts[i].z); break;
      default: throw Error(std::string("copy_array: ") + info(a).name + " holds int32 ids, not floats");
    }
}

void copy_array_values(const ParticleState& s, ParticleArray a, int32_t* out) {
  if (!info(a).id) throw Error(std::string("copy_array: ") + info(a).name + " holds floats, not ids");
  const size_t n = particle_count(s, a);
  const auto& ids = a == ParticleArray::Id2D ? s.f2.id : s.f3.id;
  for (size_t i = 0; i < n; ++i) out[i] = ids[i];
}

void fill_snapshot(const ParticleState& s, Snapshot& o) {
  const size_t n2 = size_t(s.n2);
  const auto& f = s.f2;
  o.x2.resize(n2); o.y2.resize(n2); o.z2.resize(n2); o.vx2.resize(n2); o.vz2.resize(n2);
  o.depth2.resize(n2); o.mass2.resize(n2); o.id2.resize(n2);
  for (size_t i = 0; i < n2; ++i) {
    o.x2[i] = f.x[i].x; o.z2[i] = f.x[i].z; o.y2[i] = f.s[i].y;
    o.vx2[i] = f.u[i].x; o.vz2[i] = f.u[i].z;
    o.depth2[i] = f.h[i]; o.mass2[i] = f.m[i]; o.id2[i] = f.id[i];
  }
  const size_t n3 = size_t(s.n3);
  const auto& g = s.f3;
  o.x3.resize(n3); o.y3.resize(n3); o.z3.resize(n3);
  o.vx3.resize(n3); o.vy3.resize(n3); o.vz3.resize(n3); o.id3.resize(n3);
  for (size_t i = 0; i < n3; ++i) {
    o.x3[i] = g.x[i].x; o.y3[i] = g.x[i].y; o.z3[i] = g.x[i].z;
    o.vx3[i] = g.v[i].x; o.vy3[i] = g.v[i].y; o.vz3[i] = g.v[i].z; o.id3[i] = g.id[i];
  }
  const size_t ng = s.ghosts.size();
  o.xg.resize(ng); o.yg.resize(ng); o.zg.resize(ng);
  for (size_t i = 0; i < ng; ++i) {
    o.xg[i] = s.ghosts[i].x; o.yg[i] = s.ghosts[i].y; o.zg[i] = s.ghosts[i].z;
  }
}

Counters public_counters(const LiveCounters& k, long n_boundary) {
  Counters c;
  c.n2d = k.n2;
  c.n3d = k.n3;
  c.peak_n3d = k.peak_n3 > k.n3 ? k.peak_n3 : k.n3;  // a restored state starts its peak anew
  c.n_ghosts = k.n_ghosts;
  c.n_boundary = n_boundary;
  c.spawned = long(k.spawned);
  c.refused_spawns = long(k.refused_spawns);
  c.deleted = long(k.deleted);
  c.ghosts_dropped = long(k.ghosts_dropped);
  c.emitted = long(k.emitted);
  c.refused_emissions = long(k.refused_emissions);
  c.mass_added_2d = k.mass_added_2d;
  c.mass_removed_2d = k.mass_removed_2d;
  c.landed = long(k.landed);
  c.refused_landings = long(k.refused_landings);
  c.splits = long(k.splits);
  c.refused_splits = long(k.refused_splits);
  return c;
}

}  // namespace swsph

namespace swsph {

void Backend::download(Snapshot& out) const {
  ParticleState s;
  read_state(s, kSnapshotParts);
  fill_snapshot(s, out);
}

}  // namespace swsph
