// `tbe_sim experiment entropy-validation --out DIR`: the paper's Fig. 4. Writes
// DIR/entropy_validation.csv (one row per particle set), DIR/summary.json (Spearman correlations
// per family and every parameter) and DIR/entropy_validation.png (when Debian's matplotlib is
// there), and prints a short table.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "experiment_commands.hpp"
#include "flags.hpp"
#include "output_files.hpp"
#include "tbe/experiments/entropy_validation.hpp"

namespace tbe::cli {
namespace {

using nlohmann::json;

struct EntropyValidationOptions {
  std::string out;
  long long particles = 100;
  long long seeds = 10;
  unsigned long long seed = 1;
  long long rho = 6;
  long long betas = static_cast<long long>(default_entropy_betas().size());
  double beta_min = default_entropy_betas().front();
  double beta_max = default_entropy_betas().back();
  bool no_plot = false;
};

// Checks the flags and turns them into the engine's config; every complaint is one line.
EntropyValidationConfig to_config(const EntropyValidationOptions& o) {
  if (o.particles < 2 || o.particles > 100000) {
    throw UsageError("--particles must be in [2, 100000]");
  }
  if (o.seeds < 1 || o.seeds > 100000) throw UsageError("--seeds must be in [1, 100000]");
  if (o.rho < 2 || o.rho > o.particles) throw UsageError("--rho must be in [2, --particles]");
  if (o.betas < 2 || o.betas > 10000) throw UsageError("--betas must be in [2, 10000]");
  if (!(o.beta_min >= kEntropyBetaMin && o.beta_max <= kEntropyBetaMax &&
        o.beta_min < o.beta_max)) {
    throw UsageError(fmt::format("--beta-min and --beta-max must satisfy {:g} <= min < max <= {:g}",
                                 kEntropyBetaMin, kEntropyBetaMax));
  }
  EntropyValidationConfig c;
  c.particles = static_cast<std::size_t>(o.particles);
  c.seeds = static_cast<std::size_t>(o.seeds);
  c.seed = o.seed;
  c.rho = static_cast<std::size_t>(o.rho);
  c.betas = log_spaced(o.beta_min, o.beta_max, static_cast<std::size_t>(o.betas));
  return c;
}

std::string rows_csv(const EntropyValidationResult& r) {
  std::string csv = "family,beta,seed,ground_truth,h_upper,h_w_plus_h_omega\n";
  for (const auto& row : r.rows) {
    csv += fmt::format("{},{:.17g},{},{:.17g},{:.17g},{:.17g}\n", to_string(row.family), row.beta,
                       row.seed, row.ground_truth, row.h_upper, row.h_w_plus_h_omega);
  }
  return csv;
}

json summary_json(const EntropyValidationConfig& c, const EntropyValidationResult& r) {
  const auto& p = c.params;
  json out;
  for (const auto& s : r.summaries) {
    // nlohmann writes a NaN (an undefined correlation) as null.
    out[std::string(to_string(s.family))] = {
        {"spearman", s.spearman},
        {"spearman_of_means", s.spearman_of_means},
        {"spearman_h_w_plus_h_omega", s.spearman_h_w_plus_h_omega},
        {"upper_bound_share", s.upper_bound_share},
        {"bound_failure_share_by_beta", s.bound_failure_share_by_beta},
        {"rows", s.rows},
        {"ground_truth", std::string(ground_truth_method(s.family))}};
  }
  out["definitions"] = {
      {"spearman", "Spearman(ground_truth, h_upper) over every (beta, seed) row, ties averaged"},
      {"spearman_of_means",
       "Spearman(ground_truth, mean of h_upper over the seeds) over the betas"},
      {"spearman_h_w_plus_h_omega", "Spearman(ground_truth, h_w_plus_h_omega) over every row"},
      {"upper_bound_share", "share of (beta, seed) rows with h_upper >= ground_truth"},
      {"bound_failure_share_by_beta",
       "per beta (parameters.betas order), the share of its seeds with h_upper < ground_truth"},
      {"h_upper", "H_w + log V(Omega), Eq. 5, nats"},
      {"h_w_plus_h_omega", "H_w + log(mean_d Omega_d), Eq. 8, nats"}};
  out["parameters"] = {{"particles", c.particles},
                       {"seeds", c.seeds},
                       {"seed", c.seed},
                       {"rho", c.rho},
                       {"betas", c.betas},
                       {"weights", "uniform"},
                       {"gaussian_cov_xx_xy_yy", p.gaussian_cov},
                       {"gamma_shape", p.gamma_shape},
                       {"gamma_rate", "beta"},
                       {"mixture_mean", p.mixture_mean},
                       {"mixture_sigma", p.mixture_sigma},
                       {"mixture_weight", p.mixture_weight},
                       {"mixture_scaled", "component 0 (left): y-variance times beta"}};
  return out;
}

void run_entropy_validation_command(const EntropyValidationOptions& o) {
  const EntropyValidationConfig config = to_config(o);
  const std::filesystem::path dir = o.out;
  ensure_output_dir(dir);
  check_output_files(dir, {"entropy_validation.csv", "summary.json", "entropy_validation.png"});

  const auto t0 = std::chrono::steady_clock::now();
  const EntropyValidationResult result = run_entropy_validation(config);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const auto csv_path = dir / "entropy_validation.csv";
  const auto json_path = dir / "summary.json";
  const auto png_path = dir / "entropy_validation.png";
  write_file_atomically(csv_path, rows_csv(result));
  write_file_atomically(json_path, summary_json(config, result).dump(2) + "\n");
  const bool plotted = !o.no_plot && run_plot_script("plot_entropy_validation.py", dir);

  fmt::print(
      "entropy validation: {} betas in [{:g}, {:g}] x {} seeds, {} particles, rho {}, "
      "seed {} ({:.2f} s)\n",
      config.betas.size(), config.betas.front(), config.betas.back(), config.seeds,
      config.particles, config.rho, config.seed, seconds);
  fmt::print("{:<18} {:>6} {:>9} {:>18} {:>22} {:>12}\n", "family", "rows", "spearman",
             "spearman_of_means", "spearman(H_w+H_Omega)", "H_upper>=H");
  for (const auto& s : result.summaries) {
    fmt::print("{:<18} {:>6} {:>9.4f} {:>18.4f} {:>22.4f} {:>12.3f}\n", to_string(s.family), s.rows,
               s.spearman, s.spearman_of_means, s.spearman_h_w_plus_h_omega, s.upper_bound_share);
  }
  fmt::print("wrote {}\nwrote {}\n", csv_path.string(), json_path.string());
  if (plotted) {
    fmt::print("wrote {}\n", png_path.string());
  } else if (o.no_plot) {
    fmt::print("plot not drawn (--no-plot)\n");
  } else {
    fmt::print(
        "plot not drawn: /usr/bin/python3 with matplotlib is missing or "
        "tools/plot_entropy_validation.py failed\n");
  }
}

}  // namespace

void add_entropy_validation_command(CLI::App& experiment) {
  auto o = std::make_shared<EntropyValidationOptions>();
  CLI::App* cmd = experiment.add_subcommand(
      "entropy-validation",
      "Fig. 4: particle entropy (Eq. 5) against the true entropy of Gaussian, Gamma and "
      "Gaussian-mixture samples over beta");
  cmd->add_option("--out", o->out, "output directory (created if needed)")->required();
  cmd->add_option("--particles", o->particles, "particles per set")->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "particle sets per (family, beta)")->capture_default_str();
  cmd->add_option("--seed", o->seed, "root random seed")
      ->check(seed_check())
      ->capture_default_str();
  cmd->add_option("--rho", o->rho, "nearest neighbours of the kernel Omega (Eq. 4)")
      ->capture_default_str();
  cmd->add_option("--betas", o->betas, "number of log-spaced beta values")->capture_default_str();
  cmd->add_option("--beta-min", o->beta_min, "smallest beta")->capture_default_str();
  cmd->add_option("--beta-max", o->beta_max, "largest beta")->capture_default_str();
  cmd->add_flag("--no-plot", o->no_plot, "skip the PNG");
  cmd->callback([o] { run_entropy_validation_command(*o); });
}

}  // namespace tbe::cli
