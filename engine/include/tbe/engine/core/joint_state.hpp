// The robot's joint state, flat and structured: what a start state or a recorded sample holds.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace tbe {

// The engine's storage width for the arm's joints: the most an arm may have (the Panda's 7).
// An arm of fewer joints (6) fills the first PandaIndex::joints slots, base to tip; the slots
// past them hold 0 (docs/design.md, "The robot").
inline constexpr int kMaxArmDof = 7;

struct JointState {
  std::array<double, kMaxArmDof> q{};   // rad, the arm's joints base to tip (padded with 0)
  std::array<double, kMaxArmDof> dq{};  // rad/s
  std::array<double, 2> finger_q{};     // m, finger_joint1, finger_joint2 (opening of each finger)
  std::array<double, 2> finger_dq{};    // m/s
};
// Doubles in a flattened JointState (q, dq, finger_q, finger_dq): 7 + 7 + 2 + 2.
inline constexpr std::size_t kRobotStateSize = 18;
void flatten(const JointState& s, double* out);  // out: (18)
JointState unflatten(const double* in);          // in: (18)

// What a robot state given to the engine may hold (validate(JointState)): every value finite, and
// within bounds a Panda cannot leave by far (its joints stay within +-3.76 rad, move at most
// 2.61 rad/s, its fingers open 0 to 0.04 m each at at most 0.05 m/s).
inline constexpr double kMaxJointAngle = 6.2832;  // rad, |q| (2 pi)
inline constexpr double kMaxJointSpeed = 10.0;    // rad/s, |dq|
inline constexpr double kFingerMin = -0.01;       // m, finger_q
inline constexpr double kFingerMax = 0.05;        // m, finger_q
inline constexpr double kMaxFingerSpeed = 1.0;    // m/s, |finger_dq|
// Throws InputError whose message starts with `what` and names the first value out of bounds
// (e.g. "plan: robot_state: finger_q[0] is nan").
void validate(const JointState& s, std::string_view what);

}  // namespace tbe
