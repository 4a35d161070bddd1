// Shared helpers of the kernel tests: which instruction sets to run, tolerances, random inputs.
#pragma once

#include <cmath>
#include <cstddef>
#include <random>
#include <string>
#include <vector>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels::test {

/// Every SIMD set this CPU can run, plus Isa::best (the dispatched one).
inline std::vector<Isa> simd_isas_here() {
  std::vector<Isa> out{Isa::best};
  for (const Isa isa : compiled_simd_isas()) {
    if (isa_available(isa)) {
      out.push_back(isa);
    }
  }
  return out;
}

/// The isa's name as a std::string (doctest prints a const char* as a pointer).
inline std::string name(Isa isa) {
  return isa_name(isa);
}

/// |a - b| <= rel max(|a|, |b|) + abs; equal infinities and two NaNs count as close.
/// SIMD and scalar paths differ by a few ulp where xsimd's exp/log replace libm's; quantities that
/// can be near 0 (log-likelihoods of near-certain outcomes, entropies of near-certain beliefs)
/// also get an absolute floor: an absolute error e in a log-likelihood is a relative error e in
/// the likelihood itself.
inline bool close(double a, double b, double rel = 1e-12, double abs = 0.0) {
  if (std::isnan(a) || std::isnan(b)) {
    return std::isnan(a) && std::isnan(b);
  }
  if (a == b) {
    return true;  // also equal infinities
  }
  return std::fabs(a - b) <= rel * std::fmax(std::fabs(a), std::fabs(b)) + abs;
}

/// Fixed-seed generator so that a failure reproduces.
inline std::mt19937_64 rng(unsigned long long seed) {
  return std::mt19937_64(seed);
}

inline double uniform(std::mt19937_64& g, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(g);
}

inline std::size_t uniform_index(std::mt19937_64& g, std::size_t lo, std::size_t hi) {
  return std::uniform_int_distribution<std::size_t>(lo, hi)(g);
}

/// A small 3-vector for the geometry oracles (independent of the kernels' code).
struct V3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
inline V3 operator+(V3 a, V3 b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline V3 operator-(V3 a, V3 b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline V3 operator*(double s, V3 a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline double dot(V3 a, V3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(V3 a) {
  return std::sqrt(dot(a, a));
}
inline double comp(V3 a, int i) {
  return i == 0 ? a.x : (i == 1 ? a.y : a.z);
}

}  // namespace tbe::kernels::test
