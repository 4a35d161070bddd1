#include "output_files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <set>
#include <system_error>

#include "errors.hpp"

namespace tbe::cli {

namespace {

struct FileId {
  dev_t dev;
  ino_t ino;
  bool operator<(const FileId& o) const { return dev != o.dev ? dev < o.dev : ino < o.ino; }
};

std::mutex inputs_mutex;
std::set<FileId>& inputs() {
  static std::set<FileId> ids;
  return ids;
}

bool is_input(const struct stat& st) {
  const std::lock_guard<std::mutex> lock(inputs_mutex);
  return inputs().count(FileId{st.st_dev, st.st_ino}) > 0;
}

// Writes all of `n` bytes; false on failure.
bool write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

void note_input(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(inputs_mutex);
  inputs().insert(FileId{st.st_dev, st.st_ino});
}

void check_output_file(const std::filesystem::path& file) {
  std::error_code ec;
  const std::filesystem::path dir =
      file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir, ec)) {
    throw UsageError(file.string() + ": directory " + dir.string() + " does not exist");
  }
  if (::access(dir.c_str(), W_OK) != 0) throw UsageError(file.string() + ": not writable");
  struct stat st {};
  if (::lstat(file.c_str(), &st) != 0) return;  // a new path
  if (S_ISDIR(st.st_mode)) throw UsageError(file.string() + ": is a directory");
  if (S_ISLNK(st.st_mode)) {
    throw UsageError(file.string() + ": is a symbolic link (outputs replace only regular files)");
  }
  if (!S_ISREG(st.st_mode)) {
    throw UsageError(file.string() +
                     ": not a regular file (a FIFO, socket or device; outputs replace only "
                     "regular files)");
  }
  if (is_input(st)) throw UsageError(file.string() + ": is an input of this run");
}

void check_output_files(const std::filesystem::path& dir,
                        std::initializer_list<const char*> names) {
  for (const char* name : names) check_output_file(dir / name);
}

void write_file_atomically(const std::filesystem::path& path, const std::string& content) {
  check_output_file(path);
  const std::filesystem::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) throw UsageError(path.string() + ": cannot be written");
  if (!write_all(fd, content.data(), content.size())) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw OutputError(path.string() + ": write failed (" + std::strerror(errno) + ")");
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw OutputError(path.string() + ": write failed (" + std::strerror(err) + ")");
  }
}

LineFile::LineFile(const std::filesystem::path& path) : path_(path) {
  check_output_file(path);
  // O_NONBLOCK: should the path have become a FIFO since the check, opening does not wait for a
  // reader; fstat below refuses it.
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0644);
  if (fd_ < 0) throw UsageError(path.string() + ": cannot be written");
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode) || is_input(st) || ::ftruncate(fd_, 0) != 0) {
    ::close(fd_);
    fd_ = -1;
    throw UsageError(path.string() + ": not a regular file that can be written");
  }
}

LineFile::~LineFile() {
  if (fd_ >= 0) ::close(fd_);
}

void LineFile::write_line(const std::string& line) {
  const std::string text = line + "\n";
  if (fd_ < 0 || !write_all(fd_, text.data(), text.size())) {
    throw OutputError(path_.string() + ": write failed (" + std::strerror(errno) + ")");
  }
}

void LineFile::close() {
  if (fd_ < 0) return;
  const bool ok = ::fsync(fd_) == 0;
  const bool closed = ::close(fd_) == 0;
  fd_ = -1;
  if (!ok || !closed)
    throw OutputError(path_.string() + ": write failed (" + std::strerror(errno) + ")");
}

namespace {

// What a file that is not a regular one is, for messages.
const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  return "not a regular file";
}

UsageError not_regular(const std::filesystem::path& file, mode_t mode) {
  return UsageError(file.string() + ": not a regular file (" + file_kind(mode) + "): not read");
}

}  // namespace

std::string read_input_file(const std::filesystem::path& file, std::size_t max_bytes) {
  struct stat before {};
  if (::lstat(file.c_str(), &before) != 0) {
    const int err = errno;
    throw UsageError(file.string() + (err == ENOENT ? std::string(": no such file")
                                                    : ": cannot be read (" +
                                                          std::string(std::strerror(err)) + ")"));
  }
  if (!S_ISREG(before.st_mode)) throw not_regular(file, before.st_mode);
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK | O_NOFOLLOW);
  if (fd < 0) {
    const int err = errno;
    throw UsageError(file.string() + ": cannot be read (" + std::strerror(err) + ")");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const mode_t mode = st.st_mode;
    ::close(fd);
    throw not_regular(file, mode);
  }
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    ::close(fd);
    throw UsageError(file.string() + ": larger than " + std::to_string(max_bytes) +
                     " bytes: not one tbe_sim wrote");
  }
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw UsageError(file.string() + ": cannot be read (" + std::strerror(err) + ")");
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > max_bytes) {
      ::close(fd);
      throw UsageError(file.string() + ": larger than " + std::to_string(max_bytes) +
                       " bytes: not one tbe_sim wrote");
    }
  }
  ::close(fd);
  return text;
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
