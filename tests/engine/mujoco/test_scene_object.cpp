// The object read from a scene (issue 34, mujoco/scene_object.hpp): the default box keeps its
// values and indices, the shipped scenes of other objects are read as written, and each bad scene
// is a one-line SceneError naming the problem. Scenes are written into a temporary directory and
// include a copy of scenes/panda.xml.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace fs = std::filesystem;
using tbe::kernels::ShapeType;

namespace {

const fs::path kScenes = TBE_SCENE_DIR;

// A scene of the Panda and `world` (worldbody children), with `extra` before the worldbody; it
// includes panda.xml, copied beside it.
std::string panda_with(const std::string& world, const std::string& extra = "") {
  return "<mujoco><include file=\"panda.xml\"/>" + extra + "<worldbody>" + world +
         "</worldbody></mujoco>";
}

const std::string kTable = R"(<geom name="top" type="plane" size="0.6 0.6 0.05"/>)";

// A body on a free joint named `name` with a box of half height 0.03 at (x, y, z).
std::string free_box(const std::string& name, double x, double y, double z) {
  return "<body name=\"" + name + "\" pos=\"" + std::to_string(x) + " " + std::to_string(y) + " " +
         std::to_string(z) +
         "\"><freejoint/><geom type=\"box\" size=\"0.02 0.02 0.03\" mass=\"0.1\"/></body>";
}

tbe::PandaScene load_text(const std::string& name, const std::string& xml,
                          const tbe::ObjectSelection& sel = {}) {
  // A directory of its own per scene: test cases run in parallel, and a copy of panda.xml being
  // rewritten while another case's load reads it would be read as empty.
  const fs::path dir =
      fs::temp_directory_path() / ("tbe_test_scene_object_" + fs::path(name).stem().string());
  fs::create_directories(dir);
  fs::copy_file(kScenes / "panda.xml", dir / "panda.xml", fs::copy_options::overwrite_existing);
  const fs::path p = dir / name;
  std::ofstream(p) << xml;
  return tbe::PandaScene::load(p, sel);
}

// The SceneError of loading the scene, "" if it loads.
std::string error_of(const std::string& name, const std::string& xml,
                     const tbe::ObjectSelection& sel = {}) {
  try {
    load_text(name, xml, sel);
  } catch (const tbe::SceneError& e) {
    return e.what();
  }
  return "";
}

// The SceneError of indexing a model (a copy of the scene's, changed by `change`).
template <class Change>
std::string index_error_of(const tbe::PandaScene& s, Change change) {
  mjModel* m = mj_copyModel(nullptr, s.model.get());
  change(*m);
  std::string what;
  try {
    tbe::index_panda_scene(*m, "changed");
  } catch (const tbe::SceneError& e) {
    what = e.what();
  }
  mj_deleteModel(m);
  return what;
}

void check_one_line(const std::string& what, const std::string& mentions) {
  INFO(what);
  CHECK(what.find('\n') == std::string::npos);
  CHECK(what.find(mentions) != std::string::npos);
}

}  // namespace

TEST_CASE("the default box scene's object: its body, geom, indices and values as before") {
  const auto s = tbe::PandaScene::load(kScenes / "panda_box.xml");
  const mjModel& m = *s.model;
  const tbe::SceneObject& o = s.index.object;
  CHECK(o.body == mj_name2id(&m, mjOBJ_BODY, "box"));
  CHECK(o.joint == mj_name2id(&m, mjOBJ_JOINT, "box_joint"));
  CHECK(o.qpos == 9);  // after the 7 arm and 2 finger joints
  CHECK(o.dof == 9);
  REQUIRE(o.geoms.size() == 1);
  CHECK(o.geoms[0] == mj_name2id(&m, mjOBJ_GEOM, "box_geom"));
  CHECK(o.support_geom == mj_name2id(&m, mjOBJ_GEOM, "table"));
  CHECK(o.body_name == "box");
  CHECK(o.geom_names == std::vector<std::string>{"box_geom"});
  CHECK(o.support_name == "table");
  CHECK(o.is_box());
  CHECK(o.shape->box_half_size() == std::array<double, 3>{0.05, 0.025, 0.03});
  CHECK(o.bound_half == std::array<double, 3>{0.05, 0.025, 0.03});
  CHECK(o.bound_centre == std::array<double, 3>{0, 0, 0});
  CHECK(o.nominal.pos == std::array<double, 3>{0.5, 0, 0.029892});
  CHECK(o.nominal.quat == std::array<double, 4>{1, 0, 0, 0});
  int marked = 0;
  for (int g = 0; g < m.ngeom; ++g) marked += o.is_geom[static_cast<std::size_t>(g)];
  CHECK(marked == 1);
  CHECK(o.is_geom[static_cast<std::size_t>(o.geoms[0])] == 1);
}

TEST_CASE("the shipped scenes of other objects: found by their free joint, any names") {
  SUBCASE("a standing cylinder") {
    const auto s = tbe::PandaScene::load(kScenes / "panda_cylinder.xml");
    const tbe::SceneObject& o = s.index.object;
    CHECK(o.body_name == "can");
    CHECK(o.support_name == "tabletop");
    REQUIRE(o.shape->geoms().size() == 1);
    CHECK(o.shape->geoms()[0].type == ShapeType::cylinder);
    CHECK_FALSE(o.is_box());
    CHECK(o.bound_half[0] == doctest::Approx(0.025));
    CHECK(o.bound_half[1] == doctest::Approx(0.025));
    CHECK(o.bound_half[2] == doctest::Approx(0.05));
    CHECK(o.nominal.pos[2] == doctest::Approx(0.049858));
  }
  SUBCASE("a convex mesh: the wedge, its points from mesh_vert") {
    const auto s = tbe::PandaScene::load(kScenes / "panda_wedge.xml");
    const tbe::SceneObject& o = s.index.object;
    CHECK(o.body_name == "wedge");
    CHECK(o.support_name == "worktop");
    REQUIRE(o.shape->geoms().size() == 1);
    const auto& g = o.shape->geoms()[0];
    CHECK(g.type == ShapeType::convex);
    CHECK(g.vertices.size() >= 18);  // MuJoCo keeps an OBJ's corners once per face
    CHECK(o.shape->hulls()[0].vertices.size() == 18);  // the hull: the wedge's six
    // The bound is the wedge's 0.10 x 0.05 x 0.06 box about the body origin, whatever frame
    // MuJoCo gave the mesh (it centres it on its centroid and turns it to its principal axes).
    for (std::size_t k = 0; k < 3; ++k) {
      CHECK(o.bound_half[k] == doctest::Approx(std::array{0.05, 0.025, 0.03}[k]).epsilon(1e-6));
      CHECK(std::abs(o.bound_centre[k]) < 1e-6);
    }
  }
  SUBCASE("two geoms: the bottle") {
    const auto s = tbe::PandaScene::load(kScenes / "panda_bottle.xml");
    const tbe::SceneObject& o = s.index.object;
    CHECK(o.body_name == "bottle");
    CHECK(o.support_name == "counter");
    CHECK(o.geom_names == std::vector<std::string>{"bottle_belly", "bottle_neck"});
    CHECK(o.bound_half[2] == doctest::Approx(0.08));  // z from -0.05 to 0.11
    CHECK(o.bound_centre[2] == doctest::Approx(0.03));
    CHECK(o.bound_half[0] == doctest::Approx(0.03));
  }
}

TEST_CASE("object and support named by the selection, which several free bodies need") {
  const std::string two =
      panda_with(kTable + free_box("first", 0.5, 0.1, 0.03) + free_box("second", 0.5, -0.1, 0.03));
  check_one_line(error_of("two.xml", two), "2 bodies on free joints ('first', 'second')");
  check_one_line(error_of("two.xml", two), "object: {body: NAME}");
  const auto s = load_text("two.xml", two, {"second", ""});
  CHECK(s.index.object.body_name == "second");
  CHECK(s.index.object.nominal.pos[1] == doctest::Approx(-0.1));
  check_one_line(error_of("two.xml", two, {"third", ""}), "object.body 'third' is not a body");
  check_one_line(error_of("two.xml", two, {"link3", ""}), "'link3' is not on a free joint");
  // The support named: a plane it rests on, or the error.
  const std::string planes =
      panda_with(kTable + R"(<geom name="shelf" type="plane" pos="0 0 0.3" size="0.2 0.2 0.05"/>)" +
                 free_box("o", 0.5, 0, 0.03));
  CHECK(load_text("planes.xml", planes).index.object.support_name == "top");
  check_one_line(error_of("planes.xml", planes, {"", "shelf"}),
                 "does not rest on its support 'shelf' at the nominal pose");
  check_one_line(error_of("planes.xml", planes, {"", "link1_c0"}), "'link1_c0' is not a plane");
  check_one_line(error_of("planes.xml", planes, {"", "nowhere"}), "'nowhere' is not a geom");
}

TEST_CASE("bad scenes: one line naming the problem") {
  check_one_line(error_of("none.xml", panda_with(kTable)), "no body on a free joint");
  // Floating 5 mm above the table, and sunk 5 mm into it.
  check_one_line(error_of("float.xml", panda_with(kTable + free_box("o", 0.5, 0, 0.035))),
                 "does not rest on a plane at the nominal pose (its lowest point is 5 mm above");
  check_one_line(error_of("sunk.xml", panda_with(kTable + free_box("o", 0.5, 0, 0.025))),
                 "5 mm below");
  check_one_line(error_of("far.xml", panda_with(kTable + free_box("o", 0.9, 0.1, 0.03))),
                 "beyond the arm's reach (0.855 m)");
  check_one_line(error_of("noplane.xml", panda_with(free_box("o", 0.5, 0, 0.03))),
                 "no plane geom for the object to rest on");
  check_one_line(
      error_of("tilted.xml",
               panda_with(std::string(R"(<geom name="ramp" type="plane" euler="0.3 0 0" )") +
                          R"(size="1 1 0.1"/><body name="o" pos="0.5 -0.008866 0.02866" )" +
                          R"(euler="0.3 0 0"><freejoint/>)" +
                          R"(<geom type="box" size="0.02 0.02 0.03"/></body>)")),
      "'ramp' is not horizontal");
  check_one_line(
      error_of(
          "upright.xml",
          panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03" euler="0 1.5707963267948966 0">)" +
                     R"(<freejoint/><geom type="box" size="0.03 0.02 0.02"/></body>)")),
      "body x axis is vertical");
  check_one_line(
      error_of("ghost.xml", panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03"><freejoint/>)" +
                                       R"(<geom type="box" size="0.02 0.02 0.03" contype="0" )" +
                                       R"(conaffinity="0" mass="0.1"/></body>)")),
      "has no collision geom");
  // MuJoCo itself refuses these two at compile time: a plane or height field on a moving body,
  // a mesh of fewer than 4 points; tbe's own checks stand behind it (below).
  check_one_line(
      error_of("plane.xml", panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03"><freejoint/>)" +
                                       R"(<geom type="box" size="0.02 0.02 0.03"/>)" +
                                       R"(<geom type="plane" size="0.1 0.1 0.1"/></body>)")),
      "plane and hfield only allowed in static bodies");
  check_one_line(
      error_of("hfield.xml", panda_with(kTable + R"(<body name="o" pos="0.5 0 0.03"><freejoint/>)" +
                                            R"(<geom type="box" size="0.02 0.02 0.03"/>)" +
                                            R"(<geom type="hfield" hfield="h"/></body>)",
                                        R"(<asset><hfield name="h" nrow="3" ncol="3" )"
                                        R"(size="0.05 0.05 0.01 0.01"/></asset>)")),
      "plane and hfield only allowed in static bodies");
  check_one_line(
      error_of("tri.xml", panda_with(kTable + R"(<body name="o" pos="0.5 0 0"><freejoint/>)" +
                                         R"(<geom type="mesh" mesh="tri"/></body>)",
                                     R"(<asset><mesh name="tri" )"
                                     R"(vertex="0 0 0 0.05 0 0 0 0.05 0"/></asset>)")),
      "at least 4");
}

TEST_CASE("tbe's own checks of the object's geoms, on a model changed after compiling") {
  const auto box = tbe::PandaScene::load(kScenes / "panda_box.xml");
  const int g = box.index.object.geoms[0];
  check_one_line(index_error_of(box, [g](mjModel& m) { m.geom_type[g] = mjGEOM_PLANE; }),
                 "geom 'box_geom' is a plane; an object's geoms must have a volume");
  check_one_line(index_error_of(box, [g](mjModel& m) { m.geom_type[g] = mjGEOM_HFIELD; }),
                 "geom 'box_geom' is a height field");
  const auto wedge = tbe::PandaScene::load(kScenes / "panda_wedge.xml");
  const int w = wedge.index.object.geoms[0];
  check_one_line(index_error_of(wedge, [w](mjModel& m) { m.mesh_vertnum[m.geom_dataid[w]] = 3; }),
                 "geom 'wedge_hull' is a mesh of 3 points; a mesh needs at least 4");
  // Four points in one plane: the shape refuses them (kernels::ObjectShape), named.
  check_one_line(index_error_of(wedge,
                                [w](mjModel& m) {
                                  float* v = m.mesh_vert + 3 * m.mesh_vertadr[m.geom_dataid[w]];
                                  for (int k = 0; k < m.mesh_vertnum[m.geom_dataid[w]]; ++k) {
                                    v[3 * k + 2] = 0;
                                  }
                                }),
                 "object 'wedge'");
}
