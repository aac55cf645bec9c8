// A seeded mutation fuzzer over the scene reader and setup (docs/testing.md, "Fuzzing").
//
// Inputs: the scene files given on the command line (directories are read whole): the paper's
// scenes and tests/fuzz/corpus, which holds the inputs that once found bugs. Each case is a
// mutation of one of them (numbers set to extremes or just outside their ranges, wrong types,
// keys removed or repeated, bodies duplicated, parameters from the table at and past their
// bounds, truncated or corrupted text). It runs in a child process: parse_scene, then, for an
// accepted scene, a CPU solver, prime and three steps. The case passes when the scene is refused
// with swsph::Error or runs with finite state; it fails on a crash (any signal, a sanitizer
// report), an exception of any other type, a non-finite position, velocity or depth, or a
// time-out. Failing inputs are written to --out and the program exits 1.
//
// Scenes whose lattice would exceed --max-lattice points (2D plus 3D) are skipped (counted): the
// fuzzer looks for wrong answers to small inputs, the refusals of huge ones have their own tests.
#include <fcntl.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "core/setup.h"
#include "swsph/swsph.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Options {
  std::vector<std::string> inputs;
  double seconds = 60.0;
  unsigned seed = 1;
  double case_timeout = 30.0;
  double max_lattice = 2.0e5;
  int steps = 3;
  std::string out = "fuzz-failures";
};

std::string read_file(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// ---- mutations ----

using Rng = std::mt19937_64;

// Every value of a JSON tree, by pointer, for picking one at random.
void collect(json& j, std::vector<json*>& out) {
  out.push_back(&j);
  if (j.is_object() || j.is_array())
    for (auto& v : j) collect(v, out);
}

double pick_number(Rng& r, double old) {
  static const double table[] = {0.0,   -1.0,  1.0,     1e-30, 1e-7,   1e-6,   1e-3, 0.5,
                                 2.0,   100.0, 1e4,     1e6,   9.9e5,  -9.9e5, 1e7,  1e39,
                                 -1e39, 3e38,  2147483648.0, 1.8446744073709552e19, 1e300};
  std::uniform_int_distribution<int> k(0, int(sizeof table / sizeof table[0]) + 5);
  const int i = k(r);
  switch (i - int(sizeof table / sizeof table[0])) {
    case 0: return old * 2.0;
    case 1: return old * 0.5;
    case 2: return -old;
    case 3: return old * 1000.0;
    case 4: return std::nextafter(old, 1e300);
    case 5: return old + 1.0;
    default: return table[i];
  }
}

json pick_wrong_type(Rng& r) {
  switch (std::uniform_int_distribution<int>(0, 6)(r)) {
    case 0: return "text";
    case 1: return true;
    case 2: return nullptr;
    case 3: return json::array();
    case 4: return json::object();
    case 5: return json::array({1, 2});
    default: return json::array({1, 2, 3, 4});
  }
}

void mutate_tree(json& root, Rng& r) {
  std::vector<json*> all;
  collect(root, all);
  json& v = *all[std::uniform_int_distribution<size_t>(0, all.size() - 1)(r)];
  switch (std::uniform_int_distribution<int>(0, 5)(r)) {
    case 0:
    case 1:  // a number to an extreme
      if (v.is_number()) v = pick_number(r, v.get<double>());
      else if (!v.is_object() && !v.is_array()) v = pick_wrong_type(r);
      break;
    case 2:  // a wrong type
      v = pick_wrong_type(r);
      break;
    case 3:  // remove a key or element
      if (v.is_object() && !v.empty()) {
        auto it = v.begin();
        std::advance(it, std::uniform_int_distribution<size_t>(0, v.size() - 1)(r));
        v.erase(it.key());
      } else if (v.is_array() && !v.empty()) {
        v.erase(std::uniform_int_distribution<size_t>(0, v.size() - 1)(r));
      }
      break;
    case 4:  // repeat an element (more bodies, regions, bumps)
      if (v.is_array() && !v.empty()) {
        const json e = v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(r)];
        const int n = std::uniform_int_distribution<int>(1, 40)(r);
        for (int k = 0; k < n; ++k) v.push_back(e);
      }
      break;
    default: {  // a parameter from the table at, inside or past its bounds
      const auto& t = swsph::params_table();
      const swsph::ParamInfo& p = t[std::uniform_int_distribution<size_t>(0, t.size() - 1)(r)];
      json& params = root["params"];
      if (!params.is_object()) params = json::object();
      if (p.type == swsph::ParamInfo::Type::Choice) {
        params[p.name] = std::uniform_int_distribution<int>(0, 3)(r) ? json(p.choices[0]) : json("none");
      } else if (p.type == swsph::ParamInfo::Type::Bool) {
        params[p.name] = std::uniform_int_distribution<int>(0, 1)(r) == 1;
      } else {
        const double span = p.max - p.min;
        const double c[] = {p.min, p.max, p.min - 1e-3 * (span + 1), p.max * (1 + 1e-6) + 1e-9,
                            p.def, 0.5 * (p.min + p.max), p.min + 1e-6 * span};
        double x = c[std::uniform_int_distribution<int>(0, 6)(r)];
        if (p.type == swsph::ParamInfo::Type::Int) x = std::floor(x);
        params[p.name] = x;
      }
    }
  }
}

std::string mutate_text(std::string s, Rng& r) {
  if (s.empty()) return s;
  const size_t at = std::uniform_int_distribution<size_t>(0, s.size() - 1)(r);
  switch (std::uniform_int_distribution<int>(0, 3)(r)) {
    case 0: return s.substr(0, at);  // truncated
    case 1: s[at] = char(std::uniform_int_distribution<int>(0, 255)(r)); return s;
    case 2: s.insert(at, 1, "{}[],:\"0e-\\"[std::uniform_int_distribution<int>(0, 10)(r)]); return s;
    default: s.erase(at, std::uniform_int_distribution<size_t>(1, 16)(r)); return s;
  }
}

std::string make_case(const std::string& seed_text, Rng& r) {
  json j = json::parse(seed_text, nullptr, false);
  if (j.is_discarded() || std::uniform_int_distribution<int>(0, 9)(r) == 0)
    return mutate_text(seed_text, r);
  const int n = std::uniform_int_distribution<int>(1, 4)(r);
  for (int k = 0; k < n; ++k) mutate_tree(j, r);
  return j.dump(1);
}

// ---- one case, in a child process ----

// Lattice points the scene would fill: 2D over the domain, 3D over the bodies' boxes.
double lattice_estimate(const swsph::Scene& s) {
  const auto& p = s.params;
  const double ex = double(s.domain_max[0]) - s.domain_min[0];
  const double ez = double(s.domain_max[2]) - s.domain_min[2];
  double n = (ex / p.spacing_2d + 8) * (ez / p.spacing_2d + 8);
  for (const swsph::Water3D& w : s.water_3d) {
    double v;
    if (w.shape == swsph::Water3D::Shape::Block)
      v = std::fabs((double(w.max[0]) - w.min[0]) * (double(w.max[1]) - w.min[1]) *
                    (double(w.max[2]) - w.min[2]));
    else
      v = 8.0 * double(w.radius) * w.radius * w.radius;
    n += v / (double(p.spacing_3d) * p.spacing_3d * p.spacing_3d);
  }
  return n + double(p.max_particles_3d) / 8 + double(p.max_ghosts) / 8;
}

bool finite_all(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

enum Exit : int { kOk = 0, kRefused = 10, kSkipped = 11, kNonFinite = 12, kOtherException = 13, kLeak = 14 };

int run_case(const std::string& text, const std::string& origin, const Options& o) {
  try {
    // relative files (height maps) resolve beside the seed's file
    swsph::Scene s = swsph::parse_scene(text, origin);
    // the checks that refuse huge inputs by name run before the size skip
    swsph::validate_scene(s);
    (void)swsph::make_sim_const(s);
    if (lattice_estimate(s) > o.max_lattice) return kSkipped;
    swsph::Solver solver(s, "cpu");
    for (int k = 0; k < o.steps; ++k) solver.step();
    const swsph::Snapshot n = solver.snapshot();
    for (const auto* v : {&n.x2, &n.y2, &n.z2, &n.vx2, &n.vz2, &n.depth2, &n.mass2, &n.x3, &n.y3,
                          &n.z3, &n.vx3, &n.vy3, &n.vz3, &n.xg, &n.yg, &n.zg})
      if (!finite_all(*v)) return kNonFinite;
    return kOk;
  } catch (const swsph::Error&) {
    return kRefused;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: exception %s: %s\n", typeid(e).name(), e.what());
    return kOtherException;
  } catch (...) {
    return kOtherException;
  }
}

struct Outcome {
  int code;        // child exit code, or -signal
  bool timed_out;
};

Outcome run_isolated(const std::string& text, const std::string& origin, const Options& o) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    const int fd = open("/dev/null", O_WRONLY);
    if (fd >= 0 && !std::getenv("SWSPH_FUZZ_VERBOSE")) dup2(fd, 1);  // keep stderr (reports)
    const int code = run_case(text, origin, o);
#if defined(__SANITIZE_ADDRESS__)
    if (__lsan_do_recoverable_leak_check() != 0) _exit(kLeak);  // _exit skips LeakSanitizer's own check
#endif
    _exit(code);
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int st = 0;
    const pid_t w = waitpid(pid, &st, WNOHANG);
    if (w == pid) {
      if (WIFSIGNALED(st)) return {-WTERMSIG(st), false};
      return {WEXITSTATUS(st), false};
    }
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > o.case_timeout) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      return {0, true};
    }
    usleep(2000);
  }
}

bool parse_args(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--seconds") o.seconds = std::stod(value());
    else if (a == "--seed") o.seed = unsigned(std::stoul(value()));
    else if (a == "--timeout") o.case_timeout = std::stod(value());
    else if (a == "--max-lattice") o.max_lattice = std::stod(value());
    else if (a == "--out") o.out = value();
    else if (a.rfind("--", 0) == 0) throw std::runtime_error("unknown option " + a);
    else o.inputs.push_back(a);
  }
  return !o.inputs.empty();
}

}  // namespace

int main(int argc, char** argv) try {
  Options o;
  try {
    if (!parse_args(argc, argv, o)) {
      std::fprintf(stderr,
                   "usage: fuzz_scenes SCENE_OR_DIR... [--seconds S] [--seed N] [--timeout S] "
                   "[--max-lattice N] [--out DIR]\n");
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_scenes: %s\n", e.what());
    return 2;
  }
  std::vector<std::pair<std::string, std::string>> seeds;  // path, text
  for (const std::string& in : o.inputs) {
    if (fs::is_directory(in)) {
      std::vector<std::string> files;
      for (const auto& e : fs::directory_iterator(in))
        if (e.path().extension() == ".json") files.push_back(e.path().string());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) seeds.push_back({f, read_file(f)});
    } else {
      seeds.push_back({in, read_file(in)});
    }
  }
  if (seeds.empty()) {
    std::fprintf(stderr, "fuzz_scenes: no .json inputs\n");
    return 2;
  }
  Rng rng(o.seed);
  long cases = 0, ok = 0, refused = 0, skipped = 0, failed = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto report = [&](const std::string& text, const std::string& why, const std::string& from) {
    ++failed;
    fs::create_directories(o.out);
    const std::string path = o.out + "/failure_" + std::to_string(failed) + ".json";
    std::ofstream(path, std::ios::binary) << text;
    std::fprintf(stderr, "fuzz_scenes: FAIL (%s) on a mutation of %s, input written to %s\n",
                 why.c_str(), from.c_str(), path.c_str());
  };
  // the seeds themselves first, then mutations until the time is up
  size_t k = 0;
  while (k < seeds.size() || elapsed() < o.seconds) {
    const auto& seed = seeds[k < seeds.size() ? k : std::uniform_int_distribution<size_t>(0, seeds.size() - 1)(rng)];
    const std::string text = k < seeds.size() ? seed.second : make_case(seed.second, rng);
    ++k;
    ++cases;
    const Outcome r = run_isolated(text, seed.first, o);
    if (r.timed_out) report(text, "no result within " + std::to_string(int(o.case_timeout)) + " s", seed.first);
    else if (r.code < 0) report(text, std::string("signal ") + strsignal(-r.code), seed.first);
    else if (r.code == kOk) ++ok;
    else if (r.code == kRefused) ++refused;
    else if (r.code == kSkipped) ++skipped;
    else if (r.code == kNonFinite) report(text, "non-finite state after stepping", seed.first);
    else if (r.code == kOtherException) report(text, "an exception other than swsph::Error", seed.first);
    else if (r.code == kLeak) report(text, "a memory leak (LeakSanitizer)", seed.first);
    else report(text, "exit code " + std::to_string(r.code) + " (a sanitizer report?)", seed.first);
  }
  std::printf("fuzz_scenes: %ld cases in %.1f s (seed %u): %ld ran, %ld refused by name, %ld skipped "
              "as too large, %ld failed\n",
              cases, elapsed(), o.seed, ok, refused, skipped, failed);
  return failed ? 1 : 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "fuzz_scenes: %s\n", e.what());
  return 2;
}
