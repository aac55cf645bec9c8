// The stable radix sort of cell keys (the 2D and 3D grids and the water queries): CUB's onesweep
// passes with a tile sized to the sort's length (docs/cuda.md, "Onesweep tiles for short sorts").
#pragma once
#include <cuda_runtime.h>

#include <cstddef>

namespace swsph {
namespace cuda {

// The onesweep tiles (threads x keys a thread). CUB's sm_90 tuning for 32-bit keys with 32-bit
// values, 384 x 23 = 8,832 keys a block, is made for sorts of millions: it gives paper scene 5's
// 24,600 2D keys three blocks, each pass running on three of an H100's 132 SMs. kShort, 384 x 8
// = 3,072 keys a block, gives them eight.
enum class SortTile { kCub, kShort, kCount };

// The tile of a sort of n keys on a device of `sms` multiprocessors: kShort while CUB's own tile
// would give fewer blocks than the device has multiprocessors, else CUB's. SWSPH_CUDA_SORT_TILE
// = 0 or 1 forces one (for measurements).
SortTile sort_tile_for(long n, int sms);

// Keys and values [0, n) of keys_in/values_in sorted by the keys' low `bits` bits into
// keys_out/values_out, stably (equal keys keep their order). temp = nullptr: bytes gets the
// temporary storage the sort needs, as CUB's calls do.
cudaError_t sort_cell_keys(SortTile tile, void* temp, size_t& bytes, const unsigned* keys_in,
                           unsigned* keys_out, const int* values_in, int* values_out, int n,
                           int bits, cudaStream_t stream);

}  // namespace cuda
}  // namespace swsph
