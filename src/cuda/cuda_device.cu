// Device discovery for the run-time backend switch.
#include <cuda_runtime.h>

#include <memory>
#include <string>

#include "../core/backend.h"
#include "swsph/error.hpp"

namespace swsph {

bool cuda_device_usable(std::string* reason) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    if (reason) *reason = std::string("no usable CUDA device (") + cudaGetErrorString(e) + ")";
    cudaGetLastError();
    return false;
  }
  if (count == 0) {
    if (reason) *reason = "no CUDA device found";
    return false;
  }
  if (reason) *reason = "the CUDA backend's stages are not implemented yet";
  return false;
}

std::unique_ptr<Backend> make_cuda_backend() {
  throw Error("backend 'cuda' is not available: the CUDA backend's stages are not implemented yet");
}

}  // namespace swsph
