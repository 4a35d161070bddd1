// Helpers of the scalar reference paths (baseline translation units only).
#pragma once

#include <cmath>
#include <limits>
#include <span>

namespace tbe::kernels::scalar {

/// Normalisation of log-weights as max + log of the shifted sum, kept apart so that
/// (v - max) - log_sum stays exact to an ulp of the result even when |max| is large.
struct LogNormaliser {
  double max = -std::numeric_limits<double>::infinity();  ///< -inf: no positive weight; NaN: NaN in
  double log_sum = 0.0;                                   ///< log sum_i exp(x_i - max)

  bool has_weight() const { return max > -std::numeric_limits<double>::infinity(); }
  double lse() const { return max + log_sum; }
  /// log of the normalised weight of an entry x.
  double normalised(double x) const { return (x - max) - log_sum; }
};

inline LogNormaliser log_normaliser(std::span<const double> x) {
  LogNormaliser out;
  bool nan = false;
  for (const double v : x) {
    nan = nan || std::isnan(v);
    out.max = v > out.max ? v : out.max;
  }
  if (nan) {
    out.max = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  if (!out.has_weight()) {
    return out;
  }
  double s = 0.0;
  for (const double v : x) {
    s += std::exp(v - out.max);
  }
  out.log_sum = std::log(s);
  return out;
}

}  // namespace tbe::kernels::scalar
