// The YAML episode config: the shipped example states the defaults, and bad files are rejected
// with one line naming the file and the key.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tbe/engine/config.hpp"
#include "tbe/engine/errors.hpp"

namespace fs = std::filesystem;

namespace {

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("tbe_test_config_" + name);
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const fs::path& p) {
  try {
    tbe::load_episode_config(p);
  } catch (const tbe::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("tools/example_config.yaml holds exactly the defaults") {
  const fs::path example = fs::path(TBE_SCENE_DIR).parent_path() / "tools" / "example_config.yaml";
  const tbe::EpisodeConfig d;
  const tbe::EpisodeConfig c = tbe::load_episode_config(example);
  CHECK(c.particles == d.particles);
  CHECK(c.planner.candidates.count == d.planner.candidates.count);
  CHECK(c.planner.gain.rho == d.planner.gain.rho);
  CHECK(c.planner.gain.params.alpha_tp == d.planner.gain.params.alpha_tp);
  CHECK(c.planner.gain.params.alpha_fp == d.planner.gain.params.alpha_fp);
  CHECK(c.planner.gain.params.gamma == d.planner.gain.params.gamma);
  CHECK(c.filter.measurement.params.gamma == d.filter.measurement.params.gamma);
  CHECK(c.filter.measurement.grouping == d.filter.measurement.grouping);
  CHECK(c.grasp_threshold == d.grasp_threshold);
  CHECK(c.max_iterations == d.max_iterations);
  CHECK(c.sigma_pos == d.sigma_pos);
  CHECK(c.sigma_yaw == d.sigma_yaw);
  CHECK(c.prior.offset == d.prior.offset);
  CHECK(c.planner.gain.yaw_scale == d.planner.gain.yaw_scale);
  CHECK(c.planner.eval_period == d.planner.eval_period);
  CHECK(c.planner.near_contact_margin == d.planner.near_contact_margin);
  CHECK(c.filter.near_contact_margin == d.filter.near_contact_margin);
  CHECK(c.planner.touch_step_margin == d.planner.touch_step_margin);
  CHECK(c.planning_dt == d.planning_dt);
  CHECK(c.measurement_period == d.measurement_period);
  CHECK(c.contact_threshold == d.contact_threshold);
  CHECK(c.planner.candidates.approach_height == d.planner.candidates.approach_height);
  CHECK(c.planner.candidates.timing.velocity_scale == d.planner.candidates.timing.velocity_scale);
  CHECK(c.settle_time == d.settle_time);
  CHECK(c.retreat_height == d.retreat_height);
  const auto& r = c.filter.resample;
  const auto& rd = d.filter.resample;
  CHECK(r.weight_floor_factor == rd.weight_floor_factor);
  CHECK(r.contact_samples == rd.contact_samples);
  CHECK(r.contact_noise.x == rd.contact_noise.x);
  CHECK(r.contact_noise.yaw == rd.contact_noise.yaw);
  CHECK(r.contact_replace_share == rd.contact_replace_share);
  CHECK(r.score_sequence == rd.score_sequence);
  CHECK(r.score_history == rd.score_history);
  CHECK(r.move_steps == rd.move_steps);
  CHECK(r.move_scale == rd.move_scale);
  CHECK(r.move_history == rd.move_history);
  CHECK(r.systematic_jitter.y == rd.systematic_jitter.y);
}

TEST_CASE("values from the file override the base, and bad files are one-line errors") {
  const auto ok = write("ok.yaml",
                        "particles: 40\nweight_term: history\nprior_offset: [0.01, 0.2]\n"
                        "near_contact_margin: 0.005\ntouch_step_margin: 0.002\n"
                        "reading_grouping: each\n");
  const auto c = tbe::load_episode_config(ok);
  CHECK(c.particles == 40);
  CHECK(c.planner.gain.weight_term == tbe::WeightTerm::history);
  CHECK(c.prior.offset[1] == 0.2);
  CHECK(c.planner.near_contact_margin == 0.005);  // the planner's and the filter's
  CHECK(c.filter.near_contact_margin == 0.005);
  CHECK(c.planner.touch_step_margin == 0.002);
  CHECK(c.filter.measurement.grouping == tbe::ReadingGrouping::each);
  struct Case {
    std::string text, mentions;
  };
  const Case cases[] = {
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
      {"reading_grouping: pairs\n", "'reading_grouping' must be one of each, runs"},
      {"retreat_height: -0.1\n", "'retreat_height'"},
      {"touch_step_margin: -0.001\n", "'touch_step_margin'"},
      {"contact_noise: [0.01, 0.01]\n", "'contact_noise'"},
      {"contact_noise: [0.01, .nan, 0.1]\n", "'contact_noise'"},
      {"contact_replace_share: 1.5\n", "'contact_replace_share'"},
      {"score_sequence: maybe\n", "'score_sequence'"},
      {"score_history: 1.5\n", "'score_history'"},
      {"score_history: -1\n", "'score_history'"},
      {"move_steps: 2.5\n", "'move_steps'"},
      {"move_scale: .nan\n", "'move_scale' must be finite"},
      {"move_scale: -0.5\n", "'move_scale'"},
      {"move_history: 0\n", "'move_history'"},
      {"weight_floor_factor: 2\n", "'weight_floor_factor'"},
      {"prior_offset: 3\n", "'prior_offset'"},
      {"unknown_thing: 1\n", "unknown key 'unknown_thing'"},
      {"\n[]: \n", "every key must be a plain name"},
      {"{a: b}: 1\n", "every key must be a plain name"},
      {"particles: [1\n", "not valid YAML"},
      {"- a\n- b\n", "mapping"},
      {"planning_dt: 0.003\n", "measurement_period"},
  };
  int i = 0;
  for (const Case& k : cases) {
    const auto p = write("bad" + std::to_string(i++) + ".yaml", k.text);
    CAPTURE(k.text);
    const std::string msg = error_of(p);
    CHECK(msg.find(p.string()) == 0);
    CHECK(msg.find(k.mentions) != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
  }
  CHECK(error_of("/nonexistent/config.yaml").find("no such file") != std::string::npos);
  CHECK(error_of(fs::temp_directory_path()).find("is a directory") != std::string::npos);
}
