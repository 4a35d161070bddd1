// Errors of the command line itself (bad flags, bad JSON on stdin): main prints one line and
// exits with status 2, like it does for the engine's tbe::Error.
#pragma once

#include <stdexcept>

namespace tbe::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace tbe::cli
