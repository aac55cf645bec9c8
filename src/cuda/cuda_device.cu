// Device discovery for the run-time backend switch, and the CUDA backend's factory.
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

std::unique_ptr<Backend> make_cuda_backend(void* stream, bool graph) {
  std::string why;
  if (!cuda_device_usable(&why)) throw Error("backend 'cuda' is not available: " + why);
  CudaOptions o;
  o.stream = static_cast<cudaStream_t>(stream);
  o.graph = graph;
  return std::make_unique<CudaBackend>(o);
}

std::unique_ptr<Backend> make_cuda_backend() { return make_cuda_backend(nullptr, true); }

bool cuda_device_arrays(const Backend& b, DeviceArrays* out) {
  const auto* cb = dynamic_cast<const CudaBackend*>(&b);
  if (!cb) return false;
  const Fluid2D f = cb->fluid2d_device();
  const Fluid3D g = cb->fluid3d_device();
  out->cuda_stream = cb->stream();
  out->n2 = f.n;
  out->x2 = reinterpret_cast<const float*>(f.x);
  out->u2 = reinterpret_cast<const float*>(f.u);
  out->surface2 = reinterpret_cast<const float*>(f.s);
  out->depth2 = f.h;
  out->mass2 = f.m;
  out->id2 = f.id;
  out->capacity3 = cb->capacity_3d();
  out->n3 = &cb->device_counters()->n3;
  out->x3 = reinterpret_cast<const float*>(g.x);
  out->v3 = reinterpret_cast<const float*>(g.v);
  out->id3 = g.id;
  out->capacity_ghosts = cb->capacity_ghosts();
  out->n_ghosts = &cb->device_counters()->n_ghosts;
  out->ghosts = reinterpret_cast<const float*>(cb->ghosts_device());
  return true;
}

}  // namespace swsph
