#include "kernel_commands.hpp"

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <iostream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/uniform_kernel.hpp"

namespace tbe::cli {
namespace {

using nlohmann::json;
namespace tk = tbe::kernels;

// The kernel commands' caps: stdin's size, and the particles of the N x N kernels (the uniform
// kernel's neighbour search and the pairwise expected entropy take seconds there).
constexpr std::size_t kMaxKernelInputBytes = std::size_t{64} << 20;
constexpr std::size_t kMaxPairwiseParticles = 20000;

// One command's view of its JSON input: every complaint names the command and the key, on one
// line.
class Input {
 public:
  Input(std::istream& in, std::string command, std::initializer_list<const char*> keys)
      : command_(std::move(command)) {
    // At most kMaxKernelInputBytes (and one chunk more to tell): a larger input is refused
    // without reading the rest.
    std::string text;
    char chunk[1 << 16];
    while (in.read(chunk, sizeof(chunk)) || in.gcount() > 0) {
      text.append(chunk, static_cast<std::size_t>(in.gcount()));
      if (text.size() > kMaxKernelInputBytes) {
        fail("stdin holds more than " + std::to_string(kMaxKernelInputBytes >> 20) +
             " MiB (the kernel commands' cap)");
      }
    }
    try {
      doc_ = json::parse(text);
    } catch (const json::exception& e) {
      fail(std::string("stdin is not valid JSON: ") + e.what());
    }
    if (!doc_.is_object()) {
      fail("stdin must be a JSON object");
    }
    for (const auto& item : doc_.items()) {
      bool known = false;
      for (const char* k : keys) {
        known = known || item.key() == k;
      }
      if (!known) {
        fail("unknown key \"" + item.key() + "\"");
      }
    }
  }

  [[noreturn]] void fail(const std::string& message) const {
    std::string line = "kernel " + command_ + ": " + message;
    for (char& c : line) {
      if (c == '\n' || c == '\r' || c == '\t') {
        c = ' ';
      }
    }
    throw UsageError(line);
  }

  bool has(const char* key) const { return doc_.contains(key); }

  const json& at(const char* key) const {
    if (!doc_.contains(key)) {
      fail(std::string("missing key \"") + key + "\"");
    }
    return doc_.at(key);
  }

  double number(const json& v, const std::string& what) const {
    if (!v.is_number()) {
      fail(what + " must be a number");
    }
    const double x = v.get<double>();
    if (!std::isfinite(x)) {
      fail(what + " must be finite");
    }
    return x;
  }

  double number(const char* key) const { return number(at(key), std::string("\"") + key + "\""); }

  // A non-empty array of finite numbers.
  std::vector<double> numbers(const json& v, const std::string& what) const {
    if (!v.is_array()) {
      fail(what + " must be an array of numbers");
    }
    if (v.empty()) {
      fail(what + " must not be empty");
    }
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      out.push_back(number(v[i], what + "[" + std::to_string(i) + "]"));
    }
    return out;
  }

  std::vector<double> numbers(const char* key) const {
    return numbers(at(key), std::string("\"") + key + "\"");
  }

  // Non-negative weights, not all zero, as log-weights (0 -> -inf).
  std::vector<double> log_weights(const char* key, std::size_t expected) const {
    const auto w = numbers(key);
    require_length(key, w.size(), expected);
    std::vector<double> log_w(w.size());
    bool any = false;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i] < 0.0) {
        fail(std::string("\"") + key + "\"[" + std::to_string(i) + "] is negative");
      }
      any = any || w[i] > 0.0;
      log_w[i] = std::log(w[i]);
    }
    if (!any) {
      fail(std::string("\"") + key + "\": every weight is zero");
    }
    return log_w;
  }

  void require_length(const char* key, std::size_t got, std::size_t expected) const {
    if (got != expected) {
      fail(std::string("\"") + key + "\" has " + std::to_string(got) + " entries, expected " +
           std::to_string(expected));
    }
  }

  const std::string& command() const { return command_; }

 private:
  std::string command_;
  json doc_;
};

// Runs a kernel, turning its argument errors into usage errors of the command.
template <class F>
auto run_kernel(const Input& input, F&& f) {
  try {
    return f();
  } catch (const std::invalid_argument& e) {
    input.fail(e.what());
  } catch (const std::domain_error& e) {
    input.fail(e.what());
  }
}

// Whether every number in `v` is finite (nlohmann writes a non-finite one as null).
bool all_finite(const json& v) {
  if (v.is_number_float()) return std::isfinite(v.get<double>());
  if (v.is_array() || v.is_object()) {
    for (const auto& e : v) {
      if (!all_finite(e)) return false;
    }
  }
  return true;
}

void write(const Input& input, std::ostream& out, const json& result) {
  if (!all_finite(result)) input.fail("the result is not finite (no number to print)");
  out << result.dump() << '\n';
}

}  // namespace

void run_kernel_entropy(std::istream& in, std::ostream& out) {
  const Input input(in, "entropy", {"particles", "weights", "rho"});

  // particles: (n x d) rows -> d columns of n (SoA).
  const json& rows = input.at("particles");
  if (!rows.is_array() || rows.empty()) {
    input.fail("\"particles\" must be a non-empty array of coordinate arrays");
  }
  const std::size_t n = rows.size();
  if (n > kMaxPairwiseParticles) {
    input.fail("more than " + std::to_string(kMaxPairwiseParticles) +
               " particles (the kernel is N x N; the command's cap)");
  }
  std::vector<std::vector<double>> columns;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = input.numbers(rows[i], "\"particles\"[" + std::to_string(i) + "]");
    if (i == 0) {
      columns.assign(c.size(), std::vector<double>(n));
    } else if (c.size() != columns.size()) {
      input.fail("\"particles\"[" + std::to_string(i) + "] has " + std::to_string(c.size()) +
                 " coordinates, \"particles\"[0] has " + std::to_string(columns.size()));
    }
    for (std::size_t d = 0; d < c.size(); ++d) {
      columns[d][i] = c[d];
    }
  }
  const std::size_t dims = columns.size();

  std::vector<double> log_w(n, 0.0);  // uniform unless given
  if (input.has("weights")) {
    log_w = input.log_weights("weights", n);
  }

  std::size_t rho = tk::kDefaultRho;
  if (input.has("rho")) {
    const json& r = input.at("rho");
    if (r.is_number_unsigned()) {
      rho = static_cast<std::size_t>(r.get<std::uint64_t>());
    } else if (r.is_number_integer()) {
      input.fail("\"rho\" must be >= 2");
    } else {
      input.fail("\"rho\" must be an integer");
    }
  }

  std::vector<const double*> coords;
  for (const auto& c : columns) {
    coords.push_back(c.data());
  }
  std::vector<double> omega(dims);
  std::vector<double> scratch(tk::uniform_kernel_scratch_size(n, dims));
  const tk::ParticleEntropy e = run_kernel(
      input, [&] { return tk::particle_entropy(coords, n, log_w, rho, omega, scratch); });
  write(input, out,
        json{{"kernel", omega},
             {"H_w", e.h_w},
             {"H_omega", e.h_omega},
             {"log_volume", e.log_volume},
             {"H_upper", e.h_upper}});
}

void run_kernel_expected_entropy(std::istream& in, std::ostream& out) {
  const Input input(in, "expected-entropy", {"weights", "p_contact", "hyp_contact"});
  const auto p = input.numbers("p_contact");
  const std::size_t n = p.size();
  if (n > kMaxPairwiseParticles) {
    input.fail("more than " + std::to_string(kMaxPairwiseParticles) +
               " particles (the pairwise form is N x N; the command's cap)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(p[i] >= 0.0 && p[i] <= 1.0)) {
      input.fail("\"p_contact\"[" + std::to_string(i) + "] is outside [0, 1]");
    }
  }
  const auto log_w0 = input.log_weights("weights", n);

  const json& flags = input.at("hyp_contact");
  if (!flags.is_array() || flags.empty()) {
    input.fail("\"hyp_contact\" must be a non-empty array of 0 or 1");
  }
  input.require_length("hyp_contact", flags.size(), n);
  std::vector<std::uint8_t> z(n);
  for (std::size_t i = 0; i < n; ++i) {
    const json& f = flags[i];
    if (f.is_boolean()) {
      z[i] = f.get<bool>() ? 1 : 0;
    } else if (f.is_number_integer() &&
               (f.get<std::int64_t>() == 0 || f.get<std::int64_t>() == 1)) {
      z[i] = static_cast<std::uint8_t>(f.get<std::int64_t>());
    } else {
      input.fail("\"hyp_contact\"[" + std::to_string(i) + "] must be 0 or 1");
    }
  }

  std::vector<double> scratch(tk::pairwise_scratch_size(n));
  const double pairwise = run_kernel(
      input, [&] { return tk::expected_weight_entropy_pairwise(log_w0, p, z, scratch); });
  const double grouped =
      run_kernel(input, [&] { return tk::expected_weight_entropy_grouped(log_w0, p, z); });
  write(input, out, json{{"pairwise", pairwise}, {"grouped", grouped}});
}

void run_kernel_likelihood(std::istream& in, std::ostream& out) {
  const Input input(in, "likelihood", {"distance", "model", "alpha_tp", "alpha_fp", "gamma"});
  const auto distance = input.numbers("distance");

  const json& m = input.at("model");
  if (!m.is_string() || (m.get<std::string>() != "smooth" && m.get<std::string>() != "binary")) {
    input.fail("\"model\" must be \"smooth\" or \"binary\"");
  }
  const auto model =
      m.get<std::string>() == "smooth" ? tk::ContactModel::smooth : tk::ContactModel::binary;

  tk::ContactModelParams params;
  if (input.has("alpha_tp")) params.alpha_tp = input.number("alpha_tp");
  if (input.has("alpha_fp")) params.alpha_fp = input.number("alpha_fp");
  if (input.has("gamma")) params.gamma = input.number("gamma");

  std::vector<double> p(distance.size());
  run_kernel(input, [&] { tk::contact_probability(model, params, distance, p); });
  write(input, out, json{{"p_contact", p}});
}

CLI::App* add_kernel_commands(CLI::App& app) {
  CLI::App* kernel = app.add_subcommand(
      "kernel", "Run one numeric kernel on a JSON object from stdin, print JSON (for scripting)");
  kernel->require_subcommand(1);
  kernel
      ->add_subcommand("entropy",
                       "Kernel Omega (Eq. 4), H_w, H_Omega (Eq. 8), log V and H_upper (Eq. 5) of "
                       "{\"particles\": [[c1, ..., cd], ...], \"weights\": [...], \"rho\": 6}")
      ->callback([] { run_kernel_entropy(std::cin, std::cout); });
  kernel
      ->add_subcommand("expected-entropy",
                       "Expected weight entropy (Eq. 9-10), pairwise and grouped, of "
                       "{\"weights\": [...], \"p_contact\": [...], \"hyp_contact\": [0 or 1, ...]}")
      ->callback([] { run_kernel_expected_entropy(std::cin, std::cout); });
  kernel
      ->add_subcommand("likelihood",
                       "P(z=1 | d) of {\"distance\": [...], \"model\": \"smooth\" or \"binary\", "
                       "optional \"alpha_tp\", \"alpha_fp\", \"gamma\"} (Eq. 21, m and 1/m; "
                       "by default the paper's 0.5, 0.1 and 1000, not the episode's rates)")
      ->callback([] { run_kernel_likelihood(std::cin, std::cout); });
  return kernel;
}

}  // namespace tbe::cli
