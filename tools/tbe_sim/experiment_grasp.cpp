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
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "output_files.hpp"
#include "tbe/engine/simulated_episode.hpp"

namespace tbe::cli {
namespace {

struct GraspOptions {
  std::string out;
  std::string scene;
  std::string method = "both";
  std::string shard = "1/1";
  int episodes = 100;
  int particles = 100;
  int candidates = 20;
  int max_iterations = 15;
  int threads = 0;
  unsigned long long seed = 1;
  bool quiet = false;
};

struct Row {
  std::string method;
  int episode = 0;
  bool success = false;
  std::size_t iterations = 0;
  double grasp_probability = 0, error_mm = 0, wall_s = 0, mean_latency_s = 0;
};

// Wilson score interval for k successes in n trials at 95 %.
std::array<double, 2> wilson95(int k, int n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

void run_grasp(const GraspOptions& o) {
  int shard_k = 0, shard_n = 0;
  if (std::sscanf(o.shard.c_str(), "%d/%d", &shard_k, &shard_n) != 2 || shard_n < 1 ||
      shard_k < 1 || shard_k > shard_n) {
    throw UsageError("--shard must be K/N with 1 <= K <= N");
  }
  const std::filesystem::path out(o.out);
  ensure_output_dir(out);
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  const PandaScene scene = PandaScene::load(path);
  std::vector<std::string> methods;
  if (o.method == "both" || o.method == "proposed") methods.push_back("proposed");
  if (o.method == "both" || o.method == "uninformed") methods.push_back("uninformed");

  std::vector<int> episodes;
  for (int e = 0; e < o.episodes; ++e) {
    if (e % shard_n == shard_k - 1) episodes.push_back(e);
  }
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  const std::size_t total = episodes.size() * methods.size();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  for (const std::string& m : methods) {
    SimulatedEpisodeConfig cfg;
    cfg.episode.particles = static_cast<std::size_t>(o.particles);
    cfg.episode.planner.candidates.count = static_cast<std::size_t>(o.candidates);
    cfg.episode.max_iterations = static_cast<std::size_t>(o.max_iterations);
    cfg.episode.planner.method =
        m == "proposed" ? SelectionMethod::proposed : SelectionMethod::uninformed;
    for (int e : episodes) {
      const Rng rng = Rng(o.seed).split(static_cast<std::uint64_t>(e));
      const auto e0 = std::chrono::steady_clock::now();
      const EpisodeResult r = run_simulated_episode(scene, cfg, rng, o.threads);
      Row row;
      row.method = m;
      row.episode = e;
      row.success = r.success;
      row.iterations = r.iterations;
      row.grasp_probability = r.grasp_probability;
      row.error_mm = 1000 * std::hypot(r.estimate.pos[0] - r.true_pose.pos[0],
                                       r.estimate.pos[1] - r.true_pose.pos[1]);
      row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
      double lat = 0;
      for (double l : r.planning_latency_s) lat += l;
      row.mean_latency_s = r.planning_latency_s.empty() ? 0 : lat / r.planning_latency_s.size();
      rows.push_back(row);
      if (progress) {
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double left = el / rows.size() * (total - rows.size());
        std::fprintf(stderr, "\r%zu/%zu episodes, %.2f /min, %.0f s left   ", rows.size(), total,
                     60.0 * rows.size() / el, left);
      }
    }
  }
  if (progress) std::fprintf(stderr, "\n");

  std::string csv =
      "method,episode,success,iterations,grasp_probability,estimate_error_mm,wall_s,"
      "mean_planning_latency_s\n";
  for (const Row& r : rows) {
    csv += fmt::format("{},{},{},{},{:.6f},{:.3f},{:.3f},{:.4f}\n", r.method, r.episode,
                       r.success ? 1 : 0, r.iterations, r.grasp_probability, r.error_mm, r.wall_s,
                       r.mean_latency_s);
  }
  nlohmann::json summary = {{"seed", o.seed},
                            {"shard", o.shard},
                            {"particles", o.particles},
                            {"candidates", o.candidates},
                            {"max_iterations", o.max_iterations}};
  std::string md =
      "| method | episodes | success rate | 95 % CI | iterations (mean +- std) |\n"
      "|---|---|---|---|---|\n";
  for (const std::string& m : methods) {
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
  fmt::print("{}", md);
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
  cmd->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  cmd->add_option("--seed", o->seed, "random seed");
  cmd->add_flag("--quiet", o->quiet, "no progress line");
  cmd->callback([o] { run_grasp(*o); });
}

}  // namespace tbe::cli
