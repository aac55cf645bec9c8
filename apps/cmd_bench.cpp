// PLACEHOLDER: swsph bench lands with the hybrid stages.
#include <stdexcept>

#include "cli.h"

namespace swsph_cli {
int cmd_bench(const Args&) { throw std::runtime_error("bench: not built yet"); }
}  // namespace swsph_cli
