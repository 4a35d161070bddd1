// The robot by its names (issue 35) against the `tbe_sim` binary: the config's `robot:` section
// names the arm, the gripper, the tcp, the contact bodies and the home keyframe of the scene; a
// name the scene lacks or holds as another kind, and a section of the wrong shape, are exit 2 with
// one stderr line naming it (on the renamed Panda and on the 6-joint UR5e); the Panda with the
// section spelled out decides as without it; a Panda whose every name differs and whose links are
// longer, given only through the section, runs the main job and lifts the box; the 6-joint UR5e
// of tools/configs/ur5e.yaml runs the main job to a grasp, with the box and with the can.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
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

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

fs::path put(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// The Panda's names and the renamed robot's.
const std::map<std::string, std::string>& renames() {
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> r;
    for (int k = 0; k <= 7; ++k) r["link" + std::to_string(k)] = "seg" + std::to_string(k);
    for (int k = 1; k <= 7; ++k) {
      r["joint" + std::to_string(k)] = "axis_" + std::to_string(k);
      r["actuator" + std::to_string(k)] = "drive_" + std::to_string(k);
    }
    r["hand"] = "gripper_body";
    r["left_finger"] = "jaw_a";
    r["right_finger"] = "jaw_b";
    r["finger_joint1"] = "jaw_a_slide";
    r["finger_joint2"] = "jaw_b_slide";
    r["finger_actuator1"] = "jaw_a_servo";
    r["finger_actuator2"] = "jaw_b_servo";
    r["tcp"] = "tool_point";
    r["flange"] = "mount";
    r["home"] = "ready";
    r["panda_dq_max"] = "arm_speed";
    r["panda_ddq_max"] = "arm_accel";
    return r;
  }();
  return m;
}

// Every quoted value that is one of the Panda's names, or a geom <body>_c<k> of one, renamed.
std::string rename_all(const std::string& xml) {
  static const std::regex quoted("\"([A-Za-z0-9_]+)\"");
  static const std::regex geom("([A-Za-z_]+[0-9]?)_c([0-9])");
  std::string out;
  auto it = std::sregex_iterator(xml.begin(), xml.end(), quoted);
  std::size_t last = 0;
  for (; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    std::string v = m[1].str();
    std::smatch g;
    if (const auto f = renames().find(v); f != renames().end()) {
      v = f->second;
    } else if (std::regex_match(v, g, geom) && renames().count(g[1].str()) != 0) {
      v = renames().at(g[1].str()) + "_c" + g[2].str();
    }
    out += xml.substr(last, static_cast<std::size_t>(m.position(0)) - last) + "\"" + v + "\"";
    last = static_cast<std::size_t>(m.position(0) + m.length(0));
  }
  return out + xml.substr(last);
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  REQUIRE(at != std::string::npos);
  REQUIRE(s.find(from, at + 1) == std::string::npos);
  return s.replace(at, from.size(), to);
}

// scenes/panda_box.xml with every name of the robot changed (bodies, joints, actuators, geoms,
// sites, the keyframe, the custom numerics) and links 1, 3 and 5 placed 1.1 times as far from
// their parents as the Panda's: arm.xml and world.xml in `dir`; returns world.xml.
fs::path renamed_longer_panda(const fs::path& dir) {
  std::string arm = slurp(kScenes / "panda.xml");
  arm = replace_once(arm, "pos=\"0 0 0.333\"", "pos=\"0 0 0.3663\"");
  arm = replace_once(arm, "pos=\"0 -0.316 0\"", "pos=\"0 -0.3476 0\"");
  arm = replace_once(arm, "pos=\"-0.0825 0.384 0\"", "pos=\"-0.0825 0.4224 0\"");
  put(dir, "arm.xml", rename_all(arm));
  const std::string world =
      replace_once(slurp(kScenes / "panda_box.xml"), "file=\"panda.xml\"", "file=\"arm.xml\"");
  return put(dir, "world.xml", rename_all(world));
}

// The renamed robot's section.
const std::string kRenamedRobot =
    "robot:\n"
    "  arm_joints: [axis_1, axis_2, axis_3, axis_4, axis_5, axis_6, axis_7]\n"
    "  arm_actuators: [drive_1, drive_2, drive_3, drive_4, drive_5, drive_6, drive_7]\n"
    "  finger_joints: [jaw_a_slide, jaw_b_slide]\n"
    "  finger_actuators: [jaw_a_servo, jaw_b_servo]\n"
    "  tcp_site: tool_point\n"
    "  contact_bodies: [seg5, seg6, seg7, gripper_body, jaw_a, jaw_b]\n"
    "  home_keyframe: ready\n";

// tools/configs/ur5e.yaml (the UR5e's section) with the line starting `  key:` replaced by `line`.
std::string ur5e_with(const std::string& key, const std::string& line) {
  std::istringstream in(slurp(fs::path(TBE_SOURCE_DIR) / "tools" / "configs" / "ur5e.yaml"));
  std::string out, l;
  while (std::getline(in, l)) out += (l.rfind("  " + key + ":", 0) == 0 ? line : l) + "\n";
  return out;
}

// The Panda's own names and numbers, spelled out.
const std::string kPandaRobot =
    "robot:\n"
    "  arm_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]\n"
    "  arm_actuators: [actuator1, actuator2, actuator3, actuator4, actuator5, actuator6, "
    "actuator7]\n"
    "  finger_joints: [finger_joint1, finger_joint2]\n"
    "  finger_actuators: [finger_actuator1, finger_actuator2]\n"
    "  tcp_site: tcp\n"
    "  contact_bodies: [link5, link6, link7, hand, left_finger, right_finger]\n"
    "  sensing_joints: 5\n"
    "  home_keyframe: home\n"
    "  velocity_limits: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]\n"
    "  acceleration_limits: [15, 7.5, 10, 12.5, 15, 20, 20]\n"
    "  stiffness: [600, 600, 600, 600, 250, 150, 50]\n"
    "  damping: [50, 50, 50, 50, 30, 25, 15]\n"
    "  grasp_stiffness: [300, 300, 300, 300, 125, 75, 25]\n"
    "  grasp_damping: [35, 35, 35, 35, 21, 18, 11]\n";

}  // namespace

TEST_CASE("the renamed scene holds none of the Panda's robot names") {
  const fs::path dir = fresh_dir("tbe_test_robot_renamed_names");
  const fs::path scene = renamed_longer_panda(dir);
  const std::string world = slurp(scene) + slurp(dir / "arm.xml");
  for (const auto& [panda, renamed] : renames()) {
    CAPTURE(panda);
    CHECK(world.find("\"" + panda + "\"") == std::string::npos);
    CHECK(world.find("\"" + renamed + "\"") != std::string::npos);
  }
  CHECK(world.find("\"seg5_c1\"") != std::string::npos);  // geoms follow their bodies
  CHECK(world.find("\"link5_c1\"") == std::string::npos);
  // Without the section, the scene has no Panda: exit 2 naming the first missing name.
  const auto r =
      run_process({TBE_SIM_EXE, "--scene", (dir / "world.xml").string()}, "", 30, dir.string());
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK_MESSAGE(r.err.find("robot.arm_joints 'joint1' is missing") != std::string::npos, r.err);
}

TEST_CASE("bad robot sections: exit 2, one stderr line naming the key or the name, no log") {
  const fs::path dir = fresh_dir("tbe_test_robot_bad");
  const fs::path scene = renamed_longer_panda(dir);
  const fs::path log = dir / "log.jsonl";
  // A line of kRenamedRobot replaced, or one more line.
  const auto with = [](const std::string& from, const std::string& to) {
    std::string s = kRenamedRobot;
    if (from.empty()) return s + to;
    return replace_once(s, from, to);
  };
  // The first six joints and drives, with `more` lines.
  const auto six_joints = [&with](const std::string& more) {
    return replace_once(with("[axis_1, axis_2, axis_3, axis_4, axis_5, axis_6, axis_7]",
                             "[axis_1, axis_2, axis_3, axis_4, axis_5, axis_6]"),
                        "drive_6, drive_7]", "drive_6]") +
           more;
  };
  const std::string six_lists =
      "  velocity_limits: [2, 2, 2, 2, 2, 2]\n"
      "  acceleration_limits: [9, 9, 9, 9, 9, 9]\n"
      "  stiffness: [600, 600, 600, 600, 250, 150]\n"
      "  damping: [50, 50, 50, 50, 30, 25]\n"
      "  grasp_stiffness: [300, 300, 300, 300, 125, 75]\n"
      "  grasp_damping: [35, 35, 35, 35, 21, 18]\n";
  struct Case {
    std::string yaml;
    std::string mentions;
    fs::path scene_file = {};  // the renamed Panda when empty
  };
  const fs::path ur5e = kScenes / "ur5e_box.xml";
  const std::vector<Case> cases = {
      {with("axis_7]", "axis_8]"), "robot.arm_joints 'axis_8' is missing"},
      {with("axis_1,", "jaw_a_slide,"), "robot.arm_joints 'jaw_a_slide' is not a hinge"},
      {replace_once(with("axis_1, axis_2,", "axis_2, axis_1,"), "drive_1, drive_2,",
                    "drive_2, drive_1,"),
       "robot.arm_joints 'axis_1' is not below 'axis_2' (list them base to tip)"},
      {with("[axis_1, axis_2, axis_3, axis_4, axis_5, axis_6, axis_7]",
            "[axis_1, axis_2, axis_3, axis_4, axis_5, axis_6]"),
       "'robot.arm_actuators' must name 6 items (it names 7)"},
      {with("[axis_1, axis_2, axis_3, axis_4, axis_5, axis_6, axis_7]", "[axis_1, axis_2]"),
       "must name the arm's 6 or 7 hinge joints, base to tip (it names 2)"},
      // Six of the Panda's seven joints: the lists must be six long, and the seventh joint, which
      // would swing free, is refused.
      {six_joints(""),
       "'robot.velocity_limits' must hold 6 numbers, one per arm joint (it holds 7)"},
      {six_joints(six_lists + "  sensing_joints: 7\n"), "'robot.sensing_joints' must be in [1, 6]"},
      {six_joints(six_lists), "robot.arm_joints does not list joint 'axis_7', which moves the tcp"},
      {with("drive_1,", "drive_2,"), "'robot.arm_actuators' names 'drive_2' twice"},
      {with("drive_7]", "jaw_a_servo]"),
       "robot.arm_actuators 'jaw_a_servo' does not drive joint 'axis_7'"},
      {with("drive_5, drive_6, drive_7]", "drive_5, drive_6]"),
       "'robot.arm_actuators' must name 7 items"},
      {with("[jaw_a_slide, jaw_b_slide]", "[jaw_a_slide, axis_7]"),
       "robot.finger_joints 'axis_7' is not a slide"},
      {with("[jaw_a_servo, jaw_b_servo]", "[jaw_b_servo, jaw_a_servo]"),
       "robot.finger_actuators 'jaw_b_servo' does not drive joint 'jaw_a_slide'"},
      {with("[jaw_a_servo, jaw_b_servo]", "[jaw_a_servo, nope]"),
       "robot.finger_actuators 'nope' is missing"},
      {with("tool_point", "tcp"), "robot.tcp_site 'tcp' is missing"},
      {with("gripper_body, jaw_a", "box, jaw_a"), "robot.contact_bodies 'box' is not on the robot"},
      {with("seg7,", "link7,"), "robot.contact_bodies 'link7' is missing"},
      {with("ready", "start"), "robot.home_keyframe 'start' is missing"},
      {with("", "  sensing_joints: 8\n"),
       "'robot.sensing_joints' must be in [1, 7] (the arm's joint count)"},
      {with("", "  sensing_joints: 0\n"), "'robot.sensing_joints' must be a whole number >= 1"},
      {with("", "  velocity_limits: [1, 1, 1]\n"),
       "'robot.velocity_limits' must hold 7 numbers, one per arm joint"},
      {with("", "  acceleration_limits: [1, 1, 1, 1, 1, 1, 0]\n"),
       "'robot.acceleration_limits' must hold finite numbers > 0"},
      {with("", "  stiffness: [1, 1, 1, 1, 1, 1, -1]\n"),
       "'robot.stiffness' must hold finite numbers >= 0"},
      {with("", "  damping: [a, 1, 1, 1, 1, 1, 1]\n"), "'robot.damping' must be a list of numbers"},
      {with("", "  arm: x\n"), "'robot.arm' is not a robot key"},
      {"robot: panda\n", "'robot' must be a mapping"},
      // The 6-joint UR5e (tools/configs/ur5e.yaml): the Panda's names, lists of the wrong
      // length, K above its 6 joints, joints and actuators that do not match.
      {"particles: 20\n", "robot.arm_joints 'joint7' is missing", ur5e},
      {ur5e_with("arm_joints", "  arm_joints: [joint1, joint2, joint3, joint4, joint5]"),
       "'robot.arm_joints' must name the arm's 6 or 7 hinge joints, base to tip (it names 5)",
       ur5e},
      {ur5e_with("arm_actuators",
                 "  arm_actuators: [actuator1, actuator2, actuator3, actuator4, actuator5]"),
       "'robot.arm_actuators' must name 6 items (it names 5)", ur5e},
      {ur5e_with("velocity_limits", "  velocity_limits: [3, 3, 3, 3, 3, 3, 3]"),
       "'robot.velocity_limits' must hold 6 numbers, one per arm joint (it holds 7)", ur5e},
      {ur5e_with("grasp_damping", "  grasp_damping: [1, 1, 1, 1, 1]"),
       "'robot.grasp_damping' must hold 6 numbers, one per arm joint (it holds 5)", ur5e},
      {ur5e_with("sensing_joints", "  sensing_joints: 7"),
       "'robot.sensing_joints' must be in [1, 6] (the arm's joint count)", ur5e},
      {ur5e_with("arm_joints", "  arm_joints: [joint1, joint2, joint3, joint4, joint6, joint5]"),
       "robot.arm_actuators 'actuator5' does not drive joint 'joint6'", ur5e},
  };
  for (const Case& c : cases) {
    CAPTURE(c.yaml);
    const fs::path& world = c.scene_file.empty() ? scene : c.scene_file;
    const auto r = run_process({TBE_SIM_EXE, "--scene", world.string(), "--config",
                                put(dir, "robot.yaml", c.yaml).string(), "--log", log.string()},
                               "", 30, dir.string());
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_MESSAGE(r.err.find(c.mentions) != std::string::npos, r.err);
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(log));
  }
}

TEST_CASE("the Panda with its robot section spelled out decides as without it, bit for bit") {
  const fs::path dir = fresh_dir("tbe_test_robot_default");
  const fs::path scene = kScenes / "panda_box.xml";
  std::vector<std::string> logs;
  for (const std::string& yaml :
       {std::string("particles: 30\n"), "particles: 30\n" + kPandaRobot}) {
    const fs::path log = dir / ("log" + std::to_string(logs.size()) + ".jsonl");
    const auto r = run_process(
        {TBE_SIM_EXE, "--scene", scene.string(), "--config", put(dir, "c.yaml", yaml).string(),
         "--seed", "3", "--candidates", "6", "--max-iterations", "3", "--log", log.string()},
        "", 300);
    INFO(r.err);
    REQUIRE(r.status <= 1);
    logs.push_back(slurp(log));
  }
  REQUIRE_FALSE(logs[0].empty());
  CHECK(logs[0] == logs[1]);
  // The log's scene block records the robot.
  std::istringstream lines(logs[0]);
  std::string line;
  REQUIRE(std::getline(lines, line));
  const auto robot = nlohmann::json::parse(line)["scene"]["robot"];
  CHECK(robot["arm_joints"][0] == "joint1");
  CHECK(robot["tcp_site"] == "tcp");
  CHECK(robot["sensing_joints"] == 5);
  CHECK(robot["stiffness"][6] == 50);
}

TEST_CASE("a renamed Panda with longer links, named by its robot section, lifts the box") {
  const fs::path dir = fresh_dir("tbe_test_robot_renamed");
  const fs::path scene = renamed_longer_panda(dir);
  const fs::path log = dir / "log.jsonl";
  const auto r = run_process({TBE_SIM_EXE, "--scene", scene.string(), "--config",
                              put(dir, "robot.yaml", kRenamedRobot).string(), "--particles", "100",
                              "--candidates", "20", "--seed", "1", "--json", "--log", log.string()},
                             "", 600);
  INFO(r.err);
  REQUIRE(r.status == 0);  // lifted
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["success"] == true);
  std::istringstream lines(slurp(log));
  std::string line;
  REQUIRE(std::getline(lines, line));
  const auto robot = nlohmann::json::parse(line)["scene"]["robot"];
  CHECK(robot["arm_joints"][6] == "axis_7");
  CHECK(robot["contact_bodies"][3] == "gripper_body");
  CHECK(robot["home_keyframe"] == "ready");
}

TEST_CASE("the 6-joint UR5e, named by tools/configs/ur5e.yaml, runs the main job to a grasp") {
  const fs::path dir = fresh_dir("tbe_test_robot_ur5e");
  const fs::path config = fs::path(TBE_SOURCE_DIR) / "tools" / "configs" / "ur5e.yaml";
  for (const std::string scene : {"ur5e_box.xml", "ur5e_cylinder.xml"}) {
    CAPTURE(scene);
    const fs::path log = dir / (scene + ".jsonl");
    const auto r = run_process({TBE_SIM_EXE, "--scene", (kScenes / scene).string(), "--config",
                                config.string(), "--particles", "20", "--candidates", "4",
                                "--max-iterations", "2", "--seed", "2", "--log", log.string()},
                               "", 600);
    INFO(r.err);
    REQUIRE(r.status <= 1);  // 0 lifted, 1 not
    CHECK(r.out.find("grasp at x") != std::string::npos);
    std::istringstream lines(slurp(log));
    std::string line, last;
    REQUIRE(std::getline(lines, line));
    const auto robot = nlohmann::json::parse(line)["scene"]["robot"];
    CHECK(robot["arm_joints"].size() == 6);
    CHECK(robot["arm_joints"][5] == "joint6");
    // The truth trace keeps 7 joint columns; the seventh (padding) is 0.
    const auto replay = nlohmann::json::parse(line)["replay"];
    REQUIRE_FALSE(replay["rows"].empty());
    CHECK(replay["rows"][0][7] == 0.0);
    while (std::getline(lines, line)) last = line;
    CHECK(nlohmann::json::parse(last).contains("grasp"));
  }
}
