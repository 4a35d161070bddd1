// `tbe_sim experiment grasp-tolerance --out DIR`: how far off the box may be for the open-loop
// grasp to lift it, in the truth world, against what grasp_succeeds_on predicts. One grasp per
// grid point (along, across, yaw: where the box is relative to the grasp's target). Writes
// DIR/grasp_tolerance.csv (one row per grasp), DIR/summary.json (agreement, false positives and
// negatives, the grasp parameters) and DIR/grasp_tolerance.png (when Debian's matplotlib is
// there), and prints the agreement.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "output_files.hpp"
#include "parallel_jobs.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace tbe::cli {
namespace {

struct GraspToleranceOptions {
  std::string out;
  std::vector<double> along{0.0, 0.06, 0.01};         // m: start stop step
  std::vector<double> across{-0.025, 0.025, 0.0025};  // m
  std::vector<double> yaw{-0.8, 0.8, 0.1};            // rad
  int threads = 0;
  unsigned long long seed = 1;
  std::string scene;
  std::string config;
  bool quiet = false;
  bool no_plot = false;
};

// start, start + step, ... up to stop (within step / 1000); every complaint is one line.
std::vector<double> grid_axis(const std::vector<double>& a, const char* flag) {
  if (a.size() != 3 || !std::isfinite(a[0]) || !std::isfinite(a[1]) || !std::isfinite(a[2]) ||
      !(a[2] > 0) || a[1] < a[0]) {
    throw UsageError(
        fmt::format("{} takes START STOP STEP: finite, STOP >= START, STEP > 0", flag));
  }
  const double n = std::floor((a[1] - a[0]) / a[2] + 1e-3) + 1;
  if (n > 10000) throw UsageError(fmt::format("{}: more than 10000 values", flag));
  std::vector<double> v(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = a[0] + static_cast<double>(i) * a[2];
  return v;
}

nlohmann::json axis_json(const std::vector<double>& a) {
  return {{"start", a[0]}, {"stop", a[1]}, {"step", a[2]}};
}

void run_grasp_tolerance(const GraspToleranceOptions& o) {
  const std::vector<double> along = grid_axis(o.along, "--along");
  const std::vector<double> across = grid_axis(o.across, "--across");
  const std::vector<double> yaw = grid_axis(o.yaw, "--yaw");
  const std::size_t total = along.size() * across.size() * yaw.size();
  if (total > 1000000) throw UsageError("the grid holds more than 1,000,000 grasps");
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  note_input(path);
  if (!o.config.empty()) note_input(o.config);
  SimulatedEpisodeConfig cfg;
  if (!o.config.empty()) cfg = load_simulated_config(o.config);
  const PandaScene scene = PandaScene::load(path, cfg.episode.object, cfg.episode.robot);
  check_box_size_error(cfg.robot.truth, scene.index.object, o.config);
  const std::filesystem::path out(o.out);
  ensure_output_dir(out);  // after the inputs are checked: a bad one leaves no directory
  check_output_files(out, {"grasp_tolerance.csv", "summary.json", "grasp_tolerance.png"});

  std::vector<GraspTrial> trials(total);
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  const Rng root(o.seed);
  run_jobs(total, o.threads, progress, "grasps", [&](std::size_t k) {
    const std::size_t i = k / (across.size() * yaw.size());
    const std::size_t j = k / yaw.size() % across.size();
    trials[k] =
        simulate_grasp_trial(scene, cfg, along[i], across[j], yaw[k % yaw.size()], root.split(k));
  });

  std::size_t lifted = 0, predicted = 0, fp = 0, fn = 0;
  std::string csv = "along_m,across_m,yaw_rad,lifted,predicted,grasp_end\n";
  for (const GraspTrial& t : trials) {
    lifted += t.lifted;
    predicted += t.predicted;
    fp += t.predicted && !t.lifted;
    fn += !t.predicted && t.lifted;
    std::string end = to_string(t.grasp_end, '+');
    csv += fmt::format("{:.6f},{:.6f},{:.6f},{},{},{}\n", t.along, t.across, t.yaw,
                       t.lifted ? 1 : 0, t.predicted ? 1 : 0, end);
  }
  const double agreement = 1.0 - static_cast<double>(fp + fn) / static_cast<double>(total);
  const GraspConfig& g = cfg.episode.grasp;
  const nlohmann::json summary = {
      {"grasps", total},
      {"lifted", lifted},
      {"predicted", predicted},
      {"agreement", agreement},
      {"false_positives", fp},
      {"false_negatives", fn},
      {"seed", o.seed},
      {"config", o.config.empty() ? "" : std::filesystem::path(o.config).filename().string()},
      {"along_m", axis_json(o.along)},
      {"across_m", axis_json(o.across)},
      {"yaw_rad", axis_json(o.yaw)},
      {"grasp",
       {{"open_width", g.open_width},
        {"finger_radius", g.finger_radius},
        {"lateral_margin", g.lateral_margin},
        {"end_margin", g.end_margin},
        {"yaw_tolerance", g.yaw_tolerance}}}};
  write_file_atomically(out / "grasp_tolerance.csv", csv);
  write_file_atomically(out / "summary.json", summary.dump(2) + "\n");
  const bool plotted = !o.no_plot && run_plot_script("plot_grasp_tolerance.py", out);
  fmt::print(
      "grasp tolerance: {} grasps, {} lifted, {} predicted; grasp_succeeds_on agrees with {:.1f} "
      "% ({} false positives, {} false negatives)\n",
      total, lifted, predicted, 100 * agreement, fp, fn);
  fmt::print("wrote {}\nwrote {}\n", (out / "grasp_tolerance.csv").string(),
             (out / "summary.json").string());
  if (plotted) fmt::print("wrote {}\n", (out / "grasp_tolerance.png").string());
}

}  // namespace

void add_grasp_tolerance_command(CLI::App& experiment) {
  auto o = std::make_shared<GraspToleranceOptions>();
  CLI::App* cmd = experiment.add_subcommand(
      "grasp-tolerance",
      "The open-loop grasp with the box off its target, in the truth world, against "
      "grasp_succeeds_on's prediction (calibrates P(grasp))");
  cmd->add_option("--out", o->out, "output directory (created if needed)")->required();
  cmd->add_option("--along", o->along, "START STOP STEP, m along the box's long side")
      ->expected(3)
      ->capture_default_str();
  cmd->add_option("--across", o->across, "START STOP STEP, m across it (the closing direction)")
      ->expected(3)
      ->capture_default_str();
  cmd->add_option("--yaw", o->yaw, "START STOP STEP, rad turned")
      ->expected(3)
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "grasps run side by side (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--seed", o->seed, "random seed (sensor noise)")
      ->check(seed_check())
      ->capture_default_str();
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  cmd->add_option("--config", o->config,
                  "YAML episode and simulated-robot parameters (as for the main job)");
  cmd->add_flag("--quiet", o->quiet, "no progress line");
  cmd->add_flag("--no-plot", o->no_plot, "skip the PNG");
  cmd->callback([o] { run_grasp_tolerance(*o); });
}

}  // namespace tbe::cli
