// Finiteness of a flat array of doubles. Private.
#pragma once

#include <cmath>

namespace tbe::detail {

// Whether v[0..n) are all finite.
inline bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace tbe::detail
