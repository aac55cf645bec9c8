// Device discovery for the run-time backend switch, and the CUDA backend's factory (the table
// of src/backends.cpp).
#include <cuda_runtime.h>

#include <memory>
#include <string>

#include "cuda_backend.h"
#include "swsph/error.hpp"

namespace swsph {

// A device exists and a context can be created on it (a driver too old for this build, or a
// device in exclusive use elsewhere, is refused here with the runtime's reason).
bool cuda_device_usable(std::string* reason) {
  int count = 0;
  cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    if (reason) *reason = std::string("no usable CUDA device (") + cudaGetErrorString(e) + ")";
    cudaGetLastError();
    return false;
  }
  if (count == 0) {
    if (reason) *reason = "no CUDA device found";
    return false;
  }
  e = cudaFree(nullptr);  // creates the primary context
  if (e != cudaSuccess) {
    if (reason) *reason = std::string("CUDA device not usable (") + cudaGetErrorString(e) + ")";
    cudaGetLastError();
    return false;
  }
  if (reason) reason->clear();
  return true;
}

std::string cuda_backend_unavailable_reason() {
  std::string why;
  return cuda_device_usable(&why) ? std::string() : why;
}

std::unique_ptr<Backend> make_cuda_backend(const SolverOptions& options) {
  std::string why;
  if (!cuda_device_usable(&why)) throw Error("backend 'cuda' is not available: " + why);
  CudaOptions o;
  o.stream = static_cast<cudaStream_t>(options.cuda_stream);
  o.graph = options.cuda_graph;
  return std::make_unique<CudaBackend>(o);
}

}  // namespace swsph
