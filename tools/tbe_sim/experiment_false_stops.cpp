// `tbe_sim experiment false-stops --out DIR`: how often the early stop would end a motion that
// touches nothing, at each early-stop force, under both force models of the simulated Panda
// (force_model quiet and panda; the config's own force_model is overridden). The same motions,
// candidate motions with the box out of reach (tbe/experiments/false_stops.hpp), run under each.
// Writes DIR/false_stops.csv (one row per force model and motion) and DIR/summary.json (per model
// and force: false stops per 100 motions; false contact readings), and prints the table.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "knob_flags.hpp"
#include "output_files.hpp"
#include "parallel_jobs.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/experiments/false_stops.hpp"

namespace tbe::cli {
namespace {

struct FalseStopOptions {
  std::string out;
  std::size_t motions = 100;
  std::vector<double> forces{3, 5, 7, 10};
  int threads = 0;
  unsigned long long seed = 1;
  std::string scene;
  std::unique_ptr<KnobFlags> knobs;  // --candidates, --set, --config
  bool quiet = false;
};

// The q-quantile (0..1) of xs, nearest rank; 0 for none.
double quantile(std::vector<double> xs, double q) {
  if (xs.empty()) return 0;
  std::sort(xs.begin(), xs.end());
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(xs.size())));
  return xs[std::min(xs.size() - 1, k == 0 ? 0 : k - 1)];
}

void run_false_stops(const FalseStopOptions& o) {
  for (const double f : o.forces) {
    if (!std::isfinite(f) || !(f > 0)) throw UsageError("--forces takes positive numbers (N)");
  }
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  note_input(path);
  if (!o.knobs->config_file().empty()) note_input(o.knobs->config_file());
  const SimulatedEpisodeConfig base = o.knobs->config();
  const PandaScene scene = PandaScene::load(path, base.episode.object, base.episode.robot);
  check_box_size_error(base.robot.truth, scene.index.object, o.knobs->config_file());
  const std::filesystem::path out(o.out);
  ensure_output_dir(out);  // after the inputs are checked: a bad one leaves no directory
  check_output_files(out, {"false_stops.csv", "summary.json"});

  const std::size_t per_plan = base.episode.planner.candidates.count;
  const std::size_t plans = (o.motions + per_plan - 1) / per_plan;
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  const Rng root(o.seed);
  std::vector<std::vector<JointTrajectory>> cands(plans);
  run_jobs(plans, o.threads, progress, "plans",
           [&](std::size_t p) { cands[p] = free_motion_candidates(scene, base, p, root); });

  const std::vector<ForceModel> models{ForceModel::quiet, ForceModel::panda};
  std::vector<std::vector<FreeMotionTrial>> trials(models.size(),
                                                   std::vector<FreeMotionTrial>(o.motions));
  run_jobs(models.size() * o.motions, o.threads, progress, "motions", [&](std::size_t k) {
    const std::size_t m = k % o.motions;
    SimulatedEpisodeConfig cfg = base;
    cfg.robot.sensor.force_model = models[k / o.motions];
    const std::size_t p = m / per_plan;
    const std::size_t c = m % per_plan;
    FreeMotionTrial t;
    if (c < cands[p].size()) {
      t = run_free_motion(scene, cfg, cands[p][c], m, root);
    } else {
      t.motion = m;
      t.missing = true;
    }
    t.plan = p;
    t.candidate = c;
    trials[k / o.motions][m] = t;
  });

  std::string csv =
      "force_model,motion,plan,candidate,duration_s,cycles,peak_force_N,peak_contact_Nm,"
      "rms_tau_ext_Nm,readings,contact_readings,end\n";
  nlohmann::json rows = nlohmann::json::array();
  fmt::print("false stops per 100 motions that touch nothing ({} motions, seed {}):\n", o.motions,
             o.seed);
  std::string head = fmt::format("{:>12} {:>7} {:>10} {:>10} {:>9}", "force_model", "motions",
                                 "peak_p50_N", "peak_p95_N", "rms_Nm");
  for (const double f : o.forces) head += fmt::format(" {:>8}", fmt::format("{:g}N", f));
  head += fmt::format(" {:>16}", "false_contact_%");
  fmt::print("{}\n", head);
  for (std::size_t i = 0; i < models.size(); ++i) {
    const std::string name(to_string(models[i]));
    std::vector<double> peaks, rms;
    std::size_t ran = 0, touched = 0, readings = 0, positives = 0;
    for (const FreeMotionTrial& t : trials[i]) {
      if (t.missing) continue;
      ++ran;
      peaks.push_back(t.peak_force);
      rms.push_back(t.rms_tau_ext);
      touched += t.contact_readings > 0;
      readings += t.readings;
      positives += t.contact_readings;
      csv += fmt::format("{},{},{},{},{:.3f},{},{:.4f},{:.4f},{:.4f},{},{},{}\n", name, t.motion,
                         t.plan, t.candidate, t.duration_s, t.cycles, t.peak_force, t.peak_contact,
                         t.rms_tau_ext, t.readings, t.contact_readings, to_string(t.end));
    }
    double mean_sq = 0;
    for (const double r : rms) mean_sq += r * r;
    const double rms_all = rms.empty() ? 0 : std::sqrt(mean_sq / static_cast<double>(rms.size()));
    const double per100 = ran == 0 ? 0 : 100.0 / static_cast<double>(ran);
    nlohmann::json stops = nlohmann::json::array();
    std::string line = fmt::format("{:>12} {:>7} {:>10.2f} {:>10.2f} {:>9.3f}", name, ran,
                                   quantile(peaks, 0.5), quantile(peaks, 0.95), rms_all);
    for (const double f : o.forces) {
      const std::size_t n = count_false_stops(trials[i], f);
      stops.push_back({{"force_N", f}, {"false_stops", n}, {"per_100", per100 * n}});
      line += fmt::format(" {:>8.1f}", per100 * n);
    }
    line += fmt::format(" {:>16.1f}", per100 * touched);
    fmt::print("{}\n", line);
    rows.push_back({{"force_model", name},
                    {"motions", ran},
                    {"peak_force_p50_N", quantile(peaks, 0.5)},
                    {"peak_force_p95_N", quantile(peaks, 0.95)},
                    {"peak_force_max_N", quantile(peaks, 1.0)},
                    {"rms_tau_ext_Nm", rms_all},
                    {"early_stop", stops},
                    {"motions_with_a_false_contact", touched},
                    {"contact_readings", readings},
                    {"false_contact_readings", positives}});
  }
  const nlohmann::json summary = {
      {"motions", o.motions},
      {"seed", o.seed},
      {"candidate_family", std::string(to_string(base.episode.planner.candidates.family))},
      {"contact_threshold_Nm", base.episode.contact_threshold},
      {"config", o.knobs->config_file().empty()
                     ? ""
                     : std::filesystem::path(o.knobs->config_file()).filename().string()},
      {"settings", o.knobs->settings_yaml()},
      {"models", rows}};
  write_file_atomically(out / "false_stops.csv", csv);
  write_file_atomically(out / "summary.json", summary.dump(2) + "\n");
  fmt::print("wrote {}\nwrote {}\n", (out / "false_stops.csv").string(),
             (out / "summary.json").string());
}

}  // namespace

void add_false_stops_command(CLI::App& experiment) {
  auto o = std::make_shared<FalseStopOptions>();
  CLI::App* cmd = experiment.add_subcommand(
      "false-stops",
      "Early stops on motions that touch nothing (the box out of reach), per early-stop force, "
      "under force_model quiet and panda");
  cmd->add_option("--out", o->out, "output directory (created if needed)")->required();
  cmd->add_option("--motions", o->motions, "candidate motions, each run under both force models")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--forces", o->forces, "early-stop forces to count at (N)")
      ->delimiter(',')
      ->capture_default_str();
  o->knobs = std::make_unique<KnobFlags>(
      *cmd, std::vector<std::pair<std::string_view, std::string>>{{"candidates", ""}});
  cmd->add_option("--threads", o->threads, "motions run side by side (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--seed", o->seed, "random seed (beliefs, candidates, sensor noise)")
      ->check(seed_check())
      ->capture_default_str();
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  cmd->add_flag("--quiet", o->quiet, "no progress line");
  cmd->callback([o] { run_false_stops(*o); });
}

}  // namespace tbe::cli
