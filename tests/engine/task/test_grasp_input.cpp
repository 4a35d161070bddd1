// The task's entry points refuse what is not a number or not physically meaningful (issue 37,
// items 6 and 7): a NaN pose, belief or half size never gives a grasp answer; the filter weights
// only the belief it predicted and takes only a prior it can use; a scenario's modes must lie on
// the table within the arm's reach, checked before the episode moves the robot.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "support/panda_paths.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_episode.hpp"
#include "tbe/sim/simulated_panda.hpp"

using namespace tbe;
using tbe::test::panda_scene;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The message of the InputError that f throws ("" if it throws none).
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

Belief paper_belief(std::size_t n) {
  return sample_prior(bimodal_prior(nominal_box_pose(panda_scene())), n, Rng(1));
}

}  // namespace

TEST_CASE("grasp: a NaN pose, belief or half size is an InputError naming it, never an answer") {
  const GraspConfig g;
  const Pose box = nominal_box_pose(panda_scene());
  const std::array<double, 3> half = panda_scene().index.object.bound_half;
  REQUIRE(grasp_succeeds_on(box, box, half, g));  // the grasp on the box itself succeeds

  for (const double bad : {kNaN, kInf}) {
    Pose p = box;
    p.pos[0] = bad;
    CHECK(contains(input_error([&] { grasp_succeeds_on(box, p, half, g); }),
                   "grasp_succeeds_on: particle: position x"));
    CHECK(contains(input_error([&] { grasp_succeeds_on(p, box, half, g); }),
                   "grasp_succeeds_on: estimate"));
    p = box;
    p.quat[3] = bad;
    CHECK(contains(input_error([&] { grasp_succeeds_on(box, p, half, g); }), "quaternion"));
    CHECK(contains(input_error([&] {
                     grasp_succeeds_on(box, box, {bad, bad, bad}, g);
                   }),
                   "grasp_succeeds_on: half_size"));
  }
  Pose skew = box;
  skew.quat = {2, 0, 0, 0};  // not unit: yaw_of would misread it
  CHECK(contains(input_error([&] { grasp_succeeds_on(box, skew, half, g); }), "norm 2"));
  CHECK(contains(input_error([&] {
                   grasp_succeeds_on(box, box, {0.05, 0.0, 0.03}, g);
                 }),
                 "half size 1 is 0"));

  const Belief good = paper_belief(30);
  const double p_good = grasp_success_probability(good, half, g);
  CHECK(p_good >= 0);
  CHECK(p_good <= 1);
  const auto refused = [&](Belief b, const std::string& part) {
    CHECK(contains(input_error([&] { grasp_estimate(b, half, g); }), "grasp_estimate: belief"));
    const std::string m = input_error([&] { grasp_success_probability(b, half, g); });
    INFO(m);
    CHECK(contains(m, "grasp_success_probability: belief: particle 4: " + part));
  };
  Belief b = good;
  b.x[4] = kNaN;
  refused(b, "position x is nan");
  b = good;
  b.qz[4] = kNaN;
  refused(b, "quaternion");
  b = good;
  b.log_w[4] = kInf;  // +inf is not "certain": it makes every weight NaN
  refused(b, "log-weight is inf");
  b = good;
  b.log_w[4] = kNaN;
  refused(b, "log-weight is nan");
  b = good;
  b.log_w[4] = -kInf;  // weight 0 is a weight
  CHECK(std::isfinite(grasp_success_probability(b, half, g)));
  CHECK(contains(input_error([&] {
                   grasp_success_probability(good, {kNaN, 0.025, 0.03}, g);
                 }),
                 "grasp_success_probability: half_size: half size 0 is nan"));
}

TEST_CASE("object grasp: the load-time check and the inputs it refuses") {
  const GraspConfig g;
  const Pose est{{0.5, -0.05, 0.0299}, with_yaw(0.25)};
  const auto cylinder = [](double r, double half_height) {
    return kernels::ObjectShape({kernels::ObjectGeom{
        kernels::ShapeType::cylinder, {r, half_height, 0}, {}, {1, 0, 0, 0}, {}}});
  };
  // The gripper closes on the box and on a 6 cm cylinder; not on a 6.22 cm one in any direction.
  CHECK_NOTHROW(check_graspable(kernels::ObjectShape::box({0.05, 0.025, 0.03}), est, g));
  CHECK_NOTHROW(check_graspable(cylinder(0.0309, 0.03), est, g));
  const std::string m = input_error([&] { check_graspable(cylinder(0.0311, 0.03), est, g); });
  CHECK(m ==
        "object: the gripper cannot close on it in any direction: its narrowest horizontal width "
        "0.0622 m is at least open_width - 2 finger_radius = 0.062 m (set `grasp: none` to "
        "localise it without a grasp)");
  GraspConfig none = g;
  none.mode = GraspMode::none;
  CHECK_NOTHROW(check_graspable(cylinder(0.0311, 0.03), est, none));
  Pose bad = est;
  bad.pos[0] = std::nan("");
  CHECK(input_error([&] {
          grasp_target(bad, cylinder(0.02, 0.03), g);
        }).find("grasp_target: estimate") == 0);
  CHECK(input_error([&] {
          grasp_succeeds_on(est, bad, cylinder(0.02, 0.03), g);
        }).find("grasp_succeeds_on: particle") == 0);
  CHECK(input_error([&] { grasp_estimate(Belief{}, cylinder(0.02, 0.03), g); }) ==
        "grasp_estimate: the belief is empty");
}

TEST_CASE("filter: update refuses a belief other than the one predict() rolled out") {
  const PandaScene& scene = panda_scene();
  RolloutPool pool(scene.model, 1);
  ParticleFilter pf(scene, pool);
  JointState start;
  ExecutedMotion mo;
  mo.commands =
      tbe::test::cartesian_path({{0.47, 0.045, 0.12}, {0.47, 0.045, 0.06}}, 0.3, 0.0, start);
  mo.start = start;
  mo.z.assign(mo.commands.steps() / pf.measurement().period_steps, 0);

  Belief b1 = paper_belief(8);
  Belief b2 = sample_prior(bimodal_prior(nominal_box_pose(scene)), 8, Rng(2));  // same size
  pf.predict(b1, mo);
  CHECK(contains(input_error([&] { pf.update(b2, mo); }),
                 "ParticleFilter::update: belief is not the one the last predict() rolled out"));
  Belief moved = b1;
  moved.x[3] += 0.01;  // the predicted belief, a pose changed since
  CHECK_THROWS_AS(pf.update(moved, mo), InputError);
  Belief reweighted = b1;  // the same poses, other weights: the distances still hold
  reweighted.log_w[0] = -kInf;
  const Belief copy = b1;
  CHECK_NOTHROW(pf.update(reweighted, mo));
  Belief again = copy;  // a copy of the predicted belief is that belief
  CHECK_NOTHROW(pf.update(again, mo));
  CHECK_NOTHROW(pf.update(b1, mo));
  // A predict() of b2 pairs with b2 and no longer with b1.
  pf.predict(b2, mo);
  CHECK_NOTHROW(pf.update(b2, mo));
  CHECK_THROWS_AS(pf.update(b1, mo), InputError);
}

TEST_CASE("prior: bimodal_prior and set_prior refuse a NaN mode, set_prior no modes") {
  RolloutPool pool(panda_scene().model, 1);
  ParticleFilter pf(panda_scene(), pool);
  Pose centre = nominal_box_pose(panda_scene());
  const PriorConfig prior = bimodal_prior(centre);
  CHECK_NOTHROW(pf.set_prior(prior));
  centre.pos[0] = kNaN;
  CHECK(contains(input_error([&] { bimodal_prior(centre); }),
                 "bimodal_prior: centre: position x is nan"));
  PriorModes nan_offset;
  nan_offset.offset[1] = kInf;
  CHECK_THROWS_AS(bimodal_prior(nominal_box_pose(panda_scene()), nan_offset), InputError);
  PriorConfig none = prior;
  none.modes.clear();
  none.weights.clear();
  CHECK(contains(input_error([&] { pf.set_prior(none); }),
                 "ParticleFilter::set_prior: the prior needs at least one mode"));
  PriorConfig nan_mode = prior;
  nan_mode.modes[1].pos[1] = kNaN;
  CHECK(contains(input_error([&] { pf.set_prior(nan_mode); }),
                 "ParticleFilter::set_prior: prior.modes[1]: position y is nan"));
  nan_mode = prior;
  nan_mode.modes[0].quat = {kNaN, 0, 0, 0};
  CHECK(contains(input_error([&] { pf.set_prior(nan_mode); }), "prior.modes[0]: quaternion"));
}

TEST_CASE("scenario: a mode off the table, at the base or out of reach is refused by name") {
  const PandaScene& scene = panda_scene();
  const auto prior = [&](double x, double y) {
    ScenarioConfig s;
    s.modes = {{0.5, -0.1, 0.0, 1.0}, {x, y, 0.0, 1.0}};
    return scenario_prior(scene, s, {}, 0.05, 0.4);
  };
  // The shipped scenarios' modes (tools/scenarios/) and the paper's default are fine.
  CHECK_NOTHROW(prior(0.5, 0.1));
  CHECK_NOTHROW(prior(0.62, 0.0));
  CHECK_NOTHROW(scenario_prior(scene, ScenarioConfig{}, {}, 0.05, 0.4));
  const auto message = [&](double x, double y) { return input_error([&] { prior(x, y); }); };
  // Off the table (scenes/panda_box.xml: x in [-0.25, 0.95], y in [-0.6, 0.6]).
  CHECK(contains(message(5.0, 0.0), "scenario.modes[1]: centre (5, 0) is off the table"));
  CHECK(contains(message(0.5, 0.7), "is off the table"));
  CHECK(contains(message(1e300, 0.0), "scenario.modes[1]: centre (1e+300, 0) is off the table"));
  // On the table, but at the robot's base or beyond the arm's reach.
  CHECK(contains(message(0.0, 0.0),
                 "scenario.modes[1]: centre (0, 0) is 0 m from the robot's "
                 "base, closer than 0.2 m"));
  CHECK(contains(message(0.9, 0.3), "beyond the arm's reach (0.855 m)"));
  CHECK(contains(message(kNaN, 0.0), "scenario.modes[1]: centre (nan, 0) is not finite"));
  // Without modes, the modes the prior offset puts about the nominal box.
  PriorModes wide;
  wide.offset = {0.0, 0.7};
  CHECK(contains(input_error([&] { scenario_prior(scene, ScenarioConfig{}, wide, 0.05, 0.4); }),
                 "prior_offset (the mode at nominal - offset)"));
  CHECK_NOTHROW(validate_box_position(scene, 0.5, 0.0, "x"));
}

TEST_CASE("episode: a mode off the table or a NaN truth ends it before any motion") {
  const PandaScene& scene = panda_scene();
  SimulatedEpisodeConfig c;
  c.episode.particles = 10;
  c.episode.max_iterations = 1;
  c.episode.scenario.modes = {{0.5, 0.0, 0.0, 1.0}, {0.0, 0.0, 0.0, 1.0}};  // at the base
  const Pose truth = nominal_box_pose(scene);
  const auto episode = [&](const Pose& t) {
    SimulatedPanda sim(scene.model, c.robot, Rng(1));
    sim.reset(truth, home_state(scene).q);
    ControlLoop loop(sim);
    bool judged = false, iterated = false;
    const std::string m = input_error([&] {
      run_episode(
          scene, loop, t, c.episode, Rng(1), 1, [&] { return judged = true; },
          [&](const IterationRecord&) { iterated = true; });
    });
    CHECK_FALSE(judged);
    CHECK_FALSE(iterated);
    CHECK(sim.truth_data().time == 0.0);  // not one cycle ran
    return m;
  };
  CHECK(contains(episode(truth), "scenario.modes[1]: centre (0, 0)"));
  c.episode.scenario.modes.clear();
  Pose nan_truth = truth;
  nan_truth.pos[2] = kNaN;
  CHECK(contains(episode(nan_truth), "run_episode: true_pose: position z is nan"));
}
