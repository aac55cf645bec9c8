// CPU coupling stages (docs/paper.md §3, §4, §5): spawning, deletion with momentum transfer, ghost particles.
// The per-particle formulas are the shared ones of src/core/coupling.h; this file only runs them
// over the host arrays: a parallel pass per particle, then a serial scan or gather that keeps the
// order deterministic (2D-particle order for spawns and ghosts, stable compaction for deletion).
// Loops that are cheap per particle run on one thread below a size (the `if` clauses): on a
// loaded machine every parallel region costs a barrier, which can cost more than the loop.
#include "../core/bookkeeping.h"
#include "../core/coupling.h"
#include "../core/splitting.h"
#include "cpu_backend.h"

namespace swsph {

namespace {
// Below this many particles of cheap per-particle work a loop runs serially.
constexpr int kSerialBelow = 1 << 15;

// Exclusive prefix sum of cnt into off; returns the total.
long exclusive_scan(const std::vector<int>& cnt, std::vector<int>& off, size_t n) {
  long sum = 0;
  for (size_t i = 0; i < n; ++i) {
    off[i] = int(sum);
    sum += cnt[i];
  }
  return sum;
}

template <class T>
void resize_once(std::vector<T>& v, size_t n) {
  if (v.size() != n) v.resize(n);
}
}  // namespace

// Eq. 6 to 13 for every 2D particle; accepted spawns are appended at [n3, capacity) in
// 2D-particle order. Beyond the capacity the remaining spawns of the step are refused and counted.
void CpuBackend::spawn_3d() {
  const Fluid2D f = fluid2d();
  const GridView2D g = grid2d_view();
  const int n = f.n;
  const size_t nn = size_t(n);
  resize_once(spawn_flag_, nn);
  resize_once(spawn_slot_, nn);
  resize_once(spawn_x_, nn);
  resize_once(spawn_v_, nn);
  // Most particles fail the rise test at once; only candidates search their neighbours.
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) {
    SpawnCandidate sc;
    const bool yes = spawn_candidate(c_, g, f, i, &sc);
    spawn_flag_[size_t(i)] = yes ? 1 : 0;
    if (yes) {
      spawn_x_[size_t(i)] = sc.x;
      spawn_v_[size_t(i)] = sc.v;
    }
  }
  const int wanted = int(exclusive_scan(spawn_flag_, spawn_slot_, nn));
  if (wanted == 0) return;
  const int accepted = spawns_accepted(counters_, wanted, cap3_);
  const Fluid3D d = fluid3d();
  const float m3 = c_.mass_3d;
  const bool conserve = conserves_mass(c_);
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) {
    if (!spawn_flag_[size_t(i)]) continue;
    const int slot = spawn_slot_[size_t(i)];
    if (!spawn_slot_accepted(slot, accepted)) continue;  // refused: the 3D arrays are full
    init_particle_3d(d, spawn_index(counters_, slot), spawn_x_[size_t(i)], spawn_v_[size_t(i)],
                     spawn_id(counters_, slot));
    if (conserve) f.m[i] -= m3;
  }
  commit_spawns(counters_, wanted, accepted);
}

// Particle splitting (splitting.h): the candidates of this step's particles, ranked in 2D order,
// append their second halves while the 2D arrays have room; the rest are refused and counted.
void CpuBackend::split_2d() {
  const Fluid2D f = fluid2d();
  const GridView2D g = grid2d_view(), gb = boundary_grid_view();
  const Boundary2D b = boundary2d();
  const int n = f.n;
  const size_t nn = size_t(n);
  resize_once(spawn_flag_, nn);
  resize_once(spawn_slot_, nn);
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) spawn_flag_[size_t(i)] = split_candidate_2d(c_, f, g, gb, b, i) ? 1 : 0;
  const int wanted = int(exclusive_scan(spawn_flag_, spawn_slot_, nn));
  if (wanted == 0) return;
  const int accepted = splits_accepted(counters_, wanted, cap2_);
  const Fluid2D all = f2_.view(cap2_);
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) {
    const int slot = spawn_slot_[size_t(i)];
    if (!spawn_flag_[size_t(i)] || !spawn_slot_accepted(slot, accepted)) continue;
    ::swsph::split_2d(all, i, split_index(counters_, slot), split_direction_2d(f, g, gb, b, i),
             split_id(counters_, slot));
  }
  commit_splits(counters_, wanted, accepted);
}

// docs/paper.md §4: a 3D particle below the surface of every 2D neighbour within l2D is removed; its
// momentum (eq. 14) and, in the conserving mode, its mass go to those neighbours, summed in fixed
// point (coupling.h: DeletionGain), which any order of the deletions sums to the same bits.
// Dry landing (docs/hybrid.md): a 3D particle at rest on dry ground becomes a 2D particle,
// appended after the step's 2D particles in 3D-index order while the 2D arrays have room.
void CpuBackend::delete_and_couple() {
  const int n3 = counters_.n3;
  if (n3 == 0) return;
  const GridView2D g = grid2d_view();
  const Fluid2D f = fluid2d();
  const Fluid3D p = fluid3d();
  const Vec3* s = f.s;
  long changed = 0;
#pragma omp parallel for schedule(static) reduction(+ : changed) if (n3 > kSerialBelow / 8)
  for (int k = 0; k < n3; ++k) {
    const int nn = deletion_neighbours(c_, g, s, p.x[k], p.v[k]);
    delete_flag_[size_t(k)] = nn;
    changed += nn != 0 ? 1 : 0;
  }
  if (changed == 0) return;

  const size_t n2 = size_t(n2_);
  gain_.assign(n2, DeletionGain{0, 0, 0});
  int land_wanted = 0;
  for (int k = 0; k < n3; ++k) {
    const int nn = delete_flag_[size_t(k)];
    land_wanted += nn == kLands ? 1 : 0;
    if (nn <= 0) continue;
    for_each_deletion_gain(c_, g, s, p.x[k], p.v[k], nn, [&](int j, const DeletionGain& d) {
      DeletionGain& a = gain_[size_t(j)];
      a.px += d.px;
      a.pz += d.pz;
      a.m += d.m;
    });
  }
  const int n2i = int(n2);
  for (int j = 0; j < n2i; ++j) absorb_gain(c_, f.m[j], f.u[j], gain_[size_t(j)]);

  // The landings that fit become 2D particles; then a stable compaction of the 3D state keeps the
  // particles that stay (kept, or their landing refused).
  const int accepted = landings_accepted(counters_.n2, land_wanted, cap2_);
  const Fluid2D all2 = f2_.view(cap2_);
  int kept_before = 0, land_before = 0, stay = 0;
  for (int k = 0; k < n3; ++k) {
    const int nn = delete_flag_[size_t(k)];
    const bool lands = nn == kLands;
    if (lands && land_before < accepted)
      land_2d(c_, all2, counters_.n2 + land_before, p.x[k], p.v[k], p.id[k]);
    if (nn == 0 || (lands && land_before >= accepted)) {
      const int w = stay_slot(kept_before, land_before, accepted);
      if (w != k) copy_state_3d(p, w, p, k);
      stay = w + 1;
    }
    kept_before += nn == 0 ? 1 : 0;
    land_before += lands ? 1 : 0;
  }
  commit_deletion(counters_, stay, land_wanted, accepted);
}

// Eq. 15: per-particle ghost counts, a scan in 2D-particle order, then the positions, written up
// to max_ghosts; ghosts beyond it are dropped and counted.
void CpuBackend::ghosts() {
  const Fluid2D f = fluid2d();
  const int n = f.n;
  const size_t nn = size_t(n);
  resize_once(ghost_count_, nn);
  resize_once(ghost_offset_, nn);
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) ghost_count_[size_t(i)] = ghost_count(c_, f.s[i], f.s_prev[i]);
  const long total = exclusive_scan(ghost_count_, ghost_offset_, nn);
  const long cap = long(ghosts_.size());
  const long written = ghosts_written(total, cap);
  if (written > 0) {
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
    for (int i = 0; i < n; ++i) {
      const int cnt = ghost_count_[size_t(i)];
      const long off = ghost_offset_[size_t(i)];
      for (int m = 0; m < cnt && off + m < written; ++m)
        ghosts_[size_t(off + m)] = ghost_position(c_, f.s[i], f.s_prev[i], m + 1);
    }
  }
  commit_ghosts(counters_, total, cap);
}

}  // namespace swsph
