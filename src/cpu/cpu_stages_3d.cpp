// PLACEHOLDER until the PBF and coupling stages land: correct only while no 3D particle exists.
#include "cpu_backend.h"
#include "swsph/error.hpp"

namespace swsph {
static void need_no_3d(int n) {
  if (n > 0) throw Error("3D stages are not implemented yet");
}
void CpuBackend::spawn_3d() {}
void CpuBackend::delete_and_couple() { need_no_3d(n3_); }
void CpuBackend::pbf_predict() { need_no_3d(n3_); }
void CpuBackend::build_grid_3d() { need_no_3d(n3_); }
void CpuBackend::pbf_iterate() { need_no_3d(n3_); }
void CpuBackend::pbf_finalize() { need_no_3d(n3_); }
void CpuBackend::ghosts() { n_ghosts_ = 0; }
}  // namespace swsph
