// `tbe_sim experiment filter-ablation` as a user meets it: a tiny run writes the CSV, the summary
// with the keys of issue 4, the markdown table and the example runs; the same seed gives the same
// files at another thread count; bad input exits 2 with one line on stderr.
#include <doctest/doctest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"

using nlohmann::json;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh directory under the system's temporary directory, removed at the end of the scope.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

tbe::test::ProcessResult ablation(const std::vector<std::string>& args) {
  std::vector<std::string> argv{TBE_SIM_EXE, "experiment", "filter-ablation"};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_process(argv, "", 60.0);
}

}  // namespace

TEST_CASE("filter-ablation: a tiny run writes every output" * doctest::test_suite("slow")) {
  TempDir dir("tbe_filter_ablation_cli");
  const auto r = ablation(
      {"--runs", "12", "--out", dir.path.string(), "--seed", "3", "--quiet", "--threads", "2"});
  INFO("stderr: ", r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.empty());  // --quiet
  CHECK(r.err.empty());  // not a terminal: no progress line

  for (const char* f :
       {"filter_ablation.csv", "summary.json", "table.md", "example_runs.json", "timing.json"}) {
    CAPTURE(f);
    CHECK(fs::is_regular_file(dir.path / f));
  }
  const std::string csv = read(dir.path / "filter_ablation.csv");
  CHECK(count_lines(csv) == 1 + 12 * 3);
  CHECK(csv.rfind("run,variant,valid,mse_cm2,active_share", 0) == 0);

  const json s = json::parse(read(dir.path / "summary.json"));
  for (const char* v : {"binary", "smooth", "smooth_resampled"}) {
    CAPTURE(v);
    REQUIRE(s.contains(v));
    CHECK(s[v].size() == 4);
    for (const char* k : {"mse_mean", "mse_std", "ap_mean", "ap_std"}) {
      CAPTURE(k);
      REQUIRE(s[v].contains(k));
      CHECK(s[v][k].is_number());
    }
    CHECK(s[v]["ap_mean"].get<double>() >= 0.0);
    CHECK(s[v]["ap_mean"].get<double>() <= 1.0);
  }
  CHECK(s["runs"] == 12);
  CHECK(s["particles"] == 15);
  CHECK(s["seed"] == 3);
  CHECK(s["definitions"].contains("active"));
  CHECK(s["definitions"].contains("mse"));
  CHECK(s["definitions"]["active_threshold"].get<double>() == doctest::Approx(0.1 / 15));
  CHECK(s["paper"]["binary"]["ap_mean"] == 0.19);

  const std::string table = read(dir.path / "table.md");
  CHECK(table.find("| Share of AP, paper | 0.19 ± 0.20 | 0.36 ± 0.28 | 1.00 ± 0.00 |") !=
        std::string::npos);
  CHECK(table.find("Smooth & Resampled") != std::string::npos);

  // The same seed at one thread: the same table, row for row.
  TempDir again("tbe_filter_ablation_cli_1t");
  const auto r1 = ablation({"--runs", "12", "--out", again.path.string(), "--seed", "3", "--quiet",
                            "--threads", "1", "--no-plot"});
  REQUIRE(r1.status == 0);
  CHECK(read(again.path / "filter_ablation.csv") == csv);
  CHECK(read(again.path / "summary.json") == read(dir.path / "summary.json"));
  CHECK(read(again.path / "table.md") == table);
}

TEST_CASE("filter-ablation: bad input exits 2 with one line on stderr") {
  TempDir dir("tbe_filter_ablation_bad");
  fs::create_directories(dir.path);
  const std::string file = (dir.path / "a_file").string();
  std::ofstream(file) << "x";
  struct Case {
    std::vector<std::string> args;
    std::string mentions;
  };
  const std::string out = (dir.path / "out").string();
  const Case cases[] = {
      {{"--runs", "0", "--out", out}, "--runs"},
      {{"--runs", "abc", "--out", out}, "--runs"},
      {{"--particles", "0", "--out", out}, "--particles"},
      {{"--threads", "-2", "--out", out}, "--threads"},
      {{"--rollout", "fast", "--out", out}, "--rollout"},
      {{"--runs", "2"}, "--out"},
      {{"--runs", "2", "--out", file + "/sub"}, file},
      {{"--runs", "2", "--out", out, "--scene", "/nonexistent/planar.xml"},
       "/nonexistent/planar.xml"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args[0]);
    CAPTURE(c.args[1]);
    const auto r = ablation(c.args);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
  }
}
