// Scenarios: where the true box of a simulated episode is drawn (tbe::random_true_pose) and where
// its prior's modes are, for the shipped scenario files and by hand.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace {

using namespace tbe;

const PandaScene& scene() {
  static const PandaScene s = PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_box.xml");
  return s;
}

EpisodeConfig shipped(const std::string& name) {
  return load_episode_config(std::string(TBE_SCENE_DIR) + "/../tools/scenarios/" + name + ".yaml");
}

}  // namespace

TEST_CASE("the paper scenario draws the true box from its own two-mode mixture") {
  const EpisodeConfig cfg = shipped("paper");
  const std::size_t n = 4000;
  double left = 0, sx2 = 0, sy2 = 0, syaw2 = 0;
  for (std::size_t e = 0; e < n; ++e) {
    const Pose p = random_true_pose(scene(), cfg, Rng(5).split(e));
    const double my = p.pos[1] < 0 ? -0.1 : 0.1;  // the modes are 20 cm apart in y
    left += p.pos[1] < 0;
    sx2 += (p.pos[0] - 0.5) * (p.pos[0] - 0.5);
    sy2 += (p.pos[1] - my) * (p.pos[1] - my);
    syaw2 += yaw_of(p.quat) * yaw_of(p.quat);
    CHECK(p.pos[2] == nominal_box_pose(scene()).pos[2]);
  }
  CHECK(std::abs(left / n - 0.5) < 4 * std::sqrt(0.25 / n));
  CHECK(std::sqrt(sx2 / n) == doctest::Approx(0.05).epsilon(0.05));
  CHECK(std::sqrt(sy2 / n) == doctest::Approx(0.05).epsilon(0.08));  // tails cross y = 0
  CHECK(std::sqrt(syaw2 / n) == doctest::Approx(0.4).epsilon(0.05));
  // The same episode index draws the same box.
  const Pose a = random_true_pose(scene(), cfg, Rng(5).split(3));
  const Pose b = random_true_pose(scene(), cfg, Rng(5).split(3));
  CHECK(a.pos == b.pos);
  CHECK(a.quat == b.quat);
}

TEST_CASE(
    "the default scenario is paper.yaml on the default scene: the same prior, the same truth") {
  const EpisodeConfig def;
  const EpisodeConfig paper = shipped("paper");
  CHECK(def.scenario.name == paper.scenario.name);
  CHECK(def.scenario.prior == PriorPlacement::fixed);
  const PriorConfig a =
      scenario_prior(scene(), def.scenario, def.prior, def.sigma_pos, def.sigma_yaw);
  const PriorConfig b =
      scenario_prior(scene(), paper.scenario, paper.prior, paper.sigma_pos, paper.sigma_yaw);
  REQUIRE(a.modes.size() == 2);
  REQUIRE(b.modes.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CAPTURE(k);
    CHECK(a.modes[k].pos == b.modes[k].pos);
    CHECK(a.modes[k].quat == b.modes[k].quat);
    CHECK(a.weights[k] == b.weights[k]);
  }
  CHECK(a.sigma_pos == b.sigma_pos);
  CHECK(a.sigma_yaw == b.sigma_yaw);
  for (std::size_t e = 0; e < 50; ++e) {
    const Pose x = random_true_pose(scene(), def, Rng(9).split(e));
    const Pose y = random_true_pose(scene(), paper, Rng(9).split(e));
    CHECK(x.pos == y.pos);
    CHECK(x.quat == y.quat);
  }
  // The default modes follow the scene's nominal box, not fixed coordinates.
  EpisodeConfig wide;
  wide.prior.offset = {0.02, 0.15};
  const PriorConfig w = scenario_prior(scene(), wide.scenario, wide.prior, 0.05, 0.4);
  const Pose nominal = nominal_box_pose(scene());
  CHECK(w.modes[0].pos[0] == doctest::Approx(nominal.pos[0] - 0.02));
  CHECK(w.modes[1].pos[1] == doctest::Approx(nominal.pos[1] + 0.15));
  // A prior placed around the truth has no fixed prior to give.
  EpisodeConfig easy = shipped("truth_at_mode_centre");
  CHECK_THROWS_AS(scenario_prior(scene(), easy.scenario, easy.prior, 0.05, 0.4), InputError);
}

TEST_CASE("mode_centre puts the truth on a mode's centre, nominal_uniform near the nominal box") {
  EpisodeConfig cfg = shipped("three_modes");
  cfg.scenario.truth = TruthDraw::mode_centre;
  int hits[3] = {};
  for (std::size_t e = 0; e < 300; ++e) {
    const Pose p = random_true_pose(scene(), cfg, Rng(2).split(e));
    bool on_one = false;
    for (int k = 0; k < 3; ++k) {
      const ScenarioMode& m = cfg.scenario.modes[static_cast<std::size_t>(k)];
      if (p.pos[0] == m.x && p.pos[1] == m.y && std::abs(yaw_of(p.quat) - m.yaw) < 1e-12) {
        on_one = true;
        ++hits[k];
      }
    }
    CHECK(on_one);
  }
  for (const int h : hits) CHECK(h > 60);  // each of three equal modes about 100 times
  const EpisodeConfig easy = shipped("truth_at_mode_centre");
  const Pose nominal = nominal_box_pose(scene());
  for (std::size_t e = 0; e < 200; ++e) {
    const Pose p = random_true_pose(scene(), easy, Rng(2).split(e));
    CHECK(std::abs(p.pos[0] - nominal.pos[0]) <= 0.03);
    CHECK(std::abs(p.pos[1] - nominal.pos[1]) <= 0.03);
    CHECK(std::abs(yaw_of(p.quat)) <= 0.3);
  }
}

TEST_CASE("an episode of a scenario with modes starts from those modes, wherever the truth is") {
  SimulatedEpisodeConfig cfg;
  cfg.episode = shipped("paper");
  cfg.episode.particles = 400;
  cfg.episode.max_iterations = 0;  // the prior, then the grasp
  for (const std::uint64_t seed : {1, 2}) {
    const EpisodeResult r = run_simulated_episode(
        scene(), cfg, random_true_pose(scene(), cfg.episode, Rng(seed)), Rng(seed), 1);
    const Belief& b = r.initial_belief;
    double n[2] = {}, mx[2] = {}, my[2] = {};
    for (std::size_t i = 0; i < b.size(); ++i) {
      const int k = b.y[i] < 0 ? 0 : 1;
      n[k] += 1;
      mx[k] += b.x[i];
      my[k] += b.y[i];
    }
    for (int k = 0; k < 2; ++k) {
      CAPTURE(k);
      CHECK(mx[k] / n[k] == doctest::Approx(0.5).epsilon(0.03));
      CHECK(my[k] / n[k] == doctest::Approx(k == 0 ? -0.1 : 0.1).epsilon(0.15));
    }
    CHECK(r.true_pose.pos == random_true_pose(scene(), cfg.episode, Rng(seed)).pos);
  }
}
