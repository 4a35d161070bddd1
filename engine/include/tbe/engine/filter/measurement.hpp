// How the robot's contact readings of one motion score a particle (paper, Eq. 21 and the
// conventions it leaves open). MuJoCo-free: any world that predicts distances can use it.
//
// Measurements. The robot's binary contact signal is sampled every `period_steps` physics steps
// (default 10 steps = 10 ms at the 1 kHz control rate): z_j is the signal at t_j = j * period,
// j = 1..K, K = executed steps / period_steps. Particle i's signed distance d_ij between the box
// and the hand-side links at t_j (tbe::kernels::object_distance; <= 0 touching) enters
//   log L_i = sum over the motion's factors of log P(z | d)
// with P from tbe::kernels (smooth: alpha_fp + (alpha_tp - alpha_fp) exp(-gamma max(d, 0));
// binary: alpha_tp if d <= 0 else alpha_fp). By default (ReadingGrouping::runs) a factor is a
// contact reading at its d_ij, or a run of no-contact readings at its smallest d_ij;
// ReadingGrouping::each makes every reading a factor, sum_j log P(z_j | d_ij).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "tbe/kernels/likelihood.hpp"

namespace tbe {

// How the readings of one motion combine into its likelihood. The paper's Eq. 21 scores one
// reading; it leaves open how a motion's readings, taken every period, combine.
enum class ReadingGrouping : std::uint8_t {
  // Every reading is an independent factor P(z_j | d_j) (the Table II experiment's filter,
  // which scores one reading at a time, is the same either way).
  each,
  // Each maximal run of no-contact readings is one factor P(z = 0 | min_j d_j), at the run's
  // closest approach, and each contact reading a factor P(z = 1 | d_j). A no-contact reading
  // directly followed by a contact reading is left out. Why: the signal is a force threshold
  // on filtered torques, not a distance. A touch that grazes or rests moves no torque for as
  // long as it lasts, and the model's distance error is the same over a run, so a run's
  // readings are not independent: scored one by one, a hand that passes 0.5 mm from the true
  // box for ten readings multiplies its likelihood by 0.8^10 against a box the hand missed by
  // a centimetre. And the signal lags the touch (the observer's time constant, the force
  // build-up): the reading in which a touch begins often still reads 0. Deep or long contacts
  // the robot did not feel are still penalised: by the early stop the prediction models
  // (ParticleFilterConfig::stop_force) and by the run's one factor. Its effect on Table I is
  // in docs/results.md.
  runs,
};

namespace detail {
// One factor of a motion's likelihood: readings first..last (inclusive), scored as one reading
// at their closest approach.
struct ReadingFactor {
  bool contact;
  std::size_t first, last;
};
}  // namespace detail

struct MeasurementConfig {
  kernels::ContactModel model = kernels::ContactModel::smooth;
  kernels::ContactModelParams params{};  // the paper's; ParticleFilter takes the WorldModel's
  std::size_t period_steps = 10;         // physics steps between measurements (10 ms at 1 kHz)
  ReadingGrouping grouping = ReadingGrouping::runs;
};

// log_lik[i] = the log-likelihood of the readings z for particle i of n = log_lik.size(), with
// distance[j * n + i] its distance at reading j; for ReadingGrouping::each
// sum_j log P(z[j] | distance[j * n + i]). z: (K) measurements (0 or nonzero = contact);
// distance: (K x n) measurement-major, m; log_lik: (n). `contact_follows`: a contact reading
// comes right after z (ReadingGrouping::runs then leaves out a trailing no-contact reading).
// A NaN distance gives -inf for that particle. Throws InputError if distance.size() != K * n,
// std::invalid_argument (from the kernel) for invalid params.
void sequence_log_likelihood(const MeasurementConfig& cfg, std::span<const std::uint8_t> z,
                             std::span<const double> distance, std::span<double> log_lik,
                             bool contact_follows = false);

}  // namespace tbe
