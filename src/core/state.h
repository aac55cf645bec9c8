// The whole particle state as host arrays (every field of the table in fields.h), the one
// format in which a backend's state leaves or enters it: snapshots for output, the stage-parity
// tests, save and restore. Backend::read_state copies the parts asked for, write_state sets all.
#pragma once
#include <vector>

#include "bookkeeping.h"
#include "fields.h"
#include "swsph/solver.hpp"

namespace swsph {

struct InitialState;

// Which parts read_state copies: masks of fields (fields.h), the boundary masses, the ghosts.
// The fields outside the masks come back empty.
struct StateParts {
  unsigned fields_2d = kAllFields;
  unsigned fields_3d = kAllFields;
  bool boundary = true;
  bool ghosts = true;
};

struct ParticleState {
  int n2 = 0;                          // 2D particles (f2 arrays hold n2 entries)
  // The 2D particles of the running step: those before the particles a step's splits and
  // landings append (which join at the next 2D grid build). -1: all n2 (the state files, a new
  // state). A state read mid-step and written back so resumes that step exactly.
  int n2_step = -1;
  int step_count_2d() const { return n2_step >= 0 ? n2_step : n2; }  // n2_step, -1 read as n2
  Fluid2DArrays<HostVector> f2;
  int n3 = 0;                          // live 3D particles (f3 arrays hold n3 entries)
  Fluid3DArrays<HostVector> f3;
  std::vector<float> boundary_mass;    // one per boundary particle, in the boundary's order
  std::vector<Vec3> ghosts;            // the last ghost stage's ghosts
  LiveCounters counters{};             // counters.n3 == n3, counters.n_ghosts == ghosts.size()

  Fluid2D view2d() { return f2.view(n2); }
  Fluid3D view3d() { return f3.view(n3, n3); }
  // Sizes the fields of the masks (fields.h) to the counts and empties the others.
  void resize(int n2_, int n3_, unsigned fields_2d = kAllFields, unsigned fields_3d = kAllFields) {
    n2 = n2_;
    n3 = n3_;
    visit_fields_2d([&](FieldInfo fi, auto& a) {
      if (fields_2d & field_bit(fi.index)) a.resize(size_t(n2_));
      else a.clear();
    }, f2);
    visit_fields_3d([&](FieldInfo fi, auto& a) {
      if (fields_3d & field_bit(fi.index)) a.resize(size_t(n3_));
      else a.clear();
    }, f3);
  }
};

// The parts the public Snapshot holds (fill_snapshot).
constexpr StateParts kSnapshotParts{
    field_bit(Field2D::x) | field_bit(Field2D::u) | field_bit(Field2D::s) |
        field_bit(Field2D::h) | field_bit(Field2D::m) | field_bit(Field2D::id),
    field_bit(Field3D::x) | field_bit(Field3D::v) | field_bit(Field3D::id), false, true};

// The state a backend starts from: 2D particles at rest positions with ids 0.. and every other
// field zero, 3D particles as init_particle_3d makes them (ids 0..), no ghosts.
ParticleState initial_particle_state(const InitialState& s);

// What a solver's backend holds: the counts a state must have and the capacities it must fit.
struct StateLimits {
  long capacity_2d, n_boundary, capacity_3d, capacity_ghosts;
  bool fixed_2d = false;  // the 2D count cannot grow (no room for landings): it must be capacity_2d
};
// Refuses (swsph::Error "WHAT: ..." naming the mismatch) counts that do not fit the limits: the
// one check of write_state on both backends and of the state-file reader (before it allocates).
void check_counts_fit(const std::string& what, long n2, long n_boundary, long n3, long n_ghosts,
                      const StateLimits& lim);
// check_counts_fit on a whole state, plus its counters and array lengths.
void check_state_fits(const ParticleState& s, const StateLimits& lim);

// One public array (Solver::copy_array): the parts of the state it needs, and its values
// (components per point: 3 or 1) written interleaved into out. Throws swsph::Error naming the
// array when its points exceed `capacity`.
StateParts parts_of(ParticleArray a);
size_t particle_count(const ParticleState& s, ParticleArray a);
size_t particle_count(const Counters& c, ParticleArray a);
void copy_array_values(const ParticleState& s, ParticleArray a, float* out);
void copy_array_values(const ParticleState& s, ParticleArray a, int32_t* out);

// The public snapshot of a state (the fields of kSnapshotParts).
void fill_snapshot(const ParticleState& s, Snapshot& o);
// Public counters from the live ones.
Counters public_counters(const LiveCounters& k, long n_boundary);

}  // namespace swsph
