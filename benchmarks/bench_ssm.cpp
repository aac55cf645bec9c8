// Screen Space Meshes of the paper's screen (1280 x 720) over a splash of about 40k splats
// (2D sheet, ghosts and 20k splash particles): CPU and CUDA meshers. The CUDA case reports the
// device time of the meshing kernels as a counter and is skipped without a usable GPU.
#include <benchmark/benchmark.h>

#include "../tests/ssm_test_scenes.h"
#include "swsph/error.hpp"

namespace {

void mesh_splash(benchmark::State& state, const char* which) {
  const swsph::MeshPoints pts = ssm_test::splash_scene(true);
  const swsph::Camera cam = ssm_test::splash_camera();
  std::unique_ptr<swsph::Mesher> mesher;
  try {
    mesher = swsph::create_mesher(which);
  } catch (const swsph::Error& e) {
    state.SkipWithError(e.what());
    return;
  }
  swsph::Mesh m;
  mesher->mesh(pts, cam, swsph::MeshParams{}, &m);  // warm up: buffers sized once
  double device = 0.0;
  for (auto _ : state) {
    mesher->mesh(pts, cam, swsph::MeshParams{}, &m);
    device += mesher->stats().device_seconds;
  }
  state.counters["splats"] = double(pts.size());
  state.counters["vertices"] = double(m.vertex_count());
  state.counters["device_ms"] =
      benchmark::Counter(1e3 * device, benchmark::Counter::kAvgIterations);
}

}  // namespace

BENCHMARK_CAPTURE(mesh_splash, cpu, "cpu")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(mesh_splash, cuda, "cuda")->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
