// How a particle's neighbour sums are added up, identically on both backends.
//
// The CUDA backend gives each particle a group of kSumLanes threads. To keep the two backends'
// results equal to the last bit (the parity tests compare them from identical inputs, and a
// step is chaotic enough that rounding differences grow into different splashes), the order of
// the additions is part of the method, not of the backend:
//   - a particle's neighbours form a sequence, in the order its visitor gives them (the grid
//     walk's cells in z, (y,) x order and ascending index within a cell, or the neighbour list);
//   - the neighbour of rank k goes to lane k mod kSumLanes, and each lane adds its terms in order;
//   - the lanes are combined by a butterfly: for off = kSumLanes/2, ..., 1: s_l += s_(l xor off),
//     after which every lane holds the same total (IEEE addition is commutative).
// The shared functions collect their sums through an accumulator made by a summing policy:
//   acc.at(k) is the partial sum that the term of rank k goes to, acc.total() the combined sum.
// They count ranks as their visitor calls back (every call is the next rank, including a
// neighbour whose term turns out to be zero), so a visitor calls back once per neighbour, in
// the walk's order; a GPU thread's visitor calls back only for its own lane's ranks, and its
// accumulator ignores k.
// SerialSum (one partial, the plain sequential sum) serves the unit tests of the formulas;
// LaneSum<G> is the CPU backend's, GroupSum<G> (src/cuda/cuda_group.cuh) the GPU's, where each
// thread's visitor hands it only the ranks of its own lane.
#pragma once
#include <cstring>
#include <type_traits>

#include "hd.h"

namespace swsph {

constexpr int kSumLanes = 8;

// a += b, field by field, for a float or a struct of floats
template <class T>
SWSPH_HD void add_floats(T& a, const T& b) {
  static_assert(sizeof(T) % sizeof(float) == 0 && std::is_trivially_copyable<T>::value,
                "a struct of floats");
  constexpr int n = int(sizeof(T) / sizeof(float));
  float x[n], y[n];
  std::memcpy(x, &a, sizeof(T));
  std::memcpy(y, &b, sizeof(T));
  for (int k = 0; k < n; ++k) x[k] += y[k];
  std::memcpy(&a, x, sizeof(T));
}

template <class T>
struct SerialAccumulator {
  T v;
  SWSPH_HD T& at(int) { return v; }
  SWSPH_HD T total() const { return v; }
};
struct SerialSum {
  template <class T>
  SWSPH_HD SerialAccumulator<T> start(const T& zero) const {
    return {zero};
  }
};

template <class T, int G>
struct LaneAccumulator {
  T part[G];
  SWSPH_HD T& at(int k) { return part[k & (G - 1)]; }
  // The butterfly's result on lane 0: after the stage of offset `off`, s_l (l < off) holds
  // s_l + s_(l + off) = s_l + s_(l xor off), and only those lanes feed lane 0 later.
  SWSPH_HD T total() const {
    T s[G];
    for (int l = 0; l < G; ++l) s[l] = part[l];
    for (int off = G / 2; off > 0; off /= 2)
      for (int l = 0; l < off; ++l) add_floats(s[l], s[l + off]);
    return s[0];
  }
};
template <int G>
struct LaneSum {
  static_assert(G >= 1 && G <= 32 && (G & (G - 1)) == 0, "G: a power of two up to 32");
  template <class T>
  SWSPH_HD LaneAccumulator<T, G> start(const T& zero) const {
    LaneAccumulator<T, G> a;
    for (int l = 0; l < G; ++l) a.part[l] = zero;
    return a;
  }
};

// The CPU backend's policy: the GPU's lane partition, summed on one thread.
using BackendSum = LaneSum<kSumLanes>;

}  // namespace swsph
