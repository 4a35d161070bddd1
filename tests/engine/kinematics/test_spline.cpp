// The VP-STO spline: interpolation, clamped ends, C2 continuity, the Eq. 22 basis against an
// independent dense construction, exact extremes, and the time scaling to the Panda's limits.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/kinematics/spline.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace {

Eigen::MatrixXd random_matrix(tbe::Rng& rng, int rows, int cols, double lo, double hi) {
  Eigen::MatrixXd a(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) a(i, j) = rng.uniform(lo, hi);
  }
  return a;
}

// Independent construction: per joint, the 4N x 4N system for the power-basis coefficients of
// every segment, u_i(s) = a + b (s - s_i) + c (s - s_i)^2 + d (s - s_i)^3, with interpolation,
// C1 and C2 at interior knots and the two end slopes. Returns (4N x dof).
Eigen::MatrixXd dense_spline(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via,
                             const Eigen::VectorXd& v0, const Eigen::VectorXd& v1) {
  const int n = static_cast<int>(via.rows()), dof = static_cast<int>(q0.size());
  const double h = 1.0 / n;
  Eigen::MatrixXd out(4 * n, dof);
  for (int j = 0; j < dof; ++j) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4 * n, 4 * n);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(4 * n);
    int row = 0;
    auto p = [&](int k) { return k == 0 ? q0[j] : via(k - 1, j); };
    for (int i = 0; i < n; ++i) {
      a(row, 4 * i) = 1;  // u_i(s_i) = p_i
      b[row++] = p(i);
      for (int k = 0; k < 4; ++k) a(row, 4 * i + k) = std::pow(h, k);  // u_i(s_{i+1}) = p_{i+1}
      b[row++] = p(i + 1);
    }
    for (int i = 0; i + 1 < n; ++i) {
      // u_i'(s_{i+1}) - u_{i+1}'(s_{i+1}) = 0
      a(row, 4 * i + 1) = 1;
      a(row, 4 * i + 2) = 2 * h;
      a(row, 4 * i + 3) = 3 * h * h;
      a(row++, 4 * (i + 1) + 1) = -1;
      // u_i''(s_{i+1}) - u_{i+1}''(s_{i+1}) = 0
      a(row, 4 * i + 2) = 2;
      a(row, 4 * i + 3) = 6 * h;
      a(row++, 4 * (i + 1) + 2) = -2;
    }
    a(row, 1) = 1;
    b[row++] = v0[j];
    a(row, 4 * (n - 1) + 1) = 1;
    a(row, 4 * (n - 1) + 2) = 2 * h;
    a(row, 4 * (n - 1) + 3) = 3 * h * h;
    b[row++] = v1[j];
    REQUIRE(row == 4 * n);
    out.col(j) = a.fullPivLu().solve(b);
  }
  return out;
}

double dense_eval(const Eigen::MatrixXd& c, int n, double s, int order, int j) {
  const int i = std::min(static_cast<int>(std::floor(s * n)), n - 1);
  const double x = s - static_cast<double>(i) / n;
  const double a = c(4 * i, j), b = c(4 * i + 1, j), cc = c(4 * i + 2, j), d = c(4 * i + 3, j);
  if (order == 0) return a + x * (b + x * (cc + x * d));
  if (order == 1) return b + x * (2 * cc + 3 * d * x);
  return 2 * cc + 6 * d * x;
}

}  // namespace

TEST_CASE("spline: passes through every via-point and rests at both ends") {
  tbe::Rng rng(11);
  for (int n = 1; n <= 7; ++n) {
    const Eigen::VectorXd q0 = random_matrix(rng, 7, 1, -1, 1);
    const Eigen::MatrixXd via = random_matrix(rng, n, 7, -2, 2);
    const tbe::ViaPointSpline sp(q0, via);
    CHECK((sp.position(0.0) - q0).cwiseAbs().maxCoeff() < 1e-12);
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n;
      CHECK((sp.position(s) - via.row(k - 1).transpose()).cwiseAbs().maxCoeff() < 1e-12);
    }
    CHECK(sp.velocity(0.0).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(sp.velocity(1.0).cwiseAbs().maxCoeff() < 1e-12);
  }
}

TEST_CASE("spline: C2 at every interior knot (one-sided limits agree to 1e-9)") {
  tbe::Rng rng(12);
  for (int n = 2; n <= 8; ++n) {
    const tbe::ViaPointSpline sp(random_matrix(rng, 7, 1, -1, 1), random_matrix(rng, n, 7, -2, 2),
                                 random_matrix(rng, 7, 1, -3, 3), random_matrix(rng, 7, 1, -3, 3));
    for (int k = 1; k < n; ++k) {
      const double s = sp.basis().knot(k);
      for (int order = 0; order <= 2; ++order) {
        double left[7], right[7];
        sp.evaluate_segment(k - 1, s, order, left);
        sp.evaluate_segment(k, s, order, right);
        for (int j = 0; j < 7; ++j) {
          CHECK(std::abs(left[j] - right[j]) < 1e-9 * std::max(1.0, std::abs(left[j])));
        }
      }
    }
  }
}

TEST_CASE("spline: the Eq. 22 basis rows reproduce the spline and a dense independent solve") {
  tbe::Rng rng(13);
  for (int n = 1; n <= 6; ++n) {
    const Eigen::VectorXd q0 = random_matrix(rng, 7, 1, -1, 1);
    const Eigen::MatrixXd via = random_matrix(rng, n, 7, -2, 2);
    const Eigen::VectorXd v0 = random_matrix(rng, 7, 1, -3, 3),
                          v1 = random_matrix(rng, 7, 1, -3, 3);
    const tbe::ViaPointSpline sp(q0, via, v0, v1);
    const Eigen::MatrixXd dense = dense_spline(q0, via, v0, v1);
    const tbe::SplineBasis& basis = sp.basis();
    REQUIRE(basis.n_params() == n + 3);
    Eigen::RowVectorXd phi(basis.n_params());
    for (int k = 0; k <= 200; ++k) {
      const double s = k / 200.0;
      for (int order = 0; order <= 2; ++order) {
        basis.weights(s, order, phi.data());
        // u(s) = Phi_theta(s) theta + Phi_lambda(s) lambda, with the blocks split explicitly.
        const Eigen::RowVectorXd u_basis =
            phi.head(n) * via +
            phi.tail(3) * (Eigen::MatrixXd(3, 7) << q0.transpose(), v0.transpose(), v1.transpose())
                              .finished();
        double u[7];
        sp.evaluate(s, order, u);
        const double scale = std::pow(static_cast<double>(n), order) * 10;
        for (int j = 0; j < 7; ++j) {
          CHECK(std::abs(u_basis[j] - u[j]) < 1e-10 * scale);
          CHECK(std::abs(dense_eval(dense, n, s, order, j) - u[j]) < 1e-9 * scale);
        }
      }
    }
  }
}

TEST_CASE("spline: derivatives match central finite differences") {
  tbe::Rng rng(14);
  const tbe::ViaPointSpline sp(random_matrix(rng, 7, 1, -1, 1), random_matrix(rng, 4, 7, -2, 2));
  const double eps = 1e-6;
  for (int k = 1; k < 100; ++k) {
    const double s = k / 100.0 + 1e-3;  // away from the knots
    const Eigen::VectorXd fd_v = (sp.position(s + eps) - sp.position(s - eps)) / (2 * eps);
    const Eigen::VectorXd fd_a = (sp.velocity(s + eps) - sp.velocity(s - eps)) / (2 * eps);
    CHECK((fd_v - sp.velocity(s)).cwiseAbs().maxCoeff() < 1e-6);
    CHECK((fd_a - sp.acceleration(s)).cwiseAbs().maxCoeff() < 1e-5);
  }
}

TEST_CASE("spline: exact velocity and acceleration extremes bound a dense sampling") {
  tbe::Rng rng(15);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 1 + static_cast<int>(rng.below(6));
    const tbe::ViaPointSpline sp(random_matrix(rng, 7, 1, -1, 1), random_matrix(rng, n, 7, -2, 2));
    const Eigen::VectorXd mv = sp.max_abs_velocity(), ma = sp.max_abs_acceleration();
    Eigen::VectorXd sv = Eigen::VectorXd::Zero(7), sa = Eigen::VectorXd::Zero(7);
    // 60000 is a multiple of every N here, so the knots (where |u''| peaks) are sampled.
    for (int k = 0; k <= 60000; ++k) {
      sv = sv.cwiseMax(sp.velocity(k / 60000.0).cwiseAbs());
      sa = sa.cwiseMax(sp.acceleration(k / 60000.0).cwiseAbs());
    }
    for (int j = 0; j < 7; ++j) {
      CHECK(sv[j] <= mv[j] * (1 + 1e-12));
      CHECK(sv[j] >= mv[j] * (1 - 1e-5));
      CHECK(sa[j] <= ma[j] * (1 + 1e-12));
      CHECK(sa[j] >= ma[j] * (1 - 1e-9));
    }
  }
}

TEST_CASE("spline: time scaling is minimal and the sampled trajectory keeps the limits") {
  tbe::Rng rng(16);
  for (double scale : {0.5, 1.0, 0.2}) {
    for (int trial = 0; trial < 10; ++trial) {
      const int n = 1 + static_cast<int>(rng.below(4));
      const Eigen::VectorXd q0 = random_matrix(rng, 7, 1, -1, 1);
      const Eigen::MatrixXd via = random_matrix(rng, n, 7, -1.5, 1.5);
      const tbe::ViaPointSpline sp(q0, via);
      tbe::TrajectoryTiming timing;
      timing.velocity_scale = scale;
      timing.acceleration_scale = scale;
      const double t_min = tbe::minimum_duration(sp, timing);
      const tbe::JointTrajectory traj = tbe::sample_trajectory(sp, timing);
      REQUIRE(traj.steps() >= 1);
      CHECK(traj.dt == timing.dt);
      CHECK(traj.duration() >= t_min);
      CHECK(traj.duration() < t_min + timing.dt + 1e-12);
      // Ends exactly at the goal, at rest; the first sample is one period after q0.
      for (int j = 0; j < 7; ++j) {
        CHECK(traj.q_at(traj.steps() - 1)[j] == via(n - 1, j));
        CHECK(std::abs(traj.dq_at(traj.steps() - 1)[j]) < 1e-12);
      }
      const Eigen::VectorXd first = sp.position(1.0 / static_cast<double>(traj.steps()));
      for (int j = 0; j < 7; ++j)
        CHECK(traj.q_at(0)[j] == doctest::Approx(first[j]).epsilon(1e-14));
      // Velocity samples and finite-difference accelerations (a mean of the true acceleration
      // over one period) stay within the scaled limits.
      double v_ratio = 0, a_ratio = 0;
      for (std::size_t k = 0; k < traj.steps(); ++k) {
        for (int j = 0; j < 7; ++j) {
          const double v = std::abs(traj.dq_at(k)[j]) / (scale * timing.velocity_limit[j]);
          v_ratio = std::max(v_ratio, v);
          const double prev = k == 0 ? 0.0 : traj.dq_at(k - 1)[j];
          const double acc = std::abs(traj.dq_at(k)[j] - prev) / timing.dt;
          a_ratio = std::max(a_ratio, acc / (scale * timing.acceleration_limit[j]));
        }
      }
      CHECK(v_ratio <= 1 + 1e-9);
      CHECK(a_ratio <= 1 + 1e-6);
      // Minimal: one of the two limits is (almost) reached.
      CHECK(std::max(v_ratio, a_ratio) > 0.98);
    }
  }
}

TEST_CASE("spline: invalid input throws InputError") {
  CHECK_THROWS_AS(tbe::SplineBasis(0), tbe::InputError);
  const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(7);
  CHECK_THROWS_AS(tbe::ViaPointSpline(q0, Eigen::MatrixXd::Zero(2, 6)), tbe::InputError);
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(2, 7);
  bad(1, 3) = std::nan("");
  CHECK_THROWS_AS(tbe::ViaPointSpline(q0, bad), tbe::InputError);
  const tbe::ViaPointSpline sp(q0, Eigen::MatrixXd::Ones(2, 7));
  tbe::TrajectoryTiming timing;
  timing.velocity_scale = 0;
  CHECK_THROWS_AS(tbe::sample_trajectory(sp, timing), tbe::InputError);
  const tbe::ViaPointSpline small(Eigen::VectorXd::Zero(3), Eigen::MatrixXd::Ones(1, 3));
  CHECK_THROWS_AS(tbe::sample_trajectory(small, tbe::TrajectoryTiming{}), tbe::InputError);
  // A motionless spline still gives one sample.
  const tbe::ViaPointSpline still(q0, Eigen::MatrixXd::Zero(2, 7));
  CHECK(tbe::sample_trajectory(still, tbe::TrajectoryTiming{}).steps() == 1);
}

TEST_CASE("spline: timing limits read from the scene's numeric fields") {
  const auto scene = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_box.xml");
  const tbe::TrajectoryTiming t = tbe::timing_from_model(*scene.model);
  for (int j = 0; j < 7; ++j) {
    CHECK(t.velocity_limit[j] == tbe::kPandaVelocityLimit[j]);
    CHECK(t.acceleration_limit[j] == tbe::kPandaAccelerationLimit[j]);
  }
}
