// swsph bench [SCENE...] [--backend B] [--steps N] [--warmup W] [--json FILE]: the paper's
// Table 2 (simulation steps per second), ours beside the paper's. Simulation only: no export,
// no rendering. Each scene first runs W untimed steps on a separate solver (threads, caches and
// page faults warm up), then a fresh solver runs N timed steps from the scene's start, in blocks
// of K steps (--sync-every, default 1), each block timed with a host clock around its steps and
// one counters() call (a GPU backend synchronises in counters(), so K > 1 lets the GPU run ahead
// of the host as an engine that reads the counters less often would).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "cli.h"
#include "swsph/swsph.hpp"

namespace swsph_cli {

namespace {

// Table 2 of the paper (Intel Core i5-3470 3.2 GHz, 4 cores, dt = 0.005), with the 2D and 3D
// particle counts; the values of docs/paper.md, Table 2.
struct PaperRow {
  const char* key;
  double mean_fps, slowest_step_fps;
  long particles_2d, max_particles_3d;
};
constexpr PaperRow kPaper[] = {
    {"scene1", 1.82, 0.92, 13700, 24774}, {"scene2", 4.29, 1.87, 11200, 12817},
    {"scene3", 4.31, 2.59, 10800, 8000},  {"scene4", 4.72, 2.70, 10800, 8000},
    {"scene5", 5.67, 3.62, 24600, 4264},
};
constexpr const char* kPaperMachine = "Intel Core i5-3470 3.20 GHz, 4 cores";

// The paper's column for a scene named paper_sceneN (or sceneN); null for other scenes.
const PaperRow* paper_row(const std::string& scene_name) {
  std::string n = scene_name;
  if (n.rfind("paper_", 0) == 0) n = n.substr(6);
  for (const PaperRow& r : kPaper)
    if (n == r.key) return &r;
  return nullptr;
}

std::string scenes_dir() {
  const char* env = std::getenv("SWSPH_SCENES_DIR");
  return env && *env ? std::string(env) : std::string("scenes");
}

bool file_exists(const std::string& p) { return std::ifstream(p).good(); }

// A scene argument: a file path, or a name looked up as DIR/NAME.json (also DIR/paper_NAME.json,
// so that "scene3" finds paper_scene3.json).
std::string resolve_scene(const std::string& arg) {
  if (file_exists(arg)) return arg;
  const std::string d = scenes_dir();
  for (const std::string& cand : {d + "/" + arg + ".json", d + "/paper_" + arg + ".json"})
    if (file_exists(cand)) return cand;
  throw std::runtime_error("scene '" + arg + "': no such file, nor " + d + "/" + arg +
                           ".json (set SWSPH_SCENES_DIR to the scenes folder)");
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "unknown CPU";
}

// The 1-minute load average (/proc/loadavg), or -1: other processes on the machine slow the
// benchmark, and an OpenMP barrier waits for a descheduled thread, so the table says how busy the
// machine was.
double load_average() {
  std::ifstream f("/proc/loadavg");
  double v = -1.0;
  if (!(f >> v)) v = -1.0;
  return v;
}

struct Result {
  std::string scene, backend, device;
  long steps = 0;
  double mean_fps = 0, slowest_step_fps = 0;
  long particles_2d = 0, max_particles_3d = 0;
  long spawned = 0, deleted = 0, refused = 0;
  long sync_every = 1;
  swsph::MemoryUse memory;
  const PaperRow* paper = nullptr;
};

Result bench_one(const std::string& path, const std::string& backend, long steps_opt, long warmup,
                 long sync_every) {
  const swsph::Scene scene = swsph::load_scene(path);
  swsph::Scene sim = scene;
  sim.params.ghosts = false;  // simulation only: ghosts are for meshing
  const long steps = steps_opt > 0 ? steps_opt : scene.default_steps;
  if (warmup > 0) {
    swsph::Solver w(sim, backend);
    for (long k = 0; k < warmup; ++k) {
      w.step();
      (void)w.counters();
    }
  }
  swsph::Solver s(sim, backend);
  Result r;
  r.scene = scene.name;
  r.backend = s.backend_name();
  r.device = s.device_name();
  r.steps = steps;
  r.paper = paper_row(scene.name);
  r.sync_every = sync_every;
  swsph::Counters c = s.counters();
  r.particles_2d = c.n2d;
  double total = 0.0, slowest = 0.0;  // slowest: the largest mean step time of a block
  for (long done = 0; done < steps;) {
    const long block = std::min(sync_every, steps - done);
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < block; ++k) s.step();
    c = s.counters();
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    total += dt;
    slowest = std::max(slowest, dt / double(block));
    done += block;
  }
  r.max_particles_3d = c.peak_n3d;  // the most at the end of any step, counted on the backend
  r.memory = s.memory_use();        // after the run: the CPU's scratch grows to its largest use
  r.mean_fps = total > 0 ? double(steps) / total : 0.0;
  r.slowest_step_fps = slowest > 0 ? 1.0 / slowest : 0.0;
  r.spawned = c.spawned;
  r.deleted = c.deleted;
  r.refused = c.refused_spawns;
  return r;
}

std::string fmt(double v, int prec) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

void print_table(const std::vector<Result>& rs, const std::string& machine) {
  std::printf("machine: %s\n", machine.c_str());
  std::printf("paper:   %s (Table 2)\n\n", kPaperMachine);
  const int w = 10;
  std::printf("%-22s", "");
  for (const Result& r : rs) std::printf(" | %-*s", 2 * w + 1, r.scene.c_str());
  std::printf("\n%-22s", "");
  for (size_t k = 0; k < rs.size(); ++k) std::printf(" | %*s %*s", w, "ours", w, "paper");
  std::printf("\n");
  auto row = [&](const char* label, auto ours, auto paper) {
    std::printf("%-22s", label);
    for (const Result& r : rs) {
      const std::string p = r.paper ? paper(*r.paper) : std::string("-");
      std::printf(" | %*s %*s", w, ours(r).c_str(), w, p.c_str());
    }
    std::printf("\n");
  };
  row("mean fps", [](const Result& r) { return fmt(r.mean_fps, 2); },
      [](const PaperRow& p) { return fmt(p.mean_fps, 2); });
  const bool blocks = !rs.empty() && rs[0].sync_every > 1;
  row(blocks ? "fps of slowest block" : "fps of slowest step",
      [](const Result& r) { return fmt(r.slowest_step_fps, 2); },
      [](const PaperRow& p) { return fmt(p.slowest_step_fps, 2); });
  row("2D particles", [](const Result& r) { return std::to_string(r.particles_2d); },
      [](const PaperRow& p) { return std::to_string(p.particles_2d); });
  row("max 3D particles", [](const Result& r) { return std::to_string(r.max_particles_3d); },
      [](const PaperRow& p) { return std::to_string(p.max_particles_3d); });
  row("steps", [](const Result& r) { return std::to_string(r.steps); },
      [](const PaperRow&) { return std::string(""); });
  auto none = [](const PaperRow&) { return std::string(""); };
  row("bytes per 2D particle", [](const Result& r) { return fmt(r.memory.bytes_per_2d, 0); }, none);
  row("bytes per 3D capacity", [](const Result& r) { return fmt(r.memory.bytes_per_3d, 0); }, none);
  row("memory (MB)", [](const Result& r) { return fmt(double(r.memory.total) / 1e6, 1); }, none);
  std::printf("%-22s", "ratio of mean fps");
  for (const Result& r : rs) {
    const std::string v = r.paper ? fmt(r.mean_fps / r.paper->mean_fps, 1) + "x" : "-";
    std::printf(" | %*s %*s", w, v.c_str(), w, "");
  }
  std::printf("\n\n");
  if (blocks)
    std::printf("(blocks of %ld steps, one synchronisation each: a block's fps is its steps over "
                "its time)\n", rs[0].sync_every);
  for (const Result& r : rs)
    std::printf("%s: spawned %ld, deleted %ld, refused spawns %ld\n", r.scene.c_str(), r.spawned,
                r.deleted, r.refused);
}

}  // namespace

int cmd_bench(const Args& a) {
  if (a.has("help")) {
    std::fputs(
        "usage: swsph bench [SCENE...] [--backend cpu|cuda|auto] [--steps N] [--warmup W]\n"
        "                   [--sync-every K] [--json FILE]\n"
        "  Runs each scene (default: the paper's five, scenes/paper_scene1..5.json, or\n"
        "  $SWSPH_SCENES_DIR) for N steps (default: the scene's \"steps\") after W untimed\n"
        "  warm-up steps (default 20) and prints the paper's Table 2 with ours beside it.\n"
        "  --sync-every K reads the counters (and so waits for a GPU) once every K steps\n"
        "  (default 1: every step, as the paper's per-step times).\n",
        stdout);
    return 0;
  }
  const std::string backend = a.get("backend", "auto");
  if (backend != "cpu" && backend != "cuda" && backend != "auto")
    throw std::runtime_error("--backend: '" + backend + "' is not one of cpu, cuda, auto");
  const long steps = a.get_long("steps", 0, 1, 100000000);
  const long warmup = a.get_long("warmup", 20, 0, 100000000);
  const long sync_every = a.get_long("sync-every", 1, 1, 100000000);
  std::vector<std::string> paths;
  if (a.positional.empty()) {
    for (const PaperRow& r : kPaper) paths.push_back(resolve_scene(std::string("paper_") + r.key));
  } else {
    for (const std::string& p : a.positional) paths.push_back(resolve_scene(p));
  }

  const double load_before = load_average();
  std::vector<Result> rs;
  for (const std::string& p : paths) {
    std::fprintf(stderr, "bench: %s ...\n", p.c_str());
    rs.push_back(bench_one(p, backend, steps, warmup, sync_every));
  }

  const unsigned cores = std::thread::hardware_concurrency();
  const std::string cpu = cpu_model();
  bool gpu = false;
  std::string gpu_name;
  for (const Result& r : rs)
    if (r.backend != "cpu") {
      gpu = true;
      gpu_name = r.device;
    }
  std::string machine = cpu + ", " + std::to_string(cores) + " cores";
  if (!rs.empty() && rs.front().backend == "cpu") machine += "; backend cpu: " + rs.front().device;
  if (gpu) machine += "; GPU " + gpu_name;
  const double load_after = load_average();
  if (load_before >= 0)
    machine += "; load average " + fmt(load_before, 2) + " before, " + fmt(load_after, 2) + " after";
  print_table(rs, machine);

  if (a.has("json")) {
    nlohmann::json j;
    j["machine"] = {{"cpu", cpu}, {"cores", cores}};
    if (gpu) j["machine"]["gpu"] = gpu_name;
    if (load_before >= 0) j["machine"]["load_average"] = {load_before, load_after};
    j["paper_machine"] = kPaperMachine;
    j["scenes"] = nlohmann::json::array();
    for (const Result& r : rs) {
      nlohmann::json e = {{"scene", r.scene},
                          {"backend", r.backend},
                          {"device", r.device},
                          {"steps", r.steps},
                          {"mean_fps", r.mean_fps},
                          {"slowest_step_fps", r.slowest_step_fps},
                          {"particles_2d", r.particles_2d},
                          {"max_particles_3d", r.max_particles_3d},
                          {"spawned", r.spawned},
                          {"deleted", r.deleted},
                          {"refused_spawns", r.refused},
                          {"sync_every", r.sync_every},
                          {"memory", {{"bytes_per_2d_particle", r.memory.bytes_per_2d},
                                      {"bytes_per_3d_capacity", r.memory.bytes_per_3d},
                                      {"grids_bytes", r.memory.grids},
                                      {"other_bytes", r.memory.other},
                                      {"total_bytes", r.memory.total}}}};
      if (r.paper) {
        e["paper_mean_fps"] = r.paper->mean_fps;
        e["paper_slowest_step_fps"] = r.paper->slowest_step_fps;
        e["paper_particles_2d"] = r.paper->particles_2d;
        e["paper_max_particles_3d"] = r.paper->max_particles_3d;
        e["ratio"] = r.mean_fps / r.paper->mean_fps;
      } else {
        e["paper_mean_fps"] = nullptr;
        e["ratio"] = nullptr;
      }
      j["scenes"].push_back(e);
    }
    const std::string file = a.get("json");
    std::ofstream f(file);
    if (!f) throw std::runtime_error("--json: cannot write '" + file + "'");
    f << j.dump(2) << "\n";
    std::printf("wrote %s\n", file.c_str());
  }
  return 0;
}

}  // namespace swsph_cli
