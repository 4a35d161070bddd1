// Episode parameters from a YAML file: every default of docs/design.md and the planner's,
// filter's and loop's main knobs, as flat keys (see tools/example_config.yaml).
//
// Keys absent from the file keep the values of `base`. Unknown keys, wrong types, non-finite
// numbers and values that fail tbe::validate(EpisodeConfig) are InputErrors with a one-line
// message naming the file and the key.
#pragma once

#include <filesystem>
#include <string>

#include "tbe/engine/robot/simulated_panda.hpp"
#include "tbe/engine/task/episode.hpp"

namespace tbe {

// An episode against the simulated Panda: the episode's parameters and the simulated robot's.
struct SimulatedEpisodeConfig {
  EpisodeConfig episode{};
  SimulatedPandaConfig robot{};
};

// The episode's keys. A key of the simulated robot (below) is an InputError here.
EpisodeConfig load_episode_config(const std::filesystem::path& path,
                                  const EpisodeConfig& base = {});

// The episode's keys and the simulated robot's (SimulatedPandaConfig, tbe_sim reads these):
//   truth_box_mass_scale, truth_friction_scale (> 0), truth_box_size_error [dx, dy, dz] (m, on
//   the half sizes): how the truth world differs from the planner's model;
//   torque_noise_std, torque_bias_max (Nm, >= 0), observer_gain (1/s, in (0, 1000)): sensors;
//   sensor_dropout_rate ([0, 1] per cycle), torque_bias_drift [7 values, Nm/s]: faults.
// Values are checked by tbe::validate(SimulatedPandaConfig) too; a box size error that leaves a
// half size below 1 mm is caught when the simulated robot loads the scene.
SimulatedEpisodeConfig load_simulated_config(const std::filesystem::path& path,
                                             const SimulatedEpisodeConfig& base = {});

// The same keys from YAML text (e.g. built by a host from its own settings); `name` stands for
// the file in messages.
SimulatedEpisodeConfig parse_simulated_config(const std::string& yaml, const std::string& name,
                                              const SimulatedEpisodeConfig& base = {});

}  // namespace tbe
