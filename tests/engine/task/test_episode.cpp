// The episode loop against the simulated Panda: every iteration leaves a valid belief, the hand
// is withdrawn after a contact, sensor faults do not corrupt the belief, and a robot that stops
// ends the episode with a typed error.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "support/panda_paths.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_episode.hpp"

using namespace tbe;
using tbe::test::panda_scene;

namespace {

SimulatedEpisodeConfig small_episode() {
  SimulatedEpisodeConfig c;
  c.episode.particles = 20;
  c.episode.planner.candidates.count = 4;
  c.episode.max_iterations = 3;
  return c;
}

// The InputError an episode of `c` on the shipped scene throws, or "" if it runs.
std::string refusal(const SimulatedEpisodeConfig& c) {
  try {
    run_simulated_episode(panda_scene(), c, random_true_pose(panda_scene(), c.episode, Rng(4)),
                          Rng(4), 2);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void check_belief(const Belief& b, std::size_t n) {
  REQUIRE(b.size() == n);
  const auto w = b.weights();
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    CHECK(std::isfinite(b.x[i]));
    CHECK(std::isfinite(b.y[i]));
    CHECK(std::isfinite(b.z[i]));
    CHECK(w[i] >= 0);
    CHECK(w[i] <= 1);
    sum += w[i];
  }
  CHECK(sum == doctest::Approx(1.0));
}

}  // namespace

TEST_CASE("episode: valid beliefs, records and a withdrawal after each contact") {
  // The easy scenario (prior around the truth), so that three motions of four candidates touch.
  SimulatedEpisodeConfig c = small_episode();
  c.episode.scenario.prior = PriorPlacement::around_truth;
  c.episode.scenario.truth = TruthDraw::nominal_uniform;
  std::size_t seen = 0, contacts = 0;
  const EpisodeResult r =
      run_simulated_episode(panda_scene(), c, random_true_pose(panda_scene(), c.episode, Rng(7)),
                            Rng(7), 2, [&](const IterationRecord& rec) {
                              ++seen;
                              CHECK(rec.iteration == seen);
                              check_belief(rec.belief, 20);
                              CHECK(rec.q_meas.size() == rec.z.size() * kMaxArmDof);
                              CHECK(rec.ess >= 1.0);
                              CHECK(rec.ess <= 20.0 + 1e-9);
                              CHECK(std::isfinite(rec.h_w));
                              CHECK(std::isfinite(rec.h_omega));
                              CHECK(rec.grasp_probability >= 0);
                              CHECK(rec.grasp_probability <= 1);
                              // A motion that measured a contact is followed by the withdrawal (its
                              // IK cannot fail 8 cm above the table in front of the robot).
                              CHECK(rec.retreat == rec.contact);
                              contacts += rec.contact;
                            });
  CHECK(seen == r.iterations);
  CHECK(r.iterations >= 1);
  CHECK(r.iterations <= 3);
  CHECK(r.planning_latency_s.size() == r.iterations);
  CHECK(contacts >= 1);  // seed 7 touches the box twice within three motions
  MESSAGE("iterations ", r.iterations, ", with contact ", contacts, ", grasp ",
          to_string(r.grasp_end));
}

TEST_CASE("episode: sensor dropouts and bias drift leave a valid belief") {
  SimulatedEpisodeConfig c = small_episode();
  c.robot.faults.sensor_dropout_rate = 0.02;
  c.robot.faults.torque_bias_drift = {0.02, 0.02, 0.02, 0.02, 0.02, 0.0, 0.0};
  std::size_t seen = 0;
  const EpisodeResult r =
      run_simulated_episode(panda_scene(), c, random_true_pose(panda_scene(), c.episode, Rng(4)),
                            Rng(4), 2, [&](const IterationRecord& rec) {
                              ++seen;
                              check_belief(rec.belief, 20);
                            });
  CHECK(seen == r.iterations);
  CHECK(r.iterations >= 1);
}

TEST_CASE("episode: a robot that stops (missed cycles) ends it with a typed error") {
  SimulatedEpisodeConfig c = small_episode();
  c.robot.faults.missed_cycles = {{200, 50}};  // 50 lost commands in a row, early in motion 1
  CHECK_THROWS_AS(
      run_simulated_episode(panda_scene(), c, random_true_pose(panda_scene(), c.episode, Rng(4)),
                            Rng(4), 2),
      InputError);
}

TEST_CASE("episode: a config naming another robot than the scene's is refused") {
  SimulatedEpisodeConfig c = small_episode();
  c.episode.robot.stiffness[0] = 601;  // the scene was loaded with the Panda's 600
  CHECK(refusal(c).find("differs from the scene's robot") != std::string::npos);
}

TEST_CASE("episode: a config naming another object than the scene's is refused") {
  for (const ObjectSelection& other : {ObjectSelection{"cup", ""}, ObjectSelection{"", "floor"}}) {
    SimulatedEpisodeConfig c = small_episode();
    c.episode.object = other;  // the scene was loaded for its box on its table
    CAPTURE(other.body);
    CHECK(refusal(c).find("is not the scene's") != std::string::npos);
  }
  // The scene's own names are accepted (an empty name is the scene's choice).
  SimulatedEpisodeConfig c = small_episode();
  c.episode.object = panda_scene().index.object.selection();
  c.episode.max_iterations = 0;
  CHECK_NOTHROW(run_simulated_episode(
      panda_scene(), c, random_true_pose(panda_scene(), c.episode, Rng(4)), Rng(4), 2));
}

TEST_CASE("episode: the grasp on the true pose lifts the box from a hand far to the side") {
  // Where seed 1 of the main job grasped from after a push: the hand 18 cm to the side of the
  // box, 15 cm up. A single spline through the pre-grasp and grasp points overshot sideways
  // while descending and landed a finger on the box top; over it at rest, then straight down,
  // the fingers pass either side.
  const PandaScene& scene = panda_scene();
  const EpisodeConfig cfg;
  const PandaScene model = with_timestep(scene, cfg.world.time.planning_dt);
  Pose truth = nominal_box_pose(scene);
  truth.pos[0] = 0.507;
  truth.pos[1] = -0.071;
  truth.quat = with_yaw(0.018, truth.quat);
  SimulatedPanda sim(scene.model, {}, Rng(21));
  const JointState home = home_state(scene);
  sim.reset(truth, home.q);
  ControlLoop loop(sim);

  const DataPtr data = make_data(*model.model);
  mjData* d = data.get();
  IkTarget side;
  side.position = {0.497, -0.249, 0.148};
  side.orientation = TcpOrientation::down_fixed_yaw;
  const IkResult to_side = solve_ik(*model.model, *d, model.index, side, home.q, {}, Rng(2));
  REQUIRE(to_side.success);
  REQUIRE(execute_trajectory(loop, tbe::test::quintic(home.q, to_side.q, 2.0)).outcome.reason ==
          MotionEnd::finished);

  const std::string end = to_string(execute_grasp(model, loop, truth, cfg, Rng(1), *d));
  MESSAGE("grasp: ", end, ", box z ", sim.true_box_pose().pos[2], " m");
  CHECK(end == "finished,finished,finished,finished,finished");
  CHECK(sim.box_lifted(cfg.grasp.min_rise));
}

TEST_CASE("episode: the grasp runs at its own early-stop force and restores the loop's") {
  const PandaScene& scene = panda_scene();
  EpisodeConfig cfg;
  const PandaScene model = with_timestep(scene, cfg.world.time.planning_dt);
  const Pose truth = nominal_box_pose(scene);
  const DataPtr data = make_data(*model.model);
  const auto grasp = [&](double grasp_force, double loop_force) {
    SimulatedPanda sim(scene.model, {}, Rng(21));
    sim.reset(truth, home_state(scene).q);
    WorldModel world;
    world.stop_force = loop_force;
    ControlLoop loop(sim, {}, world);
    cfg.grasp.early_stop_force = grasp_force;
    const std::string end = to_string(execute_grasp(model, loop, truth, cfg, Rng(1), *data));
    CHECK(loop.early_stop_force() == loop_force);  // restored
    return std::make_pair(end, sim.box_lifted(cfg.grasp.min_rise));
  };
  // A localising threshold the grasp would trip (the squeeze, the box's 2 N on the lift) does
  // not reach the grasp at its default 10 N; a grasp threshold of 1 N ends a grasp motion early.
  const auto [end_10, lifted_10] = grasp(10.0, 1.0);
  MESSAGE("grasp at 10 N (loop at 1 N): ", end_10);
  CHECK(end_10 == "finished,finished,finished,finished,finished");
  CHECK(lifted_10);
  const auto [end_1, lifted_1] = grasp(1.0, 10.0);
  MESSAGE("grasp at 1 N (loop at 10 N): ", end_1);
  CHECK(end_1.find("early_stop_contact_force") != std::string::npos);
  MESSAGE("lifted at 1 N: ", lifted_1);
  cfg.grasp.early_stop_force = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(validate(cfg), InputError);
}

TEST_CASE("grasp_succeeds_on: the fingers' clearance and the box's ends, exactly") {
  // A box straight under the grasp: the finger capsules (axes at open_width / 2 + finger_radius)
  // keep finger_radius + lateral_margin from its 0.025 m half-width up to open_width / 2 -
  // lateral_margin - 0.025 m across; the closing line stays end_margin inside its 0.05 m
  // half-length; the yaw error is at most yaw_tolerance. Checked at the defaults and at margins
  // that let a finger graze the box (docs/results.md, "The predicate's margins, refitted").
  // Turning either box by pi changes nothing.
  const std::array<double, 3> half{0.05, 0.025, 0.03};
  const Pose est{{0.5, 0.0, 0.03}, with_yaw(0.4)};
  const auto at = [&](double x, double y, double yaw) {
    const double c = std::cos(0.4), s = std::sin(0.4);
    return Pose{{0.5 + c * x - s * y, s * x + c * y, 0.03}, with_yaw(0.4 + yaw)};
  };
  GraspConfig grazing;
  grazing.lateral_margin = -0.0005;
  grazing.end_margin = 0.0035;
  grazing.yaw_tolerance = 0.75;
  for (const GraspConfig& c : {GraspConfig{}, grazing}) {
    INFO("lateral_margin ", c.lateral_margin);
    const double across_max = 0.5 * c.open_width - c.lateral_margin - half[1];
    const double along_max = half[0] - c.end_margin;
    REQUIRE(across_max > 0.01);
    REQUIRE(along_max > 0.03);
    constexpr double e = 1e-4;
    CHECK(grasp_succeeds_on(est, est, half, c));
    CHECK(grasp_succeeds_on(est, at(0, across_max - e, 0), half, c));
    CHECK_FALSE(grasp_succeeds_on(est, at(0, across_max + e, 0), half, c));
    CHECK(grasp_succeeds_on(est, at(0, -across_max + e, 0), half, c));
    CHECK_FALSE(grasp_succeeds_on(est, at(0, -across_max - e, 0), half, c));
    CHECK(grasp_succeeds_on(est, at(along_max - e, 0, 0), half, c));
    CHECK_FALSE(grasp_succeeds_on(est, at(along_max + e, 0, 0), half, c));
    CHECK(grasp_succeeds_on(est, at(0, 0, c.yaw_tolerance - 0.01), half, c));
    CHECK_FALSE(grasp_succeeds_on(est, at(0, 0, c.yaw_tolerance + 0.01), half, c));
  }
  const GraspConfig g;
  for (const double along : {0.0, 0.02, 0.04}) {
    for (const double yaw : {-0.5, 0.0, 0.3}) {
      const Pose p = at(along, 0.005, yaw);
      Pose turned = p;
      turned.quat = with_yaw(3.14159265358979, p.quat);
      Pose est_turned = est;
      est_turned.quat = with_yaw(3.14159265358979, est.quat);
      CHECK(grasp_succeeds_on(est, p, half, g) == grasp_succeeds_on(est, turned, half, g));
      CHECK(grasp_succeeds_on(est, p, half, g) == grasp_succeeds_on(est_turned, p, half, g));
    }
  }
}

TEST_CASE("grasp_succeeds_on agrees with simulated grasps on either side of its boundary") {
  // Offsets from the grasp-tolerance grid (docs/results.md, "Grasp tolerance") where the truth
  // world's grasp and the prediction agree, away from the boundary. The earlier predicate (5 mm
  // clearance on the whole box outline, 3 cm along, 0.3 rad) called the first, third and fifth of
  // these failures.
  const PandaScene& scene = panda_scene();
  const SimulatedEpisodeConfig cfg;
  struct Offset {
    double along, across, yaw;
    bool lifts;
  };
  const Offset offsets[] = {
      {0.0, 0.007, 0.5, true},   {0.0, 0.0, 0.0, true},   {0.02, 0.01, 0.3, true},
      {0.03, -0.01, -0.2, true}, {0.04, 0.0, 0.0, true},  {0.0, 0.02, 0.0, false},
      {0.0, 0.0, 0.8, false},    {0.05, 0.0, 0.0, false}, {0.02, 0.015, -0.3, false},
  };
  int k = 0;
  for (const Offset& o : offsets) {
    const GraspTrial t =
        simulate_grasp_trial(scene, cfg, o.along, o.across, o.yaw, Rng(7).split(k++));
    INFO("along ", o.along, " across ", o.across, " yaw ", o.yaw, ": ", to_string(t.grasp_end));
    CHECK(t.lifted == o.lifts);
    CHECK(t.predicted == o.lifts);
  }
  CHECK_THROWS_AS(simulate_grasp_trial(scene, cfg, std::nan(""), 0, 0, Rng(1)), InputError);
}

TEST_CASE("grasp_estimate: the mode the grasp succeeds on most, whatever the particle order") {
  // Uniform weights, as after a systematic resampling: 40 particles in mode A listed first, 60
  // in mode B 10 cm away. "The highest-weight particle" would be particle 0, in A.
  const PandaScene& scene = panda_scene();
  const auto& half = scene.index.object.bound_half;
  const GraspConfig g;
  Belief b(100);
  for (std::size_t i = 0; i < 100; ++i) {
    const double jitter = 0.0005 * static_cast<double>(i % 5);
    const double y = i < 40 ? 0.1 : 0.0;
    b.set_pose(i, {{0.5 + jitter, y - jitter, 0.03}, with_yaw(0.01 * static_cast<double>(i % 3))});
  }
  const GraspEstimate e = grasp_estimate(b, half, g);
  CHECK(std::abs(e.pose.pos[1] - 0.0) < 0.005);
  CHECK(e.probability == doctest::Approx(0.6));
  CHECK(grasp_success_probability(b, half, g) == e.probability);
  // The probability is the share on which that grasp succeeds, checked particle by particle.
  double share = 0;
  for (std::size_t i = 0; i < b.size(); ++i) share += grasp_succeeds_on(e.pose, b.pose(i), half, g);
  CHECK(e.probability == doctest::Approx(share / 100.0));
  // Weight decides between the modes, not the count.
  for (std::size_t i = 0; i < 40; ++i) b.log_w[i] = std::log(3.0);
  b.normalise();
  CHECK(std::abs(grasp_estimate(b, half, g).pose.pos[1] - 0.1) < 0.005);
  CHECK_THROWS_AS(grasp_estimate(Belief{}, half, g), InputError);
}
