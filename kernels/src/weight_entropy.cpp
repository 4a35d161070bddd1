#include "tbe/kernels/weight_entropy.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "scalar_support.hpp"
#include "simd/dispatch.hpp"

namespace tbe::kernels {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The checks weight_entropy shares between its paths; NaN inputs are not checked (they
// propagate).
void require_some_weight(std::span<const double> log_w, double lse) {
  if (log_w.empty()) {
    throw std::invalid_argument("weight_entropy: no weights");
  }
  if (lse == -kInf) {
    throw std::invalid_argument("weight_entropy: every weight is zero");
  }
}

}  // namespace

double log_sum_exp(std::span<const double> x, Isa isa) {
  if (isa == Isa::scalar) {
    return log_sum_exp_scalar(x);
  }
  return simd::call<simd::LogSumExpKernel>(isa, "log_sum_exp", x.data(), x.size());
}

double log_sum_exp_scalar(std::span<const double> x) {
  const auto norm = scalar::log_normaliser(x);
  return norm.has_weight() ? norm.lse() : norm.max;  // -inf, or NaN for a NaN input
}

double weight_entropy(std::span<const double> log_w, Isa isa) {
  if (isa == Isa::scalar) {
    return weight_entropy_scalar(log_w);
  }
  const double h =
      simd::call<simd::WeightEntropyKernel>(isa, "weight_entropy", log_w.data(), log_w.size());
  if (std::isnan(h)) {
    // The kernel answers NaN for no weight at all; say which, or let a NaN input propagate.
    require_some_weight(log_w, log_sum_exp_scalar(log_w));
  }
  return h;
}

double weight_entropy_scalar(std::span<const double> log_w) {
  const auto norm = scalar::log_normaliser(log_w);
  if (std::isnan(norm.max)) {
    return norm.max;
  }
  require_some_weight(log_w, norm.lse());
  // H = -sum w log w over the positive weights, log w = (v - max) - log sum.
  double h = 0.0;
  for (const double v : log_w) {
    const double log_wi = norm.normalised(v);
    const double w = std::exp(log_wi);
    if (w > 0.0) {
      h -= w * log_wi;
    }
  }
  return h;
}

}  // namespace tbe::kernels
