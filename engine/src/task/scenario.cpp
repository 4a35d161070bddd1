#include "tbe/engine/task/scenario.hpp"

#include <cctype>
#include <cmath>
#include <string>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

const double* reference_qpos(const PandaScene& s) {
  const mjModel& m = *s.model;
  return s.index.home_key >= 0 ? m.key_qpos + static_cast<long>(s.index.home_key) * m.nq : m.qpos0;
}

}  // namespace

Pose nominal_box_pose(const PandaScene& s) {
  const double* q = reference_qpos(s) + s.index.box_qpos;
  return {{q[0], q[1], q[2]}, {q[3], q[4], q[5], q[6]}};
}

JointState home_state(const PandaScene& s) {
  const double* q = reference_qpos(s);
  JointState r;
  for (int j = 0; j < kArmDof; ++j) r.q[j] = q[s.index.arm_qpos[j]];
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
      cfg.modes.push_back(p);
      cfg.weights.push_back(0.5);
    }
  }
  for (const ScenarioMode& m : s.modes) {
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
