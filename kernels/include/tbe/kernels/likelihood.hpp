// Contact measurement likelihoods over N robot-object distances.
//
// Smooth model (paper Eq. 21):  P(z=1 | d) = alpha_fp + (alpha_tp - alpha_fp) exp(-gamma max(d, 0))
// Binary model (Hebert et al.): P(z=1 | d) = alpha_tp if d <= 0, else alpha_fp
// and P(z=0 | d) = 1 - P(z=1 | d) for both. d is the signed distance in metres (<= 0 means
// contact or penetration), gamma is in 1/m.
//
// The log forms write P(z | d) = e A + (1 - e) B with e = exp(-gamma max(d, 0)), A, B the z-rates
// in contact and far away (alpha_tp, alpha_fp for z = 1; 1 - alpha_tp, 1 - alpha_fp for z = 0),
// and evaluate log(e A) = log A - gamma max(d, 0) and log((1 - e) B) = log B + log(-expm1(...))
// combined by a log-add-exp: no step cancels or rounds a probability to 0 or 1, so for valid
// parameters every log-likelihood is finite and accurate to a few ulp for every distance in
// [-inf, +inf] (with gamma > 0; gamma = 0 and d = +inf is 0 * inf, NaN). A NaN distance gives a
// NaN result in every form.
//
// Errors: std::invalid_argument for invalid parameters (see `validate`), mismatched span lengths,
// or an `isa` this CPU does not support. Nothing allocates except on those errors.
#pragma once

#include <span>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

/// Parameters of the contact measurement model. The paper's values are the defaults.
struct ContactModelParams {
  double alpha_tp = 0.5;  ///< true-positive rate, P(z=1) in contact; in (0, 1)
  double alpha_fp = 0.1;  ///< false-positive rate, P(z=1) far from contact; in (0, 1)
  double gamma = 1000.0;  ///< decay rate of the smooth model, 1/m; finite, >= 0
};

enum class ContactModel {
  smooth,  ///< Eq. 21
  binary,  ///< alpha_tp in contact (d <= 0), alpha_fp otherwise
};

/// Throws std::invalid_argument unless 0 < alpha_tp < 1, 0 < alpha_fp < 1 and gamma is finite and
/// >= 0 (the open intervals keep every log-likelihood finite).
void validate(const ContactModelParams& params);

/// p_contact[i] = P(z=1 | distance[i]).  distance: (N) m; p_contact: (N), same length.
void contact_probability(ContactModel model, const ContactModelParams& params,
                         std::span<const double> distance, std::span<double> p_contact,
                         Isa isa = Isa::best);
void contact_probability_scalar(ContactModel model, const ContactModelParams& params,
                                std::span<const double> distance, std::span<double> p_contact);

/// log_lik[i] = log P(z | distance[i]) for the one measurement z (true = contact).
/// distance: (N) m; log_lik: (N), same length.
void contact_log_likelihood(ContactModel model, const ContactModelParams& params, bool z,
                            std::span<const double> distance, std::span<double> log_lik,
                            Isa isa = Isa::best);
void contact_log_likelihood_scalar(ContactModel model, const ContactModelParams& params, bool z,
                                   std::span<const double> distance, std::span<double> log_lik);

/// log_w[i] += log P(z | distance[i]): the measurement update of a filter's log-weights.
/// distance: (N) m; log_w: (N), same length.
void accumulate_contact_log_likelihood(ContactModel model, const ContactModelParams& params, bool z,
                                       std::span<const double> distance, std::span<double> log_w,
                                       Isa isa = Isa::best);
void accumulate_contact_log_likelihood_scalar(ContactModel model, const ContactModelParams& params,
                                              bool z, std::span<const double> distance,
                                              std::span<double> log_w);

}  // namespace tbe::kernels
