// Steps per second of the CUDA backend (simulation only: no export, no host copy inside the timed
// loop) on the paper's scenes, with the step replayed as a CUDA graph and with plain stream
// launches, then a per-stage breakdown (stream launches, event timers) of each scene.
//
//   bench_cuda [google-benchmark flags]   scenes: $SWSPH_BENCH_SCENES (comma separated paths),
//   else scenes/paper_scene1..5.json and scenes/dam_break_2d.json under $SWSPH_SOURCE_DIR.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "swsph/swsph.hpp"

namespace {

std::string source_dir() {
  const char* e = std::getenv("SWSPH_SOURCE_DIR");
  return e && *e ? e : SWSPH_SOURCE_DIR;
}

std::vector<std::string> scene_paths() {
  std::vector<std::string> v;
  if (const char* e = std::getenv("SWSPH_BENCH_SCENES")) {
    std::stringstream ss(e);
    std::string p;
    while (std::getline(ss, p, ',')) if (!p.empty()) v.push_back(p);
    return v;
  }
  for (int k = 1; k <= 5; ++k) {
    const std::string p = source_dir() + "/scenes/paper_scene" + std::to_string(k) + ".json";
    if (std::ifstream(p)) v.push_back(p);
  }
  v.push_back(source_dir() + "/scenes/dam_break_2d.json");
  return v;
}

constexpr int kWarmSteps = 50;
constexpr int kBatch = 200;

void bench_scene(benchmark::State& st, const std::string& path, bool graph) {
  if (!swsph::cuda_unavailable_reason().empty()) {
    st.SkipWithError(("cuda: " + swsph::cuda_unavailable_reason()).c_str());
    return;
  }
  const swsph::Scene scene = swsph::load_scene(path);
  swsph::SolverOptions o;
  o.backend = "cuda";
  o.cuda_graph = graph;
  swsph::Solver solver(scene, o);
  solver.run(kWarmSteps);  // captures the graphs, warms the caches
  (void)solver.counters();  // synchronises
  long steps = 0;
  double seconds = 0.0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    solver.run(kBatch);
    (void)solver.counters();  // waits for the device
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.SetIterationTime(s);
    seconds += s;
    steps += kBatch;
  }
  const swsph::Counters c = solver.counters();
  st.counters["steps_per_s"] = double(steps) / seconds;
  st.counters["us_per_step"] = 1e6 * seconds / double(steps);
  st.counters["n2"] = double(c.n2d);
  st.counters["n3"] = double(c.n3d);
  st.counters["ghosts"] = double(c.n_ghosts);
  st.SetLabel(scene.name + (graph ? " graph" : " stream"));
}

void breakdown(const std::string& path) {
  const swsph::Scene scene = swsph::load_scene(path);
  swsph::SolverOptions o;
  o.backend = "cuda";
  o.cuda_graph = false;
  swsph::Solver solver(scene, o);
  solver.run(kWarmSteps);
  solver.reset_stage_times();
  const int n = 400;
  const auto t0 = std::chrono::steady_clock::now();
  solver.run(n);
  const swsph::Counters c = solver.counters();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\nper-stage breakdown, %s (%ld 2D, %ld 3D, %ld ghosts at the end; stream launches, "
              "event timers; us per step):\n", scene.name.c_str(), c.n2d, c.n3d, c.n_ghosts);
  double sum = 0.0;
  for (const swsph::StageTime& t : solver.stage_times()) {
    std::printf("  %-14s %8.2f\n", t.stage.c_str(), 1e6 * t.seconds / n);
    sum += t.seconds;
  }
  std::printf("  %-14s %8.2f   (wall clock per step, timers on: %.2f)\n", "sum", 1e6 * sum / n,
              1e6 * wall / n);
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> paths = scene_paths();
  for (const std::string& p : paths) {
    const std::string name = p.substr(p.find_last_of('/') + 1);
    for (bool graph : {true, false})
      benchmark::RegisterBenchmark((name + (graph ? "/graph" : "/stream")).c_str(),
                                   [p, graph](benchmark::State& st) { bench_scene(st, p, graph); })
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond)
          ->MinTime(1.0);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (swsph::cuda_unavailable_reason().empty()) {
    std::printf("device: %s\n", swsph::Solver(swsph::load_scene(paths.back()), "cuda")
                                    .device_name().c_str());
    for (const std::string& p : paths) breakdown(p);
  }
  return 0;
}
