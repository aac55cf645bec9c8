// The spawn candidates of the 2D particles (coupling.h: spawn_wanted, then spawn_from over the
// neighbours' heights), by groups or by one thread a particle: what k_spawn_candidates runs, and
// what the group force passes run after their sums where no stage changes the accelerations in
// between (docs/cuda.md, "The spawn candidates in the force pass"). Device code only.
#pragma once
#include <cuda_runtime.h>

#include "../core/coupling.h"
#include "cuda_backend.h"
#include "cuda_group.cuh"

namespace swsph {
namespace cuda {

// The neighbours' height range of a group of G threads (1: one thread): the walk split over the
// group, the lanes' ranges merged by shuffles (exact in any order: HeightRange).
template <int G>
__device__ __forceinline__ HeightRange group_heights(const GroupIndex& t, const GridView2D& g,
                                                     const Vec3* s, Vec2 p, float R) {
  HeightRange r = no_heights();
  group_for_each_neighbor<G>(t, g, s, p, R, [&](int j, Vec2) { add_height(r, s[j].y); });
#pragma unroll
  for (int off = G / 2; off > 0; off /= 2) {
    const HeightRange o{__shfl_xor_sync(t.mask, r.min_y, off),
                        __shfl_xor_sync(t.mask, r.max_y, off),
                        __shfl_xor_sync(t.mask, r.count, off)};
    r = merge_heights(r, o);
  }
  return r;
}

// Particle i's candidate (every lane of its group calls it; i < step_count(f): slots past this
// step's 2D count, where it can grow, take part in the spawn scan as zeros, spawn_slot_zero).
// spawn_wanted is the same on every lane, so the group walks together; lane 0 writes. spawn_from
// reads f.a[i]: the caller's lane 0 wrote it, or an earlier kernel did.
template <int G>
__device__ __forceinline__ void find_spawn_candidate(const GroupIndex& t, const SimConst& c,
                                                     const GridView2D& g, const Fluid2D& f, int i,
                                                     const SpawnCandidates& out) {
  const bool yes = spawn_wanted(c, f, i);
  if (yes) {
    const Vec3 si = f.s[i];
    const HeightRange r = group_heights<G>(t, g, f.s, Vec2{si.x, si.z}, c.support_2d);
    if (t.lane == 0) {
      const SpawnCandidate sc = spawn_from(c, f, i, r);
      out.x[i] = sc.x;
      out.v[i] = sc.v;
    }
  }
  if (t.lane == 0) out.flag[i] = yes ? 1 : 0;
}
__device__ __forceinline__ void spawn_slot_zero(const GroupIndex& t, const Fluid2D& f, int i,
                                                const SpawnCandidates& out) {
  if (t.lane == 0 && i < f.n) out.flag[i] = 0;
}

}  // namespace cuda
}  // namespace swsph
