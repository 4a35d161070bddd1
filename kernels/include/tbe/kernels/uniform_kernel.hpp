// The shared uniform kernel Omega of a particle set (paper Eq. 4) and the entropy terms built on
// it: H_Omega = log(mean_d Omega_d) (Eq. 8), log V(Omega) = sum_d log Omega_d, and the upper bound
// H_upper = H_w + log V(Omega) (Eq. 5).
//
// Omega (docs/design.md): for each particle take its rho nearest particles INCLUDING itself
// (Euclidean distance in the given coordinates), fit the tight axis-aligned box, average each box
// side over all particles (unweighted), and scale by 1 / (rho^(1/d) - 1). On a regular 1-D grid of
// spacing h this is exactly h. Ties in distance are broken by particle index (lower first), so the
// result does not depend on the code path. Each Omega_d is floored at kUniformKernelSideFloor, so
// duplicate particles (or a single one) never give 0, -inf or NaN downstream.
//
// rho >= N_p is clamped to N_p (every box is then the bounding box of the whole set); a single
// particle (N_p == 1) has no extent: every side is the floor. The neighbour search is brute force,
// O(N_p^2 d) distances with an O(N_p) selection per particle, meant for N_p up to a few thousand.
#pragma once

#include <cstddef>
#include <span>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

/// Floor of every kernel side, in coordinate units (m for the default entropy coordinates).
inline constexpr double kUniformKernelSideFloor = 1e-12;

/// The paper's number of neighbours.
inline constexpr std::size_t kDefaultRho = 6;

/// Doubles of scratch uniform_kernel needs (either path): 2 N_p + 2 d.
constexpr std::size_t uniform_kernel_scratch_size(std::size_t n_p, std::size_t dims) noexcept {
  return 2 * n_p + 2 * dims;
}

/// The rho actually used: min(rho, n_p). Throws std::invalid_argument if rho < 2.
std::size_t effective_rho(std::size_t rho, std::size_t n_p);

/// Omega_d for d = 0..dims-1. coords: (dims) pointers, coords[d] -> (n_p) coordinate d of every
/// particle (SoA). omega: (dims) output, coordinate units. scratch: >= uniform_kernel_scratch_size
/// doubles, overwritten. Throws std::invalid_argument for dims == 0, n_p == 0, a null column,
/// omega.size() != dims, a short scratch, rho < 2, or an unsupported `isa`. Coordinates must be
/// finite.
void uniform_kernel(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                    std::span<double> omega, std::span<double> scratch, Isa isa = Isa::best);
void uniform_kernel_scalar(std::span<const double* const> coords, std::size_t n_p, std::size_t rho,
                           std::span<double> omega, std::span<double> scratch);

/// The density terms of a kernel. omega: (d), every side > 0 (as uniform_kernel returns).
struct DensityTerms {
  double h_omega = 0.0;     ///< log(mean_d Omega_d), Eq. 8 (the planner's density term)
  double log_volume = 0.0;  ///< log V(Omega) = sum_d log Omega_d
};
/// Throws std::invalid_argument for an empty omega or a side that is not > 0.
DensityTerms density_terms(std::span<const double> omega);

/// Every entropy term of a weighted particle set at once.
struct ParticleEntropy {
  double h_w = 0.0;         ///< weight entropy, nats
  double h_omega = 0.0;     ///< Eq. 8
  double log_volume = 0.0;  ///< log V(Omega)
  double h_upper = 0.0;     ///< Eq. 5: h_w + log_volume
};
/// Runs uniform_kernel (omega receives the sides), weight_entropy(log_w) and density_terms.
/// log_w: (n_p) unnormalised log-weights. Errors as those functions.
ParticleEntropy particle_entropy(std::span<const double* const> coords, std::size_t n_p,
                                 std::span<const double> log_w, std::size_t rho,
                                 std::span<double> omega, std::span<double> scratch,
                                 Isa isa = Isa::best);

}  // namespace tbe::kernels
