#include "tbe/engine/kinematics/inverse_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <Eigen/Dense>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {
namespace {

constexpr int kMaxRows = 6;
using TaskJacobian =
    Eigen::Matrix<double, Eigen::Dynamic, kMaxArmDof, Eigen::ColMajor, kMaxRows, kMaxArmDof>;
using TaskVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxRows, 1>;
using Vec7 = Eigen::Matrix<double, kMaxArmDof, 1>;

// Sets the arm's qpos and runs the position stages the site pose and Jacobian need
// (mj_jacSite reads subtree_com and cdof, which mj_comPos fills). jacp, jacr (3 x nv) may be null.
void forward(const mjModel& m, mjData& d, const PandaIndex& ix, const double* q, double* jacp,
             double* jacr) {
  for (int j = 0; j < ix.joints; ++j) d.qpos[ix.arm_qpos[j]] = q[j];
  const mjModel* mp = &m;
  mjData* dp = &d;
  const int site = ix.tcp_site;
  guarded([mp, dp, site, jacp, jacr] {
    mj_kinematics(mp, dp);
    mj_comPos(mp, dp);
    if (jacp) mj_jacSite(mp, dp, jacp, jacr, site);
  });
}

// Nine doubles row-major (MuJoCo's xmat layout, IkTarget::rotation) as a matrix.
Eigen::Matrix3d rotation_of(const double* r) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r);
}

Eigen::Matrix3d site_rotation(const mjData& d, int site) {
  return rotation_of(d.site_xmat + 9 * site);
}

Eigen::Matrix3d fingers_down(double yaw) {
  // RotZ(yaw) * diag(1, -1, -1)
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix3d r;
  r << c, s, 0, s, -c, 0, 0, 0, -1;
  return r;
}

// The rotation vector w (world frame, rad) that turns the current tcp frame toward the target,
// and its angle; for down_free_yaw only the turn of the z axis onto -world z (w_z = 0).
struct RotationError {
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  double angle = 0;
};

RotationError rotation_error(const Eigen::Matrix3d& r, const IkTarget& t) {
  RotationError e;
  if (t.orientation == TcpOrientation::down_free_yaw) {
    const Eigen::Vector3d z = r.col(2), zd(0, 0, -1);
    const Eigen::Vector3d axis = z.cross(zd);
    const double s = axis.norm(), c = z.dot(zd);
    e.angle = std::atan2(s, c);
    if (s > 1e-12) {
      e.w = axis * (e.angle / s);
    } else if (c < 0) {
      // Antiparallel: any horizontal axis works; the tcp x axis is horizontal here.
      e.w = std::numbers::pi * r.col(0);
    }
  } else if (t.orientation == TcpOrientation::down_fixed_yaw) {
    double yaw = t.yaw;
    if (t.yaw_modulo_pi) {
      const double cur = std::atan2(r(1, 0), r(0, 0));
      if (std::abs(wrap_angle(yaw + std::numbers::pi - cur)) < std::abs(wrap_angle(yaw - cur))) {
        yaw += std::numbers::pi;
      }
    }
    const Eigen::AngleAxisd aa(fingers_down(yaw) * r.transpose());
    e.angle = aa.angle();
    e.w = aa.axis() * aa.angle();
  } else if (t.orientation == TcpOrientation::full_rotation) {
    const Eigen::AngleAxisd aa(rotation_of(t.rotation.data()) * r.transpose());
    e.angle = aa.angle();
    e.w = aa.axis() * aa.angle();
  }
  return e;
}

int task_rows(TcpOrientation o) {
  switch (o) {
    case TcpOrientation::position_only:
      return 3;
    case TcpOrientation::down_free_yaw:
      return 5;
    case TcpOrientation::down_fixed_yaw:
    case TcpOrientation::full_rotation:
      return 6;
  }
  return 3;
}

void check_config(const IkConfig& c) {
  const bool ok = c.max_iterations >= 1 && c.restarts >= 0 && c.position_tolerance > 0 &&
                  c.orientation_tolerance > 0 && c.damping >= 0 && c.orientation_weight > 0 &&
                  c.max_joint_step > 0 && c.nullspace_gain >= 0 && c.nullspace_gain <= 1 &&
                  c.limit_margin >= 0 && c.restart_sigma >= 0 && std::isfinite(c.damping) &&
                  std::isfinite(c.max_joint_step) && std::isfinite(c.restart_sigma);
  if (!ok) throw InputError("inverse kinematics: invalid IkConfig");
  if (c.rest_posture) {
    for (double v : *c.rest_posture) {
      if (!std::isfinite(v)) throw InputError("inverse kinematics: non-finite rest posture");
    }
  }
}

struct Attempt {
  Vec7 q;
  double pos_err = std::numeric_limits<double>::infinity();
  double rot_err = 0;
  int iterations = 0;
  bool success = false;
};

}  // namespace

TcpPose tcp_pose(const mjModel& m, mjData& d, const PandaIndex& ix, const ArmConfig& q) {
  forward(m, d, ix, q.data(), nullptr, nullptr);
  TcpPose p;
  for (int i = 0; i < 3; ++i) p.position[i] = d.site_xpos[3 * ix.tcp_site + i];
  for (int i = 0; i < 9; ++i) p.rotation[i] = d.site_xmat[9 * ix.tcp_site + i];
  return p;
}

double tcp_yaw(const std::array<double, 9>& r) {
  return std::atan2(r[3], r[0]);
}

IkResult solve_ik(const mjModel& m, mjData& d, const PandaIndex& ix, const IkTarget& target,
                  const ArmConfig& seed, const IkConfig& cfg, const Rng& rng) {
  check_config(cfg);
  for (double v : target.position) {
    if (!std::isfinite(v)) throw InputError("inverse kinematics: non-finite target position");
  }
  if (!std::isfinite(target.yaw)) throw InputError("inverse kinematics: non-finite target yaw");
  if (target.orientation == TcpOrientation::full_rotation) {
    const Eigen::Matrix3d r = rotation_of(target.rotation.data());
    if (!r.allFinite() || !(r * r.transpose()).isIdentity(1e-9) || !(r.determinant() > 0)) {
      throw InputError("inverse kinematics: the target rotation is not a rotation");
    }
  }
  for (double v : seed) {
    if (!std::isfinite(v)) throw InputError("inverse kinematics: non-finite seed");
  }

  Vec7 lo, hi;
  for (int j = 0; j < kMaxArmDof; ++j) {
    const double margin = std::min(cfg.limit_margin, 0.25 * (ix.q_max[j] - ix.q_min[j]));
    lo[j] = ix.q_min[j] + margin;
    hi[j] = ix.q_max[j] - margin;
  }
  const Vec7 seed_v = Eigen::Map<const Vec7>(seed.data()).cwiseMax(lo).cwiseMin(hi);
  const Vec7 rest =
      cfg.rest_posture ? Vec7(Eigen::Map<const Vec7>(cfg.rest_posture->data())) : seed_v;
  const Eigen::Vector3d p_target(target.position[0], target.position[1], target.position[2]);
  const int rows = task_rows(target.orientation);
  const int nv = m.nv;
  // jacp (3 x nv), jacr (3 x nv) on d's own stack (no heap allocation), released on every exit.
  struct StackMark {
    mjData& d;
    int mark;
    ~StackMark() { d.pstack = mark; }
  } stack_mark{d, d.pstack};
  mjtNum* jac = nullptr;
  guarded([&] { jac = mj_stackAlloc(&d, 6 * nv); });
  double* jacp = jac;
  double* jacr = jac + 3 * nv;

  const Rng restarts = rng;
  // One damped-least-squares descent from q_start.
  auto descend = [&](Vec7 q) {
    Attempt a;
    double best_score = std::numeric_limits<double>::infinity();
    int since_improvement = 0;
    // Columns past the arm's joints (padding of a 6-joint arm) stay 0: those slots never move.
    TaskJacobian jt = TaskJacobian::Zero(rows, kMaxArmDof);
    TaskVector e(rows);
    for (int it = 0;; ++it) {
      forward(m, d, ix, q.data(), jacp, jacr);
      const Eigen::Vector3d p(d.site_xpos[3 * ix.tcp_site], d.site_xpos[3 * ix.tcp_site + 1],
                              d.site_xpos[3 * ix.tcp_site + 2]);
      const Eigen::Vector3d ep = p_target - p;
      const RotationError er = rotation_error(site_rotation(d, ix.tcp_site), target);
      const double pos_err = ep.norm();
      const bool converged =
          pos_err < cfg.position_tolerance && er.angle < cfg.orientation_tolerance;
      const double score = pos_err + cfg.orientation_weight * er.angle;
      if (score < a.pos_err + cfg.orientation_weight * a.rot_err || it == 0) {
        a.q = q;
        a.pos_err = pos_err;
        a.rot_err = er.angle;
      }
      a.iterations = it;
      if (converged) {
        a.success = true;
        a.q = q;
        a.pos_err = pos_err;
        a.rot_err = er.angle;
        return a;
      }
      // A descent that has stopped improving (target out of reach, stuck at a limit) ends early.
      if (score < best_score * (1 - 1e-4)) {
        best_score = score;
        since_improvement = 0;
      } else if (++since_improvement >= 40) {
        return a;
      }
      if (it >= cfg.max_iterations) return a;

      // Task Jacobian and error: position rows, then the weighted rotation rows.
      e.head<3>() = ep;
      for (int j = 0; j < ix.joints; ++j) {
        const int dof = ix.arm_dof[j];
        for (int r = 0; r < 3; ++r) jt(r, j) = jacp[r * nv + dof];
        for (int r = 3; r < rows; ++r) jt(r, j) = cfg.orientation_weight * jacr[(r - 3) * nv + dof];
      }
      for (int r = 3; r < rows; ++r) e[r] = cfg.orientation_weight * er.w[r - 3];

      // DLS step plus a null-space pull toward the rest posture. Joints at a limit that the step
      // would push further out are frozen (their column removed) and the step recomputed.
      Vec7 free = Vec7::Ones();
      Vec7 dq = Vec7::Zero();
      for (int pass = 0; pass < kMaxArmDof; ++pass) {
        const TaskJacobian jm = jt * free.asDiagonal();
        const Eigen::JacobiSVD<TaskJacobian> svd(jm, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const auto& sv = svd.singularValues();
        const double lambda2 = cfg.damping * cfg.damping;
        const double smax = sv.size() ? sv[0] : 0.0;
        dq.setZero();
        Vec7 pull = cfg.nullspace_gain * (rest - q);
        pull = pull.cwiseProduct(free);
        for (int i = 0; i < sv.size(); ++i) {
          const Vec7 v = svd.matrixV().col(i);
          const double ui_e = svd.matrixU().col(i).dot(e);
          dq += (sv[i] / (sv[i] * sv[i] + lambda2)) * ui_e * v;
          if (sv[i] > 1e-9 * std::max(smax, 1.0)) pull -= v * v.dot(pull);  // project out
        }
        dq += pull;
        const double step = dq.cwiseAbs().maxCoeff();
        if (step > cfg.max_joint_step) dq *= cfg.max_joint_step / step;
        bool changed = false;
        for (int j = 0; j < kMaxArmDof; ++j) {
          if (free[j] == 0) continue;
          if ((q[j] <= lo[j] && dq[j] < 0) || (q[j] >= hi[j] && dq[j] > 0)) {
            free[j] = 0;
            changed = true;
          }
        }
        if (!changed) break;
      }
      q = (q + dq).cwiseMax(lo).cwiseMin(hi);
    }
  };

  IkResult out;
  Attempt best;
  double best_score = std::numeric_limits<double>::infinity();
  for (int r = 0; r <= cfg.restarts; ++r) {
    Vec7 start = seed_v;
    if (r > 0) {
      Rng g = restarts.split(static_cast<std::uint64_t>(r));
      for (int j = 0; j < kMaxArmDof; ++j) start[j] += cfg.restart_sigma * g.normal();
      start = start.cwiseMax(lo).cwiseMin(hi);
    }
    const Attempt a = descend(start);
    out.iterations += a.iterations;
    out.attempts = r + 1;
    const double score = a.pos_err + cfg.orientation_weight * a.rot_err;
    if (a.success || score < best_score) {
      best = a;
      best_score = score;
    }
    if (a.success) break;
  }
  out.success = best.success;
  for (int j = 0; j < kMaxArmDof; ++j) out.q[j] = best.q[j];
  out.position_error = best.pos_err;
  out.orientation_error = best.rot_err;
  forward(m, d, ix, out.q.data(), nullptr, nullptr);  // leave d at the returned configuration
  return out;
}

}  // namespace tbe
