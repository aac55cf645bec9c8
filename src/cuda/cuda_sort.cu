// The cell keys' radix sort (cuda_sort.h): CUB's dispatch, with the short sorts' tile as a policy
// of our own.
#include <cub/device/device_radix_sort.cuh>

#include <cstdlib>

#include "cuda_sort.h"

namespace swsph {
namespace cuda {
namespace {

using KeyT = unsigned;
using ValueT = int;
using OffsetT = unsigned;  // what cub::DeviceRadixSort::SortPairs takes for an int count
using CubHub = cub::detail::radix::policy_hub<KeyT, ValueT, OffsetT>;
using CubSm90 = CubHub::OnesweepSmallKeyTunedPolicy<
    cub::detail::radix::sm90_small_key_tuning<sizeof(KeyT), sizeof(ValueT), sizeof(OffsetT)>>;
constexpr int kCubTileKeys = CubSm90::OnesweepPolicy::BLOCK_THREADS *
                             CubSm90::OnesweepPolicy::ITEMS_PER_THREAD;

// CUB's sm_90 policies with the onesweep tile replaced, on every architecture (onesweep needs
// sm_60 or later; the build's oldest is sm_75).
template <int Threads, int Items>
struct TileHub {
  struct Policy : cub::ChainedPolicy<600, Policy, Policy>, CubSm90 {
    using OnesweepPolicy = cub::AgentRadixSortOnesweepPolicy<
        Threads, Items, ValueT, 1, cub::RADIX_RANK_MATCH_EARLY_COUNTS_ANY,
        cub::BLOCK_SCAN_RAKING_MEMOIZE, cub::RADIX_SORT_STORE_DIRECT, CubSm90::ONESWEEP_RADIX_BITS>;
  };
  using MaxPolicy = Policy;
};
using ShortHub = TileHub<384, 8>;

template <class Hub>
cudaError_t sort_with(void* temp, size_t& bytes, const unsigned* keys_in, unsigned* keys_out,
                      const int* values_in, int* values_out, int n, int bits, cudaStream_t st) {
  // as cub::DeviceRadixSort::SortPairs: the inputs are only read (no overwrite)
  cub::DoubleBuffer<KeyT> k(const_cast<KeyT*>(keys_in), keys_out);
  cub::DoubleBuffer<ValueT> v(const_cast<ValueT*>(values_in), values_out);
  return cub::DispatchRadixSort<cub::SortOrder::Ascending, KeyT, ValueT, OffsetT,
                                cub::detail::identity_decomposer_t, Hub>::
      Dispatch(temp, bytes, k, v, OffsetT(n), 0, bits, false, st);
}

}  // namespace

SortTile sort_tile_for(long n, int sms) {
  if (const char* e = std::getenv("SWSPH_CUDA_SORT_TILE")) {
    const int k = std::atoi(e);
    if (k >= 0 && k < int(SortTile::kCount)) return SortTile(k);
  }
  return n < long(sms) * kCubTileKeys ? SortTile::kShort : SortTile::kCub;
}

cudaError_t sort_cell_keys(SortTile tile, void* temp, size_t& bytes, const unsigned* keys_in,
                           unsigned* keys_out, const int* values_in, int* values_out, int n,
                           int bits, cudaStream_t st) {
  if (tile == SortTile::kShort)
    return sort_with<ShortHub>(temp, bytes, keys_in, keys_out, values_in, values_out, n, bits,
                               st);
  return sort_with<CubHub>(temp, bytes, keys_in, keys_out, values_in, values_out, n, bits, st);
}

}  // namespace cuda
}  // namespace swsph
