#include "tbe/engine/core/joint_state.hpp"

#include <algorithm>

namespace tbe {

void flatten(const JointState& s, double* out) {
  std::copy(s.q.begin(), s.q.end(), out);
  std::copy(s.dq.begin(), s.dq.end(), out + 7);
  std::copy(s.finger_q.begin(), s.finger_q.end(), out + 14);
  std::copy(s.finger_dq.begin(), s.finger_dq.end(), out + 16);
}

JointState unflatten(const double* in) {
  JointState s;
  std::copy(in, in + 7, s.q.begin());
  std::copy(in + 7, in + 14, s.dq.begin());
  std::copy(in + 14, in + 16, s.finger_q.begin());
  std::copy(in + 16, in + 18, s.finger_dq.begin());
  return s;
}

}  // namespace tbe
