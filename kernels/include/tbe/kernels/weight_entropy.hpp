// Log-sum-exp and the weight entropy H_w = -sum_i w_i log w_i (paper Eq. 5, first term) of a set of
// unnormalised log-weights.
//
// Log-weights are natural logs of non-negative, unnormalised weights: -inf stands for a weight of
// exactly 0 (it contributes 0 log 0 = 0), +inf and NaN are not valid inputs (NaN propagates).
#pragma once

#include <span>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

/// log(sum_i exp(x[i])), evaluated around max(x) so that it neither overflows nor underflows.
/// x: (N). Returns -inf for N == 0 or when every entry is -inf. Throws std::invalid_argument only
/// for an `isa` this CPU does not support.
double log_sum_exp(std::span<const double> x, Isa isa = Isa::best);
double log_sum_exp_scalar(std::span<const double> x);

/// H_w in nats of the weights w_i = exp(log_w[i]) / sum_l exp(log_w[l]); 0 log 0 = 0.
/// log_w: (N), N >= 1. Result in [0, log N]. Throws std::invalid_argument for N == 0, for all
/// weights zero (every entry -inf) and for an unsupported `isa`.
///
/// The SIMD path uses one exp per element: with m = max log_w, t_i = log_w[i] - m, e_i = exp(t_i),
/// S = sum e_i and T = sum e_i t_i, H_w = log S - T / S. The scalar reference normalises first and
/// sums -w log w literally.
double weight_entropy(std::span<const double> log_w, Isa isa = Isa::best);
double weight_entropy_scalar(std::span<const double> log_w);

}  // namespace tbe::kernels
