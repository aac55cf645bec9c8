// The solver: built from a scene and a backend choice ("cpu", "cuda" or "auto"), it advances the
// hybrid 2D shallow-water + 3D PBF simulation one step at a time.
#pragma once
#include "swsph/export.h"
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "swsph/scene.hpp"

namespace swsph {

enum ParticleKind : int { kSurface2D = 0, kFluid3D = 1, kGhost = 2 };

// Host copy of the particle arrays (structure of arrays).
struct Snapshot {
  // 2D particles: position (x, z), surface height y = h + H, velocity, depth, mass, id
  std::vector<float> x2, y2, z2, vx2, vz2, depth2, mass2;
  std::vector<int> id2;
  // 3D particles
  std::vector<float> x3, y3, z3, vx3, vy3, vz3;
  std::vector<int> id3;
  // ghost particles (positions only; for meshing)
  std::vector<float> xg, yg, zg;
  double time = 0.0;
  long step = 0;
};

struct Counters {
  long n2d = 0, n3d = 0, n_ghosts = 0, n_boundary = 0;
  long peak_n3d = 0;        // the most 3D particles at the end of a step since the start
  long spawned = 0;         // 3D particles created since the start
  long refused_spawns = 0;  // spawns refused because max_particles_3d was reached
  long deleted = 0;         // 3D particles deleted back into the 2D layer
  long ghosts_dropped = 0;  // ghosts beyond max_ghosts
  long emitted = 0;            // 3D particles sent by emitters since the start
  long refused_emissions = 0;  // emitted particles refused because max_particles_3d was reached
  double mass_added_2d = 0;    // kg added to the 2D layer by sources since the start
  double mass_removed_2d = 0;  // kg removed from it by sinks (positive)
  long landed = 0;             // 3D particles that came to rest on dry ground and became 2D
  long refused_landings = 0;   // landings refused because max_particles_2d was reached
  long splits = 0;             // 2D particles split in two where the water thinned out
  long refused_splits = 0;     // splits refused because max_particles_2d was reached
};

// What the water did to a body in the last step (Solver::body_force): force (N) and torque about
// its centre (N m), from the 2D layer (buoyancy, its push, its walls' contacts) and from the 3D
// particles it stopped; and the 2D water it displaced (m^3; buoyancy = rho0 g displaced_volume).
struct BodyForce {
  float force[3] = {0, 0, 0};
  float torque[3] = {0, 0, 0};
  float displaced_volume = 0;
};

// The memory a solver's backend holds for the simulation (device memory on a GPU; the mesher's
// buffers and pinned host staging are not counted), by what it grows with.
struct MemoryUse {
  double bytes_per_2d = 0;  // per unit of 2D capacity (the 2D count, or max_particles_2d where
                            // dry landings can add particles): its fields (both buffer sets on a
                            // GPU), sort and coupling scratch
  double bytes_per_3d = 0;  // per unit of 3D capacity (max_particles_3d): fields, sort, PBF lists
  size_t grids = 0;         // the neighbour grids' bucket tables (grid_buckets)
  size_t other = 0;         // boundary particles, ghosts, sort temporaries, counters
  size_t total = 0;         // everything above
};

// One particle array, copied on its own (Solver::copy_array) without a whole snapshot.
enum class ParticleArray : int {
  Position2D = 0,  // 3 floats a 2D particle: x, surface height h + H, z
  Velocity2D = 1,  // 3 floats: ux, 0, uz
  Depth2D = 2,     // 1 float: h
  Mass2D = 3,      // 1 float: kg
  Id2D = 4,        // 1 int32
  Position3D = 5,  // 3 floats a 3D particle
  Velocity3D = 6,  // 3 floats
  Id3D = 7,        // 1 int32
  Ghosts = 8,      // 3 floats a ghost: position
};
constexpr int kNumParticleArrays = 9;
// Values per point of an array (3 or 1) and whether they are int32 ids (else float).
SWSPH_API int particle_array_components(ParticleArray a);
SWSPH_API bool particle_array_is_id(ParticleArray a);
SWSPH_API const char* particle_array_name(ParticleArray a);

// The 2D layer's water at a point (Solver::sample_water): surface height H + h, depth h and
// horizontal velocity; a dry point has depth 0, velocity 0 and the terrain's height.
struct WaterSample {
  float surface, depth, vx, vz;
};

// The 2D layer resampled on a regular grid (Solver::height_field), row-major by z then x: node
// (i, k) at (x0 + i dx, z0 + k dz), index k * nx + i.
struct HeightField {
  int nx = 0, nz = 0;
  float x0 = 0, z0 = 0, dx = 0, dz = 0;
  std::vector<float> surface, depth, vx, vz;
};

struct StageTime {
  std::string stage;
  double seconds;  // accumulated since the last reset
};

// Backends compiled in and usable now ("cpu" always; "cuda" where built and a device exists).
SWSPH_API std::vector<std::string> available_backends();
// Why "cuda" is not available ("" when it is).
SWSPH_API std::string cuda_unavailable_reason();

class Backend;
struct StepPlan;

// How a solver is built (for embedding; Solver(scene, backend) is the short form).
struct SolverOptions {
  std::string backend = "auto";  // "cpu", "cuda", "cuda:N" (device N) or "auto"
  void* cuda_stream = nullptr;   // a cudaStream_t for the CUDA backend's work (null: its own
                                 // non-blocking stream); must not be the legacy default stream
  bool cuda_graph = true;        // replay each step as one captured CUDA graph (also turned off
                                 // by the environment variable SWSPH_CUDA_GRAPH=0)
  int cuda_device = -1;          // the CUDA device (-1: the calling thread's current one, 0 unless
                                 // the caller chose another); "cuda:N" sets it
};

// Raw CUDA device pointers to the particle arrays of the CUDA backend, for rendering without a
// copy (all null on the CPU backend). Work on them in stream order on `cuda_stream`. The arrays
// are double-buffered and reordered each step: the pointers are valid until the next step().
// Live counts of the 3D particles and ghosts change on the device; read them from the device
// ints n3 and n_ghosts (each an int*), in stream order.
struct DeviceArrays {
  void* cuda_stream = nullptr;
  long n2 = 0;                     // 2D particles (fixed)
  const float* x2 = nullptr;       // n2 x (x, z) float pairs
  const float* u2 = nullptr;       // n2 x (ux, uz)
  const float* surface2 = nullptr; // n2 x (x, h + H, z): the rendered surface points
  const float* depth2 = nullptr;   // n2 depths h
  const float* mass2 = nullptr;    // n2 masses
  const int* id2 = nullptr;
  long capacity3 = 0;              // 3D arrays hold capacity3 entries, the first *n3 live
  const int* n3 = nullptr;         // device int
  const float* x3 = nullptr;       // (x, y, z) triples
  const float* v3 = nullptr;
  const int* id3 = nullptr;
  long capacity_ghosts = 0;
  const int* n_ghosts = nullptr;   // device int
  const float* ghosts = nullptr;   // (x, y, z) triples
};

class SWSPH_API Solver {
 public:
  // backend: "cpu", "cuda", "cuda:N" or "auto" (cuda where usable, else cpu). Throws
  // swsph::Error. A CUDA solver may be driven from any thread: each call makes its device current
  // and puts the caller's current device back before it returns. Not for two threads at once.
  Solver(const Scene& scene, const std::string& backend = "auto");
  Solver(const Scene& scene, const SolverOptions& options);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  void step();
  void run(int steps);

  std::string backend_name() const;   // "cpu" or "cuda"
  std::string device_name() const;    // CPU model / GPU model
  const Scene& scene() const { return scene_; }
  double time() const { return time_; }
  long steps() const { return steps_; }
  Counters counters() const;
  // The memory this solver holds, by what it grows with (MemoryUse).
  MemoryUse memory_use() const;
  Snapshot snapshot() const;
  // Copies one array into `out` (capacity points: components x capacity values) and returns the
  // points written; only that array leaves the backend. Throws swsph::Error where the points do
  // not fit (writing nothing) or the element type is the wrong one (floats for ids, ...).
  size_t copy_array(ParticleArray a, float* out, size_t capacity) const;
  size_t copy_array(ParticleArray a, int32_t* out, size_t capacity) const;
  size_t array_size(ParticleArray a) const;  // its points now
  // Water queries (src/core/queries.h): n points given as (x, z) pairs, out holding n samples;
  // and a height field of nx x nz nodes spanning the domain's xz extent (2 .. 8192 each). Host
  // side on every backend (the 2D layer's fields come to the host once per call). Throws
  // swsph::Error on a non-finite point or a bad grid size; points outside the domain are dry.
  void sample_water(const float* xz, size_t n, WaterSample* out) const;
  HeightField height_field(int nx, int nz) const;
  // The same on the GPU (the CUDA backend; swsph::Error on the CPU backend): xz (n (x, z)
  // pairs) and out (n samples) are device pointers, and the work is queued on
  // device_arrays().cuda_stream without waiting; the height field's nx x nz nodes (index
  // k nx + i, the nodes of height_field) go to out as WaterSamples, e.g. as a float4 texture
  // for rendering. Points that are not finite read dry (there is no host check of them).
  void sample_water_device(const float* xz, size_t n, WaterSample* out) const;
  void height_field_device(int nx, int nz, WaterSample* out) const;
  // Seconds per stage since the last reset. Unavailable (all zero) where the backend runs a step
  // as one captured CUDA graph: build with SolverOptions::cuda_graph = false to time stages.
  bool stage_timers_available() const;
  std::vector<StageTime> stage_times() const;
  void reset_stage_times();

  // Run-time parameters (run_time_params(), `swsph params` marks them): set between steps, taking
  // effect from the next step, on both backends alike. A parameter that fixes what the solver
  // built (a spacing, a capacity, ...) is refused naming it, as are an unknown name and a value
  // out of range or breaking a relation between parameters; nothing changes then. The value as a
  // number (a boolean 0 or 1, a choice its index) or, for choices and booleans, as text. Saved
  // states carry them (save/restore). Throws swsph::Error.
  void set_param(const std::string& name, double value);
  void set_param(const std::string& name, const std::string& value);
  const Params& params() const { return scene_.params; }

  // The CUDA backend's device arrays (DeviceArrays above; all null on the CPU backend).
  DeviceArrays device_arrays() const;

  // Save and restore: the whole simulation state (every particle field, counters, clock) to a
  // versioned binary file and back (docs/state-file.md). Restoring into a solver of the same
  // scene continues bit for bit on the backend that saved it; any backend reads any backend's
  // file. save() writes a temporary file beside `path` and renames it, so a reader never sees
  // half a file. restore() refuses, naming why, a file of another scene, version or build, or a
  // truncated one, and then changes nothing. Both throw swsph::Error.
  void save(const std::string& path) const;
  void restore(const std::string& path);

  // Sources, sinks and emitters (Source2D, Emitter3D above), set between steps on both backends
  // alike, taking effect from the next step; indices are kept for the solver's life (turn one
  // off with enabled = false). Saved states carry them, and a restore replaces them with the
  // saved ones. A bad one (not finite, a radius or speed
  // out of range, a disc or nozzle outside the domain, a layer larger than max_particles_3d,
  // more than 16 sources) is refused naming why, and nothing changes. Throws swsph::Error.
  int add_source_2d(const Source2D& s);
  void set_source_2d(int index, const Source2D& s);
  const std::vector<Source2D>& sources_2d() const { return sources_2d_; }
  int add_emitter(const Emitter3D& e);
  void set_emitter(int index, const Emitter3D& e);
  const std::vector<Emitter3D>& emitters() const { return emitters_; }
  // Bodies (Body above; at most 16): their poses and velocities set between steps (no CUDA graph
  // is captured again), the water's force on each from the last step. A bad one (not finite, a
  // size not positive, a centre outside the domain) is refused naming why and nothing changes.
  int add_body(const Body& b);
  void set_body(int index, const Body& b);
  const std::vector<Body>& bodies() const { return bodies_; }
  BodyForce body_force(int index) const;

 private:
  Scene scene_;
  std::unique_ptr<Backend> backend_;
  std::unique_ptr<StepPlan> plan_;  // the stages a step runs (src/core/step_sequence.h)
  uint64_t fingerprint_ = 0;        // of the scene as built, for saved states
  Params built_params_;             // the parameters it was built with (restore starts from them)
  struct QueryData;                 // what the water queries need besides the backend's state
  std::unique_ptr<QueryData> query_;
  void apply_params(const Params& p);
  std::vector<Source2D> sources_2d_;
  std::vector<Emitter3D> emitters_;
  std::vector<float> emitter_advanced_;  // m each emitter's column advanced since its last layer
  std::vector<Body> bodies_;
  void apply_bodies(const std::vector<Body>& b);
  void check_body(const Body& b, const std::string& what) const;
  void apply_sources_2d(const std::vector<Source2D>& s);
  void check_source_2d(const Source2D& s, const std::string& what) const;
  void check_emitter(const Emitter3D& e, const std::string& what) const;
  void emit();
  double time_ = 0.0;
  long steps_ = 0;
};

}  // namespace swsph
