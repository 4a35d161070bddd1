// `tbe_sim config example`: every key of the --config file at its default, from the table of
// knobs (tools/example_config.yaml is its output; a test compares the two).
#pragma once

#include <CLI/CLI.hpp>

namespace tbe::cli {

CLI::App* add_config_command(CLI::App& app);

}  // namespace tbe::cli
