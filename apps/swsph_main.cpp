// swsph: the command-line program. `swsph --help` lists the commands.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "cli.h"
#include "swsph/swsph.hpp"

namespace swsph_cli {

bool Args::has(const std::string& n) const {
  for (const auto& o : options)
    if (o.first == n) return true;
  return false;
}
std::string Args::get(const std::string& n, const std::string& def) const {
  for (const auto& o : options)
    if (o.first == n) return o.second;
  return def;
}
long Args::get_long(const std::string& n, long def, long lo, long hi) const {
  if (!has(n)) return def;
  const std::string v = get(n);
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || !(std::isdigit((unsigned char)v[0]) || v[0] == '-'))
    throw std::runtime_error("--" + n + ": expected an integer, got '" + v + "'");
  if (x < lo || x > hi)
    throw std::runtime_error("--" + n + ": " + v + " is out of range [" + std::to_string(lo) +
                             ", " + std::to_string(hi) + "]");
  return x;
}

// The candidate within edit distance 2 of `word` (the nearest; "" when none is that near).
std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = 3;
  for (const std::string& c : candidates) {
    std::vector<size_t> row(c.size() + 1);
    for (size_t j = 0; j <= c.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= word.size(); ++i) {
      size_t diag = row[0];
      row[0] = i;
      for (size_t j = 1; j <= c.size(); ++j) {
        const size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (word[i - 1] == c[j - 1] ? 0 : 1)});
        diag = up;
      }
    }
    if (row[c.size()] < best_d) {
      best_d = row[c.size()];
      best = c;
    }
  }
  return best;
}

Args parse_args(int argc, char** argv, int first, const std::vector<std::string>& valued,
                const std::vector<std::string>& flags) {
  Args a;
  for (int i = first; i < argc; ++i) {
    std::string s = argv[i];
    if (s == "-h") s = "--help";
    if (s.rfind("--", 0) == 0) {
      std::string name = s.substr(2), value;
      const auto eq = name.find('=');
      bool inline_value = false;
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        inline_value = true;
      }
      bool is_valued = false, is_flag = false;
      for (const auto& v : valued) is_valued |= v == name;
      for (const auto& f : flags) is_flag |= f == name;
      if (!is_valued && !is_flag) {
        std::vector<std::string> all = valued;
        all.insert(all.end(), flags.begin(), flags.end());
        const std::string near = closest(name, all);
        throw std::runtime_error("unknown option --" + name +
                                 (near.empty() ? "" : " (did you mean --" + near + "?)"));
      }
      if (is_flag && inline_value)
        throw std::runtime_error("--" + name + " takes no value (got '" + value + "')");
      if (is_valued && !inline_value) {
        if (i + 1 >= argc) throw std::runtime_error("--" + name + " needs a value");
        value = argv[++i];
      }
      a.options.push_back({name, value});
    } else {
      a.positional.push_back(s);
    }
  }
  return a;
}

}  // namespace swsph_cli

static const char* kUsage =
    "swsph: fast water simulation (2D SPH shallow water + 3D Position Based Fluids)\n"
    "\n"
    "usage:\n"
    "  swsph run SCENE [--backend cpu|cuda|auto] [--steps N] [--out DIR] [--export-every K]\n"
    "                  [--ghosts] [--render DIR] [--mesh obj|ply] [--quiet]\n"
    "      simulate a scene file, write frames as binary PLY into DIR (default: no export)\n"
    "  swsph bench [SCENE...] [--backend B] [--steps N] [--json FILE]\n"
    "      the paper's Table 2 (steps per second), ours beside the paper's\n"
    "  swsph params      print every parameter: name, unit, default, range, description\n"
    "  swsph backends    list the backends usable on this machine\n"
    "  swsph --version   the version of swsph and the backends this build holds\n"
    "  swsph --help      this text (swsph COMMAND --help: that command's options)\n";

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (cmd == "--version" || cmd == "version") {
      std::cout << "swsph " << SWSPH_VERSION << "\n";
      for (const auto& b : swsph::available_backends()) std::cout << "backend " << b << "\n";
      return 0;
    }
    if (cmd == "params") {
      std::cout << swsph::params_help();
      return 0;
    }
    if (cmd == "backends") {
      for (const auto& b : swsph::available_backends()) std::cout << b << "\n";
      const std::string why = swsph::cuda_unavailable_reason();
      if (!why.empty()) std::cout << "(cuda: " << why << ")\n";
      return 0;
    }
    if (cmd == "run") {
      return swsph_cli::cmd_run(swsph_cli::parse_args(
          argc, argv, 2, {"backend", "steps", "out", "format", "export-every", "render", "mesh"},
          {"ghosts", "quiet", "help"}));
    }
    if (cmd == "bench") {
      return swsph_cli::cmd_bench(
          swsph_cli::parse_args(argc, argv, 2, {"backend", "steps", "json", "warmup", "sync-every"}, {"help"}));
    }
    const std::string near =
        swsph_cli::closest(cmd, {"run", "bench", "params", "backends", "--version", "--help"});
    std::fprintf(stderr, "swsph: unknown command '%s'%s (try swsph --help)\n", cmd.c_str(),
                 near.empty() ? "" : (" (did you mean '" + near + "'?)").c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swsph: error: %s\n", e.what());
    return 1;
  }
}
