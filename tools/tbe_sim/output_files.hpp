// Output files of tbe_sim. Whole files are written to a temporary sibling and renamed into place,
// so a failed or interrupted run never leaves a half-written output behind; a log is written line
// by line as the run goes. No output replaces anything but a regular file (or a new path), and
// none replaces one of the run's inputs.
#pragma once

#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <string>

namespace tbe::cli {

// Records `path` (if it exists) as an input of this run: no output may be the same file, by
// whatever name. Call it before checking the outputs.
void note_input(const std::filesystem::path& path);

// Checks, before any work, that `file` can be written later: its directory exists and is
// writable, and `file` is a new path or a regular file that is not an input (not a symbolic
// link, a directory, a FIFO or a device). Throws UsageError naming the problem.
void check_output_file(const std::filesystem::path& file);

// check_output_file for each of `names` in `dir` (an output directory that exists).
void check_output_files(const std::filesystem::path& dir, std::initializer_list<const char*> names);

// Writes `content` to `path` atomically (check_output_file, then a temporary file in the same
// directory, fsync, rename). Throws UsageError naming the path if it cannot be written.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

// A file written a line at a time (tbe_sim --log): each line reaches the kernel as it is written,
// so an interrupted run leaves every finished line. Opening checks `path` as check_output_file
// does and truncates it; close() syncs it to the disk. Throws UsageError naming the path.
class LineFile {
 public:
  explicit LineFile(const std::filesystem::path& path);
  ~LineFile();
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;

  void write_line(const std::string& line);  // appends line + '\n'
  void close();

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

// Reads a file of a sweep directory (a row, sweep.json, summary.json, grasp.csv) whole, only
// if it is a regular file: its lstat first, so that nothing opens a FIFO (which would block until
// a writer comes), a socket, a device, a directory or a symbolic link (tbe_sim writes none of
// them there); then open with O_NONBLOCK and O_NOFOLLOW and fstat again, so that a file swapped
// in between is refused too, never waited on. A file over `max_bytes` is refused. Throws
// UsageError naming the file and the problem.
std::string read_input_file(const std::filesystem::path& file, std::size_t max_bytes);

// Creates `dir` (and parents) if needed; throws UsageError if it is not a writable directory.
void ensure_output_dir(const std::filesystem::path& dir);

// Runs `/usr/bin/python3 <tools>/<script> <dir>` to draw a figure if Debian's python3 with
// matplotlib is present; returns false (and draws nothing) otherwise. Never throws.
bool run_plot_script(const std::string& script, const std::filesystem::path& dir);

}  // namespace tbe::cli
