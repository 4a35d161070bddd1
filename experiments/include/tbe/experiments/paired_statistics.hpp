// Paired statistics of two methods run on the same trials (episode e of a grasp sweep gives both
// methods the same true box): the exact McNemar test on the success outcomes, and a Student-t
// confidence interval of the mean per-trial difference; and the sample quantile the experiments'
// and benchmarks' summaries share. Pure math, no I/O.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace tbe {

// The exact two-sided McNemar test: with b trials where only the first method succeeded, c where
// only the second did and n = b + c, the two-sided binomial test of b against Binomial(n, 1/2):
//   p = min(1, 2 * sum_{k=0}^{min(b,c)} C(n,k) / 2^n),   p = 1 when n = 0.
// Exact (integer sums) for n <= 63, otherwise summed stably in log space from the largest term
// (its only rounding of note is lgamma's, relative to the log of C(n, min(b,c)) / 2^n). A p below
// the smallest double is 0.
double mcnemar_exact_p(std::size_t b, std::size_t c);

// The regularized incomplete beta function I_x(a, b) = B(x; a, b) / B(a, b) for a, b > 0 and
// 0 <= x <= 1, by its continued fraction (modified Lentz) on the side where it converges fast.
// `y` = 1 - x, given separately so that x near 1 loses no digits (pass 1 - x otherwise).
double regularized_incomplete_beta(double a, double b, double x, double y);

// The CDF of Student's t distribution with `df` > 0 degrees of freedom:
//   P(T <= t) = 1 - I_{df/(df+t^2)}(df/2, 1/2) / 2 for t >= 0, and 1 - P(T <= -t) for t < 0.
double student_t_cdf(double t, double df);

// The p-quantile of Student's t with `df` > 0 degrees of freedom (0 < p < 1): the t with
// student_t_cdf(t, df) = p, by bisection to about 1e-12 relative. t_{0.975, df} falls with df
// towards the normal quantile 1.959964 (12.7062 at df = 1). Throws std::invalid_argument for p
// outside (0, 1) or df <= 0.
double student_t_quantile(double p, double df);

// The sample mean of `x` and its two-sided 95 % Student-t interval
//   mean +- t_{0.975, n-1} * sd / sqrt(n),  sd the sample standard deviation (divisor n - 1),
// for n >= 2; for n = 1 the interval is [mean, mean], for n = 0 mean 0 and [0, 0].
struct MeanCi95 {
  std::size_t n = 0;
  double mean = 0, sd = 0;
  std::array<double, 2> ci95{0.0, 0.0};
};
MeanCi95 mean_ci95(const std::vector<double>& x);

// The q-quantile (q clamped to [0, 1]) of the sample `v`, linear between its order statistics
// (numpy's default); 0 for an empty sample.
double sample_quantile(std::vector<double> v, double q);

// One trial of one method.
struct PairedTrial {
  bool success = false;
  double iterations = 0;
};

// Trials a[i] and b[i] are one pair (the same trial given to methods a and b). Counts of success
// over the pairs (only a, only b, both, neither), the exact McNemar p of only_a against only_b, and
// the mean and 95 % interval (mean_ci95) of d_i = b[i].iterations - a[i].iterations.
struct PairedSummary {
  std::size_t pairs = 0, only_a = 0, only_b = 0, both = 0, neither = 0;
  double mcnemar_p = 1;
  MeanCi95 iterations_diff;  // b - a
};
// Throws std::invalid_argument when a and b differ in size.
PairedSummary paired_summary(const std::vector<PairedTrial>& a, const std::vector<PairedTrial>& b);

}  // namespace tbe
