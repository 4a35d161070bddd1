// `tbe_sim kernel entropy | expected-entropy | likelihood` as a script meets them: JSON on stdin,
// JSON on stdout equal to the library's answer, and exit status 2 with one line on stderr for
// every kind of bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"
#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/uniform_kernel.hpp"

namespace tk = tbe::kernels;
using nlohmann::json;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

// Runs `tbe_sim kernel <command>` on `input`; requires success and returns the parsed stdout.
json run_ok(const std::string& command, const json& input) {
  const auto r = run_process({TBE_SIM_EXE, "kernel", command}, input.dump());
  INFO("stderr: ", r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  CHECK(count_lines(r.out) == 1);
  return json::parse(r.out);
}

std::vector<double> logs(const std::vector<double>& w) {
  std::vector<double> out;
  for (const double v : w) {
    out.push_back(std::log(v));
  }
  return out;
}

}  // namespace

TEST_CASE("kernel likelihood: p_contact equals the library for both models") {
  const std::vector<double> d = {-0.003, 0.0, 0.0004, 0.001, 0.0025, 0.5};
  for (const std::string model : {"smooth", "binary"}) {
    const auto m = model == "smooth" ? tk::ContactModel::smooth : tk::ContactModel::binary;
    std::vector<double> expected(d.size());
    tk::contact_probability(m, tk::ContactModelParams{}, d, expected);
    CHECK(run_ok("likelihood", {{"distance", d}, {"model", model}})["p_contact"]
              .get<std::vector<double>>() == expected);

    const tk::ContactModelParams custom{0.8, 0.05, 250.0};
    tk::contact_probability(m, custom, d, expected);
    const json out = run_ok("likelihood", {{"distance", d},
                                           {"model", model},
                                           {"alpha_tp", 0.8},
                                           {"alpha_fp", 0.05},
                                           {"gamma", 250.0}});
    CHECK(out["p_contact"].get<std::vector<double>>() == expected);
  }
}

TEST_CASE("kernel entropy: every term equals the library, weights need not be normalised") {
  const std::vector<std::vector<double>> particles = {
      {0.0, 0.1},    {0.02, 0.12}, {0.05, 0.08}, {0.3, -0.2},   {0.31, -0.18},
      {0.28, -0.25}, {0.1, 0.0},   {0.12, 0.05}, {-0.04, 0.09}, {0.2, -0.1}};
  const std::vector<double> weights = {3.0, 1.0, 0.5, 2.0, 0.0, 1.0, 1.0, 4.0, 0.25, 1.0};
  const std::size_t n = particles.size();
  std::vector<std::vector<double>> cols(2, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i) {
    cols[0][i] = particles[i][0];
    cols[1][i] = particles[i][1];
  }
  const std::vector<const double*> ptrs = {cols[0].data(), cols[1].data()};
  for (const std::size_t rho : {2u, 4u, 6u, 50u}) {
    std::vector<double> omega(2);
    std::vector<double> scratch(tk::uniform_kernel_scratch_size(n, 2));
    const auto e = tk::particle_entropy(ptrs, n, logs(weights), rho, omega, scratch);
    const json out =
        run_ok("entropy", {{"particles", particles}, {"weights", weights}, {"rho", rho}});
    CHECK(out["kernel"].get<std::vector<double>>() == omega);
    CHECK(out["H_w"].get<double>() == e.h_w);
    CHECK(out["H_omega"].get<double>() == e.h_omega);
    CHECK(out["log_volume"].get<double>() == e.log_volume);
    CHECK(out["H_upper"].get<double>() == e.h_upper);
  }
  // Scaling every weight changes nothing; no weights means uniform; rho defaults to 6.
  std::vector<double> scaled = weights;
  for (auto& w : scaled) {
    w *= 1e6;
  }
  const json a = run_ok("entropy", {{"particles", particles}, {"weights", weights}});
  const json b = run_ok("entropy", {{"particles", particles}, {"weights", scaled}, {"rho", 6}});
  CHECK(a["H_w"].get<double>() == doctest::Approx(b["H_w"].get<double>()).epsilon(1e-14));
  CHECK(a["kernel"] == b["kernel"]);
  const json uniform = run_ok("entropy", {{"particles", particles}});
  CHECK(uniform["H_w"].get<double>() ==
        doctest::Approx(std::log(static_cast<double>(n))).epsilon(1e-14));
}

TEST_CASE("kernel entropy: a 1-D grid of spacing h has kernel [h]") {
  json rows = json::array();
  for (int i = 0; i < 20; ++i) {
    rows.push_back({0.05 * i});
  }
  const json out = run_ok("entropy", {{"particles", rows}, {"rho", 6}});
  REQUIRE(out["kernel"].size() == 1);
  CHECK(out["kernel"][0].get<double>() == doctest::Approx(0.05).epsilon(1e-12));
  CHECK(out["H_omega"].get<double>() == doctest::Approx(std::log(0.05)).epsilon(1e-12));
}

TEST_CASE("kernel expected-entropy: pairwise and grouped equal the library and each other") {
  const std::vector<double> w = {1.0, 2.0, 0.0, 0.5, 3.0, 1.0, 1.0};
  const std::vector<double> p = {0.5, 0.45, 0.3, 0.1, 0.1, 0.2, 0.5};
  const std::vector<int> hyp = {1, 1, 0, 0, 0, 0, 1};
  const std::vector<std::uint8_t> z(hyp.begin(), hyp.end());
  std::vector<double> scratch(tk::pairwise_scratch_size(w.size()));
  const auto lw = logs(w);
  const double pairwise = tk::expected_weight_entropy_pairwise(lw, p, z, scratch);
  const double grouped = tk::expected_weight_entropy_grouped(lw, p, z);
  const json out =
      run_ok("expected-entropy", {{"weights", w}, {"p_contact", p}, {"hyp_contact", hyp}});
  CHECK(out["pairwise"].get<double>() == pairwise);
  CHECK(out["grouped"].get<double>() == grouped);
  CHECK(out["pairwise"].get<double>() ==
        doctest::Approx(out["grouped"].get<double>()).epsilon(1e-12));
  // Booleans are accepted as flags.
  const json flags = json::array({true, true, false, false, false, false, true});
  const json again =
      run_ok("expected-entropy", {{"weights", w}, {"p_contact", p}, {"hyp_contact", flags}});
  CHECK(again == out);
}

TEST_CASE("kernel commands: bad input exits 2 with one line on stderr and nothing on stdout") {
  struct Case {
    std::string command;
    std::string input;
    std::string mentions;
  };
  const Case cases[] = {
      // malformed JSON, wrong top level
      {"likelihood", "{\"distance\": [0.1], \"model\": ", "JSON"},
      {"likelihood", "", "JSON"},
      {"entropy", "[[0.0], [1.0]]", "object"},
      {"expected-entropy",
       "{\"weights\": [1, 1],\n \"p_contact\": [0.5, NaN], \"hyp_contact\": [1, 0]}", "JSON"},
      {"likelihood", "{\"distance\": [1e999], \"model\": \"smooth\"}", "1e999"},
      // missing and unknown keys, wrong types
      {"likelihood", "{\"model\": \"smooth\"}", "distance"},
      {"likelihood", "{\"distance\": [0.1]}", "model"},
      {"likelihood", "{\"distance\": [0.1], \"model\": \"smooth\", \"gama\": 5}", "gama"},
      {"likelihood", "{\"distance\": [0.1], \"model\": \"linear\"}", "model"},
      {"likelihood", "{\"distance\": [0.1, \"x\"], \"model\": \"smooth\"}", "distance"},
      {"likelihood", "{\"distance\": 0.1, \"model\": \"smooth\"}", "distance"},
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"rho\": 2.5}", "rho"},
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"rho\": -1}", "rho"},
      // empty arrays
      {"likelihood", "{\"distance\": [], \"model\": \"smooth\"}", "empty"},
      {"entropy", "{\"particles\": []}", "particles"},
      {"entropy", "{\"particles\": [[], []]}", "empty"},
      {"expected-entropy", "{\"weights\": [], \"p_contact\": [], \"hyp_contact\": []}", "empty"},
      // mismatched lengths
      {"entropy", "{\"particles\": [[0.0, 1.0], [1.0]]}", "coordinates"},
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"weights\": [1.0]}", "weights"},
      {"expected-entropy", "{\"weights\": [1, 1], \"p_contact\": [0.5], \"hyp_contact\": [1, 0]}",
       "weights"},
      {"expected-entropy", "{\"weights\": [1, 1], \"p_contact\": [0.5, 0.1], \"hyp_contact\": [1]}",
       "hyp_contact"},
      // bad values
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"weights\": [1.0, -1.0]}", "negative"},
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"weights\": [0.0, 0.0]}", "zero"},
      {"entropy", "{\"particles\": [[0.0], [1.0]], \"rho\": 1}", "rho"},
      {"expected-entropy",
       "{\"weights\": [1, -2], \"p_contact\": [0.5, 0.1], \"hyp_contact\": [1, 0]}", "negative"},
      {"expected-entropy",
       "{\"weights\": [1, 1], \"p_contact\": [1.5, 0.1], \"hyp_contact\": [1, 0]}", "p_contact"},
      {"expected-entropy",
       "{\"weights\": [1, 1], \"p_contact\": [0.5, 0.1], \"hyp_contact\": [2, 0]}", "hyp_contact"},
      {"expected-entropy",
       "{\"weights\": [1, 1], \"p_contact\": [0.0, 0.0], \"hyp_contact\": [1, 0]}",
       "probability 0"},
      {"likelihood", "{\"distance\": [0.1], \"model\": \"smooth\", \"alpha_tp\": 1.5}", "alpha"},
      {"likelihood", "{\"distance\": [0.1], \"model\": \"binary\", \"gamma\": -1}", "gamma"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.command);
    CAPTURE(c.input);
    const auto r = run_process({TBE_SIM_EXE, "kernel", c.command}, c.input);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
    CHECK(r.out.empty());
  }
  // `kernel` alone is a usage error too.
  const auto r = run_process({TBE_SIM_EXE, "kernel"});
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
}

TEST_CASE("kernel commands: inputs past their caps are refused at once, one line naming the cap") {
  // 20,001 particles for the N x N kernels: refused before the kernel runs.
  std::string particles = "{\"particles\": [";
  std::string p_contact = "{\"p_contact\": [", weights = "\"weights\": [",
              hyp = "\"hyp_contact\": [";
  for (int i = 0; i <= 20000; ++i) {
    const std::string sep = i ? "," : "";
    particles += sep + "[" + std::to_string(i) + "]";
    p_contact += sep + "0.5";
    weights += sep + "1";
    hyp += sep + "0";
  }
  particles += "]}";
  const std::string expected = p_contact + "], " + weights + "], " + hyp + "]}";
  for (const auto& [cmd, input] : std::vector<std::pair<std::string, std::string>>{
           {"entropy", particles}, {"expected-entropy", expected}}) {
    const auto r = run_process({TBE_SIM_EXE, "kernel", cmd}, input, 10);
    INFO(cmd, ": ", r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("20000") != std::string::npos);
    CHECK(r.out.empty());
  }
  // More than 64 MiB on stdin.
  const auto big = run_process({TBE_SIM_EXE, "kernel", "likelihood"},
                               std::string((std::size_t{64} << 20) + 16, ' '), 30);
  CHECK(big.status == 2);
  CHECK(big.err.find("64 MiB") != std::string::npos);
}
