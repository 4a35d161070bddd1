// `tbe_sim kernel ...`: the numeric kernels on JSON, for scripting and cross-checking.
//
//   tbe_sim kernel entropy           {"particles": [[c1, ..., cd], ...], "weights": [...], "rho":
//   6}
//                                 -> {"kernel": [Omega_1, ..., Omega_d], "H_w": ., "H_omega": .,
//                                     "log_volume": ., "H_upper": .}
//   tbe_sim kernel expected-entropy  {"weights": [...], "p_contact": [...], "hyp_contact": [0|1,
//   ...]}
//                                 -> {"pairwise": ., "grouped": .}
//   tbe_sim kernel likelihood        {"distance": [...], "model": "smooth"|"binary",
//                                     optional "alpha_tp", "alpha_fp", "gamma"}
//                                 -> {"p_contact": [...]}
//
// JSON object on stdin, one JSON object and a newline on stdout. Weights are non-negative and need
// not be normalised ("weights" is optional for entropy: uniform; "rho" defaults to 6, values
// >= N_p are clamped). Coordinates are taken as given (no yaw scaling here). Any bad input -
// malformed JSON, an unknown or missing key, a wrong type, mismatched lengths, an empty array, a
// non-finite number (JSON itself has no NaN), a negative weight, all weights zero, a probability
// outside [0, 1], a hypothesis flag other than 0/1 - throws UsageError with a one-line message.
// So do an input over 64 MiB, more than 20,000 particles for the two N x N kernels (entropy,
// expected-entropy), and a result that is not finite (never printed as null).
#pragma once

#include <iosfwd>

#include <CLI/CLI.hpp>

namespace tbe::cli {

/// Registers the `kernel` subcommand and its three subcommands on `app`. The chosen command runs
/// as a CLI11 callback inside app.parse(), reading std::cin and writing std::cout; bad input
/// throws UsageError out of app.parse(). Returns the `kernel` subcommand: after parsing, main
/// should stop when `kernel->parsed()` (the command has already run).
CLI::App* add_kernel_commands(CLI::App& app);

/// The commands themselves, on any streams (what the callbacks run on stdin and stdout).
void run_kernel_entropy(std::istream& in, std::ostream& out);
void run_kernel_expected_entropy(std::istream& in, std::ostream& out);
void run_kernel_likelihood(std::istream& in, std::ostream& out);

}  // namespace tbe::cli
