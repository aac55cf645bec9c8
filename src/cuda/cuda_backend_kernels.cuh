// Launch helpers shared by the CUDA backend's translation units (device code only here).
#pragma once
#include <cuda_runtime.h>

#include "../core/grid.h"

namespace swsph {
namespace cuda {

constexpr int kBlock = 256;
inline unsigned blocks_for(long n) { return unsigned(n > 0 ? (n + kBlock - 1) / kBlock : 1); }

// Bits a radix sort needs for keys 0..max_key.
inline int bits_for(unsigned max_key) {
  int b = 1;
  while (b < 32 && (max_key >> b) != 0u) ++b;
  return b;
}

// After a stable sort of cell keys: the cell ranges, from the boundaries between equal keys
// (cell_start/cell_end were cleared to 0 before the sort, so empty cells stay [0, 0)).
__device__ __forceinline__ void mark_cell_range(const unsigned* keys, int k, int n, int* cs,
                                                int* ce) {
  const unsigned key = keys[k];
  if (k == 0 || keys[k - 1] != key) cs[key] = k;
  if (k == n - 1 || keys[k + 1] != key) ce[key] = k + 1;
}

}  // namespace cuda
}  // namespace swsph
