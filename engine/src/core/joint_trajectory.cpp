#include "tbe/engine/core/joint_trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "core/headroom.hpp"
#include "tbe/engine/core/errors.hpp"

namespace tbe {

JointTrajectory JointTrajectory::prefix(std::size_t n) const {
  JointTrajectory t;
  prefix(n, t);
  return t;
}

void JointTrajectory::prefix(std::size_t n, JointTrajectory& t) const {
  t.dt = dt;
  t.finger_width = finger_width;
  n = std::min(n, steps());
  detail::assign_with_headroom(t.q, q.begin(), n * kMaxArmDof);
  detail::assign_with_headroom(t.dq, dq.begin(), n * kMaxArmDof);
}

JointTrajectory resample(const JointTrajectory& traj, const double* q0, double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw InputError("resample: dt must be positive");
  JointTrajectory out;
  out.dt = dt;
  out.finger_width = traj.finger_width;
  const std::size_t n = traj.steps();
  if (n == 0) return out;
  const double duration = traj.duration();
  const auto m = static_cast<std::size_t>(std::ceil(duration / dt - 1e-9));
  out.q.resize(m * kMaxArmDof);
  out.dq.resize(m * kMaxArmDof);
  for (std::size_t k = 0; k < m; ++k) {
    const double t = std::min(static_cast<double>(k + 1) * dt, duration);
    // Segment [t_a, t_b] between original samples a-1 and a (sample -1 is the start at rest).
    const double u = t / traj.dt;  // in units of the original period; sample j sits at j + 1
    auto seg = static_cast<std::size_t>(std::floor(u));
    seg = std::min<std::size_t>(seg, n - 1);
    const double h = traj.dt;
    const double s = std::clamp(u - static_cast<double>(seg), 0.0, 1.0);
    const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
    const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
    const double d00 = (6 * s * s - 6 * s) / h, d10 = 3 * s * s - 4 * s + 1;
    const double d01 = (-6 * s * s + 6 * s) / h, d11 = 3 * s * s - 2 * s;
    for (int j = 0; j < kMaxArmDof; ++j) {
      const double pa = seg == 0 ? q0[j] : traj.q[(seg - 1) * kMaxArmDof + j];
      const double va = seg == 0 ? 0.0 : traj.dq[(seg - 1) * kMaxArmDof + j];
      const double pb = traj.q[seg * kMaxArmDof + j];
      const double vb = traj.dq[seg * kMaxArmDof + j];
      out.q[k * kMaxArmDof + j] = h00 * pa + h10 * h * va + h01 * pb + h11 * h * vb;
      out.dq[k * kMaxArmDof + j] = d00 * pa + d10 * va + d01 * pb + d11 * vb;
    }
  }
  return out;
}

}  // namespace tbe
