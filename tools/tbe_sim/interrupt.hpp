// SIGINT and SIGTERM (Ctrl-C; Slurm at a time limit) during a long command: while an
// InterruptScope lives, the handlers only record the signal; the command asks interrupted() in
// every loop (between jobs, and within a running episode after each of its iterations), keeps
// what is done and exits 128 + the signal with one line (interruption()).
#pragma once

#include <string>

#include "errors.hpp"

namespace tbe::cli {

class InterruptScope {
 public:
  InterruptScope();   // installs the handlers (and forgets an earlier signal)
  ~InterruptScope();  // restores the previous handlers
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
};

// The signal received inside the current InterruptScope, 0 if none.
[[nodiscard]] int interrupted() noexcept;

// The exit of a command stopped by the signal interrupted() reports: status 128 + the signal,
// the line "interrupted by SIGTERM: <what>".
[[nodiscard]] CommandExit interruption(const std::string& what);

// Throws interruption(what()) once a signal came; `what` is only called then.
template <class What>
void stop_if_interrupted(const What& what) {
  if (interrupted() != 0) throw interruption(what());
}

}  // namespace tbe::cli
