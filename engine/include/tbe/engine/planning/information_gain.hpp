// Expected information gain of one candidate motion (paper Alg. 1; docs/design.md, "Information
// gain").
//
// Given the belief at the start (particles x_0, weights w_0) and the predicted particle states
// x_k along the candidate at evaluation steps k = 1..K, the gain at step k is
//
//   dH_k = lambda_w (H_w,0 - E[H_w,k]) + lambda_Omega (H_Omega[x_0] - H_Omega[x_k])
//
// (the paper's line 8 with its sign typo fixed and separate weights for the two terms). The
// candidate's gain is max_k dH_k, reached at its prune step. The hypothetical measurement of
// hypothesis j at step k is z_j = [particle j in contact at step k]; P(z | x_i,k) is the contact
// model on particle i's distance at step k. E[H_w,k] uses the grouped O(N_p) form by default, the
// pairwise form on request (same value), or the history variant in which hypothesis j carries its
// whole measurement sequence z_j,1..k rather than the single step of Eq. 10.
//
// A particle whose rollout diverged is excluded from this candidate's evaluation (weight zero
// there); it is not scored as if its prediction were real.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/world_model.hpp"
#include "tbe/kernels/likelihood.hpp"

namespace tbe {

enum class WeightTerm { grouped, pairwise, history };

struct GainConfig {
  double lambda_w = 1.0;      // weight of the weight-entropy term
  double lambda_omega = 1.0;  // weight of the density term
  std::size_t rho = 6;        // nearest neighbours for the kernel Omega
  double yaw_scale = 0.05;    // m per rad in the entropy coordinates (half the box's longest side)
  WeightTerm weight_term = WeightTerm::grouped;
};

// The predicted belief along one candidate at its evaluation steps, SoA, step-major.
struct PredictedBelief {
  std::size_t n_particles = 0;
  std::size_t n_steps = 0;
  std::vector<double> x, y, yaw;      // (n_steps x n_particles) box pose; yaw in rad
  std::vector<double> distance;       // (n_steps x n_particles) hand-side-to-box distance, m
  std::vector<std::uint8_t> contact;  // (n_steps x n_particles) robot touches the box
  std::vector<std::uint8_t> moved;    // (n_steps) any particle's pose differs from step k-1
  std::vector<std::uint8_t> valid;    // (n_particles) rollout did not diverge

  void resize(std::size_t particles, std::size_t steps);
  // Capacity for `particles` x `steps` without changing the size.
  void reserve(std::size_t particles, std::size_t steps);
};

struct GainCurve {
  double h_w0 = 0;                  // weight entropy of the start belief
  double h_omega0 = 0;              // density term of the start belief
  std::vector<double> expected_hw;  // (n_steps) E[H_w,k]
  std::vector<double> h_omega;      // (n_steps) H_Omega[x_k]
  std::vector<double> gain;         // (n_steps) dH_k
  std::size_t best_step = 0;        // argmax_k gain (the prune step), first on ties
  double best_gain = 0;             // max_k gain
};

// Scratch reused across calls so that a steady planning iteration does not allocate.
// Its contents are internal to information_gain.
struct GainWorkspace {
  void reserve(std::size_t n_particles, WeightTerm term);

  std::vector<double> log_w0, p, ll1, ll0, cx, cy, cyaw, yaw0_unwrapped;  // (n_particles)
  std::vector<double> omega;                                              // (3)
  std::vector<double> scratch;                                            // kernel scratch
  std::vector<double> history;  // (n_particles x n_particles), history variant only
};

// Fills `out` (resized as needed); `contact` is the measurement model the hypothetical readings
// are scored with (the world model's, WorldModel::contact). Throws tbe::InputError on mismatched
// sizes or an invalid config (rho < 2, non-finite weights or scale).
void information_gain(const Belief& b0, const PredictedBelief& pred, const GainConfig& cfg,
                      const ContactModelConfig& contact, GainWorkspace& ws, GainCurve& out);
GainCurve information_gain(const Belief& b0, const PredictedBelief& pred, const GainConfig& cfg,
                           const ContactModelConfig& contact, GainWorkspace& ws);

// H_Omega (Eq. 8) of a belief's current particles in the entropy coordinates.
double density_term(const Belief& b, std::size_t rho, double yaw_scale);

}  // namespace tbe
