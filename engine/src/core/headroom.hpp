// Buffers that a host reuses across planning iterations of slowly varying size (particles,
// candidates, trajectory lengths): growing them with headroom makes them stop reallocating
// after a few iterations, so a steady iteration allocates nothing.
#pragma once

#include <algorithm>
#include <cstddef>

namespace tbe::detail {

// v.resize(n), reserving half again as much whenever v must grow.
template <class Vector>
void resize_with_headroom(Vector& v, std::size_t n) {
  if (n > v.capacity()) v.reserve(n + n / 2);
  v.resize(n);
}

// v = n copies of value, with the same growth rule.
template <class Vector, class T>
void assign_with_headroom(Vector& v, std::size_t n, const T& value) {
  resize_with_headroom(v, n);
  std::fill(v.begin(), v.end(), value);
}

// v = [first, first + n), with the same growth rule.
template <class Vector, class It>
void assign_with_headroom(Vector& v, It first, std::size_t n) {
  resize_with_headroom(v, n);
  std::copy(first, first + static_cast<long>(n), v.begin());
}

}  // namespace tbe::detail
