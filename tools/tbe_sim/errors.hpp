// Errors of the command line itself (bad flags, bad JSON on stdin): main prints one line and
// exits with status 2, like it does for the engine's tbe::Error; and the other statuses it ends
// with.
#pragma once

#include <stdexcept>
#include <string>

namespace tbe::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An output that could not be written although it was checked beforehand: a full disk, a
// quota, an I/O error, a closed standard output. main prints one line and exits kExitOutput.
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
inline constexpr int kExitOutput = 5;

// Exit status of an experiment that finished but some of whose episodes raised an error (each
// is a row with its message in grasp.csv's error column).
inline constexpr int kExitErrored = 4;

// A command that ends with a given exit status and one line on stderr (empty: none): an
// interrupted sweep (128 + the signal), a sweep with errored episodes (kExitErrored).
struct CommandExit {
  int status;
  std::string message;
};

}  // namespace tbe::cli
