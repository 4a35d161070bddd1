// `tbe_sim experiment grasp`: the paper's Table I in simulation. Episodes against the simulated
// Panda with random true box poses; episode e draws everything from Rng(seed).split(e), so both
// methods meet the same boxes and a shard K/N (episodes e with e mod N = K - 1) gives exactly the
// rows a single run gives for those episodes.
// Writes DIR/grasp.csv (one row per method and episode), DIR/summary.json and DIR/table.md.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "output_files.hpp"
#include "parallel_jobs.hpp"
#include "tbe/engine/config.hpp"
#include "tbe/engine/simulated_episode.hpp"

namespace tbe::cli {
namespace {

struct GraspOptions {
  std::string out;
  std::string scene;
  std::string method = "both";
  std::string shard = "1/1";
  std::string config;
  int episodes = 100;
  int particles = 100;
  int candidates = 20;
  int max_iterations = 15;
  int threads = 0;
  unsigned long long seed = 1;
  bool quiet = false;
  bool no_plot = false;
};

struct Row {
  std::string method;
  int episode = 0;
  bool success = false;
  std::size_t iterations = 0;
  double grasp_probability = 0, error_mm = 0, wall_s = 0, mean_latency_s = 0;
  std::string grasp_end;  // how the grasp's motions ended (tbe::execute_grasp), '+'-separated
};

// Wilson score interval for k successes in n trials at 95 %.
std::array<double, 2> wilson95(int k, int n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

Row run_one(const PandaScene& scene, const GraspOptions& o, const SimulatedEpisodeConfig& base,
            const std::string& method, int episode) {
  SimulatedEpisodeConfig cfg = base;
  cfg.episode.particles = static_cast<std::size_t>(o.particles);
  cfg.episode.planner.candidates.count = static_cast<std::size_t>(o.candidates);
  cfg.episode.max_iterations = static_cast<std::size_t>(o.max_iterations);
  cfg.episode.planner.method =
      method == "proposed" ? SelectionMethod::proposed : SelectionMethod::uninformed;
  const Rng rng = Rng(o.seed).split(static_cast<std::uint64_t>(episode));
  const auto e0 = std::chrono::steady_clock::now();
  const EpisodeResult r = run_simulated_episode(scene, cfg, rng, 1);
  Row row;
  row.method = method;
  row.episode = episode;
  row.success = r.success;
  row.iterations = r.iterations;
  row.grasp_probability = r.grasp_probability;
  row.grasp_end = r.grasp_end;
  std::replace(row.grasp_end.begin(), row.grasp_end.end(), ',', '+');
  // Against where the box was when the grasp started: a localising motion may have pushed it.
  const Pose& truth = r.true_pose_at_grasp.value_or(r.true_pose);
  row.error_mm =
      1000 * std::hypot(r.estimate.pos[0] - truth.pos[0], r.estimate.pos[1] - truth.pos[1]);
  row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
  double lat = 0;
  for (double l : r.planning_latency_s) lat += l;
  row.mean_latency_s =
      r.planning_latency_s.empty() ? 0 : lat / static_cast<double>(r.planning_latency_s.size());
  return row;
}

// The settings a run's outputs depend on; shards of one sweep must agree on all of them.
struct RunMeta {
  unsigned long long seed = 1;
  int episodes = 0;  // of the whole sweep, over all shards
  int particles = 0, candidates = 0, max_iterations = 0;
  std::string config;  // the --config file's name, "" for none
  std::vector<std::string> methods;
  [[nodiscard]] nlohmann::json json() const {
    return {{"seed", seed},
            {"episodes_total", episodes},
            {"particles", particles},
            {"candidates", candidates},
            {"max_iterations", max_iterations},
            {"config", config},
            {"methods", methods}};
  }
};

const char* const kCsvHeader =
    "method,episode,success,iterations,grasp_probability,estimate_error_mm,wall_s,"
    "mean_planning_latency_s,grasp_end";

// DIR/grasp.csv, DIR/summary.json and DIR/table.md from `rows` (sorted by method, then
// episode); prints the table.
void write_grasp_outputs(const std::filesystem::path& out, std::vector<Row> rows,
                         const RunMeta& meta, const std::string& shard, bool no_plot) {
  const auto method_rank = [&](const std::string& m) {
    return std::find(meta.methods.begin(), meta.methods.end(), m) - meta.methods.begin();
  };
  std::stable_sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) {
    const auto ra = method_rank(a.method), rb = method_rank(b.method);
    return ra != rb ? ra < rb : a.episode < b.episode;
  });
  std::string csv = std::string(kCsvHeader) + "\n";
  for (const Row& r : rows) {
    csv += fmt::format("{},{},{},{},{:.6f},{:.3f},{:.3f},{:.4f},{}\n", r.method, r.episode,
                       r.success ? 1 : 0, r.iterations, r.grasp_probability, r.error_mm, r.wall_s,
                       r.mean_latency_s, r.grasp_end);
  }
  nlohmann::json summary = meta.json();
  summary["shard"] = shard;
  std::string md =
      "| method | episodes | success rate | 95 % CI | iterations (mean +- std) |\n"
      "|---|---|---|---|---|\n";
  for (const std::string& m : meta.methods) {
    int n = 0, k = 0;
    double s = 0, s2 = 0;
    std::vector<double> walls;
    for (const Row& r : rows) {
      if (r.method != m) continue;
      ++n;
      k += r.success;
      s += static_cast<double>(r.iterations);
      s2 += static_cast<double>(r.iterations * r.iterations);
      walls.push_back(r.wall_s);
    }
    const double mean = n ? s / n : 0;
    const double sd = n > 1 ? std::sqrt(std::max(0.0, (s2 - n * mean * mean) / (n - 1))) : 0;
    std::sort(walls.begin(), walls.end());
    const auto ci = wilson95(k, n);
    summary[m] = {{"episodes", n},
                  {"success_rate", n ? static_cast<double>(k) / n : 0.0},
                  {"success_ci95", {ci[0], ci[1]}},
                  {"iterations_mean", mean},
                  {"iterations_std", sd},
                  {"median_wall_s", walls.empty() ? 0.0 : walls[walls.size() / 2]}};
    md += fmt::format("| {} | {} | {:.2f} | [{:.2f}, {:.2f}] | {:.1f} +- {:.1f} |\n", m, n,
                      n ? static_cast<double>(k) / n : 0.0, ci[0], ci[1], mean, sd);
  }
  md +=
      "\nPaper (real robot, 10 runs each): proposed 80 % success; better than the uninformed "
      "baseline in success rate and iterations.\n";
  write_file_atomically(out / "grasp.csv", csv);
  write_file_atomically(out / "summary.json", summary.dump(2) + "\n");
  write_file_atomically(out / "table.md", md);
  if (!no_plot) run_plot_script("plot_grasp.py", out);
  fmt::print("{}", md);
}

void run_grasp(const GraspOptions& o) {
  int shard_k = 0, shard_n = 0;
  if (std::sscanf(o.shard.c_str(), "%d/%d", &shard_k, &shard_n) != 2 || shard_n < 1 ||
      shard_k < 1 || shard_k > shard_n) {
    throw UsageError("--shard must be K/N with 1 <= K <= N");
  }
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  const PandaScene scene = PandaScene::load(path);
  const SimulatedEpisodeConfig base =
      o.config.empty() ? SimulatedEpisodeConfig{} : load_simulated_config(o.config);
  check_box_size_error(base.robot.truth, scene.index.box_half_size, o.config);
  const std::filesystem::path out(o.out);
  ensure_output_dir(out);  // after the inputs are checked: a bad one leaves no directory
  std::vector<std::string> methods;
  if (o.method == "both" || o.method == "proposed") methods.push_back("proposed");
  if (o.method == "both" || o.method == "uninformed") methods.push_back("uninformed");

  std::vector<int> episodes;
  for (int e = 0; e < o.episodes; ++e) {
    if (e % shard_n == shard_k - 1) episodes.push_back(e);
  }
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  // Episodes run side by side, one thread each (a planning iteration has too little work to keep
  // several threads busy as well as whole episodes do); rows are written by index.
  struct Job {
    std::string method;
    int episode;
  };
  std::vector<Job> jobs;
  for (const std::string& m : methods) {
    for (int e : episodes) jobs.push_back({m, e});
  }
  std::vector<Row> rows(jobs.size());
  run_jobs(jobs.size(), o.threads, progress, "episodes", [&](std::size_t j) {
    rows[j] = run_one(scene, o, base, jobs[j].method, jobs[j].episode);
  });

  RunMeta meta;
  meta.seed = o.seed;
  meta.episodes = o.episodes;
  meta.particles = o.particles;
  meta.candidates = o.candidates;
  meta.max_iterations = o.max_iterations;
  meta.config = o.config.empty() ? "" : std::filesystem::path(o.config).filename().string();
  meta.methods = methods;
  write_grasp_outputs(out, std::move(rows), meta, o.shard, o.no_plot);
}

// Reads one shard's outputs: DIR/summary.json (its settings) and DIR/grasp.csv (its rows).
void read_shard(const std::filesystem::path& dir, RunMeta& meta, std::vector<Row>& rows) {
  const auto read = [&](const std::filesystem::path& f) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(f, ec)) throw UsageError(f.string() + ": no such file");
    std::ifstream in(f);
    if (!in) throw UsageError(f.string() + ": cannot be read");
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const auto summary_path = dir / "summary.json";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read(summary_path));
    meta.seed = j.at("seed").get<unsigned long long>();
    meta.episodes = j.at("episodes_total").get<int>();
    meta.particles = j.at("particles").get<int>();
    meta.candidates = j.at("candidates").get<int>();
    meta.max_iterations = j.at("max_iterations").get<int>();
    meta.config = j.at("config").get<std::string>();
    meta.methods = j.at("methods").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    throw UsageError(summary_path.string() + ": not a tbe_sim experiment grasp summary");
  }
  const auto csv_path = dir / "grasp.csv";
  std::istringstream csv(read(csv_path));
  std::string line;
  if (!std::getline(csv, line) || line != kCsvHeader) {
    throw UsageError(csv_path.string() + ": not a tbe_sim experiment grasp table");
  }
  for (int n = 2; std::getline(csv, line); ++n) {
    if (line.empty()) continue;
    Row r;
    char method[32] = {};
    int success = 0;
    std::size_t iterations = 0;
    char grasp_end[128] = {};
    if (std::sscanf(line.c_str(), "%31[a-z],%d,%d,%zu,%lf,%lf,%lf,%lf,%127[a-z_+]", method,
                    &r.episode, &success, &iterations, &r.grasp_probability, &r.error_mm, &r.wall_s,
                    &r.mean_latency_s, grasp_end) != 9 ||
        std::find(meta.methods.begin(), meta.methods.end(), method) == meta.methods.end() ||
        r.episode < 0 || r.episode >= meta.episodes || (success != 0 && success != 1)) {
      throw UsageError(fmt::format("{}:{}: malformed row", csv_path.string(), n));
    }
    r.method = method;
    r.grasp_end = grasp_end;
    r.success = success == 1;
    r.iterations = iterations;
    rows.push_back(r);
  }
}

void run_merge(const std::vector<std::string>& dirs, const std::string& out_dir, bool no_plot) {
  RunMeta meta;
  std::vector<Row> rows;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    RunMeta m;
    read_shard(dirs[d], m, rows);
    if (d == 0) {
      meta = m;
    } else if (m.json() != meta.json()) {
      throw UsageError(dirs[d] + ": its settings differ from " + dirs[0] +
                       "'s (seed, episodes, particles, candidates, iterations, config, methods)");
    }
  }
  std::set<std::pair<std::string, int>> seen;
  for (const Row& r : rows) {
    if (!seen.insert({r.method, r.episode}).second) {
      throw UsageError(
          fmt::format("episode {} of {} appears in more than one shard", r.episode, r.method));
    }
  }
  const std::size_t expected = meta.methods.size() * static_cast<std::size_t>(meta.episodes);
  if (rows.size() != expected) {
    throw UsageError(fmt::format("the shards hold {} of the sweep's {} episodes: one is missing",
                                 rows.size(), expected));
  }
  const std::filesystem::path out(out_dir);
  ensure_output_dir(out);
  write_grasp_outputs(out, std::move(rows), meta, "1/1", no_plot);
}

}  // namespace

void add_grasp_experiment_command(CLI::App& experiment) {
  auto o = std::make_shared<GraspOptions>();
  CLI::App* cmd = experiment.add_subcommand(
      "grasp", "Table I in simulation: blind-grasp episodes, proposed vs uninformed");
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--episodes", o->episodes, "episodes per method")->check(CLI::Range(1, 100000));
  cmd->add_option("--method", o->method, "proposed, uninformed or both")
      ->check(CLI::IsMember({"proposed", "uninformed", "both"}));
  cmd->add_option("--shard", o->shard, "K/N: run the K-th of N disjoint slices of the episodes");
  cmd->add_option("--particles", o->particles, "N_p")->check(CLI::Range(1, 100000));
  cmd->add_option("--candidates", o->candidates, "N_cand")->check(CLI::Range(1, 10000));
  cmd->add_option("--max-iterations", o->max_iterations, "localising motions per episode")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--threads", o->threads,
                  "episodes run side by side, one thread each (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  cmd->add_option("--config", o->config,
                  "YAML episode and simulated-robot parameters (as for the main job); --particles, "
                  "--candidates, "
                  "--max-iterations and --method override it");
  cmd->add_option("--seed", o->seed, "random seed");
  cmd->add_flag("--quiet", o->quiet, "no progress line");
  cmd->add_flag("--no-plot", o->no_plot, "skip the PNG");
  cmd->callback([o] { run_grasp(*o); });

  struct MergeOptions {
    std::vector<std::string> dirs;
    std::string out;
    bool no_plot = false;
  };
  auto m = std::make_shared<MergeOptions>();
  CLI::App* merge = experiment.add_subcommand(
      "merge",
      "Combines the output directories of `experiment grasp --shard K/N` runs into the table one "
      "run gives");
  merge->add_option("dirs", m->dirs, "shard output directories")->required();
  merge->add_option("--out", m->out, "output directory")->required();
  merge->add_flag("--no-plot", m->no_plot, "skip the PNG");
  merge->callback([m] { run_merge(m->dirs, m->out, m->no_plot); });
}

}  // namespace tbe::cli
