// The table of knobs on the command line: a subcommand's flags for some of its keys (a key's `_`
// becomes `-`: max_iterations -> --max-iterations), each with its doc, unit, domain and default
// in --help and checked as the YAML loader checks the key, plus --set KEY=VALUE for every key of
// the table. What is given overrides the --config file; what is not keeps the file's value (or
// the default without a file).
#pragma once

#include <deque>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "tbe/sim/simulated_config.hpp"

namespace tbe::cli {

class KnobFlags {
 public:
  // Adds the flags of `keys` (rows of tbe::simulated_knobs; a pair names the flag itself, e.g.
  // {"planning_dt", "--dt,--planning-dt"}), --set and --config to `cmd`. Keep the object where it
  // is until the command has run (the flags write into it).
  KnobFlags(CLI::App& cmd, const std::vector<std::pair<std::string_view, std::string>>& keys);

  // The --config file (if given) with the flags given on top, validated. InputError for a bad
  // file or a bad combination.
  [[nodiscard]] SimulatedEpisodeConfig config() const;
  [[nodiscard]] const std::string& config_file() const { return config_file_; }
  // The --set KEY=VALUE settings given, as YAML lines ("key: value\n"), in order.
  [[nodiscard]] std::string settings_yaml() const;

 private:
  struct Flag {
    std::string_view key;
    std::string text;
    CLI::Option* option = nullptr;
  };
  std::deque<Flag> flags_;  // stable addresses: CLI11 writes into `text`
  std::vector<std::string> sets_;
  std::string config_file_;
};

// The flag of a key ("max_iterations" -> "--max-iterations").
std::string flag_of(std::string_view key);

}  // namespace tbe::cli
