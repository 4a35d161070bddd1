// `tbe_sim render`'s bad input, with or without rendering built: a missing, empty, malformed or
// incomplete log, a log from another scene and an unwritable --out are each one line on stderr,
// exit status 2, and nothing written.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/episode_log.hpp"
#include "support/subprocess.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;

TEST_CASE("render: a bad log, a log of another scene or an unwritable --out is a one-line error") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_command";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  const std::string text = tbe::test::slurp_file(log);
  const auto first_line = nlohmann::json::parse(text.substr(0, text.find('\n')));
  REQUIRE(first_line.contains("replay"));
  REQUIRE(first_line.contains("scene"));

  const auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    return (dir / name).string();
  };
  // The same robot with a bigger box, beside a copy of the robot it includes.
  fs::copy_file(fs::path(TBE_SCENE_DIR) / "panda.xml", dir / "panda.xml");
  std::string other = tbe::test::slurp_file(fs::path(TBE_SCENE_DIR) / "panda_box.xml");
  const std::string box_size = "size=\"0.05 0.025 0.03\"";
  REQUIRE(other.find(box_size) != std::string::npos);
  other.replace(other.find(box_size), box_size.size(), "size=\"0.06 0.025 0.03\"");
  const std::string other_scene = write("other_box.xml", other);
  // The log, claiming to come from that scene.
  std::string moved;
  {
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
      auto j = nlohmann::json::parse(line);
      j["scene"]["file"] = other_scene;
      moved += j.dump() + "\n";
    }
  }
  nlohmann::json without = first_line;
  without.erase("replay");
  nlohmann::json bad_row = first_line;
  bad_row["replay"]["rows"][0].erase(bad_row["replay"]["rows"][0].begin());
  // A file as --out's parent: no directory can be made there.
  write("a_file", "x");

  const fs::path out = dir / "out";
  struct Case {
    std::vector<std::string> args;
    std::string says;  // words the error must contain
  };
  const std::vector<Case> cases = {
      {{(dir / "missing.jsonl").string(), "--out", out.string()}, "cannot be read"},
      {{write("empty.jsonl", ""), "--out", out.string()}, "no iterations"},
      {{write("garbage.jsonl", "{\"iteration\": 1,\n"), "--out", out.string()}, "not JSON"},
      {{write("array.jsonl", "[1, 2]\n"), "--out", out.string()}, "not a JSON object"},
      {{write("no_replay.jsonl", without.dump() + "\n"), "--out", out.string()}, "replay"},
      {{write("bad_row.jsonl", bad_row.dump() + "\n"), "--out", out.string()}, "17 numbers"},
      {{write("moved.jsonl", moved), "--out", out.string()}, "ran in scene"},
      {{log.string(), "--scene", other_scene, "--out", out.string()}, "ran in scene"},
      {{log.string(), "--scene", (dir / "none.xml").string(), "--out", out.string()}, "none.xml"},
      {{log.string(), "--out", (dir / "a_file" / "sub").string()}, ""},
      {{log.string(), "--out", out.string(), "--camera", "front"}, "camera"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {TBE_SIM_EXE, "render"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto r = run_process(argv, "", 60);
    CHECK_MESSAGE(r.status == 2, c.args[0], ": ", r.err);
    CHECK_MESSAGE(count_lines(r.err) == 1, r.err);
    CHECK(r.out.empty());
    CHECK_MESSAGE(r.err.find(c.says) != std::string::npos, r.err);
    CHECK(!fs::exists(out));
  }
}
