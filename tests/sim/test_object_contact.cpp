// Contact with an object of several geoms counts through every one of them (issue 34): the bottle
// of scenes/panda_bottle.xml placed with its neck (its second geom) in a finger and its belly
// clear of the robot is touched for the simulated robot, for the rollouts' contact flag and
// touch status, and for the distance kernel; 5 cm lower, all of it clear, it is not.
#include <doctest/doctest.h>

#include <array>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_panda.hpp"

namespace {

// The bottle's body pose with its neck's top 5 mm into the left finger's geom (its centre at the
// finger's centre in x and y) at the home pose, raised by `lift`.
tbe::Pose neck_in_finger(const tbe::PandaScene& s, double lift) {
  const mjModel& m = *s.model;
  const tbe::DataPtr d = tbe::make_data(m);
  std::copy_n(m.key_qpos + s.index.home_key * m.nq, m.nq, d->qpos);
  mj_kinematics(&m, d.get());
  const int finger = mj_name2id(&m, mjOBJ_GEOM, "left_finger_c0");
  const int neck = mj_name2id(&m, mjOBJ_GEOM, "bottle_neck");
  const double* f = d->geom_xpos + 3 * finger;
  const double top = m.geom_pos[3 * neck + 2] + m.geom_size[3 * neck + 1];  // in the body frame
  return {{f[0], f[1], f[2] - top + 0.005 + lift}, {1, 0, 0, 0}};
}

}  // namespace

TEST_CASE("object contact: every geom of the object counts, the second one too") {
  const auto scene = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_bottle.xml");
  REQUIRE(scene.index.object.geoms.size() == 2);
  const tbe::JointState home = tbe::home_state(scene);
  tbe::JointTrajectory hold;
  hold.dt = scene.model->opt.timestep;
  for (int k = 0; k < 5; ++k) {
    hold.q.insert(hold.q.end(), home.q.begin(), home.q.end());
    hold.dq.insert(hold.dq.end(), tbe::kMaxArmDof, 0.0);
  }
  tbe::RolloutPool pool(scene.model, 1);
  tbe::PandaRollouts rollouts(scene, pool);
  for (const double lift : {0.0, -0.05}) {
    CAPTURE(lift);
    const bool touching = lift == 0.0;
    const tbe::Pose pose = neck_in_finger(scene, lift);

    tbe::SimulatedPanda panda(scene.model, {}, tbe::Rng(1), "bottle", {});
    panda.reset(pose, home.q);
    CHECK(panda.robot_touches_box() == touching);

    const std::vector<tbe::PandaRolloutSpec> specs{{&hold, 0, home, pose}};
    tbe::PandaRolloutOptions opt;
    opt.sample_every = 1;
    tbe::PandaRolloutBuffers out;
    rollouts.run(specs, opt, out);
    REQUIRE(out.status[0].valid());
    CHECK(out.contact_at(0, 0) == touching);
    CHECK(out.status[0].touched == touching);
    CHECK((out.distance_at(0, 0) <= 0) == touching);
  }
}
