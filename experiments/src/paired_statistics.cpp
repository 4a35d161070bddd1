#include "tbe/experiments/paired_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace tbe {
namespace {

// The continued fraction of I_x(a, b) (without its prefactor x^a y^b / (a B(a, b))), evaluated by
// the modified Lentz method. Converges fast for x < (a + 1) / (a + b + 2); the number of terms
// grows like sqrt(max(a, b)).
double incomplete_beta_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-16;
  constexpr int kMaxTerms = 1000000;
  const auto guard = [](double v) { return std::abs(v) < kTiny ? kTiny : v; };
  double c = 1;
  double d = 1 / guard(1 - (a + b) * x / (a + 1));
  double h = d;
  for (int m = 1; m <= kMaxTerms; ++m) {
    const double md = m;
    // Even step: d_{2m} = m (b - m) x / ((a + 2m - 1)(a + 2m)).
    double num = md * (b - md) * x / ((a + 2 * md - 1) * (a + 2 * md));
    d = 1 / guard(1 + num * d);
    c = guard(1 + num / c);
    h *= d * c;
    // Odd step: d_{2m+1} = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1)).
    num = -(a + md) * (a + b + md) * x / ((a + 2 * md) * (a + 2 * md + 1));
    d = 1 / guard(1 + num * d);
    c = guard(1 + num / c);
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1) < kEps) break;
  }
  return h;
}

// P(T > t) for t >= 0: I_{df/(df+t^2)}(df/2, 1/2) / 2.
double student_t_upper_tail(double t, double df) {
  const double t2 = t * t;
  const double x = df / (df + t2);     // 0 when t2 is infinite
  const double y = 1 / (1 + df / t2);  // 1 - x without cancellation; 0 at t = 0 (1 / inf)
  return 0.5 * regularized_incomplete_beta(df / 2, 0.5, x, y);
}

}  // namespace

double regularized_incomplete_beta(double a, double b, double x, double y) {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(y >= 0)) {
    throw std::invalid_argument("regularized_incomplete_beta: needs a, b > 0 and 0 <= x <= 1");
  }
  if (x <= 0) return 0;
  if (y <= 0) return 1;
  // log of x^a y^b / B(a, b); log1p keeps the digits of a log near 0.
  const double log_x = x > 0.5 ? std::log1p(-y) : std::log(x);
  const double log_y = y > 0.5 ? std::log1p(-x) : std::log(y);
  const double log_front =
      a * log_x + b * log_y - (std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b));
  const double front = std::exp(log_front);
  if (x < (a + 1) / (a + b + 2)) return front * incomplete_beta_fraction(a, b, x) / a;
  return 1 - front * incomplete_beta_fraction(b, a, y) / b;
}

double student_t_cdf(double t, double df) {
  if (!(df > 0)) throw std::invalid_argument("student_t_cdf: needs df > 0");
  if (std::isnan(t)) return t;
  const double tail = student_t_upper_tail(std::abs(t), df);
  return t >= 0 ? 1 - tail : tail;
}

double student_t_quantile(double p, double df) {
  if (!(p > 0 && p < 1)) throw std::invalid_argument("student_t_quantile: needs 0 < p < 1");
  if (!(df > 0)) throw std::invalid_argument("student_t_quantile: needs df > 0");
  if (p == 0.5) return 0;
  // Bisection for the t >= 0 whose upper tail is q (the tail falls as t grows), mirrored for p
  // below one half: the tail is computed directly, so small q keeps its digits.
  const double q = std::min(p, 1 - p);
  double lo = 0, hi = 1;
  for (int i = 0; i < 2000 && student_t_upper_tail(hi, df) > q; ++i) {
    lo = hi;
    hi *= 2;
  }
  for (int i = 0; i < 400 && hi - lo > 1e-13 * hi; ++i) {
    const double mid = lo + (hi - lo) / 2;
    (student_t_upper_tail(mid, df) > q ? lo : hi) = mid;
  }
  const double t = lo + (hi - lo) / 2;
  return p > 0.5 ? t : -t;
}

double mcnemar_exact_p(std::size_t b, std::size_t c) {
  const std::size_t n = b + c, m = std::min(b, c);
  if (n == 0) return 1;
  if (n <= 63) {
    // Exact: row n of Pascal's triangle in 64-bit integers (C(63, k) < 2^60), and the sum of its
    // first m + 1 entries (at most 2^62, as m <= n / 2).
    std::uint64_t row[64] = {1};
    for (std::size_t i = 1; i <= n; ++i) {
      for (std::size_t k = i; k > 0; --k) row[k] += row[k - 1];
    }
    std::uint64_t sum = 0;
    for (std::size_t k = 0; k <= m; ++k) sum += row[k];
    // 2 * sum / 2^n
    return std::min(1.0, std::ldexp(static_cast<double>(sum), 1 - static_cast<int>(n)));
  }
  // C(n, k) / 2^n for k <= m <= n / 2 grows with k: sum from the largest term, term_m, down,
  // as term_m * (1 + r_m + r_m r_{m-1} + ...) with r_k = term_{k-1} / term_k = k / (n - k + 1).
  const double nd = static_cast<double>(n), md = static_cast<double>(m);
  const double log_term_m =
      std::lgamma(nd + 1) - std::lgamma(md + 1) - std::lgamma(nd - md + 1) - nd * std::log(2.0);
  double ratio = 1, sum = 1;
  for (std::size_t k = m; k > 0; --k) {
    ratio *= static_cast<double>(k) / static_cast<double>(n - k + 1);
    sum += ratio;
    if (ratio < 1e-17 * sum) break;  // the rest fall at least as fast: below the last digit
  }
  return std::min(1.0, 2 * std::exp(log_term_m + std::log(sum)));
}

double sample_quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

MeanCi95 mean_ci95(const std::vector<double>& x) {
  MeanCi95 r;
  r.n = x.size();
  if (r.n == 0) return r;
  double s = 0;
  for (double v : x) s += v;
  r.mean = s / static_cast<double>(r.n);
  r.ci95 = {r.mean, r.mean};
  if (r.n < 2) return r;
  double ss = 0;
  for (double v : x) ss += (v - r.mean) * (v - r.mean);
  r.sd = std::sqrt(ss / static_cast<double>(r.n - 1));
  const double half = student_t_quantile(0.975, static_cast<double>(r.n - 1)) * r.sd /
                      std::sqrt(static_cast<double>(r.n));
  r.ci95 = {r.mean - half, r.mean + half};
  return r;
}

PairedSummary paired_summary(const std::vector<PairedTrial>& a, const std::vector<PairedTrial>& b) {
  if (a.size() != b.size()) {
    throw std::invalid_argument("paired_summary: the two methods have different numbers of trials");
  }
  PairedSummary s;
  s.pairs = a.size();
  std::vector<double> diff;
  diff.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].success && b[i].success) {
      ++s.both;
    } else if (a[i].success) {
      ++s.only_a;
    } else if (b[i].success) {
      ++s.only_b;
    } else {
      ++s.neither;
    }
    diff.push_back(b[i].iterations - a[i].iterations);
  }
  s.mcnemar_p = mcnemar_exact_p(s.only_a, s.only_b);
  s.iterations_diff = mean_ci95(diff);
  return s;
}

}  // namespace tbe
