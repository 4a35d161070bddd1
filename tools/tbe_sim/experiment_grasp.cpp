// `tbe_sim experiment grasp`: the paper's Table I in simulation. Episodes against the simulated
// Panda with random true box poses; episode e draws everything from Rng(seed).split(e), so both
// methods meet the same boxes and a shard K/N (episodes e with e mod N = K - 1) gives exactly the
// rows a single run gives for those episodes.
// DIR holds sweep.json (what --resume compares), episodes/<method>-<NNNNNN>.csv (one row per
// finished episode), .lock (flock'ed while a run writes DIR), and once the shard is whole
// grasp.csv (one row per method and episode), table.md, grasp.png and summary.json, committed
// last (docs/design.md, "Sweeps that lose nothing").
#include <fcntl.h>
#include <sys/file.h>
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
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "interrupt.hpp"
#include "knob_flags.hpp"
#include "output_files.hpp"
#include "parallel_jobs.hpp"
#include "provenance.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/experiments/grasp_experiment.hpp"

namespace tbe::cli {
namespace {

struct GraspOptions {
  std::string out;
  std::string scene;
  std::string method = "both";
  std::string shard = "1/1";
  int episodes = 100;
  std::unique_ptr<KnobFlags> knobs;  // --particles, --candidates, --max-iterations, --set, --config
  int threads = 0;
  unsigned long long seed = 1;
  bool quiet = false;
  bool no_plot = false;
  bool resume = false;
  bool force = false;
};

namespace fs = std::filesystem;

// The final files of a sweep or a merge, in the order they are committed: summary.json last, for
// it names the run and the SHA-256 of grasp.csv and table.md.
const char* const kFinalFiles[] = {"grasp.csv", "table.md", "grasp.png", "summary.json"};
constexpr const char* kIdentityFile = "sweep.json";  // what --resume compares
constexpr const char* kEpisodeDir = "episodes";      // one finished row per file
constexpr const char* kLockFile = ".lock";           // flock'ed while a run writes the directory
constexpr const char* kStagingPrefix = ".commit-";   // the final files before they are committed

// Whether `name` in an output directory is one experiment grasp or merge writes (--force removes
// those and refuses a directory holding anything else).
bool ours(const std::string& name) {
  if (name == kIdentityFile || name == kEpisodeDir || name == kLockFile ||
      name.rfind(kStagingPrefix, 0) == 0) {
    return true;
  }
  for (const char* f : kFinalFiles) {
    if (name == f || name.rfind(std::string(f) + ".tmp.", 0) == 0) return true;
  }
  return name.rfind(std::string(kIdentityFile) + ".tmp.", 0) == 0;
}

// Reads a small text file whole ("" if it cannot be read).
std::string read_text(const fs::path& f) {
  std::ifstream in(f);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// An exclusive flock on DIR/.lock for the object's lifetime: a second run into DIR is refused
// (the kernel drops the lock when the process ends, however it ends).
class DirLock {
 public:
  explicit DirLock(const fs::path& dir) {
    fd_ = ::open((dir / kLockFile).c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ < 0) throw UsageError(dir.string() + ": cannot create its lock file " + kLockFile);
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw UsageError(dir.string() + ": another tbe_sim run is writing into it (" + kLockFile +
                       " is locked)");
    }
  }
  ~DirLock() { ::close(fd_); }
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

// How a run may take a non-empty output directory.
struct Takeover {
  bool resume = false;  // continue the sweep in it (its sweep.json must equal `identity`)
  bool force = false;   // replace what experiment grasp wrote in it
};

// Makes `out` this run's and locks it. A new or empty directory is taken; a non-empty one is
// refused unless `how` allows it (--resume: only a directory of this very sweep; --force: only a
// directory holding nothing but tbe's files, which are removed). Files of an earlier commit and
// of interrupted writes are removed either way, so that none stays beside this run's. For a
// sweep (`identity` non-empty) the directory gets sweep.json and episodes/. Throws UsageError
// naming the problem, before anything in the directory is changed.
std::unique_ptr<DirLock> own_output_dir(const fs::path& out, const std::string& identity,
                                        Takeover how) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(out, ec)) && !fs::is_directory(out, ec)) {
    throw UsageError(out.string() + ": not a directory");
  }
  std::string foreign;
  bool empty = true;
  if (fs::is_directory(out, ec)) {
    for (const auto& entry : fs::directory_iterator(out)) {
      stop_if_interrupted([] { return std::string("before the run changed anything"); });
      const std::string name = entry.path().filename().string();
      if (name == kLockFile) continue;
      empty = false;
      if (!ours(name) && foreign.empty()) foreign = name;
    }
  }
  const bool resuming = !empty && how.resume && !identity.empty();
  if (!empty && !how.resume && !how.force) {
    throw UsageError(out.string() + ": not empty (" +
                     (identity.empty()
                          ? std::string("--force replaces it")
                          : "--resume continues the sweep in it, --force replaces it") +
                     ")");
  }
  if (!empty && how.force && !foreign.empty()) {
    throw UsageError(out.string() + ": holds " + foreign +
                     ", which tbe_sim did not write: --force refused");
  }
  if (resuming) {
    if (read_text(out / kIdentityFile) != identity) {
      throw UsageError(out.string() +
                       ": holds another sweep or none (its sweep.json differs from this one's "
                       "seed, episodes, shard, particles, candidates, iterations, methods, "
                       "scene, config, scenario, version or commit): --resume refused");
    }
  }
  ensure_output_dir(out);
  auto lock = std::make_unique<DirLock>(out);
  for (const auto& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name == kLockFile || !ours(name)) continue;
    if (resuming && (name == kIdentityFile || name == kEpisodeDir)) continue;
    fs::remove_all(entry.path(), ec);
  }
  if (!identity.empty()) {
    // sweep.json first: a run killed before its first row leaves a directory --resume takes.
    if (!resuming) write_file_atomically(out / kIdentityFile, identity);
    ensure_output_dir(out / kEpisodeDir);
    for (const auto& entry : fs::directory_iterator(out / kEpisodeDir)) {
      if (entry.path().extension() != ".csv") fs::remove(entry.path(), ec);  // cut writes
    }
  }
  return lock;
}

// Writes the final files of `rows` into `out` and prints the table: grasp.csv, table.md and
// grasp.png are made in a staging directory, then renamed into place, summary.json (the run id,
// `extra`, and the SHA-256 of grasp.csv and table.md) last.
// A signal before the renames stops it with interruption(`stopped`), nothing committed.
void commit_outputs(const fs::path& out, std::vector<GraspEpisodeRow> rows, const GraspSweep& sweep,
                    const std::string& shard, bool no_plot, const nlohmann::json& extra,
                    const std::string& stopped) {
  sort_rows(sweep, rows);
  GraspTables t = grasp_tables(sweep, rows, shard);
  t.summary["run_id"] = new_run_id();
  for (const auto& [key, value] : extra.items()) t.summary[key] = value;
  t.summary["files"] = {{"grasp.csv", sha256_hex(t.csv)}, {"table.md", sha256_hex(t.table_md)}};
  const fs::path staging = out / (kStagingPrefix + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(staging, ec);
  ensure_output_dir(staging);
  write_file_atomically(staging / "grasp.csv", t.csv);
  write_file_atomically(staging / "table.md", t.table_md);
  write_file_atomically(staging / "summary.json", t.summary.dump(2) + "\n");
  if (!no_plot) run_plot_script("plot_grasp.py", staging);
  if (interrupted() != 0) {
    fs::remove_all(staging, ec);
    throw interruption(stopped);
  }
  for (const char* f : kFinalFiles) {
    if (!fs::exists(staging / f)) continue;
    check_output_file(out / f);
    fs::rename(staging / f, out / f, ec);
    if (ec) throw UsageError((out / f).string() + ": cannot be written (" + ec.message() + ")");
  }
  fs::remove_all(staging, ec);
  fmt::print("{}", t.table_md);
}

// The row file of one episode.
fs::path row_file(const fs::path& out, const std::string& method, int episode) {
  return out / kEpisodeDir / fmt::format("{}-{:06d}.csv", method, episode);
}

void run_grasp(const GraspOptions& o) {
  // SIGINT and SIGTERM are recorded from the start and honoured in every loop below, the
  // running episodes' included (after their current iteration).
  const InterruptScope scope;
  const auto [shard_k, shard_n] = parse_shard(o.shard);
  if (o.resume && o.force) throw UsageError("--resume and --force exclude each other");
  const auto path = o.scene.empty() ? default_scene_dir() / "panda_box.xml" : fs::path(o.scene);
  note_input(path);
  const std::string& config = o.knobs->config_file();
  if (!config.empty()) note_input(config);
  const PandaScene scene = PandaScene::load(path);
  const SimulatedEpisodeConfig base = o.knobs->config();
  check_box_size_error(base.robot.truth, scene.index.box_half_size, config);
  std::vector<std::string> methods;
  if (o.method == "both" || o.method == "proposed") methods.push_back("proposed");
  if (o.method == "both" || o.method == "uninformed") methods.push_back("uninformed");
  GraspSweep sweep;
  sweep.seed = o.seed;
  sweep.episodes = o.episodes;
  const EpisodeConfig& ec = base.episode;
  sweep.particles = static_cast<int>(ec.particles);
  sweep.candidates = static_cast<int>(ec.planner.candidates.count);
  sweep.max_iterations = static_cast<int>(ec.max_iterations);
  sweep.config = config.empty() ? "" : fs::path(config).filename().string();
  sweep.methods = methods;
  sweep.provenance = sweep_provenance(scene, path, config, ec.scenario.name);
  // --set settings are part of what the rows depend on: recorded after the file's content.
  if (const std::string sets = o.knobs->settings_yaml(); !sets.empty()) {
    sweep.provenance.config_content += "\n# --set\n" + sets;
    sweep.provenance.config_sha256 = sha256_hex(sweep.provenance.config_content);
  }
  const fs::path out(o.out);
  stop_if_interrupted([] { return std::string("before the sweep started: nothing written"); });
  // After the inputs are checked: a bad one leaves no directory.
  const auto lock = own_output_dir(out, sweep_identity_json(sweep, o.shard), {o.resume, o.force});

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
  const auto stop = [] { return interrupted() != 0; };
  run_jobs(
      jobs.size(), o.threads, progress, "episodes",
      [&](std::size_t j) {
        const auto row =
            run_grasp_episode(scene, base, sweep, jobs[j].method, jobs[j].episode, stop);
        if (!row) return;  // stopped by a signal: the episode runs again on --resume
        write_file_atomically(row_file(out, row->method, row->episode),
                              grasp_csv_line(*row) + "\n");
      },
      stop);
  if (interrupted() != 0) {
    std::size_t done = 0;
    for (const auto& entry : fs::directory_iterator(out / kEpisodeDir)) {
      done += entry.path().extension() == ".csv";
    }
    throw interruption(
        fmt::format("{} of {} episode runs (methods x episodes) done and kept in "
                    "{}; run the same command with --resume to finish",
                    done, total, out.string()));
  }
  std::vector<GraspEpisodeRow> rows;
  for (const std::string& m : methods) {
    for (int e = 0; e < o.episodes; ++e) {
      if (e % shard_n != shard_k - 1) continue;
      stop_if_interrupted([&] {
        return "while reading the rows kept in " + (out / kEpisodeDir).string() +
               "; they stay: run the same command with --resume to finish";
      });
      const fs::path f = row_file(out, m, e);
      std::string line = read_text(f);
      if (line.empty() || line.back() != '\n') throw UsageError(f.string() + ": cut or missing");
      line.pop_back();
      rows.push_back(parse_grasp_row(line, sweep, f.string()));
    }
  }
  const auto errored = static_cast<std::size_t>(std::count_if(
      rows.begin(), rows.end(), [](const GraspEpisodeRow& r) { return !r.error.empty(); }));
  commit_outputs(out, std::move(rows), sweep, o.shard, o.no_plot, nlohmann::json::object(),
                 fmt::format("every episode is done and kept in {}; run the same command with "
                             "--resume to write the tables",
                             out.string()));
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
  return read_whole_file(f);
}

void run_merge(const std::vector<std::string>& dirs, const std::string& out_dir, bool force,
               bool no_plot) {
  const InterruptScope scope;
  std::error_code ec;
  for (const std::string& d : dirs) {
    if (fs::equivalent(d, out_dir, ec)) {
      throw UsageError(out_dir + ": is one of the shards merged: --out must be another directory");
    }
  }
  GraspSweep sweep;
  std::vector<GraspEpisodeRow> rows;
  nlohmann::json merged_from = nlohmann::json::array();
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    stop_if_interrupted([] { return std::string("while reading the shards: nothing written"); });
    const fs::path dir(dirs[d]);
    const std::string summary_text = read_shard_file(dir / "summary.json");
    const std::string csv_text = read_shard_file(dir / "grasp.csv");
    const GraspSweep s = parse_grasp_summary(summary_text, (dir / "summary.json").string());
    parse_grasp_csv(csv_text, (dir / "grasp.csv").string(), s, rows);
    // summary.json is committed last and names grasp.csv's bytes: a directory whose run was
    // cut during its commit, or whose files come from two runs, is refused.
    const nlohmann::json j = nlohmann::json::parse(summary_text);
    const nlohmann::json* files = j.contains("files") ? &j["files"] : nullptr;
    if (files == nullptr || !files->contains("grasp.csv") ||
        (*files)["grasp.csv"] != sha256_hex(csv_text)) {
      throw UsageError((dir / "grasp.csv").string() +
                       ": not the file its summary.json names (a run cut while committing, or "
                       "files of two runs)");
    }
    merged_from.push_back({{"dir", fs::absolute(dir).lexically_normal().string()},
                           {"shard", j.value("shard", "")},
                           {"run_id", j.value("run_id", "")}});
    if (d == 0) {
      sweep = s;
    } else if (!same_sweep(s, sweep)) {
      throw UsageError(dirs[d] + ": its settings differ from " + dirs[0] +
                       "'s (seed, episodes, particles, candidates, iterations, config, methods)");
    } else if (const std::string what = provenance_difference(s.provenance, sweep.provenance);
               !what.empty()) {
      throw UsageError(dirs[d] + ": its provenance differs from " + dirs[0] + "'s (" + what + ")");
    }
  }
  check_whole_sweep(sweep, rows);
  sweep.provenance.command_line = command_line();
  const fs::path out(out_dir);
  stop_if_interrupted([] { return std::string("while reading the shards: nothing written"); });
  const auto lock = own_output_dir(out, "", {false, force});
  commit_outputs(
      out, std::move(rows), sweep, "1/1", no_plot, {{"merged_from", merged_from}},
      "while writing the merge into " + out.string() + ": nothing committed; run the merge again");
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
  o->knobs = std::make_unique<KnobFlags>(
      *cmd, std::vector<std::pair<std::string_view, std::string>>{
                {"particles", ""}, {"candidates", ""}, {"max_iterations", ""}});
  cmd->add_option("--threads", o->threads,
                  "episodes run side by side, one thread each (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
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
    bool force = false;
    bool no_plot = false;
  };
  auto m = std::make_shared<MergeOptions>();
  CLI::App* merge = experiment.add_subcommand(
      "merge",
      "Combines the output directories of `experiment grasp --shard K/N` runs into the table one "
      "run gives");
  merge->add_option("dirs", m->dirs, "shard output directories")->required();
  merge->add_option("--out", m->out, "output directory (new or empty)")->required();
  merge->add_flag("--force", m->force,
                  "replace an earlier merge or sweep in a non-empty --out (its files are removed)");
  merge->add_flag("--no-plot", m->no_plot, "skip the PNG");
  merge->callback([m] { run_merge(m->dirs, m->out, m->force, m->no_plot); });
}

}  // namespace tbe::cli
