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

#include <csignal>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "interrupt.hpp"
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
  bool resume = false;
  bool force = false;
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

namespace fs = std::filesystem;

// The files a sweep writes in its output directory: --force removes these and nothing else.
const char* const kSweepFiles[] = {"sweep.json", "grasp.csv", "summary.json", "table.md",
                                   "grasp.png"};
constexpr const char* kEpisodeDir = "episodes";  // one finished row per file

// Reads a small text file whole ("" if it cannot be read).
std::string read_text(const fs::path& f) {
  std::ifstream in(f);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The row file of one episode.
fs::path row_file(const fs::path& out, const std::string& method, int episode) {
  return out / kEpisodeDir / fmt::format("{}-{:06d}.csv", method, episode);
}

// Makes `out` this sweep's directory: a new or empty one gets sweep.json; a non-empty one is
// refused unless --resume (its sweep.json must be this sweep's) or --force (the earlier sweep's
// files are removed; anything else in it is refused). Throws UsageError naming the problem.
void own_output_dir(const fs::path& out, const std::string& identity, bool resume, bool force) {
  std::error_code ec;
  const bool exists = fs::exists(out, ec);
  if (exists && !fs::is_directory(out, ec)) {
    throw UsageError(out.string() + ": not a directory");
  }
  const bool empty = !exists || fs::is_empty(out, ec);
  if (!empty && resume) {
    if (read_text(out / "sweep.json") != identity) {
      throw UsageError(out.string() +
                       ": holds another sweep or none (its sweep.json differs from this one's "
                       "seed, episodes, shard, particles, candidates, iterations, methods, "
                       "scene, config or version): --resume refused");
    }
  } else if (!empty && force) {
    for (const auto& entry : fs::directory_iterator(out)) {
      const std::string name = entry.path().filename().string();
      const bool ours =
          name == kEpisodeDir ||
          std::find_if(std::begin(kSweepFiles), std::end(kSweepFiles),
                       [&](const char* f) { return name == f; }) != std::end(kSweepFiles);
      if (!ours) {
        throw UsageError(out.string() + ": holds " + name +
                         ", which experiment grasp did not write: --force refused");
      }
    }
    for (const char* f : kSweepFiles) fs::remove(out / f, ec);
    fs::remove_all(out / kEpisodeDir, ec);
  } else if (!empty) {
    throw UsageError(out.string() +
                     ": not empty (--resume continues the sweep in it, --force replaces it)");
  }
  ensure_output_dir(out / kEpisodeDir);
  if (!(resume && !empty)) write_file_atomically(out / "sweep.json", identity);
}

void run_grasp(const GraspOptions& o) {
  const auto [shard_k, shard_n] = parse_shard(o.shard);
  if (o.resume && o.force) throw UsageError("--resume and --force exclude each other");
  const auto path = o.scene.empty() ? default_scene_dir() / "panda_box.xml" : fs::path(o.scene);
  const PandaScene scene = PandaScene::load(path);
  const SimulatedEpisodeConfig base =
      o.config.empty() ? SimulatedEpisodeConfig{} : load_simulated_config(o.config);
  check_box_size_error(base.robot.truth, scene.index.box_half_size, o.config);
  std::vector<std::string> methods;
  if (o.method == "both" || o.method == "proposed") methods.push_back("proposed");
  if (o.method == "both" || o.method == "uninformed") methods.push_back("uninformed");
  GraspSweep sweep;
  sweep.seed = o.seed;
  sweep.episodes = o.episodes;
  sweep.particles = o.particles;
  sweep.candidates = o.candidates;
  sweep.max_iterations = o.max_iterations;
  sweep.config = o.config.empty() ? "" : fs::path(o.config).filename().string();
  sweep.methods = methods;
  const fs::path out(o.out);
  // After the inputs are checked: a bad one leaves no directory.
  own_output_dir(out,
                 sweep_identity_json(sweep, o.shard, fs::absolute(path).lexically_normal().string(),
                                     o.config.empty() ? "" : read_text(o.config)),
                 o.resume, o.force);

  // The episodes of this shard that have no row yet (a resumed sweep keeps its finished ones).
  // Episodes run side by side, one thread each (a planning iteration has too little work to keep
  // several threads busy as well as whole episodes do); each row reaches the disk as its
  // episode ends.
  struct Job {
    std::string method;
    int episode;
  };
  std::vector<Job> jobs;
  std::size_t total = 0;
  for (const std::string& m : methods) {
    for (int e = 0; e < o.episodes; ++e) {
      if (e % shard_n != shard_k - 1) continue;
      ++total;
      if (!fs::exists(row_file(out, m, e))) jobs.push_back({m, e});
    }
  }
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  {
    const InterruptScope scope;
    run_jobs(
        jobs.size(), o.threads, progress, "episodes",
        [&](std::size_t j) {
          const GraspEpisodeRow row =
              run_grasp_episode(scene, base, sweep, jobs[j].method, jobs[j].episode);
          write_file_atomically(row_file(out, row.method, row.episode), grasp_csv_line(row) + "\n");
        },
        [] { return interrupted() != 0; });
    if (const int sig = interrupted()) {
      std::size_t done = 0;
      for (const auto& entry : fs::directory_iterator(out / kEpisodeDir)) {
        done += entry.path().extension() == ".csv";
      }
      throw CommandExit{
          128 + sig, fmt::format("interrupted by {}: {} of {} episodes done and kept in {}; "
                                 "run the same command with --resume to finish",
                                 sig == SIGINT ? "SIGINT" : "SIGTERM", done, total, out.string())};
    }
  }
  std::vector<GraspEpisodeRow> rows;
  for (const std::string& m : methods) {
    for (int e = 0; e < o.episodes; ++e) {
      if (e % shard_n != shard_k - 1) continue;
      const fs::path f = row_file(out, m, e);
      std::string line = read_text(f);
      if (line.empty() || line.back() != '\n') throw UsageError(f.string() + ": cut or missing");
      line.pop_back();
      rows.push_back(parse_grasp_row(line, sweep, f.string()));
    }
  }
  const auto errored = static_cast<std::size_t>(std::count_if(
      rows.begin(), rows.end(), [](const GraspEpisodeRow& r) { return !r.error.empty(); }));
  write_grasp_outputs(out, std::move(rows), sweep, o.shard, o.no_plot);
  if (errored > 0) {
    throw CommandExit{kExitErrored, fmt::format("{} of {} episodes raised an error (grasp.csv, "
                                                "column error)",
                                                errored, total)};
  }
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
  std::error_code ec;
  for (const std::string& d : dirs) {
    if (fs::equivalent(d, out_dir, ec)) {
      throw UsageError(out_dir + ": is one of the shards merged: --out must be another directory");
    }
  }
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
  cmd->add_option("--shard", o->shard,
                  "K/N: run the K-th of N disjoint slices of the episodes (N <= 100000)");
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
  cmd->add_option("--seed", o->seed, "random seed")->check(seed_check());
  cmd->add_flag("--resume", o->resume,
                "continue the interrupted sweep in --out: run only its missing episodes");
  cmd->add_flag("--force", o->force,
                "replace the sweep in a non-empty --out (its earlier files are removed)");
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
