#include "tbe/experiments/entropy_validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/kernels/uniform_kernel.hpp"

namespace tbe {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kNegInf = -std::numeric_limits<double>::infinity();

void require(bool ok, const std::string& message) {
  if (!ok) throw InputError("entropy validation: " + message);
}

bool positive_finite(double v) {
  return std::isfinite(v) && v > 0.0;
}

void validate(const EntropyFamilyParams& p) {
  const auto& c = p.gaussian_cov;
  require(std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]) && c[0] > 0.0 &&
              c[0] * c[2] - c[1] * c[1] > 0.0,
          "gaussian_cov must be finite and positive definite");
  require(positive_finite(p.gamma_shape), "gamma_shape must be finite and > 0");
  for (std::size_t k = 0; k < 3; ++k) {
    require(std::isfinite(p.mixture_mean[k][0]) && std::isfinite(p.mixture_mean[k][1]),
            "mixture means must be finite");
    require(positive_finite(p.mixture_sigma[k][0]) && positive_finite(p.mixture_sigma[k][1]),
            "mixture standard deviations must be finite and > 0");
    require(positive_finite(p.mixture_weight[k]), "mixture weights must be finite and > 0");
  }
}

// %g of v.
std::string shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void validate_beta(double beta) {
  require(beta >= kEntropyBetaMin && beta <= kEntropyBetaMax,
          "beta must be in [" + shown(kEntropyBetaMin) + ", " + shown(kEntropyBetaMax) + "], not " +
              shown(beta));
}

// The mixture at beta as (mean, sigma, normalised weight) per component: component 0's y standard
// deviation is sqrt(beta) sigma_y.
struct Mixture {
  std::array<std::array<double, 2>, 3> mean;
  std::array<std::array<double, 2>, 3> sigma;
  std::array<double, 3> weight;
};

Mixture mixture_at(const EntropyFamilyParams& p, double beta) {
  Mixture m{p.mixture_mean, p.mixture_sigma, p.mixture_weight};
  m.sigma[0][1] *= std::sqrt(beta);
  const double total = m.weight[0] + m.weight[1] + m.weight[2];
  for (double& w : m.weight) w /= total;
  return m;
}

double mixture_log_density(const Mixture& m, double x, double y) {
  std::array<double, 3> terms{};
  for (std::size_t k = 0; k < 3; ++k) {
    const double u = (x - m.mean[k][0]) / m.sigma[k][0];
    const double v = (y - m.mean[k][1]) / m.sigma[k][1];
    terms[k] = std::log(m.weight[k] / (2.0 * std::numbers::pi * m.sigma[k][0] * m.sigma[k][1])) -
               0.5 * (u * u + v * v);
  }
  const double mx = std::max({terms[0], terms[1], terms[2]});
  if (mx == kNegInf) return kNegInf;
  return mx + std::log(std::exp(terms[0] - mx) + std::exp(terms[1] - mx) + std::exp(terms[2] - mx));
}

double gamma_log_density(double shape, double rate, double x) {
  if (!(x > 0.0)) return kNegInf;
  return shape * std::log(rate) - std::lgamma(shape) + (shape - 1.0) * std::log(x) - rate * x;
}

// Cholesky factor of beta * Sigma: (l00, l10, l11).
std::array<double, 3> gaussian_factor(const std::array<double, 3>& cov, double beta) {
  const double l00 = std::sqrt(beta * cov[0]);
  const double l10 = beta * cov[1] / l00;
  const double l11 = std::sqrt(beta * cov[2] - l10 * l10);
  return {l00, l10, l11};
}

// Arithmetic mean of a non-empty v.
double mean_of(std::span<const double> v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

}  // namespace

std::string_view to_string(EntropyFamily f) {
  switch (f) {
    case EntropyFamily::gaussian:
      return "gaussian";
    case EntropyFamily::gamma:
      return "gamma";
    case EntropyFamily::gaussian_mixture:
      return "gaussian_mixture";
  }
  return "unknown";
}

std::string_view ground_truth_method(EntropyFamily f) {
  switch (f) {
    case EntropyFamily::gaussian:
      return "analytic: 0.5 log((2 pi e)^2 det(beta Sigma))";
    case EntropyFamily::gamma:
      return "analytic, per axis: k - log(beta) + lgamma(k) + (1 - k) digamma(k)";
    case EntropyFamily::gaussian_mixture:
      return "trapezoid rule on a uniform grid (spacing min sigma / 8 per axis, +-10 sigma of "
             "every component); agrees with twice the resolution and a wider box to < 1e-9 nats";
  }
  return "unknown";
}

std::vector<double> log_spaced(double lo, double hi, std::size_t n) {
  require(positive_finite(lo) && positive_finite(hi) && lo < hi,
          "beta range must satisfy 0 < min < max, both finite");
  require(n >= 2, "at least 2 betas are needed");
  std::vector<double> out(n);
  const double a = std::log(lo), b = std::log(hi);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = std::exp(a + (b - a) * static_cast<double>(i) / static_cast<double>(n - 1));
  }
  out.front() = lo;
  out.back() = hi;
  return out;
}

std::vector<double> default_entropy_betas() {
  return log_spaced(0.01, 100.0, 12);
}

double digamma(double x) {
  if (!(x > 0.0)) return kNaN;
  double shift = 0.0;
  while (x < 10.0) {
    shift -= 1.0 / x;
    x += 1.0;
  }
  // psi(x) ~ log x - 1/(2x) - sum_k B_2k / (2k x^2k), Bernoulli numbers B_2 .. B_12.
  const double r = 1.0 / (x * x);
  const double series =
      r *
      (1.0 / 12 -
       r * (1.0 / 120 - r * (1.0 / 252 - r * (1.0 / 240 - r * (1.0 / 132 - r * (691.0 / 32760))))));
  return shift + std::log(x) - 0.5 / x - series;
}

double gaussian_entropy_2d(const std::array<double, 3>& cov) {
  const double det = cov[0] * cov[2] - cov[1] * cov[1];
  const double two_pi_e = 2.0 * std::numbers::pi * std::numbers::e;
  return 0.5 * std::log(two_pi_e * two_pi_e * det);
}

double gamma_entropy(double shape, double rate) {
  return shape - std::log(rate) + std::lgamma(shape) + (1.0 - shape) * digamma(shape);
}

double sample_gamma(Rng& rng, double shape, double rate) {
  if (shape < 1.0) {
    // Gamma(k) = Gamma(k + 1) * U^(1/k) (Marsaglia and Tsang, section 6).
    const double u = 1.0 - rng.uniform();  // (0, 1]
    return sample_gamma(rng, shape + 1.0, rate) * std::pow(u, 1.0 / shape);
  }
  const double d = shape - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    const double z = rng.normal();
    const double t = 1.0 + c * z;
    if (t <= 0.0) continue;
    const double v = t * t * t;
    const double u = 1.0 - rng.uniform();  // (0, 1], so log(u) is finite
    if (std::log(u) < 0.5 * z * z + d - d * v + d * std::log(v)) return d * v / rate;
  }
}

double log_density(EntropyFamily f, const EntropyFamilyParams& p, double beta, double x, double y) {
  switch (f) {
    case EntropyFamily::gaussian: {
      const std::array<double, 3> s{beta * p.gaussian_cov[0], beta * p.gaussian_cov[1],
                                    beta * p.gaussian_cov[2]};
      const double det = s[0] * s[2] - s[1] * s[1];
      const double q = (s[2] * x * x - 2.0 * s[1] * x * y + s[0] * y * y) / det;
      return -std::log(2.0 * std::numbers::pi) - 0.5 * std::log(det) - 0.5 * q;
    }
    case EntropyFamily::gamma:
      return gamma_log_density(p.gamma_shape, beta, x) + gamma_log_density(p.gamma_shape, beta, y);
    case EntropyFamily::gaussian_mixture:
      return mixture_log_density(mixture_at(p, beta), x, y);
  }
  return kNaN;
}

void sample_family(EntropyFamily f, const EntropyFamilyParams& p, double beta, Rng& rng,
                   std::span<double> xs, std::span<double> ys) {
  require(xs.size() == ys.size(), "xs and ys must have the same length");
  switch (f) {
    case EntropyFamily::gaussian: {
      const auto l = gaussian_factor(p.gaussian_cov, beta);
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const double z0 = rng.normal(), z1 = rng.normal();
        xs[i] = l[0] * z0;
        ys[i] = l[1] * z0 + l[2] * z1;
      }
      return;
    }
    case EntropyFamily::gamma:
      for (std::size_t i = 0; i < xs.size(); ++i) {
        xs[i] = sample_gamma(rng, p.gamma_shape, beta);
        ys[i] = sample_gamma(rng, p.gamma_shape, beta);
      }
      return;
    case EntropyFamily::gaussian_mixture: {
      const Mixture m = mixture_at(p, beta);
      for (std::size_t i = 0; i < xs.size(); ++i) {
        const double u = rng.uniform();
        const std::size_t k = u < m.weight[0] ? 0 : (u < m.weight[0] + m.weight[1] ? 1 : 2);
        xs[i] = rng.normal(m.mean[k][0], m.sigma[k][0]);
        ys[i] = rng.normal(m.mean[k][1], m.sigma[k][1]);
      }
      return;
    }
  }
}

double mixture_entropy_by_quadrature(const EntropyFamilyParams& p, double beta,
                                     double cells_per_sigma, double half_width_sigmas) {
  validate(p);
  validate_beta(beta);
  require(positive_finite(cells_per_sigma) && positive_finite(half_width_sigmas),
          "quadrature resolution and width must be finite and > 0");
  const Mixture m = mixture_at(p, beta);
  // Per axis a: the grid spacing and the integration box.
  std::array<double, 2> h{}, lo{}, hi{};
  std::array<std::size_t, 2> n{};
  for (std::size_t a = 0; a < 2; ++a) {
    double smin = m.sigma[0][a];
    lo[a] = hi[a] = m.mean[0][a];
    for (std::size_t k = 0; k < 3; ++k) {
      smin = std::min(smin, m.sigma[k][a]);
      lo[a] = std::min(lo[a], m.mean[k][a] - half_width_sigmas * m.sigma[k][a]);
      hi[a] = std::max(hi[a], m.mean[k][a] + half_width_sigmas * m.sigma[k][a]);
    }
    h[a] = smin / cells_per_sigma;
    n[a] = static_cast<std::size_t>(std::ceil((hi[a] - lo[a]) / h[a])) + 1;
    require(n[a] <= 1'000'000, "quadrature grid too fine");
  }
  // The integrand is ~0 at the box edges, so the trapezoid rule is the plain sum times h_x h_y.
  double sum = 0.0;
  for (std::size_t i = 0; i < n[0]; ++i) {
    const double x = lo[0] + h[0] * static_cast<double>(i);
    double row = 0.0;
    for (std::size_t j = 0; j < n[1]; ++j) {
      const double lp = mixture_log_density(m, x, lo[1] + h[1] * static_cast<double>(j));
      if (lp > kNegInf) row += std::exp(lp) * lp;
    }
    sum += row;
  }
  return -sum * h[0] * h[1];
}

double ground_truth_entropy(EntropyFamily f, const EntropyFamilyParams& p, double beta) {
  validate_beta(beta);
  switch (f) {
    case EntropyFamily::gaussian:
      return gaussian_entropy_2d(
          {beta * p.gaussian_cov[0], beta * p.gaussian_cov[1], beta * p.gaussian_cov[2]});
    case EntropyFamily::gamma:
      return 2.0 * gamma_entropy(p.gamma_shape, beta);
    case EntropyFamily::gaussian_mixture:
      return mixture_entropy_by_quadrature(p, beta);
  }
  return kNaN;
}

std::vector<double> average_ranks(std::span<const double> a) {
  std::vector<std::size_t> order(a.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t i, std::size_t j) { return a[i] < a[j]; });
  std::vector<double> ranks(a.size());
  for (std::size_t lo = 0; lo < order.size();) {
    std::size_t hi = lo + 1;
    while (hi < order.size() && a[order[hi]] == a[order[lo]]) ++hi;
    // Positions lo..hi-1 hold equal values: each gets the mean of the ranks lo+1 .. hi.
    const double rank = 0.5 * static_cast<double>(lo + 1 + hi);
    for (std::size_t k = lo; k < hi; ++k) ranks[order[k]] = rank;
    lo = hi;
  }
  return ranks;
}

double spearman_rank_correlation(std::span<const double> a, std::span<const double> b) {
  require(a.size() == b.size(), "spearman: inputs must have the same length");
  const std::size_t n = a.size();
  if (n < 2) return kNaN;
  const auto ra = average_ranks(a), rb = average_ranks(b);
  const double mean = 0.5 * static_cast<double>(n + 1);  // the mean of any average ranking
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double da = ra[i] - mean, db = rb[i] - mean;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  if (saa == 0.0 || sbb == 0.0) return kNaN;
  return sab / std::sqrt(saa * sbb);
}

EntropyValidationResult run_entropy_validation(const EntropyValidationConfig& c) {
  require(c.particles >= 2, "particles must be >= 2");
  require(c.seeds >= 1, "seeds must be >= 1");
  require(c.rho >= 2 && c.rho <= c.particles, "rho must be in [2, particles]");
  require(c.betas.size() >= 2, "at least 2 betas are needed");
  for (const double beta : c.betas) validate_beta(beta);
  validate(c.params);

  const std::size_t n = c.particles, dims = 2;
  std::vector<double> xs(n), ys(n);         // (n) particle coordinates
  const std::vector<double> log_w(n, 0.0);  // (n) uniform weights
  std::vector<double> omega(dims);          // (2) kernel sides
  std::vector<double> scratch(kernels::uniform_kernel_scratch_size(n, dims));
  const std::array<const double*, 2> coords{xs.data(), ys.data()};

  EntropyValidationResult result;
  result.rows.reserve(kEntropyFamilies.size() * c.betas.size() * c.seeds);
  const Rng root = Rng(c.seed).split(RngPurpose::experiment);
  for (std::size_t fi = 0; fi < kEntropyFamilies.size(); ++fi) {
    const EntropyFamily f = kEntropyFamilies[fi];
    const Rng family_rng = root.split(static_cast<std::uint64_t>(f));
    const std::size_t first_row = result.rows.size();
    for (std::size_t bi = 0; bi < c.betas.size(); ++bi) {
      const double beta = c.betas[bi];
      const double truth = ground_truth_entropy(f, c.params, beta);
      for (std::size_t s = 0; s < c.seeds; ++s) {
        Rng rng = family_rng.split(bi).split(s);
        sample_family(f, c.params, beta, rng, xs, ys);
        const auto e = kernels::particle_entropy(coords, n, log_w, c.rho, omega, scratch);
        const EntropyValidationRow row{f, beta, s, truth, e.h_upper, e.h_w + e.h_omega};
        if (!std::isfinite(row.ground_truth) || !std::isfinite(row.h_upper) ||
            !std::isfinite(row.h_w_plus_h_omega)) {
          throw Error("entropy validation: a non-finite entropy for " + std::string(to_string(f)) +
                      " at beta " + shown(beta) + ", seed " + std::to_string(s) +
                      " (no row is written from NaN)");
        }
        result.rows.push_back(row);
      }
    }

    // Per-family columns: (rows) over every row and (betas) over the per-beta means.
    const std::span<const EntropyValidationRow> rows(result.rows.data() + first_row,
                                                     result.rows.size() - first_row);
    std::vector<double> truth(rows.size()), upper(rows.size()), planner(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      truth[i] = rows[i].ground_truth;
      upper[i] = rows[i].h_upper;
      planner[i] = rows[i].h_w_plus_h_omega;
    }
    std::vector<double> truth_b(c.betas.size()), upper_b(c.betas.size());
    for (std::size_t bi = 0; bi < c.betas.size(); ++bi) {
      truth_b[bi] = truth[bi * c.seeds];
      upper_b[bi] = mean_of(std::span<const double>(upper).subspan(bi * c.seeds, c.seeds));
    }
    EntropyValidationSummary& sum = result.summaries[fi];
    sum = EntropyValidationSummary{};
    sum.family = f;
    sum.rows = rows.size();
    sum.spearman = spearman_rank_correlation(truth, upper);
    sum.spearman_of_means = spearman_rank_correlation(truth_b, upper_b);
    sum.spearman_h_w_plus_h_omega = spearman_rank_correlation(truth, planner);
    std::size_t holds = 0;
    sum.bound_failure_share_by_beta.assign(c.betas.size(), 0.0);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (upper[i] >= truth[i]) {
        ++holds;
      } else {
        sum.bound_failure_share_by_beta[i / c.seeds] += 1.0 / static_cast<double>(c.seeds);
      }
    }
    sum.upper_bound_share = static_cast<double>(holds) / static_cast<double>(rows.size());
  }
  return result;
}

}  // namespace tbe
