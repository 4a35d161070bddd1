// The simulated Panda behind the hardware shim, on the shipped scene (scenes/panda_box.xml):
// torque limits, the momentum observer against a known applied force, the contact signal's
// false-positive rate in free motion (and the observer on the 6-joint UR5e), contact and early stop
// on the box, faults, model mismatch, determinism and a grasp-and-lift through the finger servos.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/robot/robot_interface.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/sim/simulated_panda.hpp"

#include "support/panda_paths.hpp"
#include "tbe/engine/mujoco/data.hpp"

namespace {

using tbe::test::quintic;

using tbe::JointVector;
using tbe::MotionEnd;

const char* const kScene = TBE_SCENE_DIR "/panda_box.xml";
const JointVector kHome{0, -0.785, 0, -2.356, 0, 1.571, 0.785};

tbe::Pose box_at(double x, double y) {
  tbe::Pose p;
  p.pos = {x, y, 0.03};
  return p;
}

// Damped least-squares IK for the tcp: position p (m, world) with the orientation the tcp has at
// q_ref (rad). Test helper only.
JointVector tcp_ik(const mjModel& m, const tbe::PandaIndex& ix, const JointVector& q_ref,
                   const std::array<double, 3>& p) {
  const tbe::DataPtr data = tbe::make_data(m);
  mjData* d = data.get();
  for (int j = 0; j < 7; ++j) d->qpos[ix.arm_qpos[j]] = q_ref[j];
  mj_kinematics(&m, d);
  double r_des[9];
  for (int k = 0; k < 9; ++k) r_des[k] = d->site_xmat[9 * ix.tcp_site + k];
  JointVector q = q_ref;
  std::vector<double> jp(3 * static_cast<std::size_t>(m.nv)),
      jr(3 * static_cast<std::size_t>(m.nv));
  for (int it = 0; it < 500; ++it) {
    for (int j = 0; j < 7; ++j) d->qpos[ix.arm_qpos[j]] = q[j];
    mj_kinematics(&m, d);
    mj_comPos(&m, d);
    const double* x = d->site_xpos + 3 * ix.tcp_site;
    const double* r = d->site_xmat + 9 * ix.tcp_site;
    double e[6] = {p[0] - x[0], p[1] - x[1], p[2] - x[2], 0, 0, 0};
    for (int c = 0; c < 3; ++c) {
      const double a[3] = {r[c], r[3 + c], r[6 + c]};
      const double b[3] = {r_des[c], r_des[3 + c], r_des[6 + c]};
      e[3] += 0.5 * (a[1] * b[2] - a[2] * b[1]);
      e[4] += 0.5 * (a[2] * b[0] - a[0] * b[2]);
      e[5] += 0.5 * (a[0] * b[1] - a[1] * b[0]);
    }
    double en = 0;
    for (double v : e) en += v * v;
    if (std::sqrt(en) < 1e-9) break;
    mj_jacSite(&m, d, jp.data(), jr.data(), ix.tcp_site);
    // dq = J^T (J J^T + l^2 I)^-1 e, solved by Gaussian elimination on the 6 x 6 system.
    double J[6][7];
    for (int j = 0; j < 7; ++j) {
      for (int k = 0; k < 3; ++k) {
        J[k][j] = jp[static_cast<std::size_t>(k * m.nv + ix.arm_dof[j])];
        J[3 + k][j] = jr[static_cast<std::size_t>(k * m.nv + ix.arm_dof[j])];
      }
    }
    double A[6][7];
    for (int a = 0; a < 6; ++a) {
      for (int b = 0; b < 6; ++b) {
        double s = a == b ? 1e-4 : 0.0;
        for (int j = 0; j < 7; ++j) s += J[a][j] * J[b][j];
        A[a][b] = s;
      }
      A[a][6] = e[a];
    }
    for (int c = 0; c < 6; ++c) {
      int piv = c;
      for (int r2 = c + 1; r2 < 6; ++r2) {
        if (std::abs(A[r2][c]) > std::abs(A[piv][c])) piv = r2;
      }
      std::swap(A[c], A[piv]);
      for (int r2 = 0; r2 < 6; ++r2) {
        if (r2 == c) continue;
        const double f = A[r2][c] / A[c][c];
        for (int k = c; k < 7; ++k) A[r2][k] -= f * A[c][k];
      }
    }
    for (int j = 0; j < 7; ++j) {
      double s = 0;
      for (int a = 0; a < 6; ++a) s += J[a][j] * A[a][6] / A[a][a];
      q[j] = std::clamp(q[j] + s, ix.q_min[j], ix.q_max[j]);
    }
  }
  return q;
}

// Number of contacts between a robot geom and anything (ground truth).
int robot_contacts(const tbe::SimulatedPanda& sim) {
  const mjData& d = sim.truth_data();
  const auto& rg = sim.index().robot_geoms;
  int n = 0;
  for (int i = 0; i < d.ncon; ++i) {
    const bool r1 = std::find(rg.begin(), rg.end(), d.contact[i].geom1) != rg.end();
    const bool r2 = std::find(rg.begin(), rg.end(), d.contact[i].geom2) != rg.end();
    n += (r1 || r2) ? 1 : 0;
  }
  return n;
}

}  // namespace

TEST_CASE("SimulatedPanda: construction, reset and holding still") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(1));
  sim.reset(box_at(0.5, 0.0), kHome);
  const tbe::RobotState s0 = sim.read_state();
  CHECK(s0.cycle == 0);
  CHECK(s0.fresh);
  CHECK(s0.q == kHome);
  CHECK(s0.finger_width == doctest::Approx(0.08));
  CHECK(tbe::contact_torque_norm(s0) == 0.0);
  tbe::ControlLoop loop(sim);
  const tbe::MotionOutcome h = loop.hold(500);
  CHECK(h.reason == MotionEnd::finished);
  const tbe::RobotState s = sim.read_state();
  CHECK(s.cycle == 500);
  CHECK(s.time == doctest::Approx(0.5));
  double drift = 0;
  for (int j = 0; j < 7; ++j) drift = std::max(drift, std::abs(s.q[j] - kHome[j]));
  MESSAGE("holding home for 0.5 s: largest joint drift " << drift << " rad, contact norm "
                                                         << tbe::contact_torque_norm(s) << " Nm");
  CHECK(drift < 1e-3);
  CHECK(tbe::contact_torque_norm(s) < 0.5);
  CHECK(sim.true_box_pose().pos[0] == doctest::Approx(0.5));

  CHECK_THROWS_AS(sim.reset(box_at(0.5, 0), JointVector{0, 5, 0, -2, 0, 1, 0}), tbe::InputError);
  tbe::Pose bad = box_at(0.5, 0);
  bad.quat = {0, 0, 0, 0};
  CHECK_THROWS_AS(sim.reset(bad, kHome), tbe::InputError);
  tbe::SimulatedPandaConfig cfg;
  cfg.sensor.observer_gain = 2000;
  CHECK_THROWS_AS(tbe::SimulatedPanda(kScene, cfg, tbe::Rng(1)), tbe::InputError);
  CHECK_THROWS_AS(tbe::SimulatedPanda(TBE_SCENE_DIR "/no_such.xml", {}, tbe::Rng(1)),
                  tbe::SceneError);
}

TEST_CASE("SimulatedPanda: applied torque never exceeds 87/12 Nm or 1000 Nm/s") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(2));
  sim.reset(box_at(0.3, -0.45), kHome);
  // Bypass the loop's set-point limiter: a large step straight into the backend.
  tbe::JointImpedanceCommand step;
  step.q_d = kHome;
  const JointVector delta{0.6, -0.4, 0.6, 0.5, 1.2, 1.0, 1.2};
  for (int j = 0; j < 7; ++j) step.q_d[j] += delta[j];
  sim.write_command(step);
  JointVector prev = sim.applied_torque();
  double max_rate = 0;
  JointVector peak{};
  bool within = true;
  for (int k = 0; k < 800; ++k) {
    sim.write_command(step);
    sim.advance();
    const JointVector& t = sim.applied_torque();
    const tbe::RobotState s = sim.read_state();
    for (int j = 0; j < 7; ++j) {
      within = within && std::abs(t[j]) <= (j < 4 ? 87.0 : 12.0);
      max_rate = std::max(max_rate, std::abs(t[j] - prev[j]) / 0.001);
      peak[j] = std::max(peak[j], std::abs(t[j]));
      within = within && s.tau_commanded[j] == t[j];
    }
    prev = t;
  }
  MESSAGE("step response: peak torque joint 1 " << peak[0] << " Nm, joint 5 " << peak[4]
                                                << " Nm, max rate " << max_rate << " Nm/s");
  CHECK(within);
  CHECK(max_rate <= 1000.0 * (1 + 1e-9));
  CHECK(peak[0] == doctest::Approx(87.0));  // the limits were reached, i.e. they did bind
  CHECK(peak[4] == doctest::Approx(12.0));
}

namespace {

// Holds q, applies F at the hand's centre of mass, holds again, and compares the observer's
// tau_ext with J_com^T F (MuJoCo's body Jacobian at the current configuration, the second way)
// over the arm's joints, and the tcp wrench's force with F.
struct ObserverErrors {
  double tau = 0;    // Nm, max |tau_ext_hat - J^T F|
  double norm = 0;   // Nm, max |J^T F|
  double force = 0;  // N, max |F_hat - F|
  tbe::RobotState state;
};
ObserverErrors observe_hand_force(tbe::SimulatedPanda& sim, const JointVector& q) {
  sim.reset(box_at(0.3, -0.45), q);
  tbe::ControlLoop loop(sim);
  loop.hold(200);
  const double F[3] = {4.0, -3.0, 6.0};  // N, at the hand's centre of mass, world frame
  mjData& d = sim.truth_data();
  const int hand = sim.index().hand_body;
  for (int k = 0; k < 3; ++k) d.xfrc_applied[6 * hand + k] = F[k];
  loop.hold(400);
  ObserverErrors e;
  e.state = sim.read_state();
  const mjModel& m = sim.truth_model();
  std::vector<double> jp(3 * static_cast<std::size_t>(m.nv));
  mj_jacBodyCom(&m, &d, jp.data(), nullptr, hand);
  for (int j = 0; j < sim.index().joints; ++j) {
    double t = 0;
    for (int k = 0; k < 3; ++k)
      t += jp[static_cast<std::size_t>(k * m.nv + sim.index().arm_dof[j])] * F[k];
    e.tau = std::max(e.tau, std::abs(e.state.tau_ext_estimated[j] - t));
    e.norm = std::max(e.norm, std::abs(t));
  }
  for (int k = 0; k < 3; ++k) e.force = std::max(e.force, std::abs(e.state.wrench_ext[k] - F[k]));
  return e;
}

}  // namespace

TEST_CASE("SimulatedPanda: the momentum observer recovers an applied external force") {
  for (const bool noisy : {false, true}) {
    tbe::SimulatedPandaConfig cfg;
    if (!noisy) {
      cfg.sensor.torque_noise_std = 0;
      cfg.sensor.torque_bias_max = 0;
    }
    tbe::SimulatedPanda sim(kScene, cfg, tbe::Rng(3));
    const ObserverErrors e = observe_hand_force(sim, kHome);
    MESSAGE(std::string(noisy ? "noisy" : "noise-free")
            << " observer: max |tau_ext_hat - J^T F| = " << e.tau << " Nm (|J^T F| up to " << e.norm
            << " Nm); max force error " << e.force << " N");
    if (noisy) {
      CHECK(e.tau < 0.2);  // bias up to 0.1 Nm + filtered noise
      CHECK(e.force < 1.0);
    } else {
      CHECK(e.tau < 0.01);
      CHECK(e.force < 0.05);
    }
    CHECK(tbe::contact_signal(e.state));
  }
}

// The early stop's force on a 6-joint arm (issue 35): the UR5e's observer rows and its tcp
// wrench come from its own dofs and Jacobian; the seventh (padding) slot reads 0.
TEST_CASE("SimulatedPanda: on the 6-joint UR5e the observer recovers an applied hand force") {
  const tbe::RobotDescription robot =
      tbe::load_episode_config(TBE_SOURCE_DIR "/tools/configs/ur5e.yaml").robot;
  tbe::SimulatedPandaConfig cfg;
  cfg.sensor.torque_noise_std = 0;
  cfg.sensor.torque_bias_max = 0;
  tbe::SimulatedPanda sim(TBE_SCENE_DIR "/ur5e_box.xml", cfg, tbe::Rng(3), {}, robot);
  REQUIRE(sim.index().joints == 6);
  const ObserverErrors e = observe_hand_force(sim, sim.true_q());
  MESSAGE("UR5e observer: max |tau_ext_hat - J^T F| = " << e.tau << " Nm (|J^T F| up to " << e.norm
                                                        << " Nm); max force error " << e.force
                                                        << " N");
  CHECK(e.norm > 1.0);
  CHECK(e.tau < 0.01);
  CHECK(e.force < 0.05);
  CHECK(e.state.tau_ext_estimated[6] == 0);  // the padding slot
  CHECK(e.state.q[6] == 0);
  CHECK(tbe::contact_signal(e.state, tbe::kDefaultContactThreshold, robot.sensing_joints));
}

TEST_CASE("SimulatedPanda: contact signal false-positive rate in free motion") {
  // Fast multi-joint motions with the box out of the way; the signal is read every cycle.
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(4));
  sim.reset(box_at(0.3, -0.45), kHome);
  tbe::ControlLoop loop(sim);
  JointVector a = kHome;
  JointVector b{0.8, -0.3, -0.5, -1.8, 0.7, 2.2, -0.3};
  JointVector c{-0.7, -1.0, 0.4, -2.6, -0.6, 1.2, 1.5};
  tbe::ExecutionConfig ec;
  ec.measurement_period = 0.001;
  std::size_t n = 0, fp = 0;
  double worst = 0;
  bool touched = false;
  for (const auto& [from, to] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
    const tbe::JointTrajectory t = quintic(from, to, 0.9);
    const tbe::ExecutionResult r = tbe::execute_trajectory(loop, t, ec);
    REQUIRE(r.outcome.reason == MotionEnd::finished);
    touched = touched || robot_contacts(sim) > 0;
    for (std::size_t i = 0; i < r.measurements(); ++i) {
      ++n;
      fp += r.z[i];
      worst = std::max(worst, r.contact_torque[i]);
    }
  }
  const double rate = static_cast<double>(fp) / static_cast<double>(n);
  MESSAGE("free motion: " << n << " cycles, " << fp << " false positives (rate " << rate
                          << "), largest ||tau_ext[1-5]|| " << worst << " Nm vs threshold "
                          << tbe::kDefaultContactThreshold << " Nm");
  CHECK_FALSE(touched);
  CHECK(rate <= 0.001);  // documented bound: at most 0.1 % of cycles
  CHECK(worst < 0.5 * tbe::kDefaultContactThreshold);
}

TEST_CASE("SimulatedPanda: at rest the force estimate's noise is the Panda datasheet's size") {
  // The datasheet gives 0.035 N RMS force noise (docs/design.md, "The simulated Panda's force
  // estimate"); the default 0.05 Nm white torque noise, through the 10 ms observer, gives this.
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(8));
  sim.reset(box_at(0.3, -0.45), kHome);
  tbe::ControlLoop loop(sim);
  loop.hold(200);  // the observer settles
  double sum[3] = {0, 0, 0}, sum_sq[3] = {0, 0, 0};
  const int n = 2000;
  for (int c = 0; c < n; ++c) {
    loop.hold(1);
    const tbe::RobotState s = sim.read_state();
    for (int k = 0; k < 3; ++k) {
      sum[k] += s.wrench_ext[k];
      sum_sq[k] += s.wrench_ext[k] * s.wrench_ext[k];
    }
  }
  double rms = 0;
  for (int k = 0; k < 3; ++k) {
    const double mean = sum[k] / n;
    rms += sum_sq[k] / n - mean * mean;
  }
  rms = std::sqrt(rms / 3);
  MESSAGE("force noise at rest: " << rms << " N RMS per axis");
  CHECK(rms > 0.01);
  CHECK(rms < 0.1);
}

TEST_CASE("SimulatedPanda: force_model panda adds eps_j (M ddq)_j to the torque reading") {
  // Two robots on one seed, quiet and panda, driven alike: the observer never feeds the
  // controller, so their truth worlds move identically and their readings differ by the model
  // error alone, recomputed here from the dense mass matrix (mj_fullM) and the acceleration of
  // the cycle before.
  tbe::SimulatedPandaConfig quiet;
  tbe::SimulatedPandaConfig panda;
  panda.sensor.force_model = tbe::ForceModel::panda;
  tbe::SimulatedPanda a(kScene, quiet, tbe::Rng(6));
  tbe::SimulatedPanda b(kScene, panda, tbe::Rng(6));
  a.reset(box_at(0.3, -0.45), kHome);
  b.reset(box_at(0.3, -0.45), kHome);
  JointVector to{0.6, -0.3, -0.4, -1.9, 0.5, 2.0, 0.2};
  const tbe::JointTrajectory t = quintic(kHome, to, 0.8);
  const mjModel& m = b.truth_model();
  const auto nv = static_cast<std::size_t>(m.nv);
  std::vector<double> M(nv * nv);
  double worst = 0, largest = 0, sum_sq_a = 0, sum_sq_b = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < t.steps(); ++k) {
    tbe::JointImpedanceCommand cmd;
    std::copy_n(t.q_at(k), 7, cmd.q_d.begin());
    std::copy_n(t.dq_at(k), 7, cmd.dq_d.begin());
    a.write_command(cmd);
    b.write_command(cmd);
    const mjData& d = b.truth_data();
    mj_fullM(&m, M.data(), d.qM);
    JointVector inertial{};
    for (int j = 0; j < 7; ++j) {
      const auto r = static_cast<std::size_t>(b.index().arm_dof[j]);
      for (std::size_t c = 0; c < nv; ++c) inertial[j] += M[r * nv + c] * d.qacc[c];
    }
    a.advance();
    b.advance();
    const tbe::RobotState sa = a.read_state();
    const tbe::RobotState sb = b.read_state();
    REQUIRE(sa.q == sb.q);
    for (int j = 0; j < 7; ++j) {
      const double e = sb.tau_measured[j] - sa.tau_measured[j];
      worst =
          std::max(worst, std::abs(std::abs(e) - tbe::kPandaInertiaError * std::abs(inertial[j])));
      largest = std::max(largest, std::abs(e));
    }
    for (int j = 0; j < 5; ++j) {
      sum_sq_a += sa.tau_ext_estimated[j] * sa.tau_ext_estimated[j];
      sum_sq_b += sb.tau_ext_estimated[j] * sb.tau_ext_estimated[j];
    }
    n += 5;
  }
  const double rms_a = std::sqrt(sum_sq_a / static_cast<double>(n));
  const double rms_b = std::sqrt(sum_sq_b / static_cast<double>(n));
  MESSAGE("model error up to " << largest << " Nm, off eps |M ddq| by " << worst
                               << " Nm; tau_ext RMS over joints 1-5: quiet " << rms_a
                               << " Nm, panda " << rms_b << " Nm");
  CHECK(worst < 1e-9);
  CHECK(largest > 0.1);
  CHECK(rms_b > 2 * rms_a);
  CHECK(tbe::to_string(tbe::ForceModel::panda) == "panda");
  CHECK(tbe::to_string(tbe::ForceModel::quiet) == "quiet");
}

TEST_CASE("SimulatedPanda: pressing on the box is detected and stops early") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(5));
  sim.reset(box_at(0.5, 0.0), kHome);
  const JointVector above = tcp_ik(sim.truth_model(), sim.index(), kHome, {0.5, 0.0, 0.16});
  const JointVector press = tcp_ik(sim.truth_model(), sim.index(), above, {0.5, 0.0, 0.03});
  tbe::ControlLoop loop(sim);
  // Fingers closed, so the finger tips meet the box top (at 0.06 m) when the tcp is 0.077 m high.
  const tbe::ExecutionResult approach =
      tbe::execute_trajectory(loop, quintic(kHome, above, 1.5, 0.0));
  REQUIRE(approach.outcome.reason == MotionEnd::finished);
  CHECK_FALSE(approach.any_contact());
  const tbe::JointTrajectory down = quintic(above, press, 1.5, 0.0);
  const tbe::ExecutionResult r = tbe::execute_trajectory(loop, down);
  MESSAGE("press: outcome " << std::string(tbe::to_string(r.outcome.reason)) << " after "
                            << r.executed_steps << " of " << down.steps() << " steps, max force "
                            << r.outcome.max_force << " N, first z=1 at t = " <<
          [&] {
            for (std::size_t i = 0; i < r.measurements(); ++i) {
              if (r.z[i]) return r.t_meas[i];
            }
            return -1.0;
          }() << " s");
  CHECK(r.outcome.reason == MotionEnd::early_stop_contact_force);
  CHECK(r.executed_steps < down.steps());
  CHECK(r.any_contact());
  CHECK(r.z.back() == 1);
  CHECK(sim.robot_touches_box());
  CHECK(tbe::external_force_norm(r.final_state) > 10.0);
  // The robot is held; the contact force relaxes (no further push).
  loop.hold(300);
  const tbe::RobotState s = sim.read_state();
  MESSAGE("after 0.3 s hold: ||F_ext|| = " << tbe::external_force_norm(s) << " N");
  CHECK(tbe::external_force_norm(s) < 10.0);
  // The next motion starts in contact and may move away (the early stop re-arms only below 10 N).
  const tbe::ExecutionResult up = tbe::execute_trajectory(loop, quintic(s.q, above, 1.0, 0.0));
  CHECK(up.outcome.reason == MotionEnd::finished);
  CHECK_FALSE(sim.robot_touches_box());
}

TEST_CASE("SimulatedPanda: a sideways push into a heavy box is detected") {
  tbe::SimulatedPandaConfig cfg;
  cfg.truth.box_mass_scale = 10.0;  // 2 kg: the box resists with about 20 N of friction
  tbe::SimulatedPanda sim(kScene, cfg, tbe::Rng(6));
  CHECK(sim.truth_model().body_mass[sim.index().object.body] == doctest::Approx(2.0));
  sim.reset(box_at(0.5, 0.0), kHome);
  const JointVector start = tcp_ik(sim.truth_model(), sim.index(), kHome, {0.5, -0.2, 0.04});
  const JointVector end = tcp_ik(sim.truth_model(), sim.index(), start, {0.5, 0.05, 0.04});
  tbe::ControlLoop loop(sim);
  const JointVector lift = tcp_ik(sim.truth_model(), sim.index(), kHome, {0.5, -0.2, 0.2});
  REQUIRE(tbe::execute_trajectory(loop, quintic(kHome, lift, 1.2)).outcome.reason ==
          MotionEnd::finished);
  REQUIRE(tbe::execute_trajectory(loop, quintic(lift, start, 1.0)).outcome.reason ==
          MotionEnd::finished);
  const tbe::JointTrajectory sweep = quintic(start, end, 1.5);
  const tbe::ExecutionResult r = tbe::execute_trajectory(loop, sweep);
  MESSAGE("sideways push: outcome "
          << std::string(tbe::to_string(r.outcome.reason)) << " after " << r.executed_steps
          << " of " << sweep.steps() << " steps, max force " << r.outcome.max_force
          << " N, z = 1 in " << std::count(r.z.begin(), r.z.end(), 1) << " of " << r.measurements()
          << " measurements");
  CHECK(r.any_contact());
  CHECK(r.outcome.reason == MotionEnd::early_stop_contact_force);
}

TEST_CASE("SimulatedPanda: a large external force triggers the reflex, held until recover()") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(12));
  sim.reset(box_at(0.3, -0.45), kHome);
  tbe::ControlLoopConfig lc;
  tbe::ControlLoop loop(sim, lc);
  loop.set_early_stop_force(std::numeric_limits<double>::infinity());  // only the reflex
  JointVector target = kHome;
  target[0] += 0.5;
  const tbe::JointTrajectory t = quintic(kHome, target, 1.0);
  // 45 N on the hand from cycle 300 on: applied by a callback wrapper through the truth world.
  mjData& d = sim.truth_data();
  const int hand = sim.index().hand_body;
  const tbe::ExecutionResult r = [&] {
    tbe::ExecutionResult res;
    auto cb = [&](const tbe::RobotState& s, std::uint64_t c) {
      if (c == 300) d.xfrc_applied[6 * hand + 1] = 45.0;
      tbe::JointImpedanceCommand cmd;
      const std::size_t k = std::min<std::size_t>(c, t.steps() - 1);
      for (int j = 0; j < 7; ++j) {
        cmd.q_d[j] = t.q_at(k)[j];
        cmd.dq_d[j] = t.dq_at(k)[j];
      }
      cmd.motion_finished = c + 1 >= t.steps();
      (void)s;
      return cmd;
    };
    res.outcome = loop.run(cb);
    return res;
  }();
  MESSAGE("reflex after " << r.outcome.cycles << " cycles: " << r.outcome.message);
  CHECK(r.outcome.reason == MotionEnd::reflex);
  CHECK(r.outcome.cycles > 300);
  CHECK(r.outcome.cycles < 400);
  CHECK(loop.mode() == tbe::LoopMode::reflex);
  d.xfrc_applied[6 * hand + 1] = 0.0;
  const JointVector held = loop.hold_command().q_d;
  CHECK(tbe::execute_trajectory(loop, t).outcome.cycles == 0);  // refused
  loop.hold(800);
  for (int j = 0; j < 7; ++j) CHECK(std::abs(sim.true_q()[j] - held[j]) < 2e-3);
  loop.recover();
  const tbe::ExecutionResult back =
      tbe::execute_trajectory(loop, quintic(sim.read_state().q, kHome, 1.0));
  CHECK(back.outcome.reason == MotionEnd::finished);
}

TEST_CASE("SimulatedPanda: every injected fault ends in a defined state") {
  const JointVector target{0.4, -0.5, 0.2, -2.0, 0.3, 1.8, 0.5};
  const tbe::JointTrajectory t = quintic(kHome, target, 0.6);
  auto run_with = [&](const tbe::FaultConfig& f) {
    tbe::SimulatedPandaConfig cfg;
    cfg.faults = f;
    auto sim = std::make_unique<tbe::SimulatedPanda>(kScene, cfg, tbe::Rng(7));
    sim->reset(box_at(0.3, -0.45), kHome);
    auto loop = std::make_unique<tbe::ControlLoop>(*sim);
    tbe::ExecutionResult r = tbe::execute_trajectory(*loop, t);
    // Whatever happened, the robot can be held and comes to rest with finite state.
    loop->hold(1500);
    const tbe::RobotState s = loop->last_usable_state();
    double speed = 0;
    for (double v : sim->true_dq()) speed = std::max(speed, std::abs(v));
    CHECK(tbe::state_is_finite(s));
    CHECK(speed < 0.01);
    return std::pair{r, loop->mode()};
  };
  SUBCASE("short sensor dropout: reported, motion finishes") {
    tbe::FaultConfig f;
    f.sensor_dropouts = {{100, 5}, {300, 19}};
    const auto [r, mode] = run_with(f);
    CHECK(r.outcome.reason == MotionEnd::finished);
    CHECK(r.outcome.sensor_dropouts == 24);
    CHECK(mode == tbe::LoopMode::ready);
  }
  SUBCASE("long sensor dropout: stopped") {
    tbe::FaultConfig f;
    f.sensor_dropouts = {{200, 25}};
    const auto [r, mode] = run_with(f);
    CHECK(r.outcome.reason == MotionEnd::sensor_dropout);
    CHECK(mode == tbe::LoopMode::stopped);
    CHECK(r.executed_steps == 219);  // the 20th stale state (cycle 219) stops it
  }
  SUBCASE("random dropouts at 1 %: reported, motion finishes") {
    tbe::FaultConfig f;
    f.sensor_dropout_rate = 0.01;
    const auto [r, mode] = run_with(f);
    CHECK(r.outcome.reason == MotionEnd::finished);
    CHECK(r.outcome.sensor_dropouts > 0);
    CHECK(r.outcome.sensor_dropouts < 30);
  }
  SUBCASE("19 missed cycles: finishes") {
    tbe::FaultConfig f;
    f.missed_cycles = {{250, 19}};
    const auto [r, mode] = run_with(f);
    CHECK(r.outcome.reason == MotionEnd::finished);
    CHECK(r.outcome.missed_cycles == 19);
  }
  SUBCASE("20 missed cycles: stopped") {
    tbe::FaultConfig f;
    f.missed_cycles = {{250, 20}};
    const auto [r, mode] = run_with(f);
    CHECK(r.outcome.reason == MotionEnd::missed_cycles);
    CHECK(mode == tbe::LoopMode::stopped);
  }
  SUBCASE("torque bias drift: false contacts, then an early stop or a reflex") {
    tbe::FaultConfig f;
    f.torque_bias_drift = {40, 0, 0, 0, 0, 0, 0};  // Nm/s on joint 1
    const auto [r, mode] = run_with(f);
    CHECK(r.any_contact());
    CHECK((r.outcome.reason == MotionEnd::early_stop_contact_force ||
           r.outcome.reason == MotionEnd::reflex));
  }
}

TEST_CASE("SimulatedPanda: a non-finite trajectory sample holds the last valid set-point") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(8));
  sim.reset(box_at(0.3, -0.45), kHome);
  tbe::ControlLoop loop(sim);
  JointVector target = kHome;
  target[0] += 0.4;
  tbe::JointTrajectory t = quintic(kHome, target, 0.6);
  t.dq[7 * 300 + 2] = std::numeric_limits<double>::quiet_NaN();
  const tbe::ExecutionResult r = tbe::execute_trajectory(loop, t);
  CHECK(r.outcome.reason == MotionEnd::non_finite_command);
  CHECK(r.executed_steps == 300);
  const JointVector held = loop.hold_command().q_d;
  CHECK(held[0] == doctest::Approx(t.q_at(299)[0]));
  loop.hold(500);
  const JointVector q = sim.true_q();
  for (int j = 0; j < 7; ++j) CHECK(std::abs(q[j] - held[j]) < 2e-3);
  CHECK(loop.mode() == tbe::LoopMode::ready);
}

TEST_CASE("SimulatedPanda: the truth world's physics can differ from the scene") {
  tbe::SimulatedPandaConfig cfg;
  cfg.truth.box_mass_scale = 3.0;
  cfg.truth.friction_scale = 0.5;
  cfg.truth.box_size_error = {0.01, 0.0, 0.005};
  tbe::SimulatedPanda sim(kScene, cfg, tbe::Rng(9));
  const mjModel& m = sim.truth_model();
  const tbe::PandaIndex& ix = sim.index();
  CHECK(m.body_mass[ix.object.body] == doctest::Approx(0.6));
  CHECK(m.geom_size[3 * ix.object.geoms.front() + 0] == doctest::Approx(0.06));
  CHECK(m.geom_size[3 * ix.object.geoms.front() + 2] == doctest::Approx(0.035));
  CHECK(ix.object.bound_half[0] == doctest::Approx(0.06));
  CHECK(m.geom_friction[3 * ix.object.geoms.front()] == doctest::Approx(0.5));
  CHECK(m.geom_friction[3 * ix.object.support_geom] == doctest::Approx(0.5));
  // The scene's predefined contact pairs carry their own friction, scaled alike.
  REQUIRE(m.npair > 0);
  for (int p = 0; p < m.npair; ++p) {
    CAPTURE(p);
    CHECK(m.pair_friction[5 * p] == doctest::Approx(0.5));
    CHECK(m.pair_friction[5 * p + 1] == doctest::Approx(0.5));
    CHECK(m.pair_friction[5 * p + 2] == doctest::Approx(0.005));  // torsional: unchanged
  }
  sim.reset(box_at(0.5, 0.1), kHome);
  tbe::ControlLoop loop(sim);
  loop.hold(300);
  // The contacts in use (the box on the table) slide with the scaled friction.
  const mjData& d = sim.truth_data();
  int box_table = 0;
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    if ((con.geom1 == ix.object.support_geom && con.geom2 == ix.object.geoms.front()) ||
        (con.geom2 == ix.object.support_geom && con.geom1 == ix.object.geoms.front())) {
      ++box_table;
      CHECK(con.friction[0] == doctest::Approx(0.5));
    }
  }
  CHECK(box_table > 0);
  const tbe::Pose p = sim.true_box_pose();
  MESSAGE("bigger box after 0.3 s: z = " << p.pos[2] << " m (nominal 0.03 + 0.005)");
  CHECK(std::abs(p.pos[2] - 0.035) < 1e-3);
  CHECK(std::abs(p.pos[0] - 0.5) < 1e-3);
  CHECK_FALSE(sim.box_lifted());
  // The scene file's model is untouched: a second world built from it is nominal.
  tbe::SimulatedPanda nominal(kScene, {}, tbe::Rng(9));
  CHECK(nominal.truth_model().body_mass[ix.object.body] == doctest::Approx(0.2));
}

TEST_CASE("SimulatedPanda: the same seed gives the same run, another seed other noise") {
  auto run = [](std::uint64_t seed) {
    tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(seed));
    sim.reset(box_at(0.3, -0.45), kHome);
    tbe::ControlLoop loop(sim);
    JointVector target = kHome;
    target[1] += 0.3;
    return tbe::execute_trajectory(loop, quintic(kHome, target, 0.3)).final_state;
  };
  const tbe::RobotState a = run(11);
  const tbe::RobotState b = run(11);
  const tbe::RobotState c = run(12);
  CHECK(a.tau_measured == b.tau_measured);
  CHECK(a.tau_ext_estimated == b.tau_ext_estimated);
  CHECK(a.q == b.q);
  CHECK(a.tau_measured != c.tau_measured);
}

TEST_CASE("SimulatedPanda: grasp and lift through the finger servos") {
  tbe::SimulatedPanda sim(kScene, {}, tbe::Rng(10));
  sim.reset(box_at(0.5, 0.0), kHome);
  const JointVector above = tcp_ik(sim.truth_model(), sim.index(), kHome, {0.5, 0.0, 0.16});
  const JointVector grasp = tcp_ik(sim.truth_model(), sim.index(), above, {0.5, 0.0, 0.03});
  const JointVector lifted = tcp_ik(sim.truth_model(), sim.index(), grasp, {0.5, 0.0, 0.15});
  tbe::ControlLoop loop(sim);
  REQUIRE(tbe::execute_trajectory(loop, quintic(kHome, above, 1.5)).outcome.reason ==
          MotionEnd::finished);
  const tbe::ExecutionResult down = tbe::execute_trajectory(loop, quintic(above, grasp, 1.5));
  REQUIRE(down.outcome.reason == MotionEnd::finished);
  CHECK_FALSE(down.any_contact());
  tbe::ExecutionConfig close;
  close.grasp_force = 40;
  const tbe::ExecutionResult squeeze =
      tbe::execute_trajectory(loop, quintic(grasp, grasp, 0.5, 0.0), close);
  CHECK(squeeze.outcome.reason == MotionEnd::finished);
  CHECK(squeeze.final_state.finger_width == doctest::Approx(0.05).epsilon(0.05));
  const tbe::ExecutionResult up =
      tbe::execute_trajectory(loop, quintic(grasp, lifted, 1.5, 0.0), close);
  CHECK(up.outcome.reason == MotionEnd::finished);
  loop.hold(200);
  MESSAGE("lift: box z = " << sim.true_box_pose().pos[2] << " m, finger width "
                           << sim.read_state().finger_width << " m");
  CHECK(sim.box_lifted());
  // The held box's weight (0.2 kg) shows up in the wrench estimate, pointing down.
  CHECK(sim.read_state().wrench_ext[2] == doctest::Approx(-0.2 * 9.81).epsilon(0.25));
}
