// `tbe_sim experiment filter-ablation` as a user meets it: a tiny run writes the CSV, the summary
// with the keys of issue 4 and of the physics sensor (mse_m2, mse_prior_m2, mse_over_prior,
// ap_floor, ap_uniform, ess_over_n, truth_displacement), consistent with one another, the
// markdown table and the example runs; the same seed gives the same files at another thread
// count; the sensor flags reach the experiment; bad input exits 2 with one line on stderr.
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
  CHECK(csv.rfind("run,variant,valid,mse_m2,mse_prior_m2,ap,ap_floor,ap_uniform,ess_over_n", 0) ==
        0);

  const json s = json::parse(read(dir.path / "summary.json"));
  for (const char* v : {"binary", "smooth", "smooth_resampled"}) {
    CAPTURE(v);
    REQUIRE(s.contains(v));
    const json& x = s[v];
    CHECK(x.size() == 8);
    CHECK(x["runs"] == s["valid_runs"]);
    for (const char* k : {"mse_m2", "ap", "ap_floor", "ap_uniform", "ess_over_n"}) {
      CAPTURE(k);
      REQUIRE(x.contains(k));
      REQUIRE(x[k]["mean"].is_number());
      REQUIRE(x[k]["std"].is_number());
      CHECK(x[k]["std"].get<double>() >= 0.0);
    }
    REQUIRE(x["mse_prior_m2"].is_number());
    REQUIRE(x["mse_over_prior"].is_number());
    const double mse = x["mse_m2"]["mean"].get<double>();
    const double prior = x["mse_prior_m2"].get<double>();
    CHECK(mse > 0.0);
    CHECK(prior > 0.0);
    CHECK(x["mse_over_prior"].get<double>() == doctest::Approx(mse / prior));
    CHECK(prior == doctest::Approx(s["binary"]["mse_prior_m2"].get<double>()));  // same runs
    const double floor = x["ap_floor"]["mean"].get<double>();
    const double uniform = x["ap_uniform"]["mean"].get<double>();
    const double ess = x["ess_over_n"]["mean"].get<double>();
    CHECK(floor <= 1.0);
    CHECK(uniform > 0.0);
    CHECK(uniform <= floor);
    CHECK(ess > 0.0);
    CHECK(ess <= 1.0);
    CHECK(s["contact_runs_only"][v]["runs"] == s["contact_runs"]);
  }
  for (const char* k : {"xy_m", "yaw_rad"}) {
    CAPTURE(k);
    const json& d = s["truth_displacement"][k];
    for (const char* q : {"mean", "median", "p95"}) REQUIRE(d[q].is_number());
    CHECK(d["median"].get<double>() >= 0.0);
    CHECK(d["median"].get<double>() <= d["p95"].get<double>());
  }
  CHECK(s["truth_displacement"]["xy_m"]["p95"].get<double>() < 0.05);  // the sweep is 0.2 m
  CHECK(s["stopped_runs"].get<int>() >= 1);
  CHECK(s["config"]["force_threshold_n"] == 0.5);
  CHECK(s["config"]["force_noise_n"] == 0.15);
  CHECK(s["config"]["force_lag_s"] == 0.02);
  CHECK(s["config"]["guarded_stop"] == true);
  CHECK(s["runs"] == 12);
  CHECK(s["particles"] == 15);
  CHECK(s["seed"] == 3);
  CHECK(s["definitions"].contains("active"));
  CHECK(s["definitions"].contains("mse"));
  CHECK(s["definitions"]["active_threshold"].get<double>() == doctest::Approx(0.1 / 15));
  CHECK(s["paper"]["binary"]["ap"]["mean"] == 0.19);
  CHECK(s["paper"]["smooth_resampled"]["mse"]["std"] == 0.61);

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

TEST_CASE("filter-ablation: the sensor flags reach the experiment" * doctest::test_suite("slow")) {
  TempDir dir("tbe_filter_ablation_flags");
  const auto r = ablation({"--runs", "4", "--out", dir.path.string(), "--quiet", "--no-plot",
                           "--force-threshold", "0.8", "--force-noise", "0", "--force-lag", "0",
                           "--no-guarded-stop"});
  INFO("stderr: ", r.err);
  REQUIRE(r.status == 0);
  const json s = json::parse(read(dir.path / "summary.json"));
  CHECK(s["config"]["force_threshold_n"] == 0.8);
  CHECK(s["config"]["force_noise_n"] == 0.0);
  CHECK(s["config"]["force_lag_s"] == 0.0);
  CHECK(s["config"]["guarded_stop"] == false);
  CHECK(s["stopped_runs"] == 0);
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
      {{"--force-threshold", "0", "--out", out}, "force_threshold"},
      {{"--force-threshold", "nan", "--out", out}, "force_threshold"},
      {{"--force-noise", "-0.1", "--out", out}, "force_noise"},
      {{"--force-noise", "abc", "--out", out}, "--force-noise"},
      {{"--force-lag", "-1", "--out", out}, "force_lag"},
      {{"--force-lag", "inf", "--out", out}, "force_lag"},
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
