// Device discovery for the run-time backend switch, and the CUDA backend's factory (the table
// of src/backends.cpp).
#include <cuda_runtime.h>

#include <memory>
#include <string>

#include "cuda_backend.h"
#include "cuda_device.h"
#include "swsph/error.hpp"

namespace swsph {

namespace {
__global__ void probe_kernel() {}  // its image exists exactly where the build has the device's code

const char* kBuiltArchitectures = SWSPH_CUDA_ARCHITECTURES;  // CMAKE_CUDA_ARCHITECTURES

std::string runtime_reason(const char* what, cudaError_t e) {
  cudaGetLastError();  // clear the sticky-free error state for the next call
  return std::string(what) + " (" + cudaGetErrorString(e) + ")";
}
}  // namespace

bool cuda_device_usable(int device, std::string* reason) {
  std::string why;
  int count = 0, previous = 0;
  cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    why = runtime_reason("no usable CUDA device", e);
  } else if (count == 0) {
    why = "no CUDA device found";
  } else if (device >= count) {
    why = "CUDA device " + std::to_string(device) + " does not exist (" + std::to_string(count) +
          (count == 1 ? " device: 0)" : " devices: 0 to " + std::to_string(count - 1) + ")");
  } else if ((e = cudaGetDevice(&previous)) != cudaSuccess) {
    why = runtime_reason("CUDA device not usable", e);
  } else {
    const int d = device < 0 ? previous : device;
    cudaDeviceProp p{};
    e = cudaGetDeviceProperties(&p, d);
    const std::string cc = std::to_string(p.major) + "." + std::to_string(p.minor);
    const std::string named = "CUDA device " + std::to_string(d) + " (" + p.name +
                              ", compute capability " + cc + ")";
    if (e != cudaSuccess) {
      why = runtime_reason("CUDA device not usable", e);
    } else if (p.major * 10 + p.minor < 75) {
      why = named + " is older than swsph supports (7.5, Turing, or newer)";
    } else if ((e = cudaSetDevice(d)) != cudaSuccess || (e = cudaFree(nullptr)) != cudaSuccess) {
      why = runtime_reason((named + " not usable").c_str(), e);  // cudaFree(0) makes the context
    } else {
      cudaFuncAttributes a{};
      e = cudaFuncGetAttributes(&a, probe_kernel);
      if (e != cudaSuccess)
        why = runtime_reason((named + ": this build has no code for it (built for " +
                              kBuiltArchitectures + "; rebuild with -DCMAKE_CUDA_ARCHITECTURES=" +
                              std::to_string(p.major) + std::to_string(p.minor) + ")")
                                 .c_str(),
                             e);
    }
    cudaSetDevice(previous);
  }
  if (reason) *reason = why;
  return why.empty();
}

std::string cuda_backend_unavailable_reason(const SolverOptions& options) {
  std::string why;
  return cuda_device_usable(options.cuda_device, &why) ? std::string() : why;
}

std::unique_ptr<Backend> make_cuda_backend(const SolverOptions& options) {
  std::string why;
  if (!cuda_device_usable(options.cuda_device, &why))
    throw Error("backend 'cuda' is not available: " + why);
  CudaOptions o;
  o.device = options.cuda_device;
  o.stream = static_cast<cudaStream_t>(options.cuda_stream);
  o.graph = options.cuda_graph;
  return std::make_unique<CudaBackend>(o);
}

}  // namespace swsph
