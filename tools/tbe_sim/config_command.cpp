#include "config_command.hpp"

#include <fmt/core.h>

#include "tbe/sim/simulated_config.hpp"

namespace tbe::cli {

CLI::App* add_config_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("config", "the --config file's keys");
  cmd->require_subcommand(1);
  CLI::App* example = cmd->add_subcommand(
      "example", "print every key at its default, with its doc, unit and range, as YAML");
  example->callback([] { fmt::print("{}", example_config()); });
  return cmd;
}

}  // namespace tbe::cli
