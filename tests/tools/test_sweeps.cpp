// `tbe_sim experiment grasp` as a sweep that loses nothing: rows on disk as episodes finish, a
// real interrupt (honoured within a running episode) and --resume, errored episodes as rows, an
// owned and locked output directory, provenance, strict flags, and `merge` that refuses its own
// input, a used --out, malformed rows, mixed files and shards of differing provenance.
#include <doctest/doctest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;
using tbe::test::run_process_signalled;

namespace {

std::vector<std::string> sweep(const fs::path& out, int episodes,
                               std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {
      TBE_SIM_EXE,   "experiment", "grasp",        "--episodes", std::to_string(episodes),
      "--particles", "10",         "--candidates", "3",          "--max-iterations",
      "3",           "--method",   "both",         "--threads",  "1",
      "--quiet",     "--no-plot",  "--out",        out.string()};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// grasp.csv without its measured times (wall_s and mean_planning_latency_s, columns 7 and 8).
std::string rows_without_times(const fs::path& csv) {
  std::istringstream in(read(csv));
  std::string line, out;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string field;
    for (int c = 0; std::getline(ss, field, ','); ++c) {
      if (c != 6 && c != 7) out += field + ",";
    }
    out += "\n";
  }
  return out;
}

// summary.json without what is measured or names the run (as tools/compare_sweeps.py leaves
// out): the median wall times, the run id, the files' SHA-256 (grasp.csv holds times) and the
// command line.
nlohmann::json summary_without_times(const fs::path& dir) {
  nlohmann::json j = nlohmann::json::parse(read(dir / "summary.json"));
  for (const char* m : {"proposed", "uninformed"}) {
    if (j.contains(m)) j[m].erase("median_wall_s");
  }
  j.erase("run_id");
  j.erase("files");
  j.erase("merged_from");
  j["provenance"].erase("command_line");
  return j;
}

// The SHA-256 of a file, by Debian's sha256sum.
std::string sha256_of(const fs::path& file) {
  const auto r = run_process({"/usr/bin/sha256sum", file.string()}, "", 30);
  REQUIRE(r.status == 0);
  return r.out.substr(0, 64);
}

std::size_t files_in(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), {}));
}

}  // namespace

TEST_CASE(
    "experiment grasp: SIGINT or SIGTERM keeps the finished episodes, and --resume gives "
    "the uninterrupted run's tables" *
    doctest::test_suite("slow")) {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_resume";
  fs::remove_all(dir);
  REQUIRE(run_process(sweep(dir / "whole", 4), "", 300).status == 0);
  for (const int sig : {SIGINT, SIGTERM}) {
    const fs::path cut = dir / ("cut" + std::to_string(sig));
    bool sent = false;
    const auto r = run_process_signalled(
        sweep(cut, 4), 300, [&] { return files_in(cut / "episodes") >= 2; }, sig, sent);
    REQUIRE(sent);
    INFO(r.err);
    CHECK(r.status == 128 + sig);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("--resume") != std::string::npos);
    const std::size_t kept = files_in(cut / "episodes");
    CHECK(kept >= 2);
    CHECK(kept < 8);
    CHECK(!fs::exists(cut / "grasp.csv"));  // the tables come when the sweep is whole
    std::vector<std::pair<fs::path, std::string>> before;  // the kept rows, measured times included
    for (const auto& e : fs::directory_iterator(cut / "episodes")) {
      before.emplace_back(e.path(), read(e.path()));
    }
    // Without --resume the directory is refused; with it the missing episodes run.
    CHECK(run_process(sweep(cut, 4), "", 60).status == 2);
    const auto resumed = run_process(sweep(cut, 4, {"--resume"}), "", 300);
    CHECK(resumed.status == 0);
    for (const auto& [path, text] : before) CHECK(read(path) == text);  // not run again
    CHECK(rows_without_times(cut / "grasp.csv") == rows_without_times(dir / "whole" / "grasp.csv"));
    CHECK(summary_without_times(cut) == summary_without_times(dir / "whole"));
    CHECK(read(cut / "table.md") == read(dir / "whole" / "table.md"));
  }
}

TEST_CASE(
    "experiment grasp owns its output directory: --resume only of the same sweep, --force "
    "replaces, anything else in it is refused") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_owned";
  fs::remove_all(dir);
  const fs::path out = dir / "out";
  REQUIRE(run_process(sweep(out, 1), "", 120).status == 0);
  const std::string first = read(out / "grasp.csv");
  const std::string first_rows = rows_without_times(out / "grasp.csv");
  // A second run into it: refused, the first run's files untouched.
  auto r = run_process(sweep(out, 1), "", 60);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(read(out / "grasp.csv") == first);
  // --resume of another sweep (another seed): refused.
  r = run_process(sweep(out, 1, {"--resume", "--seed", "2"}), "", 60);
  CHECK(r.status == 2);
  CHECK(r.err.find("another sweep") != std::string::npos);
  // --resume of a finished sweep runs nothing and writes the same rows.
  r = run_process(sweep(out, 1, {"--resume"}), "", 60);
  CHECK(r.status == 0);
  CHECK(rows_without_times(out / "grasp.csv") == first_rows);
  // --force replaces it: a one-method sweep leaves no row of the other method behind.
  std::vector<std::string> one = sweep(out, 1, {"--force"});
  one[12] = "proposed";  // --method
  REQUIRE(run_process(one, "", 120).status == 0);
  CHECK(read(out / "grasp.csv").find("uninformed") == std::string::npos);
  CHECK(files_in(out / "episodes") == 1);
  // A file the sweep did not write: --force refuses to remove it.
  std::ofstream(out / "notes.txt") << "mine";
  r = run_process(sweep(out, 1, {"--force"}), "", 60);
  CHECK(r.status == 2);
  CHECK(fs::exists(out / "notes.txt"));
  CHECK(run_process(sweep(out, 1, {"--force", "--resume"}), "", 60).status == 2);
}

TEST_CASE(
    "experiment grasp: a second run into a directory in use is refused, and no file of an "
    "earlier run stays beside a new run's") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_lock";
  fs::remove_all(dir);
  const fs::path out = dir / "out";
  // While a sweep runs, a second one into its directory (even --resume, even --force) is
  // refused by the lock and changes nothing.
  bool sent = false;
  std::vector<tbe::test::ProcessResult> second;
  const auto first = run_process_signalled(
      sweep(out, 6), 300,
      [&] {
        if (files_in(out / "episodes") < 1) return false;
        for (const char* how : {"--resume", "--force"}) {
          second.push_back(run_process(sweep(out, 6, {how}), "", 60));
        }
        return true;
      },
      SIGTERM, sent);
  REQUIRE(sent);
  CHECK(first.status == 128 + SIGTERM);
  REQUIRE(second.size() == 2);
  for (const auto& r : second) {
    INFO(r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("another tbe_sim run") != std::string::npos);
  }
  // The lock died with the first run: --resume finishes the sweep.
  REQUIRE(run_process(sweep(out, 6, {"--resume"}), "", 300).status == 0);
  // A picture and a cut write of an earlier commit are removed, by --resume as by --force.
  for (const char* how : {"--resume", "--force"}) {
    std::ofstream(out / "grasp.png") << "an earlier run's picture";
    std::ofstream(out / "summary.json.tmp.12345") << "{";
    REQUIRE(run_process(sweep(out, 6, {how}), "", 300).status == 0);
    CHECK_FALSE(fs::exists(out / "grasp.png"));  // --no-plot: no picture of this run
    CHECK_FALSE(fs::exists(out / "summary.json.tmp.12345"));
  }
}

TEST_CASE("experiment grasp records its provenance, and summary.json names its run's files") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_provenance";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "c.yaml") << "sigma_yaw: 0.3\n";
  const auto r =
      run_process(sweep(dir / "out", 1, {"--config", (dir / "c.yaml").string()}), "", 120);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(read(dir / "out" / "summary.json"));
  const auto& p = j["provenance"];
  CHECK(p["tbe_version"] == TBE_VERSION);
  CHECK(p["git_commit"].get<std::string>().size() >= 7);
  CHECK(p["command_line"].size() == sweep(dir / "out", 1).size() + 2);
  CHECK(p["command_line"][1] == "experiment");
  const fs::path scene = fs::path(TBE_SCENE_DIR) / "panda_box.xml";
  CHECK(p["scene"]["path"] == fs::absolute(scene).lexically_normal().string());
  CHECK(p["scene"]["sha256"] == sha256_of(scene));
  CHECK(p["scene"]["fingerprint"].get<std::string>().size() == 16);
  CHECK(p["config"]["sha256"] == sha256_of(dir / "c.yaml"));
  CHECK(p["config"]["content"] == "sigma_yaw: 0.3\n");
  CHECK(p["scenario"] == "paper");
  CHECK(j["files"]["grasp.csv"] == sha256_of(dir / "out" / "grasp.csv"));
  CHECK(j["files"]["table.md"] == sha256_of(dir / "out" / "table.md"));
  CHECK(j["run_id"].get<std::string>().size() > 10);
}

TEST_CASE(
    "experiment grasp: an episode that throws is a row naming it, the sweep goes on, exit 4") {
  // The default scene with room for 4 contacts only: the truth world's contact buffer fills
  // during the episode and the simulated robot throws (in the easy scenario, whose short
  // episodes touch the box at once).
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_errored";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string xml = read(fs::path(TBE_SCENE_DIR) / "panda_box.xml");
  const auto size = xml.find("nconmax=\"50\"");
  REQUIRE(size != std::string::npos);
  xml.replace(size, 12, "nconmax=\"4\"");
  std::ofstream(dir / "small.xml") << xml;
  fs::copy_file(fs::path(TBE_SCENE_DIR) / "panda.xml", dir / "panda.xml");  // its include
  const auto r = run_process(
      sweep(dir / "out", 2,
            {"--scene", (dir / "small.xml").string(), "--config",
             std::string(TBE_SCENE_DIR) + "/../tools/scenarios/truth_at_mode_centre.yaml"}),
      "", 120);
  INFO(r.err);
  CHECK(r.status == 4);
  CHECK(count_lines(r.err) == 1);
  const std::string csv = read(dir / "out" / "grasp.csv");
  CHECK(count_lines(csv) == 5);  // header and four rows: every episode ran
  CHECK(csv.find("episode 1 of uninformed: simulated panda: truth world contact buffer full") !=
        std::string::npos);
  const auto j = nlohmann::json::parse(read(dir / "out" / "summary.json"));
  CHECK(j["proposed"]["errored"] == 2);
  CHECK(j["proposed"]["episodes"] == 2);
  CHECK(read(dir / "out" / "table.md").find("raised an error") != std::string::npos);
}

TEST_CASE("experiment grasp: --shard and --seed are strict") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_flags";
  fs::remove_all(dir);
  for (const char* shard :
       {"1/3/2", "2/3abc", "+1/+3", "1/4294967297", "0/2", "3/2", "1/", "/2", " 1/2", "1/200000"}) {
    const auto r = run_process(sweep(dir, 1, {"--shard", shard}), "", 30);
    INFO(shard);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
  }
  for (const char* seed :
       {"-1", "99999999999999999999999", "18446744073709551616", "1e3", "0x10", ""}) {
    const auto r = run_process(sweep(dir, 1, {"--seed", seed}), "", 30);
    INFO(seed);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
  }
  CHECK(!fs::exists(dir));
  const auto ok = run_process({TBE_SIM_EXE, "plan", "--particles", "5", "--candidates", "1",
                               "--seed", "18446744073709551615", "--json"},
                              "", 60);
  CHECK(ok.status == 0);
}

TEST_CASE("experiment merge refuses its own input as --out, and parses rows strictly") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_merge";
  fs::remove_all(dir);
  REQUIRE(run_process(sweep(dir / "s1", 2, {"--shard", "1/2"}), "", 120).status == 0);
  REQUIRE(run_process(sweep(dir / "s2", 2, {"--shard", "2/2"}), "", 120).status == 0);
  const std::string s1_csv = read(dir / "s1" / "grasp.csv");
  auto merge = [&](const std::string& out) {
    return run_process({TBE_SIM_EXE, "experiment", "merge", (dir / "s1").string(),
                        (dir / "s2").string(), "--out", out, "--no-plot"},
                       "", 60);
  };
  auto r = merge((dir / "s1").string());
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(read(dir / "s1" / "grasp.csv") == s1_csv);
  REQUIRE(merge((dir / "m").string()).status == 0);
  CHECK(summary_without_times(dir / "m")["shard"] == "1/1");
  CHECK(nlohmann::json::parse(read(dir / "m" / "summary.json"))["merged_from"].size() == 2);
  // A merge into a directory that holds results: refused without --force.
  const std::string merged = read(dir / "m" / "grasp.csv");
  r = merge((dir / "m").string());
  CHECK(r.status == 2);
  CHECK(r.err.find("not empty") != std::string::npos);
  CHECK(read(dir / "m" / "grasp.csv") == merged);

  // Shards whose provenance differs: refused, naming what differs.
  {
    const std::string s2_summary = read(dir / "s2" / "summary.json");
    auto j = nlohmann::json::parse(s2_summary);
    j["provenance"]["scene"]["sha256"] = std::string(64, '0');
    std::ofstream(dir / "s2" / "summary.json") << j.dump(2);
    r = merge((dir / "prov").string());
    CHECK(r.status == 2);
    CHECK(r.err.find("provenance differs") != std::string::npos);
    CHECK(r.err.find("scene's SHA-256") != std::string::npos);
    j = nlohmann::json::parse(s2_summary);
    j["provenance"]["config"]["content"] = "gamma: 2\n";
    std::ofstream(dir / "s2" / "summary.json") << j.dump(2);
    r = merge((dir / "prov").string());
    CHECK(r.status == 2);
    CHECK(r.err.find("config's") != std::string::npos);
    std::ofstream(dir / "s2" / "summary.json") << s2_summary;
    CHECK_FALSE(fs::exists(dir / "prov" / "grasp.csv"));
  }
  // A grasp.csv that is not the one its summary.json names (valid rows of another run):
  // refused.
  {
    std::string other = s1_csv;
    const auto at = other.find(",1,", other.find('\n'));  // a success flipped, still a valid row
    const auto at0 = other.find(",0,", other.find('\n'));
    REQUIRE((at != std::string::npos || at0 != std::string::npos));
    if (at != std::string::npos) {
      other.replace(at, 3, ",0,");
    } else {
      other.replace(at0, 3, ",1,");
    }
    std::ofstream(dir / "s1" / "grasp.csv") << other;
    r = merge((dir / "mixed").string());
    CHECK(r.status == 2);
    CHECK(r.err.find("not the file its summary.json names") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "mixed" / "grasp.csv"));
  }

  // Each corruption of one row of s1 is refused, naming the file and line.
  const std::string header = s1_csv.substr(0, s1_csv.find('\n') + 1);
  std::string row = s1_csv.substr(header.size());
  row = row.substr(0, row.find('\n'));
  std::vector<std::string> fields;
  {
    std::stringstream ss(row + ",");
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
  }
  REQUIRE(fields.size() == 10);
  const auto with = [&](std::size_t i, const std::string& v) {
    auto g = fields;
    g[i] = v;
    std::string line;
    for (std::size_t k = 0; k < g.size(); ++k) line += (k ? "," : "") + g[k];
    return line + "\n";
  };
  const std::vector<std::string> bad = {
      header + row.substr(0, row.size() / 2),  // cut inside a field, no final newline
      header + row + ",extra\n",               // an extra column
      header + with(3, "-1"),                  // negative iterations
      header + with(3, "4"),                   // more iterations than max_iterations
      header + with(4, "nan"),                 // non-finite
      header + with(3, "1e308"),               // iterations not a count
      header + with(6, "inf"),                 // infinite time
      header + with(1, "7"),                   // episode out of range
      header + with(2, "2"),                   // success not 0 or 1
      header + with(8, "Finished"),            // grasp_end not as written
  };
  for (std::size_t b = 0; b < bad.size(); ++b) {
    std::ofstream(dir / "s1" / "grasp.csv") << bad[b];
    r = merge((dir / ("bad" + std::to_string(b))).string());
    INFO(b, ": ", bad[b]);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("grasp.csv") != std::string::npos);
    // The strict row check refuses it, not the SHA-256 check that follows it.
    CHECK(r.err.find("summary.json names") == std::string::npos);
    CHECK(!fs::exists(dir / ("bad" + std::to_string(b)) / "grasp.csv"));
  }
}

TEST_CASE(
    "experiment grasp: SIGTERM or SIGINT stops a running episode after its current iteration, "
    "not at its end" *
    doctest::test_suite("slow")) {
  // One episode of up to 1000 iterations that does not localise (readings nearly
  // uninformative, no contact ever read, no resampling): over a minute if it ran to the end,
  // about 0.1 s an iteration.
  const fs::path dir = fs::temp_directory_path() / "tbe_test_sweep_long_episode";
  fs::remove_all(dir);
  for (const int sig : {SIGTERM, SIGINT}) {
    const fs::path out = dir / std::to_string(sig);
    std::vector<std::string> a =
        sweep(out, 1,
              {"--set", "grasp_threshold=1", "--set", "alpha_fp=0.499", "--set",
               "contact_threshold=100", "--set", "resample=false"});
    a[12] = "uninformed";  // --method
    a[10] = "1000";        // --max-iterations
    a[6] = "20";           // --particles
    // Signalled half a second into the episode (sweep.json is written just before it starts).
    std::chrono::steady_clock::time_point started{}, signalled{};
    bool sent = false;
    const auto r = run_process_signalled(
        a, 200,
        [&] {
          if (!fs::exists(out / "sweep.json")) return false;
          const auto now = std::chrono::steady_clock::now();
          if (started == std::chrono::steady_clock::time_point{}) started = now;
          if (now - started < std::chrono::milliseconds(500)) return false;
          signalled = now;
          return true;
        },
        sig, sent);
    const double after_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
    REQUIRE(sent);
    INFO(r.err);
    CHECK(r.status == 128 + sig);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("0 of 1 episode runs") != std::string::npos);
    CHECK(r.err.find("--resume") != std::string::npos);
    CHECK(after_s < 15);  // an iteration and the exit; the whole episode takes over a minute
    CHECK(files_in(out / "episodes") == 0);  // the abandoned episode left no row
  }
}
