#include "tbe/kernels/uniform_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "simd/dispatch.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe::kernels {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void require_kernel_args(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                         std::span<double> omega, std::span<double> scratch) {
  constexpr const char* kName = "uniform_kernel: ";
  if (coords.empty()) {
    throw std::invalid_argument(std::string(kName) + "no coordinates (dims == 0)");
  }
  if (n_p == 0) {
    throw std::invalid_argument(std::string(kName) + "no particles");
  }
  for (const double* column : coords) {
    if (column == nullptr) {
      throw std::invalid_argument(std::string(kName) + "null coordinate column");
    }
  }
  if (omega.size() != coords.size()) {
    throw std::invalid_argument(std::string(kName) + "omega has " + std::to_string(omega.size()) +
                                " entries for " + std::to_string(coords.size()) + " dimensions");
  }
  if (scratch.size() < uniform_kernel_scratch_size(n_p, coords.size())) {
    throw std::invalid_argument(std::string(kName) + "scratch too small");
  }
  effective_rho(rho, n_p);
}

// Eq. 4 from the summed box sides: mean over particles, times 1 / (rho^(1/d) - 1), floored.
void finish(std::span<double> omega, std::size_t n_p, std::size_t rho) {
  const double dims = static_cast<double>(omega.size());
  const double scale = 1.0 / (std::pow(static_cast<double>(rho), 1.0 / dims) - 1.0);
  for (double& side : omega) {
    side = std::max(side / static_cast<double>(n_p) * scale, kUniformKernelSideFloor);
  }
}

// The cases both paths share: one particle (no extent) and rho clamped to N_p (every box is the
// bounding box of the set). Returns true when omega is done.
bool special_case(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                  std::span<double> omega) {
  if (n_p == 1) {
    std::fill(omega.begin(), omega.end(), kUniformKernelSideFloor);
    return true;
  }
  if (rho < n_p) {
    return false;
  }
  for (std::size_t d = 0; d < coords.size(); ++d) {
    const auto [lo, hi] = std::minmax_element(coords[d], coords[d] + n_p);
    omega[d] = (*hi - *lo) * static_cast<double>(n_p);  // summed over the n_p identical boxes
  }
  finish(omega, n_p, rho);
  return true;
}

}  // namespace

namespace simd {
double kth_smallest(double* values, std::size_t n, std::size_t k) noexcept {
  std::nth_element(values, values + k, values + n);
  return values[k];
}
}  // namespace simd

std::size_t effective_rho(std::size_t rho, std::size_t n_p) {
  if (rho < 2) {
    throw std::invalid_argument("uniform_kernel: rho must be >= 2, got " + std::to_string(rho));
  }
  return std::min(rho, n_p);
}

void uniform_kernel(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                    std::span<double> omega, std::span<double> scratch, Isa isa) {
  if (isa == Isa::scalar) {
    uniform_kernel_scalar(coords, n_p, rho, omega, scratch);
    return;
  }
  require_kernel_args(coords, n_p, rho, omega, scratch);
  const std::size_t r = effective_rho(rho, n_p);
  if (special_case(coords, n_p, r, omega)) {
    return;
  }
  simd::call<simd::UniformKernelSidesKernel>(isa, "uniform_kernel", coords.data(), coords.size(),
                                             n_p, r, omega.data(), scratch.data());
  finish(omega, n_p, r);
}

void uniform_kernel_scalar(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                           std::span<double> omega, std::span<double> scratch) {
  require_kernel_args(coords, n_p, rho, omega, scratch);
  const std::size_t r = effective_rho(rho, n_p);
  if (special_case(coords, n_p, r, omega)) {
    return;
  }
  const std::size_t dims = coords.size();
  double* dist = scratch.data();  // (n_p) squared distances from particle i
  double* lo = dist + 2 * n_p;    // (dims) box of particle i
  double* hi = lo + dims;         // (dims)
  std::fill(omega.begin(), omega.end(), 0.0);
  for (std::size_t i = 0; i < n_p; ++i) {
    for (std::size_t k = 0; k < n_p; ++k) {
      double s = 0.0;
      for (std::size_t d = 0; d < dims; ++d) {
        const double diff = coords[d][k] - coords[d][i];
        s = s + diff * diff;
      }
      dist[k] = s;
    }
    // Take the r nearest one at a time in (distance, index) order: each pick is the smallest pair
    // above the previous one. O(r n_p), obviously the documented neighbour set.
    std::fill(lo, lo + dims, kInf);
    std::fill(hi, hi + dims, -kInf);
    double prev_dist = -kInf;
    std::size_t prev_index = 0;
    bool first = true;
    for (std::size_t pick = 0; pick < r; ++pick) {
      std::size_t best = n_p;
      for (std::size_t k = 0; k < n_p; ++k) {
        const bool after_prev =
            first || dist[k] > prev_dist || (dist[k] == prev_dist && k > prev_index);
        if (after_prev && (best == n_p || dist[k] < dist[best])) {
          best = k;  // ties keep the lower index: k only grows
        }
      }
      first = false;
      prev_dist = dist[best];
      prev_index = best;
      for (std::size_t d = 0; d < dims; ++d) {
        lo[d] = std::min(lo[d], coords[d][best]);
        hi[d] = std::max(hi[d], coords[d][best]);
      }
    }
    for (std::size_t d = 0; d < dims; ++d) {
      omega[d] += hi[d] - lo[d];
    }
  }
  finish(omega, n_p, r);
}

DensityTerms density_terms(std::span<const double> omega) {
  if (omega.empty()) {
    throw std::invalid_argument("density_terms: empty kernel");
  }
  double sum = 0.0;
  double log_volume = 0.0;
  for (const double side : omega) {
    if (!(side > 0.0)) {
      throw std::invalid_argument("density_terms: kernel side " + std::to_string(side) +
                                  " is not > 0");
    }
    sum += side;
    log_volume += std::log(side);
  }
  return {std::log(sum / static_cast<double>(omega.size())), log_volume};
}

ParticleEntropy particle_entropy(std::span<const double* const> coords, std::size_t n_p,
                                 std::span<const double> log_w, std::size_t rho,
                                 std::span<double> omega, std::span<double> scratch, Isa isa) {
  if (log_w.size() != n_p) {
    throw std::invalid_argument("particle_entropy: " + std::to_string(log_w.size()) +
                                " log-weights for " + std::to_string(n_p) + " particles");
  }
  uniform_kernel(coords, n_p, rho, omega, scratch, isa);
  const DensityTerms density = density_terms(omega);
  ParticleEntropy out;
  out.h_w = weight_entropy(log_w, isa);
  out.h_omega = density.h_omega;
  out.log_volume = density.log_volume;
  out.h_upper = out.h_w + out.log_volume;
  return out;
}

}  // namespace tbe::kernels
