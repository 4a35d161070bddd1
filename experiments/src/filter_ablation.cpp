#include "tbe/experiments/filter_ablation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <string>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/guard.hpp"
#include "tbe/engine/rollouts/lazy_prediction.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/experiments/paired_statistics.hpp"
#include "tbe/kernels/box_distance.hpp"

namespace tbe {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Where the probe-only rollouts park the box (world x offset, m): far outside the probe's range.
constexpr double kParkedBoxX = 50.0;
// A box slower than this (m/s; yaw rate times yaw_scale added) counts as at rest: frictionloss
// brings a box that is no longer pushed to a stop within a few steps, but not to exactly zero.
constexpr double kRestSpeed = 1e-4;

// Constraint and contact buffer sizes of the filter's model. The planar world has at most one
// probe-box contact (sphere-box) and at most 9 constraint rows (3 frictionloss, 4 for the
// pyramidal condim-3 contact, 2 probe joint limits); MuJoCo's defaults (njmax 500, nconmax 100)
// make an mjData of 3 MB whose reset costs 40 times a physics step. A fuller buffer raises a
// MuJoCo warning, which marks the rollout invalid.
constexpr int kFilterNjmax = 32;
constexpr int kFilterNconmax = 8;

ModelPtr copy_with_timestep(const mjModel& m, double timestep, bool small_buffers) {
  mjModel* copy = nullptr;
  guarded([&] { copy = mj_copyModel(nullptr, &m); });
  if (!copy) throw MujocoError("mj_copyModel failed");
  copy->opt.timestep = timestep;
  if (small_buffers) {
    copy->njmax = std::min(copy->njmax, kFilterNjmax);
    copy->nconmax = std::min(copy->nconmax, kFilterNconmax);
  }
  return adopt_model(copy);
}

// Whole physics steps in `seconds`; throws unless it is one to within 1e-9 relative.
std::size_t whole_steps(double seconds, double timestep, const char* what) {
  const double n = seconds / timestep;
  const double r = std::round(n);
  if (!(r >= 1) || std::abs(n - r) > 1e-9 * r) {
    throw InputError(std::string("filter ablation: ") + what +
                     " must be a whole number of physics steps");
  }
  return static_cast<std::size_t>(r);
}

// Where the planar scene puts things: world coordinates as functions of qpos. The scene's own
// contract (scenes/planar_box.xml), checked here so that a different planar scene fails loudly
// instead of giving wrong distances.
struct PlanarGeometry {
  PlanarIndex ix;
  std::array<double, 3> probe_origin{};  // world probe centre when the probe slides are at qpos0
  std::array<double, 3> box_origin{};    // world box centre when the box joints are at qpos0
  std::array<double, 2> probe_q0{};      // qpos0 of probe_x, probe_y
  std::array<double, 3> box_q0{};        // qpos0 of box_x, box_y, box_yaw
  double probe_radius = 0.0;             // m
};

PlanarGeometry planar_geometry(const mjModel& m, const PlanarIndex& ix, const std::string& name) {
  auto fail = [&](const std::string& why) {
    throw SceneError(name + ": the filter ablation needs " + why);
  };
  auto identity_quat = [](const mjtNum* q) {
    return q[0] == 1 && q[1] == 0 && q[2] == 0 && q[3] == 0;
  };
  auto joint_axis_is = [&](const char* joint, int type, double ax, double ay, double az) {
    const int id = mj_name2id(&m, mjOBJ_JOINT, joint);
    if (id < 0 || m.jnt_type[id] != type) fail(std::string("joint '") + joint + "' of its type");
    const mjtNum* a = m.jnt_axis + 3 * id;
    if (a[0] != ax || a[1] != ay || a[2] != az) {
      fail(std::string("joint '") + joint + "' along a world axis");
    }
    const mjtNum* p = m.jnt_pos + 3 * id;
    if (p[0] != 0 || p[1] != 0 || p[2] != 0) fail(std::string("joint '") + joint + "' at pos 0");
  };
  joint_axis_is("probe_x", mjJNT_SLIDE, 1, 0, 0);
  joint_axis_is("probe_y", mjJNT_SLIDE, 0, 1, 0);
  joint_axis_is("box_x", mjJNT_SLIDE, 1, 0, 0);
  joint_axis_is("box_y", mjJNT_SLIDE, 0, 1, 0);
  joint_axis_is("box_yaw", mjJNT_HINGE, 0, 0, 1);

  PlanarGeometry g;
  g.ix = ix;
  const int probe_body = m.geom_bodyid[ix.probe_geom];
  const int box_body = m.geom_bodyid[ix.box_geom];
  for (int b : {probe_body, box_body}) {
    if (m.body_parentid[b] != 0 || !identity_quat(m.body_quat + 4 * b)) {
      fail("the probe and the box as unrotated children of the world body");
    }
  }
  if (m.geom_type[ix.probe_geom] != mjGEOM_SPHERE) fail("a sphere probe geom");
  for (int geom : {ix.probe_geom, ix.box_geom}) {
    const mjtNum* p = m.geom_pos + 3 * geom;
    if (p[0] != 0 || p[1] != 0 || p[2] != 0 || !identity_quat(m.geom_quat + 4 * geom)) {
      fail("the probe and box geoms at their bodies' origins, unrotated");
    }
  }
  for (int k = 0; k < 3; ++k) {
    g.probe_origin[static_cast<std::size_t>(k)] = m.body_pos[3 * probe_body + k];
    g.box_origin[static_cast<std::size_t>(k)] = m.body_pos[3 * box_body + k];
  }
  for (std::size_t k = 0; k < 2; ++k) g.probe_q0[k] = m.qpos0[ix.probe_qpos[k]];
  for (std::size_t k = 0; k < 3; ++k) g.box_q0[k] = m.qpos0[ix.box_qpos[k]];
  g.probe_radius = m.geom_size[3 * ix.probe_geom];
  return g;
}

kernels::Primitive probe_primitive(const PlanarGeometry& g, double x, double y) {
  kernels::Primitive p;
  p.type = kernels::PrimitiveType::sphere;
  p.size[0] = g.probe_radius;
  p.pos[0] = x;
  p.pos[1] = y;
  p.pos[2] = g.probe_origin[2];
  return p;
}

kernels::BoxPoses box_poses(const Belief& b) {
  return {b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
}

// The measured robot state: the probe's qpos and qvel (probe_x, probe_y).
struct ProbeState {
  std::array<double, 2> q{};
  std::array<double, 2> v{};
};

// Weighted MSE, active shares and ESS / N of `b` against the true pose (x, y, yaw).
AblationOutcome final_outcome(const Belief& b, const std::array<double, 3>& truth, double yaw_scale,
                              double active_threshold, double trigger_threshold) {
  AblationOutcome o;
  const std::vector<double> w = b.weights();
  const auto n = static_cast<double>(b.size());
  // Equal weights normalise to 1 / N only up to rounding; they must all count as uniform.
  const double uniform = (1.0 - 1e-9) / n;
  std::size_t active_count = 0, floor_count = 0, uniform_count = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double ex = b.x[i] - truth[0];
    const double ey = b.y[i] - truth[1];
    const double eyaw = yaw_scale * wrap_angle(b.yaw(i) - truth[2]);
    o.mse += w[i] * (ex * ex + ey * ey + eyaw * eyaw);
    if (w[i] >= active_threshold) ++active_count;
    if (w[i] >= trigger_threshold) ++floor_count;  // exactly the resampling trigger's floor
    if (w[i] >= uniform) ++uniform_count;
  }
  o.ap = static_cast<double>(active_count) / n;
  o.ap_floor = static_cast<double>(floor_count) / n;
  o.ap_uniform = static_cast<double>(uniform_count) / n;
  o.ess_over_n = b.effective_sample_size() / n;
  return o;
}

// Sum of the normal forces of the probe-box contacts of the step just taken, N (MuJoCo's
// contact frame puts the normal first).
double probe_box_force(const mjModel& m, const mjData& d, int probe_geom, int box_geom) {
  double f = 0.0;
  for (int i = 0; i < d.ncon; ++i) {
    const mjContact& c = d.contact[i];
    const bool pair = (c.geom1 == probe_geom && c.geom2 == box_geom) ||
                      (c.geom1 == box_geom && c.geom2 == probe_geom);
    if (!pair || c.efc_address < 0) continue;  // not a constraint: it carries no force
    mjtNum r[6];
    mj_contactForce(&m, &d, i, r);
    f += r[0];
  }
  return f;
}

void write_particles(const Belief& b, std::vector<double>& out) {
  const std::vector<double> w = b.weights();
  out.resize(4 * b.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    out[4 * i + 0] = b.x[i];
    out[4 * i + 1] = b.y[i];
    out[4 * i + 2] = b.yaw(i);
    out[4 * i + 3] = w[i];
  }
}

void copy_poses(const Belief& from, Belief& to) {
  to.x = from.x;
  to.y = from.y;
  to.z = from.z;
  to.qw = from.qw;
  to.qx = from.qx;
  to.qy = from.qy;
  to.qz = from.qz;
}

// Per worker slot: the ground truth's mjData and reused buffers.
struct Workspace {
  DataPtr truth;
  std::array<std::array<double, 2>, 2> sweep{};   // the run's servo targets at t = 0, duration
  std::vector<ProbeState> measured;               // (K + 1) probe state at t_0 .. t_K
  std::vector<std::array<double, 3>> truth_pose;  // (K + 1) true box pose at t_0 .. t_K
  std::vector<std::uint8_t> contact;              // (K) c_k
  std::vector<std::uint8_t> z;                    // (K) z_k
  std::size_t stop_step = 0;                      // the guarded stop's k; 0 = none (yet)
  std::array<double, 2> stop_target{};            // the servo target held from stop_step on
  std::vector<double> force;                      // (K S_t) probe-box normal force per truth step
  std::vector<double> applied;                    // (K S_t x 2) servo target per truth step
  std::vector<double> sensed;                     // (K) low-passed force at t_k
  std::vector<double> probe_only;                 // (S + 1 x 2) probe-only centre in one period
  std::vector<double> near_dist;                  // (S + 1 x N) probe-only distances in one period
  std::vector<double> probe_sweep;                // (S) probe displacement between its samples
  std::vector<double> dist;                       // (N) distances at t_k
  std::vector<double> log_lik;                    // (N)
  std::vector<double> scratch;                    // (M) contact-aware scoring
  std::vector<kernels::Primitive> prim;           // (1)
  std::vector<double> vel_shared;     // (N x 3) box qvel of the binary / smooth particles
  std::vector<double> vel_resampled;  // (N x 3) box qvel of the smooth_resampled particles
  Belief before;                      // smooth_resampled before a resampling step
  std::vector<double> vel_before;     // (N x 3)
};

class Experiment {
 public:
  Experiment(const PlanarScene& scene, const FilterAblationConfig& cfg, const mjModel& filter,
             const mjModel& truth)
      : cfg_(cfg),
        fm_(filter),
        tm_(truth),
        g_(planar_geometry(filter, scene.index, scene.path.string())),
        n_(cfg.particles) {
    steps_ = static_cast<std::size_t>(std::floor(cfg.duration / cfg.period + 1e-9));
    sf_ = whole_steps(cfg.period, fm_.opt.timestep, "the period");
    st_ = whole_steps(cfg.period, tm_.opt.timestep, "the period");
    binary_.model = kernels::ContactModel::binary;
    binary_.params = cfg.contact;
    smooth_.model = kernels::ContactModel::smooth;
    smooth_.params = cfg.contact;
    threshold_ = cfg.resample.weight_floor_factor / static_cast<double>(n_);
    active_ = cfg.ap_threshold_factor / static_cast<double>(n_);
    samples_ = cfg.resample.contact_samples == 0 ? n_ : cfg.resample.contact_samples;
  }

  [[nodiscard]] std::size_t steps() const { return steps_; }
  [[nodiscard]] double threshold() const { return threshold_; }
  [[nodiscard]] double active_threshold() const { return active_; }

  void run(std::size_t r, mjData& d, Workspace& ws, AblationRun& out, AblationTrace* trace) const;

 private:
  // Planned servo target (world x, y) of the run's sweep at time t.
  [[nodiscard]] std::array<double, 2> planned(const Workspace& ws, double t) const {
    const double s = std::clamp(t / cfg_.duration, 0.0, 1.0);
    const double h = s * s * (3.0 - 2.0 * s);
    const auto& a = ws.sweep[0];
    const auto& b = ws.sweep[1];
    return {a[0] + h * (b[0] - a[0]), a[1] + h * (b[1] - a[1])};
  }
  // Executed servo target at time t within period k (t in [t_(k-1), t_k)): the plan, or the
  // target held by the guarded stop. Decided by the period index, not by comparing times, so that
  // the truth and the filters (different timesteps) hold from exactly the same step on.
  [[nodiscard]] std::array<double, 2> target(const Workspace& ws, std::size_t k, double t) const {
    if (ws.stop_step != 0 && k > ws.stop_step) return ws.stop_target;
    return planned(ws, t);
  }
  void set_ctrl(mjData& d, const std::array<double, 2>& world) const {
    for (std::size_t k = 0; k < 2; ++k) {
      d.ctrl[g_.ix.probe_actuator[k]] = world[k] - g_.probe_origin[k] + g_.probe_q0[k];
    }
  }
  void set_probe(mjData& d, const ProbeState& p) const {
    for (std::size_t k = 0; k < 2; ++k) {
      d.qpos[g_.ix.probe_qpos[k]] = p.q[k];
      d.qvel[g_.ix.probe_dof[k]] = p.v[k];
    }
  }
  [[nodiscard]] ProbeState probe_state(const mjData& d) const {
    ProbeState p;
    for (std::size_t k = 0; k < 2; ++k) {
      p.q[k] = d.qpos[g_.ix.probe_qpos[k]];
      p.v[k] = d.qvel[g_.ix.probe_dof[k]];
    }
    return p;
  }
  [[nodiscard]] std::array<double, 2> probe_world(const ProbeState& p) const {
    return {g_.probe_origin[0] + p.q[0] - g_.probe_q0[0],
            g_.probe_origin[1] + p.q[1] - g_.probe_q0[1]};
  }
  // Box pose (x, y, yaw) in the world <-> box qpos.
  void set_box(mjData& d, const std::array<double, 3>& pose) const {
    d.qpos[g_.ix.box_qpos[0]] = pose[0] - g_.box_origin[0] + g_.box_q0[0];
    d.qpos[g_.ix.box_qpos[1]] = pose[1] - g_.box_origin[1] + g_.box_q0[1];
    d.qpos[g_.ix.box_qpos[2]] = pose[2] + g_.box_q0[2];
  }
  [[nodiscard]] std::array<double, 3> box_pose(const mjData& d) const {
    return {g_.box_origin[0] + d.qpos[g_.ix.box_qpos[0]] - g_.box_q0[0],
            g_.box_origin[1] + d.qpos[g_.ix.box_qpos[1]] - g_.box_q0[1],
            d.qpos[g_.ix.box_qpos[2]] - g_.box_q0[2]};
  }
  [[nodiscard]] Pose to_pose(const std::array<double, 3>& p) const {
    return {{p[0], p[1], g_.box_origin[2]}, with_yaw(p[2])};
  }
  // Signed probe-box distance for one probe centre and one box pose, m.
  [[nodiscard]] double distance(Workspace& ws, const std::array<double, 2>& probe,
                                const std::array<double, 3>& box) const {
    ws.prim[0] = probe_primitive(g_, probe[0], probe[1]);
    const Pose p = to_pose(box);
    double out = 0;
    kernels::box_distance(ws.prim, g_.ix.box_half_size,
                          {{&p.pos[0], 1},
                           {&p.pos[1], 1},
                           {&p.pos[2], 1},
                           {&p.quat[0], 1},
                           {&p.quat[1], 1},
                           {&p.quat[2], 1},
                           {&p.quat[3], 1}},
                          {&out, 1});
    return out;
  }

  // The ground truth and its sensor's readings z_k; false if it failed.
  bool simulate_truth(Workspace& ws, AblationRun& out, const std::array<double, 3>& start,
                      const Rng& noise) const;
  // z_k from the sensed force at t_k; starts the guarded stop at the first positive reading.
  void read_sensor(Workspace& ws, std::size_t k, double sensed, const Rng& noise) const;
  // Probe-only rollout of period k into ws.probe_only; false if it failed.
  bool probe_only(mjData& d, Workspace& ws, std::size_t k, AblationRun& out) const;
  // Predicts `b` over period k; writes ws.dist (N) at t_k (NaN for diverged rollouts).
  void predict(Belief& b, std::vector<double>& vel, mjData& d, Workspace& ws, std::size_t k,
               bool lazy, AblationRun& out, std::uint32_t& dropped) const;
  void update(Belief& b, const MeasurementConfig& mc, Workspace& ws, std::size_t k) const;
  void resample(Belief& b, std::vector<double>& vel, Workspace& ws, std::size_t k,
                const Rng& run_rng, AblationOutcome& o) const;
  void contact_aware(Belief& b, Workspace& ws, std::size_t k, const Rng& iteration) const;

  const FilterAblationConfig& cfg_;
  const mjModel& fm_;
  const mjModel& tm_;
  PlanarGeometry g_;
  std::size_t n_;
  std::size_t steps_ = 0;  // K
  std::size_t sf_ = 0;     // filter physics steps per period
  std::size_t st_ = 0;     // truth physics steps per period
  MeasurementConfig binary_, smooth_;
  double threshold_ = 0;
  double active_ = 0;
  std::size_t samples_ = 0;  // M
};

bool Experiment::simulate_truth(Workspace& ws, AblationRun& out, const std::array<double, 3>& start,
                                const Rng& noise) const {
  mjData& td = *ws.truth;
  reset_rollout_data(tm_, td);
  ProbeState p0;
  for (std::size_t k = 0; k < 2; ++k)
    p0.q[k] = ws.sweep[0][k] - g_.probe_origin[k] + g_.probe_q0[k];
  set_probe(td, p0);
  set_box(td, start);
  ws.measured[0] = p0;
  ws.truth_pose[0] = start;
  ws.stop_step = 0;
  const double dt = tm_.opt.timestep;
  // The low-pass's exact discretisation for a force held over one step; no lag: the force itself.
  const double gain = cfg_.force_lag > 0 ? -std::expm1(-dt / cfg_.force_lag) : 1.0;
  double sensed = 0.0;
  for (std::size_t k = 1; k <= steps_; ++k) {
    for (std::size_t j = 0; j < st_; ++j) {
      const std::size_t step = (k - 1) * st_ + j;
      const std::array<double, 2> u = target(ws, k, static_cast<double>(step) * dt);
      set_ctrl(td, u);
      if (step_checked(tm_, td) != RolloutFailure::none) return false;
      ++out.physics_steps;
      const double f = probe_box_force(tm_, td, g_.ix.probe_geom, g_.ix.box_geom);
      sensed += gain * (f - sensed);
      ws.force[step] = f;
      ws.applied[2 * step] = u[0];
      ws.applied[2 * step + 1] = u[1];
    }
    ws.measured[k] = probe_state(td);
    ws.truth_pose[k] = box_pose(td);
    ws.contact[k - 1] = distance(ws, probe_world(ws.measured[k]), ws.truth_pose[k]) <= 0.0;
    read_sensor(ws, k, sensed, noise);
  }
  return true;
}

void Experiment::read_sensor(Workspace& ws, std::size_t k, double sensed, const Rng& noise) const {
  Rng e = noise.split(k);
  ws.sensed[k - 1] = sensed;
  ws.z[k - 1] = sensed + cfg_.force_noise * e.normal() > cfg_.force_threshold ? 1 : 0;
  if (cfg_.guarded_stop && ws.z[k - 1] != 0 && ws.stop_step == 0) {
    ws.stop_step = k;
    ws.stop_target = planned(ws, static_cast<double>(k) * cfg_.period);
  }
}

bool Experiment::probe_only(mjData& d, Workspace& ws, std::size_t k, AblationRun& out) const {
  reset_rollout_data(fm_, d);
  set_probe(d, ws.measured[k - 1]);
  set_box(d, {kParkedBoxX, 0.0, 0.0});
  const double dt = fm_.opt.timestep;
  auto record = [&](std::size_t j) {
    const auto p = probe_world(probe_state(d));
    ws.probe_only[2 * j] = p[0];
    ws.probe_only[2 * j + 1] = p[1];
  };
  record(0);
  for (std::size_t j = 0; j < sf_; ++j) {
    set_ctrl(d, target(ws, k, static_cast<double>((k - 1) * sf_ + j) * dt));
    if (step_checked(fm_, d) != RolloutFailure::none) return false;
    ++out.physics_steps;
    record(j + 1);
  }
  return true;
}

void Experiment::predict(Belief& b, std::vector<double>& vel, mjData& d, Workspace& ws,
                         std::size_t k, bool lazy, AblationRun& out, std::uint32_t& dropped) const {
  const std::size_t s_count = sf_ + 1;
  if (lazy) {
    for (std::size_t j = 0; j < s_count; ++j) {
      ws.prim[0] = probe_primitive(g_, ws.probe_only[2 * j], ws.probe_only[2 * j + 1]);
      kernels::box_distance(ws.prim, g_.ix.box_half_size, box_poses(b),
                            std::span<double>(ws.near_dist).subspan(j * n_, n_));
    }
    // The probe (a sphere) moves rigidly: its sweep between samples is its centre's.
    for (std::size_t j = 0; j + 1 < s_count; ++j) {
      ws.probe_sweep[j] = std::hypot(ws.probe_only[2 * j + 2] - ws.probe_only[2 * j],
                                     ws.probe_only[2 * j + 3] - ws.probe_only[2 * j + 1]);
    }
  }
  const double dt = fm_.opt.timestep;
  for (std::size_t i = 0; i < n_; ++i) {
    double* v = vel.data() + 3 * i;
    const bool resting = v[0] == 0 && v[1] == 0 && v[2] == 0;
    if (lazy && resting) {
      // The lazy prediction's rule (tbe::touch_window) over the probe-only samples.
      const TouchWindow w =
          touch_window(ws.near_dist.data() + i, n_, ws.probe_sweep, cfg_.near_contact_margin);
      if (!w.any) {  // the box rests where it is; the probe moves as if it were absent
        ws.dist[i] = ws.near_dist[sf_ * n_ + i];
        continue;
      }
    }
    reset_rollout_data(fm_, d);
    set_probe(d, ws.measured[k - 1]);
    set_box(d, {b.x[i], b.y[i], b.yaw(i)});
    for (std::size_t c = 0; c < 3; ++c) d.qvel[g_.ix.box_dof[c]] = v[c];
    bool ok = true;
    for (std::size_t j = 0; j < sf_ && ok; ++j) {
      set_ctrl(d, target(ws, k, static_cast<double>((k - 1) * sf_ + j) * dt));
      ok = step_checked(fm_, d) == RolloutFailure::none;
      ++out.physics_steps;
    }
    if (!ok) {  // never scored as if it were real: weight 0 in the update
      ws.dist[i] = kNaN;
      v[0] = v[1] = v[2] = 0.0;
      ++dropped;
      continue;
    }
    for (std::size_t c = 0; c < 3; ++c) v[c] = d.qvel[g_.ix.box_dof[c]];
    if (std::hypot(v[0], v[1]) + std::abs(v[2]) * cfg_.yaw_scale < kRestSpeed) {
      v[0] = v[1] = v[2] = 0.0;
    }
    const std::array<double, 3> pose = box_pose(d);
    b.set_pose(i, to_pose(pose));
    ws.dist[i] = distance(ws, probe_world(probe_state(d)), pose);
  }
}

void Experiment::update(Belief& b, const MeasurementConfig& mc, Workspace& ws,
                        std::size_t k) const {
  sequence_log_likelihood(mc, std::span<const std::uint8_t>(&ws.z[k - 1], 1), ws.dist, ws.log_lik);
  update_weights(b, ws.log_lik);
}

void Experiment::resample(Belief& b, std::vector<double>& vel, Workspace& ws, std::size_t k,
                          const Rng& run_rng, AblationOutcome& o) const {
  if (!needs_resampling(b, cfg_.resample.weight_floor_factor)) return;
  const Rng iteration = run_rng.split(RngPurpose::resample).split(k);
  ws.before = b;
  ws.vel_before = vel;
  if (ws.z[k - 1] == 0) {
    systematic_resample(b, iteration, cfg_.resample.systematic_jitter);
    ++o.resample_systematic;
  } else {
    contact_aware(b, ws, k, iteration);
    ++o.resample_contact;
  }
  // Each particle takes the box velocity of the nearest particle before resampling (its ancestor
  // for every unjittered copy and every particle contact-aware resampling kept).
  for (std::size_t i = 0; i < n_; ++i) {
    std::size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < n_; ++j) {
      const double dx = b.x[i] - ws.before.x[j], dy = b.y[i] - ws.before.y[j];
      const double dyaw = cfg_.yaw_scale * wrap_angle(b.yaw(i) - ws.before.yaw(j));
      const double d2 = dx * dx + dy * dy + dyaw * dyaw;
      if (d2 < best_d2) {
        best_d2 = d2;
        best = j;
      }
    }
    for (std::size_t c = 0; c < 3; ++c) vel[3 * i + c] = ws.vel_before[3 * best + c];
  }
}

void Experiment::contact_aware(Belief& b, Workspace& ws, std::size_t k,
                               const Rng& iteration) const {
  const auto probe = probe_world(ws.measured[k]);
  const ScoreFn score = [&](const Belief& c, std::span<double> scores) {
    ws.prim[0] = probe_primitive(g_, probe[0], probe[1]);
    ws.scratch.resize(c.size());
    kernels::box_distance(ws.prim, g_.ix.box_half_size, box_poses(c), ws.scratch);
    // Eq. 21 as the filters score readings: a penetrating candidate is in contact (distance 0).
    kernels::contact_log_likelihood(kernels::ContactModel::smooth, cfg_.contact, true, ws.scratch,
                                    scores);
  };
  contact_aware_resample(b, score, samples_, cfg_.resample.contact_noise, iteration,
                         cfg_.resample.weight_floor_factor);
}

void Experiment::run(std::size_t r, mjData& d, Workspace& ws, AblationRun& out,
                     AblationTrace* trace) const {
  out = AblationRun{};
  const Rng run_rng = Rng(cfg_.seed).split(RngPurpose::experiment).split(r);

  // Truth and the robot's estimate of it.
  Rng tr = run_rng.split(RngPurpose::true_pose);
  std::array<double, 3> truth{};
  truth[0] = g_.box_origin[0] + tr.normal(0.0, cfg_.truth_sigma_pos);
  truth[1] = g_.box_origin[1] + tr.normal(0.0, cfg_.truth_sigma_pos);
  truth[2] = tr.normal(0.0, cfg_.truth_sigma_yaw);
  std::array<double, 3> mu{};
  mu[0] = truth[0] + tr.normal(0.0, cfg_.belief_sigma_pos);
  mu[1] = truth[1] + tr.normal(0.0, cfg_.belief_sigma_pos);
  mu[2] = truth[2] + tr.normal(0.0, cfg_.belief_sigma_yaw);

  // The sweep, planned on the estimate.
  Rng sw = run_rng.split(RngPurpose::candidate_point);
  const double phi = sw.uniform(0.0, 2.0 * std::numbers::pi);
  const double offset = sw.uniform(-cfg_.sweep_offset, cfg_.sweep_offset);
  const double ux = std::cos(phi), uy = std::sin(phi);
  const double cx = mu[0] - offset * uy, cy = mu[1] + offset * ux;
  ws.sweep[0] = {cx - cfg_.sweep_before * ux, cy - cfg_.sweep_before * uy};
  ws.sweep[1] = {cx + cfg_.sweep_after * ux, cy + cfg_.sweep_after * uy};

  // The initial belief.
  PriorConfig prior;
  prior.modes[0] = prior.modes[1] = to_pose(mu);
  prior.sigma_pos = cfg_.belief_sigma_pos;
  prior.sigma_yaw = cfg_.belief_sigma_yaw;
  Belief shared = sample_prior(prior, n_, run_rng.split(RngPurpose::prior));
  if (trace) {
    trace->truth_start = truth;
    trace->estimate = mu;
    trace->sweep_start = ws.sweep[0];
    trace->sweep_end = ws.sweep[1];
    write_particles(shared, trace->initial);
  }
  out.initial_mse = final_outcome(shared, truth, cfg_.yaw_scale, active_, threshold_).mse;

  if (!simulate_truth(ws, out, truth, run_rng.split(RngPurpose::sensor_noise))) return;
  for (std::size_t k = 1; k <= steps_; ++k) {
    out.contact_steps += ws.contact[k - 1];
    out.positives += ws.z[k - 1];
  }
  out.stop_step = static_cast<std::uint32_t>(ws.stop_step);

  // The three filters. binary and smooth share their particles (no resampling).
  ws.vel_shared.assign(3 * n_, 0.0);
  ws.vel_resampled.assign(3 * n_, 0.0);
  Belief smooth = shared;
  Belief resampled = shared;
  auto& ob = out.outcome[static_cast<std::size_t>(AblationVariant::binary)];
  auto& os = out.outcome[static_cast<std::size_t>(AblationVariant::smooth)];
  auto& orr = out.outcome[static_cast<std::size_t>(AblationVariant::smooth_resampled)];
  std::uint32_t shared_dropped = 0;
  for (std::size_t k = 1; k <= steps_; ++k) {
    const bool lazy = cfg_.mode == PredictMode::lazy && probe_only(d, ws, k, out);
    predict(shared, ws.vel_shared, d, ws, k, lazy, out, shared_dropped);
    update(shared, binary_, ws, k);
    copy_poses(shared, smooth);
    update(smooth, smooth_, ws, k);
    predict(resampled, ws.vel_resampled, d, ws, k, lazy, out, orr.dropped);
    update(resampled, smooth_, ws, k);
    resample(resampled, ws.vel_resampled, ws, k, run_rng, orr);
  }

  const std::array<double, 3> truth_end = ws.truth_pose[steps_];
  out.truth_shift_xy = std::hypot(truth_end[0] - truth[0], truth_end[1] - truth[1]);
  out.truth_shift_yaw = std::abs(wrap_angle(truth_end[2] - truth[2]));
  const double s = cfg_.yaw_scale;
  const AblationOutcome fb = final_outcome(shared, truth_end, s, active_, threshold_);
  const AblationOutcome fs = final_outcome(smooth, truth_end, s, active_, threshold_);
  const AblationOutcome fr = final_outcome(resampled, truth_end, s, active_, threshold_);
  ob = fb;
  os = fs;
  ob.dropped = os.dropped = shared_dropped;
  orr.mse = fr.mse;
  orr.ap = fr.ap;
  orr.ap_floor = fr.ap_floor;
  orr.ap_uniform = fr.ap_uniform;
  orr.ess_over_n = fr.ess_over_n;
  out.valid = true;

  if (trace) {
    trace->truth_end = truth_end;
    trace->probe.resize(2 * (steps_ + 1));
    for (std::size_t k = 0; k <= steps_; ++k) {
      const auto p = probe_world(ws.measured[k]);
      trace->probe[2 * k] = p[0];
      trace->probe[2 * k + 1] = p[1];
    }
    trace->contact = ws.contact;
    trace->z = ws.z;
    trace->force = ws.force;
    trace->target = ws.applied;
    trace->sensed = ws.sensed;
    write_particles(shared, trace->final[0]);
    write_particles(smooth, trace->final[1]);
    write_particles(resampled, trace->final[2]);
  }
}

void validate(const FilterAblationConfig& c) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw InputError(std::string("filter ablation: ") + what);
  };
  require(c.runs >= 1, "runs must be >= 1");
  require(c.particles >= 1, "particles must be >= 1");
  require(c.batch_runs >= 1, "batch_runs must be >= 1");
  auto timestep_ok = [](double t) { return t > 0 && t <= 0.02; };
  require(timestep_ok(c.filter_timestep), "filter_timestep must be in (0, 0.02] s");
  require(c.truth_timestep == 0 || timestep_ok(c.truth_timestep),
          "truth_timestep must be 0 or in (0, 0.02] s");
  require(std::isfinite(c.duration) && std::isfinite(c.period) && c.period > 0 &&
              c.duration >= c.period,
          "duration and period must be finite with duration >= period > 0");
  for (double v : {c.truth_sigma_pos, c.truth_sigma_yaw, c.belief_sigma_pos, c.belief_sigma_yaw,
                   c.sweep_before, c.sweep_after, c.sweep_offset, c.yaw_scale}) {
    require(std::isfinite(v) && v >= 0,
            "standard deviations, sweep lengths and yaw_scale "
            "must be finite and >= 0");
  }
  require(c.sweep_before + c.sweep_after > 0, "the sweep must have a length");
  require(std::isfinite(c.near_contact_margin) && c.near_contact_margin > 0,
          "near_contact_margin must be finite and > 0");
  require(std::isfinite(c.force_threshold) && c.force_threshold > 0,
          "force_threshold must be finite and > 0 N");
  require(std::isfinite(c.force_noise) && c.force_noise >= 0,
          "force_noise must be finite and >= 0 N");
  require(std::isfinite(c.force_lag) && c.force_lag >= 0, "force_lag must be finite and >= 0 s");
  require(std::isfinite(c.resample.weight_floor_factor) && c.resample.weight_floor_factor >= 0 &&
              c.resample.weight_floor_factor <= 1,
          "weight_floor_factor must be in [0, 1]");
  require(std::isfinite(c.ap_threshold_factor) && c.ap_threshold_factor > 0 &&
              c.ap_threshold_factor <= 1,
          "ap_threshold must be in (0, 1] (a share of 1 / N)");
  try {
    kernels::validate(c.contact);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("filter ablation: ") + e.what());
  }
}

}  // namespace

std::string_view to_string(AblationVariant v) noexcept {
  switch (v) {
    case AblationVariant::binary:
      return "binary";
    case AblationVariant::smooth:
      return "smooth";
    case AblationVariant::smooth_resampled:
      return "smooth_resampled";
  }
  return "unknown";
}

AblationStats summarise(const std::vector<AblationRun>& runs, AblationVariant v,
                        bool contact_only) {
  AblationStats s;
  const auto vi = static_cast<std::size_t>(v);
  auto counted = [&](const AblationRun& r) {
    return r.valid && (!contact_only || r.contact_steps > 0);
  };
  for (const AblationRun& r : runs) {
    if (!counted(r)) continue;
    ++s.count;
    const AblationOutcome& o = r.outcome[vi];
    s.mse_mean += o.mse;
    s.prior_mse_mean += r.initial_mse;
    s.ap_mean += o.ap;
    s.ap_floor_mean += o.ap_floor;
    s.ap_uniform_mean += o.ap_uniform;
    s.ess_over_n_mean += o.ess_over_n;
  }
  if (s.count == 0) return s;
  const auto n = static_cast<double>(s.count);
  s.mse_mean /= n;
  s.prior_mse_mean /= n;
  s.ap_mean /= n;
  s.ap_floor_mean /= n;
  s.ap_uniform_mean /= n;
  s.ess_over_n_mean /= n;
  s.mse_over_prior = s.prior_mse_mean > 0 ? s.mse_mean / s.prior_mse_mean : kNaN;
  if (s.count < 2) return s;
  auto sq = [](double d) { return d * d; };
  for (const AblationRun& r : runs) {
    if (!counted(r)) continue;
    const AblationOutcome& o = r.outcome[vi];
    s.mse_std += sq(o.mse - s.mse_mean);
    s.ap_std += sq(o.ap - s.ap_mean);
    s.ap_floor_std += sq(o.ap_floor - s.ap_floor_mean);
    s.ap_uniform_std += sq(o.ap_uniform - s.ap_uniform_mean);
    s.ess_over_n_std += sq(o.ess_over_n - s.ess_over_n_mean);
  }
  for (double* x : {&s.mse_std, &s.ap_std, &s.ap_floor_std, &s.ap_uniform_std, &s.ess_over_n_std}) {
    *x = std::sqrt(*x / (n - 1));
  }
  return s;
}

AblationDisplacement summarise_displacement(const std::vector<AblationRun>& runs) {
  std::vector<double> xy, yaw;
  for (const AblationRun& r : runs) {
    if (!r.valid) continue;
    xy.push_back(r.truth_shift_xy);
    yaw.push_back(r.truth_shift_yaw);
  }
  AblationDisplacement d;
  if (xy.empty()) return d;
  const auto n = static_cast<double>(xy.size());
  for (std::size_t i = 0; i < xy.size(); ++i) {
    d.xy_mean += xy[i] / n;
    d.yaw_mean += yaw[i] / n;
  }
  d.xy_median = sample_quantile(xy, 0.5);
  d.xy_p95 = sample_quantile(xy, 0.95);
  d.yaw_median = sample_quantile(yaw, 0.5);
  d.yaw_p95 = sample_quantile(yaw, 0.95);
  return d;
}

FilterAblationResult run_filter_ablation(const PlanarScene& scene, const FilterAblationConfig& cfg,
                                         int threads, const AblationProgress& progress) {
  validate(cfg);
  if (!scene.model) throw InputError("filter ablation: the scene has no model");
  FilterAblationResult res;
  res.config = cfg;
  FilterAblationConfig& c = res.config;
  const auto& half = scene.index.box_half_size;
  if (c.yaw_scale == 0) c.yaw_scale = std::max({half[0], half[1], half[2]});
  if (c.truth_timestep == 0) c.truth_timestep = scene.model->opt.timestep;

  const ModelPtr filter_model = copy_with_timestep(*scene.model, c.filter_timestep, true);
  const ModelPtr truth_model = c.truth_timestep == scene.model->opt.timestep
                                   ? scene.model
                                   : copy_with_timestep(*scene.model, c.truth_timestep, false);
  const Experiment exp(scene, c, *filter_model, *truth_model);
  res.steps = exp.steps();
  res.active_threshold = exp.active_threshold();
  res.trigger_threshold = exp.threshold();

  RolloutPool pool(filter_model, threads);
  res.threads = pool.slots();
  const std::size_t k = exp.steps();
  const std::size_t s_count = whole_steps(c.period, c.filter_timestep, "the period") + 1;
  const std::size_t truth_steps = k * whole_steps(c.period, c.truth_timestep, "the period");
  std::vector<Workspace> ws(pool.slots());
  for (Workspace& w : ws) {
    w.truth = make_data(*truth_model, "filter ablation");
    w.measured.resize(k + 1);
    w.truth_pose.resize(k + 1);
    w.contact.resize(k);
    w.z.resize(k);
    w.force.resize(truth_steps);
    w.applied.resize(2 * truth_steps);
    w.sensed.resize(k);
    w.probe_only.resize(2 * s_count);
    w.near_dist.resize(s_count * c.particles);
    w.probe_sweep.resize(s_count - 1);
    w.dist.resize(c.particles);
    w.log_lik.resize(c.particles);
    w.prim.resize(1);
  }

  res.runs.resize(c.runs);
  res.traces.resize(std::min(c.record_runs, c.runs));
  for (std::size_t start = 0; start < c.runs; start += c.batch_runs) {
    const std::size_t count = std::min(c.batch_runs, c.runs - start);
    pool.for_each(count, [&](std::size_t i, std::size_t slot, mjData& d) {
      const std::size_t r = start + i;
      exp.run(r, d, ws[slot], res.runs[r], r < res.traces.size() ? &res.traces[r] : nullptr);
    });
    if (progress) progress(start + count, c.runs);
  }

  for (AblationVariant v : kAllAblationVariants) {
    res.stats[static_cast<std::size_t>(v)] = summarise(res.runs, v);
  }
  for (const AblationRun& r : res.runs) {
    res.physics_steps += r.physics_steps;
    if (!r.valid) continue;
    ++res.valid_runs;
    if (r.contact_steps > 0) ++res.contact_runs;
    if (r.stop_step > 0) ++res.stopped_runs;
    res.initial_mse_mean += r.initial_mse;
  }
  if (res.valid_runs > 0) res.initial_mse_mean /= static_cast<double>(res.valid_runs);
  res.displacement = summarise_displacement(res.runs);
  return res;
}

}  // namespace tbe
