// The robot's joint state, flat and structured: what a start state or a recorded sample holds.
#pragma once

#include <array>
#include <cstddef>

namespace tbe {

// Arm joints of the Panda (joint1..joint7).
inline constexpr int kArmDof = 7;

struct JointState {
  std::array<double, kArmDof> q{};    // rad, joint1..joint7
  std::array<double, kArmDof> dq{};   // rad/s
  std::array<double, 2> finger_q{};   // m, finger_joint1, finger_joint2 (opening of each finger)
  std::array<double, 2> finger_dq{};  // m/s
};
// Doubles in a flattened JointState (q, dq, finger_q, finger_dq): 7 + 7 + 2 + 2.
inline constexpr std::size_t kRobotStateSize = 18;
void flatten(const JointState& s, double* out);  // out: (18)
JointState unflatten(const double* in);          // in: (18)

}  // namespace tbe
