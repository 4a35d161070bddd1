// The robot a scene holds (issue 35), read from the scene by the names of a description: which
// hinge joints and torque motors are the arm (base to tip), which slide joints and position servos
// are the two-finger gripper, which site is the tool centre point, which bodies touch the object,
// how many joints the contact signal reads, which keyframe is home, and the joint limits and
// impedance gains the engine runs the arm with. The YAML config's `robot:` section; without it
// (every member's default) the Franka Panda of scenes/panda.xml. docs/design.md, "The robot",
// has the conventions.
//
// The arm's joint count is the description's (arm_joints.size(): 6 or 7), checked at load; the
// engine's joint storage is kMaxArmDof (7) wide and a 6-joint arm fills its first 6 slots.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace tbe {

struct RobotDescription {
  std::vector<std::string> arm_joints{"joint1", "joint2", "joint3", "joint4",
                                      "joint5", "joint6", "joint7"};  // hinges, base to tip
  std::vector<std::string> arm_actuators{"actuator1", "actuator2", "actuator3", "actuator4",
                                         "actuator5", "actuator6", "actuator7"};  // torque motors
  std::vector<std::string> finger_joints{"finger_joint1", "finger_joint2"};       // slides
  std::vector<std::string> finger_actuators{"finger_actuator1", "finger_actuator2"};  // servos
  std::string tcp_site = "tcp";  // the frame the inverse kinematics and the grasp place
  // The bodies whose collision geoms the distance and the contact flag read.
  std::vector<std::string> contact_bodies{"link5", "link6",       "link7",
                                          "hand",  "left_finger", "right_finger"};
  std::size_t sensing_joints = 5;  // the contact signal reads ||tau_ext|| of the first K joints
  // The keyframe the robot and the object start at. A scene without a keyframe of this name
  // starts at qpos0 when the name is the default "home" or empty; any other name must exist.
  std::string home_keyframe = "home";
  // Per arm joint: the Panda's datasheet limits and tbe's impedance gains.
  std::vector<double> velocity_limits{2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};  // rad/s
  std::vector<double> acceleration_limits{15, 7.5, 10, 12.5, 15, 20, 20};             // rad/s^2
  std::vector<double> stiffness{600, 600, 600, 600, 250, 150, 50};       // Nm/rad, localisation
  std::vector<double> damping{50, 50, 50, 50, 30, 25, 15};               // Nm s/rad
  std::vector<double> grasp_stiffness{300, 300, 300, 300, 125, 75, 25};  // Nm/rad, while grasping
  std::vector<double> grasp_damping{35, 35, 35, 35, 21, 18, 11};         // Nm s/rad

  [[nodiscard]] std::size_t joints() const { return arm_joints.size(); }
  bool operator==(const RobotDescription&) const = default;
};

// The description's keys by kind, in the section's order: the YAML reader and writer and the
// episode log walk these.
struct RobotNamesKey {
  const char* key;
  std::vector<std::string> RobotDescription::*field;
};
struct RobotNameKey {
  const char* key;
  std::string RobotDescription::*field;
};
struct RobotNumbersKey {
  const char* key;
  std::vector<double> RobotDescription::*field;
};
inline constexpr RobotNamesKey kRobotNamesKeys[] = {
    {"arm_joints", &RobotDescription::arm_joints},
    {"arm_actuators", &RobotDescription::arm_actuators},
    {"finger_joints", &RobotDescription::finger_joints},
    {"finger_actuators", &RobotDescription::finger_actuators},
    {"contact_bodies", &RobotDescription::contact_bodies}};
inline constexpr RobotNameKey kRobotNameKeys[] = {
    {"tcp_site", &RobotDescription::tcp_site}, {"home_keyframe", &RobotDescription::home_keyframe}};
inline constexpr const char* kRobotSensingKey = "sensing_joints";
inline constexpr RobotNumbersKey kRobotNumbersKeys[] = {
    {"velocity_limits", &RobotDescription::velocity_limits},
    {"acceleration_limits", &RobotDescription::acceleration_limits},
    {"stiffness", &RobotDescription::stiffness},
    {"damping", &RobotDescription::damping},
    {"grasp_stiffness", &RobotDescription::grasp_stiffness},
    {"grasp_damping", &RobotDescription::grasp_damping}};

// Throws InputError ("key 'robot.KEY' ...", one line) for a description no model can satisfy:
// an arm of other than 6 or 7 joints, lists of the wrong length (one per arm joint),
// an empty or repeated name, sensing_joints outside [1, joints], a limit that is not a finite
// positive number, a gain that is negative or not finite.
void validate(const RobotDescription& r);

}  // namespace tbe
