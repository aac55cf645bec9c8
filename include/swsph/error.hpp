#pragma once
#include "swsph/export.h"
#include <stdexcept>
#include <string>

namespace swsph {
// Every failure the library reports: bad scene, bad parameter, unavailable backend, CUDA error,
// capacity problems. The message names the key, file or call at fault.
class SWSPH_API Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};
}  // namespace swsph
