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

struct ParticleState {
  int n2 = 0;                          // 2D particles (f2 arrays hold n2 entries)
  Fluid2DArrays<HostVector> f2;
  int n3 = 0;                          // live 3D particles (f3 arrays hold n3 entries)
  Fluid3DArrays<HostVector> f3;
  std::vector<float> boundary_mass;    // one per boundary particle, in the boundary's order
  std::vector<Vec3> ghosts;            // the last ghost stage's ghosts
  LiveCounters counters{};             // counters.n3 == n3, counters.n_ghosts == ghosts.size()

  Fluid2D view2d() { return f2.view(n2); }
  Fluid3D view3d() { return f3.view(n3, n3); }
  void resize(int n2_, int n3_) {
    n2 = n2_;
    n3 = n3_;
    f2.resize(size_t(n2_));
    f3.resize(size_t(n3_));
  }
};

// Which parts read_state copies: masks of fields (fields.h), the boundary masses, the ghosts.
struct StateParts {
  unsigned fields_2d = kAllFields;
  unsigned fields_3d = kAllFields;
  bool boundary = true;
  bool ghosts = true;
};

// The parts the public Snapshot holds (fill_snapshot).
constexpr StateParts kSnapshotParts{
    field_bit(Field2D::x) | field_bit(Field2D::u) | field_bit(Field2D::s) |
        field_bit(Field2D::h) | field_bit(Field2D::m) | field_bit(Field2D::id),
    field_bit(Field3D::x) | field_bit(Field3D::v) | field_bit(Field3D::id), false, true};

// The state a backend starts from: 2D particles at rest positions with ids 0.. and every other
// field zero, 3D particles as init_particle_3d makes them (ids 0..), no ghosts.
ParticleState initial_particle_state(const InitialState& s);

// Refuses, naming the mismatch, a state that a backend with these counts and capacities cannot
// take (write_state of both backends).
void check_state_fits(const ParticleState& s, long n2, long n_boundary, long capacity_3d,
                      long capacity_ghosts);

// The public snapshot of a state (the fields of kSnapshotParts).
void fill_snapshot(const ParticleState& s, Snapshot& o);
// Public counters from the live ones.
Counters public_counters(const LiveCounters& k, long n2, long n_boundary);

}  // namespace swsph
