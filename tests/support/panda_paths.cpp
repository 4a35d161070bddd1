#include "support/panda_paths.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "tbe/engine/core/joint_trajectory.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/data.hpp"

namespace tbe::test {

JointTrajectory quintic(const JointVector& a, const JointVector& b, double duration,
                        double finger_width) {
  JointTrajectory t;
  t.dt = 0.001;
  t.finger_width = finger_width;
  const auto n = static_cast<std::size_t>(std::llround(duration / t.dt)) + 1;
  for (std::size_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / static_cast<double>(n - 1);
    const double p = s * s * s * (10 - 15 * s + 6 * s * s);
    const double v = 30 * s * s * (1 - s) * (1 - s) / duration;
    for (int j = 0; j < kPandaJoints; ++j) {
      t.q.push_back(a[j] + (b[j] - a[j]) * p);
      t.dq.push_back((b[j] - a[j]) * v);
    }
  }
  return t;
}

const PandaScene& panda_scene() {
  static const PandaScene s = PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_box.xml");
  return s;
}

JointTrajectory cartesian_path(const std::vector<std::array<double, 3>>& points, double seconds,
                               double finger_width, JointState& start) {
  const std::vector<double> each(points.empty() ? 0 : points.size() - 1, seconds);
  return cartesian_path(points, each, finger_width, start);
}

JointTrajectory cartesian_path(const std::vector<std::array<double, 3>>& points,
                               const std::vector<double>& seconds, double finger_width,
                               JointState& start) {
  if (points.size() < 2 || seconds.size() != points.size() - 1) {
    throw std::runtime_error("cartesian_path: need n >= 2 points and n - 1 segment durations");
  }
  const PandaScene& sc = panda_scene();
  const mjModel& m = *sc.model;
  const DataPtr data = make_data(m);
  mjData* d = data.get();
  ArmConfig q{0, -0.785, 0, -2.356, 0, 1.571, 0.785};
  IkConfig cfg;
  std::vector<ArmConfig> knots;  // per segment: dense IK points
  std::vector<std::size_t> seg_begin;
  auto solve = [&](const std::array<double, 3>& p) {
    IkTarget t;
    t.position = p;
    t.orientation = TcpOrientation::down_fixed_yaw;
    const IkResult r = solve_ik(m, *d, sc.index, t, q, cfg, Rng(7));
    if (!r.success) {
      throw std::runtime_error("cartesian_path: no IK solution on the path");
    }
    q = r.q;
    return r.q;
  };
  knots.push_back(solve(points[0]));
  for (std::size_t s = 1; s < points.size(); ++s) {
    seg_begin.push_back(knots.size() - 1);
    double len = 0;
    for (int a = 0; a < 3; ++a) len += std::pow(points[s][a] - points[s - 1][a], 2);
    const int n = std::max(1, static_cast<int>(std::sqrt(len) / 0.005));
    for (int k = 1; k <= n; ++k) {
      std::array<double, 3> p{};
      for (int a = 0; a < 3; ++a) {
        p[a] = points[s - 1][a] + (points[s][a] - points[s - 1][a]) * k / n;
      }
      knots.push_back(solve(p));
    }
  }
  seg_begin.push_back(knots.size() - 1);

  JointTrajectory tr;
  tr.dt = m.opt.timestep;
  tr.finger_width = finger_width;
  for (std::size_t s = 0; s + 1 < seg_begin.size(); ++s) {
    const auto per_seg = static_cast<std::size_t>(std::lround(seconds[s] / tr.dt));
    const double a = static_cast<double>(seg_begin[s]), b = static_cast<double>(seg_begin[s + 1]);
    for (std::size_t k = 0; k < per_seg; ++k) {
      const double t = static_cast<double>(k + 1) / static_cast<double>(per_seg);
      const double u = a + (b - a) * t * t * (3 - 2 * t);  // knot coordinate
      const std::size_t i0 = std::min(static_cast<std::size_t>(u), knots.size() - 2);
      const double f = u - static_cast<double>(i0);
      for (int j = 0; j < kMaxArmDof; ++j)
        tr.q.push_back(knots[i0][j] * (1 - f) + knots[i0 + 1][j] * f);
    }
  }
  tr.dq.assign(tr.q.size(), 0.0);
  for (std::size_t k = 1; k + 1 < tr.steps(); ++k) {
    for (int j = 0; j < kMaxArmDof; ++j) {
      tr.dq[k * kMaxArmDof + j] =
          (tr.q[(k + 1) * kMaxArmDof + j] - tr.q[(k - 1) * kMaxArmDof + j]) / (2 * tr.dt);
    }
  }
  start = JointState{};
  start.q = knots.front();
  start.finger_q = {0.5 * finger_width, 0.5 * finger_width};
  return tr;
}

const JointTrajectory& push_trajectory(JointState& start) {
  static JointState s;
  static const JointTrajectory t = cartesian_path({{0.38, 0, 0.03}, {0.53, 0, 0.05}}, 1.0, 0.0, s);
  start = s;
  return t;
}

}  // namespace tbe::test
