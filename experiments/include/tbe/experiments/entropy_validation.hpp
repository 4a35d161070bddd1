// The paper's Fig. 4 (Appendix A): how well the particle entropy approximation tracks the true
// differential entropy of the distribution the particles were drawn from.
//
// Three 2-D families, each with a parameter beta that moves its entropy monotonically:
//   gaussian          N(0, beta * Sigma): entropy 0.5 log((2 pi e)^2 det(beta Sigma)), rises with
//                     beta as log(beta);
//   gamma             independent Gamma(shape k, rate beta) on x and on y: per axis
//                     k - log(beta) + log Gamma(k) + (1 - k) digamma(k), falls with beta;
//   gaussian_mixture  three axis-aligned Gaussians, two fixed on the right and one on the left
//                     whose y-variance is beta * sigma_y^2: no closed form, integrated numerically
//                     (see mixture_entropy_by_quadrature).
// For each (family, beta, seed) a particle set with uniform weights is sampled and the upper bound
// H_upper = H_w + log V(Omega) (Eq. 5) and the planner's H_w + H_Omega (Eq. 8) are computed with
// the uniform kernel Omega (Eq. 4, tbe::kernels::particle_entropy). Agreement in *ranking* is what
// the paper claims ("captures the monotonic trend"), so each family is summarised by Spearman rank
// correlations.
//
// Randomness: the particle set of (family f, beta index b, seed index s) is drawn from the stream
// Rng(seed).split(RngPurpose::experiment).split(f).split(b).split(s), so any row can be
// regenerated alone and the result does not depend on evaluation order.
//
// Units: the coordinates are dimensionless; every entropy is in nats.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "tbe/engine/core/rng.hpp"

namespace tbe {

enum class EntropyFamily : std::uint8_t { gaussian = 0, gamma = 1, gaussian_mixture = 2 };
inline constexpr std::array<EntropyFamily, 3> kEntropyFamilies = {
    EntropyFamily::gaussian, EntropyFamily::gamma, EntropyFamily::gaussian_mixture};

/// "gaussian", "gamma", "gaussian_mixture".
std::string_view to_string(EntropyFamily f);
/// One sentence on how that family's ground truth is obtained (and how accurate it is).
std::string_view ground_truth_method(EntropyFamily f);

/// The shapes of the three families at beta = 1. Every value must be finite.
struct EntropyFamilyParams {
  /// Gaussian covariance Sigma at beta = 1 as (s_xx, s_xy, s_yy); positive definite.
  std::array<double, 3> gaussian_cov{1.0, 0.3, 0.5};
  /// Gamma shape k (> 0), the same on both axes.
  double gamma_shape = 2.0;
  /// Mixture components, component 0 is the left one whose y-variance is scaled by beta.
  /// Means (x, y); standard deviations (sigma_x, sigma_y) at beta = 1, > 0; weights > 0
  /// (normalised internally). The left component holds half the mass, so that scaling it moves
  /// the entropy by about 0.25 log(beta_max / beta_min) (2.3 nats over the default grid) while
  /// the estimator's seed-to-seed spread at 100 particles is about 0.12 nats.
  std::array<std::array<double, 2>, 3> mixture_mean{{{-2.0, 0.0}, {1.5, 1.0}, {1.5, -1.0}}};
  std::array<std::array<double, 2>, 3> mixture_sigma{{{0.5, 0.5}, {0.5, 0.5}, {0.5, 0.5}}};
  std::array<double, 3> mixture_weight{2.0, 1.0, 1.0};
};

/// The range of beta the experiment takes: twelve decades about 1. Beyond it the families leave
/// what doubles and the quadrature hold (at 1e300 the Gaussian's determinant overflows and its
/// entropies are NaN; past about 1e8 the mixture's grid exceeds its cap).
inline constexpr double kEntropyBetaMin = 1e-6;
inline constexpr double kEntropyBetaMax = 1e6;

/// The default beta grid: 12 values log-spaced over four decades, [0.01, 100].
std::vector<double> default_entropy_betas();
/// n >= 2 values log-spaced from lo to hi inclusive (0 < lo < hi, finite); throws InputError.
std::vector<double> log_spaced(double lo, double hi, std::size_t n);

struct EntropyValidationConfig {
  std::size_t particles = 100;  ///< N_p per set, >= 2
  std::size_t seeds = 10;       ///< particle sets per (family, beta), >= 1
  /// >= 2 values, each in [kEntropyBetaMin, kEntropyBetaMax]
  std::vector<double> betas = default_entropy_betas();
  std::size_t rho = 6;     ///< neighbours of the kernel (Eq. 4), in [2, particles]
  std::uint64_t seed = 1;  ///< root of every stream
  EntropyFamilyParams params{};
};

struct EntropyValidationRow {
  EntropyFamily family = EntropyFamily::gaussian;
  double beta = 0.0;
  std::size_t seed = 0;           ///< seed index within (family, beta), 0 .. seeds-1
  double ground_truth = 0.0;      ///< true differential entropy, nats
  double h_upper = 0.0;           ///< H_w + log V(Omega), Eq. 5, nats
  double h_w_plus_h_omega = 0.0;  ///< H_w + log(mean_d Omega_d), Eq. 8, nats
};

struct EntropyValidationSummary {
  EntropyFamily family = EntropyFamily::gaussian;
  std::size_t rows = 0;
  /// Spearman(ground truth, H_upper) over every row of the family (ground truth is tied within a
  /// beta; ties get average ranks).
  double spearman = 0.0;
  /// Spearman(ground truth, mean of H_upper over the seeds) over the betas.
  double spearman_of_means = 0.0;
  /// Spearman(ground truth, H_w + H_Omega) over every row.
  double spearman_h_w_plus_h_omega = 0.0;
  /// Eq. 5 as an upper bound: the share of rows with H_upper >= the ground truth, and per beta
  /// (config order) the share of its seeds where it is not (H_upper < ground truth).
  double upper_bound_share = 0.0;
  std::vector<double> bound_failure_share_by_beta;
};

struct EntropyValidationResult {
  /// Family-major, then beta (config order), then seed index.
  std::vector<EntropyValidationRow> rows;
  /// In kEntropyFamilies order.
  std::array<EntropyValidationSummary, 3> summaries{};
};

/// Runs the whole experiment. Throws InputError for a config outside the documented ranges, and
/// tbe::Error rather than return a row whose ground truth or entropies are not finite.
EntropyValidationResult run_entropy_validation(const EntropyValidationConfig& config);

/// The true differential entropy (nats) of family f at beta (in [kEntropyBetaMin,
/// kEntropyBetaMax], else InputError).
double ground_truth_entropy(EntropyFamily f, const EntropyFamilyParams& params, double beta);

/// log p(x, y) of family f at beta; -inf outside the support (gamma: x <= 0 or y <= 0).
double log_density(EntropyFamily f, const EntropyFamilyParams& params, double beta, double x,
                   double y);

/// Draws xs.size() == ys.size() points of family f at beta from `rng` (sequentially).
void sample_family(EntropyFamily f, const EntropyFamilyParams& params, double beta, Rng& rng,
                   std::span<double> xs, std::span<double> ys);

/// -integral p log p of the mixture by the trapezoid rule on a uniform tensor grid: spacing
/// min_c sigma_c / cells_per_sigma on each axis, over the box that holds +-half_width_sigmas
/// standard deviations of every component. The integrand is smooth and decays like a Gaussian, so
/// the rule converges geometrically; at the defaults it agrees with twice the resolution and a
/// wider box to better than 1e-9 nats (checked in tests/experiments/test_entropy_validation.cpp).
double mixture_entropy_by_quadrature(const EntropyFamilyParams& params, double beta,
                                     double cells_per_sigma = 8.0, double half_width_sigmas = 10.0);

/// 0.5 log((2 pi e)^2 det(cov)) for cov = (s_xx, s_xy, s_yy), positive definite.
double gaussian_entropy_2d(const std::array<double, 3>& cov);
/// Entropy of Gamma(shape, rate) (one axis): shape - log(rate) + lgamma(shape) +
/// (1 - shape) digamma(shape).
double gamma_entropy(double shape, double rate);
/// The digamma function psi(x) = d/dx log Gamma(x) for x > 0 (recurrence up to x >= 10, then the
/// asymptotic series to x^-12; absolute error below 1e-13). NaN for x <= 0 or NaN.
double digamma(double x);
/// One Gamma(shape, rate) draw by Marsaglia and Tsang (2000): shape > 0, rate > 0. For shape < 1
/// draws Gamma(shape + 1) and multiplies by U^(1 / shape).
double sample_gamma(Rng& rng, double shape, double rate);

/// Ranks 1..n of a (ties get the average of the ranks they span). a: (n).
std::vector<double> average_ranks(std::span<const double> a);
/// Spearman's rank correlation: Pearson's correlation of the average ranks. a, b: (n), same n.
/// NaN if n < 2 or either input is constant. Throws InputError for different lengths.
double spearman_rank_correlation(std::span<const double> a, std::span<const double> b);

}  // namespace tbe
