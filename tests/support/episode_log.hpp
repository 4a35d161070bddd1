// A short episode's `tbe_sim --log`, for the replay and render tests. Header-only: it needs
// TBE_SIM_EXE, which the test executables define.
#pragma once

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "support/subprocess.hpp"

namespace tbe::test {

// Runs `tbe_sim --particles 10 --candidates 3 --max-iterations 2 --seed 3 --log` into `dir`
// (made if missing), with `--scene scene` unless `scene` is empty, and returns the log's path;
// fails the test if tbe_sim does not run.
inline std::filesystem::path short_episode_log(const std::filesystem::path& dir,
                                               const std::filesystem::path& scene = {}) {
  std::filesystem::create_directories(dir);
  const std::filesystem::path log = dir / "episode.jsonl";
  std::vector<std::string> args = {
      TBE_SIM_EXE,  "--particles", "10", "--candidates", "3", "--max-iterations",
      "2",          "--seed",      "3",  "--threads",    "2", "--log",
      log.string(), "--json"};
  if (!scene.empty()) {
    args.push_back("--scene");
    args.push_back(scene.string());
  }
  const auto r = run_process(args, "", 300);
  REQUIRE_MESSAGE(r.status <= 1, r.err);  // 0 lifted, 1 the grasp failed
  REQUIRE(std::filesystem::exists(log));
  return log;
}

inline std::string slurp_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace tbe::test
