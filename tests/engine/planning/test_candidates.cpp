// Belief-dependent candidates on the real scene: targets inside the sampled particle's box, the
// trajectory ending with the tcp on the target, no table contact, honest counts, determinism.
#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/planning/candidates.hpp"

namespace {

using tbe::DataPtr;

struct Fixture {
  tbe::PandaScene scene = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_box.xml");
  DataPtr data = tbe::make_data(*scene.model);
  const mjModel& m() const { return *scene.model; }
  const tbe::PandaIndex& ix() const { return scene.index; }
  tbe::ArmConfig home() const { return *tbe::home_posture(m(), ix()); }
};

// The paper's bimodal prior around two box poses resting on the table.
tbe::Belief prior_belief(std::uint64_t seed, const tbe::PandaIndex& ix, std::size_t n = 100) {
  tbe::PriorConfig cfg;
  const double z = ix.box_half_size[2];
  cfg.modes[0].pos = {0.5, 0.12, z};
  cfg.modes[0].quat = tbe::with_yaw(0.3);
  cfg.modes[1].pos = {0.45, -0.12, z};
  cfg.modes[1].quat = tbe::with_yaw(-0.6);
  return tbe::sample_prior(cfg, n, tbe::Rng(seed).split(tbe::RngPurpose::prior));
}

// Is p inside the box of `pose` (half sizes `half`)?
bool inside_box(const tbe::Pose& pose, const std::array<double, 3>& half,
                const std::array<double, 3>& p) {
  mjtNum d[3] = {p[0] - pose.pos[0], p[1] - pose.pos[1], p[2] - pose.pos[2]};
  mjtNum inv[4] = {pose.quat[0], -pose.quat[1], -pose.quat[2], -pose.quat[3]};
  mjtNum local[3];
  mju_rotVecQuat(local, d, inv);
  for (int k = 0; k < 3; ++k) {
    if (std::abs(local[k]) > half[k] * (1 + 1e-12)) return false;
  }
  return true;
}

// An independent check of a trajectory against the table: MuJoCo's full mj_forward at every
// sample (box removed), any active contact between the table and a robot geom.
bool touches_table(const mjModel& m, const tbe::PandaIndex& ix, const tbe::JointTrajectory& t) {
  const DataPtr d = tbe::make_data(m);
  d->qpos[ix.box_qpos + 2] = -5.0;  // under the table and far from the robot
  for (int f = 0; f < 2; ++f) d->qpos[ix.finger_qpos[f]] = 0.5 * t.finger_width;
  for (std::size_t k = 0; k < t.steps(); ++k) {
    for (int j = 0; j < 7; ++j) d->qpos[ix.arm_qpos[j]] = t.q_at(k)[j];
    mj_forward(&m, d.get());
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const int other = con.geom1 == ix.table_geom   ? con.geom2
                        : con.geom2 == ix.table_geom ? con.geom1
                                                     : -1;
      if (other < 0 || other == ix.box_geom || con.dist >= 0) continue;
      return true;
    }
  }
  return false;
}

}  // namespace

TEST_CASE("candidates: a prior belief gives N_cand candidates that end on their target") {
  Fixture f;
  const tbe::Belief belief = prior_belief(1, f.ix());
  tbe::CandidateConfig cfg;
  const auto t0 = std::chrono::steady_clock::now();
  const tbe::CandidateSet set =
      tbe::sample_candidates(f.m(), f.ix(), *f.data, belief, f.home(), cfg, tbe::Rng(42));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& n = set.counts;
  MESSAGE("attempted " << n.attempted << ", ik_failed " << n.ik_failed << ", limit_violation "
                       << n.limit_violation << ", table_collision " << n.table_collision
                       << ", accepted " << n.accepted << " in " << secs << " s");
  CHECK(n.attempted == n.ik_failed + n.limit_violation + n.table_collision + n.accepted);
  CHECK(n.accepted == set.candidates.size());
  CHECK_FALSE(set.shortfall());
  REQUIRE(set.candidates.size() == cfg.count);

  double mean_duration = 0;
  for (const tbe::Candidate& c : set.candidates) {
    REQUIRE(c.particle < belief.size());
    CHECK(inside_box(belief.pose(c.particle), f.ix().box_half_size, c.target));
    const tbe::JointTrajectory& t = c.trajectory;
    REQUIRE(t.steps() > 0);
    CHECK(t.dt == cfg.timing.dt);
    REQUIRE(c.via_points.size() == 2 * 7);
    for (int j = 0; j < 7; ++j) {
      CHECK(t.q_at(t.steps() - 1)[j] == c.q_goal[j]);
      CHECK(c.via_points[7 + j] == c.q_goal[j]);
      CHECK(c.via_points[j] == c.q_approach[j]);
      CHECK(std::abs(t.dq_at(t.steps() - 1)[j]) < 1e-12);
    }
    // The tcp at the last sample sits on the target, fingers down; the approach is above it.
    const auto end = tbe::tcp_pose(f.m(), *f.data, f.ix(), c.q_goal);
    const double err = std::hypot(end.position[0] - c.target[0], end.position[1] - c.target[1],
                                  end.position[2] - c.target[2]);
    CHECK(err < 1e-3);
    CHECK(err == doctest::Approx(c.goal_position_error).epsilon(1e-6));
    CHECK(end.rotation[8] < -0.9999);
    const auto above = tbe::tcp_pose(f.m(), *f.data, f.ix(), c.q_approach);
    CHECK(above.position[2] == doctest::Approx(c.target[2] + cfg.approach_height).epsilon(1e-4));
    CHECK(std::abs(std::remainder(tbe::tcp_yaw(end.rotation) - c.yaw, 2 * std::numbers::pi)) <
          1e-3);
    CHECK(tbe::within_joint_limits(f.ix(), t, cfg.timing));
    CHECK_FALSE(touches_table(f.m(), f.ix(), t));
    mean_duration += t.duration() / static_cast<double>(set.candidates.size());
  }
  MESSAGE("mean candidate duration " << mean_duration << " s");
}

TEST_CASE("candidates: deterministic for a fixed seed, different for another") {
  Fixture f;
  const tbe::Belief belief = prior_belief(2, f.ix());
  tbe::CandidateConfig cfg;
  cfg.count = 6;
  const auto a = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(7));
  const auto b = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(7));
  const auto c = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(8));
  REQUIRE(a.candidates.size() == b.candidates.size());
  CHECK(a.counts.attempted == b.counts.attempted);
  for (std::size_t i = 0; i < a.candidates.size(); ++i) {
    CHECK(a.candidates[i].particle == b.candidates[i].particle);
    CHECK(a.candidates[i].target == b.candidates[i].target);
    CHECK(a.candidates[i].trajectory.q == b.candidates[i].trajectory.q);
    CHECK(a.candidates[i].trajectory.dq == b.candidates[i].trajectory.dq);
  }
  REQUIRE_FALSE(c.candidates.empty());
  CHECK(c.candidates[0].target != a.candidates[0].target);
}

TEST_CASE("candidates: importance sampling follows the weights") {
  Fixture f;
  tbe::Belief belief = prior_belief(3, f.ix(), 50);
  for (auto& l : belief.log_w) l = -std::numeric_limits<double>::infinity();
  belief.log_w[17] = 0.0;
  tbe::CandidateConfig cfg;
  cfg.count = 5;
  const auto set = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(9));
  REQUIRE_FALSE(set.candidates.empty());
  for (const auto& c : set.candidates) CHECK(c.particle == 17);
}

TEST_CASE("candidates: a belief out of reach reports a shortfall instead of looping") {
  Fixture f;
  tbe::Belief belief(10);
  for (std::size_t i = 0; i < belief.size(); ++i) {
    belief.set_pose(i, tbe::Pose{{3.0, 0.0, 0.03}, {1, 0, 0, 0}});
  }
  tbe::CandidateConfig cfg;
  cfg.count = 3;
  cfg.max_attempts_factor = 2;
  cfg.ik.restarts = 1;
  const auto set = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(10));
  CHECK(set.shortfall());
  CHECK(set.candidates.empty());
  CHECK(set.counts.attempted == 6);
  CHECK(set.counts.ik_failed == 6);
}

TEST_CASE("candidates: the sweep flags a motion into the table, not one above it") {
  Fixture f;
  tbe::IkTarget low;
  low.position = {0.5, 0.0, 0.002};  // fingertips reach below the tcp: into the table top
  const auto r = tbe::solve_ik(f.m(), *f.data, f.ix(), low, f.home(), tbe::IkConfig{}, tbe::Rng(1));
  REQUIRE(r.success);
  tbe::JointTrajectory t;
  t.q.assign(r.q.begin(), r.q.end());
  t.dq.assign(7, 0.0);
  CHECK(tbe::first_table_contact(f.m(), f.ix(), *f.data, t, 1).has_value());
  CHECK(touches_table(f.m(), f.ix(), t));
  tbe::IkTarget high = low;
  high.position[2] = 0.1;
  const auto h =
      tbe::solve_ik(f.m(), *f.data, f.ix(), high, f.home(), tbe::IkConfig{}, tbe::Rng(1));
  REQUIRE(h.success);
  t.q.assign(h.q.begin(), h.q.end());
  CHECK_FALSE(tbe::first_table_contact(f.m(), f.ix(), *f.data, t, 1).has_value());
}

TEST_CASE("candidates: invalid input throws InputError") {
  Fixture f;
  tbe::CandidateConfig cfg;
  CHECK_THROWS_AS(tbe::sample_candidates(f.scene, tbe::Belief{}, f.home(), cfg, tbe::Rng(1)),
                  tbe::InputError);
  cfg.count = 0;
  CHECK_THROWS_AS(
      tbe::sample_candidates(f.scene, prior_belief(1, f.ix()), f.home(), cfg, tbe::Rng(1)),
      tbe::InputError);
}
