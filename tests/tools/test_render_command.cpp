// `tbe_sim render`'s bad input, with or without rendering built: a missing, empty, malformed or
// incomplete log, a log from another scene, a log beyond LogLimits (or too long for --fps), a
// FIFO or device as the log or scene and an unwritable --out are each one line on stderr, exit
// status 2, and nothing written. And the replay's parts that need no GL: the frames planned, the
// belief's boxes merged.
#include <doctest/doctest.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "support/episode_log.hpp"
#include "support/subprocess.hpp"
#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/render/replay.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

// `tbe_sim render ARGS` (run in `cwd`, empty: this one) refuses its input as bad input: exit
// status 2, one line on stderr holding `says`, nothing on stdout, and `out` not made.
void check_refused(const std::vector<std::string>& args, const std::string& says,
                   const fs::path& out, const std::string& cwd = "") {
  std::vector<std::string> argv = {TBE_SIM_EXE, "render"};
  argv.insert(argv.end(), args.begin(), args.end());
  const auto r = run_process(argv, "", 60, cwd);
  CHECK_MESSAGE(!r.timed_out, args[0]);
  CHECK_MESSAGE(r.status == 2, args[0], ": ", r.err);
  CHECK_MESSAGE(count_lines(r.err) == 1, r.err);
  CHECK(r.out.empty());
  CHECK_MESSAGE(r.err.find(says) != std::string::npos, args[0], ": ", r.err);
  CHECK(!fs::exists(out));
}

}  // namespace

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
  // The log's robot, one joint renamed to one the scene lacks: render loads the scene with the
  // robot the episode ran, so it is refused (a render that ignored scene.robot would run).
  std::string renamed_robot;
  {
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
      auto j = nlohmann::json::parse(line);
      REQUIRE(j["scene"].contains("robot"));
      j["scene"]["robot"]["arm_joints"][6] = "no_such_joint";
      renamed_robot += j.dump() + "\n";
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
      {{write("robot.jsonl", renamed_robot), "--out", out.string()}, "no_such_joint"},
      {{log.string(), "--scene", other_scene, "--out", out.string()}, "ran in scene"},
      {{log.string(), "--scene", (dir / "none.xml").string(), "--out", out.string()}, "none.xml"},
      {{log.string(), "--out", (dir / "a_file" / "sub").string()}, ""},
      {{log.string(), "--out", out.string(), "--camera", "front"}, "camera"},
  };
  for (const Case& c : cases) check_refused(c.args, c.says, out);
}

namespace {

// The log's lines as JSON, and back.
std::vector<nlohmann::json> log_lines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}
std::string log_text(const std::vector<nlohmann::json>& lines) {
  std::string out;
  for (const auto& j : lines) out += j.dump() + "\n";
  return out;
}
nlohmann::json replay_row(double t) {
  nlohmann::json row =
      nlohmann::json::array({t, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0, 0.03, 1, 0, 0, 0});
  return row;
}
// `n` copies of [x, y, z, yaw, weight].
nlohmann::json particles(std::size_t n) {
  nlohmann::json b = nlohmann::json::array();
  for (std::size_t k = 0; k < n; ++k)
    b.push_back({0.5, 0.0, 0.03, 0.0, 1.0 / static_cast<double>(n)});
  return b;
}

}  // namespace

TEST_CASE("render: a log beyond LogLimits, or too long for --fps, is refused before any output" *
          doctest::test_suite("slow")) {
  using tbe::render::LogLimits;
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_limits";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  const std::vector<nlohmann::json> lines = log_lines(tbe::test::slurp_file(log));
  REQUIRE(lines.size() == 3);  // two iterations, the grasp
  const auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    return (dir / name).string();
  };
  auto huge_time = lines;  // the log: a last replay time of 1e9 s
  huge_time[2]["grasp"]["replay"]["rows"].back()[0] = 1e9;
  auto long_episode = lines;  // within the time limit, but 2.5 million frames at 25 fps
  long_episode[2]["grasp"]["replay"]["rows"].back()[0] = 1e5;
  auto backwards = lines;  // the second iteration's rows before the first's
  backwards[1]["replay"]["rows"][0][0] = 0.001;
  // LogLimits::iterations + 1 short iterations.
  std::vector<nlohmann::json> many;
  for (std::size_t i = 1; i <= LogLimits::iterations + 1; ++i) {
    nlohmann::json j;
    for (const char* key : {"scene", "box_half_size", "belief", "grasp_probability", "contact",
                            "measurement_period"}) {
      j[key] = lines[0][key];
    }
    if (i == 1) j["initial_belief"] = lines[0]["initial_belief"];
    j["iteration"] = i;
    j["replay"]["rows"] = nlohmann::json::array({replay_row(0.01 * static_cast<double>(i))});
    j["z"] = nlohmann::json::array();
    j["executed_tcp_path"] = nlohmann::json::array();
    j["chosen"] = 0;
    j["candidates"] = nlohmann::json::array();
    many.push_back(j);
  }
  many.push_back(lines[2]);
  auto crowd = lines;  // one particle more than a belief may hold
  crowd[0]["belief"] = particles(LogLimits::particles + 1);
  auto far = lines;  // a particle 10 km away
  far[0]["belief"][0][0] = 1e4;
  auto long_path = lines;  // one point more than a path may hold
  long_path[0]["executed_tcp_path"] = nlohmann::json::array();
  long_path[0]["z"] = nlohmann::json::array();
  for (std::size_t k = 0; k <= LogLimits::path_points; ++k) {
    long_path[0]["executed_tcp_path"].push_back({0.4, 0.0, 0.1});
    long_path[0]["z"].push_back(0);
  }
  // One replay row more than a log may hold, in the grasp line (written as text: quicker).
  std::string rows_text = log_text({lines[0], lines[1]});
  {
    auto grasp = lines[2];
    grasp["grasp"]["replay"]["rows"] = "ROWS";
    std::string g = grasp.dump();
    std::string rows = "[";
    for (std::size_t k = 0; k <= LogLimits::replay_rows; ++k) {
      if (k > 0) rows += ',';
      rows += fmt::format("[{},0,0,0,0,0,0,0,0,0,0.5,0,0.03,1,0,0,0]",
                          10 + 1e-3 * static_cast<double>(k));
    }
    rows += "]";
    g.replace(g.find("\"ROWS\""), 6, rows);
    rows_text += g + "\n";
  }
  // A file over LogLimits::file_bytes and a line over LogLimits::line_bytes (sparse: no disk).
  const auto sparse = [&](const std::string& name, std::uintmax_t bytes) {
    write(name, "");
    fs::resize_file(dir / name, bytes);
    return (dir / name).string();
  };

  const fs::path out = dir / "out";
  struct Case {
    std::vector<std::string> args;
    std::string says;  // words the error must contain
  };
  const std::vector<Case> cases = {
      {{write("huge_time.jsonl", log_text(huge_time)), "--out", out.string()}, "a time outside"},
      {{write("huge_time.jsonl", log_text(huge_time)), "--out", out.string(), "--fps", "0.01"},
       "a time outside"},
      {{write("long.jsonl", log_text(long_episode)), "--out", out.string()},
       "more than 100000 frames"},
      {{write("backwards.jsonl", log_text(backwards)), "--out", out.string()}, "not increasing"},
      {{write("many.jsonl", log_text(many)), "--out", out.string()}, "more than 1000 iterations"},
      {{write("crowd.jsonl", log_text(crowd)), "--out", out.string()},
       "more than 100000 particles"},
      {{write("far.jsonl", log_text(far)), "--out", out.string()}, "beyond"},
      {{write("long_path.jsonl", log_text(long_path)), "--out", out.string()},
       "more than 100000 points"},
      {{write("rows.jsonl", rows_text), "--out", out.string()}, "more than 500000 replay rows"},
      {{sparse("big.jsonl", LogLimits::file_bytes + 1), "--out", out.string()}, "bytes"},
      {{sparse("line.jsonl", LogLimits::line_bytes + 1), "--out", out.string()}, "bytes in a line"},
  };
  for (const Case& c : cases) check_refused(c.args, c.says, out);
  fs::remove(dir / "big.jsonl");
  fs::remove(dir / "line.jsonl");
}

TEST_CASE("render: a FIFO, a device or a directory as the log or the scene is a one-line error") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_fifo";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  const fs::path fifo = dir / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  // A log naming the FIFO as its scene.
  std::string fifo_scene;
  for (auto j : log_lines(tbe::test::slurp_file(log))) {
    j["scene"]["file"] = fifo.string();
    fifo_scene += j.dump() + "\n";
  }
  std::ofstream(dir / "fifo_scene.jsonl") << fifo_scene;
  const fs::path out = dir / "out";
  const std::vector<std::vector<std::string>> cases = {
      {fifo.string(), "--out", out.string()},
      {"/dev/zero", "--out", out.string()},
      {dir.string(), "--out", out.string()},
      {log.string(), "--scene", fifo.string(), "--out", out.string()},
      {log.string(), "--scene", "/dev/zero", "--out", out.string()},
      {(dir / "fifo_scene.jsonl").string(), "--out", out.string()},
  };
  for (const auto& c : cases) check_refused(c, "not a regular file", out);
}

TEST_CASE("render: `--out --` is the end of the options, not a directory, nor is an empty --out") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_dashes";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  check_refused({log.string(), "--out", "--"}, "--out", dir / "--", dir.string());
  check_refused({log.string(), "--out", ""}, "--out", dir / "out", dir.string());
}

TEST_CASE("render: the frames planned are the old loop's, and their number is bounded") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_plan";
  fs::remove_all(dir);
  const tbe::render::EpisodeReplay replay =
      tbe::render::read_episode_log(tbe::test::short_episode_log(dir));
  using tbe::render::kReplayWidth;
  for (const double fps : {0.01, 0.7, 2.0, 25.0, 49.9, 50.0, 1000.0}) {
    // The loop render_episode ran before plan_pictures.
    std::vector<tbe::render::PlannedPicture> old;
    const double step = 1.0 / fps;
    double t_first = -1;
    std::size_t k = 0;
    for (std::size_t si = 0; si < replay.segments.size(); ++si) {
      const auto& seg = replay.segments[si];
      const std::size_t n = seg.rows.size() / kReplayWidth;
      if (n == 0) continue;
      const double t_start = seg.rows[0];
      if (t_first < 0) t_first = t_start;
      std::size_t i = 0;
      for (;; ++k) {
        const double t = t_first + static_cast<double>(k) * step;
        if (t > seg.rows[(n - 1) * kReplayWidth] + 1e-9) break;
        while (i + 1 < n && seg.rows[(i + 1) * kReplayWidth] <= t + 1e-9) ++i;
        old.push_back({si, i, t - t_start, false});
      }
      if (seg.iteration > 0) {
        old.push_back({si, n - 1, seg.rows[(n - 1) * kReplayWidth] - t_start, true});
      }
    }
    const auto plan = tbe::render::plan_pictures(replay, fps);
    REQUIRE_MESSAGE(plan.size() == old.size(), fps);
    for (std::size_t p = 0; p < plan.size(); ++p) {
      CHECK(plan[p].segment == old[p].segment);
      CHECK(plan[p].row == old[p].row);
      CHECK(plan[p].t_motion == old[p].t_motion);
      CHECK(plan[p].key == old[p].key);
    }
  }
  // Whatever the times (here NaN, which no comparison ends), the plan stops at the limit.
  tbe::render::EpisodeReplay odd = replay;
  odd.segments.back().rows.back() = 0;
  odd.segments.back().rows[odd.segments.back().rows.size() - kReplayWidth] = std::nan("");
  CHECK_THROWS_AS(tbe::render::plan_pictures(odd, 25), tbe::InputError);
  CHECK_THROWS_AS(tbe::render::plan_pictures(replay, 0), tbe::InputError);
}

namespace {

// The de-duplication render drew with before merge_near_particles: the first drawn box within
// 5 mm and 0.05 rad (modulo pi; for an object other than a box, modulo 2 pi), found by a scan of
// all of them.
std::vector<tbe::render::DrawnParticle> merge_by_scan(
    const std::vector<tbe::render::ReplayParticle>& belief, bool full_turn) {
  std::vector<tbe::render::DrawnParticle> drawn;
  for (const auto& p : belief) {
    auto near = std::find_if(drawn.begin(), drawn.end(), [&](const auto& d) {
      const double dyaw =
          full_turn ? tbe::wrap_angle(p.yaw - d.p.yaw) : tbe::wrap_half_turn(p.yaw - d.p.yaw);
      return std::abs(p.x - d.p.x) <= 0.005 && std::abs(p.y - d.p.y) <= 0.005 &&
             std::abs(p.z - d.p.z) <= 0.005 && std::abs(dyaw) <= 0.05;
    });
    if (near == drawn.end()) {
      drawn.push_back({p, p.weight});
    } else {
      near->weight += p.weight;
    }
  }
  return drawn;
}

}  // namespace

TEST_CASE("render: merge_near_particles draws the particles the quadratic scan drew") {
  std::mt19937_64 rng(37);
  std::uniform_real_distribution<double> unit(0, 1);
  const double pi = std::numbers::pi;
  std::size_t merged = 0;
  for (int trial = 0; trial < 60; ++trial) {
    // Clusters of near-copies (resampling's), exact copies, points at exactly the tolerance
    // apart, yaws about the half-turn wrap (+-pi/2, 0 and pi, beyond), and far-off coordinates.
    const double spread = std::array{0.002, 0.01, 0.05, 0.3}[trial % 4];
    const std::size_t n = 1 + static_cast<std::size_t>(unit(rng) * 3000);
    std::vector<tbe::render::ReplayParticle> base;
    for (std::size_t k = 0; k < 1 + n / 8; ++k) {
      const double yaw =
          std::array{0.0, pi / 2, -pi / 2, pi, 7 * pi, -999.0}[k % 6] + (unit(rng) - 0.5) * 0.2;
      const double far = trial % 10 == 9 ? 990 : 0;
      base.push_back({far + 0.5 + spread * (unit(rng) - 0.5), -far + spread * (unit(rng) - 0.5),
                      0.03 + spread * 0.1 * (unit(rng) - 0.5), yaw, 0});
    }
    std::vector<tbe::render::ReplayParticle> belief;
    for (std::size_t k = 0; k < n; ++k) {
      tbe::render::ReplayParticle p = base[static_cast<std::size_t>(unit(rng) * base.size())];
      switch (k % 5) {
        case 0:  // an exact copy
          break;
        case 1:  // at the tolerance
          p.x += 0.005;
          p.yaw -= 0.05;
          break;
        case 2:  // by a half turn (the same box, another wedge) or a full one
          p.yaw += k % 10 == 2 ? pi : 2 * pi;
          break;
        default:
          p.x += 0.004 * (unit(rng) - 0.5);
          p.y += 0.004 * (unit(rng) - 0.5);
          p.z += 0.004 * (unit(rng) - 0.5);
          p.yaw += 0.04 * (unit(rng) - 0.5);
      }
      p.weight = unit(rng) / static_cast<double>(n);
      belief.push_back(p);
    }
    for (const bool full_turn : {false, true}) {
      const auto want = merge_by_scan(belief, full_turn);
      const auto got = full_turn ? tbe::render::merge_near_particles(belief, 2 * pi)
                                 : tbe::render::merge_near_particles(belief);
      merged += belief.size() - want.size();
      REQUIRE_MESSAGE(got.size() == want.size(), "trial ", trial, ", full turn ", full_turn);
      for (std::size_t k = 0; k < want.size(); ++k) {
        CHECK(got[k].p.x == want[k].p.x);
        CHECK(got[k].p.y == want[k].p.y);
        CHECK(got[k].p.z == want[k].p.z);
        CHECK(got[k].p.yaw == want[k].p.yaw);
        CHECK(got[k].weight == want[k].weight);  // summed in the same order
      }
    }
  }
  CHECK(merged > 20000);  // the inputs did have near-copies to merge
  CHECK(tbe::render::merge_near_particles({}).empty());
  CHECK_THROWS_AS(tbe::render::merge_near_particles({}, 1.0), std::invalid_argument);
}
