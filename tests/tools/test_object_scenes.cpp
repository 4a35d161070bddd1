// Scenes of any rigid object against the `tbe_sim` binary (issue 34): each bad scene is exit 2
// with one stderr line naming the problem and no output; the config's `object:` section picks the
// object; the shipped scenes of a cylinder, a mesh and a two-geom object run the main job end to
// end and their log names the object's body and geoms.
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

const fs::path kScenes = TBE_SCENE_DIR;

fs::path put(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// The Panda (panda.xml, copied beside the scene by fresh_dir), `world` in the worldbody, `extra`
// before it.
std::string panda_with(const std::string& world, const std::string& extra = "") {
  return "<mujoco><include file=\"panda.xml\"/>" + extra + "<worldbody>" + world +
         "</worldbody></mujoco>";
}

const std::string kTable = R"(<geom name="top" type="plane" size="0.6 0.6 0.05"/>)";
// A 20 x 20 cm crate: wider than the open gripper (8 cm less the fingers) whichever way.
const std::string kCrate = R"(<body name="crate" pos="0.5 0 0.03"><freejoint/>)"
                           R"(<geom type="box" size="0.1 0.1 0.03" mass="0.3"/></body>)";

std::string free_box(const std::string& name, const std::string& pos) {
  return "<body name=\"" + name + "\" pos=\"" + pos +
         "\"><freejoint/><geom type=\"box\" size=\"0.02 0.02 0.03\" mass=\"0.1\"/></body>";
}

// An empty directory holding a copy of scenes/panda.xml.
fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(kScenes / "panda.xml", dir / "panda.xml");
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_CASE("bad object scenes: exit 2, one stderr line naming the problem, no log") {
  const fs::path dir = fresh_dir("tbe_test_object_scenes");
  struct Case {
    std::string name;
    std::string scene;
    std::string mentions;
    std::string config;  // YAML, "" none
  };
  const std::string two =
      panda_with(kTable + free_box("first", "0.5 0.1 0.03") + free_box("second", "0.5 -0.1 0.03"));
  const std::vector<Case> cases = {
      {"no free body", panda_with(kTable), "no body on a free joint", ""},
      {"two free bodies without object.body", two, "2 bodies on free joints", ""},
      {"object.body names no free body", two, "'link2' is not on a free joint",
       "object: {body: link2}\n"},
      {"a plane on the object",
       panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03"><freejoint/>)"
                           R"(<geom type="box" size="0.02 0.02 0.03"/>)"
                           R"(<geom type="plane" size="0.1 0.1 0.1"/></body>)"),
       "plane and hfield only allowed in static bodies", ""},
      {"a height field on the object",
       panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03"><freejoint/>)"
                           R"(<geom type="box" size="0.02 0.02 0.03"/>)"
                           R"(<geom type="hfield" hfield="h"/></body>)",
                  R"(<asset><hfield name="h" nrow="3" ncol="3" size="0.05 0.05 0.01 0.01"/>)"
                  R"(</asset>)"),
       "plane and hfield only allowed in static bodies", ""},
      {"not resting on its support", panda_with(kTable + free_box("o", "0.5 0 0.04")),
       "does not rest on a plane at the nominal pose", ""},
      {"not resting on the named support",
       panda_with(kTable + R"(<geom name="shelf" type="plane" pos="0 0 0.3" size="1 1 1"/>)" +
                  free_box("o", "0.5 0 0.03")),
       "does not rest on its support 'shelf'", "object: {support: shelf}\n"},
      {"a mesh of three points",
       panda_with(kTable + R"(<body name="o" pos="0.5 0 0"><freejoint/>)"
                           R"(<geom type="mesh" mesh="tri"/></body>)",
                  R"(<asset><mesh name="tri" vertex="0 0 0 0.05 0 0 0 0.05 0"/></asset>)"),
       "at least 4", ""},
      {"out of the arm's reach", panda_with(kTable + free_box("o", "0.95 0 0.03")),
       "beyond the arm's reach", ""},
      {"too wide for the gripper in every direction", panda_with(kTable + kCrate),
       "the gripper cannot close on it in any direction", ""},
  };
  const fs::path log = dir / "log.jsonl";
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const fs::path scene = put(dir, "scene.xml", c.scene);
    std::vector<std::string> argv{TBE_SIM_EXE, "--scene", scene.string(), "--log", log.string()};
    if (!c.config.empty()) {
      argv.push_back("--config");
      argv.push_back(put(dir, "object.yaml", c.config).string());
    }
    const auto r = run_process(argv, "", 30, dir.string());
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_MESSAGE(r.err.find(c.mentions) != std::string::npos, r.err);
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(log));
    CHECK_FALSE(fs::exists(dir / "MUJOCO_LOG.TXT"));
  }
  // A config's object section: a word that is not a name, an unknown key.
  const fs::path scene = put(dir, "scene.xml", two);
  for (const auto& [yaml, mentions] : std::vector<std::pair<std::string, std::string>>{
           {"object: {body: [a]}\n", "'object.body' must be the name of a body"},
           {"object: {shape: box}\n", "'object.shape' is not an object key (body, support)"},
           {"object: second\n", "'object' must be a mapping"}}) {
    const auto r = run_process(
        {TBE_SIM_EXE, "--scene", scene.string(), "--config", put(dir, "o.yaml", yaml).string()}, "",
        30, dir.string());
    CAPTURE(yaml);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_MESSAGE(r.err.find(mentions) != std::string::npos, r.err);
  }
}

TEST_CASE("grasp: none localises an object the gripper cannot hold, and grasps nothing") {
  const fs::path dir = fresh_dir("tbe_test_object_no_grasp");
  const fs::path scene = put(dir, "crate.xml", panda_with(kTable + kCrate));
  const fs::path log = dir / "log.jsonl";
  const auto r = run_process({TBE_SIM_EXE, "--scene", scene.string(), "--config",
                              put(dir, "g.yaml", "grasp: none\n").string(), "--particles", "20",
                              "--candidates", "3", "--max-iterations", "2", "--log", log.string()},
                             "", 300);
  INFO(r.err);
  CHECK(r.status == 1);  // no success without a grasp
  CHECK(r.out.find("no grasp (grasp: none)") != std::string::npos);
  CHECK(r.out.find("2 iterations") != std::string::npos);  // the budget, whatever P(grasp) says
  std::istringstream lines(slurp(log));
  std::string line, last;
  int n = 0;
  while (std::getline(lines, line)) {
    last = line;
    ++n;
  }
  CHECK(n == 3);  // two iterations and the end record
  const auto end = nlohmann::json::parse(last)["grasp"];
  CHECK(end["lifted"] == false);
  CHECK(end["end"] == "");
  CHECK(end["replay"]["rows"].empty());
}

TEST_CASE("the config's object section picks one of two free bodies, the log names it") {
  const fs::path dir = fresh_dir("tbe_test_object_select");
  const fs::path scene = put(dir, "two.xml",
                             panda_with(kTable + free_box("first", "0.5 0.1 0.03") +
                                        free_box("second", "0.5 -0.15 0.03")));
  const fs::path cfg = put(dir, "o.yaml", "object: {body: second, support: top}\n");
  const fs::path log = dir / "log.jsonl";
  const auto r =
      run_process({TBE_SIM_EXE, "--scene", scene.string(), "--config", cfg.string(), "--particles",
                   "50", "--candidates", "2", "--max-iterations", "1", "--log", log.string()},
                  "", 300);
  INFO(r.err);
  REQUIRE(r.status <= 1);
  std::istringstream lines(slurp(log));
  std::string line;
  REQUIRE(std::getline(lines, line));
  const auto rec = nlohmann::json::parse(line);
  CHECK(rec["scene"]["object"]["body"] == "second");
  CHECK(rec["scene"]["object"]["support"] == "top");
  // The prior's two modes sit about the second body's nominal pose, y = -0.15 -+ 0.1.
  double mean_y = 0;
  for (const auto& p : rec["initial_belief"]) mean_y += p[1].get<double>() / 50;
  CHECK(mean_y < -0.08);
  CHECK(mean_y > -0.22);
}

TEST_CASE("the shipped object scenes run the main job and the log names the object's geoms" *
          doctest::test_suite("slow")) {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_object_main_job";
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct Shipped {
    std::string scene, body;
    std::vector<std::pair<std::string, std::string>> geoms;  // name, type
    std::string support;
  };
  for (const Shipped& s :
       std::vector<Shipped>{{"panda_box.xml", "box", {{"box_geom", "box"}}, "table"},
                            {"panda_cylinder.xml", "can", {{"can_shell", "cylinder"}}, "tabletop"},
                            {"panda_wedge.xml", "wedge", {{"wedge_hull", "mesh"}}, "worktop"},
                            {"panda_bottle.xml",
                             "bottle",
                             {{"bottle_belly", "cylinder"}, {"bottle_neck", "cylinder"}},
                             "counter"}}) {
    CAPTURE(s.scene);
    const fs::path log = dir / (s.body + ".jsonl");
    const auto r = run_process(
        {TBE_SIM_EXE, "--scene", (kScenes / s.scene).string(), "--particles", "20", "--candidates",
         "4", "--max-iterations", "2", "--seed", "2", "--log", log.string()},
        "", 600);
    INFO(r.err);
    REQUIRE(r.status <= 1);
    std::istringstream lines(slurp(log));
    std::string line;
    int n = 0;
    while (std::getline(lines, line)) {
      const auto o = nlohmann::json::parse(line)["scene"]["object"];
      CHECK(o["body"] == s.body);
      CHECK(o["support"] == s.support);
      REQUIRE(o["geoms"].size() == s.geoms.size());
      for (std::size_t g = 0; g < s.geoms.size(); ++g) {
        CHECK(o["geoms"][g]["name"] == s.geoms[g].first);
        CHECK(o["geoms"][g]["type"] == s.geoms[g].second);
      }
      ++n;
    }
    CHECK(n >= 2);  // an iteration and the grasp
  }
}
