#include "tbe/kernels/expected_entropy.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "scalar_support.hpp"
#include "simd/dispatch.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe::kernels {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::size_t require_hypotheses(std::size_t n_w, std::size_t n_p, std::size_t n_z,
                               const char* kernel) {
  if (n_w == 0) {
    throw std::invalid_argument(std::string(kernel) + ": no particles");
  }
  if (n_p != n_w || n_z != n_w) {
    throw std::invalid_argument(std::string(kernel) + ": " + std::to_string(n_w) + " weights, " +
                                std::to_string(n_p) + " contact probabilities, " +
                                std::to_string(n_z) + " hypothetical measurements");
  }
  return n_w;
}

void require_matrix(std::size_t size, std::size_t n, const char* kernel) {
  if (size != n * n) {
    throw std::invalid_argument(std::string(kernel) + ": hypothesis matrix has " +
                                std::to_string(size) + " entries, expected " + std::to_string(n) +
                                " x " + std::to_string(n));
  }
}

// Every kernel here answers NaN when it cannot give a number; say why.
[[noreturn]] void fail(std::span<const double> log_w0, const char* kernel) {
  if (log_sum_exp_scalar(log_w0) == -kInf) {
    throw std::invalid_argument(std::string(kernel) + ": every prior weight is zero");
  }
  throw std::domain_error(std::string(kernel) +
                          ": result is not a number (a NaN or out-of-range input, or a hypothesis "
                          "with positive weight whose measurement has probability 0 under every "
                          "particle)");
}

double checked(double value, std::span<const double> log_w0, const char* kernel) {
  if (std::isnan(value)) {
    fail(log_w0, kernel);
  }
  return value;
}

bool probabilities_in_range(std::span<const double> p) {
  for (const double v : p) {
    if (!(v >= 0.0 && v <= 1.0)) {
      return false;
    }
  }
  return true;
}

// -sum u_i / s log(u_i / s) over the u_i > 0 (0 log 0 = 0). u: (n) unnormalised weights, s > 0
// their sum.
double entropy_of_linear(const double* u, std::size_t n, double s) {
  double h = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = u[i] / s;
    if (w > 0.0) {
      h -= w * std::log(w);
    }
  }
  return h;
}

// H of softmax(row) literally; NaN when every entry is -inf.
double entropy_of_log_weights(std::span<const double> row) {
  const auto norm = scalar::log_normaliser(row);
  if (!norm.has_weight()) {
    return kNaN;
  }
  double h = 0.0;
  for (const double v : row) {
    const double log_w = norm.normalised(v);
    const double w = std::exp(log_w);
    if (w > 0.0) {
      h -= w * log_w;
    }
  }
  return h;
}

// w[i] = the normalised prior weight of particle i. Returns false if every weight is zero (or a
// log-weight is NaN).
bool normalised_prior(std::span<const double> log_w0, double* w) {
  const auto norm = scalar::log_normaliser(log_w0);
  if (!norm.has_weight()) {
    return false;
  }
  for (std::size_t i = 0; i < log_w0.size(); ++i) {
    w[i] = std::exp(norm.normalised(log_w0[i]));
  }
  return true;
}

double pairwise_scalar(std::span<const double> log_w0, std::span<const double> p,
                       std::span<const std::uint8_t> z, double* scratch) {
  const std::size_t n = log_w0.size();
  double* w = scratch;      // (n) normalised prior
  double* u = scratch + n;  // (n) unnormalised posterior of the current hypothesis
  if (!probabilities_in_range(p) || !normalised_prior(log_w0, w)) {
    return kNaN;
  }
  double acc = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    if (w[j] == 0.0) {
      continue;
    }
    // Eq. 10: w_hat_ij = w0_i P(z_j | x_i) / sum_l w0_l P(z_j | x_l).
    double s = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      u[i] = w[i] * (z[j] != 0 ? p[i] : 1.0 - p[i]);
      s += u[i];
    }
    if (!(s > 0.0)) {
      return kNaN;
    }
    acc += w[j] * entropy_of_linear(u, n, s);  // Eq. 9
  }
  return acc;
}

double grouped_scalar(std::span<const double> log_w0, std::span<const double> p,
                      std::span<const std::uint8_t> z) {
  const std::size_t n = log_w0.size();
  if (!probabilities_in_range(p)) {
    return kNaN;
  }
  const auto norm = scalar::log_normaliser(log_w0);
  if (!norm.has_weight()) {
    return kNaN;
  }
  double mass1 = 0.0;  // W1: prior mass of the hypotheses that measure contact
  double mass0 = 0.0;  // W0
  double s1 = 0.0;     // sum_i w0_i p_i
  double s0 = 0.0;     // sum_i w0_i (1 - p_i)
  for (std::size_t i = 0; i < n; ++i) {
    const double w = std::exp(norm.normalised(log_w0[i]));
    (z[i] != 0 ? mass1 : mass0) += w;
    s1 += w * p[i];
    s0 += w * (1.0 - p[i]);
  }
  double h1 = 0.0;  // H(w0 p)
  double h0 = 0.0;  // H(w0 (1 - p))
  for (std::size_t i = 0; i < n; ++i) {
    const double w = std::exp(norm.normalised(log_w0[i]));
    const double u = w * p[i] / s1;
    const double v = w * (1.0 - p[i]) / s0;
    h1 -= u > 0.0 ? u * std::log(u) : 0.0;
    h0 -= v > 0.0 ? v * std::log(v) : 0.0;
  }
  const double total = mass1 + mass0;
  double result = 0.0;
  if (mass1 > 0.0) {
    if (!(s1 > 0.0)) {
      return kNaN;
    }
    result += mass1 / total * h1;
  }
  if (mass0 > 0.0) {
    if (!(s0 > 0.0)) {
      return kNaN;
    }
    result += mass0 / total * h0;
  }
  return result;
}

double history_entropy_scalar(std::span<const double> log_w_hyp, std::span<const double> log_w0) {
  const std::size_t n = log_w0.size();
  const auto norm = scalar::log_normaliser(log_w0);
  if (!norm.has_weight()) {
    return kNaN;
  }
  double acc = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    const double w = std::exp(norm.normalised(log_w0[j]));
    if (w == 0.0) {
      continue;
    }
    acc += w * entropy_of_log_weights(log_w_hyp.subspan(j * n, n));
  }
  return acc;
}

}  // namespace

double expected_weight_entropy_pairwise(std::span<const double> log_w0,
                                        std::span<const double> p_contact,
                                        std::span<const std::uint8_t> hyp_contact,
                                        std::span<double> scratch, Isa isa) {
  if (isa == Isa::scalar) {
    return expected_weight_entropy_pairwise_scalar(log_w0, p_contact, hyp_contact, scratch);
  }
  constexpr const char* kName = "expected_weight_entropy_pairwise";
  const std::size_t n =
      require_hypotheses(log_w0.size(), p_contact.size(), hyp_contact.size(), kName);
  if (scratch.size() < pairwise_scratch_size(n)) {
    throw std::invalid_argument(std::string(kName) + ": scratch too small");
  }
  return checked(
      simd::call<simd::PairwiseExpectedEntropyKernel>(isa, kName, log_w0.data(), p_contact.data(),
                                                      hyp_contact.data(), n, scratch.data()),
      log_w0, kName);
}

double expected_weight_entropy_pairwise_scalar(std::span<const double> log_w0,
                                               std::span<const double> p_contact,
                                               std::span<const std::uint8_t> hyp_contact,
                                               std::span<double> scratch) {
  constexpr const char* kName = "expected_weight_entropy_pairwise";
  const std::size_t n =
      require_hypotheses(log_w0.size(), p_contact.size(), hyp_contact.size(), kName);
  if (scratch.size() < pairwise_scratch_size(n)) {
    throw std::invalid_argument(std::string(kName) + ": scratch too small");
  }
  return checked(pairwise_scalar(log_w0, p_contact, hyp_contact, scratch.data()), log_w0, kName);
}

double expected_weight_entropy_grouped(std::span<const double> log_w0,
                                       std::span<const double> p_contact,
                                       std::span<const std::uint8_t> hyp_contact, Isa isa) {
  if (isa == Isa::scalar) {
    return expected_weight_entropy_grouped_scalar(log_w0, p_contact, hyp_contact);
  }
  constexpr const char* kName = "expected_weight_entropy_grouped";
  const std::size_t n =
      require_hypotheses(log_w0.size(), p_contact.size(), hyp_contact.size(), kName);
  return checked(simd::call<simd::GroupedExpectedEntropyKernel>(
                     isa, kName, log_w0.data(), p_contact.data(), hyp_contact.data(), n),
                 log_w0, kName);
}

double expected_weight_entropy_grouped_scalar(std::span<const double> log_w0,
                                              std::span<const double> p_contact,
                                              std::span<const std::uint8_t> hyp_contact) {
  constexpr const char* kName = "expected_weight_entropy_grouped";
  require_hypotheses(log_w0.size(), p_contact.size(), hyp_contact.size(), kName);
  return checked(grouped_scalar(log_w0, p_contact, hyp_contact), log_w0, kName);
}

void history_reset(std::span<double> log_w_hyp, std::span<const double> log_w0) {
  const std::size_t n = log_w0.size();
  if (n == 0) {
    throw std::invalid_argument("history_reset: no particles");
  }
  require_matrix(log_w_hyp.size(), n, "history_reset");
  for (std::size_t j = 0; j < n; ++j) {
    for (std::size_t i = 0; i < n; ++i) {
      log_w_hyp[j * n + i] = log_w0[i];
    }
  }
}

void history_update(std::span<double> log_w_hyp, std::span<const double> log_lik_contact,
                    std::span<const double> log_lik_no_contact,
                    std::span<const std::uint8_t> hyp_contact, Isa isa) {
  if (isa == Isa::scalar) {
    history_update_scalar(log_w_hyp, log_lik_contact, log_lik_no_contact, hyp_contact);
    return;
  }
  constexpr const char* kName = "history_update";
  const std::size_t n = require_hypotheses(hyp_contact.size(), log_lik_contact.size(),
                                           log_lik_no_contact.size(), kName);
  require_matrix(log_w_hyp.size(), n, kName);
  simd::call<simd::HistoryUpdateKernel>(isa, kName, log_w_hyp.data(), log_lik_contact.data(),
                                        log_lik_no_contact.data(), hyp_contact.data(), n);
}

void history_update_scalar(std::span<double> log_w_hyp, std::span<const double> log_lik_contact,
                           std::span<const double> log_lik_no_contact,
                           std::span<const std::uint8_t> hyp_contact) {
  constexpr const char* kName = "history_update";
  const std::size_t n = require_hypotheses(hyp_contact.size(), log_lik_contact.size(),
                                           log_lik_no_contact.size(), kName);
  require_matrix(log_w_hyp.size(), n, kName);
  for (std::size_t j = 0; j < n; ++j) {
    const auto& ll = hyp_contact[j] != 0 ? log_lik_contact : log_lik_no_contact;
    for (std::size_t i = 0; i < n; ++i) {
      log_w_hyp[j * n + i] += ll[i];
    }
  }
}

double expected_weight_entropy_history(std::span<const double> log_w_hyp,
                                       std::span<const double> log_w0, Isa isa) {
  if (isa == Isa::scalar) {
    return expected_weight_entropy_history_scalar(log_w_hyp, log_w0);
  }
  constexpr const char* kName = "expected_weight_entropy_history";
  const std::size_t n = log_w0.size();
  if (n == 0) {
    throw std::invalid_argument(std::string(kName) + ": no particles");
  }
  require_matrix(log_w_hyp.size(), n, kName);
  return checked(simd::call<simd::HistoryExpectedEntropyKernel>(isa, kName, log_w_hyp.data(),
                                                                log_w0.data(), n),
                 log_w0, kName);
}

double expected_weight_entropy_history_scalar(std::span<const double> log_w_hyp,
                                              std::span<const double> log_w0) {
  constexpr const char* kName = "expected_weight_entropy_history";
  const std::size_t n = log_w0.size();
  if (n == 0) {
    throw std::invalid_argument(std::string(kName) + ": no particles");
  }
  require_matrix(log_w_hyp.size(), n, kName);
  return checked(history_entropy_scalar(log_w_hyp, log_w0), log_w0, kName);
}

}  // namespace tbe::kernels
