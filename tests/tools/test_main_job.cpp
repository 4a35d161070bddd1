// The main job, `tbe_sim` without a subcommand: the summary's keys, the per-iteration log, the
// same log at any thread count, and bad input.
#include <doctest/doctest.h>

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

namespace {

std::vector<std::string> small_episode(const std::string& threads) {
  return {TBE_SIM_EXE, "--particles",      "20", "--candidates", "5",    "--seed",
          "3",         "--max-iterations", "3",  "--threads",    threads};
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_CASE("main job: --json summary and --log, the same log with 1, 2 and 4 threads" *
          doctest::test_suite("slow")) {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_main_job";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string first_log;
  for (const std::string threads : {"1", "2", "4"}) {
    const fs::path log = dir / ("log_" + threads + ".jsonl");
    auto a = small_episode(threads);
    a.insert(a.end(), {"--json", "--log", log.string()});
    const auto r = run_process(a, "", 300);
    REQUIRE(r.status <= 1);  // 0 lifted, 1 the grasp failed
    const auto j = nlohmann::json::parse(r.out);
    for (const char* k :
         {"success", "iterations", "grasp_probability", "planning_latency_s", "wall_s", "method",
          "rollout", "seed", "particles", "candidates", "threads"}) {
      CHECK(j.contains(k));
    }
    CHECK(j["success"] == (r.status == 0));
    CHECK(j["particles"] == 20);
    CHECK(j["candidates"] == 5);
    CHECK(j["threads"] == std::stoi(threads));
    const auto iterations = j["iterations"].get<std::size_t>();
    CHECK(iterations >= 1);
    CHECK(iterations <= 3);
    CHECK(j["planning_latency_s"].size() == iterations);
    // One JSON object per iteration with the belief, the candidates and the measurements, then
    // the grasp line.
    const std::string text = slurp(log);
    CHECK(count_lines(text) == static_cast<int>(iterations) + 1);
    std::istringstream lines(text);
    std::string line;
    std::size_t it = 0;
    while (std::getline(lines, line)) {
      const auto rec = nlohmann::json::parse(line);
      if (it == iterations) {
        CHECK_FALSE(rec.contains("iteration"));
        CHECK(rec["grasp"]["lifted"] == j["success"]);
        CHECK(rec["grasp"]["replay"]["rows"].size() > 10);
        CHECK(rec["scene"]["fingerprint"].is_string());
        break;
      }
      CHECK(rec["iteration"] == ++it);
      CHECK(rec["belief"].size() == 20);
      CHECK(rec["candidates"].size() <= 5);
      CHECK(rec["z"].is_array());
      CHECK(rec["chosen_trajectory"]["q"].size() % 7 == 0);
      // What a replay needs (tbe_sim render): the scene, the truth world's motion at 50 Hz.
      CHECK(rec["scene"]["fingerprint"].is_string());
      CHECK(rec["replay"]["rows"].size() > 10);
      CHECK(rec["replay"]["rows"][0].size() == 17);
      CHECK(rec.contains("initial_belief") == (it == 1));
      CHECK_FALSE(rec.contains("grasp"));
    }
    if (threads == "1") {
      // The pictures of the episode, where Debian's matplotlib is installed.
      const auto has_mpl = run_process({"/usr/bin/python3", "-c", "import matplotlib"}, "", 30);
      if (has_mpl.status == 0) {
        const fs::path pics = dir / "pictures";
        const auto p = run_process(
            {"/usr/bin/python3", std::string(TBE_SCENE_DIR) + "/../tools/plot_episode.py",
             log.string(), pics.string()},
            "", 120);
        CHECK_MESSAGE(p.status == 0, p.err);
        CHECK(fs::exists(pics / "summary.png"));
        CHECK(fs::exists(pics / "iteration_01.png"));
        CHECK(fs::exists(pics / ("iteration_0" + std::to_string(iterations) + ".png")));
        // A log that is not one gives one line and status 2.
        const auto bad = run_process(
            {"/usr/bin/python3", std::string(TBE_SCENE_DIR) + "/../tools/plot_episode.py",
             (dir / "missing.jsonl").string(), pics.string()},
            "", 60);
        CHECK(bad.status == 2);
        CHECK(count_lines(bad.err) == 1);
      } else {
        MESSAGE("no matplotlib for /usr/bin/python3: tools/plot_episode.py not run");
      }
    }
    if (first_log.empty()) {
      first_log = text;
    } else {
      CHECK_MESSAGE(text == first_log, "the log with ", threads, " threads differs from 1 thread");
    }
  }
}

TEST_CASE("main job: bad config, count and log path are one-line errors, no partial file") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_main_job_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "nan.yaml") << "sigma_pos: .nan\n";
  std::ofstream(dir / "tiny.yaml") << "truth_box_size_error: [-0.06, 0, 0]\n";
  const std::vector<std::vector<std::string>> cases = {
      {TBE_SIM_EXE, "--config", (dir / "nan.yaml").string()},
      {TBE_SIM_EXE, "--config", (dir / "tiny.yaml").string()},
      {TBE_SIM_EXE, "--config", (dir / "missing.yaml").string()},
      {TBE_SIM_EXE, "--particles", "0"},
      {TBE_SIM_EXE, "--candidates", "-1"},
      {TBE_SIM_EXE, "--particles", "1000000000"},
      {TBE_SIM_EXE, "--log", (dir / "no" / "such" / "dir.jsonl").string()},
      {TBE_SIM_EXE, "--log", dir.string()},
  };
  for (const auto& a : cases) {
    const auto r = run_process(a, "", 30);
    CHECK_MESSAGE(r.status == 2, a[1], " ", a[2]);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.out.empty());  // the check comes before the run's first line
  }
  CHECK(!fs::exists(dir / "no"));
}
