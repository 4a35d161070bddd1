// The scene loader: good models load, and every kind of bad input is a SceneError with a one-line
// message naming the file; nothing writes MUJOCO_LOG.TXT.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/guard.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace fs = std::filesystem;

namespace {

fs::path temp_file(const std::string& name, const std::string& content) {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_scene_loader";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << content;
  return p;
}

std::string error_of(const fs::path& p) {
  try {
    tbe::load_model(p);
  } catch (const tbe::SceneError& e) {
    return e.what();
  }
  return "";
}

const char* kTinyWorld = R"(<mujoco><worldbody>
  <body name="b"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
</worldbody></mujoco>)";

}  // namespace

TEST_CASE("a valid MJCF string loads and steps without warnings") {
  const auto m = tbe::load_model_from_string(kTinyWorld, "tiny");
  REQUIRE(m);
  const tbe::DataPtr d = tbe::make_data(*m);
  for (int i = 0; i < 100; ++i) tbe::guarded([&] { mj_step(m.get(), d.get()); });
  for (int w = 0; w < mjNWARNING; ++w) CHECK(d->warning[w].number == 0);
}

TEST_CASE("bad scene files are SceneErrors naming the file, on one line") {
  const std::string xml_nan = R"(<mujoco><worldbody>
    <body name="b" pos="0 nan 0"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
    </worldbody></mujoco>)";
  const std::string xml_inf = R"(<mujoco><worldbody>
    <body name="b"><freejoint/><geom type="sphere" size="inf"/></body></worldbody></mujoco>)";
  const fs::path dir = fs::temp_directory_path() / "tbe_test_scene_loader";
  fs::create_directories(dir);
  struct Case {
    fs::path path;
    std::string reason;
  };
  const Case cases[] = {
      {dir / "does_not_exist.xml", "no such file"},
      {dir, "is a directory"},
      {temp_file("truncated.xml", "<mujoco><worldbody><body name=\"b\">"), ""},
      {temp_file("not_xml.xml", "this is not xml at all"), ""},
      {temp_file("empty.xml", ""), ""},
      {temp_file("nan.xml", xml_nan), ""},
      {temp_file("inf.xml", xml_inf), ""},
      {temp_file("model.mjb", std::string("\x31\xd4\x00\x00rest", 8)), ".mjb"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.path);
    const std::string msg = error_of(c.path);
    REQUIRE(!msg.empty());
    CHECK(msg.find(c.path.string()) == 0);
    CHECK(msg.find('\n') == std::string::npos);
    if (!c.reason.empty()) CHECK(msg.find(c.reason) != std::string::npos);
  }
  CHECK(!fs::exists("MUJOCO_LOG.TXT"));
}

TEST_CASE("a scene without the Panda's names is rejected naming the missing one") {
  const fs::path p = temp_file("no_panda.xml", kTinyWorld);
  try {
    tbe::PandaScene::load(p);
    FAIL("expected a SceneError");
  } catch (const tbe::SceneError& e) {
    CHECK(std::string(e.what()).find("joint1") != std::string::npos);
  }
}

TEST_CASE("the shipped scenes load and index") {
  const fs::path dir = TBE_SCENE_DIR;
  const auto scene = tbe::PandaScene::load(dir / "panda_box.xml");
  const auto& ix = scene.index;
  CHECK(ix.hand_side_geoms.size() > 0);
  CHECK(ix.robot_geoms.size() >= ix.hand_side_geoms.size());
  CHECK(ix.object.geoms.front() >= 0);
  CHECK(ix.object.support_geom >= 0);
  CHECK(ix.home_key >= 0);
  for (int j = 0; j < tbe::kMaxArmDof; ++j)
    CHECK(ix.tau_max[j] == doctest::Approx(j < 4 ? 87 : 12));
  const auto planar = tbe::PlanarScene::load(dir / "planar_box.xml");
  CHECK(planar.index.probe_geom >= 0);
}
