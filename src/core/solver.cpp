#include "swsph/solver.hpp"

#include "../cpu/cpu_backend.h"
#include "setup.h"
#include "step_sequence.h"
#include "swsph/error.hpp"

namespace swsph {

#ifdef SWSPH_WITH_CUDA
// Defined in src/cuda: a usable device exists (reason says why not), and the backend factory.
bool cuda_device_usable(std::string* reason);
std::unique_ptr<Backend> make_cuda_backend();
std::unique_ptr<Backend> make_cuda_backend(void* stream, bool graph);
bool cuda_device_arrays(const Backend& b, DeviceArrays* out);
#endif

std::string cuda_unavailable_reason() {
#ifdef SWSPH_WITH_CUDA
  std::string why;
  return cuda_device_usable(&why) ? std::string() : why;
#else
  return "this build of swsph has no CUDA backend (configured without a CUDA compiler or with "
         "SWSPH_ENABLE_CUDA=OFF)";
#endif
}

std::vector<std::string> available_backends() {
  std::vector<std::string> v{"cpu"};
  if (cuda_unavailable_reason().empty()) v.push_back("cuda");
  return v;
}

namespace {
std::unique_ptr<Backend> make_backend(const SolverOptions& o) {
  const std::string& which = o.backend;
  if (which == "cpu") return std::make_unique<CpuBackend>();
  if (which == "cuda" || which == "auto") {
    const std::string why = cuda_unavailable_reason();
    if (why.empty()) {
#ifdef SWSPH_WITH_CUDA
      return make_cuda_backend(o.cuda_stream, o.cuda_graph);
#endif
    }
    if (which == "cuda") throw Error("backend 'cuda' is not available: " + why);
    return std::make_unique<CpuBackend>();
  }
  throw Error("unknown backend '" + which + "' (expected cpu, cuda or auto)");
}

StepPlan plan_for(const Scene& s, bool has_2d) {
  StepPlan p;
  p.pbf = s.params.max_particles_3d > 0;
  p.layer_2d = has_2d;
  p.coupling = p.pbf && has_2d;
  p.ghosts = s.params.ghosts && has_2d;
  p.pbf_iterations = s.params.pbf_iterations;
  return p;
}
}  // namespace

Solver::Solver(const Scene& scene, const std::string& backend)
    : Solver(scene, SolverOptions{backend, nullptr, true}) {}

Solver::Solver(const Scene& scene, const SolverOptions& options) : scene_(scene) {
  validate_scene(scene_);
  const SimConst c = make_sim_const(scene_);
  const InitialState init = make_initial_state(scene_, c);
  if (init.x2.empty() && init.x3.empty())
    throw Error("scene '" + scene_.name + "': no water (no 2D or 3D particle was filled)");
  has_2d_ = !init.x2.empty();
  backend_ = make_backend(options);
  backend_->upload(init, c);
  prime(*backend_);
  backend_->reset_timers();
}

Solver::~Solver() = default;

void Solver::step() {
  const StepPlan plan = plan_for(scene_, has_2d_);
  backend_->run_step([&] { step_sequence(*backend_, plan); });
  time_ += scene_.params.dt;
  ++steps_;
}

void Solver::run(int n) {
  for (int k = 0; k < n; ++k) step();
}

std::string Solver::backend_name() const { return backend_->name(); }
std::string Solver::device_name() const { return backend_->device_name(); }
Counters Solver::counters() const { return backend_->counters(); }

Snapshot Solver::snapshot() const {
  Snapshot s;
  backend_->download(s);
  s.time = time_;
  s.step = steps_;
  return s;
}

std::vector<StageTime> Solver::stage_times() const {
  const std::vector<double> sec = backend_->stage_seconds();
  std::vector<StageTime> v;
  for (int k = 0; k < kNumStages; ++k) v.push_back({stage_name(k), sec[size_t(k)]});
  return v;
}

void Solver::reset_stage_times() { backend_->reset_timers(); }

double Solver::total_mass() const {
  const Snapshot s = snapshot();
  double m = 0.0;
  for (float v : s.mass2) m += v;
  m += double(s.x3.size()) * double(scene_.params.mass_3d());
  return m;
}

DeviceArrays Solver::device_arrays() const {
  DeviceArrays d;
#ifdef SWSPH_WITH_CUDA
  cuda_device_arrays(*backend_, &d);
#endif
  return d;
}

}  // namespace swsph
