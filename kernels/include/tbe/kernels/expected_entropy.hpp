// Expected weight entropy E[H_w,k] of a predicted belief (paper Eq. 9-10; docs/design.md).
//
// With particle j taken as the true state, the hypothetical measurement is z_j = hyp_contact[j]
// and the posterior over particles is w_hat_ij ∝ w0_i P(z_j | x_i), where P(z=1 | x_i) =
// p_contact[i] and P(z=0 | x_i) = 1 - p_contact[i]. Then
//     E[H_w] = sum_j w0_j H(w_hat_.j)      (nats).
// Three forms:
//   * pairwise: the literal O(N_p^2) sum over hypotheses (the reference and the general path);
//   * grouped: exact O(N_p) because z is binary, all j with the same z share one posterior:
//     E[H_w] = W1 H(w0 p) + W0 H(w0 (1 - p)),  W1 = sum_{j: z_j = 1} w0_j, W0 = 1 - W1;
//   * history: every hypothesis j carries its own measurement sequence z_j,0..k, kept as a
//     (N_p x N_p) matrix of log posterior weights, row j for hypothesis j, updated in place with
//     each step's log-likelihoods; E[H_w] = sum_j w0_j H(softmax(row j)). After `history_reset`
//     and one `history_update` it equals the pairwise form.
//
// Common contract. log_w0: (N_p) unnormalised log prior weights (-inf = weight 0; normalised
// internally). p_contact: (N_p) probabilities in [0, 1]. hyp_contact: (N_p), nonzero = contact.
// Hypotheses with w0_j = 0 are skipped. Errors (std::invalid_argument): N_p == 0, mismatched
// lengths, scratch too small, all prior weights zero, an `isa` this CPU lacks. std::domain_error
// when the result would not be a number: a NaN or out-of-range input, or a hypothesis j with
// w0_j > 0 whose measurement has probability 0 under every particle (only possible with p_contact
// exactly 0 or 1). Allocation-free except on errors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

/// Doubles of scratch the pairwise form needs (either path): 3 N_p.
constexpr std::size_t pairwise_scratch_size(std::size_t n_p) noexcept {
  return 3 * n_p;
}

/// Pairwise E[H_w]. scratch: >= pairwise_scratch_size(N_p) doubles, overwritten.
/// The SIMD path hoists a_i = log w0_i + log P(z | x_i) for both z out of the hypothesis loop, so
/// its inner loop is one exp and two multiply-adds per (i, j); the scalar reference evaluates
/// w_hat_ij in the linear domain literally, one log per (i, j).
double expected_weight_entropy_pairwise(std::span<const double> log_w0,
                                        std::span<const double> p_contact,
                                        std::span<const std::uint8_t> hyp_contact,
                                        std::span<double> scratch, Isa isa = Isa::best);
double expected_weight_entropy_pairwise_scalar(std::span<const double> log_w0,
                                               std::span<const double> p_contact,
                                               std::span<const std::uint8_t> hyp_contact,
                                               std::span<double> scratch);

/// Grouped (exact, O(N_p)) E[H_w]; equal to the pairwise form up to rounding.
double expected_weight_entropy_grouped(std::span<const double> log_w0,
                                       std::span<const double> p_contact,
                                       std::span<const std::uint8_t> hyp_contact,
                                       Isa isa = Isa::best);
double expected_weight_entropy_grouped_scalar(std::span<const double> log_w0,
                                              std::span<const double> p_contact,
                                              std::span<const std::uint8_t> hyp_contact);

/// History matrix: log_w_hyp is (N_p x N_p) row-major, log_w_hyp[j * N_p + i] = unnormalised log
/// weight of particle i under hypothesis j. Rows need not be normalised (entropy is invariant to a
/// per-row shift); they drift towards -inf as steps accumulate, which is harmless.

/// Every row := log_w0 (the state before the first step). log_w_hyp: (N_p x N_p).
void history_reset(std::span<double> log_w_hyp, std::span<const double> log_w0);

/// One step k: log_w_hyp[j][i] += hyp_contact[j] ? log_lik_contact[i] : log_lik_no_contact[i].
/// log_lik_contact[i] = log P(z=1 | x_i,k), log_lik_no_contact[i] = log P(z=0 | x_i,k): (N_p)
/// each, e.g. from contact_log_likelihood(..., z = true / false, ...); hyp_contact: (N_p) z_j,k.
/// log_w_hyp: (N_p x N_p), N_p deduced from hyp_contact. Throws std::invalid_argument on
/// mismatched lengths or an unsupported `isa`.
void history_update(std::span<double> log_w_hyp, std::span<const double> log_lik_contact,
                    std::span<const double> log_lik_no_contact,
                    std::span<const std::uint8_t> hyp_contact, Isa isa = Isa::best);
void history_update_scalar(std::span<double> log_w_hyp, std::span<const double> log_lik_contact,
                           std::span<const double> log_lik_no_contact,
                           std::span<const std::uint8_t> hyp_contact);

/// E[H_w] = sum_j w0_j H(softmax(log_w_hyp row j)), w0 = normalised exp(log_w0).
/// log_w_hyp: (N_p x N_p); log_w0: (N_p). A row that is all -inf for a hypothesis with w0_j > 0
/// (an impossible measurement sequence) gives std::domain_error.
double expected_weight_entropy_history(std::span<const double> log_w_hyp,
                                       std::span<const double> log_w0, Isa isa = Isa::best);
double expected_weight_entropy_history_scalar(std::span<const double> log_w_hyp,
                                              std::span<const double> log_w0);

}  // namespace tbe::kernels
