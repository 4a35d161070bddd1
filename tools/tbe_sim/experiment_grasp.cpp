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
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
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
#include "sweep_dir.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/experiments/grasp_experiment.hpp"
#include "tbe_git_commit.hpp"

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
constexpr const char* kLockFile = ".lock";          // flock'ed while a run writes the directory
constexpr const char* kStagingPrefix = ".commit-";  // the final files before they are committed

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

// An entry of an output directory named as one of tbe's must be what tbe_sim makes there:
// episodes/ and the staging directories directories, the rest regular files. Anything else (a
// FIFO named grasp.csv, a directory named sweep.json) tbe_sim did not write: it is neither read
// nor removed. Throws UsageError naming it.
void check_ours_kind(const fs::path& entry) {
  const std::string name = entry.filename().string();
  const bool dir = name == kEpisodeDir || name.rfind(kStagingPrefix, 0) == 0;
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(entry, ec);
  if (dir ? fs::is_directory(st) : fs::is_regular_file(st)) return;
  throw UsageError(entry.string() + ": not a " + (dir ? "directory" : "regular file") +
                   ", so not one tbe_sim wrote: refused (neither read nor removed)");
}

// An exclusive flock on DIR/.lock for the object's lifetime: a second run into DIR is refused
// (the kernel drops the lock when the process ends, however it ends).
class DirLock {
 public:
  explicit DirLock(const fs::path& dir) {
    fd_ = ::open((dir / kLockFile).c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK,
                 0644);
    if (fd_ < 0) throw UsageError(dir.string() + ": cannot create its lock file " + kLockFile);
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw UsageError((dir / kLockFile).string() + ": not a regular file: refused");
    }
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
      if (ours(name)) check_ours_kind(entry.path());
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
  if (resuming) check_sweep_identity(out, identity);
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

void run_grasp(const GraspOptions& o) {
  // SIGINT and SIGTERM are recorded from the start and honoured in every loop below, the
  // running episodes' included (after their current iteration).
  const InterruptScope scope;
  const auto before_start = [] { return std::string("before the sweep started: nothing written"); };
  const auto shard = parse_shard(o.shard);
  if (o.resume && o.force) throw UsageError("--resume and --force exclude each other");
  const auto path = o.scene.empty() ? default_scene_dir() / "panda_box.xml" : fs::path(o.scene);
  note_input(path);
  const std::string& config = o.knobs->config_file();
  if (!config.empty()) note_input(config);
  const SimulatedEpisodeConfig base = o.knobs->config();
  const PandaScene scene = PandaScene::load(path, base.episode.object, base.episode.robot);
  check_box_size_error(base.robot.truth, scene.index.object, config);
  check_graspable(*scene.index.object.shape, scene.index.object.nominal, base.episode.grasp);
  // A prior fixed in the world that the scene cannot hold (a mode off the table or out of reach)
  // is bad input for the whole sweep, not an error of every episode.
  if (base.episode.scenario.prior == PriorPlacement::fixed) {
    const EpisodeConfig& e = base.episode;
    (void)scenario_prior(scene, e.scenario, e.prior, e.sigma_pos, e.sigma_yaw);
  }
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
  sweep.grasp_threshold = ec.grasp_threshold;
  sweep.provenance = sweep_provenance(scene, path, config, ec.scenario.name);
  // --set settings are part of what the rows depend on: recorded after the file's content.
  if (const std::string sets = o.knobs->settings_yaml(); !sets.empty()) {
    sweep.provenance.config_content += kSetsMarker + sets;
    sweep.provenance.config_sha256 = sha256_hex(sweep.provenance.config_content);
  }
  const fs::path out(o.out);
  stop_if_interrupted(before_start);
  // After the inputs are checked: a bad one leaves no directory.
  const auto lock = own_output_dir(out, sweep_identity_json(sweep, o.shard), {o.resume, o.force});

  // The episodes of this shard that have no row yet (a resumed sweep keeps its finished ones,
  // each checked against its file's name and the shard). Episodes run side by side, one thread
  // each (a planning iteration has too little work to keep several threads busy as well as
  // whole episodes do); each row reaches the disk as its episode ends.
  const KeptRows kept = read_kept_rows(out, sweep, shard);
  const auto& jobs = kept.missing;
  const std::size_t total = kept.rows.size() + jobs.size();
  std::vector<std::optional<GraspEpisodeRow>> fresh(jobs.size());
  const auto stop = [] { return interrupted() != 0; };
  const bool progress = !o.quiet && ::isatty(STDERR_FILENO) && ::isatty(STDOUT_FILENO);
  run_jobs(
      jobs.size(), o.threads, progress, "episodes",
      [&](std::size_t j) {
        const auto row = run_grasp_episode(scene, base, sweep, jobs[j].first, jobs[j].second, stop);
        if (!row) return;  // stopped by a signal: the episode runs again on --resume
        const std::string line = grasp_csv_line(*row);
        const fs::path f = row_file(out, row->method, row->episode);
        write_file_atomically(f, line + "\n");
        // As --resume reads it back (the measured times rounded as written).
        fresh[j] = parse_grasp_row(line, sweep, f.string());
      },
      stop);
  if (interrupted() != 0) {
    const auto done = kept.rows.size() +
                      static_cast<std::size_t>(std::count_if(
                          fresh.begin(), fresh.end(), [](const auto& r) { return r.has_value(); }));
    throw interruption(
        fmt::format("{} of {} episode runs (methods x episodes) done and kept in "
                    "{}; run the same command with --resume to finish",
                    done, total, out.string()));
  }
  std::vector<GraspEpisodeRow> rows = kept.rows;
  for (auto& r : fresh) rows.push_back(std::move(*r));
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

void run_merge(const std::vector<std::string>& dirs, const std::string& out_dir, bool force,
               bool no_plot) {
  const InterruptScope scope;
  std::error_code ec;
  for (const std::string& d : dirs) {
    if (fs::equivalent(d, out_dir, ec)) {
      throw UsageError(out_dir + ": is one of the shards merged: --out must be another directory");
    }
  }
  ShardsRead in = read_shards(dirs);
  in.sweep.provenance.command_line = command_line();
  const fs::path out(out_dir);
  stop_if_interrupted([] { return std::string("while reading the shards: nothing written"); });
  const auto lock = own_output_dir(out, "", {false, force});
  commit_outputs(
      out, std::move(in.rows), in.sweep, "1/1", no_plot, {{"merged_from", in.merged_from}},
      "while writing the merge into " + out.string() + ": nothing committed; run the merge again");
}

// Rewrites the tables of the whole sweep in `dir` from its rows with this build's statistics:
// grasp.csv in today's format (a row of an earlier one gets its trigger derived), table.md,
// grasp.png and summary.json, whose provenance stays the rows' (their commit and config, not
// this build's) and whose "summarised" names this build and the run id the rows came with.
void run_summarise(const std::string& dir, bool no_plot) {
  const InterruptScope scope;
  const fs::path out(dir);
  std::error_code ec;
  if (!fs::is_directory(out, ec)) throw UsageError(dir + ": not a directory");
  // A committed directory holds no lock file: the one made here goes again once the tables are
  // written (while still locked).
  const bool had_lock = fs::exists(fs::symlink_status(out / kLockFile, ec));
  const DirLock lock(out);
  struct DropLock {
    fs::path file;
    ~DropLock() {
      std::error_code e;
      if (!file.empty()) fs::remove(file, e);
    }
  } drop{had_lock ? fs::path() : out / kLockFile};
  SweepRead in = read_whole_sweep(out);
  stop_if_interrupted([] { return std::string("while reading the sweep: nothing written"); });
  nlohmann::json extra = {{"summarised",
                           {{"git_commit", TBE_GIT_COMMIT},
                            {"command_line", command_line()},
                            {"rows_run_id", in.summary.value("run_id", std::string("unknown"))}}}};
  if (in.summary.contains("merged_from")) extra["merged_from"] = in.summary["merged_from"];
  commit_outputs(out, std::move(in.rows), in.sweep, "1/1", no_plot, extra,
                 "while rewriting the tables of " + dir + ": nothing committed; run it again");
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
  o->knobs =
      std::make_unique<KnobFlags>(*cmd, std::vector<std::pair<std::string_view, std::string>>{
                                            {"particles", ""},
                                            {"candidates", ""},
                                            {"max_iterations", ""},
                                            {"planning_budget_s", "--planning-budget"}});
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

  struct SummariseOptions {
    std::string dir;
    bool no_plot = false;
  };
  auto su = std::make_shared<SummariseOptions>();
  CLI::App* summarise = experiment.add_subcommand(
      "summarise",
      "Rewrites the tables (grasp.csv, table.md, grasp.png, summary.json) of a whole `experiment "
      "grasp` sweep or merge in DIR from its rows, with this build's statistics; no episode runs "
      "and the rows' commit need not be this build's");
  summarise->add_option("dir", su->dir, "the sweep's output directory")->required();
  summarise->add_flag("--no-plot", su->no_plot, "skip the PNG");
  summarise->callback([su] { run_summarise(su->dir, su->no_plot); });
}

}  // namespace tbe::cli
