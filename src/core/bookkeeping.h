// The bookkeeping of the stages that change particle counts, written once for both backends:
// live counts and cumulative counters, the capacity rule of spawning and the ids it hands out,
// the count rule of deletion, the ghost cap. The CPU keeps one LiveCounters on the host, the GPU
// one in device memory; both change it only through these functions.
#pragma once
#include "hd.h"

namespace swsph {

struct LiveCounters {
  int n2;          // live 2D particles (more after dry landings, coupling.h)
  int n3;          // live 3D particles
  int n_ghosts;    // ghosts written by the last ghost stage
  int next_id;     // the id the next new particle gets (a spawned 3D or a split 2D particle)
  int peak_n3;     // the most live 3D particles at the end of a step since the start
  unsigned long long spawned;         // 3D particles created since the start
  unsigned long long refused_spawns;  // spawns refused because the 3D arrays were full
  unsigned long long deleted;         // 3D particles deleted back into the 2D layer (eq. 14)
  unsigned long long landed;          // 3D particles that became 2D particles (dry landing)
  unsigned long long refused_landings;  // landings refused because the 2D arrays were full
  unsigned long long splits;          // 2D particles split in two (splitting.h)
  unsigned long long refused_splits;  // splits refused because the 2D arrays were full
  unsigned long long ghosts_dropped;  // ghosts beyond the ghost capacity
  unsigned long long emitted;            // 3D particles sent by emitters
  unsigned long long refused_emissions;  // emitted particles refused because the 3D arrays were full
  double mass_added_2d;    // kg added to the 2D layer by sources
  double mass_removed_2d;  // kg removed from it by sinks (positive)
};

// Particle ids are unique across kinds and kept for a particle's lifetime: the n2 2D particles
// have ids 0 .. n2-1, the initial 3D particles n2 .. n2+n3-1, and each spawned 3D particle the
// next id after those, as does the second half of each split 2D particle (a deleted particle's id
// is not handed out again). A 3D particle that lands
// keeps its id as a 2D particle: it is the same water.
SWSPH_HD int initial_id_2d(int i) { return i; }
SWSPH_HD int initial_id_3d(int n2, int i) { return n2 + i; }
// The counters of a state that holds n2 2D and n3 3D particles with their initial ids and
// nothing else.
SWSPH_HD LiveCounters initial_counters(int n2, int n3) {
  LiveCounters k{};
  k.n2 = n2;
  k.n3 = n3;
  k.peak_n3 = n3;
  k.next_id = initial_id_3d(n2, n3);
  return k;
}

// The rule of every stage that appends particles (spawns, emitters, splits, landings): of
// `wanted` new ones after the `count` live ones, those that fit the arrays' `capacity`.
SWSPH_HD int accepted_in_room(int count, int wanted, int capacity) {
  const int room = capacity - count;
  return wanted < room ? wanted : room;
}

// ---- spawning (docs/paper.md §3) ----
// A step's candidates, ranked in 2D-particle order (slot = exclusive scan of the spawn flags),
// are appended at [n3, n3 + accepted): the first `accepted` of `wanted` fit the capacity, the
// rest of the step's spawns are refused and counted.
SWSPH_HD int spawns_accepted(const LiveCounters& k, int wanted, int capacity) {
  return accepted_in_room(k.n3, wanted, capacity);
}
SWSPH_HD bool spawn_slot_accepted(int slot, int accepted) { return slot < accepted; }
SWSPH_HD int spawn_index(const LiveCounters& k, int slot) { return k.n3 + slot; }
SWSPH_HD int spawn_id(const LiveCounters& k, int slot) { return k.next_id + slot; }
// After every accepted spawn is written (nothing may read n3 or next_id while they change).
SWSPH_HD void commit_spawns(LiveCounters& k, int wanted, int accepted) {
  k.n3 += accepted;
  k.next_id += accepted;
  k.spawned += (unsigned long long)accepted;
  k.refused_spawns += (unsigned long long)(wanted - accepted);
}

// ---- particle splitting (splitting.h) ----
// A step's split candidates, ranked in 2D-particle order (slot = exclusive scan of the split
// flags), append their second halves at [n2, n2 + accepted) with the next ids: the first
// `accepted` of `wanted` fit the 2D capacity, the rest are refused this step and counted.
SWSPH_HD int splits_accepted(const LiveCounters& k, int wanted, int capacity_2d) {
  return accepted_in_room(k.n2, wanted, capacity_2d);
}
SWSPH_HD int split_index(const LiveCounters& k, int slot) { return k.n2 + slot; }
SWSPH_HD int split_id(const LiveCounters& k, int slot) { return k.next_id + slot; }
// After every accepted split is written (nothing may read n2 or next_id while they change).
SWSPH_HD void commit_splits(LiveCounters& k, int wanted, int accepted) {
  k.n2 += accepted;
  k.next_id += accepted;
  k.splits += (unsigned long long)accepted;
  k.refused_splits += (unsigned long long)(wanted - accepted);
}

// ---- emitters (sources.h) ----
// `wanted` particles of a step's emitter layers: as with spawns, the spawns_accepted(k, wanted,
// capacity) that fit are written at spawn_index(k, slot) with spawn_id(k, slot), then committed.
SWSPH_HD void commit_emissions(LiveCounters& k, int wanted, int accepted) {
  k.n3 += accepted;
  k.next_id += accepted;
  k.emitted += (unsigned long long)accepted;
  k.refused_emissions += (unsigned long long)(wanted - accepted);
}
// A 2D particle's mass change from sources (dm > 0) or sinks (dm < 0), into the counters.
SWSPH_HD void count_source_mass(double& added, double& removed, float dm) {
  if (dm > 0.0f) added += double(dm);
  else removed -= double(dm);
}

// ---- deletion (docs/paper.md §4) and dry landing (docs/hybrid.md) ----
// Each live 3D particle k is kept, deleted (eq. 14) or wants to land. With the exclusive prefix
// counts before k of the kept ones (kept_before) and of those that want to land (land_before),
// the step's first `accepted` landings fit the 2D arrays and become 2D particles
// [n2, n2 + accepted) in 3D-index order; the refused ones stay 3D particles, in order with the
// kept ones, and are counted.
// n2: the 2D particles before the step's landings.
SWSPH_HD int landings_accepted(int n2, int wanted, int capacity_2d) {
  return accepted_in_room(n2, wanted, capacity_2d);
}
// The refused landings before k (land_before counts accepted and refused alike).
SWSPH_HD int refused_before(int land_before, int accepted) {
  return land_before > accepted ? land_before - accepted : 0;
}
// Where a 3D particle that stays (kept, or its landing refused) goes in the compaction.
SWSPH_HD int stay_slot(int kept_before, int land_before, int accepted) {
  return kept_before + refused_before(land_before, accepted);
}
// The deletions of a step whose compaction keeps `stay` of the n3 particles and lands `accepted`.
SWSPH_HD int deleted_count(const LiveCounters& k, int stay, int accepted) {
  return k.n3 - stay - accepted;
}
// After the compaction and every landed 2D particle are written.
SWSPH_HD void commit_deletion(LiveCounters& k, int stay, int land_wanted, int accepted) {
  k.deleted += (unsigned long long)deleted_count(k, stay, accepted);
  k.landed += (unsigned long long)accepted;
  k.refused_landings += (unsigned long long)(land_wanted - accepted);
  k.n2 += accepted;
  k.n3 = stay;
  if (stay > k.peak_n3) k.peak_n3 = stay;
}

// ---- ghosts (docs/paper.md §5, eq. 15) ----
// Offsets of the ghosts, by an exclusive scan of the per-particle counts in 2D-particle order;
// ghosts at offsets beyond the capacity are dropped and counted.
SWSPH_HD long ghosts_written(long total, long capacity) { return total < capacity ? total : capacity; }
SWSPH_HD void commit_ghosts(LiveCounters& k, long total, long capacity) {
  const long written = ghosts_written(total, capacity);
  k.n_ghosts = int(written);
  k.ghosts_dropped += (unsigned long long)(total - written);
}

}  // namespace swsph
