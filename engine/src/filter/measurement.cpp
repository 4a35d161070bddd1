#include "tbe/engine/filter/measurement.hpp"

#include <vector>

#include "filter/support.hpp"

namespace tbe {
namespace detail {

void reading_factors(ReadingGrouping grouping, std::span<const std::uint8_t> z,
                     bool contact_follows, std::vector<ReadingFactor>& out) {
  out.clear();
  for (std::size_t j = 0; j < z.size(); ++j) {
    const bool contact = z[j] != 0;
    if (grouping == ReadingGrouping::each || contact) {
      out.push_back({contact, j, j});
      continue;
    }
    std::size_t last = j;  // the run of no-contact readings j..last
    while (last + 1 < z.size() && z[last + 1] == 0) ++last;
    const bool followed = last + 1 < z.size() || contact_follows;
    if (followed && last == j) {  // only the reading the touch's lag may explain
      continue;
    }
    out.push_back({false, j, followed ? last - 1 : last});
    j = last;
  }
}

}  // namespace detail

void sequence_log_likelihood(const MeasurementConfig& cfg, std::span<const std::uint8_t> z,
                             std::span<const double> distance, std::span<double> log_lik,
                             bool contact_follows) {
  const std::size_t n = log_lik.size();
  const std::size_t k = z.size();
  if (distance.size() != k * n) {
    throw InputError("sequence_log_likelihood: distance must hold K x N values");
  }
  std::fill(log_lik.begin(), log_lik.end(), 0.0);
  std::vector<detail::ReadingFactor> factors;
  std::vector<double> run_min;
  detail::accumulate_readings(
      cfg, z, contact_follows, [&](std::size_t j) { return distance.subspan(j * n, n); }, factors,
      run_min, log_lik);
  for (double& l : log_lik) {
    if (std::isnan(l)) l = detail::kNegInf;
  }
}

}  // namespace tbe
