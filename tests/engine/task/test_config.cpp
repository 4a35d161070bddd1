// The YAML episode config: the shipped example states the defaults, and bad files are rejected
// with one line naming the file and the key.
#include <doctest/doctest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/sim/simulated_config.hpp"

namespace fs = std::filesystem;

namespace {

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("tbe_test_config_" + name);
  std::ofstream(p) << text;
  return p;
}

// The one-line message of the InputError `load(p)` throws, "" if it throws none.
template <class Load>
std::string error_of(const fs::path& p, Load load) {
  try {
    load(p);
  } catch (const tbe::InputError& e) {
    return e.what();
  }
  return "";
}

std::string error_of(const fs::path& p) {
  return error_of(p, [](const fs::path& f) { tbe::load_episode_config(f); });
}

struct BadFile {
  std::string text, mentions;  // the file, and what its error message must say
};

// Each file is an error of one line that starts with the file's name and says `mentions`.
template <class Load>
void check_bad_files(const std::string& tag, std::span<const BadFile> cases, Load load) {
  int i = 0;
  for (const BadFile& k : cases) {
    const auto p = write(tag + std::to_string(i++) + ".yaml", k.text);
    CAPTURE(k.text);
    const std::string msg = error_of(p, load);
    CHECK(msg.find(p.string()) == 0);
    CHECK(msg.find(k.mentions) != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
  }
}

}  // namespace

TEST_CASE("values from the file override the base, and bad files are one-line errors") {
  const auto ok = write("ok.yaml",
                        "particles: 40\nweight_term: history\nprior_offset: [0.01, 0.2]\n"
                        "near_contact_margin: 0.005\ntouch_step_margin: 0.002\n"
                        "filter_touch_step_margin: 0.0015\n"
                        "reading_grouping: each\nearly_stop_force: 4\n"
                        "grasp_early_stop_force: 12\nscreen_particles: 30\nscreen_keep: 3\n"
                        "grasp_lateral_margin: 0.001\ngrasp_end_margin: 0.006\n"
                        "grasp_yaw_tolerance: 0.5\n");
  const auto c = tbe::load_episode_config(ok);
  CHECK(c.world.stop_force == 4.0);         // the robot's stop and its model in the rollouts
  CHECK(c.grasp.early_stop_force == 12.0);  // the grasp's own
  CHECK(c.grasp.lateral_margin == 0.001);   // the grasp predicate's margins
  CHECK(c.grasp.end_margin == 0.006);
  CHECK(c.grasp.yaw_tolerance == 0.5);
  CHECK(c.planner.strategy == tbe::PlanStrategy::screened(30, 3));
  CHECK(c.particles == 40);
  CHECK(c.planner.gain.weight_term == tbe::WeightTerm::history);
  CHECK(c.prior.offset[1] == 0.2);
  CHECK(c.world.near_contact_margin == 0.005);  // the planner's and the filter's
  CHECK(c.planner.touch_step_margin == 0.002);
  CHECK(c.filter.touch_step_margin == 0.0015);  // the filter's own
  CHECK(c.filter.grouping == tbe::ReadingGrouping::each);
  const BadFile cases[] = {
      {"particles: .nan\n", "'particles' must be finite"},
      {"sigma_pos: .inf\n", "'sigma_pos' must be finite"},
      {"particles: 0\n", "'particles'"},
      {"particles: -1\n", "'particles'"},
      {"particles: 1000000000\n", "'particles'"},
      {"particles: 2.5\n", "'particles'"},
      {"gamma: -3\n", "'gamma'"},
      {"alpha_tp: yes please\n", "'alpha_tp'"},
      {"alpha_tp: 1.5\n", "alpha"},
      {"grasp_threshold: 2\n", "grasp_threshold"},
      {"weight_term: fancy\n", "'weight_term'"},
      {"reading_grouping: pairs\n", "'reading_grouping' must be one of runs | each"},
      {"retreat_height: -0.1\n", "'retreat_height'"},
      {"touch_step_margin: -0.001\n", "'touch_step_margin'"},
      {"contact_noise: [0.01, 0.01]\n", "'contact_noise'"},
      {"contact_noise: [0.01, .nan, 0.1]\n", "'contact_noise'"},
      {"contact_replace_share: 1.5\n", "'contact_replace_share'"},
      {"score_sequence: maybe\n", "'score_sequence'"},
      {"move_steps: 2.5\n", "'move_steps'"},
      {"move_scale: .nan\n", "'move_scale' must be finite"},
      {"move_scale: -0.5\n", "'move_scale'"},
      {"move_history: 0\n", "'move_history'"},
      {"weight_floor_factor: 2\n", "'weight_floor_factor'"},
      {"prior_offset: 3\n", "'prior_offset'"},
      {"screen_particles: 2.5\n", "'screen_particles' must be a whole number"},
      {"screen_keep: 0\n", "'screen_keep' must be a whole number in [1, 10000]"},
      {"filter_touch_step_margin: -0.001\n", "'filter_touch_step_margin' must be in [0, 0.1] m"},
      {"filter_touch_step_margin: .inf\n", "'filter_touch_step_margin' must be finite"},
      {"early_stop_force: 0\n", "'early_stop_force'"},
      {"early_stop_force: .nan\n", "'early_stop_force' must be finite"},
      {"early_stop_force: 30\n", "'early_stop_force' must be in (0, 30) N"},
      {"grasp_early_stop_force: -2\n", "'grasp_early_stop_force'"},
      {"grasp_lateral_margin: -0.01\n", "'grasp_lateral_margin' must be in [-0.005, 0.05] m"},
      {"grasp_end_margin: .nan\n", "'grasp_end_margin' must be finite"},
      {"grasp_yaw_tolerance: 0\n", "'grasp_yaw_tolerance'"},
      {"unknown_thing: 1\n", "unknown key 'unknown_thing'"},
      {"\n[]: \n", "every key must be a plain name"},
      {"{a: b}: 1\n", "every key must be a plain name"},
      {"particles: [1\n", "not valid YAML"},
      {"- a\n- b\n", "mapping"},
      {"planning_dt: 0.003\n", "measurement_period"},
  };
  check_bad_files("bad", cases, [](const fs::path& f) { tbe::load_episode_config(f); });
  CHECK(error_of("/nonexistent/config.yaml").find("no such file") != std::string::npos);
  CHECK(error_of(fs::temp_directory_path()).find("is a directory") != std::string::npos);
}

TEST_CASE("the simulated robot's keys: truth-world mismatch, sensors and faults") {
  const auto ok = write("robot.yaml",
                        "particles: 30\ntruth_box_mass_scale: 1.5\ntruth_friction_scale: 0.7\n"
                        "truth_box_size_error: [0.002, -0.001, 0]\ntorque_noise_std: 0.1\n"
                        "torque_bias_max: 0.2\nobserver_gain: 50\nsensor_dropout_rate: 0.01\n"
                        "torque_bias_drift: [0.01, 0, 0, 0, 0, 0, -0.01]\n");
  const tbe::SimulatedEpisodeConfig c = tbe::load_simulated_config(ok);
  CHECK(c.episode.particles == 30);
  CHECK(c.robot.truth.box_mass_scale == 1.5);
  CHECK(c.robot.truth.friction_scale == 0.7);
  CHECK(c.robot.truth.box_size_error == std::array<double, 3>{0.002, -0.001, 0});
  CHECK(c.robot.sensor.torque_noise_std == 0.1);
  CHECK(c.robot.sensor.torque_bias_max == 0.2);
  CHECK(c.robot.sensor.observer_gain == 50);
  CHECK(c.robot.faults.sensor_dropout_rate == 0.01);
  CHECK(c.robot.faults.torque_bias_drift[0] == 0.01);
  CHECK(c.robot.faults.torque_bias_drift[6] == -0.01);
  const BadFile cases[] = {
      {"truth_box_mass_scale: 0\n", "'truth_box_mass_scale' must be in [0.01, 100]"},
      {"truth_friction_scale: .nan\n", "'truth_friction_scale' must be finite"},
      {"truth_box_size_error: [0.01, 0.01]\n", "'truth_box_size_error' must be a list of 3"},
      {"torque_noise_std: -1\n", "'torque_noise_std'"},
      {"observer_gain: 2000\n", "'observer_gain' must be in (0, 1000) 1/s"},
      {"sensor_dropout_rate: 1.5\n", "'sensor_dropout_rate' must be in [0, 1]"},
      {"torque_bias_drift: [0, 0, 0]\n", "'torque_bias_drift' must be a list of 7"},
      {"torque_bias_drift: [0, 0, 0, 0, 0, 0, .inf]\n", "'torque_bias_drift' must be a list of 7"},
      {"particles: 0\n", "'particles'"},
      {"truth_gravity: 3\n", "unknown key 'truth_gravity'"},
  };
  check_bad_files("robot_bad", cases, [](const fs::path& f) { tbe::load_simulated_config(f); });
}

TEST_CASE("YAML text reads through the same keys as a file") {
  const tbe::SimulatedEpisodeConfig c =
      tbe::parse_simulated_config("particles: 12\nobserver_gain: 40\n", "<kwargs>");
  CHECK(c.episode.particles == 12);
  CHECK(c.robot.sensor.observer_gain == 40);
  CHECK(tbe::parse_simulated_config("", "<kwargs>").episode.particles == 100);
  const auto error = [](const std::string& text) {
    try {
      tbe::parse_simulated_config(text, "<kwargs>");
    } catch (const tbe::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error("particle: 3\n") == "<kwargs>: unknown key 'particle'");
  CHECK(error("gamma: -1\n") == "<kwargs>: key 'gamma' must be in [0, 1000000] 1/m");
  CHECK(error("[1, 2\n").find("<kwargs>: not valid YAML") == 0);
}

TEST_CASE("the shipped experiment configs in tools/configs load") {
  const fs::path dir = fs::path(TBE_SCENE_DIR).parent_path() / "tools" / "configs";
  const auto mismatch = tbe::load_simulated_config(dir / "model_mismatch.yaml");
  CHECK(mismatch.robot.truth.box_mass_scale == 1.5);
  CHECK(mismatch.robot.truth.friction_scale == 0.8);
  const auto faults = tbe::load_simulated_config(dir / "sensor_faults.yaml");
  CHECK(faults.robot.faults.sensor_dropout_rate == 0.01);
  CHECK(faults.robot.faults.torque_bias_drift[4] == 0.01);
  const auto stop = tbe::load_simulated_config(dir / "early_stop_3n.yaml");
  CHECK(stop.episode.world.stop_force == 3.0);
  const auto screen = tbe::load_simulated_config(dir / "screen_25.yaml");
  CHECK(screen.episode.planner.strategy == tbe::PlanStrategy::screened(25, 4));
  const auto unpenalised = tbe::load_simulated_config(dir / "early_stop_unpenalised.yaml");
  CHECK(unpenalised.episode.filter.early_stop_likelihood == 1.0);
  const auto any = tbe::load_simulated_config(dir / "contact_trigger_any.yaml");
  CHECK(any.episode.filter.resample.contact_trigger == tbe::ContactTrigger::any);
  const auto paper = tbe::load_simulated_config(dir / "paper_filter.yaml");
  CHECK(paper.episode.filter.early_stop_likelihood == 1.0);
  CHECK(paper.episode.filter.resample.contact_trigger == tbe::ContactTrigger::last);
}

TEST_CASE("a scenario section sets the prior's modes, the truth draw and the episode's budget") {
  const auto p =
      write("scenario.yaml",
            "scenario:\n  name: three\n  truth: mixture\n  sigma_pos: 0.04\n"
            "  sigma_yaw: 0.3\n  max_iterations: 8\n  grasp_threshold: 0.8\n"
            "  modes:\n    - {centre: [0.5, -0.1, 0.0], weight: 2}\n"
            "    - {centre: [0.5, 0.1, 0.2]}\n    - {weight: 0, centre: [0.6, 0, -1]}\n");
  const tbe::EpisodeConfig c = tbe::load_episode_config(p);
  CHECK(c.scenario.name == "three");
  CHECK(c.scenario.truth == tbe::TruthDraw::mixture);
  REQUIRE(c.scenario.modes.size() == 3);
  CHECK(c.scenario.modes[0].y == -0.1);
  CHECK(c.scenario.modes[0].weight == 2);
  CHECK(c.scenario.modes[1].yaw == 0.2);
  CHECK(c.scenario.modes[1].weight == 1);  // the default weight
  CHECK(c.scenario.modes[2].weight == 0);
  CHECK(c.sigma_pos == 0.04);
  CHECK(c.sigma_yaw == 0.3);
  CHECK(c.max_iterations == 8);
  CHECK(c.grasp_threshold == 0.8);
  // The shipped scenarios load.
  const fs::path dir = fs::path(TBE_SCENE_DIR).parent_path() / "tools" / "scenarios";
  for (const char* name : {"paper", "three_modes", "tight_budget", "truth_at_mode_centre"}) {
    CAPTURE(name);
    const tbe::EpisodeConfig s = tbe::load_episode_config(dir / (std::string(name) + ".yaml"));
    CHECK(s.scenario.name == name);
  }
  CHECK(tbe::load_episode_config(dir / "tight_budget.yaml").max_iterations == 8);
  CHECK(tbe::load_episode_config(dir / "three_modes.yaml").scenario.modes.size() == 3);
  const tbe::EpisodeConfig paper = tbe::load_episode_config(dir / "paper.yaml");
  CHECK(paper.scenario.truth == tbe::TruthDraw::mixture);
  CHECK(tbe::load_episode_config(dir / "truth_at_mode_centre.yaml").scenario.prior ==
        tbe::PriorPlacement::around_truth);
  CHECK(paper.sigma_pos == 0.05);
  CHECK(paper.sigma_yaw == 0.4);
  CHECK(tbe::load_episode_config(fs::path(TBE_SCENE_DIR).parent_path() / "tools" / "configs" /
                                 "paper_filter.yaml")
            .filter.resample.move_steps == 0);
}

TEST_CASE("a bad scenario section is a one-line error naming the key") {
  const BadFile cases[] = {
      {"scenario: 3\n", "'scenario' must be a mapping"},
      {"scenario: {name: a b}\n", "letters, digits"},
      {"scenario: {nam: x}\n", "'scenario.nam' is not a scenario key"},
      {"scenario: {prior: around_truth, truth: mixture}\n", "cannot be placed around it"},
      {"scenario: {prior: around_truth, truth: nominal_uniform, modes: [{centre: [0.5, 0, 0]}]}\n",
       "around the truth has no modes"},
      {"scenario: {prior: somewhere}\n", "'scenario.prior' must be one of"},
      {"scenario: {truth: somewhere}\n", "'scenario.truth' must be one of"},
      {"scenario: {modes: []}\n", "'scenario.modes' must be a list of 1 to 16 modes"},
      {"scenario: {modes: [{centre: [0.5, 0]}]}\n", "'scenario.modes.centre' must be a list of 3"},
      {"scenario: {modes: [{centre: [0.5, 0, .nan]}]}\n", "must be finite"},
      {"scenario: {modes: [{weight: 1}]}\n", "needs a centre"},
      {"scenario: {modes: [{centre: [0.5, 0, 0], weight: -1}]}\n", "must not be negative"},
      {"scenario: {modes: [{centre: [0.5, 0, 0], weight: 0}]}\n", "must not all be 0"},
      {"scenario: {modes: [{centre: [0.5, 0, 0], size: 1}]}\n", "unknown field 'size'"},
      {"scenario: {max_iterations: 2.5}\n", "'scenario.max_iterations' must be a whole number"},
      {"scenario: {sigma_pos: -1}\n", "'scenario.sigma_pos' must be in [0, 1] m"},
  };
  check_bad_files("scenario", cases, [](const fs::path& f) { tbe::load_episode_config(f); });
}
