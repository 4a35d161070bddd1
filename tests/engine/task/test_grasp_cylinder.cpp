// The object grasp's predicate against the truth on a standing cylinder: execute_grasp in
// MuJoCo (the simulated Panda, as `tbe_sim experiment grasp-tolerance` does for the box) on a
// scene built here from an MJCF string that includes scenes/panda.xml the way
// scenes/panda_box.xml does, the cylinder off the grasp's target on either side of the
// predicate's boundary.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <mujoco/mujoco.h>

#include "support/panda_paths.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/sim/simulated_episode.hpp"
#include "tbe/sim/simulated_panda.hpp"

using namespace tbe;
namespace fs = std::filesystem;

namespace {

// A 5 cm wide, 6 cm tall standing cylinder of 0.2 kg (the box's width, height and mass) on the
// box scene's table, collision="all". Today's scene index wants a body `box` with a box geom:
// a 1 cm cube inside the cylinder stands in for it (it touches nothing: a finger would have to
// be 2 cm deep in the cylinder).
const char* kCylinderScene = R"(<mujoco model="panda_cylinder">
  <include file="panda.xml"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" cone="elliptic"
          impratio="10"/>
  <size nconmax="50" njmax="200"/>
  <worldbody>
    <geom name="table" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05" contype="1"
          conaffinity="1" friction="1 0.005 0.0001"/>
    <body name="box" pos="0.5 0 0.03">
      <freejoint name="box_joint"/>
      <geom name="cylinder" type="cylinder" size="0.025 0.03" mass="0.2" contype="1"
            conaffinity="1" friction="1 0.005 0.0001"/>
      <geom name="box_geom" type="box" size="0.005 0.005 0.005" mass="0.001" contype="1"
            conaffinity="1"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0 -0.785 0 -2.356 0 1.571 0.785  0.04 0.04  0.5 0 0.0299 1 0 0 0"
         ctrl="0 0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
)";

PandaScene cylinder_scene() {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_grasp_cylinder";
  fs::create_directories(dir);
  fs::copy_file(fs::path(TBE_SCENE_DIR) / "panda.xml", dir / "panda.xml",
                fs::copy_options::overwrite_existing);
  std::ofstream(dir / "panda_cylinder.xml") << kCylinderScene;
  return PandaScene::load(dir / "panda_cylinder.xml");
}

// SimulatedPanda::box_lifted for the cylinder (it reads the stand-in cube): the body at least
// min_rise above its start, the cylinder touching a finger and nothing but the robot.
bool lifted_by_fingers(const SimulatedPanda& panda, const mjModel& m, const Pose& start,
                       double min_rise) {
  if (panda.true_box_pose().pos[2] - start.pos[2] < min_rise) return false;
  const int cyl = mj_name2id(&m, mjOBJ_GEOM, "cylinder");
  const int box = mj_name2id(&m, mjOBJ_BODY, "box");
  const mjData& d = panda.truth_data();
  bool finger = false;
  for (int i = 0; i < d.ncon; ++i) {
    const mjContact& c = d.contact[i];
    const int other = c.geom1 == cyl ? c.geom2 : c.geom2 == cyl ? c.geom1 : -1;
    if (other < 0 || m.geom_bodyid[other] == box) continue;
    const std::string body = mj_id2name(&m, mjOBJ_BODY, m.geom_bodyid[other]);
    if (body != "left_finger" && body != "right_finger") return false;
    finger = true;
  }
  return finger;
}

}  // namespace

TEST_CASE("object grasp: the predicate agrees with execute_grasp on a cylinder in MuJoCo") {
  const PandaScene scene = cylinder_scene();
  const kernels::ObjectShape cyl(
      {kernels::ObjectGeom{kernels::ShapeType::cylinder, {0.025, 0.03, 0}, {}, {1, 0, 0, 0}, {}}});
  const SimulatedEpisodeConfig cfg;
  const Pose target{{0.5, 0.0, 0.0299}, {1, 0, 0, 0}};
  // execute_grasp on the estimate is the object's grasp: the same tcp and hand yaw.
  const GraspTarget object = grasp_target(target, cyl, cfg.episode.grasp);
  const GraspTarget box = grasp_target(target, cfg.episode.grasp);
  for (int c = 0; c < 3; ++c) CHECK(object.position[c] == doctest::Approx(box.position[c]));
  CHECK(object.yaw == doctest::Approx(box.yaw));

  // Offsets of the cylinder from the target (m along world x, the closing line's normal; m
  // across, along world y, the closing direction; a turn, which a round footprint ignores) on
  // both sides of the predicted boundaries: 0.015 m across (a finger lands on it), pivot_offset
  // 0.007 m along. A grid in MuJoCo (yaw 0, 0.3, 0.5, 1): lifted across 0 to 14 mm, not at
  // 16 mm; along -12 to 6 mm, and at +9 mm in one yaw of four, not at +12 mm. Off towards the
  // robot it pivots against the hand and stays held: there the predicate is conservative.
  struct Offset {
    double along, across, yaw;
    bool lifts;
  };
  const Offset offsets[] = {
      {0.0, 0.0, 0.0, true},       {0.0, 0.012, 1.0, true},  {0.003, 0.0, 0.3, true},
      {-0.005, -0.008, 2.0, true}, {0.0, 0.018, 0.0, false}, {0.012, 0.0, 0.5, false},
      {0.012, -0.006, 0.0, false}, {0.035, 0.0, 0.0, false},
  };
  int k = 0;
  for (const Offset& o : offsets) {
    Pose truth = target;
    truth.pos[0] += o.along;
    truth.pos[1] += o.across;
    truth.quat = with_yaw(o.yaw, target.quat);
    const bool predicted = grasp_succeeds_on(target, truth, cyl, cfg.episode.grasp);
    SimulatedPanda panda(scene.model, cfg.robot, Rng(7).split(k++), scene.path.string());
    panda.reset(truth, home_state(scene).q);
    ControlLoop loop(panda, cfg.episode.loop, cfg.episode.world);
    const PandaScene model = with_timestep(scene, cfg.episode.world.time.planning_dt);
    const DataPtr d = make_data(*model.model, "test");
    const GraspOutcome end = execute_grasp(model, loop, target, cfg.episode, Rng(1), *d);
    const bool lifted = lifted_by_fingers(panda, *scene.model, truth, cfg.episode.grasp.min_rise);
    INFO("along ", o.along, " across ", o.across, " yaw ", o.yaw, ": ", to_string(end), ", lifted ",
         lifted, ", predicted ", predicted);
    CHECK(predicted == o.lifts);
    CHECK(lifted == o.lifts);
  }
}
