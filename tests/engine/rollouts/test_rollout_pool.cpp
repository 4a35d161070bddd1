// RolloutPool and PandaRollouts: determinism across thread counts, reset hygiene, diverged
// rollouts as data, MuJoCo errors rethrown on the calling thread, the push physics, arm-only and
// resumed rollouts against full ones.
#include <doctest/doctest.h>

#include "support/panda_paths.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>
#include <oneapi/tbb/task_arena.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/guard.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/lazy_prediction.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/kernels/box_distance.hpp"

using tbe::test::cartesian_path;
using tbe::test::panda_scene;
using tbe::test::push_trajectory;

namespace {

using namespace tbe;

// A pendulum and a free box on a plane: small enough for the generic pool tests.
const char* kTinyWorld = R"(
<mujoco model="tiny">
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="arm" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
    </body>
    <body name="cube" pos="0.5 0 0.05">
      <freejoint/>
      <geom type="box" size="0.05 0.05 0.05" mass="0.5"/>
    </body>
  </worldbody>
  <actuator><motor joint="hinge" gear="1"/></actuator>
</mujoco>)";

const ModelPtr& tiny_model() {
  static const ModelPtr m = load_model_from_string(kTinyWorld, "tiny");
  return m;
}

// Runs `steps` steps of the tiny world from a state that depends on the index; returns the final
// qpos of every rollout, (count x nq).
std::vector<double> tiny_batch(RolloutPool& pool, std::size_t count, int steps) {
  const mjModel& m = pool.model();
  std::vector<double> out(count * static_cast<std::size_t>(m.nq));
  pool.for_each(count, [&](std::size_t i, std::size_t, mjData& d) {
    d.qvel[0] = 0.5 + 0.1 * static_cast<double>(i);
    for (int k = 0; k < steps; ++k) {
      const RolloutFailure f =
          step_checked(m, d, [&](mjData& dd) { dd.ctrl[0] = 0.2 * std::sin(dd.time); });
      REQUIRE(f == RolloutFailure::none);
    }
    std::copy(d.qpos, d.qpos + m.nq, out.begin() + static_cast<long>(i) * m.nq);
  });
  return out;
}

Pose box_at(double x, double y, double yaw = 0) {
  return {{x, y, 0.03}, with_yaw(yaw)};
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

bool same_outputs(const PandaRolloutBuffers& a, const PandaRolloutBuffers& b) {
  if (a.status.size() != b.status.size()) return false;
  for (std::size_t i = 0; i < a.status.size(); ++i) {
    if (a.status[i].failure != b.status[i].failure ||
        a.status[i].failed_step != b.status[i].failed_step ||
        a.status[i].end_step != b.status[i].end_step ||
        a.status[i].touched != b.status[i].touched) {
      return false;
    }
  }
  return same_bits(a.box_pose, b.box_pose) && same_bits(a.contact, b.contact) &&
         same_bits(a.distance, b.distance) && same_bits(a.robot_q, b.robot_q) &&
         same_bits(a.final_box_pose, b.final_box_pose) && same_bits(a.final_robot, b.final_robot);
}

// The Panda scene's rollouts on a pool of `threads`, and the push trajectory from its start.
struct PushWorld {
  explicit PushWorld(int threads)
      : pool(panda_scene().model, threads), ro(panda_scene(), pool), tr(push_trajectory(start)) {}
  RolloutPool pool;
  PandaRollouts ro;
  JointState start;
  const JointTrajectory& tr;
};

std::vector<PandaRolloutSpec> push_specs(std::size_t count) {
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  std::vector<PandaRolloutSpec> specs;
  for (std::size_t i = 0; i < count; ++i) {
    const double c = static_cast<double>(i);
    specs.push_back(
        {&tr, 0, start,
         box_at(0.48 + 0.01 * std::sin(c), 0.03 * std::cos(1.7 * c), 0.2 * std::sin(0.9 * c))});
    if (i % 3 == 2) specs.back().box.pos[1] += 0.2;  // out of the way: stops early untouched
    if (i % 3 == 2) specs.back().stop_if_untouched_at = 400;
  }
  return specs;
}

}  // namespace

TEST_CASE("rollout pool: slots follow the thread count, a host arena is used as given") {
  RolloutPool one(tiny_model(), 1);
  CHECK(one.slots() == 1);
  RolloutPool two(tiny_model(), 2);
  CHECK(two.slots() == 2);
  tbb::task_arena host(3);
  RolloutPool hosted(tiny_model(), host);
  CHECK(hosted.slots() == 3);
  CHECK(same_bits(tiny_batch(one, 9, 100), tiny_batch(hosted, 9, 100)));
  CHECK_THROWS_AS(RolloutPool(tiny_model(), -1), InputError);
  CHECK_THROWS_AS(RolloutPool(nullptr, 1), InputError);
}

TEST_CASE("rollout pool: tasks_per_slot counts the last batch's bodies by slot") {
  RolloutPool pool(tiny_model(), 4);
  const auto total = [&] {
    const auto t = pool.tasks_per_slot();
    return std::accumulate(t.begin(), t.end(), std::size_t{0});
  };
  CHECK(pool.tasks_per_slot().size() == 4);
  CHECK(total() == 0);
  tiny_batch(pool, 37, 50);
  CHECK(total() == 37);
  std::vector<std::size_t> seen(pool.slots(), 0);
  pool.for_each(23, [&](std::size_t, std::size_t slot, mjData&) { ++seen[slot]; });
  CHECK(total() == 23);  // the last batch only
  CHECK(std::equal(seen.begin(), seen.end(), pool.tasks_per_slot().begin()));
  RolloutPool one(tiny_model(), 1);
  tiny_batch(one, 9, 50);
  REQUIRE(one.tasks_per_slot().size() == 1);
  CHECK(one.tasks_per_slot()[0] == 9);
}

TEST_CASE("rollout pool: results by index are identical for 1, 2 and 4 threads") {
  RolloutPool p1(tiny_model(), 1), p2(tiny_model(), 2), p4(tiny_model(), 4);
  const auto a = tiny_batch(p1, 37, 200);
  CHECK(same_bits(a, tiny_batch(p2, 37, 200)));
  CHECK(same_bits(a, tiny_batch(p4, 37, 200)));
  CHECK(same_bits(a, tiny_batch(p4, 37, 200)));
}

TEST_CASE("rollout pool: a rollout does not inherit anything from what its slot ran before") {
  RolloutPool fresh(tiny_model(), 1), used(tiny_model(), 1);
  const auto expected = tiny_batch(fresh, 3, 300);
  const mjModel& m = used.model();
  // Leave every piece of hidden state dirty.
  used.for_each(2, [&](std::size_t, std::size_t, mjData& d) {
    for (int k = 0; k < 50; ++k) REQUIRE(step_checked(m, d) == RolloutFailure::none);
    std::fill(d.qacc_warmstart, d.qacc_warmstart + m.nv, 123.0);
    std::fill(d.ctrl, d.ctrl + m.nu, 5.0);
    std::fill(d.qfrc_applied, d.qfrc_applied + m.nv, 7.0);
    std::fill(d.xfrc_applied, d.xfrc_applied + 6 * m.nbody, -3.0);
    d.time = 42.0;
    d.warning[mjWARN_BADQACC].number = 3;
    d.qvel[0] = 9.0;
  });
  used.for_each(1, [&](std::size_t, std::size_t, mjData& d) {
    CHECK(d.time == 0.0);
    CHECK(d.qacc_warmstart[0] == 0.0);
    CHECK(d.ctrl[0] == 0.0);
    CHECK(d.qfrc_applied[0] == 0.0);
    CHECK(d.xfrc_applied[6] == 0.0);
    CHECK(d.warning[mjWARN_BADQACC].number == 0);
    CHECK(d.qvel[0] == 0.0);
    CHECK(d.qpos[0] == m.qpos0[0]);
  });
  CHECK(same_bits(expected, tiny_batch(used, 3, 300)));
}

TEST_CASE("step_checked: a huge velocity or a NaN control is a failure with its reason") {
  RolloutPool pool(tiny_model(), 2);
  const mjModel& m = pool.model();
  std::vector<RolloutFailure> f(4, RolloutFailure::none);
  pool.for_each(4, [&](std::size_t i, std::size_t, mjData& d) {
    if (i == 1) d.qvel[0] = 1e12;
    for (int k = 0; k < 20 && f[i] == RolloutFailure::none; ++k) {
      f[i] = step_checked(m, d, [&](mjData& dd) {
        dd.ctrl[0] = (i == 2 && k == 5) ? std::numeric_limits<double>::quiet_NaN() : 0.0;
      });
    }
  });
  CHECK(f[0] == RolloutFailure::none);
  CHECK(f[1] == RolloutFailure::bad_qvel);
  CHECK(f[2] == RolloutFailure::bad_ctrl);
  CHECK(f[3] == RolloutFailure::none);
  CHECK(to_string(RolloutFailure::bad_qacc) == "bad_qacc");
}

TEST_CASE("rollout pool: a MuJoCo error is rethrown as MujocoError, lowest index first") {
  RolloutPool pool(tiny_model(), 2);
  const mjModel& m = pool.model();
  const auto before = tiny_batch(pool, 8, 100);
  std::vector<int> ran(16, 0);
  try {
    pool.for_each(16, [&](std::size_t i, std::size_t, mjData& d) {
      ran[i] = 1;
      for (int k = 0; k < 10; ++k) REQUIRE(step_checked(m, d) == RolloutFailure::none);
      if (i == 11) guarded([] { mju_error("injected error 11"); });
      if (i == 5) guarded([] { mju_error("injected error 5"); });
    });
    FAIL("no exception");
  } catch (const MujocoError& e) {
    CHECK(std::string(e.what()).find("injected error 5") != std::string::npos);
  }
  CHECK(std::count(ran.begin(), ran.end(), 1) == 16);  // the other rollouts went on
  CHECK(same_bits(before, tiny_batch(pool, 8, 100)));  // and the pool still works
}

TEST_CASE("rollout pool: a real MuJoCo stack overflow becomes MujocoError") {
  // A stack far too small for one step: mj_stackAlloc raises mju_error inside mj_step.
  const ModelPtr m = load_model_from_string(
      R"(<mujoco><size nstack="400"/><worldbody><geom type="plane" size="1 1 .1"/>
         <body pos="0 0 .2"><freejoint/><geom type="box" size=".1 .1 .1"/></body>
         <body pos=".05 0 .45"><freejoint/><geom type="box" size=".1 .1 .1"/></body>
         </worldbody></mujoco>)",
      "small-stack");
  RolloutPool pool(m, 1);
  CHECK_THROWS_AS(pool.for_each(2,
                                [&](std::size_t, std::size_t, mjData& d) {
                                  for (int k = 0; k < 100; ++k) (void)step_checked(*m, d);
                                }),
                  MujocoError);
  int ok = 0;
  pool.for_each(1, [&](std::size_t, std::size_t, mjData& d) { ok = d.pstack == 0 ? 1 : 0; });
  CHECK(ok == 1);
}

TEST_CASE("rollout pool: a batch cannot be started from inside a batch") {
  RolloutPool pool(tiny_model(), 1);
  CHECK_THROWS_AS(pool.for_each(1,
                                [&](std::size_t, std::size_t, mjData&) {
                                  pool.for_each(1, [](std::size_t, std::size_t, mjData&) {});
                                }),
                  InputError);
  pool.for_each(0, [](std::size_t, std::size_t, mjData&) {});
}

TEST_CASE("panda rollouts: the push moves the box, with contact and a distance that reaches 0") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  CHECK(ro.primitive_count() == panda_scene().index.hand_side_geoms.size());
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  std::vector<PandaRolloutSpec> specs{{&tr, 0, start, box_at(0.5, 0.0)},
                                      {&tr, 0, start, box_at(0.5, 0.3)}};  // out of the way
  PandaRolloutOptions opt;
  opt.record_robot_q = true;
  PandaRolloutBuffers out;
  ro.run(specs, opt, out);
  REQUIRE(out.batch == 2);
  REQUIRE(out.samples == tr.steps() / 10 + 1);
  CHECK(out.status[0].valid());
  CHECK(out.status[1].valid());
  const double* f0 = out.final_box_pose.data();
  const double* f1 = out.final_box_pose.data() + 7;
  MESSAGE("pushed box final x = ", f0[0], ", y = ", f0[1]);
  CHECK(f0[0] > 0.55);                  // pushed forward by several centimetres
  CHECK(std::abs(f1[0] - 0.5) < 1e-3);  // the other one rests
  CHECK(out.distance_at(0, 0) > 0.05);
  bool contact = false;
  double dmin = 1.0;
  for (std::size_t s = 0; s < out.samples; ++s) {
    contact = contact || out.contact_at(0, s);
    dmin = std::min(dmin, out.distance_at(0, s));
    CHECK_FALSE(out.contact_at(1, s));
    CHECK(out.distance_at(1, s) > 0.1);
  }
  CHECK(contact);
  CHECK(dmin <= 1e-3);
  // The last sample equals the final state.
  CHECK(std::equal(f0, f0 + 7, out.box_pose_at(0, out.samples - 1)));
  // Robot q sample 0 is the start.
  for (int j = 0; j < kMaxArmDof; ++j) CHECK(out.robot_q[j] == start.q[j]);
}

TEST_CASE("panda rollouts: bit-identical with 1, 2 and 4 threads and across repeated runs") {
  const auto specs = push_specs(12);
  PandaRolloutOptions opt;
  opt.record_robot_q = true;
  PandaRolloutBuffers a, b, c, d;
  {
    RolloutPool p(panda_scene().model, 1);
    PandaRollouts ro(panda_scene(), p);
    ro.run(specs, opt, a);
  }
  {
    RolloutPool p(panda_scene().model, 2);
    PandaRollouts ro(panda_scene(), p);
    ro.run(specs, opt, b);
  }
  {
    RolloutPool p(panda_scene().model, 4);
    PandaRollouts ro(panda_scene(), p);
    ro.run(specs, opt, c);
    ro.run(specs, opt, d);  // buffers reused
  }
  std::size_t touched = 0;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    CHECK(a.status[i].valid());
    touched += std::abs(a.final_box_pose[i * 7] - specs[i].box.pos[0]) > 1e-3;
  }
  CHECK(touched >= 6);  // most of them are pushed: the test exercises contact physics
  CHECK(a.status[2].end_step == 400);
  CHECK(same_outputs(a, b));
  CHECK(same_outputs(a, c));
  CHECK(same_outputs(a, d));
}

TEST_CASE("panda rollouts: settle_steps goes on with a touched rollout as the robot holds") {
  const auto specs = push_specs(12);
  const JointTrajectory& tr = *specs[0].trajectory;
  RolloutPool p(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), p);
  constexpr std::size_t kSettle = 60;
  const auto same_final = [](const PandaRolloutBuffers& a, std::size_t i,
                             const PandaRolloutBuffers& b, std::size_t j) {
    return std::memcmp(a.final_box_pose.data() + i * 7, b.final_box_pose.data() + j * 7,
                       7 * sizeof(double)) == 0 &&
           std::memcmp(a.final_robot.data() + i * kRobotStateSize,
                       b.final_robot.data() + j * kRobotStateSize,
                       kRobotStateSize * sizeof(double)) == 0;
  };
  SUBCASE("after the motion's end: as the batch run that much longer, holding the last set-point") {
    PandaRolloutOptions opt;  // no force stop
    PandaRolloutBuffers plain, settled, longer;
    ro.run(specs, opt, plain);
    opt.settle_steps = kSettle;
    ro.run(specs, opt, settled);
    opt.settle_steps = 0;
    opt.steps = tr.steps() + kSettle;  // beyond its end a rollout holds the last set-point
    ro.run(specs, opt, longer);
    std::size_t touched = 0;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      CAPTURE(i);
      REQUIRE(settled.status[i].valid());
      CHECK(settled.status[i].end_step == plain.status[i].end_step);  // the motion's end
      // The samples are the motion's: the settle writes none.
      CHECK(std::memcmp(settled.box_pose.data() + i * plain.samples * 7,
                        plain.box_pose.data() + i * plain.samples * 7,
                        plain.samples * 7 * sizeof(double)) == 0);
      if (!plain.status[i].touched) {  // a resting box needs no settling
        CHECK(settled.status[i].settled_steps == 0);
        CHECK(same_final(settled, i, plain, i));
        continue;
      }
      ++touched;
      CHECK(settled.status[i].settled_steps == kSettle);
      CHECK(same_final(settled, i, longer, i));
      CHECK_FALSE(same_final(settled, i, plain, i));
    }
    CHECK(touched >= 6);
  }
  SUBCASE("after an early stop: as a motion that holds the stop position from there") {
    PandaRolloutOptions opt;
    opt.stop_force = 5.0;
    PandaRolloutBuffers plain, settled, ref;
    ro.run(specs, opt, plain);
    opt.settle_steps = kSettle;
    ro.run(specs, opt, settled);
    std::size_t stopped = 0;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      CAPTURE(i);
      const RolloutStatus& st = plain.status[i];
      REQUIRE(st.valid());
      if (!st.touched || st.end_step >= tr.steps()) continue;
      ++stopped;
      // The set-points up to the stop, then the robot's position at the stop, held.
      JointTrajectory held = tr.prefix(st.end_step);
      const double* q_stop = plain.final_robot.data() + i * kRobotStateSize;
      for (std::size_t k = 0; k < kSettle; ++k) {
        held.q.insert(held.q.end(), q_stop, q_stop + kMaxArmDof);
        held.dq.insert(held.dq.end(), kMaxArmDof, 0.0);
      }
      PandaRolloutSpec one = specs[i];
      one.trajectory = &held;
      PandaRolloutOptions free_opt;  // no force stop: the held motion runs to its end
      ro.run({&one, 1}, free_opt, ref);
      REQUIRE(ref.status[0].valid());
      CHECK(settled.status[i].settled_steps == kSettle);
      CHECK(same_final(settled, i, ref, 0));
    }
    CHECK(stopped >= 2);
  }
}

TEST_CASE("panda rollouts: a slot's previous rollout does not change the next one") {
  auto specs = push_specs(3);
  PandaRolloutOptions opt;
  RolloutPool p(panda_scene().model, 1);
  PandaRollouts ro(panda_scene(), p);
  PandaRolloutBuffers alone, after;
  ro.run(std::span(specs).subspan(2, 1), opt, alone);
  ro.run(specs, opt, after);  // specs 0 and 1 (contact) run first on the same slot
  CHECK(std::equal(alone.final_box_pose.begin(), alone.final_box_pose.end(),
                   after.final_box_pose.begin() + 14));
  CHECK(std::equal(alone.distance.begin(), alone.distance.end(),
                   after.distance.begin() + static_cast<long>(2 * after.samples)));
}

TEST_CASE("panda rollouts: a NaN set-point makes that rollout invalid, the others stay valid") {
  JointState start;
  JointTrajectory bad = push_trajectory(start);
  bad.q[50 * kMaxArmDof + 3] = std::numeric_limits<double>::quiet_NaN();
  const JointTrajectory& good = push_trajectory(start);
  JointState wild = start;
  wild.dq[0] = 1e11;  // a huge velocity: MuJoCo's bad-qvel check
  std::vector<PandaRolloutSpec> specs{{&good, 0, start, box_at(0.5, 0)},
                                      {&bad, 0, start, box_at(0.5, 0)},
                                      {&good, 0, wild, box_at(0.5, 0)}};
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  PandaRolloutBuffers out;
  ro.run(specs, {}, out);
  CHECK(out.status[0].valid());
  CHECK(out.status[1].failure == RolloutFailure::bad_ctrl);
  CHECK(out.status[1].failed_step == 50);
  CHECK(out.status[2].failure == RolloutFailure::bad_qvel);
  CHECK(out.status[2].failed_step == 0);
  CHECK(out.distance_at(1, 5) == out.distance_at(1, 5));  // sampled before the failure
  CHECK(std::isnan(out.distance_at(1, 6)));
  CHECK(std::isnan(out.final_box_pose[7]));
  CHECK(std::isnan(out.box_pose_at(2, 0)[0]));
}

TEST_CASE("panda rollouts: arm-only primitives give the full rollout's distances before contact") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const Pose box = box_at(0.5, 0.01, 0.1);
  PandaRolloutBuffers full;
  ArmOnlyBuffers arm;
  const PandaRolloutSpec fs{&tr, 0, start, box};
  const ArmOnlySpec as{&tr, 0, start};
  ro.run({&fs, 1}, {}, full);
  ro.run_arm_only({&as, 1}, {}, arm);
  REQUIRE(arm.status[0].valid());
  REQUIRE(arm.samples == full.samples);
  std::size_t checked = 0;
  std::size_t first_near = arm.samples;
  for (std::size_t s = 0; s < arm.samples; ++s) {
    double d = 0;
    const double px[] = {box.pos[0]}, py[] = {box.pos[1]}, pz[] = {box.pos[2]};
    const double qw[] = {box.quat[0]}, qx[] = {box.quat[1]}, qy[] = {box.quat[2]},
                 qz[] = {box.quat[3]};
    kernels::box_distance(arm.primitives_at(0, s), panda_scene().index.object.bound_half,
                          {px, py, pz, qw, qx, qy, qz}, {&d, 1});
    if (d < 0.03) {
      first_near = s;
      break;
    }
    CHECK(std::abs(d - full.distance_at(0, s)) < 5e-4);  // the resting box settles by ~2e-4 m
    ++checked;
  }
  CHECK(checked > 20);
  REQUIRE(first_near < arm.samples);
  // Resume full physics one sample before the first near-contact sample, from the arm-only state.
  const std::size_t s0 = first_near - 1;
  const PandaRolloutSpec resumed{&tr, s0 * 10, arm.robot_state_at(0, s0), box};
  PandaRolloutBuffers lazy;
  ro.run({&resumed, 1}, {}, lazy);
  REQUIRE(lazy.status[0].valid());
  MESSAGE("full final box x ", full.final_box_pose[0], ", resumed ", lazy.final_box_pose[0]);
  for (int k = 0; k < 3; ++k)
    CHECK(std::abs(lazy.final_box_pose[k] - full.final_box_pose[k]) < 2e-3);
  CHECK(lazy.final_box_pose[0] > 0.54);
}

TEST_CASE("panda rollouts: bad input is rejected at the boundary") {
  RolloutPool pool(panda_scene().model, 1);
  PandaRollouts ro(panda_scene(), pool);
  RolloutPool other(tiny_model(), 1);
  CHECK_THROWS_AS(PandaRollouts(panda_scene(), other), InputError);
  PandaRolloutBuffers out;
  PandaRolloutSpec none;
  CHECK_THROWS_AS(ro.run({&none, 1}, {}, out), InputError);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  PandaRolloutSpec late{&tr, tr.steps() + 1, start, box_at(0.5, 0)};
  CHECK_THROWS_AS(ro.run({&late, 1}, {}, out), InputError);
  PandaRolloutOptions zero;
  zero.sample_every = 0;
  PandaRolloutSpec ok{&tr, 0, start, box_at(0.5, 0)};
  CHECK_THROWS_AS(ro.run({&ok, 1}, zero, out), InputError);
  PandaRolloutSpec backwards{&tr, 200, start, box_at(0.5, 0)};
  backwards.end_at = 100;
  CHECK_THROWS_AS(ro.run({&backwards, 1}, {}, out), InputError);
}

TEST_CASE("panda rollouts: a rollout ended at end_at is the first end_at steps of a full one") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const std::size_t every = 10, cut = 40 * every;  // mid-push: the box is moving there
  PandaRolloutSpec full{&tr, 0, start, box_at(0.5, 0.0)};
  PandaRolloutSpec part = full;
  part.end_at = cut;
  ArmOnlySpec arm_full{&tr, 0, start};
  ArmOnlySpec arm_part = arm_full;
  arm_part.end_at = cut;
  PandaRolloutBuffers out;
  ro.run(std::vector<PandaRolloutSpec>{full, part}, {}, out);
  ArmOnlyBuffers arm;
  ro.run_arm_only(std::vector<ArmOnlySpec>{arm_full, arm_part}, {}, arm);
  REQUIRE(out.status[0].valid());
  REQUIRE(out.status[1].valid());
  REQUIRE(arm.status[1].valid());
  CHECK(out.status[0].end_step == tr.steps());
  CHECK(out.status[1].end_step == cut);
  CHECK(arm.status[1].end_step == cut);
  for (std::size_t s = 0; s <= cut / every; ++s) {
    CHECK(std::memcmp(out.box_pose_at(0, s), out.box_pose_at(1, s), 7 * sizeof(double)) == 0);
    CHECK(out.contact_at(0, s) == out.contact_at(1, s));
    CHECK(arm.robot_state_at(0, s).q == arm.robot_state_at(1, s).q);
  }
  // The final state is the state at end_at.
  CHECK(std::memcmp(out.final_box_pose.data() + 7, out.box_pose_at(0, cut / every),
                    7 * sizeof(double)) == 0);
  CHECK(unflatten(arm.final_robot.data() + kRobotStateSize).q ==
        arm.robot_state_at(0, cut / every).q);
}

TEST_CASE("panda rollouts: touch_step is the first step whose state holds a robot-box contact") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  PandaRolloutBuffers out;
  ro.run(std::vector<PandaRolloutSpec>{{&tr, 0, start, box_at(0.5, 0.0)}}, {}, out);
  REQUIRE(out.status[0].valid());
  REQUIRE(out.status[0].touched);
  const std::size_t k = out.status[0].touch_step;
  REQUIRE(k > 0);
  REQUIRE(k < tr.steps());
  // The second way: the same rollout ended at k touches, with the same touch_step (its final
  // state, the one before step k, holds the contact); ended at k - 1 it does not.
  PandaRolloutSpec at{&tr, 0, start, box_at(0.5, 0.0)};
  at.end_at = k;
  PandaRolloutSpec before = at;
  before.end_at = k - 1;
  PandaRolloutBuffers cut;
  ro.run(std::vector<PandaRolloutSpec>{at, before}, {}, cut);
  REQUIRE(cut.status[0].valid());
  REQUIRE(cut.status[1].valid());
  CHECK(cut.status[0].touched);
  CHECK(cut.status[0].touch_step == k);
  CHECK_FALSE(cut.status[1].touched);
}

TEST_CASE("touch_window: the intervals where the hand may reach a resting box") {
  // Distances at 6 samples, the hand moving 2 cm per interval, margin 1 cm.
  const std::vector<double> sweep(5, 0.02);
  auto window = [&](std::vector<double> d) { return touch_window(d.data(), 1, sweep, 0.01); };
  CHECK_FALSE(window({0.5, 0.4, 0.3, 0.3, 0.4, 0.5}).any);  // always beyond 3 cm
  const TouchWindow w = window({0.2, 0.1, 0.025, 0.05, 0.035, 0.029});
  CHECK(w.any);
  CHECK(w.first == 1);  // [1, 2] and [2, 3]: min 2.5 cm < 3 cm
  CHECK(w.last == 4);   // [3, 4] is clear (3.5 cm), [4, 5] is not (2.9 cm)
  const TouchWindow nan = window({0.5, 0.5, std::nan(""), 0.5, 0.5, 0.5});
  CHECK(nan.any);  // a missing distance may hide a touch
  CHECK(nan.first == 1);
  CHECK(nan.last == 2);
  // A strided column (sample-major, 2 particles) and the one-sample case.
  const std::vector<double> two{0.5, 0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  CHECK_FALSE(touch_window(two.data(), 2, sweep, 0.01).any);
  const TouchWindow second = touch_window(two.data() + 1, 2, sweep, 0.01);
  CHECK(second.any);
  CHECK(second.first == 0);
  CHECK(second.last == 0);
  const double one = 0.005;
  CHECK(touch_window(&one, 1, {}, 0.01).any);
  CHECK_FALSE(touch_window(&one, 1, {}, 0.001).any);
}

TEST_CASE(
    "panda rollouts: an untouched rollout stops early, a touched one runs on, and the sweep") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  PandaRolloutSpec far{&tr, 0, start, box_at(0.5, 0.3)};
  far.stop_if_untouched_at = 300;
  PandaRolloutSpec hit{&tr, 0, start, box_at(0.5, 0.0)};
  hit.stop_if_untouched_at = 600;  // contact begins before step 600 in this push
  const std::vector<PandaRolloutSpec> specs{far, hit};
  PandaRolloutBuffers out;
  out.resize(2, tr.steps() / 10 + 1, false);
  std::fill(out.distance.begin(), out.distance.end(), -7.0);  // marks unwritten samples
  ro.run(specs, {}, out);
  REQUIRE(out.status[0].valid());
  REQUIRE(out.status[1].valid());
  CHECK(out.status[0].end_step == 300);
  CHECK_FALSE(out.status[0].touched);
  CHECK(out.distance_at(0, 30) > 0.1);
  CHECK(out.distance_at(0, 31) == -7.0);
  CHECK(out.status[1].touched);
  CHECK(out.status[1].end_step == tr.steps());
  CHECK(out.final_box_pose[7] > 0.55);

  ArmOnlyBuffers arm;
  const ArmOnlySpec as{&tr, 0, start};
  ro.run_arm_only({&as, 1}, {}, arm);
  std::vector<double> sweep(arm.samples - 1);
  PandaRollouts::primitive_sweep(arm, 0, sweep);
  const double top = *std::max_element(sweep.begin(), sweep.end());
  MESSAGE("largest hand-side displacement per 10 ms: ", top, " m");
  CHECK(top > 0.001);
  CHECK(top < 0.03);
  for (double v : sweep) CHECK(v >= 0.0);
  std::vector<double> wrong(arm.samples);  // one more than there are intervals
  CHECK_THROWS_AS(PandaRollouts::primitive_sweep(arm, 0, wrong), InputError);
}

TEST_CASE(
    "panda rollouts: arm-only steps that skip collision detection clear of the table are "
    "bit-identical, and every step's state is recorded") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts ro(panda_scene(), pool);
  REQUIRE(ro.skips_clear_collisions());  // panda_box.xml allows it (its predefined pairs too)
  // Down from 25 cm above the table to the push height and along it: clear of the table first,
  // the fingers within 1 cm of it later (MuJoCo's collision test runs there again).
  JointState start;
  const JointTrajectory tr =
      cartesian_path({{0.4, 0.0, 0.25}, {0.45, 0.0, 0.02}, {0.5, 0.0, 0.02}}, 0.6, 0.08, start);
  const ArmOnlySpec spec{&tr, 0, start};
  PandaRolloutOptions skip, detect;
  skip.record_steps = detect.record_steps = true;
  detect.skip_clear_collisions = false;
  ArmOnlyBuffers a, b;
  ro.run_arm_only({&spec, 1}, skip, a);
  ro.run_arm_only({&spec, 1}, detect, b);
  REQUIRE(a.status[0].valid());
  REQUIRE(b.status[0].valid());
  CHECK(same_bits(a.step_state, b.step_state));
  CHECK(same_bits(a.robot_state, b.robot_state));
  CHECK(same_bits(a.final_robot, b.final_robot));
  CHECK(std::memcmp(a.primitive.data(), b.primitive.data(),
                    a.primitive.size() * sizeof(kernels::Primitive)) == 0);
  // Both regimes occur: some sample has every hand-side primitive 5 cm or more above the table,
  // some has one within 1 cm.
  bool clear = false, near = false;
  double lowest_seen = 1e9;
  for (std::size_t s = 0; s < a.samples; ++s) {
    double lowest = 1e9;
    for (const kernels::Primitive& p : a.primitives_at(0, s)) {
      lowest = std::min(
          lowest,
          p.pos[2] - p.size[0] -
              (p.type == kernels::PrimitiveType::capsule ? p.size[1] * std::abs(p.mat[8]) : 0.0));
    }
    clear = clear || lowest > 0.05;
    near = near || lowest < 0.01;
    lowest_seen = std::min(lowest_seen, lowest);
  }
  MESSAGE("lowest hand-side point above the table: " << lowest_seen << " m");
  CHECK(clear);
  CHECK(near);
  // T + 1 recorded steps; the state at sample s is the state at step s * sample_every.
  REQUIRE(a.steps == tr.steps() + 1);
  for (std::size_t s = 0; s < a.samples; ++s) {
    CHECK(std::memcmp(a.step_state_at(0, s * 10), a.robot_state.data() + s * kRobotStateSize,
                      kRobotStateSize * sizeof(double)) == 0);
  }
  CHECK(std::memcmp(a.step_state_at(0, tr.steps()), a.final_robot.data(),
                    kRobotStateSize * sizeof(double)) == 0);
  ArmOnlyBuffers none;
  ro.run_arm_only({&spec, 1}, {}, none);
  CHECK(none.steps == 0);
}

TEST_CASE(
    "first_near_steps: the first step within the margin, as posing the hand step by step "
    "finds it, and touches in full physics start there") {
  PushWorld w(1);
  auto& [pool, ro, start, tr] = w;
  const ArmOnlySpec spec{&tr, 0, start};
  PandaRolloutOptions opt;
  opt.record_steps = true;
  ArmOnlyBuffers arm;
  ro.run_arm_only({&spec, 1}, opt, arm);
  REQUIRE(arm.status[0].valid());
  // Boxes across the push's path, some never reached.
  std::vector<double> x, y, z, qw, qx, qy, qz;
  for (int i = 0; i < 12; ++i) {
    const Pose p = box_at(0.47 + 0.01 * i, -0.09 + 0.015 * i, 0.3 * std::sin(i));
    x.push_back(p.pos[0]);
    y.push_back(p.pos[1]);
    z.push_back(p.pos[2]);
    qw.push_back(p.quat[0]);
    qx.push_back(p.quat[1]);
    qy.push_back(p.quat[2]);
    qz.push_back(p.quat[3]);
  }
  const kernels::BoxPoses boxes{x, y, z, qw, qx, qy, qz};
  std::vector<NearQuery> queries;
  for (std::size_t i = 0; i < x.size(); ++i) {
    queries.push_back({i, 100 + 20 * i, std::min<std::size_t>(tr.steps(), 500 + 40 * i)});
  }
  const double margin = 0.001;
  std::vector<std::size_t> found(queries.size());
  NearSearchWorkspace ws;
  pool.for_each(1, [&](std::size_t, std::size_t, mjData& d) {
    first_near_steps(ro, arm, 0, boxes, queries, margin, d, ws, found);
  });
  // Brute force: pose the hand at every step of each query's range.
  std::vector<kernels::Primitive> prims(ro.primitive_count());
  std::size_t near = 0;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    std::size_t expect = kNoStop;
    for (std::size_t k = queries[q].first_step; k <= queries[q].last_step; ++k) {
      ro.primitives_for_state(unflatten(arm.step_state_at(0, k)), prims);
      double d = 0;
      const std::size_t i = queries[q].particle;
      kernels::box_distance(
          prims, panda_scene().index.object.bound_half,
          {{&x[i], 1}, {&y[i], 1}, {&z[i], 1}, {&qw[i], 1}, {&qx[i], 1}, {&qy[i], 1}, {&qz[i], 1}},
          {&d, 1});
      if (d <= margin) {
        expect = k;
        break;
      }
    }
    CHECK(found[q] == expect);
    near += expect != kNoStop;
  }
  MESSAGE(near << " of " << queries.size() << " boxes come within 1 mm of the hand");
  CHECK(near >= 3);
  CHECK(near < queries.size());
  // Full physics from a near step touches where a rollout from the start does, with the same
  // box motion.
  for (std::size_t q = 0; q < queries.size(); ++q) {
    if (found[q] == kNoStop) continue;
    const Pose box{{x[q], y[q], z[q]}, {qw[q], qx[q], qy[q], qz[q]}};
    const std::size_t k0 = found[q];
    const PandaRolloutSpec from_start{&tr, 0, start, box};
    const PandaRolloutSpec resumed{&tr, k0, unflatten(arm.step_state_at(0, k0)), box};
    PandaRolloutBuffers a, b;
    ro.run({&from_start, 1}, {}, a);
    ro.run({&resumed, 1}, {}, b);
    REQUIRE(a.status[0].valid());
    REQUIRE(b.status[0].valid());
    CHECK(a.status[0].touched == b.status[0].touched);
    for (int k = 0; k < 3; ++k) CHECK(std::abs(a.final_box_pose[k] - b.final_box_pose[k]) < 2e-3);
  }
  // Errors: steps not recorded, a range past them, a particle out of range, a short output.
  ArmOnlyBuffers unrecorded;
  ro.run_arm_only({&spec, 1}, {}, unrecorded);
  pool.for_each(1, [&](std::size_t, std::size_t, mjData& d) {
    CHECK_THROWS_AS(first_near_steps(ro, unrecorded, 0, boxes, queries, margin, d, ws, found),
                    InputError);
    const std::vector<NearQuery> past{{0, 0, arm.steps}};
    std::vector<std::size_t> one(1);
    CHECK_THROWS_AS(first_near_steps(ro, arm, 0, boxes, past, margin, d, ws, one), InputError);
    const std::vector<NearQuery> who{{x.size(), 0, 10}};
    CHECK_THROWS_AS(first_near_steps(ro, arm, 0, boxes, who, margin, d, ws, one), InputError);
    std::vector<std::size_t> shorter(queries.size() - 1);
    CHECK_THROWS_AS(first_near_steps(ro, arm, 0, boxes, queries, margin, d, ws, shorter),
                    InputError);
  });
}

TEST_CASE(
    "lazy pipeline: one batch of the motions' found pairs in order, and the samples each "
    "rollout wrote") {
  PushWorld w(2);
  auto& [pool, ro, start, tr] = w;
  const std::size_t every = 10;
  // Two motions along the push: all of it and its first 60 %.
  const std::size_t T = tr.steps() / every * every;
  const std::array<std::size_t, 2> ends{T, T * 6 / 10 / every * every};
  const std::vector<ArmOnlySpec> arm_specs{{&tr, 0, start, ends[0]}, {&tr, 0, start, ends[1]}};
  PandaRolloutOptions opt;
  opt.sample_every = every;
  opt.steps = T;
  PandaRolloutOptions arm_opt = opt;
  arm_opt.record_steps = true;
  ArmOnlyBuffers arm;
  ro.run_arm_only(arm_specs, arm_opt, arm);
  REQUIRE(arm.status[0].valid());
  REQUIRE(arm.status[1].valid());
  // Boxes across the push's path (at y = 0), pushed or far, and a row beside it, where the hand
  // passes within the boxes' touch windows and touches some.
  const std::size_t n = 36;
  Belief b(n);
  for (std::size_t i = 0; i < 16; ++i) {
    const double c = static_cast<double>(i);
    b.set_pose(i, box_at(0.47 + 0.008 * c, -0.09 + 0.012 * c, 0.3 * std::sin(c)));
  }
  for (std::size_t i = 16; i < n; ++i) {
    b.set_pose(i, box_at(0.5, 0.03 + 0.002 * static_cast<double>(i - 16)));
  }
  const kernels::BoxPoses boxes{b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
  // Step-exact starts (between samples) and window starts (some pairs pass untouched).
  for (const LazyStart start_at : {LazyStart::near_step, LazyStart::window_sample}) {
    CAPTURE(static_cast<int>(start_at));
    const LazyConfig cfg{0.003, start_at, 0.001};
    LazyPipeline lazy(ro, cfg);
    lazy.reserve(2, pool.slots(), n);
    std::array<std::vector<double>, 2> dist;
    pool.for_each(2, [&](std::size_t m, std::size_t slot, mjData& d) {
      dist[m].resize((ends[m] / every + 1) * n);
      lazy.find(m, slot, arm, m, ends[m] / every + 1, every, ends[m], boxes, dist[m], {}, &d);
    });
    lazy.clear();
    lazy.add_found(0, tr, ends[0], b);
    lazy.add_found(1, tr, ends[1], b);
    PandaRolloutSpec naive{&tr, 0, start, b.pose(3)};  // the caller's own: from the start
    naive.end_at = ends[1];
    lazy.add(1, 3, naive);
    lazy.run(opt);

    // The batch: motion 0's pairs, then motion 1's, as LazyPredictor finds them, then the naive
    // one.
    const LazyPredictor predictor(ro, cfg);
    std::size_t q = 0;
    for (std::size_t m = 0; m < 2; ++m) {
      std::vector<LazyRollout> pairs;
      LazyWorkspace ws;
      std::vector<double> d2(dist[m].size());
      pool.for_each(1, [&](std::size_t, std::size_t, mjData& d) {
        predictor.find(arm, m, ends[m] / every + 1, every, ends[m], boxes, d2, {}, &d, ws, pairs);
      });
      CHECK(d2 == dist[m]);
      for (const LazyRollout& r : pairs) {
        REQUIRE(q < lazy.size());
        const LazyTake t = lazy.take(q);
        const PandaRolloutSpec& sp = lazy.specs()[q];
        CHECK(t.motion == m);
        CHECK(t.particle == r.particle);
        CHECK(sp.start_step == r.start_step);
        CHECK(sp.stop_if_untouched_at == r.stop_if_untouched_at);
        CHECK(sp.end_at == ends[m]);
        CHECK(sp.box.pos == b.pose(r.particle).pos);
        ++q;
      }
    }
    REQUIRE(q + 1 == lazy.size());
    const LazyTake own = lazy.take(q);
    CHECK(own.motion == 1);
    CHECK(own.particle == 3);
    CHECK(own.first_sample == 0);

    // Each rollout run alone into samples marked beforehand: it writes first_sample..last_sample
    // and nothing else, as in the batch.
    std::size_t stopped = 0, touched = 0, off_sample = 0;
    for (q = 0; q < lazy.size(); ++q) {
      CAPTURE(q);
      const LazyTake t = lazy.take(q);
      const PandaRolloutSpec& sp = lazy.specs()[q];
      REQUIRE(t.status.valid());
      PandaRolloutBuffers alone;
      alone.resize(1, sample_count(T, every), false);
      std::fill(alone.distance.begin(), alone.distance.end(), -7.0);  // marks unwritten samples
      ro.run({&sp, 1}, opt, alone);
      CHECK(t.physics_steps == alone.status[0].end_step - sp.start_step);
      for (std::size_t s = 0; s < alone.samples; ++s) {
        const bool written = alone.distance_at(0, s) != -7.0;
        CHECK(written == (s >= t.first_sample && s <= t.last_sample));
        if (written) CHECK(lazy.full().distance_at(q, s) == alone.distance_at(0, s));
      }
      stopped += !t.status.touched && t.status.end_step < sp.end_at;
      touched += t.status.touched;
      off_sample += sp.start_step % every != 0;
    }
    MESSAGE(lazy.size(), " rollouts: ", touched, " touched, ", stopped, " stopped untouched, ",
            off_sample, " started between samples");
    CHECK(touched >= 2);
    if (start_at == LazyStart::near_step) {
      CHECK(off_sample >= 2);
    } else {
      CHECK(stopped >= 1);
    }

    // Errors: a motion or slot beyond reserve(), a spec without its end.
    CHECK_THROWS_AS(lazy.add_found(2, tr, T, b), InputError);
    CHECK_THROWS_AS(lazy.add(0, 0, PandaRolloutSpec{&tr, 0, start, b.pose(0)}), InputError);
    pool.for_each(1, [&](std::size_t, std::size_t, mjData& d) {
      CHECK_THROWS_AS(lazy.find(2, 0, arm, 0, T / every + 1, every, T, boxes, dist[0], {}, &d),
                      InputError);
      CHECK_THROWS_AS(
          lazy.find(0, pool.slots(), arm, 0, T / every + 1, every, T, boxes, dist[0], {}, &d),
          InputError);
    });
  }
}
