#include "tbe/engine/core/joint_state.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

// Throws unless every v[i] is finite and in [lo, hi].
void check_range(std::span<const double> v, double lo, double hi, std::string_view what,
                 const char* field, const char* unit) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (std::isfinite(v[i]) && v[i] >= lo && v[i] <= hi) continue;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s[%zu] is %g (must be finite and in [%g, %g] %s)", field, i,
                  v[i], lo, hi, unit);
    throw InputError(std::string(what) + ": " + buf);
  }
}

}  // namespace

void validate(const JointState& s, std::string_view what) {
  check_range(s.q, -kMaxJointAngle, kMaxJointAngle, what, "q", "rad");
  check_range(s.dq, -kMaxJointSpeed, kMaxJointSpeed, what, "dq", "rad/s");
  check_range(s.finger_q, kFingerMin, kFingerMax, what, "finger_q", "m");
  check_range(s.finger_dq, -kMaxFingerSpeed, kMaxFingerSpeed, what, "finger_dq", "m/s");
}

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
