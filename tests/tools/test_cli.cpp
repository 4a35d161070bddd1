// tbe_sim as a newcomer meets it: --help, --version, bad flags and bad scenes.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"

using tbe::test::count_lines;
using tbe::test::run_process;

TEST_CASE("--help and --version") {
  auto r = run_process({TBE_SIM_EXE, "--help"});
  CHECK(r.status == 0);
  CHECK(r.out.find("--particles") != std::string::npos);
  r = run_process({TBE_SIM_EXE, "--version"});
  CHECK(r.status == 0);
  CHECK(r.out.find("tbe_sim ") == 0);
}

TEST_CASE("bad flags and scenes: exit 2 and one line on stderr naming the problem") {
  struct Case {
    std::vector<std::string> args;
    std::string mentions;
  };
  const Case cases[] = {
      {{"--scene", "/nonexistent/scene.xml"}, "/nonexistent/scene.xml"},
      {{"--scene", "/tmp"}, "directory"},
      {{"--particles", "0"}, "--particles"},
      {{"--particles", "-1"}, "--particles"},
      {{"--particles", "1000000000"}, "--particles"},
      {{"--candidates", "0"}, "--candidates"},
      {{"--particles", "abc"}, "--particles"},
      {{"--no-such-flag"}, "no-such-flag"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv{TBE_SIM_EXE};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    CAPTURE(c.args[0]);
    const auto r = run_process(argv);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
  }
}

TEST_CASE("plan --config: the planner's keys from the file, the flags given win") {
  const auto path = std::filesystem::temp_directory_path() / "tbe_test_plan_config.yaml";
  std::ofstream(path) << "screen_particles: 8\nscreen_keep: 2\ncandidates: 3\nparticles: 12\n";
  const auto plan = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv{TBE_SIM_EXE, "plan", "--json", "--threads", "2"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const auto r = run_process(argv, "", 120);
    REQUIRE(r.status == 0);
    return nlohmann::json::parse(r.out);
  };
  const auto screened = plan({"--config", path.string(), "--candidates", "5"});
  CHECK(screened["particles"] == 12);  // from the file
  CHECK(screened["candidates"] == 5);  // the flag wins
  REQUIRE(screened["screened_out"].size() == 5);
  int kept = 0;
  for (const auto& v : screened["screened_out"]) kept += v.get<bool>() ? 0 : 1;
  CHECK(kept == 2);
  const auto plain = plan({"--particles", "12", "--candidates", "5"});
  CHECK(plain["screened_out"].empty());
  // The kept candidates' gains are the unscreened plan's, bit for bit.
  for (std::size_t c = 0; c < 5; ++c) {
    if (!screened["screened_out"][c].get<bool>()) {
      CHECK(screened["expected_gain"][c] == plain["expected_gain"][c]);
    }
  }
  std::filesystem::remove(path);
}

TEST_CASE("tests: each run has a temporary directory of its own, empty at the start") {
  // tests/doctest_main.cpp points TMPDIR at a fresh directory, so the fixed names the tests use
  // under temp_directory_path() cannot meet another process's files.
  const std::filesystem::path tmp = std::filesystem::temp_directory_path();
  CHECK(tmp.filename().string().rfind("tbe_tests.", 0) == 0);
  CHECK(std::filesystem::is_directory(tmp));
  CHECK(std::filesystem::is_empty(tmp));
}
