#include "task/robot_section.hpp"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/knobs.hpp"

namespace tbe {

RobotDescription read_robot_section(const std::string& text) {
  const YAML::Node n = YAML::Load(text);  // emitted by scalar_value: valid YAML
  RobotDescription r;                     // a key not given: the Panda's
  std::set<std::string> seen;
  const auto bad = [](const std::string& key, const std::string& what) -> void {
    throw InputError("key '" + key + "' " + what);
  };
  const auto names = [&](const std::string& key, const YAML::Node& v) {
    std::vector<std::string> out;
    if (!v.IsSequence()) bad(key, "must be a list of names of the scene");
    for (const auto& e : v) {
      if (!e.IsScalar()) bad(key, "must be a list of names of the scene");
      out.push_back(e.Scalar());
    }
    return out;
  };
  const auto numbers = [&](const std::string& key, const YAML::Node& v) {
    std::vector<double> out;
    if (!v.IsSequence()) bad(key, "must be a list of numbers, one per arm joint");
    for (const auto& e : v) {
      double x = 0;
      if (!e.IsScalar() || e.Tag() == "!") bad(key, "must be a list of numbers, one per arm joint");
      try {
        x = e.as<double>();
      } catch (const YAML::Exception&) {
        bad(key, "must be a list of numbers, one per arm joint");
      }
      out.push_back(x);
    }
    return out;
  };
  const auto name = [&](const std::string& key, const YAML::Node& v) {
    if (!v.IsScalar() && !v.IsNull()) bad(key, "must be a name of the scene");
    return v.IsNull() ? std::string() : v.Scalar();
  };
  std::string keys;  // for the message on an unknown key
  for (const auto& k : kRobotNamesKeys) keys += std::string(keys.empty() ? "" : ", ") + k.key;
  for (const auto& k : kRobotNameKeys) keys += std::string(", ") + k.key;
  keys += std::string(", ") + kRobotSensingKey;
  for (const auto& k : kRobotNumbersKeys) keys += std::string(", ") + k.key;
  for (const auto& kv : n) {
    if (!kv.first.IsScalar()) throw InputError("key 'robot' must have plain names as keys");
    const std::string sub = kv.first.Scalar();
    const std::string key = "robot." + sub;
    if (!seen.insert(key).second) bad(key, "is given twice");
    const YAML::Node& v = kv.second;
    bool known = false;
    for (const auto& k : kRobotNamesKeys) {
      if (sub != k.key) continue;
      r.*k.field = names(key, v);
      known = true;
    }
    for (const auto& k : kRobotNameKeys) {
      if (sub != k.key) continue;
      r.*k.field = name(key, v);
      known = true;
    }
    for (const auto& k : kRobotNumbersKeys) {
      if (sub != k.key) continue;
      r.*k.field = numbers(key, v);
      known = true;
    }
    if (sub == kRobotSensingKey) {
      double k = 0;
      try {
        k = v.IsScalar() && v.Tag() != "!" ? v.as<double>() : -1;
      } catch (const YAML::Exception&) {
        k = -1;
      }
      if (!(k >= 1 && k <= 1000) || k != std::floor(k)) bad(key, "must be a whole number >= 1");
      r.sensing_joints = static_cast<std::size_t>(k);
      known = true;
    }
    if (!known) bad(key, "is not a robot key (" + keys + ")");
  }
  validate(r);
  return r;
}

std::string robot_section_text(const RobotDescription& r) {
  YAML::Emitter out;
  out << YAML::Flow << YAML::BeginMap;
  for (const auto& k : kRobotNamesKeys) out << YAML::Key << k.key << YAML::Value << r.*k.field;
  for (const auto& k : kRobotNameKeys) out << YAML::Key << k.key << YAML::Value << r.*k.field;
  out << YAML::Key << kRobotSensingKey << YAML::Value << r.sensing_joints;
  for (const auto& k : kRobotNumbersKeys) {
    // Numbers as short as they read back exactly (yaml-cpp writes 2.1749999999999998).
    std::vector<std::string> v;
    for (double x : r.*k.field) v.push_back(number_text(x));
    out << YAML::Key << k.key << YAML::Value << v;
  }
  out << YAML::EndMap;
  return out.c_str();
}

Knob<EpisodeConfig> robot_knob() {
  return {{"robot", KnobKind::section, "",
           "{arm_joints, arm_actuators, finger_joints, finger_actuators, contact_bodies, tcp_site, "
           "home_keyframe, sensing_joints, velocity_limits, acceleration_limits, stiffness, "
           "damping, grasp_stiffness, grasp_damping}: the robot by its names in the scene (a key "
           "not given: the Panda's)"},
          [](const EpisodeConfig& c) { return KnobValue(robot_section_text(c.robot)); },
          [](EpisodeConfig& c, const KnobValue& v) {
            c.robot = read_robot_section(std::get<std::string>(v));
          }};
}

}  // namespace tbe
