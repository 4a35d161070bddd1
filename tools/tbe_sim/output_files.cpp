#include "output_files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <system_error>

#include "errors.hpp"

namespace tbe::cli {

void write_file_atomically(const std::filesystem::path& path, const std::string& content) {
  const std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw UsageError(path.string() + ": cannot be written");
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w <= 0) {
      ::close(fd);
      ::unlink(tmp.c_str());
      throw UsageError(path.string() + ": write failed");
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throw UsageError(path.string() + ": cannot be written");
  }
}

void check_output_file(const std::filesystem::path& file) {
  std::error_code ec;
  const std::filesystem::path dir =
      file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir, ec)) {
    throw UsageError(file.string() + ": directory " + dir.string() + " does not exist");
  }
  if (::access(dir.c_str(), W_OK) != 0) throw UsageError(file.string() + ": not writable");
  if (std::filesystem::is_directory(file, ec)) throw UsageError(file.string() + ": is a directory");
}

void ensure_output_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (!std::filesystem::is_directory(dir, ec)) {
    throw UsageError(dir.string() + ": not a directory and cannot be created");
  }
  if (::access(dir.c_str(), W_OK) != 0) throw UsageError(dir.string() + ": not writable");
}

namespace {

// Single-quotes `s` for /bin/sh.
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (const char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

}  // namespace

bool run_plot_script(const std::string& script, const std::filesystem::path& dir) {
  const std::string py = "/usr/bin/python3";
  const std::filesystem::path tools = TBE_TOOLS_DIR;
  if (::access(py.c_str(), X_OK) != 0) return false;
  const std::string cmd = py + " -c 'import matplotlib' 2>/dev/null && " + py + " '" +
                          (tools / script).string() + "' " + shell_quote(dir.string()) +
                          " >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

}  // namespace tbe::cli
