#include "tbe/kernels/likelihood.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "simd/dispatch.hpp"

namespace tbe::kernels {
namespace {

void require_same_length(std::size_t a, std::size_t b, const char* kernel) {
  if (a != b) {
    throw std::invalid_argument(std::string(kernel) + ": output has " + std::to_string(b) +
                                " entries, distance has " + std::to_string(a));
  }
}

simd::ProbabilityCoefficients probability_coefficients(ContactModel model,
                                                       const ContactModelParams& params) {
  validate(params);
  simd::ProbabilityCoefficients c;
  c.model = model;
  c.gamma = params.gamma;
  c.alpha_tp = params.alpha_tp;
  c.alpha_fp = params.alpha_fp;
  c.delta = params.alpha_tp - params.alpha_fp;
  return c;
}

// log P(z | d) = logaddexp(log A - g, log B + log(-expm1(-g))), g = gamma max(d, 0): see
// simd::LogLikelihoodCoefficients.
simd::LogLikelihoodCoefficients log_likelihood_coefficients(ContactModel model,
                                                            const ContactModelParams& params,
                                                            bool z) {
  validate(params);
  simd::LogLikelihoodCoefficients c;
  c.model = model;
  c.gamma = params.gamma;
  c.log_in = z ? std::log(params.alpha_tp) : std::log1p(-params.alpha_tp);
  c.log_out = z ? std::log(params.alpha_fp) : std::log1p(-params.alpha_fp);
  return c;
}

double clamp_below_zero(double d) {
  return d < 0.0 ? 0.0 : d;
}  // keeps NaN

double probability_scalar(const simd::ProbabilityCoefficients& c, double d) {
  if (c.model == ContactModel::binary) {
    return d <= 0.0 ? c.alpha_tp : (std::isnan(d) ? d : c.alpha_fp);
  }
  return c.alpha_fp + c.delta * std::exp(-c.gamma * clamp_below_zero(d));
}

double log_likelihood_scalar(const simd::LogLikelihoodCoefficients& c, double d) {
  if (c.model == ContactModel::binary) {
    return d <= 0.0 ? c.log_in : (std::isnan(d) ? d : c.log_out);
  }
  const double g = c.gamma * clamp_below_zero(d);
  const double x = c.log_in - g;
  const double y = c.log_out + std::log(-std::expm1(-g));
  const double hi = std::max(x, y);
  return hi + std::log1p(std::exp(std::min(x, y) - hi));
}

}  // namespace

void validate(const ContactModelParams& params) {
  const auto open_unit = [](double a) { return a > 0.0 && a < 1.0; };
  if (!open_unit(params.alpha_tp) || !open_unit(params.alpha_fp)) {
    throw std::invalid_argument("contact model: alpha_tp and alpha_fp must lie in (0, 1), got " +
                                std::to_string(params.alpha_tp) + " and " +
                                std::to_string(params.alpha_fp));
  }
  if (!std::isfinite(params.gamma) || params.gamma < 0.0) {
    throw std::invalid_argument("contact model: gamma must be finite and >= 0, got " +
                                std::to_string(params.gamma));
  }
}

void contact_probability(ContactModel model, const ContactModelParams& params,
                         std::span<const double> distance, std::span<double> p_contact, Isa isa) {
  if (isa == Isa::scalar) {
    contact_probability_scalar(model, params, distance, p_contact);
    return;
  }
  require_same_length(distance.size(), p_contact.size(), "contact_probability");
  const auto c = probability_coefficients(model, params);
  simd::call<simd::ContactProbabilityKernel>(isa, "contact_probability", c, distance.data(),
                                             distance.size(), p_contact.data());
}

void contact_probability_scalar(ContactModel model, const ContactModelParams& params,
                                std::span<const double> distance, std::span<double> p_contact) {
  require_same_length(distance.size(), p_contact.size(), "contact_probability");
  const auto c = probability_coefficients(model, params);
  for (std::size_t i = 0; i < distance.size(); ++i) {
    p_contact[i] = probability_scalar(c, distance[i]);
  }
}

void contact_log_likelihood(ContactModel model, const ContactModelParams& params, bool z,
                            std::span<const double> distance, std::span<double> log_lik, Isa isa) {
  if (isa == Isa::scalar) {
    contact_log_likelihood_scalar(model, params, z, distance, log_lik);
    return;
  }
  require_same_length(distance.size(), log_lik.size(), "contact_log_likelihood");
  const auto c = log_likelihood_coefficients(model, params, z);
  simd::call<simd::ContactLogLikelihoodKernel>(isa, "contact_log_likelihood", c, false,
                                               distance.data(), distance.size(), log_lik.data());
}

void contact_log_likelihood_scalar(ContactModel model, const ContactModelParams& params, bool z,
                                   std::span<const double> distance, std::span<double> log_lik) {
  require_same_length(distance.size(), log_lik.size(), "contact_log_likelihood");
  const auto c = log_likelihood_coefficients(model, params, z);
  for (std::size_t i = 0; i < distance.size(); ++i) {
    log_lik[i] = log_likelihood_scalar(c, distance[i]);
  }
}

void accumulate_contact_log_likelihood(ContactModel model, const ContactModelParams& params, bool z,
                                       std::span<const double> distance, std::span<double> log_w,
                                       Isa isa) {
  if (isa == Isa::scalar) {
    accumulate_contact_log_likelihood_scalar(model, params, z, distance, log_w);
    return;
  }
  require_same_length(distance.size(), log_w.size(), "accumulate_contact_log_likelihood");
  const auto c = log_likelihood_coefficients(model, params, z);
  simd::call<simd::ContactLogLikelihoodKernel>(isa, "accumulate_contact_log_likelihood", c, true,
                                               distance.data(), distance.size(), log_w.data());
}

void accumulate_contact_log_likelihood_scalar(ContactModel model, const ContactModelParams& params,
                                              bool z, std::span<const double> distance,
                                              std::span<double> log_w) {
  require_same_length(distance.size(), log_w.size(), "accumulate_contact_log_likelihood");
  const auto c = log_likelihood_coefficients(model, params, z);
  for (std::size_t i = 0; i < distance.size(); ++i) {
    log_w[i] += log_likelihood_scalar(c, distance[i]);
  }
}

}  // namespace tbe::kernels
