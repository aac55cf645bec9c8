// Soak run (a benchmark, not a CI test): each scene for many steps on one backend, checked every
// K steps for non-finite state, mass lost or gained in the conserving mode, particles outside the
// domain, counters that go back, and a 2D count that changes. Prints a table and writes JSON.
//
//   soak [SCENE...] [--backend cpu|cuda] [--steps N] [--check-every K] [--mass-tol R] [--json F]
//
// Default scenes: the paper's five (SWSPH_SOURCE_DIR/scenes/paper_sceneN.json). The mass is
// summed in double over the host copy: sum of the 2D masses plus n3 m3D, against the first
// check's. Exit status 1 when any check failed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "swsph/swsph.hpp"

namespace {

struct Options {
  std::vector<std::string> scenes;
  std::string backend = "cpu";
  long steps = 10000;
  long every = 1000;
  double mass_tol = 1e-6;
  std::string json_path;
};

struct Result {
  std::string scene;
  long steps = 0;
  double seconds = 0;
  double worst_mass_drift = 0;  // relative
  long n2 = 0, min_n3 = -1, max_n3 = 0;
  long spawned = 0, deleted = 0, refused = 0, ghosts_dropped = 0;
  std::vector<std::string> failures;
};

bool finite_all(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

double mass_of(const swsph::Snapshot& s, double m3) {
  double m = 0.0;
  for (float v : s.mass2) m += v;
  return m + double(s.x3.size()) * m3;
}

// Particles outside the domain's walls (2D in x, z; 3D in x, y, z), with a tolerance of a
// thousandth of the spacing.
long outside(const swsph::Snapshot& s, const swsph::Scene& sc) {
  const float e2 = 1e-3f * sc.params.spacing_2d, e3 = 1e-3f * sc.params.spacing_3d;
  long n = 0;
  for (size_t i = 0; i < s.x2.size(); ++i)
    n += s.x2[i] < sc.domain_min[0] - e2 || s.x2[i] > sc.domain_max[0] + e2 ||
         s.z2[i] < sc.domain_min[2] - e2 || s.z2[i] > sc.domain_max[2] + e2;
  for (size_t i = 0; i < s.x3.size(); ++i)
    n += s.x3[i] < sc.domain_min[0] - e3 || s.x3[i] > sc.domain_max[0] + e3 ||
         s.y3[i] < sc.domain_min[1] - e3 || s.y3[i] > sc.domain_max[1] + e3 ||
         s.z3[i] < sc.domain_min[2] - e3 || s.z3[i] > sc.domain_max[2] + e3;
  return n;
}

Result soak(const std::string& path, const Options& o) {
  swsph::Scene scene = swsph::load_scene(path);
  scene.params.mass_mode = swsph::MassMode::Conserve;
  swsph::Solver solver(scene, o.backend);
  Result r;
  r.scene = scene.name;
  const double m3 = scene.params.mass_3d();
  swsph::Snapshot s = solver.snapshot();
  const double m0 = mass_of(s, m3);
  r.n2 = long(s.x2.size());
  swsph::Counters last = solver.counters();
  auto fail = [&](const std::string& what) {
    if (r.failures.size() < 20) r.failures.push_back("step " + std::to_string(solver.steps()) + ": " + what);
  };
  const auto t0 = std::chrono::steady_clock::now();
  double sim_seconds = 0.0;
  for (long done = 0; done < o.steps;) {
    const long n = std::min(o.every, o.steps - done);
    const auto a = std::chrono::steady_clock::now();
    solver.run(int(n));
    const swsph::Counters k = solver.counters();  // synchronises a GPU
    sim_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    done += n;
    s = solver.snapshot();
    for (const auto* v : {&s.x2, &s.y2, &s.z2, &s.vx2, &s.vz2, &s.depth2, &s.mass2, &s.x3, &s.y3,
                          &s.z3, &s.vx3, &s.vy3, &s.vz3, &s.xg, &s.yg, &s.zg})
      if (!finite_all(*v)) {
        fail("non-finite values");
        break;
      }
    const double drift = std::fabs(mass_of(s, m3) - m0) / m0;
    r.worst_mass_drift = std::max(r.worst_mass_drift, drift);
    if (drift > o.mass_tol) fail("mass drift " + std::to_string(drift));
    if (const long out = outside(s, scene)) fail(std::to_string(out) + " particles outside the domain");
    if (long(s.x2.size()) != r.n2) fail("2D count changed");
    if (k.spawned < last.spawned || k.deleted < last.deleted || k.refused_spawns < last.refused_spawns ||
        k.ghosts_dropped < last.ghosts_dropped)
      fail("a cumulative counter went back");
    if (k.n3d != long(s.x3.size())) fail("counters and snapshot disagree on the 3D count");
    last = k;
    r.min_n3 = r.min_n3 < 0 ? k.n3d : std::min(r.min_n3, k.n3d);
    r.max_n3 = std::max(r.max_n3, k.n3d);
  }
  r.steps = o.steps;
  r.seconds = sim_seconds;
  r.spawned = last.spawned;
  r.deleted = last.deleted;
  r.refused = last.refused_spawns;
  r.ghosts_dropped = last.ghosts_dropped;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%-14s %8ld steps  %8.1f steps/s (%.0f s with checks)  mass drift %.2e  3D %ld..%ld  "
              "spawned %ld deleted %ld refused %ld  %s\n",
              r.scene.c_str(), r.steps, double(r.steps) / r.seconds, wall, r.worst_mass_drift,
              r.min_n3, r.max_n3, r.spawned, r.deleted, r.refused,
              r.failures.empty() ? "ok" : "FAILED");
  for (const auto& f : r.failures) std::printf("    %s\n", f.c_str());
  std::fflush(stdout);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
        return argv[++i];
      };
      if (a == "--backend") o.backend = value();
      else if (a == "--steps") o.steps = std::stol(value());
      else if (a == "--check-every") o.every = std::stol(value());
      else if (a == "--mass-tol") o.mass_tol = std::stod(value());
      else if (a == "--json") o.json_path = value();
      else if (a.rfind("--", 0) == 0) throw std::runtime_error("unknown option " + a);
      else o.scenes.push_back(a);
    }
    if (o.steps <= 0 || o.every <= 0) throw std::runtime_error("--steps and --check-every must be positive");
    if (o.scenes.empty()) {
      const char* env = std::getenv("SWSPH_SOURCE_DIR");
      const std::string dir = std::string(env && *env ? env : SWSPH_SOURCE_DIR) + "/scenes/";
      for (int k = 1; k <= 5; ++k) o.scenes.push_back(dir + "paper_scene" + std::to_string(k) + ".json");
    }
    std::string backend, device;
    {  // names only; its buffers are freed before the soak
      swsph::Solver probe(swsph::load_scene(o.scenes.front()), o.backend);
      backend = probe.backend_name();
      device = probe.device_name();
    }
    std::printf("soak: backend %s on %s, %ld steps per scene, checked every %ld\n",
                backend.c_str(), device.c_str(), o.steps, o.every);
    nlohmann::json out = {{"backend", backend}, {"device", device},
                          {"steps", o.steps}, {"check_every", o.every}, {"mass_tol", o.mass_tol},
                          {"scenes", nlohmann::json::array()}};
    bool ok = true;
    for (const std::string& p : o.scenes) {
      const Result r = soak(p, o);
      ok &= r.failures.empty();
      out["scenes"].push_back({{"scene", r.scene}, {"steps", r.steps}, {"seconds", r.seconds},
                               {"steps_per_second", double(r.steps) / r.seconds},
                               {"worst_mass_drift", r.worst_mass_drift}, {"n2", r.n2},
                               {"min_n3", r.min_n3}, {"max_n3", r.max_n3}, {"spawned", r.spawned},
                               {"deleted", r.deleted}, {"refused_spawns", r.refused},
                               {"ghosts_dropped", r.ghosts_dropped}, {"failures", r.failures}});
    }
    if (!o.json_path.empty()) std::ofstream(o.json_path) << out.dump(2) << "\n";
    std::printf("soak: %s\n", ok ? "every check passed" : "CHECKS FAILED");
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak: %s\n", e.what());
    return 2;
  }
}
