// The backends of this build, for the run-time switch (Solver's "cpu", "cuda", "auto"). Each
// backend provides its factory; the core (src/core) sees only this table.
#include <memory>
#include <string>
#include <vector>

#include "core/backend.h"

namespace swsph {

// src/cpu/cpu_backend.cpp
std::unique_ptr<Backend> make_cpu_backend(const SolverOptions& options);
std::string cpu_unavailable_reason(const SolverOptions& options);
#ifdef SWSPH_WITH_CUDA
// src/cuda/cuda_device.cu
std::unique_ptr<Backend> make_cuda_backend(const SolverOptions& options);
std::string cuda_backend_unavailable_reason(const SolverOptions& options);
#endif

const std::vector<BackendFactory>& backend_factories() {
  static const std::vector<BackendFactory> table = {
#ifdef SWSPH_WITH_CUDA
      {"cuda", cuda_backend_unavailable_reason, make_cuda_backend},
#endif
      {"cpu", cpu_unavailable_reason, make_cpu_backend},
  };
  return table;
}

}  // namespace swsph
