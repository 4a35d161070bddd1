#include "tbe/engine/task/config.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>

#include <yaml-cpp/yaml.h>

#include "task/robot_section.hpp"
#include "task/yaml_document.hpp"

namespace tbe {
namespace {

[[noreturn]] void fail(const std::string& file, const std::string& key, const std::string& what) {
  throw InputError(file + ": key '" + key + "' " + what);
}

// A YAML scalar as a knob value of `spec`'s kind: quoted, a word (never a number or boolean).
KnobValue scalar_value(const KnobSpec& spec, const YAML::Node& n, const std::string& file,
                       const std::string& key) {
  const bool quoted = n.Tag() == "!";
  switch (spec.kind) {
    case KnobKind::real:
    case KnobKind::count: {
      if (!n.IsScalar() || quoted) fail(file, key, "must be a number");
      double v = 0;
      try {
        v = n.as<double>();
      } catch (const YAML::Exception&) {
        fail(file, key, "must be a number");
      }
      return v;
    }
    case KnobKind::flag: {
      if (!n.IsScalar() || quoted) fail(file, key, "must be true or false");
      try {
        return n.as<bool>();
      } catch (const YAML::Exception&) {
        fail(file, key, "must be true or false");
      }
    }
    case KnobKind::choice:
      if (!n.IsScalar()) fail(file, key, "must be one of " + describe_knob_domain(spec));
      return n.Scalar();
    case KnobKind::list: {
      if (!n.IsSequence()) fail(file, key, "must be a list of " + describe_knob_domain(spec));
      std::vector<double> xs;
      for (const auto& e : n) {
        if (!e.IsScalar() || e.Tag() == "!") {
          fail(file, key, "must be a list of " + describe_knob_domain(spec));
        }
        try {
          xs.push_back(e.as<double>());
        } catch (const YAML::Exception&) {
          fail(file, key, "must be a list of " + describe_knob_domain(spec));
        }
      }
      return xs;
    }
    case KnobKind::section: {
      if (!n.IsMap()) fail(file, key, "must be a mapping");
      YAML::Emitter out;
      out << YAML::Flow << n;
      return std::string(out.c_str());
    }
  }
  fail(file, key, "has an unknown kind");
}

// ---- The scenario section --------------------------------------------------------------------

void read_scenario(const std::string& text, EpisodeConfig& c) {
  const YAML::Node n = YAML::Load(text);  // emitted by scalar_value: valid YAML
  const auto bad = [](const std::string& key, const std::string& what) -> void {
    throw InputError("key '" + key + "' " + what);
  };
  const auto number = [&](const YAML::Node& v, const std::string& key) {
    if (!v.IsScalar() || v.Tag() == "!") bad(key, "must be a number");
    double d = 0;
    try {
      d = v.as<double>();
    } catch (const YAML::Exception&) {
      bad(key, "must be a number");
    }
    if (!std::isfinite(d)) bad(key, "must be finite");
    return d;
  };
  const auto word = [&](const YAML::Node& v, const std::string& key,
                        std::initializer_list<const char*> allowed) {
    if (!v.IsScalar()) bad(key, "must be a word");
    for (const char* a : allowed) {
      if (v.Scalar() == a) return v.Scalar();
    }
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    bad(key, "must be one of " + list);
    return std::string();
  };
  // A key of the episode's own table, set from inside the section.
  const auto episode_key = [&](const YAML::Node& v, const std::string& key, const char* row) {
    const Knob<EpisodeConfig>* k = find_knob(episode_knobs(), row);
    const KnobValue value = number(v, key);
    if (const auto why = knob_problem(k->spec, value)) bad(key, *why);
    k->set(c, value);
  };
  ScenarioConfig s;
  std::set<std::string> seen;
  for (const auto& kv : n) {
    if (!kv.first.IsScalar()) bad("scenario", "must have plain names as keys");
    const std::string key = "scenario." + kv.first.Scalar();
    if (!seen.insert(key).second) bad(key, "is given twice");
    const YAML::Node& v = kv.second;
    if (key == "scenario.name") {
      if (!v.IsScalar()) bad(key, "must be a name");
      s.name = v.Scalar();
    } else if (key == "scenario.modes") {
      if (!v.IsSequence() || v.size() == 0 || v.size() > 16) {
        bad(key, "must be a list of 1 to 16 modes, each {centre: [x, y, yaw], weight: w}");
      }
      for (const auto& m : v) {
        if (!m.IsMap()) bad(key, "must be a list of {centre: [x, y, yaw], weight: w}");
        ScenarioMode mode;
        bool centred = false;
        for (const auto& f : m) {
          const std::string fk = f.first.IsScalar() ? f.first.Scalar() : "";
          if (fk == "centre") {
            if (!f.second.IsSequence() || f.second.size() != 3) {
              bad(key + ".centre", "must be a list of 3 numbers");
            }
            mode.x = number(f.second[0], key + ".centre");
            mode.y = number(f.second[1], key + ".centre");
            mode.yaw = number(f.second[2], key + ".centre");
            centred = true;
          } else if (fk == "weight") {
            mode.weight = number(f.second, key + ".weight");
            if (mode.weight < 0) bad(key + ".weight", "must not be negative");
          } else {
            bad(key, "has an unknown field '" + fk + "' (centre, weight)");
          }
        }
        if (!centred) bad(key, "needs a centre [x, y, yaw] for every mode");
        s.modes.push_back(mode);
      }
    } else if (key == "scenario.truth") {
      const auto w = word(v, key, {"nominal_uniform", "mixture", "mode_centre"});
      s.truth = w == "mixture"       ? TruthDraw::mixture
                : w == "mode_centre" ? TruthDraw::mode_centre
                                     : TruthDraw::nominal_uniform;
    } else if (key == "scenario.prior") {
      const auto w = word(v, key, {"fixed", "around_truth"});
      s.prior = w == "around_truth" ? PriorPlacement::around_truth : PriorPlacement::fixed;
    } else if (key == "scenario.sigma_pos" || key == "scenario.sigma_yaw" ||
               key == "scenario.max_iterations" || key == "scenario.grasp_threshold") {
      episode_key(v, key, key.c_str() + 9);
    } else {
      bad(key,
          "is not a scenario key (name, modes, truth, prior, sigma_pos, sigma_yaw, "
          "max_iterations, grasp_threshold)");
    }
  }
  try {
    validate(s);
  } catch (const InputError& e) {
    bad("scenario", std::string("is invalid: ") + e.what());
  }
  c.scenario = s;
}

std::string scenario_text(const ScenarioConfig& s) {
  YAML::Emitter out;
  out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << s.name;
  out << YAML::Key << "truth" << YAML::Value << std::string(to_string(s.truth));
  out << YAML::Key << "prior" << YAML::Value << std::string(to_string(s.prior));
  if (!s.modes.empty()) {
    out << YAML::Key << "modes" << YAML::Value << YAML::BeginSeq;
    for (const auto& m : s.modes) {
      out << YAML::BeginMap << YAML::Key << "centre" << YAML::Value << YAML::BeginSeq << m.x << m.y
          << m.yaw << YAML::EndSeq << YAML::Key << "weight" << YAML::Value << m.weight
          << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
  return out.c_str();
}

// ---- The object section ---------------------------------------------------------------------

void read_object(const std::string& text, EpisodeConfig& c) {
  const YAML::Node n = YAML::Load(text);  // emitted by scalar_value: valid YAML
  ObjectSelection sel;
  std::set<std::string> seen;
  for (const auto& kv : n) {
    if (!kv.first.IsScalar()) throw InputError("key 'object' must have plain names as keys");
    const std::string key = "object." + kv.first.Scalar();
    if (!seen.insert(key).second) throw InputError("key '" + key + "' is given twice");
    const YAML::Node& v = kv.second;
    std::string* field = key == "object.body"      ? &sel.body
                         : key == "object.support" ? &sel.support
                                                   : nullptr;
    if (field == nullptr)
      throw InputError("key '" + key + "' is not an object key (body, support)");
    if (!v.IsScalar() || v.Scalar().empty()) {
      throw InputError("key '" + key + "' must be the name of a " +
                       (field == &sel.body ? "body" : "geom") + " of the scene");
    }
    *field = v.Scalar();
  }
  c.object = sel;
}

std::string object_text(const ObjectSelection& s) {
  YAML::Emitter out;
  out << YAML::Flow << YAML::BeginMap;
  if (!s.body.empty()) out << YAML::Key << "body" << YAML::Value << s.body;
  if (!s.support.empty()) out << YAML::Key << "support" << YAML::Value << s.support;
  out << YAML::EndMap;
  return out.c_str();
}

// ---- The episode's rows ----------------------------------------------------------------------

using E = EpisodeConfig;

constexpr auto closed = closed_range;
constexpr auto open_low = open_low_range;
constexpr auto open_both = open_range;

std::vector<double> pose_noise_list(const PoseNoise& n) {
  return {n.x, n.y, n.yaw};
}
PoseNoise pose_noise_of(const std::vector<double>& v) {
  return {v[0], v[1], v[2]};
}

KnobTable<E> make_episode_knobs() {
  KnobTable<E> t;
  // The object and the belief.
  t.push_back({{"object", KnobKind::section, "",
                "{body: NAME, support: GEOM}: the scene's object (default: its one body on a free "
                "joint) and the plane it rests on (default: the one under it)"},
               [](const E& c) { return KnobValue(object_text(c.object)); },
               [](E& c, const KnobValue& v) { read_object(std::get<std::string>(v), c); }});
  t.push_back(robot_knob());  // the robot (task/robot_section.hpp)
  t.push_back(count_knob<E>(
      "particles", "", closed(1, 100000), "N_p, particles of the belief",
      [](auto& c) -> auto& { return c.particles; }));
  t.push_back(count_knob<E>(
      "candidates", "", closed(1, 10000), "N_cand, candidate motions a plan",
      [](auto& c) -> auto& { return c.planner.candidates.count; }));
  t.push_back(count_knob<E>(
      "max_iterations", "", closed(0, 1000), "localising motions before the grasp regardless",
      [](auto& c) -> auto& { return c.max_iterations; }));
  t.push_back(real_knob<E>(
      "grasp_threshold", "", closed(0, 1), "P(grasp success) that ends localisation",
      [](auto& c) -> auto& { return c.grasp_threshold; }));
  t.push_back(choice_knob<E, GraspMode>(
      "grasp", "top_down: across the object's narrowest width; none: localise only, no grasp",
      {{"top_down", GraspMode::top_down}, {"none", GraspMode::none}},
      [](auto& c) -> auto& { return c.grasp.mode; }));
  t.push_back(real_knob<E>(
      "sigma_pos", "m", closed(0, 1), "prior: position std of each mode",
      [](auto& c) -> auto& { return c.sigma_pos; }));
  t.push_back(real_knob<E>(
      "sigma_yaw", "rad", closed(0, 10), "prior: yaw std of each mode",
      [](auto& c) -> auto& { return c.sigma_yaw; }));
  t.push_back(array_knob<E>(
      "prior_offset", "m", closed(-1, 1),
      "without scenario modes the two prior modes sit at the nominal box -+ [dx, dy]",
      [](auto& c) -> auto& { return c.prior.offset; }));
  t.push_back({{"scenario", KnobKind::section, "",
                "{name, truth: nominal_uniform|mixture|mode_centre, prior: fixed|around_truth, "
                "modes: [{centre: [x, y, yaw], weight}]} (tools/scenarios/)"},
               [](const E& c) { return KnobValue(scenario_text(c.scenario)); },
               [](E& c, const KnobValue& v) { read_scenario(std::get<std::string>(v), c); }});
  // The planner.
  t.push_back(choice_knob<E, SelectionMethod>(
      "method", "proposed: information gain; uninformed: a uniform pick of the candidates",
      {{"proposed", SelectionMethod::proposed}, {"uninformed", SelectionMethod::uninformed}},
      [](auto& c) -> auto& { return c.planner.method; }));
  t.push_back(choice_knob<E, RolloutMode>(
      "rollout", "lazy: full physics only near a touch; naive: for every pair (the reference)",
      {{"lazy", RolloutMode::lazy}, {"naive", RolloutMode::naive}},
      [](auto& c) -> auto& { return c.planner.rollout; }));
  t.push_back(count_knob<E>(
      "rho", "", closed(2, 1000), "nearest neighbours of the kernel Omega",
      [](auto& c) -> auto& { return c.planner.gain.rho; }));
  t.push_back(real_knob<E>(
      "lambda_w", "", closed(0, 1000), "weight of the weight-entropy term",
      [](auto& c) -> auto& { return c.planner.gain.lambda_w; }));
  t.push_back(real_knob<E>(
      "lambda_omega", "", closed(0, 1000), "weight of the density term",
      [](auto& c) -> auto& { return c.planner.gain.lambda_omega; }));
  t.push_back(real_knob<E>(
      "yaw_scale", "m/rad", open_low(0, 10), "metres per radian in the entropy coordinates",
      [](auto& c) -> auto& { return c.planner.gain.yaw_scale; }));
  t.push_back(choice_knob<E, WeightTerm>(
      "weight_term", "expected weight entropy: grouped O(N), pairwise O(N^2) reference, history",
      {{"grouped", WeightTerm::grouped},
       {"pairwise", WeightTerm::pairwise},
       {"history", WeightTerm::history}},
      [](auto& c) -> auto& { return c.planner.gain.weight_term; }));
  t.push_back(real_knob<E>(
      "eval_period", "s", open_low(0, 1),
      "between evaluation steps of Alg. 1 (and the prune granularity)",
      [](auto& c) -> auto& { return c.world.time.eval_period; }));
  t.push_back(real_knob<E>(
      "touch_step_margin", "m", closed(0, 0.1),
      "lazy planning: full physics from the first step this near",
      [](auto& c) -> auto& { return c.planner.touch_step_margin; }));
  t.push_back(
      {{"screen_particles", KnobKind::count, "",
        "approximation: screen the candidates on this many particles (0: exact)",
        closed(0, 100000)},
       [](const E& c) {
         const PlanStrategy& p = c.planner.strategy;
         return KnobValue(
             static_cast<double>(p.kind == PlanStrategy::Kind::screen ? p.screen.particles : 0));
       },
       [](E& c, const KnobValue& v) {
         c.planner.strategy.set_screen_particles(static_cast<std::size_t>(std::get<double>(v)));
       }});
  t.push_back(count_knob<E>(
      "screen_keep", "", closed(1, 10000), "candidates a screen passes on to be predicted exactly",
      [](auto& c) -> auto& { return c.planner.strategy.screen.keep; }));
  t.push_back(choice_knob<E, CandidateFamily>(
      "candidate_family",
      "candidates: poke: down through a via-point above the target; paper: IK to it, one segment",
      {{"poke", CandidateFamily::poke}, {"paper", CandidateFamily::paper}},
      [](auto& c) -> auto& { return c.planner.candidates.family; }));
  t.push_back(
      {{"planning_budget_s", KnobKind::real, "s",
        "anytime planning: a plan returns within this wall time (0: exact)", closed(0, 1e4)},
       [](const E& c) {
         const PlanStrategy& p = c.planner.strategy;
         return KnobValue(p.kind == PlanStrategy::Kind::budget ? p.budget.seconds : 0.0);
       },
       [](E& c, const KnobValue& v) {
         c.planner.strategy.set_budget_seconds(std::get<double>(v));
       }});
  t.push_back({{"planning_budget_steps", KnobKind::count, "",
                "anytime planning by work: full-physics steps a plan may spend, deterministic "
                "(0: exact)",
                closed(0, 1e9)},
               [](const E& c) {
                 const PlanStrategy& p = c.planner.strategy;
                 return KnobValue(static_cast<double>(
                     p.kind == PlanStrategy::Kind::budget ? p.budget.steps : 0));
               },
               [](E& c, const KnobValue& v) {
                 c.planner.strategy.set_budget_steps(static_cast<std::size_t>(std::get<double>(v)));
               }});
  t.push_back(real_knob<E>(
      "paper_table_margin", "m", closed(0, 0.1),
      "candidates: paper's arm is kept this far off the table",
      [](auto& c) -> auto& { return c.planner.candidates.paper_table_margin; }));
  t.push_back(real_knob<E>(
      "approach_height", "m", open_low(0, 1),
      "candidates: poke's approach via-point above the target",
      [](auto& c) -> auto& { return c.planner.candidates.approach_height; }));
  t.push_back(real_knob<E>(
      "velocity_scale", "", open_low(0, 1), "candidates: share of the velocity limits they use",
      [](auto& c) -> auto& { return c.planner.candidates.timing.velocity_scale; }));
  t.push_back(real_knob<E>(
      "acceleration_scale", "", open_low(0, 1),
      "candidates: share of the acceleration limits they use",
      [](auto& c) -> auto& { return c.planner.candidates.timing.acceleration_scale; }));
  // The contact model, planner and filter alike.
  t.push_back(choice_knob<E, kernels::ContactModel>(
      "measurement_model", "contact model of the filter and the planner's gain",
      {{"smooth", kernels::ContactModel::smooth}, {"binary", kernels::ContactModel::binary}},
      [](auto& c) -> auto& { return c.world.contact.model; }));
  t.push_back(real_knob<E>(
      "alpha_tp", "", open_both(0, 1), "P(z = 1) in contact (Eq. 21)",
      [](auto& c) -> auto& { return c.world.contact.params.alpha_tp; }));
  t.push_back(real_knob<E>(
      "alpha_fp", "", open_both(0, 1), "P(z = 1) far from contact (Eq. 21)",
      [](auto& c) -> auto& { return c.world.contact.params.alpha_fp; }));
  t.push_back(real_knob<E>(
      "gamma", "1/m", closed(0, 1e6), "decay of the smooth model (Eq. 21)",
      [](auto& c) -> auto& { return c.world.contact.params.gamma; }));
  t.push_back(real_knob<E>(
      "near_contact_margin", "m", closed(0, 0.1),
      "lazy rollouts: clearance on top of the hand's sweep",
      [](auto& c) -> auto& { return c.world.near_contact_margin; }));
  t.push_back(real_knob<E>(
      "early_stop_force", "N", open_both(0, 30),
      "the robot ends a motion above this force; planner and filter model it",
      [](auto& c) -> auto& { return c.world.stop_force; }));
  // Time grids.
  t.push_back(real_knob<E>(
      "planning_dt", "s", closed(1e-4, 0.01),
      "physics step of the planner's and the filter's model",
      [](auto& c) -> auto& { return c.world.time.planning_dt; }));
  t.push_back(real_knob<E>(
      "measurement_period", "s", open_low(0, 1),
      "between contact readings; a whole number of planning_dt",
      [](auto& c) -> auto& { return c.world.time.measurement_period; }));
  t.push_back(real_knob<E>(
      "settle_time", "s", closed(0, 10),
      "held after each motion; the filter lets pushed boxes settle as long",
      [](auto& c) -> auto& { return c.world.time.settle_time; }));
  // The robot.
  t.push_back(real_knob<E>(
      "contact_threshold", "Nm", open_low(0, 100),
      "contact when the norm of tau_ext over joints 1-5 exceeds this",
      [](auto& c) -> auto& { return c.contact_threshold; }));
  t.push_back(real_knob<E>(
      "retreat_height", "m", closed(0, 0.3), "the hand is lifted this far after a contact (0: off)",
      [](auto& c) -> auto& { return c.retreat_height; }));
  t.push_back(real_knob<E>(
      "grasp_early_stop_force", "N", open_both(0, 30),
      "the early stop during the grasp's motions (the lift carries the box)",
      [](auto& c) -> auto& { return c.grasp.early_stop_force; }));
  // The grasp predicate's margins (GraspConfig; fitted to the scene's Panda hand).
  t.push_back(real_knob<E>(
      "grasp_lateral_margin", "m", closed(-0.005, 0.05),
      "P(grasp): a descending finger keeps this from the object (< 0: may graze it)",
      [](auto& c) -> auto& { return c.grasp.lateral_margin; }));
  t.push_back(real_knob<E>(
      "grasp_end_margin", "m", closed(0, 0.05),
      "P(grasp): the closing line leaves the object this far inside its ends",
      [](auto& c) -> auto& { return c.grasp.end_margin; }));
  t.push_back(real_knob<E>(
      "grasp_yaw_tolerance", "rad", open_low(0, 1.5708),
      "P(grasp): the largest yaw error of the grasp, modulo pi",
      [](auto& c) -> auto& { return c.grasp.yaw_tolerance; }));
  // The filter.
  t.push_back(choice_knob<E, ReadingGrouping>(
      "reading_grouping", "runs: a run of equal readings scores once; each: every reading (paper)",
      {{"runs", ReadingGrouping::runs}, {"each", ReadingGrouping::each}},
      [](auto& c) -> auto& { return c.filter.grouping; }));
  t.push_back(flag_knob<E>(
      "resample", "resample the belief after each motion",
      [](auto& c) -> auto& { return c.filter.resample_enabled; }));
  t.push_back(real_knob<E>(
      "filter_touch_step_margin", "m", closed(0, 0.1),
      "filter: full physics from the first step this near (0: from the "
      "window's first reading)",
      [](auto& c) -> auto& { return c.filter.touch_step_margin; }));
  t.push_back(real_knob<E>(
      "early_stop_likelihood", "", open_low(0, 1),
      "likelihood factor of a particle the robot would have stopped on earlier (1: none)",
      [](auto& c) -> auto& { return c.filter.early_stop_likelihood; }));
  t.push_back(real_knob<E>(
      "weight_floor_factor", "", closed(0, 1), "resample when any weight is below factor / N",
      [](auto& c) -> auto& { return c.filter.resample.weight_floor_factor; }));
  t.push_back(count_knob<E>(
      "contact_samples", "", closed(1, 1000000), "M, candidates of the contact-aware resampling",
      [](auto& c) -> auto& { return c.filter.resample.contact_samples; }));
  t.push_back(list_knob<E>(
      "contact_noise", "m, m, rad", 3, closed(0, 1), "their noise [x, y, yaw]",
      [](const E& c) { return pose_noise_list(c.filter.resample.contact_noise); },
      [](E& c, const std::vector<double>& v) {
        c.filter.resample.contact_noise = pose_noise_of(v);
      }));
  t.push_back(real_knob<E>(
      "contact_replace_share", "", closed(0, 1), "share of the particles a contact replaces",
      [](auto& c) -> auto& { return c.filter.resample.contact_replace_share; }));
  t.push_back(flag_knob<E>(
      "score_sequence", "score them against the whole motion's readings (else the last)",
      [](auto& c) -> auto& { return c.filter.resample.score_sequence; }));
  t.push_back(choice_knob<E, ContactTrigger>(
      "contact_resampling_trigger",
      "last: a contact is a positive last reading; any: any positive reading, scored at the last",
      {{"last", ContactTrigger::last}, {"any", ContactTrigger::any}},
      [](auto& c) -> auto& { return c.filter.resample.contact_trigger; }));
  t.push_back(count_knob<E>(
      "move_steps", "", closed(0, 100),
      "Metropolis-Hastings moves after resampling (0: off, the paper)",
      [](auto& c) -> auto& { return c.filter.resample.move_steps; }));
  t.push_back(real_knob<E>(
      "move_scale", "", closed(0, 10),
      "their step: this share of the belief's spread per coordinate",
      [](auto& c) -> auto& { return c.filter.resample.move_scale; }));
  t.push_back(count_knob<E>(
      "move_history", "", closed(1, 1000), "earlier motions their target's likelihood covers",
      [](auto& c) -> auto& { return c.filter.resample.move_history; }));
  t.push_back(list_knob<E>(
      "systematic_jitter", "m, m, rad", 3, closed(0, 1),
      "jitter of duplicates after systematic resampling [x, y, yaw]",
      [](const E& c) { return pose_noise_list(c.filter.resample.systematic_jitter); },
      [](E& c, const std::vector<double>& v) {
        c.filter.resample.systematic_jitter = pose_noise_of(v);
      }));
  return t;
}

}  // namespace

const KnobTable<EpisodeConfig>& episode_knobs() {
  static const KnobTable<EpisodeConfig> table = make_episode_knobs();
  return table;
}

std::string read_config_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  if (file.find('\0') != std::string::npos) {
    throw InputError("a config path must not hold a NUL byte");
  }
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(file + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(file + ": is a directory");
  // A FIFO or a device would block or never end: refused before it is opened.
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(file + ": not a regular file");
  }
  std::ifstream in(path);
  if (!in) throw InputError(file + ": cannot be read");
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::pair<std::size_t, KnobValue>> read_knob_yaml(const std::string& yaml,
                                                              const std::string& file,
                                                              const std::vector<KnobSpec>& specs) {
  const YAML::Node root = single_document(yaml, file);
  std::vector<std::pair<std::size_t, KnobValue>> out;
  if (root.IsNull()) return out;
  if (!root.IsMap()) throw InputError(file + ": must be a mapping of key: value");
  std::set<std::string> seen;
  for (const auto& kv : root) {
    // A key that is not a scalar (`[]: 1`, `{a: b}: 1`) has no string value.
    if (!kv.first.IsScalar()) throw InputError(file + ": every key must be a plain name");
    const std::string key = kv.first.Scalar();
    std::size_t row = 0;
    while (row < specs.size() && specs[row].key != key) ++row;
    if (row == specs.size()) throw InputError(file + ": unknown key '" + key + "'");
    if (!seen.insert(key).second) fail(file, key, "is given twice");
    KnobValue v = scalar_value(specs[row], kv.second, file, key);
    if (const auto why = knob_problem(specs[row], v)) fail(file, key, *why);
    out.emplace_back(row, std::move(v));
  }
  return out;
}

std::string knob_yaml_line(const KnobSpec& spec, const KnobValue& value) {
  std::string line = std::string(spec.key) + ": " + format_knob_value(spec, value);
  if (line.size() < 34) line.resize(34, ' ');
  line += "  # " + std::string(spec.doc);
  if (spec.kind != KnobKind::section && spec.kind != KnobKind::flag) {
    line += "; " + describe_knob_domain(spec);
  }
  return line + "\n";
}

EpisodeConfig parse_episode_config(const std::string& yaml, const std::string& name,
                                   const EpisodeConfig& base) {
  return parse_knob_config(yaml, name, episode_knobs(), base);
}

EpisodeConfig load_episode_config(const std::filesystem::path& path, const EpisodeConfig& base) {
  return parse_episode_config(read_config_file(path), path.string(), base);
}

}  // namespace tbe
