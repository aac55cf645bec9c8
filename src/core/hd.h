// Host/device qualifiers shared by every per-particle function of both backends.
#pragma once

#if defined(__CUDACC__)
#define SWSPH_HD __host__ __device__ __forceinline__
#else
#define SWSPH_HD inline
#endif
