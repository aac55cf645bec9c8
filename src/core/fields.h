// The particle field table: every array of every particle kind, described once.
//
// Each SWSPH_FIELDS_* list names a field's element type, its name, its role and what it holds.
// Everything that handles particle arrays as a whole is generated from these lists, on both
// backends: the raw-pointer views the per-particle functions read (Fluid2D, Fluid3D), the
// backends' storage (FieldArrays, sized by one call), reordering by cell and compaction (the
// kState fields), the reset of a spawned particle, the host copy of the whole state
// (ParticleState: snapshots, tests, save and restore) and the bytes per particle. A new
// attribute is one line here (and the formula that uses it).
//
// Roles:
//   kState   carried from step to step: reordered by the grid builds, kept by compaction, part
//            of a saved state;
//   kScratch written by a stage of the step before any stage reads it (not reordered, not
//            compacted; its contents between steps mean nothing).
#pragma once
#include <cstddef>
#include <vector>

#include "vec.h"

namespace swsph {

enum FieldRole : int { kState = 0, kScratch = 1 };

// 2D shallow-water particles (docs/paper.md §1), reordered by 2D cell each step; the arrays hold
// the 2D capacity, the first n live (more after dry landings and splits).
#define SWSPH_FIELDS_2D(X)                                                              \
  X(Vec2, x, kState, "position in the xz plane")                                        \
  X(Vec2, u, kState, "horizontal velocity")                                             \
  X(Vec2, a, kScratch, "acceleration of this step's force pass (eq. 5; read by eq. 11)") \
  X(float, m, kState, "mass (kg)")                                                      \
  X(float, rho, kState, "2D density, mass per area (kg/m^2); read by the boundary pass") \
  X(float, inv_rho, kScratch, "1 / rho, set by the density pass (read by eq. 5's viscosity)") \
  X(float, h, kState, "depth (eq. 3)")                                                  \
  X(float, h_prev, kScratch, "depth one step before (eq. 6), set by the density pass")  \
  X(float, wave_speed, kScratch, "long-wave speed sqrt(g h), set by the density pass (the shock term's signal speed)") \
  X(float, support, kScratch, "kernel support R_i (variable smoothing length): the boundary pass's guess, then the density pass's") \
  X(float, inv_support, kScratch, "1 / R_i, set by the density pass (the force pass's q = r / R_j as a product)") \
  X(float, grad_scale, kScratch, "grad W(r, R_i) / Omega_i = grad_scale_i (1 - r / R_i)^3 x: the variable support's gradient factor over its grad-h factor, set by the density pass") \
  X(Vec3, s, kState, "surface point (x, h + H(x), z)")                                  \
  X(Vec3, s_prev, kScratch, "surface point one step before (eq. 15), set by the density pass") \
  X(float, body_head, kScratch, "pressure head of the bodies on the particle (m, bodies.h)")  \
  X(Vec2, body_push, kScratch, "its push on the bodies, m g grad(head) (bodies.h)")          \
  X(float, body_total_head, kScratch, "Shepard mean of S + head around the particle (m, bodies.h)") \
  X(int, split_level, kState, "times the particle was split (particle splitting, splitting.h)") \
  X(int, id, kState, "persistent particle id")

// 3D Position Based Fluids particles (docs/paper.md §2), reordered by 3D cell each step. The
// arrays hold `capacity` entries, the first `n` live.
#define SWSPH_FIELDS_3D(X)                                                              \
  X(Vec3, x, kState, "position at the start of the step")                               \
  X(Vec3, v, kState, "velocity")                                                        \
  X(Vec3, p, kState, "predicted position, corrected by the constraint iterations (= x between steps)") \
  X(Vec3, dp, kScratch, "position correction of an iteration; the velocity change in finalize") \
  X(float, lambda, kScratch, "constraint multiplier")                                   \
  X(float, rho, kScratch, "density of the last iteration; in finalize |omega| (both backends)") \
  X(Vec3, omega, kScratch, "vorticity (for confinement)")                               \
  X(int, id, kState, "persistent particle id")

// ---- raw-pointer views, the per-particle functions' argument ----

#define SWSPH_FIELD_POINTER(T, name, role, doc) T* name;
struct Fluid2D {
  SWSPH_FIELDS_2D(SWSPH_FIELD_POINTER)
  int n;  // particles; on the GPU, where dry landings can add some, the arrays' capacity
  const int* n_step = nullptr;  // there: this step's 2D count, in device memory
};
struct Fluid3D {
  SWSPH_FIELDS_3D(SWSPH_FIELD_POINTER)
  int n;         // live particles (on the GPU only a bound: the live count is on the device)
  int capacity;  // entries each array holds
};
#undef SWSPH_FIELD_POINTER

// The 2D particles a stage of this step runs over (dry landings append theirs after the step's
// 2D stages, coupling.h).
SWSPH_HD int step_count(const Fluid2D& f) { return f.n_step ? *f.n_step : f.n; }

// Boundary particles on the domain walls and inside obstacles (static positions, sorted by cell
// once at setup). Their mass follows the depth of the water next to them, so that the density
// near a wall does not drop (docs/paper.md §1), and is zero where no water is near.
struct Boundary2D {
  const Vec2* x;
  float* m;
  int n;
};

// ---- generated operations ----

// Field indices, in table order (Field2D::h, Field3D::omega, ...), and masks of them.
#define SWSPH_FIELD_INDEX(T, name, role, doc) name,
struct Field2D {
  enum : int { SWSPH_FIELDS_2D(SWSPH_FIELD_INDEX) kCount };
};
struct Field3D {
  enum : int { SWSPH_FIELDS_3D(SWSPH_FIELD_INDEX) kCount };
};
#undef SWSPH_FIELD_INDEX
SWSPH_HD constexpr unsigned field_bit(int index) { return 1u << index; }
constexpr unsigned kAllFields = ~0u;

struct FieldInfo {
  const char* name;
  int role;
  size_t bytes;  // per particle
  int index;     // Field2D:: or Field3D:: index
};

// f(info, a.name, b.name, ...) for every field of the kind, in table order: a, b, ... are views,
// storages or host copies of the same kind (anything with the table's member names).
#define SWSPH_VISIT_FIELD_2D(T, name, role, doc) \
  f(FieldInfo{#name, role, sizeof(T), Field2D::name}, s.name...);
#define SWSPH_VISIT_FIELD_3D(T, name, role, doc) \
  f(FieldInfo{#name, role, sizeof(T), Field3D::name}, s.name...);
template <class F, class... S>
SWSPH_HD void visit_fields_2d(F&& f, S&&... s) {
  SWSPH_FIELDS_2D(SWSPH_VISIT_FIELD_2D)
}
template <class F, class... S>
SWSPH_HD void visit_fields_3d(F&& f, S&&... s) {
  SWSPH_FIELDS_3D(SWSPH_VISIT_FIELD_3D)
}
#undef SWSPH_VISIT_FIELD_2D
#undef SWSPH_VISIT_FIELD_3D
static_assert(Field2D::kCount <= 32 && Field3D::kCount <= 32, "field masks are 32 bits");

// Particle k of view d takes the state of particle j of view s (reordering, compaction).
SWSPH_HD void copy_state_2d(const Fluid2D& d, int k, const Fluid2D& s, int j) {
  visit_fields_2d(
      [&](FieldInfo fi, auto* to, auto* from) {
        if (fi.role == kState) to[k] = from[j];
      },
      d, s);
}
SWSPH_HD void copy_state_3d(const Fluid3D& d, int k, const Fluid3D& s, int j) {
  visit_fields_3d(
      [&](FieldInfo fi, auto* to, auto* from) {
        if (fi.role == kState) to[k] = from[j];
      },
      d, s);
}

// A new 3D particle in slot k: every field zero, then position, predicted position, velocity
// and id (spawning, docs/paper.md §3; the initial 3D water).
SWSPH_HD void init_particle_3d(const Fluid3D& d, int k, Vec3 x, Vec3 v, int id) {
  visit_fields_3d([&](FieldInfo, auto* a) { a[k] = {}; }, d);
  d.x[k] = x;
  d.p[k] = x;
  d.v[k] = v;
  d.id[k] = id;
}

// Storage of one particle kind: one array per field, of an array template A (std::vector on the
// host, DeviceArray on the GPU) with resize(n) and data().
#define SWSPH_FIELD_ARRAY(T, name, role, doc) A<T> name;
template <template <class> class A>
struct Fluid2DArrays {
  SWSPH_FIELDS_2D(SWSPH_FIELD_ARRAY)
  void resize(size_t n) {
    visit_fields_2d([&](FieldInfo, auto& a) { a.resize(n); }, *this);
  }
  Fluid2D view(int n) {
    Fluid2D v;
    visit_fields_2d([&](FieldInfo, auto*& p, auto& a) { p = a.data(); }, v, *this);
    v.n = n;
    return v;
  }
};
template <template <class> class A>
struct Fluid3DArrays {
  SWSPH_FIELDS_3D(SWSPH_FIELD_ARRAY)
  void resize(size_t n) {
    visit_fields_3d([&](FieldInfo, auto& a) { a.resize(n); }, *this);
  }
  Fluid3D view(int n, int capacity) {
    Fluid3D v;
    visit_fields_3d([&](FieldInfo, auto*& p, auto& a) { p = a.data(); }, v, *this);
    v.n = n;
    v.capacity = capacity;
    return v;
  }
};
#undef SWSPH_FIELD_ARRAY

template <class T>
using HostVector = std::vector<T>;

// Bytes one particle of each kind takes in the field arrays (one buffer set).
inline size_t field_bytes_2d() {
  size_t b = 0;
  visit_fields_2d([&](FieldInfo fi) { b += fi.bytes; });
  return b;
}
inline size_t field_bytes_3d() {
  size_t b = 0;
  visit_fields_3d([&](FieldInfo fi) { b += fi.bytes; });
  return b;
}

}  // namespace swsph
