// SIGINT and SIGTERM (Ctrl-C; Slurm at a time limit) during a long command: while an
// InterruptScope lives, the handlers only record the signal; the command asks interrupted()
// between jobs, lets the running ones finish, keeps what is done and exits 128 + the signal.
#pragma once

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

}  // namespace tbe::cli
