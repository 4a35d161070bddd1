// Episode parameters from a YAML file: every parameter of DESIGN.md's defaults table and the
// planner's, filter's and loop's main knobs, as flat keys (see tools/example_config.yaml).
//
// Keys absent from the file keep the values of `base`. Unknown keys, wrong types, non-finite
// numbers and values that fail tbe::validate(EpisodeConfig) are InputErrors with a one-line
// message naming the file and the key.
#pragma once

#include <filesystem>

#include "tbe/engine/episode.hpp"

namespace tbe {

EpisodeConfig load_episode_config(const std::filesystem::path& path,
                                  const EpisodeConfig& base = {});

}  // namespace tbe
