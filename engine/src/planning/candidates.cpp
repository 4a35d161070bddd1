#include "tbe/engine/planning/candidates.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "mujoco/table_clearance.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {
namespace {

void check_config(const CandidateConfig& c) {
  if (c.count == 0) throw InputError("candidates: count must be at least 1");
  if (c.max_attempts_factor == 0) throw InputError("candidates: max_attempts_factor must be >= 1");
  if (!(c.approach_height >= 0) || !std::isfinite(c.approach_height)) {
    throw InputError("candidates: approach_height must be >= 0");
  }
  if (!(c.sweep_period > 0) || !std::isfinite(c.sweep_period)) {
    throw InputError("candidates: sweep_period must be > 0");
  }
  if (!(c.paper_table_margin >= 0) || !std::isfinite(c.paper_table_margin)) {
    throw InputError("candidates: paper_table_margin must be >= 0");
  }
  if (!(c.finger_width >= 0) || !std::isfinite(c.finger_width)) {
    throw InputError("candidates: finger_width must be >= 0");
  }
}

}  // namespace

std::string_view to_string(CandidateFamily f) noexcept {
  switch (f) {
    case CandidateFamily::poke:
      return "poke";
    case CandidateFamily::paper:
      return "paper";
  }
  return "?";
}

namespace {

// A body-frame point at `pose`, in the world.
std::array<double, 3> at_pose(const Pose& pose, const mjtNum local[3]) {
  mjtNum world[3];
  mjtNum quat[4] = {pose.quat[0], pose.quat[1], pose.quat[2], pose.quat[3]};
  mju_normalize4(quat);
  mju_rotVecQuat(world, local, quat);
  return {pose.pos[0] + world[0], pose.pos[1] + world[1], pose.pos[2] + world[2]};
}

// Draws of the bounding box a target may take before the object is taken to have no volume
// there (a valid object fills a fair share of its bound; this is never reached in practice).
constexpr int kMaxPointDraws = 1000000;

}  // namespace

std::array<double, 3> sample_point_in_box(const Pose& pose, const std::array<double, 3>& half,
                                          Rng& rng) {
  mjtNum local[3];
  for (int k = 0; k < 3; ++k) local[k] = half[k] * (2.0 * rng.uniform() - 1.0);
  return at_pose(pose, local);
}

std::array<double, 3> sample_point_in_object(const Pose& pose, const SceneObject& object,
                                             Rng& rng) {
  if (object.is_box()) return sample_point_in_box(pose, object.bound_half, rng);
  for (int draw = 0; draw < kMaxPointDraws; ++draw) {
    std::array<double, 3> p{};
    for (std::size_t k = 0; k < 3; ++k) {
      p[k] = object.bound_centre[k] + object.bound_half[k] * (2.0 * rng.uniform() - 1.0);
    }
    if (object_contains(object, p)) {
      const mjtNum local[3] = {p[0], p[1], p[2]};
      return at_pose(pose, local);
    }
  }
  throw InputError("candidates: no point of the object's bounding box in " +
                   std::to_string(kMaxPointDraws) + " draws lies in the object");
}

bool within_joint_limits(const PandaIndex& ix, const JointTrajectory& traj,
                         const TrajectoryTiming& timing) {
  for (std::size_t k = 0; k < traj.steps(); ++k) {
    const double* q = traj.q_at(k);
    const double* dq = traj.dq_at(k);
    for (int j = 0; j < kMaxArmDof; ++j) {
      if (!(q[j] >= ix.q_min[j] && q[j] <= ix.q_max[j])) return false;
      if (!(std::abs(dq[j]) <= timing.velocity_limit[j] * (1 + 1e-9))) return false;
    }
  }
  return true;
}

std::optional<std::size_t> first_table_contact(const mjModel& m, const PandaIndex& ix, mjData& d,
                                               const JointTrajectory& traj, std::size_t stride,
                                               double margin) {
  if (ix.object.support_geom < 0 || traj.steps() == 0) return std::nullopt;
  stride = std::max<std::size_t>(stride, 1);
  const mjModel* mp = &m;
  mjData* dp = &d;
  guarded([mp, dp] { mj_resetData(mp, dp); });
  // The object leaves the world: touching it is the point of a candidate, not a failure.
  const double away[7] = {0, 0, 1e3, 1, 0, 0, 0};
  for (int k = 0; k < 7; ++k) d.qpos[ix.object.qpos + k] = away[k];
  for (int f = 0; f < 2; ++f) {
    const int jnt = ix.finger_joint[f];
    d.qpos[ix.finger_qpos[f]] =
        std::clamp(0.5 * traj.finger_width, m.jnt_range[2 * jnt], m.jnt_range[2 * jnt + 1]);
  }
  auto is_robot = [&ix](int g) {  // a handful of geoms: a scan, no mask to allocate
    return std::find(ix.robot_geoms.begin(), ix.robot_geoms.end(), g) != ix.robot_geoms.end();
  };
  const int table = ix.object.support_geom;

  // The exact contact check (mj_collision, about 20 us here) only matters where a robot geom
  // comes near the table top (detail::table_clearance). The cheap bound runs first.
  auto hit_at = [&](std::size_t k) {
    const double* q = traj.q_at(k);
    for (int j = 0; j < ix.joints; ++j) d.qpos[ix.arm_qpos[j]] = q[j];
    guarded([mp, dp] { mj_kinematics(mp, dp); });
    const detail::TableClearance clear = detail::table_clearance(m, ix, d);
    if (clear.gap < 0 || (margin > 0 && clear.gap < margin)) return true;
    if (clear.axis_aligned && clear.gap >= detail::kTableNear) return false;
    guarded([mp, dp] { mj_collision(mp, dp); });
    for (int c = 0; c < d.ncon; ++c) {
      const mjContact& con = d.contact[c];
      const bool robot_table = (con.geom1 == table && is_robot(con.geom2)) ||
                               (con.geom2 == table && is_robot(con.geom1));
      if (robot_table && con.dist < 0) return true;
    }
    return false;
  };

  const std::size_t last = traj.steps() - 1;
  for (std::size_t k = stride - 1; k < last; k += stride) {
    if (hit_at(k)) return k;
  }
  if (hit_at(last)) return last;
  return std::nullopt;
}

std::optional<ArmConfig> home_posture(const mjModel& m, const PandaIndex& ix) {
  if (ix.home_key < 0) return std::nullopt;
  ArmConfig q{};
  const mjtNum* kq = m.key_qpos + static_cast<std::size_t>(ix.home_key) * m.nq;
  for (int j = 0; j < ix.joints; ++j) q[j] = kq[ix.arm_qpos[j]];
  return q;
}

void sample_candidates(const mjModel& m, const PandaIndex& ix, mjData& scratch,
                       const Belief& belief, const ArmConfig& q0, const CandidateConfig& cfg,
                       const Rng& rng, CandidateWorkspace& ws, CandidateSet& out) {
  check_config(cfg);
  if (belief.size() == 0) throw InputError("candidates: the belief has no particles");
  for (double v : q0) {
    if (!std::isfinite(v)) throw InputError("candidates: non-finite q0");
  }

  // Inverse CDF of the normalised weights for multinomial importance sampling.
  belief.weights(ws.cdf);  // (N_p)
  double acc = 0;
  for (double& c : ws.cdf) c = (acc += c);
  const std::vector<double>& cdf = ws.cdf;

  const Rng particle_rng = rng.split(RngPurpose::candidate_particle);
  const Rng point_rng = rng.split(RngPurpose::candidate_point);
  const Rng ik_rng = rng.split(RngPurpose::ik_restart);

  IkConfig approach_ik = cfg.ik;
  if (!approach_ik.rest_posture) {
    approach_ik.rest_posture = cfg.rest_posture ? cfg.rest_posture : home_posture(m, ix);
  }
  if (!approach_ik.rest_posture) approach_ik.rest_posture = q0;
  const auto stride =
      static_cast<std::size_t>(std::max(1.0, std::round(cfg.sweep_period / cfg.timing.dt)));
  ws.q0.resize(kMaxArmDof);
  for (int j = 0; j < kMaxArmDof; ++j) ws.q0[j] = q0[static_cast<std::size_t>(j)];
  ws.zero_velocity.setZero(kMaxArmDof);
  const bool poke = cfg.family == CandidateFamily::poke;
  ws.via.resize(poke ? 2 : 1, kMaxArmDof);  // (N_via x 7)

  // Accepted candidates are swapped into out.candidates, so every slot keeps its storage.
  std::size_t accepted = 0;
  out.counts = {};
  out.requested = cfg.count;
  const std::size_t max_attempts = cfg.max_attempts_factor * cfg.count;
  for (std::size_t a = 0; a < max_attempts && accepted < cfg.count; ++a) {
    ++out.counts.attempted;
    Candidate& c = ws.attempt;
    c.attempt = a;

    // Importance-sampled particle and a point in the object at its pose.
    Rng pr = particle_rng.split(a);
    const double u = pr.uniform() * cdf.back();
    c.particle = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()),
        cdf.size() - 1);
    Rng pt = point_rng.split(a);
    c.target = sample_point_in_object(belief.pose(c.particle), ix.object, pt);
    const Rng ik_a = ik_rng.split(a);
    if (poke) c.target[2] = std::max(c.target[2], cfg.min_target_z);
    // Fingers down, free yaw, from q0: poke's approach above the target, the paper's goal on it.
    IkTarget first;
    first.position = {c.target[0], c.target[1], c.target[2] + (poke ? cfg.approach_height : 0.0)};
    first.orientation = TcpOrientation::down_free_yaw;
    const IkResult ra = solve_ik(m, scratch, ix, first, q0, approach_ik, ik_a.split(0));
    if (!ra.success) {
      ++out.counts.ik_failed;
      continue;
    }
    c.q_approach = ra.q;
    c.yaw = tcp_yaw(tcp_pose(m, scratch, ix, ra.q).rotation);
    c.q_goal = ra.q;
    c.goal_position_error = ra.position_error;
    if (poke) {
      // The goal with the approach's yaw.
      IkTarget at;
      at.position = c.target;
      at.orientation = TcpOrientation::down_fixed_yaw;
      at.yaw = c.yaw;
      IkConfig goal_ik = cfg.ik;
      goal_ik.rest_posture = ra.q;
      const IkResult rg = solve_ik(m, scratch, ix, at, ra.q, goal_ik, ik_a.split(1));
      if (!rg.success) {
        ++out.counts.ik_failed;
        continue;
      }
      c.q_goal = rg.q;
      c.goal_position_error = rg.position_error;
    }

    // Rest-to-rest spline q0 -> approach -> goal (paper: q0 -> goal).
    for (int j = 0; j < kMaxArmDof; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      if (poke) ws.via(0, j) = c.q_approach[jj];
      ws.via(ws.via.rows() - 1, j) = c.q_goal[jj];
    }
    if (ws.spline) {
      ws.spline->assign(ws.q0, ws.via, ws.zero_velocity, ws.zero_velocity);
    } else {
      ws.spline.emplace(ws.q0, ws.via);
    }
    // Every slot gets room for the longest trajectory seen (plus headroom), so that swapping
    // candidates between slots never makes one grow.
    c.trajectory.q.reserve(ws.longest * kMaxArmDof);
    c.trajectory.dq.reserve(ws.longest * kMaxArmDof);
    sample_trajectory(*ws.spline, cfg.timing, c.trajectory);
    if (c.trajectory.steps() > ws.longest) ws.longest = c.trajectory.steps() * 3 / 2;
    c.trajectory.finger_width = cfg.finger_width;
    c.via_points.resize(static_cast<std::size_t>(ws.via.size()));
    for (int n = 0; n < ws.via.rows(); ++n) {
      for (int j = 0; j < kMaxArmDof; ++j) {
        c.via_points[static_cast<std::size_t>(n * kMaxArmDof + j)] = ws.via(n, j);
      }
    }
    if (!within_joint_limits(ix, c.trajectory, cfg.timing)) {
      ++out.counts.limit_violation;
      continue;
    }
    if (first_table_contact(m, ix, scratch, c.trajectory, stride,
                            poke ? 0.0 : cfg.paper_table_margin)) {
      ++out.counts.table_collision;
      continue;
    }
    ++out.counts.accepted;
    if (accepted < out.candidates.size()) {
      std::swap(out.candidates[accepted], c);
    } else {
      out.candidates.push_back(c);
    }
    ++accepted;
  }
  // A shortfall drops the slots beyond it (and their storage): they were not filled this time.
  out.candidates.resize(accepted);
}

CandidateSet sample_candidates(const mjModel& m, const PandaIndex& ix, mjData& scratch,
                               const Belief& belief, const ArmConfig& q0,
                               const CandidateConfig& cfg, const Rng& rng) {
  CandidateWorkspace ws;
  CandidateSet out;
  sample_candidates(m, ix, scratch, belief, q0, cfg, rng, ws, out);
  return out;
}

CandidateSet sample_candidates(const PandaScene& scene, const Belief& belief, const ArmConfig& q0,
                               const CandidateConfig& cfg, const Rng& rng) {
  const DataPtr d = make_data(*scene.model, "candidates");
  return sample_candidates(*scene.model, scene.index, *d, belief, q0, cfg, rng);
}

}  // namespace tbe
