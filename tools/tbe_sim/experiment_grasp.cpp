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
#include "tbe/engine/task/config.hpp"
#include "tbe/experiments/grasp_experiment.hpp"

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

// DIR/grasp.csv, DIR/summary.json and DIR/table.md from `rows`; prints the table.
void write_grasp_outputs(const std::filesystem::path& out, std::vector<GraspEpisodeRow> rows,
                         const GraspSweep& sweep, const std::string& shard, bool no_plot) {
  sort_rows(sweep, rows);
  const GraspTables t = grasp_tables(sweep, rows, shard);
  write_file_atomically(out / "grasp.csv", t.csv);
  write_file_atomically(out / "summary.json", t.summary_json);
  write_file_atomically(out / "table.md", t.table_md);
  if (!no_plot) run_plot_script("plot_grasp.py", out);
  fmt::print("{}", t.table_md);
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
  GraspSweep sweep;
  sweep.seed = o.seed;
  sweep.episodes = o.episodes;
  sweep.particles = o.particles;
  sweep.candidates = o.candidates;
  sweep.max_iterations = o.max_iterations;
  sweep.config = o.config.empty() ? "" : std::filesystem::path(o.config).filename().string();
  sweep.methods = methods;
  std::vector<GraspEpisodeRow> rows(jobs.size());
  run_jobs(jobs.size(), o.threads, progress, "episodes", [&](std::size_t j) {
    rows[j] = run_grasp_episode(scene, base, sweep, jobs[j].method, jobs[j].episode);
  });
  write_grasp_outputs(out, std::move(rows), sweep, o.shard, o.no_plot);
}

// Reads a file of a shard's outputs whole.
std::string read_shard_file(const std::filesystem::path& f) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(f, ec)) throw UsageError(f.string() + ": no such file");
  std::ifstream in(f);
  if (!in) throw UsageError(f.string() + ": cannot be read");
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void run_merge(const std::vector<std::string>& dirs, const std::string& out_dir, bool no_plot) {
  GraspSweep sweep;
  std::vector<GraspEpisodeRow> rows;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    const std::filesystem::path dir(dirs[d]);
    const GraspSweep s =
        parse_grasp_summary(read_shard_file(dir / "summary.json"), (dir / "summary.json").string());
    parse_grasp_csv(read_shard_file(dir / "grasp.csv"), (dir / "grasp.csv").string(), s, rows);
    if (d == 0) {
      sweep = s;
    } else if (!same_sweep(s, sweep)) {
      throw UsageError(dirs[d] + ": its settings differ from " + dirs[0] +
                       "'s (seed, episodes, particles, candidates, iterations, config, methods)");
    }
  }
  check_whole_sweep(sweep, rows);
  const std::filesystem::path out(out_dir);
  ensure_output_dir(out);
  write_grasp_outputs(out, std::move(rows), sweep, "1/1", no_plot);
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
