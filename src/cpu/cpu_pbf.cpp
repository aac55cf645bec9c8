// PLACEHOLDER until the PBF stages land: correct only while no 3D particle exists.
#include "cpu_backend.h"
#include "swsph/error.hpp"

namespace swsph {
static void need_no_3d(int n) {
  if (n > 0) throw Error("PBF stages are not implemented yet");
}
void CpuBackend::pbf_predict() { need_no_3d(n3_); }
void CpuBackend::build_grid_3d() { need_no_3d(n3_); }
void CpuBackend::pbf_iterate() { need_no_3d(n3_); }
void CpuBackend::pbf_finalize() { need_no_3d(n3_); }
}  // namespace swsph
