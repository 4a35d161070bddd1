// Runs a command line as a subprocess with a given stdin, capturing stdout, stderr and the exit
// status, with a wall-clock limit. For the command-line tests in tests/tools.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace tbe::test {

struct ProcessResult {
  int status = -1;  // exit status, or 128 + signal, or -1 if it timed out
  bool timed_out = false;
  std::string out;
  std::string err;
};

// argv[0] is the executable path. `cwd` empty: inherit.
ProcessResult run_process(const std::vector<std::string>& argv, const std::string& input = "",
                          double timeout_s = 10.0, const std::string& cwd = "");

// The same, and sends `signo` to the process (by its PID) once, as soon as `when()` returns
// true (asked every 20 ms while it runs); `signalled` tells whether it was sent.
ProcessResult run_process_signalled(const std::vector<std::string>& argv, double timeout_s,
                                    const std::function<bool()>& when, int signo, bool& signalled);

// Number of lines in s (a final line without '\n' counts).
int count_lines(const std::string& s);

}  // namespace tbe::test
