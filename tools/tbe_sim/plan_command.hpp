// `tbe_sim plan`: one planning iteration from the paper's prior on a scene, for benchmarking
// planning latency and for scripting.
#pragma once

#include <CLI/CLI.hpp>

namespace tbe::cli {

// Registers `plan` on `app`; it runs as a callback inside app.parse() and prints its result.
CLI::App* add_plan_command(CLI::App& app);

}  // namespace tbe::cli
