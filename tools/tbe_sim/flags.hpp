// Checks of flag values that CLI11 does not make itself.
#pragma once

#include <CLI/CLI.hpp>

namespace tbe::cli {

// A random seed: 1 to 20 decimal digits, at most 2^64 - 1 (no sign, no wrap, no clamp).
CLI::Validator seed_check();

}  // namespace tbe::cli
