// What tbe_sim records about a run so that its results can be traced to their inputs: the
// command line, the build's git commit, SHA-256 of the input files.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/experiments/grasp_experiment.hpp"

namespace tbe::cli {

// main() records argv once; command_line() gives it back (empty before).
void record_command_line(int argc, const char* const* argv);
const std::vector<std::string>& command_line();

// SHA-256 of `bytes`, and of a file's bytes, as 64 lowercase hex digits. file_sha256 throws
// UsageError naming the file if it cannot be read.
std::string sha256_hex(const std::string& bytes);
std::string file_sha256(const std::filesystem::path& file);

// A file read whole. Throws UsageError naming it if it cannot be read.
std::string read_whole_file(const std::filesystem::path& file);

// The provenance of a sweep over `scene` (loaded from `scene_path`) with the --config file
// `config_path` ("" for none) and its scenario's name, run with this process's command line.
SweepProvenance sweep_provenance(const PandaScene& scene, const std::filesystem::path& scene_path,
                                 const std::string& config_path, const std::string& scenario);

// A new run's id: UTC time, host and process id ("20261218T101500Z-host-1234").
std::string new_run_id();

}  // namespace tbe::cli
