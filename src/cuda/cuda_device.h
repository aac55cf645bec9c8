// Device discovery, written once for the backend and the mesher.
#pragma once
#include <string>

namespace swsph {
// Whether CUDA device `device` (-1: the calling thread's current one) can run this build's
// kernels: it exists, a context can be made on it (a driver too old for this build, or a device
// in exclusive use elsewhere, is refused with the runtime's reason), its compute capability is
// 7.5 or newer and this build holds kernels for it. Otherwise false, with the reason. Leaves the
// calling thread's current device as it was.
bool cuda_device_usable(int device, std::string* reason);
}  // namespace swsph
