// Water queries (Solver::sample_water, Solver::height_field) on paper scene 5 (24,590 2D
// particles over a 20 m x 12.4 m basin, after 200 steps of its flood): 1M random points and a
// 1024 x 1024 height field, on each backend (the queries run on the host: the CUDA backend copies
// the 2D layer's fields once a call). Points and nodes per second are counters.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "swsph/solver.hpp"
#include "swsph/error.hpp"

namespace {

// The scene's solver on `backend`, built once; null (the benchmark skipped, naming why) where the
// backend is not available.
swsph::Solver* scene5(benchmark::State& state, const char* backend) {
  static std::unique_ptr<swsph::Solver> solvers[2];
  const int k = std::string(backend) == "cpu" ? 0 : 1;
  try {
    if (!solvers[k]) {
      solvers[k] = std::make_unique<swsph::Solver>(
          swsph::load_scene(std::string(SWSPH_SOURCE_DIR) + "/scenes/paper_scene5.json"), backend);
      solvers[k]->run(200);
    }
  } catch (const swsph::Error& e) {
    state.SkipWithError(e.what());
    return nullptr;
  }
  return solvers[k].get();
}

void sample_points(benchmark::State& state, const char* backend) {
  swsph::Solver* s = scene5(state, backend);
  if (!s) return;
  const size_t n = size_t(state.range(0));
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> ux(0.0f, 20.0f), uz(0.0f, 12.4f);
  std::vector<float> xz(2 * n);
  for (size_t k = 0; k < n; ++k) {
    xz[2 * k] = ux(rng);
    xz[2 * k + 1] = uz(rng);
  }
  std::vector<swsph::WaterSample> out(n);
  for (auto _ : state) {
    s->sample_water(xz.data(), n, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points_per_s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}

void height_field(benchmark::State& state, const char* backend) {
  swsph::Solver* s = scene5(state, backend);
  if (!s) return;
  const int n = int(state.range(0));
  for (auto _ : state) {
    swsph::HeightField h = s->height_field(n, n);
    benchmark::DoNotOptimize(h.surface.data());
  }
  state.counters["nodes_per_s"] = benchmark::Counter(
      double(n) * double(n), benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK_CAPTURE(sample_points, cpu, "cpu")->Arg(1 << 20)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sample_points, cuda, "cuda")->Arg(1 << 20)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(height_field, cpu, "cpu")->Arg(1024)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(height_field, cuda, "cuda")->Arg(1024)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
