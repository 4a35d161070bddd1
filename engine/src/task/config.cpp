#include "tbe/engine/task/config.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>

#include <yaml-cpp/yaml.h>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

struct Reader {
  std::string file;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(file + ": key '" + key + "' " + what);
  }
  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, "must be a number");
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "must be a number");
    }
    if (!std::isfinite(v)) fail(key, "must be finite");
    return v;
  }
  double positive(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v > 0)) fail(key, "must be positive");
    return v;
  }
  double non_negative(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (v < 0) fail(key, "must not be negative");
    return v;
  }
  std::size_t count(const YAML::Node& n, const std::string& key, double max, double min = 1) const {
    const double v = number(n, key);
    if (v != std::floor(v) || v < min || v > max) {
      fail(key, "must be a whole number in [" + std::to_string(static_cast<long>(min)) + ", " +
                    std::to_string(static_cast<long>(max)) + "]");
    }
    return static_cast<std::size_t>(v);
  }
  std::string word(const YAML::Node& n, const std::string& key,
                   std::initializer_list<const char*> allowed) const {
    if (!n.IsScalar()) fail(key, "must be a word");
    const std::string s = n.as<std::string>();
    for (const char* a : allowed) {
      if (s == a) return s;
    }
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    fail(key, "must be one of " + list);
  }
  // [x, y, yaw] standard deviations: m, m, rad, each >= 0.
  std::array<double, 3> triple(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(key, "must be a list of three numbers [x, y, yaw]");
    std::array<double, 3> v{};
    for (std::size_t i = 0; i < 3; ++i) v[i] = non_negative(n[i], key);
    return v;
  }
  // A list of N finite numbers.
  template <std::size_t N>
  std::array<double, N> list(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != N) {
      fail(key, "must be a list of " + std::to_string(N) + " numbers");
    }
    std::array<double, N> v{};
    for (std::size_t i = 0; i < N; ++i) v[i] = number(n[i], key);
    return v;
  }
  bool boolean(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(key, "must be true or false");
    }
  }
};

// Parses YAML text from `in` (named `file` in messages).
YAML::Node parse(std::istream& in, const std::string& file) {
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw InputError(file + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ")");
  }
}

// The `scenario:` section into c (c.scenario, and the episode fields it may set).
void read_scenario(const YAML::Node& n, const Reader& r, EpisodeConfig& c) {
  if (!n.IsMap()) r.fail("scenario", "must be a mapping (name, modes, truth, ...)");
  ScenarioConfig s;
  for (const auto& kv : n) {
    if (!kv.first.IsScalar()) r.fail("scenario", "must have plain names as keys");
    const std::string key = "scenario." + kv.first.Scalar();
    const YAML::Node& v = kv.second;
    if (key == "scenario.name") {
      if (!v.IsScalar()) r.fail(key, "must be a name");
      s.name = v.Scalar();
    } else if (key == "scenario.modes") {
      if (!v.IsSequence() || v.size() == 0 || v.size() > 16) {
        r.fail(key, "must be a list of 1 to 16 modes, each {centre: [x, y, yaw], weight: w}");
      }
      for (const auto& m : v) {
        if (!m.IsMap()) r.fail(key, "must be a list of {centre: [x, y, yaw], weight: w}");
        ScenarioMode mode;
        bool centred = false;
        for (const auto& f : m) {
          const std::string fk = f.first.IsScalar() ? f.first.Scalar() : "";
          if (fk == "centre") {
            const auto xyz = r.list<3>(f.second, key + ".centre");
            mode = {xyz[0], xyz[1], xyz[2], mode.weight};
            centred = true;
          } else if (fk == "weight") {
            mode.weight = r.non_negative(f.second, key + ".weight");
          } else {
            r.fail(key, "has an unknown field '" + fk + "' (centre, weight)");
          }
        }
        if (!centred) r.fail(key, "needs a centre [x, y, yaw] for every mode");
        s.modes.push_back(mode);
      }
    } else if (key == "scenario.truth") {
      const auto w = r.word(v, key, {"nominal_uniform", "mixture", "mode_centre"});
      s.truth = w == "mixture"       ? TruthDraw::mixture
                : w == "mode_centre" ? TruthDraw::mode_centre
                                     : TruthDraw::nominal_uniform;
    } else if (key == "scenario.prior") {
      const auto w = r.word(v, key, {"fixed", "around_truth"});
      s.prior = w == "around_truth" ? PriorPlacement::around_truth : PriorPlacement::fixed;
    } else if (key == "scenario.sigma_pos") {
      c.sigma_pos = r.non_negative(v, key);
    } else if (key == "scenario.sigma_yaw") {
      c.sigma_yaw = r.non_negative(v, key);
    } else if (key == "scenario.max_iterations") {
      c.max_iterations = r.count(v, key, 1000, 0);
    } else if (key == "scenario.grasp_threshold") {
      c.grasp_threshold = r.number(v, key);
    } else {
      r.fail(key,
             "is not a scenario key (name, modes, truth, prior, sigma_pos, sigma_yaw, "
             "max_iterations, grasp_threshold)");
    }
  }
  try {
    validate(s);
  } catch (const InputError& e) {
    r.fail("scenario", std::string("is invalid: ") + e.what());
  }
  c.scenario = s;
}

// Reads the parsed document `root` (named `file` in messages) into c and, if robot is given, the
// simulated robot's keys into *robot.
void read_into(const YAML::Node& root, const std::string& file, EpisodeConfig& c,
               SimulatedPandaConfig* robot) {
  if (root.IsNull()) return;
  if (!root.IsMap()) throw InputError(file + ": must be a mapping of key: value");
  const Reader r{file};
  // A stop force: positive and below the reflex that latches the robot.
  const auto stop_force = [&](const YAML::Node& n, const std::string& k) {
    const double f = r.positive(n, k);
    if (!(f < c.loop.reflex_force)) r.fail(k, "must be below the reflex force (30 N)");
    return f;
  };
  using Setter = std::function<void(const YAML::Node&, const std::string&)>;
  const std::map<std::string, Setter> keys = {
      {"particles", [&](auto& n, auto& k) { c.particles = r.count(n, k, 100000); }},
      {"scenario", [&](auto& n, auto&) { read_scenario(n, r, c); }},
      {"candidates", [&](auto& n, auto& k) { c.planner.candidates.count = r.count(n, k, 10000); }},
      {"rho",
       [&](auto& n, auto& k) {
         c.planner.gain.rho = r.count(n, k, 100000);
         if (c.planner.gain.rho < 2) r.fail(k, "must be at least 2");
       }},
      {"alpha_tp",
       [&](auto& n, auto& k) {
         c.planner.gain.params.alpha_tp = c.filter.measurement.params.alpha_tp = r.number(n, k);
       }},
      {"alpha_fp",
       [&](auto& n, auto& k) {
         c.planner.gain.params.alpha_fp = c.filter.measurement.params.alpha_fp = r.number(n, k);
       }},
      {"gamma",
       [&](auto& n, auto& k) {
         c.planner.gain.params.gamma = c.filter.measurement.params.gamma = r.non_negative(n, k);
       }},
      {"grasp_threshold", [&](auto& n, auto& k) { c.grasp_threshold = r.number(n, k); }},
      {"max_iterations",
       [&](auto& n, auto& k) {
         const double v = r.number(n, k);
         if (v != std::floor(v) || v < 0 || v > 1000)
           r.fail(k, "must be a whole number in [0, 1000]");
         c.max_iterations = static_cast<std::size_t>(v);
       }},
      {"sigma_pos", [&](auto& n, auto& k) { c.sigma_pos = r.non_negative(n, k); }},
      {"sigma_yaw", [&](auto& n, auto& k) { c.sigma_yaw = r.non_negative(n, k); }},
      {"prior_offset",
       [&](auto& n, auto& k) {
         if (!n.IsSequence() || n.size() != 2) r.fail(k, "must be a list of two numbers [dx, dy]");
         c.prior.offset = {r.number(n[0], k), r.number(n[1], k)};
       }},
      {"lambda_w", [&](auto& n, auto& k) { c.planner.gain.lambda_w = r.number(n, k); }},
      {"lambda_omega", [&](auto& n, auto& k) { c.planner.gain.lambda_omega = r.number(n, k); }},
      {"yaw_scale", [&](auto& n, auto& k) { c.planner.gain.yaw_scale = r.positive(n, k); }},
      {"weight_term",
       [&](auto& n, auto& k) {
         const auto w = r.word(n, k, {"grouped", "pairwise", "history"});
         c.planner.gain.weight_term = w == "grouped"    ? WeightTerm::grouped
                                      : w == "pairwise" ? WeightTerm::pairwise
                                                        : WeightTerm::history;
       }},
      {"measurement_model",
       [&](auto& n, auto& k) {
         const auto w = r.word(n, k, {"smooth", "binary"});
         c.filter.measurement.model =
             w == "smooth" ? kernels::ContactModel::smooth : kernels::ContactModel::binary;
       }},
      {"reading_grouping",
       [&](auto& n, auto& k) {
         c.filter.measurement.grouping = r.word(n, k, {"each", "runs"}) == "each"
                                             ? ReadingGrouping::each
                                             : ReadingGrouping::runs;
       }},
      {"method",
       [&](auto& n, auto& k) {
         c.planner.method = r.word(n, k, {"proposed", "uninformed"}) == "proposed"
                                ? SelectionMethod::proposed
                                : SelectionMethod::uninformed;
       }},
      {"rollout",
       [&](auto& n, auto& k) {
         c.planner.rollout =
             r.word(n, k, {"lazy", "naive"}) == "lazy" ? RolloutMode::lazy : RolloutMode::naive;
       }},
      {"resample", [&](auto& n, auto& k) { c.filter.resample_enabled = r.boolean(n, k); }},
      {"eval_period", [&](auto& n, auto& k) { c.planner.eval_period = r.positive(n, k); }},
      {"near_contact_margin",
       [&](auto& n, auto& k) {
         c.planner.near_contact_margin = c.filter.near_contact_margin = r.non_negative(n, k);
       }},
      {"touch_step_margin",
       [&](auto& n, auto& k) { c.planner.touch_step_margin = r.non_negative(n, k); }},
      {"filter_touch_step_margin",
       [&](auto& n, auto& k) { c.filter.touch_step_margin = r.non_negative(n, k); }},
      {"screen_particles",
       [&](auto& n, auto& k) {
         c.planner.strategy.set_screen_particles(r.count(n, k, 100000, 0));
       }},
      {"screen_keep",
       [&](auto& n, auto& k) { c.planner.strategy.screen.keep = r.count(n, k, 10000); }},
      {"planning_dt", [&](auto& n, auto& k) { c.planning_dt = r.positive(n, k); }},
      {"measurement_period", [&](auto& n, auto& k) { c.measurement_period = r.positive(n, k); }},
      {"contact_threshold", [&](auto& n, auto& k) { c.contact_threshold = r.positive(n, k); }},
      {"retreat_height", [&](auto& n, auto& k) { c.retreat_height = r.non_negative(n, k); }},
      {"settle_time", [&](auto& n, auto& k) { c.settle_time = r.non_negative(n, k); }},
      {"early_stop_force",
       [&](auto& n, auto& k) {
         // The robot's early stop and its model in the planner's and the filter's rollouts: one
         // key, as the three must agree.
         c.loop.early_stop_force = c.planner.stop_force = c.filter.stop_force = stop_force(n, k);
       }},
      {"grasp_early_stop_force",
       [&](auto& n, auto& k) { c.grasp.early_stop_force = stop_force(n, k); }},
      {"weight_floor_factor",
       [&](auto& n, auto& k) {
         c.filter.resample.weight_floor_factor = r.non_negative(n, k);
         if (c.filter.resample.weight_floor_factor > 1) r.fail(k, "must be in [0, 1]");
       }},
      {"contact_samples",
       [&](auto& n, auto& k) { c.filter.resample.contact_samples = r.count(n, k, 1e6); }},
      {"contact_noise",
       [&](auto& n, auto& k) {
         const auto v = r.triple(n, k);
         c.filter.resample.contact_noise = {v[0], v[1], v[2]};
       }},
      {"contact_replace_share",
       [&](auto& n, auto& k) {
         c.filter.resample.contact_replace_share = r.non_negative(n, k);
         if (c.filter.resample.contact_replace_share > 1) r.fail(k, "must be in [0, 1]");
       }},
      {"score_sequence",
       [&](auto& n, auto& k) { c.filter.resample.score_sequence = r.boolean(n, k); }},
      {"move_steps",
       [&](auto& n, auto& k) { c.filter.resample.move_steps = r.count(n, k, 100, 0); }},
      {"move_scale",
       [&](auto& n, auto& k) { c.filter.resample.move_scale = r.non_negative(n, k); }},
      {"move_history",
       [&](auto& n, auto& k) { c.filter.resample.move_history = r.count(n, k, 1000); }},
      {"systematic_jitter",
       [&](auto& n, auto& k) {
         const auto v = r.triple(n, k);
         c.filter.resample.systematic_jitter = {v[0], v[1], v[2]};
       }},
      {"approach_height",
       [&](auto& n, auto& k) { c.planner.candidates.approach_height = r.positive(n, k); }},
      {"velocity_scale",
       [&](auto& n, auto& k) { c.planner.candidates.timing.velocity_scale = r.positive(n, k); }},
      {"acceleration_scale",
       [&](auto& n, auto& k) {
         c.planner.candidates.timing.acceleration_scale = r.positive(n, k);
       }},
  };
  // The simulated robot's keys: parsed only for load_simulated_config, named in the error of
  // load_episode_config.
  SimulatedPandaConfig unused;
  SimulatedPandaConfig& p = robot ? *robot : unused;
  const std::map<std::string, Setter> robot_keys = {
      {"truth_box_mass_scale",
       [&](auto& n, auto& k) { p.truth.box_mass_scale = r.positive(n, k); }},
      {"truth_friction_scale",
       [&](auto& n, auto& k) { p.truth.friction_scale = r.positive(n, k); }},
      {"truth_box_size_error", [&](auto& n, auto& k) { p.truth.box_size_error = r.list<3>(n, k); }},
      {"torque_noise_std",
       [&](auto& n, auto& k) { p.sensor.torque_noise_std = r.non_negative(n, k); }},
      {"torque_bias_max",
       [&](auto& n, auto& k) { p.sensor.torque_bias_max = r.non_negative(n, k); }},
      {"observer_gain", [&](auto& n, auto& k) { p.sensor.observer_gain = r.positive(n, k); }},
      {"sensor_dropout_rate",
       [&](auto& n, auto& k) { p.faults.sensor_dropout_rate = r.non_negative(n, k); }},
      {"torque_bias_drift",
       [&](auto& n, auto& k) { p.faults.torque_bias_drift = r.list<7>(n, k); }},
  };
  for (const auto& kv : root) {
    // A key that is not a scalar (`[]: 1`, `{a: b}: 1`) has no string value.
    if (!kv.first.IsScalar()) throw InputError(file + ": every key must be a plain name");
    const std::string key = kv.first.Scalar();
    auto it = keys.find(key);
    if (it == keys.end()) {
      it = robot_keys.find(key);
      if (it == robot_keys.end()) throw InputError(file + ": unknown key '" + key + "'");
      if (!robot) {
        throw InputError(file + ": key '" + key +
                         "' configures the simulated robot (tbe::load_simulated_config)");
      }
    }
    it->second(kv.second, key);
  }
  const double vs = c.planner.candidates.timing.velocity_scale;
  const double as = c.planner.candidates.timing.acceleration_scale;
  if (vs > 1) r.fail("velocity_scale", "must be in (0, 1]");
  if (as > 1) r.fail("acceleration_scale", "must be in (0, 1]");
  try {
    validate(c);
    if (robot) validate(*robot);
  } catch (const InputError& e) {
    throw InputError(file + ": " + e.what());
  }
}

// Reads `path` into c and, if robot is given, the simulated robot's keys into *robot.
void load_into(const std::filesystem::path& path, EpisodeConfig& c, SimulatedPandaConfig* robot) {
  const std::string file = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(file + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(file + ": is a directory");
  // A FIFO or a device would block or never end: refused before it is opened.
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(file + ": not a regular file");
  }
  std::ifstream in(path);
  if (!in) throw InputError(file + ": cannot be read");
  read_into(parse(in, file), file, c, robot);
}

}  // namespace

EpisodeConfig load_episode_config(const std::filesystem::path& path, const EpisodeConfig& base) {
  EpisodeConfig c = base;
  load_into(path, c, nullptr);
  return c;
}

SimulatedEpisodeConfig load_simulated_config(const std::filesystem::path& path,
                                             const SimulatedEpisodeConfig& base) {
  SimulatedEpisodeConfig c = base;
  load_into(path, c.episode, &c.robot);
  return c;
}

SimulatedEpisodeConfig parse_simulated_config(const std::string& yaml, const std::string& name,
                                              const SimulatedEpisodeConfig& base) {
  SimulatedEpisodeConfig c = base;
  std::istringstream in(yaml);
  read_into(parse(in, name), name, c.episode, &c.robot);
  return c;
}

}  // namespace tbe
