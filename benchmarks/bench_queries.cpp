// Water queries (Solver::sample_water, Solver::height_field) on paper scene 5 (24,590 2D
// particles over a 20 m x 12.4 m basin, after 200 steps of its flood): 1M random points and a
// 1024 x 1024 height field, on each backend (the host-array queries run on the host: the CUDA
// backend copies the 2D layer's fields once a call), and on the CUDA backend into device arrays
// (sample_water_device, height_field_device: queued on the solver's stream, timed to the
// stream's end). Points and nodes per second are counters.
#include <benchmark/benchmark.h>
#ifdef SWSPH_WITH_CUDA
#include <cuda_runtime.h>
#endif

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

// n points (x, z pairs) spread uniformly over scene 5's basin, the same for every benchmark
std::vector<float> random_points(size_t n) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> ux(0.0f, 20.0f), uz(0.0f, 12.4f);
  std::vector<float> xz(2 * n);
  for (size_t k = 0; k < n; ++k) {
    xz[2 * k] = ux(rng);
    xz[2 * k + 1] = uz(rng);
  }
  return xz;
}

void sample_points(benchmark::State& state, const char* backend) {
  swsph::Solver* s = scene5(state, backend);
  if (!s) return;
  const size_t n = size_t(state.range(0));
  const std::vector<float> xz = random_points(n);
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

#ifdef SWSPH_WITH_CUDA
// Device arrays: the points copied to the device once; each iteration queues the query and waits
// for the stream. height_field(n > 0) or 1M points (n = 0 nodes).
void device_query(benchmark::State& state, bool field) {
  swsph::Solver* s = scene5(state, "cuda");
  if (!s) return;
  const size_t n = field ? size_t(state.range(0)) * size_t(state.range(0)) : size_t(state.range(0));
  const std::vector<float> xz = random_points(n);
  float* d_xz = nullptr;
  swsph::WaterSample* d_out = nullptr;
  if (cudaMalloc(&d_xz, xz.size() * sizeof(float)) != cudaSuccess ||
      cudaMalloc(&d_out, n * sizeof(swsph::WaterSample)) != cudaSuccess) {
    state.SkipWithError("cudaMalloc failed");
    return;
  }
  cudaMemcpy(d_xz, xz.data(), xz.size() * sizeof(float), cudaMemcpyHostToDevice);
  const auto stream = static_cast<cudaStream_t>(s->device_arrays().cuda_stream);
  for (auto _ : state) {
    if (field)
      s->height_field_device(int(state.range(0)), int(state.range(0)), d_out);
    else
      s->sample_water_device(d_xz, n, d_out);
    cudaStreamSynchronize(stream);
  }
  cudaFree(d_xz);
  cudaFree(d_out);
  state.counters[field ? "nodes_per_s" : "points_per_s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}
void sample_points_device(benchmark::State& state) { device_query(state, false); }
void height_field_device(benchmark::State& state) { device_query(state, true); }
#endif

}  // namespace

BENCHMARK_CAPTURE(sample_points, cpu, "cpu")->Arg(1 << 20)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(sample_points, cuda, "cuda")->Arg(1 << 20)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(height_field, cpu, "cpu")->Arg(1024)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(height_field, cuda, "cuda")->Arg(1024)->UseRealTime()->Unit(benchmark::kMillisecond);
#ifdef SWSPH_WITH_CUDA
BENCHMARK(sample_points_device)->Arg(1 << 20)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(height_field_device)->Arg(1024)->UseRealTime()->Unit(benchmark::kMillisecond);
#endif
BENCHMARK_MAIN();
