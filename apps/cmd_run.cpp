// swsph run SCENE: simulate, export frames, print a summary.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.h"
#include "swsph/swsph.hpp"

namespace swsph_cli {

namespace {
// "ply,vtk" -> {"ply", "vtk"}
std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> v;
  size_t a = 0;
  while (a <= s.size()) {
    const size_t b = std::min(s.find(',', a), s.size());
    v.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return v;
}

// The progress line: steps done, elapsed time, the real rate (export and rendering included) and
// the time left at that rate.
void progress(long done, long total, double elapsed) {
  const int width = 30;
  const int fill = total > 0 ? int(width * done / total) : width;
  const double rate = elapsed > 0 ? double(done) / elapsed : 0.0;
  const double left = rate > 0 ? double(total - done) / rate : 0.0;
  std::fprintf(stderr, "\r[%.*s%*s] %ld/%ld steps  %.0f s elapsed  %.1f steps/s  ETA %.0f s ",
               fill, "##############################", width - fill, "", done, total, elapsed,
               rate, left);
  std::fflush(stderr);
}

// SIGINT and SIGTERM end the run after the step in progress (and that step's exports): every
// file written is whole (OutputFile), the summary is printed, the exit status is 128 + signal.
volatile sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }
void catch_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}
}  // namespace

int cmd_run(const Args& a) {
  if (a.has("help") || a.positional.size() != 1) {
    std::fputs("usage: swsph run SCENE [--backend cpu|cuda|cuda:N|auto] [--steps N] [--out DIR]\n"
               "                 [--format ply,vtk] [--export-every K] [--ghosts] [--render DIR]\n"
               "                 [--mesh obj|ply] [--quiet]\n"
               "  --out DIR      frames every K steps (and step 0), with DIR/frames.json (manifest)\n"
               "  --format LIST  frame formats, comma-separated: ply (default), vtk (.vtp files and\n"
               "                 DIR/frames.pvd for ParaView), vdb (OpenVDB level sets, where built)\n",
               a.has("help") ? stdout : stderr);
    return a.has("help") ? 0 : 2;
  }
  catch_stop_signals();  // from here on, a signal ends the run at the next step boundary
  const swsph::Scene scene = swsph::load_scene(a.positional[0]);
  const std::string backend = a.get("backend", "auto");
  if (backend != "cpu" && backend != "cuda" && backend != "auto" && backend.compare(0, 5, "cuda:") != 0)
    throw std::runtime_error("--backend: '" + backend + "' is not one of cpu, cuda, cuda:N, auto");
  const long steps = a.get_long("steps", scene.default_steps, 0, 100000000);
  const long every = a.get_long("export-every", 10, 1, 100000000);
  const std::string out = a.get("out");
  const bool quiet = a.has("quiet");
  // --render DIR: a shaded PNG per exported frame (and frame 0); --mesh obj|ply: the mesh too.
  const std::string render_dir = a.get("render");
  const std::string mesh_format = a.get("mesh");
  if (a.has("out") && out.empty()) throw std::runtime_error("--out: needs a directory");
  if (a.has("render") && render_dir.empty())
    throw std::runtime_error("--render: needs a directory");
  if (!mesh_format.empty() && mesh_format != "obj" && mesh_format != "ply")
    throw std::runtime_error("--mesh: '" + mesh_format + "' is not one of obj, ply");
  if (a.has("mesh") && render_dir.empty())
    throw std::runtime_error("--mesh: needs --render DIR");
  if (a.has("format") && out.empty()) throw std::runtime_error("--format: needs --out DIR");
  const std::vector<std::string> formats = split_list(a.get("format", "ply"));
  // the output directories are made and checked for writing before the solver is built
  std::unique_ptr<swsph::FrameSeries> frames;
  if (!out.empty()) frames = std::make_unique<swsph::FrameSeries>(out, scene, formats, a.has("ghosts"));
  if (!render_dir.empty()) swsph::make_output_dir(render_dir);

  swsph::Solver solver(scene, backend);
  if (backend == "auto") {
    const std::string why = swsph::cuda_unavailable_reason();
    std::cout << "backend: " << solver.backend_name() << " (auto"
              << (why.empty() ? "" : "; cuda not available: " + why) << ")\n";
  } else {
    std::cout << "backend: " << solver.backend_name() << "\n";
  }
  std::cout << "device: " << solver.device_name() << "\n";
  const swsph::Counters c0 = solver.counters();
  std::cout << "scene: " << scene.name << ", " << c0.n2d << " 2D particles, " << c0.n3d
            << " 3D particles, " << c0.n_boundary << " boundary particles, " << steps
            << " steps of dt = " << scene.params.dt << " s\n";

  auto export_frame = [&](long k) { frames->write(k, solver.snapshot(), solver.counters()); };
  std::unique_ptr<swsph::Mesher> mesher;
  swsph::Camera camera;
  double render_seconds = 0.0, mesh_seconds = 0.0;
  long rendered = 0;
  if (!render_dir.empty()) {
    mesher = swsph::create_mesher(solver.backend_name() == "cuda" ? "cuda" : "cpu");
    camera = swsph::scene_camera(scene);
  }
  auto render_frame = [&](long k) {
    const auto r0 = std::chrono::steady_clock::now();
    const swsph::Mesh mesh =
        mesher->mesh(swsph::snapshot_points(solver.snapshot(), scene.params), camera,
                     swsph::MeshParams::from_params(scene.params));
    mesh_seconds += mesher->stats().seconds;
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06ld", k);
    swsph::render_png(render_dir + name + ".png", mesh, scene, camera);
    if (mesh_format == "obj") swsph::write_mesh_obj(render_dir + name + ".obj", mesh);
    if (mesh_format == "ply") swsph::write_mesh_ply(render_dir + name + ".ply", mesh);
    render_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
    ++rendered;
  };
  const bool bar = !quiet && isatty(2);
  long max3d = c0.n3d;
  double sim_seconds = 0.0;
  const auto t_start = std::chrono::steady_clock::now();
  if (frames) export_frame(0);
  if (mesher) render_frame(0);
  long done = 0;
  // the simulation's time: from the end of the last export to the counters' read that ends a
  // block of steps (it waits for the device, whose steps run asynchronously)
  auto t0 = std::chrono::steady_clock::now();
  for (long k = 1; k <= steps && !g_stop_signal; ++k) {
    solver.step();
    done = k;
    const bool block_end = k % every == 0 || k == steps || g_stop_signal;
    if (block_end) {
      max3d = std::max(max3d, solver.counters().n3d);
      sim_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    if (frames && k % every == 0) export_frame(k);
    if (mesher && k % every == 0) render_frame(k);
    if (block_end) t0 = std::chrono::steady_clock::now();
    if (bar && (k % 10 == 0 || k == steps))
      progress(k, steps,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count());
  }
  if (bar) std::fputs("\n", stderr);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  const swsph::Counters c = solver.counters();

  if (g_stop_signal)
    std::printf("interrupted by %s after step %ld of %ld: every file written is complete\n",
                g_stop_signal == SIGINT ? "SIGINT" : "SIGTERM", done, steps);
  std::printf("summary: %ld steps, simulated %.3f s\n", done, solver.time());
  std::printf("  particles: %ld 2D, %ld 3D now (max seen %ld), %ld ghosts\n", c.n2d, c.n3d, max3d,
              c.n_ghosts);
  std::printf("  spawned %ld, deleted %ld, refused spawns %ld (capacity %d)\n", c.spawned, c.deleted,
              c.refused_spawns, scene.params.max_particles_3d);
  if (c.landed || c.refused_landings)
    std::printf("  landed %ld 3D particles on dry ground as 2D ones, refused %ld (2D capacity)\n",
                c.landed, c.refused_landings);
  if (c.splits || c.refused_splits)
    std::printf("  split %ld 2D particles in two, refused %ld (2D capacity)\n", c.splits,
                c.refused_splits);
  if (c.emitted || c.refused_emissions)
    std::printf("  emitted %ld 3D particles, refused %ld\n", c.emitted, c.refused_emissions);
  if (c.mass_added_2d > 0.0 || c.mass_removed_2d > 0.0)
    std::printf("  2D sources added %.3f kg, sinks removed %.3f kg\n", c.mass_added_2d,
                c.mass_removed_2d);
  std::printf("  steps per second: %.1f (simulation only), %.1f with export and rendering, "
              "wall time %.2f s\n",
              sim_seconds > 0 ? double(done) / sim_seconds : 0.0,
              wall > 0 ? double(done) / wall : 0.0, wall);
  const swsph::MemoryUse mem = solver.memory_use();
  std::printf("  memory (%s): %.1f MB: %.0f bytes per 2D particle, %.0f per 3D capacity, "
              "grids %.1f MB, other %.1f MB\n",
              solver.backend_name() == "cpu" ? "host" : "device", double(mem.total) / 1e6,
              mem.bytes_per_2d, mem.bytes_per_3d, double(mem.grids) / 1e6, double(mem.other) / 1e6);
  if (!solver.stage_timers_available())
    std::printf("  time per stage: not measured (each step replays one CUDA graph; "
                "SWSPH_CUDA_GRAPH=0 times the stages)\n");
  else
    std::printf("  time per stage (ms per step):\n");
  for (const auto& st : solver.stage_times())
    if (st.seconds > 0)
      std::printf("    %-14s %8.3f\n", st.stage.c_str(), done > 0 ? 1e3 * st.seconds / double(done) : 0.0);
  if (frames)
    std::printf("  %ld frames written to %s (manifest %s)\n", frames->frames_written(), out.c_str(),
                frames->manifest_path().c_str());
  if (rendered > 0)
    std::printf("  %ld pictures rendered to %s (%s mesher %.1f ms, mesh + picture %.1f ms per frame)\n",
                rendered, render_dir.c_str(), mesher->name().c_str(), 1e3 * mesh_seconds / double(rendered),
                1e3 * render_seconds / double(rendered));
  return g_stop_signal ? 128 + int(g_stop_signal) : 0;
}

}  // namespace swsph_cli
