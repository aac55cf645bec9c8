// One PBF step (docs/paper.md §2) of a 3D dam break on the CPU backend, at about 25k and 100k particles,
// 4 constraint iterations: particle-steps per second (issue 3's target: 650,000 with 2 threads;
// SPlisHSPlasH's PBF: about 320,000 at 24k and 280,000 at 97k, 4 iterations, float, 2 threads).
// Run with OMP_NUM_THREADS=2 to compare with those numbers.
#include <benchmark/benchmark.h>

#include <ctime>
#include <memory>

#include "swsph/solver.hpp"

namespace {

// A column of na x 2na x nz particles at spacing 0.02 m against the left wall of a tank
// 6 columns long and 3 columns high (Martin & Moyce's geometry).
swsph::Scene dam_break(int na, int nz) {
  const float s = 0.02f, a = float(na) * s, d = float(nz) * s;
  swsph::Scene sc;
  sc.name = "bench_pbf";
  sc.domain_min = {0.0f, 0.0f, 0.0f};
  sc.domain_max = {6.0f * a, 3.0f * a, d};
  sc.params.spacing_3d = s;
  sc.params.spacing_2d = 0.05f;
  sc.params.dt = 0.002f;
  sc.params.pbf_iterations = 4;
  sc.params.max_particles_3d = 2 * na * na * nz;
  swsph::Water3D w;
  w.min = {0.0f, 0.0f, 0.0f};
  w.max = {a, 2.0f * a, d};
  sc.water_3d.push_back(w);
  return sc;
}

void BM_PbfStep(benchmark::State& state) {
  swsph::Solver solver(dam_break(int(state.range(0)), int(state.range(1))), "cpu");
  solver.run(20);  // past the first, unusually calm steps
  solver.reset_stage_times();
  const long n = solver.counters().n3d;
  const std::clock_t cpu0 = std::clock();
  for (auto _ : state) solver.step();
  const double cpu = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
  state.counters["particles"] = double(n);
  state.counters["particle_steps_per_s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
  // per second of process CPU time summed over the threads: on a shared machine, where the wall
  // clock also counts the time other programs hold the cores, this is the cost of the work
  state.counters["per_cpu_s"] = cpu > 0.0 ? double(n) * double(state.iterations()) / cpu : 0.0;
  double pbf = 0.0, total = 0.0;
  for (const auto& t : solver.stage_times()) {
    total += t.seconds;
    if (t.stage == "predict_3d" || t.stage == "grid_3d" || t.stage == "iterate_3d" ||
        t.stage == "finalize_3d")
      pbf += t.seconds;
  }
  state.counters["pbf_stage_share"] = total > 0.0 ? pbf / total : 0.0;
  state.SetLabel(solver.device_name());
}

// 40 x 80 x 8 = 25,600 and 50 x 100 x 20 = 100,000 particles
BENCHMARK(BM_PbfStep)->Args({40, 8})->Args({50, 20})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
