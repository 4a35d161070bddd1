// A counter-based, splittable random number generator.
//
// A stream is a 64-bit key derived from (seed, index, index, ...) by `split`; its n-th draw is a
// pure function of (key, n). Nothing depends on which thread draws, or in which order streams are
// used, so the same seed gives the same numbers at any thread count. Keys are derived with the
// SplitMix64 finaliser, which is a bijection with full avalanche; streams are practically
// independent for the counts used here (fewer than 2^32 draws per stream).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace tbe {

// Purposes a stream can be split by, so two parts of the engine never share a stream.
enum class RngPurpose : std::uint64_t {
  prior = 1,
  candidate_particle = 2,
  candidate_point = 3,
  ik_restart = 4,
  resample = 5,
  resample_noise = 6,
  uninformed_choice = 7,
  sensor_noise = 8,
  experiment = 9,
  true_pose = 10,
  move = 11,
};

class Rng {
 public:
  explicit constexpr Rng(std::uint64_t seed) : key_(mix(seed ^ 0x6a09e667f3bcc909ULL)) {}

  // A child stream for `index`; split(a).split(b) differs from split(b).split(a).
  [[nodiscard]] constexpr Rng split(std::uint64_t index) const {
    return Rng(Key{mix(key_ + 0x9e3779b97f4a7c15ULL * (index + 1))});
  }
  [[nodiscard]] constexpr Rng split(RngPurpose p) const {
    return split(static_cast<std::uint64_t>(p) + 0xa0761d6478bd642fULL);
  }

  // The next 64 random bits.
  constexpr std::uint64_t next_u64() { return mix(key_ ^ mix(counter_++ + 0x3c6ef372fe94f82bULL)); }
  // Uniform in [0, 1), 53 bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias below 2^-32 for n < 2^32).
  std::uint64_t below(std::uint64_t n) {
    __extension__ using u128 = unsigned __int128;
    return static_cast<std::uint64_t>((static_cast<u128>(next_u64()) * n) >> 64);
  }
  // Standard normal by Box-Muller (both draws consumed each call, so the count is fixed).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }

  [[nodiscard]] constexpr std::uint64_t key() const { return key_; }

 private:
  struct Key {
    std::uint64_t value;
  };
  explicit constexpr Rng(Key k) : key_(k.value) {}

  static constexpr std::uint64_t mix(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

}  // namespace tbe
