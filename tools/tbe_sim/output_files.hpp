// Output files of tbe_sim: every file is written to a temporary sibling and renamed into place,
// so a failed or interrupted run never leaves a half-written output behind.
#pragma once

#include <filesystem>
#include <string>

namespace tbe::cli {

// Writes `content` to `path` atomically (temporary file in the same directory, fsync, rename).
// Throws UsageError naming the path if it cannot be written.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

// Checks, before any work, that `file` can be written later: its directory exists and is
// writable and `file` is not a directory. Throws UsageError naming the problem.
void check_output_file(const std::filesystem::path& file);

// Creates `dir` (and parents) if needed; throws UsageError if it is not a writable directory.
void ensure_output_dir(const std::filesystem::path& dir);

// Runs `/usr/bin/python3 <tools>/<script> <dir>` to draw a figure if Debian's python3 with
// matplotlib is present; returns false (and draws nothing) otherwise. Never throws.
bool run_plot_script(const std::string& script, const std::filesystem::path& dir);

}  // namespace tbe::cli
