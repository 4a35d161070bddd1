#include "tbe/engine/planning/information_gain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "core/headroom.hpp"
#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/uniform_kernel.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

double h_omega_of(const double* cx, const double* cy, const double* cyaw, std::size_t n,
                  std::size_t rho, std::vector<double>& omega, std::vector<double>& scratch) {
  const double* coords[3] = {cx, cy, cyaw};
  kernels::uniform_kernel(coords, n, rho, omega, scratch);
  return kernels::density_terms(omega).h_omega;
}

}  // namespace

void PredictedBelief::resize(std::size_t particles, std::size_t steps) {
  n_particles = particles;
  n_steps = steps;
  const std::size_t n = particles * steps;
  for (auto* v : {&x, &y, &yaw, &distance}) detail::resize_with_headroom(*v, n);
  detail::resize_with_headroom(contact, n);
  detail::resize_with_headroom(moved, steps);
  detail::resize_with_headroom(valid, particles);
}

void PredictedBelief::reserve(std::size_t particles, std::size_t steps) {
  const std::size_t n = particles * steps;
  for (auto* v : {&x, &y, &yaw, &distance}) v->reserve(n);
  contact.reserve(n);
  moved.reserve(steps);
  valid.reserve(particles);
}

void GainWorkspace::reserve(std::size_t n, WeightTerm term) {
  for (auto* v : {&log_w0, &p, &ll1, &ll0, &cx, &cy, &cyaw, &yaw0_unwrapped}) v->resize(n);
  omega.resize(3);
  scratch.resize(
      std::max(kernels::uniform_kernel_scratch_size(n, 3), kernels::pairwise_scratch_size(n)));
  if (term == WeightTerm::history) history.resize(n * n);
}

void information_gain(const Belief& b0, const PredictedBelief& pred, const GainConfig& cfg,
                      const ContactModelConfig& contact, GainWorkspace& ws, GainCurve& out) {
  const std::size_t n = b0.size();
  const std::size_t K = pred.n_steps;
  if (pred.n_particles != n || pred.x.size() != n * K || pred.distance.size() != n * K ||
      pred.contact.size() != n * K || pred.valid.size() != n || pred.moved.size() != K) {
    throw InputError("information_gain: predicted belief does not match the belief's size");
  }
  if (n == 0) throw InputError("information_gain: empty belief");
  if (!std::isfinite(cfg.yaw_scale) || !(cfg.yaw_scale > 0) || !std::isfinite(cfg.lambda_w) ||
      !std::isfinite(cfg.lambda_omega)) {
    throw InputError("information_gain: yaw_scale must be positive and lambdas finite");
  }
  ws.reserve(n, cfg.weight_term);

  // Start belief: weights (diverged particles excluded) and entropy coordinates.
  bool any_valid = false;
  for (std::size_t i = 0; i < n; ++i) {
    ws.log_w0[i] = pred.valid[i] ? b0.log_w[i] : kNegInf;
    any_valid = any_valid || (pred.valid[i] && std::isfinite(b0.log_w[i]));
  }
  detail::assign_with_headroom(out.expected_hw, K, 0.0);
  detail::assign_with_headroom(out.h_omega, K, 0.0);
  detail::assign_with_headroom(out.gain, K, 0.0);
  out.best_step = 0;
  out.best_gain = 0.0;
  if (!any_valid) {
    out.h_w0 = out.h_omega0 = 0.0;
    out.best_gain = -std::numeric_limits<double>::infinity();
    return;
  }
  entropy_coordinates(b0, cfg.yaw_scale, ws.cx.data(), ws.cy.data(), ws.cyaw.data());
  for (std::size_t i = 0; i < n; ++i) ws.yaw0_unwrapped[i] = ws.cyaw[i] / cfg.yaw_scale;
  out.h_w0 = kernels::weight_entropy(ws.log_w0);
  out.h_omega0 =
      h_omega_of(ws.cx.data(), ws.cy.data(), ws.cyaw.data(), n, cfg.rho, ws.omega, ws.scratch);
  if (cfg.weight_term == WeightTerm::history) kernels::history_reset(ws.history, ws.log_w0);

  double h_omega_prev = out.h_omega0;
  for (std::size_t k = 0; k < K; ++k) {
    const std::size_t off = k * n;
    const std::span<const double> dist(pred.distance.data() + off, n);
    const std::span<const std::uint8_t> z(pred.contact.data() + off, n);
    double ehw = 0.0;
    switch (cfg.weight_term) {
      case WeightTerm::grouped:
        kernels::contact_probability(contact.model, contact.params, dist, ws.p);
        ehw = kernels::expected_weight_entropy_grouped(ws.log_w0, ws.p, z);
        break;
      case WeightTerm::pairwise:
        kernels::contact_probability(contact.model, contact.params, dist, ws.p);
        ehw = kernels::expected_weight_entropy_pairwise(ws.log_w0, ws.p, z, ws.scratch);
        break;
      case WeightTerm::history:
        kernels::contact_log_likelihood(contact.model, contact.params, true, dist, ws.ll1);
        kernels::contact_log_likelihood(contact.model, contact.params, false, dist, ws.ll0);
        kernels::history_update(ws.history, ws.ll1, ws.ll0, z);
        ehw = kernels::expected_weight_entropy_history(ws.history, ws.log_w0);
        break;
    }
    // The density term changes only when some particle moved; otherwise reuse the last value.
    double h_om = h_omega_prev;
    if (pred.moved[k]) {
      for (std::size_t i = 0; i < n; ++i) {
        ws.cx[i] = pred.x[off + i];
        ws.cy[i] = pred.y[off + i];
        const double d = wrap_angle(pred.yaw[off + i] - ws.yaw0_unwrapped[i]);
        ws.cyaw[i] = (ws.yaw0_unwrapped[i] + d) * cfg.yaw_scale;
      }
      h_om =
          h_omega_of(ws.cx.data(), ws.cy.data(), ws.cyaw.data(), n, cfg.rho, ws.omega, ws.scratch);
    }
    h_omega_prev = h_om;
    out.expected_hw[k] = ehw;
    out.h_omega[k] = h_om;
    out.gain[k] = cfg.lambda_w * (out.h_w0 - ehw) + cfg.lambda_omega * (out.h_omega0 - h_om);
    if (k == 0 || out.gain[k] > out.best_gain) {
      out.best_gain = out.gain[k];
      out.best_step = k;
    }
  }
}

GainCurve information_gain(const Belief& b0, const PredictedBelief& pred, const GainConfig& cfg,
                           const ContactModelConfig& contact, GainWorkspace& ws) {
  GainCurve c;
  information_gain(b0, pred, cfg, contact, ws, c);
  return c;
}

double density_term(const Belief& b, std::size_t rho, double yaw_scale) {
  const std::size_t n = b.size();
  std::vector<double> cx(n), cy(n), cyaw(n), omega(3),
      scratch(kernels::uniform_kernel_scratch_size(n, 3));
  entropy_coordinates(b, yaw_scale, cx.data(), cy.data(), cyaw.data());
  return h_omega_of(cx.data(), cy.data(), cyaw.data(), n, rho, omega, scratch);
}

}  // namespace tbe
