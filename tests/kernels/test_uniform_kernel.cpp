// The uniform kernel Omega (Eq. 4) and the density terms (Eq. 5, 8): the 1-D grid property,
// SIMD against the scalar reference, duplicates, one particle, rho clamping, errors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/uniform_kernel.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tk = tbe::kernels;
using tk::Isa;
using tk::test::close;

namespace {

// A particle set in SoA: cols[d][i].
struct Points {
  std::vector<std::vector<double>> cols;  // (dims) x (n)
  std::size_t n() const { return cols.empty() ? 0 : cols[0].size(); }
  std::vector<const double*> pointers() const {
    std::vector<const double*> out;
    for (const auto& c : cols) {
      out.push_back(c.data());
    }
    return out;
  }
};

std::vector<double> omega_of(const Points& pts, std::size_t rho, Isa isa) {
  const auto ptrs = pts.pointers();
  std::vector<double> omega(pts.cols.size());
  std::vector<double> scratch(tk::uniform_kernel_scratch_size(pts.n(), pts.cols.size()));
  tk::uniform_kernel(ptrs, pts.n(), rho, omega, scratch, isa);
  return omega;
}

// Random clouds, sometimes clustered, sometimes with repeated particles or a quantised
// coordinate (so that distance ties are common).
Points random_points(std::mt19937_64& g, std::size_t n, std::size_t dims) {
  Points pts;
  pts.cols.assign(dims, std::vector<double>(n));
  const double style = tk::test::uniform(g, 0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t d = 0; d < dims; ++d) {
      double v = tk::test::uniform(g, -0.1, 0.1) + (i % 2 == 0 ? 0.0 : 0.3);
      if (style < 0.25) {
        v = std::round(v * 20.0) / 20.0;  // a lattice: many exact ties
      }
      pts.cols[d][i] = v;
    }
    if (style > 0.75 && i > 0 && tk::test::uniform(g, 0.0, 1.0) < 0.3) {
      const std::size_t src = tk::test::uniform_index(g, 0, i - 1);
      for (std::size_t d = 0; d < dims; ++d) {
        pts.cols[d][i] = pts.cols[d][src];  // duplicate
      }
    }
  }
  return pts;
}

void check_against_scalar(const Points& pts, std::size_t rho, Isa isa) {
  const auto ref = omega_of(pts, rho, Isa::scalar);
  const auto got = omega_of(pts, rho, isa);
  for (std::size_t d = 0; d < ref.size(); ++d) {
    // The paths select the same neighbours and sum the same sides in the same order.
    REQUIRE_MESSAGE(got[d] == ref[d], "isa ", tk::test::name(isa), " n ", pts.n(), " dims ",
                    ref.size(), " rho ", rho, " d ", d, " got ", got[d], " ref ", ref[d]);
  }
}

}  // namespace

TEST_CASE("uniform kernel: a regular 1-D grid of spacing h gives exactly h") {
  for (const double h : {1e-3, 0.01, 0.37, 5.0}) {
    for (const std::size_t n : {2u, 3u, 6u, 7u, 10u, 100u, 1000u}) {
      for (const std::size_t rho : {2u, 3u, 6u, 10u, 40u, 5000u}) {
        Points pts;
        pts.cols.assign(1, std::vector<double>(n));
        for (std::size_t i = 0; i < n; ++i) {
          pts.cols[0][i] = -1.0 + h * static_cast<double>(i);
        }
        for (const Isa isa : tk::test::simd_isas_here()) {
          const auto omega = omega_of(pts, rho, isa);
          CHECK_MESSAGE(close(omega[0], h, 1e-12), "h ", h, " n ", n, " rho ", rho, " isa ",
                        tk::test::name(isa), " omega ", omega[0]);
        }
        if (n <= 100) {
          CHECK(close(omega_of(pts, rho, Isa::scalar)[0], h, 1e-12));
        }
      }
    }
  }
}

TEST_CASE("uniform kernel: the grid property holds for shuffled particles too") {
  auto g = tk::test::rng(41);
  const std::size_t n = 50;
  Points pts;
  pts.cols.assign(1, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i) {
    pts.cols[0][i] = 0.25 * static_cast<double>(i);
  }
  std::shuffle(pts.cols[0].begin(), pts.cols[0].end(), g);
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    CHECK(close(omega_of(pts, 6, isa)[0], 0.25, 1e-12));
  }
}

TEST_CASE("uniform kernel: SIMD equals scalar at every N_p 1 .. 2 width + 1") {
  auto g = tk::test::rng(42);
  for (const Isa isa : tk::test::simd_isas_here()) {
    const std::size_t w = tk::isa_lanes(isa);
    for (std::size_t n = 1; n <= 2 * w + 1; ++n) {
      for (std::size_t dims = 1; dims <= 4; ++dims) {
        for (const std::size_t rho : {2u, 3u, 6u}) {
          check_against_scalar(random_points(g, n, dims), rho, isa);
        }
      }
    }
  }
}

TEST_CASE("uniform kernel: SIMD equals scalar on 10^4 random cases") {
  auto g = tk::test::rng(43);
  for (const Isa isa : tk::test::simd_isas_here()) {
    for (int c = 0; c < 10000; ++c) {
      const std::size_t n = tk::test::uniform_index(g, 1, 40);
      const std::size_t dims = tk::test::uniform_index(g, 1, 4);
      const std::size_t rho = tk::test::uniform_index(g, 2, 12);
      check_against_scalar(random_points(g, n, dims), rho, isa);
    }
  }
}

TEST_CASE(
    "uniform kernel: SIMD equals scalar for large N_p and for rho above the insertion limit") {
  auto g = tk::test::rng(44);
  for (const std::size_t n : {100u, 333u}) {
    for (const std::size_t rho : {6u, 32u, 33u, 57u, 99u}) {
      const Points pts = random_points(g, n, 3);
      for (const Isa isa : tk::test::simd_isas_here()) {
        check_against_scalar(pts, rho, isa);
      }
    }
  }
}

TEST_CASE("uniform kernel: scaling the coordinates by 2 scales Omega by exactly 2") {
  auto g = tk::test::rng(45);
  Points pts = random_points(g, 57, 3);
  const auto before = omega_of(pts, 6, Isa::best);
  for (auto& col : pts.cols) {
    for (auto& v : col) {
      v *= 2.0;
    }
  }
  const auto after = omega_of(pts, 6, Isa::best);
  for (std::size_t d = 0; d < 3; ++d) {
    CHECK(after[d] == 2.0 * before[d]);
  }
}

TEST_CASE("uniform kernel: duplicates and a single particle give the floor, never 0 or NaN") {
  for (const Isa isa : tk::test::simd_isas_here()) {
    // Every particle at one point.
    Points same;
    same.cols.assign(3, std::vector<double>(20, 0.7));
    for (const double side : omega_of(same, 6, isa)) {
      CHECK(side == tk::kUniformKernelSideFloor);
    }
    // Collapsed in one dimension only.
    Points flat;
    flat.cols = {std::vector<double>(30), std::vector<double>(30, -2.0)};
    for (std::size_t i = 0; i < 30; ++i) {
      flat.cols[0][i] = 0.1 * static_cast<double>(i);
    }
    const auto omega = omega_of(flat, 6, isa);
    CHECK(omega[0] > 0.01);
    CHECK(omega[1] == tk::kUniformKernelSideFloor);
    const auto terms = tk::density_terms(omega);
    CHECK(std::isfinite(terms.h_omega));
    CHECK(std::isfinite(terms.log_volume));
    // Each particle repeated more than rho times: every box is a point.
    Points stacked;
    stacked.cols.assign(2, std::vector<double>());
    for (int cluster = 0; cluster < 4; ++cluster) {
      for (int rep = 0; rep < 8; ++rep) {
        stacked.cols[0].push_back(cluster);
        stacked.cols[1].push_back(-cluster);
      }
    }
    for (const double side : omega_of(stacked, 6, isa)) {
      CHECK(side == tk::kUniformKernelSideFloor);
    }
    // One particle.
    Points one;
    one.cols = {{1.0}, {2.0}};
    for (const double side : omega_of(one, 6, isa)) {
      CHECK(side == tk::kUniformKernelSideFloor);
    }
  }
}

TEST_CASE("uniform kernel: rho >= N_p is clamped to N_p (the bounding box of the whole set)") {
  auto g = tk::test::rng(46);
  const Points pts = random_points(g, 9, 2);
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    const auto clamped = omega_of(pts, 9, isa);
    CHECK(omega_of(pts, 10, isa) == clamped);
    CHECK(omega_of(pts, 1000, isa) == clamped);
    for (std::size_t d = 0; d < 2; ++d) {
      const auto [lo, hi] = std::minmax_element(pts.cols[d].begin(), pts.cols[d].end());
      const double expected = (*hi - *lo) / (std::sqrt(9.0) - 1.0);
      CHECK(clamped[d] == doctest::Approx(expected).epsilon(1e-14));
    }
  }
  CHECK(tk::effective_rho(6, 100) == 6);
  CHECK(tk::effective_rho(600, 100) == 100);
}

TEST_CASE("uniform kernel: density terms and the upper bound (Eq. 5, 8)") {
  const std::vector<double> omega = {0.5, 2.0, 0.02};
  const auto terms = tk::density_terms(omega);
  CHECK(terms.h_omega == doctest::Approx(std::log((0.5 + 2.0 + 0.02) / 3.0)).epsilon(1e-15));
  CHECK(terms.log_volume == doctest::Approx(std::log(0.5 * 2.0 * 0.02)).epsilon(1e-15));

  // A 2-D grid with spacing (h, k): Omega along each axis from the 1-D property does not hold
  // in 2-D, but particle_entropy must combine the pieces as documented.
  auto g = tk::test::rng(47);
  const Points pts = random_points(g, 40, 2);
  std::vector<double> log_w(40);
  for (auto& v : log_w) {
    v = tk::test::uniform(g, -3.0, 0.0);
  }
  const auto ptrs = pts.pointers();
  std::vector<double> out(2);
  std::vector<double> scratch(tk::uniform_kernel_scratch_size(40, 2));
  const auto e = tk::particle_entropy(ptrs, 40, log_w, 6, out, scratch);
  CHECK(out == omega_of(pts, 6, Isa::best));
  const auto t = tk::density_terms(out);
  CHECK(e.h_w == doctest::Approx(tk::weight_entropy_scalar(log_w)).epsilon(1e-13));
  CHECK(e.h_omega == t.h_omega);
  CHECK(e.log_volume == t.log_volume);
  CHECK(e.h_upper == e.h_w + e.log_volume);

  CHECK_THROWS_AS(tk::density_terms(std::vector<double>{}), std::invalid_argument);
  CHECK_THROWS_AS(tk::density_terms(std::vector<double>{1.0, 0.0}), std::invalid_argument);
  CHECK_THROWS_AS(tk::particle_entropy(ptrs, 40, std::vector<double>(39), 6, out, scratch),
                  std::invalid_argument);
}

TEST_CASE("uniform kernel: invalid arguments throw std::invalid_argument") {
  Points pts;
  pts.cols = {{0.0, 1.0, 2.0}, {0.0, 1.0, 2.0}};
  const auto ptrs = pts.pointers();
  std::vector<double> omega(2);
  std::vector<double> scratch(tk::uniform_kernel_scratch_size(3, 2));
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    CHECK_THROWS_AS(tk::uniform_kernel(ptrs, 3, 1, omega, scratch, isa), std::invalid_argument);
    CHECK_THROWS_AS(tk::uniform_kernel(ptrs, 3, 0, omega, scratch, isa), std::invalid_argument);
    CHECK_THROWS_AS(tk::uniform_kernel(ptrs, 0, 6, omega, scratch, isa), std::invalid_argument);
    CHECK_THROWS_AS(tk::uniform_kernel({}, 3, 6, std::span<double>{}, scratch, isa),
                    std::invalid_argument);
    std::vector<double> wrong_omega(3);
    CHECK_THROWS_AS(tk::uniform_kernel(ptrs, 3, 6, wrong_omega, scratch, isa),
                    std::invalid_argument);
    std::vector<double> short_scratch(5);
    CHECK_THROWS_AS(tk::uniform_kernel(ptrs, 3, 6, omega, short_scratch, isa),
                    std::invalid_argument);
    const std::vector<const double*> null_column = {pts.cols[0].data(), nullptr};
    CHECK_THROWS_AS(tk::uniform_kernel(null_column, 3, 6, omega, scratch, isa),
                    std::invalid_argument);
  }
}
