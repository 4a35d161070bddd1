// Bad input against the `tbe_sim` binary, as a user meets it: malformed, truncated, NaN/inf and
// nameless scenes, binary models, bad config files, absurd counts, missing, unreadable and
// directory paths, malformed kernel JSON, unwritable outputs. Every case must end with exit
// status 2 and one line on stderr naming the problem, within 10 s, with no crash, no
// MUJOCO_LOG.TXT in the working directory and no output file (partial or not).
#include <doctest/doctest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "support/subprocess.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

struct Case {
  std::string name;
  std::vector<std::string> args;  // after the executable
  std::string input;              // stdin
  std::string mentions;           // stderr names this
  std::string output;             // a path that must not exist afterwards ("" none)
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

fs::path put(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// A scene with the Panda's box world around `body`: any MJCF body text.
std::string scene_with(const std::string& body) {
  return "<mujoco><worldbody>" + body + "</worldbody></mujoco>";
}

}  // namespace

TEST_CASE("bad input: exit 2, one stderr line naming it, no crash, hang, log file or output") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_bad_input";
  fs::remove_all(dir);
  fs::create_directories(dir / "cwd");
  const fs::path out = dir / "out";  // never created by a failing case
  const std::string panda_box = std::string(TBE_SCENE_DIR) + "/panda_box.xml";
  std::string panda_text;
  {
    std::ifstream in(panda_box);
    panda_text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const fs::path fifo = dir / "fifo";  // no writer: opening it would block for ever
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  const auto truncated = put(dir, "truncated.xml", panda_text.substr(0, panda_text.size() / 2));
  const auto not_xml = put(dir, "not_xml.xml", "this is not a scene\n");
  const auto empty = put(dir, "empty.xml", "");
  const auto nan_geom = put(dir, "nan.xml",
                            scene_with("<body name=\"box\"><freejoint/>"
                                       "<geom type=\"box\" size=\"0.05 nan 0.03\"/></body>"));
  const auto inf_pos = put(dir, "inf.xml",
                           scene_with("<body name=\"box\" pos=\"0.5 inf 0\"><freejoint/>"
                                      "<geom type=\"box\" size=\"0.05 0.02 0.03\"/></body>"));
  const auto nameless = put(dir, "nameless.xml",
                            scene_with("<body name=\"box\"><freejoint/>"
                                       "<geom type=\"box\" size=\"0.05 0.02 0.03\"/></body>"));
  const auto mjb = put(dir, "model.mjb", std::string("\x31\xd4\x00\x00garbage", 11));
  const auto unreadable = put(dir, "unreadable.xml", panda_text);
  fs::permissions(unreadable, fs::perms::none);
  const auto cfg = [&](const std::string& name, const std::string& text) {
    return put(dir, name, text).string();
  };
  const std::string log = (out / "log.jsonl").string();
  std::ofstream(dir / "a_file") << "x";
  const std::string under_file = (dir / "a_file" / "sub").string();
  // Outputs that must not be replaced: a symbolic link (to a file that must stay as it is), the
  // very files given as inputs, and (below) a FIFO and a device.
  const auto kept = put(dir, "kept.txt", "kept\n");
  const fs::path link = dir / "link.jsonl";
  fs::create_symlink(kept, link);
  const auto input_cfg = put(dir, "input.yaml", "particles: 20\n");
  const auto input_scene = put(dir, "input_scene.xml", panda_text);
  fs::create_directories(dir / "ev_out");
  fs::create_symlink(kept, dir / "ev_out" / "summary.json");

  const std::vector<Case> cases = {
      // scenes
      {"truncated MJCF", {"--scene", truncated.string()}, "", "truncated.xml", ""},
      {"not XML", {"--scene", not_xml.string()}, "", "not_xml.xml", ""},
      {"empty scene file", {"--scene", empty.string()}, "", "empty.xml", ""},
      {"NaN in a geom size", {"--scene", nan_geom.string()}, "", "nan.xml", ""},
      {"inf in a body pos", {"--scene", inf_pos.string()}, "", "inf.xml", ""},
      {"scene without the Panda's names", {"--scene", nameless.string()}, "", "nameless.xml", ""},
      {"binary .mjb model", {"--scene", mjb.string()}, "", ".mjb", ""},
      {"missing scene", {"--scene", (dir / "missing.xml").string()}, "", "missing.xml", ""},
      {"scene is a directory", {"--scene", dir.string()}, "", "directory", ""},
      {"plan on a bad scene", {"plan", "--scene", nan_geom.string()}, "", "nan.xml", ""},
      {"plan with a bad config",
       {"plan", "--config", cfg("keep0.yaml", "screen_keep: 0\n")},
       "",
       "screen_keep",
       ""},
      {"plan with a missing config",
       {"plan", "--config", (dir / "none.yaml").string()},
       "",
       "none.yaml",
       ""},
      // --set: the option named once, the key named
      {"--set unknown key",
       {"--set", "partcles=100"},
       "",
       "error: --set: unknown key 'partcles'",
       ""},
      {"--set not a number", {"--set", "alpha_tp=abc"}, "", "error: --set: alpha_tp: must be", ""},
      {"--set without =", {"--set", "alpha_tp"}, "", "error: --set: takes KEY=VALUE", ""},
      // config files
      {"config NaN", {"--config", cfg("nan.yaml", "sigma_pos: .nan\n")}, "", "sigma_pos", ""},
      {"config inf", {"--config", cfg("inf.yaml", "gamma: .inf\n")}, "", "gamma", ""},
      {"config negative", {"--config", cfg("neg.yaml", "sigma_yaw: -0.1\n")}, "", "sigma_yaw", ""},
      {"config wrong type",
       {"--config", cfg("type.yaml", "particles: [1, 2]\n")},
       "",
       "particles",
       ""},
      {"config unknown key", {"--config", cfg("key.yaml", "partcles: 100\n")}, "", "partcles", ""},
      {"config not YAML", {"--config", cfg("bad.yaml", "a: [1, 2\n")}, "", "YAML", ""},
      {"config not a mapping", {"--config", cfg("list.yaml", "- 1\n- 2\n")}, "", "mapping", ""},
      {"config zero particles",
       {"--config", cfg("zero.yaml", "particles: 0\n")},
       "",
       "particles",
       ""},
      {"config bad noise",
       {"--config", cfg("noise.yaml", "contact_noise: [0.01]\n")},
       "",
       "contact_noise",
       ""},
      {"config missing", {"--config", (dir / "none.yaml").string()}, "", "none.yaml", ""},
      {"config is a FIFO", {"--config", fifo.string()}, "", "regular file", ""},
      {"scene is a FIFO", {"--scene", fifo.string()}, "", "regular file", ""},
      {"scene is a device", {"--scene", "/dev/zero"}, "", "regular file", ""},
      {"config is a directory", {"--config", dir.string()}, "", "directory", ""},
      // counts
      {"zero particles", {"--particles", "0"}, "", "--particles", ""},
      {"negative particles", {"--particles", "-1"}, "", "--particles", ""},
      {"absurd particles", {"--particles", "1000000000"}, "", "--particles", ""},
      {"zero candidates", {"--candidates", "0"}, "", "--candidates", ""},
      {"absurd candidates", {"--candidates", "1000000000"}, "", "--candidates", ""},
      {"negative iterations", {"--max-iterations", "-1"}, "", "--max-iterations", ""},
      {"negative threads", {"--threads", "-1"}, "", "--threads", ""},
      {"plan with zero particles", {"plan", "--particles", "0"}, "", "--particles", ""},
      {"grasp experiment with zero episodes",
       {"experiment", "grasp", "--episodes", "0", "--out", out.string()},
       "",
       "--episodes",
       out.string()},
      // kernel JSON
      {"kernel: truncated JSON", {"kernel", "entropy"}, "{\"particles\": [[0.0], [1.", "JSON", ""},
      {"kernel: empty input", {"kernel", "likelihood"}, "", "JSON", ""},
      {"kernel: NaN literal",
       {"kernel", "likelihood"},
       "{\"distance\": [NaN], \"model\": \"smooth\"}",
       "JSON",
       ""},
      {"kernel: wrong shape",
       {"kernel", "expected-entropy"},
       "{\"weights\": [1, 1], \"p_contact\": [0.5], \"hyp_contact\": [1, 0]}",
       "weights",
       ""},
      // outputs
      {"log into a missing directory", {"--log", log}, "", "log.jsonl", log},
      {"log is a directory", {"--log", dir.string()}, "", "directory", ""},
      {"log is a symbolic link", {"--log", link.string()}, "", "symbolic link", ""},
      {"log is a FIFO", {"--log", fifo.string()}, "", "regular file", ""},
      {"log is a device", {"--log", "/dev/null"}, "", "regular file", ""},
      {"log is the config",
       {"--config", input_cfg.string(), "--log", input_cfg.string()},
       "",
       "input",
       ""},
      {"log is the scene, by another name",
       {"--scene", input_scene.string(), "--log", (dir / "." / "input_scene.xml").string()},
       "",
       "input",
       ""},
      {"experiment output file is a symbolic link",
       {"experiment", "entropy-validation", "--seeds", "1", "--out", (dir / "ev_out").string()},
       "",
       "symbolic link",
       (dir / "ev_out" / "entropy_validation.csv").string()},
      {"experiment output under a file",
       {"experiment", "grasp", "--episodes", "1", "--out", under_file},
       "",
       "a_file",
       ""},
      {"entropy validation output under a file",
       {"experiment", "entropy-validation", "--out", under_file},
       "",
       "a_file",
       ""},
      {"merge of a missing directory",
       {"experiment", "merge", (dir / "nope").string(), "--out", out.string()},
       "",
       "nope",
       out.string()},
  };
  std::vector<Case> all = cases;
  // As root every file is readable: the case only means something for other users.
  if (::geteuid() != 0) {
    all.push_back({"unreadable scene", {"--scene", unreadable.string()}, "", "unreadable", ""});
  }
  CHECK(all.size() >= 30);
  for (const Case& c : all) {
    CAPTURE(c.name);
    std::vector<std::string> argv{TBE_SIM_EXE};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = run_process(argv, c.input, 10.0, (dir / "cwd").string());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK_FALSE(r.timed_out);
    CHECK(s < 10.0);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_MESSAGE(r.err.find(c.mentions) != std::string::npos, r.err);
    CHECK(r.out.empty());
    if (!c.output.empty()) CHECK_FALSE(fs::exists(c.output));
    CHECK_FALSE(fs::exists(dir / "cwd" / "MUJOCO_LOG.TXT"));
  }
  // Nothing was left in the working directory, and no refused output was replaced.
  CHECK(fs::is_empty(dir / "cwd"));
  CHECK(fs::is_symlink(link));
  CHECK(fs::is_symlink(dir / "ev_out" / "summary.json"));
  CHECK(slurp(kept) == "kept\n");
  CHECK(slurp(input_cfg) == "particles: 20\n");
  CHECK(slurp(input_scene) == panda_text);
  struct stat st {};
  CHECK(::stat("/dev/null", &st) == 0);
  CHECK(S_ISCHR(st.st_mode));
  CHECK(fs::is_fifo(fifo));
  fs::permissions(unreadable, fs::perms::owner_all);
}

TEST_CASE("output that cannot reach standard output is an error, not a success") {
  // /dev/full takes nothing: every write to it fails with ENOSPC.
  for (const std::string cmd :
       {"plan --particles 5 --candidates 1 --json", "kernel likelihood", "--version"}) {
    const auto r = run_process(
        {"/bin/sh", "-c", std::string(TBE_SIM_EXE) + " " + cmd + " > /dev/full"},
        cmd == "kernel likelihood" ? "{\"distance\": [0.0, 0.01], \"model\": \"smooth\"}" : "", 60);
    INFO(cmd, ": ", r.err);
    CHECK(r.status == 5);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("standard output") != std::string::npos);
  }
}

TEST_CASE("a write that fails mid-run (a full disk) ends the run at once: exit 5, one line") {
  // A file size limit of 1 KiB stands in for a full disk: every write past it fails (EFBIG;
  // SIGXFSZ is ignored, so the write returns the error instead of killing the process).
  const fs::path dir = fs::temp_directory_path() / "tbe_test_disk_full";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto limited = [&](const std::string& args) {
    return run_process({"/bin/bash", "-c",
                        "trap '' XFSZ; ulimit -f 1; exec " + std::string(TBE_SIM_EXE) + " " + args},
                       "", 300);
  };
  // The log's first line (tens of kB) fails: the episode stops at its first iteration.
  auto r = limited("--particles 20 --candidates 4 --max-iterations 5 --log " +
                   (dir / "ep.jsonl").string());
  INFO(r.err);
  CHECK(r.status == 5);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("ep.jsonl: write failed") != std::string::npos);
  CHECK(count_lines(r.out) == 4);  // the header lines and iteration 1: nothing ran after it
  // A sweep whose summary does not fit: the rows are kept, the failure is one line, exit 5.
  r = limited(
      "experiment grasp --episodes 2 --particles 10 --candidates 3 --max-iterations 2 "
      "--threads 1 --quiet --no-plot --out " +
      (dir / "sweep").string());
  CHECK(r.status == 5);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("write failed") != std::string::npos);
  CHECK(std::distance(fs::directory_iterator(dir / "sweep" / "episodes"), {}) == 4);
  CHECK_FALSE(fs::exists(dir / "sweep" / "summary.json"));
}
