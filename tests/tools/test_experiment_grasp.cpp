// `tbe_sim experiment grasp`: files and keys, shards that add up to the single run, bad input.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

std::set<std::string> csv_rows(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);  // header
  std::set<std::string> rows;
  while (std::getline(in, line)) {
    // method, episode, success, iterations, grasp_probability: the machine-independent columns.
    std::stringstream ss(line);
    std::string field, key;
    for (int c = 0; c < 5 && std::getline(ss, field, ','); ++c) key += field + ",";
    rows.insert(key);
  }
  return rows;
}

std::vector<std::string> args(const fs::path& out, const std::string& shard) {
  return {TBE_SIM_EXE,   "experiment", "grasp",        "--episodes", "3",
          "--particles", "10",         "--candidates", "3",          "--max-iterations",
          "1",           "--method",   "proposed",     "--shard",    shard,
          "--out",       out.string(), "--quiet"};
}

}  // namespace

TEST_CASE("experiment grasp writes its table, and shards add up to the single run") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_grasp";
  fs::remove_all(dir);
  auto r = run_process(args(dir / "all", "1/1"), "", 300);
  REQUIRE(r.status == 0);
  for (const char* f : {"grasp.csv", "summary.json", "table.md"})
    CHECK(fs::exists(dir / "all" / f));
  std::ifstream js(dir / "all" / "summary.json");
  const auto j = nlohmann::json::parse(js);
  for (const char* k :
       {"episodes", "success_rate", "success_ci95", "iterations_mean", "iterations_std"}) {
    CHECK(j["proposed"].contains(k));
  }
  CHECK(j["proposed"]["episodes"] == 3);
  REQUIRE(run_process(args(dir / "s1", "1/2"), "", 300).status == 0);
  REQUIRE(run_process(args(dir / "s2", "2/2"), "", 300).status == 0);
  auto merged = csv_rows(dir / "s1" / "grasp.csv");
  for (const auto& row : csv_rows(dir / "s2" / "grasp.csv")) merged.insert(row);
  CHECK(merged == csv_rows(dir / "all" / "grasp.csv"));
}

TEST_CASE("experiment grasp rejects a bad shard and a bad output directory") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_grasp_bad";
  fs::remove_all(dir);
  auto r = run_process(args(dir, "3/2"), "", 30);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(!fs::exists(dir / "grasp.csv"));
  const fs::path file = fs::temp_directory_path() / "tbe_test_grasp_file";
  std::ofstream(file) << "x";
  r = run_process(args(file / "sub", "1/1"), "", 30);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
}
