#include "provenance.hpp"

#include <openssl/evp.h>
#include <unistd.h>

#include <ctime>
#include <fstream>
#include <sstream>

#include <fmt/core.h>

#include "errors.hpp"
#include "tbe_git_commit.hpp"

namespace tbe::cli {
namespace {

std::vector<std::string>& argv_store() {
  static std::vector<std::string> args;
  return args;
}

}  // namespace

void record_command_line(int argc, const char* const* argv) {
  argv_store().assign(argv, argv + argc);
}

const std::vector<std::string>& command_line() {
  return argv_store();
}

std::string sha256_hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr) != 1) {
    throw UsageError("SHA-256 failed (OpenSSL)");
  }
  std::string hex;
  for (unsigned int i = 0; i < n; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

std::string read_whole_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError(file.string() + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw UsageError(file.string() + ": cannot be read");
  return text.str();
}

std::string file_sha256(const std::filesystem::path& file) {
  return sha256_hex(read_whole_file(file));
}

SweepProvenance sweep_provenance(const PandaScene& scene, const std::filesystem::path& scene_path,
                                 const std::string& config_path, const std::string& scenario) {
  SweepProvenance p;
  p.tbe_version = TBE_VERSION;
  p.git_commit = TBE_GIT_COMMIT;
  p.command_line = command_line();
  p.scene_path = std::filesystem::absolute(scene_path).lexically_normal().string();
  p.scene_sha256 = file_sha256(scene_path);
  p.scene_fingerprint = scene_fingerprint(*scene.model);
  if (!config_path.empty()) {
    p.config_path = std::filesystem::absolute(config_path).lexically_normal().string();
    p.config_content = read_whole_file(config_path);
    p.config_sha256 = sha256_hex(p.config_content);
  }
  p.scenario = scenario;
  return p;
}

std::string new_run_id() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char when[32];
  std::strftime(when, sizeof when, "%Y%m%dT%H%M%SZ", &utc);
  char host[256] = "host";
  if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return fmt::format("{}-{}-{}", when, host, ::getpid());
}

}  // namespace tbe::cli
