// Belief-dependent candidates on the real scene, both families: targets inside (and, for the
// paper family, uniform in) the sampled particle's box, the trajectory ending with the tcp on
// the target, no table contact, honest counts, determinism.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <vector>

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
  const double z = ix.object.bound_half[2];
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
  d->qpos[ix.object.qpos + 2] = -5.0;  // under the table and far from the robot
  for (int f = 0; f < 2; ++f) d->qpos[ix.finger_qpos[f]] = 0.5 * t.finger_width;
  for (std::size_t k = 0; k < t.steps(); ++k) {
    for (int j = 0; j < 7; ++j) d->qpos[ix.arm_qpos[j]] = t.q_at(k)[j];
    mj_forward(&m, d.get());
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const int other = con.geom1 == ix.object.support_geom   ? con.geom2
                        : con.geom2 == ix.object.support_geom ? con.geom1
                                                              : -1;
      if (other < 0 || other == ix.object.geoms.front() || con.dist >= 0) continue;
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
    CHECK(inside_box(belief.pose(c.particle), f.ix().object.bound_half, c.target));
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
  CHECK_FALSE(tbe::first_table_contact(f.m(), f.ix(), *f.data, t, 1, 0.05).has_value());
  // A hand a little above the table: clear, but within a margin of 5 cm.
  tbe::IkTarget near = low;
  near.position[2] = 0.025;
  const auto n =
      tbe::solve_ik(f.m(), *f.data, f.ix(), near, f.home(), tbe::IkConfig{}, tbe::Rng(1));
  REQUIRE(n.success);
  t.q.assign(n.q.begin(), n.q.end());
  CHECK_FALSE(tbe::first_table_contact(f.m(), f.ix(), *f.data, t, 1).has_value());
  CHECK_FALSE(touches_table(f.m(), f.ix(), t));
  CHECK(tbe::first_table_contact(f.m(), f.ix(), *f.data, t, 1, 0.05).has_value());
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

namespace {

// p in the box frame of `pose`, as shares of the half sizes (each in [-1, 1] inside the box).
std::array<double, 3> box_local(const tbe::Pose& pose, const std::array<double, 3>& half,
                                const std::array<double, 3>& p) {
  mjtNum d[3] = {p[0] - pose.pos[0], p[1] - pose.pos[1], p[2] - pose.pos[2]};
  mjtNum inv[4] = {pose.quat[0], -pose.quat[1], -pose.quat[2], -pose.quat[3]};
  mjtNum local[3];
  mju_rotVecQuat(local, d, inv);
  return {local[0] / half[0], local[1] / half[1], local[2] / half[2]};
}

// Pearson's statistic of `counts` against equal expected counts.
double chi_square(const std::vector<int>& counts) {
  double n = 0;
  for (int c : counts) n += c;
  const double e = n / static_cast<double>(counts.size());
  double x = 0;
  for (int c : counts) x += (c - e) * (c - e) / e;
  return x;
}

// Volume uniformity of points given as box shares: per-octant counts (7 degrees of freedom) and,
// per axis, four equal slabs (3 each; a pile-up toward the centre or a face shows there), each
// against its chi-square 0.999 quantile.
void check_uniform_in_volume(const std::vector<std::array<double, 3>>& u) {
  std::vector<int> octant(8, 0);
  std::vector<std::vector<int>> slab(3, std::vector<int>(4, 0));
  for (const auto& p : u) {
    octant[(p[0] > 0) + 2 * (p[1] > 0) + 4 * (p[2] > 0)] += 1;
    for (int k = 0; k < 3; ++k) {
      slab[k][std::clamp(static_cast<int>((p[k] + 1) * 2), 0, 3)] += 1;
    }
  }
  MESSAGE("chi-square: octants " << chi_square(octant) << ", slabs x " << chi_square(slab[0])
                                 << " y " << chi_square(slab[1]) << " z " << chi_square(slab[2]));
  CHECK(chi_square(octant) < 24.32);
  for (int k = 0; k < 3; ++k) CHECK(chi_square(slab[k]) < 16.27);
}

tbe::CandidateConfig paper_family() {
  tbe::CandidateConfig cfg;
  cfg.family = tbe::CandidateFamily::paper;
  return cfg;
}

}  // namespace

TEST_CASE("candidates: a point in the box is uniform in its volume") {
  const tbe::Pose pose{{0.5, 0.1, 0.03}, tbe::with_yaw(0.7)};
  const std::array<double, 3> half{0.05, 0.025, 0.03};
  tbe::Rng rng(5);
  std::vector<std::array<double, 3>> u;
  for (int i = 0; i < 4000; ++i) {
    const auto p = tbe::sample_point_in_box(pose, half, rng);
    const auto s = box_local(pose, half, p);
    for (double v : s) REQUIRE(std::abs(v) <= 1 + 1e-12);
    u.push_back(s);
  }
  check_uniform_in_volume(u);
}

TEST_CASE("candidates: the paper family's targets are uniform in the particle's box") {
  // Boxes held 30 cm above the table: no target is lost to the table or to reach, so the accepted
  // candidates' targets are the drawn ones, as drawn (no raise).
  Fixture f;
  tbe::Belief belief = prior_belief(4, f.ix(), 40);
  for (std::size_t i = 0; i < belief.size(); ++i) belief.z[i] += 0.3;
  tbe::CandidateConfig cfg = paper_family();
  cfg.count = 400;
  const auto set = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(11));
  MESSAGE("attempted " << set.counts.attempted << ", ik_failed " << set.counts.ik_failed
                       << ", limit_violation " << set.counts.limit_violation << ", table_collision "
                       << set.counts.table_collision);
  REQUIRE(set.candidates.size() == cfg.count);
  CHECK(set.counts.attempted == cfg.count);  // every drawn target kept: the test sees them all
  std::vector<std::array<double, 3>> u;
  for (const tbe::Candidate& c : set.candidates) {
    CHECK(inside_box(belief.pose(c.particle), f.ix().object.bound_half, c.target));
    u.push_back(box_local(belief.pose(c.particle), f.ix().object.bound_half, c.target));
  }
  check_uniform_in_volume(u);
}

TEST_CASE("candidates: the paper family ends on the IK configuration of the unraised target") {
  Fixture f;
  tbe::CandidateConfig cfg = paper_family();
  std::size_t below = 0, n = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const tbe::Belief belief = prior_belief(seed, f.ix());
    const auto set = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(20 + seed));
    const auto& k = set.counts;
    MESSAGE("attempted " << k.attempted << ", ik_failed " << k.ik_failed << ", limit_violation "
                         << k.limit_violation << ", table_collision " << k.table_collision);
    CHECK(k.attempted == k.ik_failed + k.limit_violation + k.table_collision + k.accepted);
    REQUIRE(set.candidates.size() == cfg.count);
    const tbe::ArmConfig q0 = f.home();
    for (const tbe::Candidate& c : set.candidates) {
      ++n;
      CHECK(inside_box(belief.pose(c.particle), f.ix().object.bound_half, c.target));
      below += c.target[2] < cfg.min_target_z;
      const tbe::JointTrajectory& t = c.trajectory;
      REQUIRE(t.steps() > 0);
      REQUIRE(c.via_points.size() == 7);
      CHECK(c.q_approach == c.q_goal);
      // One segment, rest to rest: q0 + (q_goal - q0) (3 s^2 - 2 s^3), s = (k + 1) dt / T.
      const double T = t.duration();
      double worst = 0;
      for (std::size_t s = 0; s < t.steps(); ++s) {
        const double u = static_cast<double>(s + 1) * t.dt / T;
        for (int j = 0; j < 7; ++j) {
          const double q = q0[j] + (c.q_goal[j] - q0[j]) * (3 * u * u - 2 * u * u * u);
          worst = std::max(worst, std::abs(t.q_at(s)[j] - q));
        }
      }
      CHECK(worst < 1e-9);
      for (int j = 0; j < 7; ++j) {
        CHECK(c.via_points[j] == c.q_goal[j]);
        CHECK(t.q_at(t.steps() - 1)[j] == c.q_goal[j]);
        CHECK(std::abs(t.dq_at(t.steps() - 1)[j]) < 1e-12);
      }
      const auto end = tbe::tcp_pose(f.m(), *f.data, f.ix(), c.q_goal);
      CHECK(std::hypot(end.position[0] - c.target[0], end.position[1] - c.target[1],
                       end.position[2] - c.target[2]) < 1e-3);
      CHECK(end.rotation[8] < -0.9999);
      CHECK(std::abs(std::remainder(tbe::tcp_yaw(end.rotation) - c.yaw, 2 * std::numbers::pi)) <
            1e-3);
      CHECK(tbe::within_joint_limits(f.ix(), t, cfg.timing));
      CHECK_FALSE(touches_table(f.m(), f.ix(), t));  // MuJoCo's own contacts, every sample
    }
  }
  MESSAGE(below << " of " << n << " targets below poke's min_target_z");
  CHECK(below > 0);  // not raised
}

TEST_CASE("candidates: the paper family is deterministic, and poke is its own family") {
  Fixture f;
  const tbe::Belief belief = prior_belief(2, f.ix());
  tbe::CandidateConfig cfg = paper_family();
  cfg.count = 6;
  const auto a = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(7));
  const auto b = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(7));
  REQUIRE(a.candidates.size() == b.candidates.size());
  for (std::size_t i = 0; i < a.candidates.size(); ++i) {
    CHECK(a.candidates[i].trajectory.q == b.candidates[i].trajectory.q);
  }
  cfg.family = tbe::CandidateFamily::poke;
  const auto p = tbe::sample_candidates(f.scene, belief, f.home(), cfg, tbe::Rng(7));
  REQUIRE_FALSE(p.candidates.empty());
  CHECK(p.candidates[0].via_points.size() == 14);
  CHECK(p.candidates[0].trajectory.q != a.candidates[0].trajectory.q);
  CHECK(tbe::to_string(tbe::CandidateFamily::paper) == "paper");
  CHECK(tbe::to_string(tbe::CandidateFamily::poke) == "poke");
}
