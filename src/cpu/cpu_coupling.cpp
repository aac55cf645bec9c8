// CPU coupling stages (SPEC 3, 4, 5): spawning, deletion with momentum transfer, ghost particles.
// The per-particle formulas are the shared ones of src/core/coupling.h; this file only runs them
// over the host arrays: a parallel pass per particle, then a serial scan or gather that keeps the
// order deterministic (2D-particle order for spawns and ghosts, stable compaction for deletion).
// Loops that are cheap per particle run on one thread below a size (the `if` clauses): on a
// loaded machine every parallel region costs a barrier, which can cost more than the loop.
#include "../core/coupling.h"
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
  const long wanted = exclusive_scan(spawn_flag_, spawn_slot_, nn);
  if (wanted == 0) return;
  const long room = long(x3_.size()) - long(n3_);
  const long accepted = wanted < room ? wanted : room;
  const int base = n3_, id0 = next_id3_;
  const float m3 = c_.mass_3d;
  const bool conserve = c_.conserve_mass != 0;
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) {
    if (!spawn_flag_[size_t(i)]) continue;
    const int slot = spawn_slot_[size_t(i)];
    if (slot >= accepted) continue;  // refused: the 3D arrays are full
    const size_t k = size_t(base + slot);
    x3_[k] = spawn_x_[size_t(i)];
    p3_[k] = spawn_x_[size_t(i)];
    v3_[k] = spawn_v_[size_t(i)];
    dp3_[k] = Vec3{0, 0, 0};
    omega3_[k] = Vec3{0, 0, 0};
    lambda3_[k] = 0.0f;
    rho3_[k] = 0.0f;
    id3_[k] = id0 + slot;
    if (conserve) m2_[size_t(i)] -= m3;
  }
  n3_ += int(accepted);
  next_id3_ += int(accepted);
  counters_.spawned += accepted;
  counters_.refused_spawns += wanted - accepted;
}

// SPEC 4: a 3D particle below the surface of every 2D neighbour within l2D is removed; its
// momentum (eq. 14) and, in the conserving mode, its mass go to those neighbours. The gather is
// serial over the deleted particles in array order, so the result does not depend on threads.
void CpuBackend::delete_and_couple() {
  const int n3 = n3_;
  if (n3 == 0) return;
  const GridView2D g = grid2d_view();
  const Vec3* s = s2_.data();
  resize_once(delete_flag_, x3_.size());
  long deleted = 0;
#pragma omp parallel for schedule(static) reduction(+ : deleted) if (n3 > kSerialBelow / 8)
  for (int k = 0; k < n3; ++k) {
    const int nn = deletion_neighbours(c_, g, s, x3_[size_t(k)]);
    delete_flag_[size_t(k)] = nn;
    deleted += nn > 0 ? 1 : 0;
  }
  if (deleted == 0) return;

  const size_t n2 = x2_.size();
  gain_p_.assign(n2, Vec2{0, 0});
  gain_m_.assign(n2, 0.0f);
  for (int k = 0; k < n3; ++k) {
    const int nn = delete_flag_[size_t(k)];
    if (nn == 0) continue;
    for_each_deletion_share(c_, g, s, x3_[size_t(k)], v3_[size_t(k)], nn,
                            [&](int j, Vec2 dp, float dm) {
                              gain_p_[size_t(j)] += dp;
                              gain_m_[size_t(j)] += dm;
                            });
  }
  const int n2i = int(n2);
  for (int j = 0; j < n2i; ++j) {
    const Vec2 P = gain_p_[size_t(j)];
    const float M = gain_m_[size_t(j)];
    if (P.x != 0.0f || P.z != 0.0f || M != 0.0f) absorb_deletion(m2_[size_t(j)], u2_[size_t(j)], P, M);
  }

  // Stable compaction of every 3D array.
  int w = 0;
  for (int k = 0; k < n3; ++k) {
    if (delete_flag_[size_t(k)]) continue;
    if (w != k) {
      const size_t a = size_t(w), b = size_t(k);
      x3_[a] = x3_[b]; v3_[a] = v3_[b]; p3_[a] = p3_[b]; dp3_[a] = dp3_[b];
      omega3_[a] = omega3_[b]; lambda3_[a] = lambda3_[b]; rho3_[a] = rho3_[b]; id3_[a] = id3_[b];
    }
    ++w;
  }
  n3_ = w;
  counters_.deleted += deleted;
}

// Eq. 15: per-particle ghost counts, a scan in 2D-particle order, then the positions, written up
// to max_ghosts; ghosts beyond it are dropped and counted.
void CpuBackend::ghosts() {
  const int n = int(x2_.size());
  const size_t nn = size_t(n);
  resize_once(ghost_count_, nn);
  resize_once(ghost_offset_, nn);
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
  for (int i = 0; i < n; ++i) ghost_count_[size_t(i)] = ghost_count(c_, s2_[size_t(i)], sprev2_[size_t(i)]);
  const long total = exclusive_scan(ghost_count_, ghost_offset_, nn);
  const long cap = long(ghosts_.size());
  const long written = total < cap ? total : cap;
  if (written > 0) {
#pragma omp parallel for schedule(static) if (n > kSerialBelow)
    for (int i = 0; i < n; ++i) {
      const int cnt = ghost_count_[size_t(i)];
      const long off = ghost_offset_[size_t(i)];
      for (int m = 0; m < cnt && off + m < written; ++m)
        ghosts_[size_t(off + m)] = ghost_position(c_, s2_[size_t(i)], sprev2_[size_t(i)], m + 1);
    }
  }
  n_ghosts_ = int(written);
  counters_.ghosts_dropped += total - written;
}

}  // namespace swsph
