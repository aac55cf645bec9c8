// Helpers shared by the tests.
#pragma once
#include <cstdlib>
#include <string>

namespace swsph_test {
// The source tree (scenes/, docs/): $SWSPH_SOURCE_DIR when set (a copied tree, e.g. on a GPU
// machine), else the tree the tests were configured from.
inline std::string source_dir() {
  const char* env = std::getenv("SWSPH_SOURCE_DIR");
  return env && *env ? std::string(env) : std::string(SWSPH_SOURCE_DIR);
}
inline std::string scene_path(const std::string& name) { return source_dir() + "/scenes/" + name; }
}  // namespace swsph_test
