// Shared helpers of the command-line program.
#pragma once
#include <string>
#include <vector>

namespace swsph_cli {

struct Args {
  std::vector<std::string> positional;
  std::vector<std::pair<std::string, std::string>> options;  // --name value (value "" for flags)
  bool has(const std::string& name) const;
  std::string get(const std::string& name, const std::string& def = "") const;
  long get_long(const std::string& name, long def, long lo, long hi) const;
};

// Parses argv[first..]; `flags` are options without a value. Throws std::runtime_error.
Args parse_args(int argc, char** argv, int first, const std::vector<std::string>& valued,
                const std::vector<std::string>& flags);

// The candidate nearest to `word` within edit distance 2, "" when none is that near.
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

int cmd_run(const Args& a);
int cmd_bench(const Args& a);

}  // namespace swsph_cli
