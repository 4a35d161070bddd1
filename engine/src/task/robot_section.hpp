// The config's `robot:` section (a row of episode_knobs(), engine/src/task/config.cpp): its
// reader and its text.
#pragma once

#include <string>

#include "tbe/engine/mujoco/robot_description.hpp"
#include "tbe/engine/task/episode.hpp"
#include "tbe/engine/task/knobs.hpp"

namespace tbe {

// The description a section's YAML mapping gives (a key not given: the Panda's). Throws
// InputError ("key 'robot.KEY' ...") for an unknown key, a key given twice, a value of the wrong
// shape, or what validate(RobotDescription) refuses.
RobotDescription read_robot_section(const std::string& yaml);

// Every key of `r` as a YAML flow mapping, in the order of the key tables
// (robot_description.hpp); numbers as short as they read back exactly.
std::string robot_section_text(const RobotDescription& r);

// The row `robot` of episode_knobs(): EpisodeConfig::robot through the two above.
Knob<EpisodeConfig> robot_knob();

}  // namespace tbe
