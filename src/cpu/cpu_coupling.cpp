// PLACEHOLDER until the coupling stages land: spawns nothing, deletes nothing, no ghosts.
#include "cpu_backend.h"

namespace swsph {
void CpuBackend::spawn_3d() {}
void CpuBackend::delete_and_couple() {}
void CpuBackend::ghosts() { n_ghosts_ = 0; }
}  // namespace swsph
