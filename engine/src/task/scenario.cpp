#include "tbe/engine/task/scenario.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/data.hpp"

namespace tbe {
namespace {

const double* reference_qpos(const PandaScene& s) {
  const mjModel& m = *s.model;
  return s.index.home_key >= 0 ? m.key_qpos + static_cast<long>(s.index.home_key) * m.nq : m.qpos0;
}

std::string shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

void validate_box_position(const PandaScene& scene, double x, double y, std::string_view what) {
  const std::string where = std::string(what) + ": centre (" + shown(x) + ", " + shown(y) + ")";
  if (!std::isfinite(x) || !std::isfinite(y)) throw InputError(where + " is not finite");
  // The base and the table where the reference configuration puts them.
  const mjModel& m = *scene.model;
  const DataPtr d = make_data(m, "validate_box_position");
  std::copy_n(reference_qpos(scene), m.nq, d->qpos);
  mj_kinematics(&m, d.get());
  const int t = scene.index.object.support_geom;
  if (t >= 0 && (m.geom_type[t] == mjGEOM_PLANE || m.geom_type[t] == mjGEOM_BOX)) {
    const double* c = d->geom_xpos + 3 * t;
    const double* r = d->geom_xmat + 9 * t;  // row-major: column k is the geom's axis k
    const double dx = x - c[0], dy = y - c[1];
    const std::array<double, 2> local{r[0] * dx + r[3] * dy, r[1] * dx + r[4] * dy};
    for (int k = 0; k < 2; ++k) {
      const double h = m.geom_size[3 * t + k];
      if (h > 0 && std::abs(local[k]) > h) {
        // The top's extent in world x and y (of its rotated rectangle).
        const double h0 = m.geom_size[3 * t], h1 = m.geom_size[3 * t + 1];
        const double ex = std::abs(r[0]) * h0 + std::abs(r[1]) * h1;
        const double ey = std::abs(r[3]) * h0 + std::abs(r[4]) * h1;
        throw InputError(where + " is off the table (its top spans x in [" + shown(c[0] - ex) +
                         ", " + shown(c[0] + ex) + "], y in [" + shown(c[1] - ey) + ", " +
                         shown(c[1] + ey) + "] m)");
      }
    }
  }
  const double* base = d->xpos + 3 * scene.index.robot_bodies.front();  // link0
  const double dist = std::hypot(x - base[0], y - base[1]);
  if (dist > kArmReach) {
    throw InputError(where + " is " + shown(dist) + " m from the robot's base, beyond the arm's " +
                     "reach (" + shown(kArmReach) + " m)");
  }
  if (dist < kMinBaseDistance) {
    throw InputError(where + " is " + shown(dist) + " m from the robot's base, closer than " +
                     shown(kMinBaseDistance) + " m (the object would stand in the base)");
  }
}

Pose nominal_box_pose(const PandaScene& s) {
  return s.index.object.nominal;
}

JointState home_state(const PandaScene& s) {
  const double* q = reference_qpos(s);
  JointState r;
  // Clamped to the joint ranges: a scene without a home keyframe has qpos0 = 0, outside joint4's.
  for (int j = 0; j < s.index.joints; ++j) {
    r.q[j] = std::clamp(q[s.index.arm_qpos[j]], s.index.q_min[j], s.index.q_max[j]);
  }
  for (int f = 0; f < 2; ++f) r.finger_q[f] = q[s.index.finger_qpos[f]];
  return r;
}

PriorConfig bimodal_prior(const Pose& centre, const PriorModes& modes, double sigma_pos,
                          double sigma_yaw) {
  validate(centre, "bimodal_prior: centre");
  if (!std::isfinite(modes.offset[0]) || !std::isfinite(modes.offset[1])) {
    throw InputError("bimodal_prior: the offset must be finite");
  }
  PriorConfig cfg;
  cfg.modes = {centre, centre};
  for (int k = 0; k < 2; ++k) {
    cfg.modes[0].pos[k] += modes.offset[k];
    cfg.modes[1].pos[k] -= modes.offset[k];
  }
  cfg.sigma_pos = sigma_pos;
  cfg.sigma_yaw = sigma_yaw;
  return cfg;
}

std::string_view to_string(TruthDraw t) {
  switch (t) {
    case TruthDraw::nominal_uniform:
      return "nominal_uniform";
    case TruthDraw::mixture:
      return "mixture";
    case TruthDraw::mode_centre:
      return "mode_centre";
  }
  return "?";
}

std::string_view to_string(PriorPlacement p) {
  return p == PriorPlacement::around_truth ? "around_truth" : "fixed";
}

void validate(const ScenarioConfig& s) {
  if (s.name.empty() || s.name.size() > 64)
    throw InputError("scenario name must be 1-64 characters");
  for (const char ch : s.name) {
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' && ch != '-') {
      throw InputError("scenario name may hold letters, digits, '_' and '-' only");
    }
  }
  double sum = 0;
  for (const ScenarioMode& m : s.modes) {
    if (!std::isfinite(m.x) || !std::isfinite(m.y) || !std::isfinite(m.yaw)) {
      throw InputError("scenario mode centres must be finite");
    }
    if (!std::isfinite(m.weight) || m.weight < 0) {
      throw InputError("scenario mode weights must be finite and >= 0");
    }
    sum += m.weight;
  }
  if (!s.modes.empty() && !(sum > 0)) throw InputError("scenario mode weights must not all be 0");
  if (s.prior == PriorPlacement::around_truth) {
    if (!s.modes.empty())
      throw InputError("a scenario with its prior around the truth has no modes");
    if (s.truth != TruthDraw::nominal_uniform) {
      throw InputError("scenario truth '" + std::string(to_string(s.truth)) +
                       "' is drawn from the prior, so the prior cannot be placed around it");
    }
  }
}

PriorConfig scenario_prior(const PandaScene& scene, const ScenarioConfig& s,
                           const PriorModes& offset, double sigma_pos, double sigma_yaw) {
  if (s.prior != PriorPlacement::fixed) {
    throw InputError("scenario_prior: the scenario's prior is placed around the truth");
  }
  const Pose nominal = nominal_box_pose(scene);
  PriorConfig cfg;
  cfg.modes.clear();
  if (s.modes.empty()) {
    for (const double side : {-1.0, 1.0}) {
      Pose p = nominal;
      for (int k = 0; k < 2; ++k) p.pos[k] += side * offset.offset[k];
      validate_box_position(scene, p.pos[0], p.pos[1],
                            side < 0 ? "prior_offset (the mode at nominal - offset)"
                                     : "prior_offset (the mode at nominal + offset)");
      cfg.modes.push_back(p);
      cfg.weights.push_back(0.5);
    }
  }
  for (std::size_t k = 0; k < s.modes.size(); ++k) {
    const ScenarioMode& m = s.modes[k];
    validate_box_position(scene, m.x, m.y, "scenario.modes[" + std::to_string(k) + "]");
    Pose p = nominal;
    p.pos[0] = m.x;
    p.pos[1] = m.y;
    p.quat = with_yaw(m.yaw - yaw_of(nominal.quat), nominal.quat);
    cfg.modes.push_back(p);
    cfg.weights.push_back(m.weight);
  }
  cfg.sigma_pos = sigma_pos;
  cfg.sigma_yaw = sigma_yaw;
  return cfg;
}

}  // namespace tbe
