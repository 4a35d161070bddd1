#include "tbe/engine/mujoco/robot_description.hpp"

#include <cmath>
#include <set>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/joint_state.hpp"

namespace tbe {
namespace {

[[noreturn]] void bad(const char* key, const std::string& what) {
  throw InputError(std::string("key 'robot.") + key + "' " + what);
}

void check_names(const char* key, const std::vector<std::string>& names, std::size_t length) {
  if (names.size() != length) {
    bad(key, "must name " + std::to_string(length) + (length == 1 ? " item" : " items") +
                 " (it names " + std::to_string(names.size()) + ")");
  }
  std::set<std::string> seen;
  for (const auto& n : names) {
    if (n.empty()) bad(key, "holds an empty name");
    if (!seen.insert(n).second) bad(key, "names '" + n + "' twice");
  }
}

void check_numbers(const char* key, const std::vector<double>& v, std::size_t length,
                   bool positive) {
  if (v.size() != length) {
    bad(key, "must hold " + std::to_string(length) + " numbers, one per arm joint (it holds " +
                 std::to_string(v.size()) + ")");
  }
  for (double x : v) {
    if (!std::isfinite(x) || (positive ? !(x > 0) : !(x >= 0))) {
      bad(key, positive ? "must hold finite numbers > 0" : "must hold finite numbers >= 0");
    }
  }
}

}  // namespace

void validate(const RobotDescription& r) {
  const std::size_t n = r.joints();
  if (n != 6 && n != static_cast<std::size_t>(kMaxArmDof)) {
    bad("arm_joints", "must name the arm's 6 or 7 hinge joints, base to tip (it names " +
                          std::to_string(n) + ")");
  }
  check_names("arm_joints", r.arm_joints, n);
  check_names("arm_actuators", r.arm_actuators, n);
  check_names("finger_joints", r.finger_joints, 2);
  check_names("finger_actuators", r.finger_actuators, 2);
  if (r.tcp_site.empty()) bad("tcp_site", "must name a site");
  if (r.contact_bodies.empty()) bad("contact_bodies", "must name at least one body");
  check_names("contact_bodies", r.contact_bodies, r.contact_bodies.size());
  if (r.sensing_joints < 1 || r.sensing_joints > n) {
    bad("sensing_joints", "must be in [1, " + std::to_string(n) + "] (the arm's joint count)");
  }
  check_numbers("velocity_limits", r.velocity_limits, n, true);
  check_numbers("acceleration_limits", r.acceleration_limits, n, true);
  check_numbers("stiffness", r.stiffness, n, false);
  check_numbers("damping", r.damping, n, false);
  check_numbers("grasp_stiffness", r.grasp_stiffness, n, false);
  check_numbers("grasp_damping", r.grasp_damping, n, false);
}

}  // namespace tbe
