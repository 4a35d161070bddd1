// `tbe_sim experiment filter-ablation`: the paper's Table II (Appendix C) in the planar world.
// Writes DIR/filter_ablation.csv (one row per run and variant), DIR/summary.json, DIR/table.md
// (ours beside the paper's), DIR/example_runs.json (traces of a few runs with contact, for the
// figure), DIR/timing.json (wall time, threads: the only output that depends on the machine) and
// DIR/filter_ablation.png (tools/plot_filter_ablation.py, when matplotlib is installed).
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "output_files.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/experiments/filter_ablation.hpp"

namespace tbe::cli {
namespace {

using nlohmann::json;

constexpr double kCm2PerM2 = 1e4;

struct FilterAblationOptions {
  std::string out;
  std::string scene;
  int runs = 10000;
  int particles = 15;
  unsigned long long seed = 1;
  int threads = 0;
  std::string rollout = "lazy";
  double force_threshold = FilterAblationConfig{}.force_threshold;
  double force_noise = FilterAblationConfig{}.force_noise;
  double force_lag = FilterAblationConfig{}.force_lag;
  double gamma = FilterAblationConfig{}.contact.gamma;
  double period = FilterAblationConfig{}.period;
  double ap_threshold = FilterAblationConfig{}.ap_threshold_factor;
  bool no_guarded_stop = false;
  bool quiet = false;
  bool no_plot = false;
};

// The paper's Table II: mean and std of MSE and of the share of active particles.
struct PaperRow {
  double mse_mean, mse_std, ap_mean, ap_std;
};
constexpr std::array<PaperRow, kAblationVariants> kPaper = {
    {{0.40, 0.97, 0.19, 0.20}, {0.35, 0.87, 0.36, 0.28}, {0.45, 0.61, 1.00, 0.00}}};
constexpr std::array<const char*, kAblationVariants> kTitle = {"Binary", "Smooth",
                                                               "Smooth & Resampled"};

constexpr const char* kMseDefinition =
    "weighted mean squared error of the final particles against the true final box pose, in the "
    "state coordinates x, y (m, world frame) and yaw (rad): sum_i w_i ((x_i - x)^2 + (y_i - y)^2 "
    "+ (s wrap(yaw_i - yaw))^2), normalised weights w_i, yaw difference wrapped to (-pi, pi], "
    "s = yaw_scale_m_per_rad (half the box's longest side); in m^2";
constexpr const char* kPriorDefinition =
    "mse_prior_m2: the same MSE of the initial belief (uniform weights) against the true initial "
    "pose, mean over the same runs; mse_over_prior = mse_m2.mean / mse_prior_m2, the ratio of the "
    "means (below 1: the filter ends nearer the final truth than it started from the initial one)";
constexpr const char* kActiveDefinition =
    "ap: share of particles whose normalised weight after the last step is >= active_threshold "
    "= ap_threshold_factor / N (the paper's share of active particles, weights not close to "
    "zero); ap_floor: the same at trigger_threshold = weight_floor_factor / N, the floor that "
    "triggers resampling (smooth_resampled is active there by construction after resampling); "
    "ap_uniform: share with weight >= 1 / N (to within 1e-9 relative, so equal weights count); "
    "ess_over_n: (1 / sum_i w_i^2) / N";
constexpr const char* kSensorDefinition =
    "z_k at t_k = k * period from the truth's physics: F = sum of the normal forces of the "
    "probe-box contacts (mj_contactForce) in each truth physics step, low-passed with time "
    "constant force_lag_s, plus N(0, force_noise_n^2) noise at t_k, thresholded: z_k = [sensed + "
    "noise > force_threshold_n]. Never sampled from a filter's model. The filters' models: binary "
    "P(z=1|d) = alpha_tp if d <= 0 else alpha_fp; smooth (Eq. 21) alpha_fp + (alpha_tp - "
    "alpha_fp) exp(-gamma max(d, 0)), d the signed probe-box distance";

std::string duration_text(double seconds) {
  const auto s = static_cast<long>(seconds + 0.5);
  return s >= 3600 ? fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
                   : fmt::format("{}:{:02}", s / 60, s % 60);
}

bool ap_ordering(const FilterAblationResult& r) {
  return r.stats[0].ap_mean < r.stats[1].ap_mean && r.stats[1].ap_mean < r.stats[2].ap_mean;
}
bool mse_criterion(const FilterAblationResult& r) {
  return r.stats[2].mse_mean <= r.stats[0].mse_mean + r.stats[0].mse_std;
}

json mean_std(double mean, double std) {
  return {{"mean", mean}, {"std", std}};
}

json stats_json(const AblationStats& s) {
  return {{"runs", s.count},
          {"mse_m2", mean_std(s.mse_mean, s.mse_std)},
          {"mse_prior_m2", s.prior_mse_mean},
          {"mse_over_prior", s.mse_over_prior},
          {"ap", mean_std(s.ap_mean, s.ap_std)},
          {"ap_floor", mean_std(s.ap_floor_mean, s.ap_floor_std)},
          {"ap_uniform", mean_std(s.ap_uniform_mean, s.ap_uniform_std)},
          {"ess_over_n", mean_std(s.ess_over_n_mean, s.ess_over_n_std)}};
}

json displacement_json(const AblationDisplacement& d) {
  return {{"xy_m", {{"mean", d.xy_mean}, {"median", d.xy_median}, {"p95", d.xy_p95}}},
          {"yaw_rad", {{"mean", d.yaw_mean}, {"median", d.yaw_median}, {"p95", d.yaw_p95}}}};
}

std::string rows_csv(const FilterAblationResult& r) {
  std::string s =
      "run,variant,valid,mse_m2,mse_prior_m2,ap,ap_floor,ap_uniform,ess_over_n,contact_steps,"
      "positives,stop_step,truth_shift_xy_m,truth_shift_yaw_rad,resample_systematic,"
      "resample_contact,dropped\n";
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    const AblationRun& run = r.runs[i];
    for (AblationVariant v : kAllAblationVariants) {
      const AblationOutcome& o = run.outcome[static_cast<std::size_t>(v)];
      s += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", i, to_string(v),
                       run.valid ? 1 : 0, o.mse, run.initial_mse, o.ap, o.ap_floor, o.ap_uniform,
                       o.ess_over_n, run.contact_steps, run.positives, run.stop_step,
                       run.truth_shift_xy, run.truth_shift_yaw, o.resample_systematic,
                       o.resample_contact, o.dropped);
    }
  }
  return s;
}

json summary_json(const FilterAblationResult& r, const std::string& scene) {
  const FilterAblationConfig& c = r.config;
  json out;
  for (AblationVariant v : kAllAblationVariants) {
    out[std::string(to_string(v))] = stats_json(r.stats[static_cast<std::size_t>(v)]);
  }
  out["runs"] = c.runs;
  out["particles"] = c.particles;
  out["seed"] = c.seed;
  out["valid_runs"] = r.valid_runs;
  out["contact_runs"] = r.contact_runs;
  json contact_only;
  for (AblationVariant v : kAllAblationVariants) {
    contact_only[std::string(to_string(v))] = stats_json(summarise(r.runs, v, true));
  }
  out["contact_runs_only"] = contact_only;
  out["stopped_runs"] = r.stopped_runs;
  out["truth_displacement"] = displacement_json(r.displacement);
  out["definitions"] = {
      {"state", "box pose (x, y, yaw): x, y in m in the world frame, yaw in rad"},
      {"mse", kMseDefinition},
      {"mse_unit", "m^2"},
      {"yaw_scale_m_per_rad", c.yaw_scale},
      {"mse_prior", kPriorDefinition},
      {"active", kActiveDefinition},
      {"active_threshold", r.active_threshold},
      {"ap_threshold_factor", c.ap_threshold_factor},
      {"trigger_threshold", r.trigger_threshold},
      {"weight_floor_factor", c.resample.weight_floor_factor},
      {"mean_std", "mean and sample standard deviation (n - 1) over the valid runs"},
      {"measurement", kSensorDefinition},
      {"guarded_stop",
       "from the first z_k = 1 on, the servo target holds its value at t_k for the rest of the "
       "sweep; the filters predict over the same executed targets; stopped_runs counts the runs "
       "where it fired"},
      {"truth_displacement",
       "the true box between t_0 and t_K: xy distance (m) and |wrap(yaw change)| (rad); mean, "
       "median and 95th percentile (linear interpolation) over the valid runs"},
      {"resampling",
       "smooth_resampled only, after each update when any normalised weight < "
       "weight_floor_factor / N: contact-aware after z_k = 1 (M candidates by importance sampling "
       "plus noise, scored by the smooth model (Eq. 21) against z = 1, replacing "
       "the low-weight particles), systematic with jitter of duplicates after z_k = 0"},
      {"distribution",
       "truth x, y ~ N(0, truth_sigma_pos), yaw ~ N(0, truth_sigma_yaw); estimate mu = truth + "
       "N(0, belief_sigma_pos / belief_sigma_yaw); particles ~ N(mu, belief sigmas); straight "
       "sweep through mu + U(-sweep_offset, sweep_offset) sideways, from sweep_before before to "
       "sweep_after beyond, random direction, smoothstep timing over duration"},
      {"prediction",
       "every particle rolled through the period's servo targets in the filter's model from the "
       "measured probe state, box at rest at the particle's pose (lazy: full physics only where "
       "the probe-only sweep comes within near_contact_margin)"}};
  out["config"] = {
      {"scene", scene},
      {"duration_s", c.duration},
      {"period_s", c.period},
      {"steps", r.steps},
      {"filter_timestep_s", c.filter_timestep},
      {"truth_timestep_s", c.truth_timestep},
      {"truth_sigma_pos_m", c.truth_sigma_pos},
      {"truth_sigma_yaw_rad", c.truth_sigma_yaw},
      {"belief_sigma_pos_m", c.belief_sigma_pos},
      {"belief_sigma_yaw_rad", c.belief_sigma_yaw},
      {"sweep_before_m", c.sweep_before},
      {"sweep_after_m", c.sweep_after},
      {"sweep_offset_m", c.sweep_offset},
      {"force_threshold_n", c.force_threshold},
      {"force_noise_n", c.force_noise},
      {"force_lag_s", c.force_lag},
      {"guarded_stop", c.guarded_stop},
      {"alpha_tp", c.contact.alpha_tp},
      {"alpha_fp", c.contact.alpha_fp},
      {"gamma_per_m", c.contact.gamma},
      {"contact_samples",
       c.resample.contact_samples == 0 ? c.particles : c.resample.contact_samples},
      {"contact_noise",
       {c.resample.contact_noise.x, c.resample.contact_noise.y, c.resample.contact_noise.yaw}},
      {"systematic_jitter",
       {c.resample.systematic_jitter.x, c.resample.systematic_jitter.y,
        c.resample.systematic_jitter.yaw}},
      {"rollout", c.mode == PredictMode::lazy ? "lazy" : "naive"},
      {"near_contact_margin_m", c.near_contact_margin}};
  json paper;
  for (AblationVariant v : kAllAblationVariants) {
    const PaperRow& p = kPaper[static_cast<std::size_t>(v)];
    paper[std::string(to_string(v))] = {{"mse", mean_std(p.mse_mean, p.mse_std)},
                                        {"ap", mean_std(p.ap_mean, p.ap_std)}};
  }
  paper["note"] =
      "Table II of the paper; its MSE unit is not stated; its share of active particles (weights "
      "not close to zero) is what ap measures, at ap_threshold_factor / N";
  out["paper"] = paper;
  out["acceptance"] = {{"ap_binary_lt_smooth_lt_resampled", ap_ordering(r)},
                       {"mse_resampled_le_binary_plus_one_std", mse_criterion(r)}};
  return out;
}

std::string table_md(const FilterAblationResult& r) {
  const FilterAblationConfig& c = r.config;
  using Cell = std::function<std::string(const AblationStats&, std::size_t)>;
  const auto contact = std::array<AblationStats, kAblationVariants>{
      summarise(r.runs, AblationVariant::binary, true),
      summarise(r.runs, AblationVariant::smooth, true),
      summarise(r.runs, AblationVariant::smooth_resampled, true)};
  auto row = [](const std::string& name, const std::array<AblationStats, kAblationVariants>& st,
                const Cell& f) {
    std::string s = "| " + name + " |";
    for (std::size_t v = 0; v < kAblationVariants; ++v) s += " " + f(st[v], v) + " |";
    return s + "\n";
  };
  auto pm = [](double m, double sd) { return fmt::format("{:.2f} ± {:.2f}", m, sd); };
  const Cell mse = [&](const AblationStats& a, std::size_t) {
    return pm(a.mse_mean * kCm2PerM2, a.mse_std * kCm2PerM2);
  };
  const Cell prior = [](const AblationStats& a, std::size_t) {
    return fmt::format("{:.2f}", a.prior_mse_mean * kCm2PerM2);
  };
  const Cell ratio = [](const AblationStats& a, std::size_t) {
    return fmt::format("{:.2f}", a.mse_over_prior);
  };
  const Cell active = [&](const AblationStats& a, std::size_t) { return pm(a.ap_mean, a.ap_std); };
  const Cell floor = [&](const AblationStats& a, std::size_t) {
    return pm(a.ap_floor_mean, a.ap_floor_std);
  };
  const Cell uniform = [&](const AblationStats& a, std::size_t) {
    return pm(a.ap_uniform_mean, a.ap_uniform_std);
  };
  const Cell ess = [&](const AblationStats& a, std::size_t) {
    return pm(a.ess_over_n_mean, a.ess_over_n_std);
  };
  const Cell paper_mse = [&](const AblationStats&, std::size_t v) {
    return pm(kPaper[v].mse_mean, kPaper[v].mse_std);
  };
  const Cell paper_ap = [&](const AblationStats&, std::size_t v) {
    return pm(kPaper[v].ap_mean, kPaper[v].ap_std);
  };

  std::string s = "# Particle-filter ablation (the paper's Table II)\n\n";
  s += fmt::format(
      "{} runs ({} valid, {} with a true contact, {} stopped by the guarded motion), {} "
      "particles, seed {}, planar world, {} measurements every {} s. Sensor: the truth's "
      "probe-box normal contact force, low-passed (time constant {} s), plus Gaussian noise "
      "(standard deviation {} N), thresholded at {} N.\n\n",
      c.runs, r.valid_runs, r.contact_runs, r.stopped_runs, c.particles, c.seed, r.steps, c.period,
      c.force_lag, c.force_noise, c.force_threshold);
  s += "| | Binary | Smooth | Smooth & Resampled |\n| --- | --- | --- | --- |\n";
  s += row("MSE, ours (cm²)", r.stats, mse);
  s += row("MSE, paper (unit not stated)", r.stats, paper_mse);
  s += row("MSE of the prior, ours (cm²)", r.stats, prior);
  s += row("MSE / prior MSE, ours", r.stats, ratio);
  const std::string ap_name = fmt::format("AP (w ≥ {:g}/N), ours", c.ap_threshold_factor);
  s += row(ap_name, r.stats, active);
  s += row("Share of AP, paper", r.stats, paper_ap);
  s += row(fmt::format("AP at the resampling trigger (w ≥ {:g}/N), ours",
                       c.resample.weight_floor_factor),
           r.stats, floor);
  s += row("AP (w ≥ 1/N), ours", r.stats, uniform);
  s += row("ESS / N, ours", r.stats, ess);
  s += row("MSE / prior MSE, ours, contact runs only", contact, ratio);
  s += row(ap_name + ", contact runs only", contact, active);
  s += "\n";
  const AblationDisplacement& d = r.displacement;
  s += fmt::format(
      "Mean ± sample standard deviation over the valid runs. State (x, y, yaw): x, y in m, yaw "
      "in rad; the MSE in cm² (summary.json gives m²: 1 cm² = 1e-4 m²). The true box moved "
      "between t_0 and t_K by {:.2f} mm mean, {:.2f} mm median, {:.2f} mm p95 in xy and "
      "{:.4f} / {:.4f} / {:.4f} rad in yaw (sweep length {:.0f} mm).\n\n",
      d.xy_mean * 1e3, d.xy_median * 1e3, d.xy_p95 * 1e3, d.yaw_mean, d.yaw_median, d.yaw_p95,
      (c.sweep_before + c.sweep_after) * 1e3);
  s += fmt::format("- MSE: {}.\n", kMseDefinition);
  s += fmt::format("- Prior: {}.\n", kPriorDefinition);
  s += fmt::format("- Active particles: {} (active_threshold = {:.4g} for N = {}).\n",
                   kActiveDefinition, r.active_threshold, c.particles);
  s += fmt::format("- Measurement: {}.\n", kSensorDefinition);
  s += fmt::format(
      "- Acceptance (issue 4): AP ordering binary < smooth < smooth & resampled: "
      "**{}**; resampled mean MSE <= binary mean MSE + one binary std: **{}**.\n",
      ap_ordering(r) ? "yes" : "no", mse_criterion(r) ? "yes" : "no");
  return s;
}

json particles_json(const std::vector<double>& p) {  // (N x 4) -> [[x, y, yaw, w], ...]
  json a = json::array();
  for (std::size_t i = 0; i + 3 < p.size(); i += 4)
    a.push_back({p[i], p[i + 1], p[i + 2], p[i + 3]});
  return a;
}

// Up to three recorded runs with a true contact (else the first recorded ones).
json examples_json(const FilterAblationResult& r) {
  std::vector<std::size_t> pick;
  for (std::size_t i = 0; i < r.traces.size() && pick.size() < 3; ++i) {
    if (r.runs[i].valid && r.runs[i].contact_steps > 0) pick.push_back(i);
  }
  for (std::size_t i = 0; i < r.traces.size() && pick.size() < 3; ++i) {
    if (r.runs[i].valid && r.runs[i].contact_steps == 0) pick.push_back(i);
  }
  json runs = json::array();
  for (std::size_t i : pick) {
    const AblationTrace& t = r.traces[i];
    json probe = json::array();
    for (std::size_t k = 0; k + 1 < t.probe.size(); k += 2)
      probe.push_back({t.probe[k], t.probe[k + 1]});
    json e = {{"run", i},
              {"truth_start", t.truth_start},
              {"truth_end", t.truth_end},
              {"estimate", t.estimate},
              {"sweep_start", t.sweep_start},
              {"sweep_end", t.sweep_end},
              {"probe", probe},
              {"contact", t.contact},
              {"z", t.z},
              {"sensed", t.sensed},
              {"stop_step", r.runs[i].stop_step},
              {"initial", particles_json(t.initial)}};
    for (AblationVariant v : kAllAblationVariants) {
      e[std::string(to_string(v))] = particles_json(t.final[static_cast<std::size_t>(v)]);
    }
    runs.push_back(e);
  }
  return {{"runs", runs}};
}

void run_filter_ablation_command(const FilterAblationOptions& o) {
  const std::filesystem::path dir = o.out;
  const auto scene_path =
      o.scene.empty() ? default_scene_dir() / "planar_box.xml" : std::filesystem::path(o.scene);
  note_input(scene_path);
  ensure_output_dir(dir);
  check_output_files(dir, {"filter_ablation.csv", "summary.json", "table.md", "example_runs.json",
                           "timing.json", "filter_ablation.png"});
  const PlanarScene scene = PlanarScene::load(scene_path);
  FilterAblationConfig cfg;
  cfg.runs = static_cast<std::size_t>(o.runs);
  cfg.particles = static_cast<std::size_t>(o.particles);
  cfg.seed = o.seed;
  cfg.mode = o.rollout == "naive" ? PredictMode::naive : PredictMode::lazy;
  cfg.force_threshold = o.force_threshold;
  cfg.contact.gamma = o.gamma;
  cfg.period = o.period;
  cfg.ap_threshold_factor = o.ap_threshold;
  cfg.force_noise = o.force_noise;
  cfg.force_lag = o.force_lag;
  cfg.guarded_stop = !o.no_guarded_stop;
  cfg.record_runs = 30;

  const bool show = !o.quiet && ::isatty(STDOUT_FILENO) != 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  AblationProgress progress;
  if (show) {
    progress = [&](std::size_t done, std::size_t total) {
      const double t = elapsed();
      const double rate = static_cast<double>(done) / std::max(t, 1e-9);
      const double left = static_cast<double>(total - done) / std::max(rate, 1e-9);
      std::fprintf(stderr, "\rfilter-ablation: %zu/%zu runs  %.1f runs/s  %s left   ", done, total,
                   rate, duration_text(left).c_str());
      std::fflush(stderr);
    };
  }
  const FilterAblationResult r = run_filter_ablation(scene, cfg, o.threads, progress);
  const double seconds = elapsed();
  if (show) std::fprintf(stderr, "\n");

  const auto csv_path = dir / "filter_ablation.csv";
  const auto json_path = dir / "summary.json";
  const auto table_path = dir / "table.md";
  const auto png_path = dir / "filter_ablation.png";
  write_file_atomically(csv_path, rows_csv(r));
  write_file_atomically(json_path, summary_json(r, scene.path.string()).dump(2) + "\n");
  write_file_atomically(table_path, table_md(r));
  json examples = examples_json(r);
  examples["box_half_size"] = scene.index.box_half_size;
  write_file_atomically(dir / "example_runs.json", examples.dump() + "\n");
  const json timing = {{"wall_s", seconds},
                       {"threads", r.threads},
                       {"runs_per_s", static_cast<double>(r.runs.size()) / seconds},
                       {"physics_steps", r.physics_steps},
                       {"physics_steps_per_s", static_cast<double>(r.physics_steps) / seconds}};
  write_file_atomically(dir / "timing.json", timing.dump(2) + "\n");
  const bool plotted = !o.no_plot && run_plot_script("plot_filter_ablation.py", dir);

  if (o.quiet) return;
  fmt::print(
      "filter ablation: {} runs ({} valid, {} with contact), {} particles, seed {}, "
      "{} threads ({:.1f} s)\n",
      r.runs.size(), r.valid_runs, r.contact_runs, r.config.particles, r.config.seed, r.threads,
      seconds);
  fmt::print("{:<18} {:>22} {:>9} {:>14} {:>9} {:>10} {:>7}\n", "variant", "MSE (cm^2)", "/prior",
             "AP", "AP floor", "AP 1/N", "ESS/N");
  for (AblationVariant v : kAllAblationVariants) {
    const AblationStats& s = r.stats[static_cast<std::size_t>(v)];
    fmt::print(
        "{:<18} {:>10.3f} +- {:<8.3f} {:>9.3f} {:>5.2f} +- {:.2f} {:>9.2f} {:>10.2f} {:>7.2f}\n",
        to_string(v), s.mse_mean * kCm2PerM2, s.mse_std * kCm2PerM2, s.mse_over_prior, s.ap_mean,
        s.ap_std, s.ap_floor_mean, s.ap_uniform_mean, s.ess_over_n_mean);
  }
  fmt::print("truth moved {:.2f} mm mean, {:.2f} mm median, {:.2f} mm p95; {} runs stopped\n",
             r.displacement.xy_mean * 1e3, r.displacement.xy_median * 1e3,
             r.displacement.xy_p95 * 1e3, r.stopped_runs);
  fmt::print("AP ordering binary < smooth < resampled: {}; resampled MSE <= binary + 1 std: {}\n",
             ap_ordering(r) ? "yes" : "no", mse_criterion(r) ? "yes" : "no");
  fmt::print("wrote {}\nwrote {}\nwrote {}\n", csv_path.string(), json_path.string(),
             table_path.string());
  if (plotted) {
    fmt::print("wrote {}\n", png_path.string());
  } else if (!o.no_plot) {
    fmt::print(
        "plot not drawn: /usr/bin/python3 with matplotlib is missing or "
        "tools/plot_filter_ablation.py failed\n");
  }
}

}  // namespace

void add_filter_ablation_command(CLI::App& experiment) {
  auto o = std::make_shared<FilterAblationOptions>();
  CLI::App* cmd = experiment.add_subcommand(
      "filter-ablation",
      "Table II: binary vs smooth measurement model vs smooth with resampling, planar world");
  cmd->add_option("--out", o->out, "output directory (created if needed)")->required();
  cmd->add_option("--runs", o->runs, "experiment runs")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  cmd->add_option("--particles", o->particles, "particles per filter")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "root random seed")
      ->check(seed_check())
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  cmd->add_option("--scene", o->scene, "planar MJCF scene (default: scenes/planar_box.xml)");
  cmd->add_option("--rollout", o->rollout, "lazy or naive prediction")
      ->check(CLI::IsMember({"lazy", "naive"}))
      ->capture_default_str();
  cmd->add_option("--force-threshold", o->force_threshold,
                  "contact sensor: z = 1 when the lagged, noisy probe-box contact force of the "
                  "true simulation exceeds this, N (> 0)")
      ->capture_default_str();
  cmd->add_option("--force-noise", o->force_noise,
                  "contact sensor: standard deviation of the additive Gaussian noise, N (>= 0)")
      ->capture_default_str();
  cmd->add_option("--force-lag", o->force_lag,
                  "contact sensor: time constant of the first-order low-pass, s (>= 0; 0: no lag)")
      ->capture_default_str();
  cmd->add_option("--gamma", o->gamma,
                  "the smooth model's decay (Eq. 21) in the smooth filters, 1/m (>= 0)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--period", o->period,
                  "between readings, s: a whole number of the truth's and the filters' steps")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  cmd->add_option("--ap-threshold", o->ap_threshold,
                  "a particle is active when its weight is >= this / N (reported as ap beside "
                  "ap_floor, the resampling trigger's floor); in (0, 1]")
      ->check(CLI::Range(1e-9, 1.0))
      ->capture_default_str();
  cmd->add_flag("--no-guarded-stop", o->no_guarded_stop,
                "keep sweeping after the first positive reading (default: the servo target holds "
                "from then on)");
  cmd->add_flag("--quiet", o->quiet, "no progress line and no summary on stdout");
  cmd->add_flag("--no-plot", o->no_plot, "skip the PNG");
  cmd->callback([o] { run_filter_ablation_command(*o); });
}

}  // namespace tbe::cli
