// The SoA belief, the prior and the counter-based RNG.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/core/rng.hpp"

TEST_CASE("rng streams are pure functions of (seed, indices)") {
  tbe::Rng a = tbe::Rng(7).split(3).split(tbe::RngPurpose::prior);
  tbe::Rng b = tbe::Rng(7).split(3).split(tbe::RngPurpose::prior);
  for (int i = 0; i < 100; ++i) CHECK(a.next_u64() == b.next_u64());
  CHECK(tbe::Rng(7).split(3).key() != tbe::Rng(7).split(4).key());
  CHECK(tbe::Rng(7).split(1).split(2).key() != tbe::Rng(7).split(2).split(1).key());
  CHECK(tbe::Rng(7).key() != tbe::Rng(8).key());
}

TEST_CASE("rng draws have the right moments") {
  tbe::Rng r(11);
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  std::set<std::uint64_t> below;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
    const double v = r.uniform();
    REQUIRE(v >= 0.0);
    REQUIRE(v < 1.0);
    u += v;
    const auto k = r.below(5);
    REQUIRE(k < 5);
    below.insert(k);
  }
  CHECK(std::abs(s / n) < 0.01);
  CHECK(std::abs(s2 / n - 1.0) < 0.02);
  CHECK(std::abs(u / n - 0.5) < 0.005);
  CHECK(below.size() == 5);
}

TEST_CASE("yaw round trip") {
  for (double yaw : {-3.0, -1.0, 0.0, 0.5, 2.0, 3.1}) {
    CHECK(tbe::yaw_of(tbe::with_yaw(yaw)) == doctest::Approx(yaw).epsilon(1e-12));
  }
}

TEST_CASE("the prior is a two-mode mixture with the paper's spreads and uniform weights") {
  tbe::PriorConfig cfg;
  cfg.modes[0].pos = {0.5, -0.15, 0.02};
  cfg.modes[1].pos = {0.5, 0.15, 0.02};
  const std::size_t n = 20000;
  const tbe::Belief b = tbe::sample_prior(cfg, n, tbe::Rng(3));
  REQUIRE(b.size() == n);
  double n0 = 0, sx = 0, sx2 = 0, sy2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool first = b.y[i] < 0;
    n0 += first;
    const double dx = b.x[i] - 0.5;
    sx += dx;
    sx2 += dx * dx;
    const double yaw = b.yaw(i);
    sy2 += yaw * yaw;
    CHECK(b.z[i] == 0.02);
    CHECK(b.log_w[i] == doctest::Approx(-std::log(double(n))));
  }
  CHECK(n0 / n == doctest::Approx(0.5).epsilon(0.05));
  CHECK(std::sqrt(sx2 / n) == doctest::Approx(0.05).epsilon(0.03));
  CHECK(std::sqrt(sy2 / n) == doctest::Approx(0.4).epsilon(0.03));
  // Same seed, same set; particle i does not depend on n.
  const tbe::Belief c = tbe::sample_prior(cfg, 10, tbe::Rng(3));
  for (std::size_t i = 0; i < 10; ++i) CHECK(c.x[i] == b.x[i]);
  CHECK_THROWS_AS(tbe::sample_prior(cfg, 0, tbe::Rng(3)), tbe::InputError);
}

TEST_CASE("a weighted mixture prior: mode shares, means and spreads over many draws") {
  // Three modes, weights 1 : 2 : 1, far enough apart that each draw's mode is plain.
  tbe::PriorConfig cfg;
  cfg.modes.assign(3, tbe::Pose{});
  const double ys[3] = {-0.6, 0.0, 0.6}, yaws[3] = {0.3, -0.2, 1.0};
  for (int k = 0; k < 3; ++k) {
    cfg.modes[k].pos = {0.4 + 0.1 * k, ys[k], 0.03};
    cfg.modes[k].quat = tbe::with_yaw(yaws[k]);
  }
  cfg.weights = {1, 2, 1};
  cfg.sigma_pos = 0.04;
  cfg.sigma_yaw = 0.2;
  const std::size_t n = 40000;
  const tbe::Belief b = tbe::sample_prior(cfg, n, tbe::Rng(11));
  double count[3] = {}, mx[3] = {}, my[3] = {}, myaw[3] = {}, vx[3] = {}, vyaw[3] = {};
  for (std::size_t i = 0; i < n; ++i) {
    const int k = b.y[i] < -0.3 ? 0 : b.y[i] < 0.3 ? 1 : 2;
    count[k] += 1;
    const double dx = b.x[i] - (0.4 + 0.1 * k), dyaw = b.yaw(i) - yaws[k];
    mx[k] += dx;
    my[k] += b.y[i] - ys[k];
    myaw[k] += dyaw;
    vx[k] += dx * dx;
    vyaw[k] += dyaw * dyaw;
  }
  const double share[3] = {0.25, 0.5, 0.25};
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k);
    // Binomial share within 4 standard errors; means within 4 standard errors of 0.
    CHECK(std::abs(count[k] / n - share[k]) < 4 * std::sqrt(share[k] * (1 - share[k]) / n));
    CHECK(std::abs(mx[k] / count[k]) < 4 * 0.04 / std::sqrt(count[k]));
    CHECK(std::abs(my[k] / count[k]) < 4 * 0.04 / std::sqrt(count[k]));
    CHECK(std::abs(myaw[k] / count[k]) < 4 * 0.2 / std::sqrt(count[k]));
    CHECK(std::sqrt(vx[k] / count[k]) == doctest::Approx(0.04).epsilon(0.03));
    CHECK(std::sqrt(vyaw[k] / count[k]) == doctest::Approx(0.2).epsilon(0.03));
  }
  // The log-density is the weighted mixture's: at mode 1's centre, against a sum by hand.
  const tbe::Pose at{{0.5, 0.0, 0.03}, tbe::with_yaw(-0.2)};
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    const double dx = (0.5 - (0.4 + 0.1 * k)) / 0.04, dy = (0.0 - ys[k]) / 0.04;
    const double dyaw = (-0.2 - yaws[k]) / 0.2;
    sum += cfg.weights[k] / 4.0 * std::exp(-0.5 * (dx * dx + dy * dy + dyaw * dyaw));
  }
  CHECK(tbe::prior_log_density(cfg, at) == doctest::Approx(std::log(sum)).epsilon(1e-12));
  // A zero weight draws nothing from its mode.
  cfg.weights = {1, 0, 1};
  const tbe::Belief z = tbe::sample_prior(cfg, 2000, tbe::Rng(12));
  for (std::size_t i = 0; i < z.size(); ++i) CHECK(std::abs(z.y[i]) > 0.3);
  // Bad weights are refused.
  for (const std::vector<double>& w :
       std::vector<std::vector<double>>{{1, 1}, {0, 0, 0}, {1, -1, 1}, {1, NAN, 1}}) {
    cfg.weights = w;
    CHECK_THROWS_AS(tbe::sample_prior(cfg, 5, tbe::Rng(1)), tbe::InputError);
  }
  cfg.modes.clear();
  cfg.weights.clear();
  CHECK_THROWS_AS(tbe::sample_prior(cfg, 5, tbe::Rng(1)), tbe::InputError);
}

TEST_CASE("normalise never leaves an all-zero or non-finite weight vector") {
  tbe::Belief b(4);
  const double inf = std::numeric_limits<double>::infinity();
  b.log_w = {-inf, std::nan(""), -inf, -inf};
  CHECK(b.normalise());
  for (double w : b.weights()) CHECK(w == doctest::Approx(0.25));
  b.log_w = {-1000, -1001, -inf, -1000};
  CHECK(!b.normalise());
  double s = 0;
  for (double w : b.weights()) s += w;
  CHECK(s == doctest::Approx(1.0));
  CHECK(b.effective_sample_size() >= 1.0);
  CHECK(b.effective_sample_size() <= 4.0);
}

TEST_CASE("entropy coordinates unwrap yaw around the circular mean") {
  tbe::Belief b(2);
  b.set_pose(0, {{0, 0, 0}, tbe::with_yaw(std::numbers::pi - 0.05)});
  b.set_pose(1, {{0, 0, 0}, tbe::with_yaw(-std::numbers::pi + 0.05)});
  double xs[2], ys[2], yaws[2];
  tbe::entropy_coordinates(b, 1.0, xs, ys, yaws);
  CHECK(std::abs(yaws[0] - yaws[1]) == doctest::Approx(0.1).epsilon(1e-9));
}

namespace {

// The message of the InputError that f throws ("" if it throws none).
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const tbe::InputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

TEST_CASE("input checks: a pose, a belief and half sizes, each refused by name") {
  const tbe::Pose ok{{0.5, 0.0, 0.03}, tbe::with_yaw(0.3)};
  CHECK_NOTHROW(tbe::validate(ok, "f: pose"));
  for (const double bad : {kNaN, kInf, -kInf}) {
    tbe::Pose p = ok;
    p.pos[2] = bad;
    CHECK(contains(input_error([&] { tbe::validate(p, "f: pose"); }), "f: pose: position z is"));
    p = ok;
    p.quat[1] = bad;
    CHECK(contains(input_error([&] { tbe::validate(p, "f: pose"); }), "f: pose: quaternion ("));
    CHECK(contains(input_error([&] {
                     tbe::validate_half_size({0.05, bad, 0.03}, "f: h");
                   }),
                   "f: h: half size 1 is"));
  }
  tbe::Pose zero = ok;
  zero.quat = {0, 0, 0, 0};
  CHECK(contains(input_error([&] { tbe::validate(zero, "f"); }), "f: quaternion has norm 0"));
  tbe::Pose huge = ok;
  huge.quat = {1e300, 0, 0, 0};  // its sum of squares overflows: the norm is still 1e300
  CHECK(contains(input_error([&] { tbe::validate(huge, "f"); }), "norm 1e+300"));
  CHECK(contains(input_error([&] {
                   tbe::validate_half_size({0.05, 0.02, -0.01}, "h");
                 }),
                 "h: half size 2 is -0.01 (must be finite and > 0, m)"));

  tbe::Belief b(4);
  for (std::size_t i = 0; i < 4; ++i) b.set_pose(i, ok);
  b.log_w[0] = -kInf;  // weight 0
  CHECK_NOTHROW(tbe::validate(b, "g: belief"));
  CHECK_NOTHROW(tbe::validate(tbe::Belief{}, "g: belief"));
  tbe::Belief c = b;
  c.y[2] = kNaN;
  CHECK(input_error([&] { tbe::validate(c, "g: belief"); }) ==
        "g: belief: particle 2: position y is nan (must be finite)");
  c = b;
  c.qw[3] = 0.5;
  CHECK(contains(input_error([&] { tbe::validate(c, "g: belief"); }),
                 "g: belief: particle 3: quaternion has norm"));
  for (const double bad : {kNaN, kInf}) {
    c = b;
    c.log_w[1] = bad;
    CHECK(contains(input_error([&] { tbe::validate(c, "g: belief"); }),
                   "g: belief: particle 1: log-weight is"));
  }
}

TEST_CASE("normalised_quat: any finite non-zero scale, bit-identical to q / |q| in range") {
  const std::array<double, 4> q{0.3, -0.1, 0.2, 0.9};
  const double n = std::sqrt(0.3 * 0.3 + 0.1 * 0.1 + 0.2 * 0.2 + 0.9 * 0.9);
  const auto u = tbe::normalised_quat(q, "q");
  for (int k = 0; k < 4; ++k) CHECK(u[k] == q[k] / n);
  for (const double scale : {1e300, 1e-300, 1e-160, 1e160, 1e308}) {
    const std::array<double, 4> s{q[0] * scale, q[1] * scale, q[2] * scale, q[3] * scale};
    const auto v = tbe::normalised_quat(s, "q");
    INFO("scale ", scale);
    for (int k = 0; k < 4; ++k) CHECK(v[k] == doctest::Approx(u[k]).epsilon(1e-12));
  }
  CHECK(tbe::normalised_quat({1e300, 0, 0, 0}, "q") == std::array<double, 4>{1, 0, 0, 0});
  CHECK(input_error([&] {
          tbe::normalised_quat({0, 0, 0, 0}, "Pose");
        }) == "Pose: the quaternion is zero (not a rotation)");
  CHECK(input_error([&] {
          tbe::normalised_quat({kNaN, 0, 0, 1}, "Pose");
        }) == "Pose: the quaternion must be finite");
  CHECK_THROWS_AS(tbe::normalised_quat({kInf, 0, 0, 1}, "Pose"), tbe::InputError);
}

TEST_CASE("the prior refuses a NaN or non-unit mode and prior_log_density a NaN pose") {
  tbe::PriorConfig cfg;
  cfg.modes[0].pos = {0.5, -0.1, 0.03};
  cfg.modes[1].pos = {0.5, 0.1, 0.03};
  CHECK_NOTHROW(tbe::validate(cfg));
  tbe::PriorConfig bad = cfg;
  bad.modes[1].pos[0] = kNaN;
  CHECK(contains(input_error([&] { tbe::sample_prior(bad, 10, tbe::Rng(1)); }),
                 "prior.modes[1]: position x is nan"));
  CHECK(
      contains(input_error([&] { tbe::prior_log_density(bad, cfg.modes[0]); }), "prior.modes[1]"));
  bad = cfg;
  bad.modes[0].quat = {kNaN, 0, 0, 0};
  CHECK(contains(input_error([&] { tbe::sample_prior(bad, 10, tbe::Rng(1)); }),
                 "prior.modes[0]: quaternion"));
  bad = cfg;
  bad.modes.clear();
  CHECK_THROWS_AS(tbe::validate(bad), tbe::InputError);
  tbe::Pose p = cfg.modes[0];
  p.pos[1] = kNaN;
  CHECK(contains(input_error([&] { tbe::prior_log_density(cfg, p); }),
                 "prior_log_density: pose: position y is nan"));
  CHECK(std::isfinite(tbe::prior_log_density(cfg, cfg.modes[0])));
}

TEST_CASE("validate(JointState): NaN finger positions and huge velocities are refused") {
  tbe::JointState s;
  s.finger_q = {0.04, 0.04};
  CHECK_NOTHROW(tbe::validate(s, "plan: robot_state"));
  tbe::JointState t = s;
  t.finger_q[1] = kNaN;
  CHECK(input_error([&] { tbe::validate(t, "plan: robot_state"); }) ==
        "plan: robot_state: finger_q[1] is nan (must be finite and in [-0.01, 0.05] m)");
  t = s;
  t.dq[3] = 1e6;
  CHECK(contains(input_error([&] { tbe::validate(t, "r"); }), "r: dq[3] is 1e+06"));
  t = s;
  t.q[0] = kInf;
  CHECK(contains(input_error([&] { tbe::validate(t, "r"); }), "r: q[0] is inf"));
  t = s;
  t.finger_dq[0] = -5.0;
  CHECK(contains(input_error([&] { tbe::validate(t, "r"); }), "r: finger_dq[0] is -5"));
  t = s;
  t.dq[6] = 2.6;  // the Panda's own speed limit is fine
  t.q[5] = 3.75;
  CHECK_NOTHROW(tbe::validate(t, "r"));
}

TEST_CASE("pose_fingerprint: the poses' bits, not the weights") {
  tbe::PriorConfig cfg;
  cfg.modes[0].pos = {0.5, -0.1, 0.03};
  cfg.modes[1].pos = {0.5, 0.1, 0.03};
  const tbe::Belief a = tbe::sample_prior(cfg, 50, tbe::Rng(1));
  tbe::Belief b = a;
  CHECK(tbe::pose_fingerprint(a) == tbe::pose_fingerprint(b));
  b.log_w[3] = -kInf;
  CHECK(tbe::pose_fingerprint(a) == tbe::pose_fingerprint(b));
  for (tbe::AlignedVector* col : {&b.x, &b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz}) {
    tbe::Belief c = a;
    const std::size_t k = static_cast<std::size_t>(col - &b.x);
    tbe::AlignedVector* cols[] = {&c.x, &c.y, &c.z, &c.qw, &c.qx, &c.qy, &c.qz};
    (*cols[k])[7] = std::nextafter((*cols[k])[7], 1.0);  // one ulp
    CHECK(tbe::pose_fingerprint(a) != tbe::pose_fingerprint(c));
  }
  CHECK(tbe::pose_fingerprint(a) != tbe::pose_fingerprint(tbe::sample_prior(cfg, 50, tbe::Rng(2))));
  CHECK(tbe::pose_fingerprint(tbe::Belief(3)) != tbe::pose_fingerprint(tbe::Belief(4)));
}
