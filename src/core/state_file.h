// Saved simulation states (Solver::save / Solver::restore): a versioned binary file of the whole
// ParticleState (state.h) with the solver's clock and a fingerprint of the scene it belongs to.
// docs/state-file.md gives the layout.
#pragma once
#include <cstdint>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "state.h"
#include "swsph/scene.hpp"
#include "swsph/solver.hpp"

namespace swsph {

// 5: the splitting counters and the 2D field split_level; 4: the dry-landing counters; 3: sources, emitters and their counters; 2: the run-time
// parameters; 1 to 4 are read too
constexpr uint32_t kStateFileVersion = 5;

struct StateFileHeader {
  uint64_t scene_fingerprint = 0;  // scene_fingerprint() of the scene that produced the state
  double time = 0.0;               // simulated seconds
  int64_t steps = 0;               // steps taken
  std::string backend;             // the backend that wrote it (informational: any backend reads it)
  // The run-time parameters' values when saved (run_time_params(), as get_param gives them): a
  // solver that restores the state continues with them. Empty in a version 1 file.
  std::vector<std::pair<std::string, double>> run_time_params;
  // The sources, sinks and emitters, with how far each emitter's column had advanced since its
  // last layer. Empty in files before version 3.
  std::vector<Source2D> sources_2d;
  std::vector<Emitter3D> emitters;
  std::vector<float> emitter_advanced;
  std::vector<Body> bodies;  // likewise
};

// A hash of what a state depends on: every parameter's value, the domain, the water regions,
// bodies, obstacles and terrain description. Two scenes with the same fingerprint build the same
// initial particles.
uint64_t scene_fingerprint(const Scene& s);

// Writes the header and every field of the state (by the field table's names and sizes).
void write_state_file(std::ostream& out, const StateFileHeader& h, const ParticleState& s);
// Reads a file written by write_state_file. Refuses, naming why, a file that is not a state file,
// of another format version, truncated, of another scene than `fingerprint`, with counts that do
// not fit `limits` (checked before any array is allocated, so a corrupt count cannot ask for more
// memory than the solver's own state), or whose fields are not this build's (name, element
// size). `what` names the file in messages.
ParticleState read_state_file(std::istream& in, uint64_t fingerprint, const StateLimits& limits,
                              StateFileHeader* h, const std::string& what);

}  // namespace swsph
