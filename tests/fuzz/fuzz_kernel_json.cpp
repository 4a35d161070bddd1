// libFuzzer target: the `tbe_sim kernel` JSON commands. The first byte picks the command
// (entropy, expected-entropy, likelihood), the rest is its stdin. Any input must give a JSON
// answer or a tbe::cli::UsageError (exit 2 in tbe_sim); anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "errors.hpp"
#include "kernel_commands.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  std::ostringstream out;
  try {
    switch (data[0] % 3) {
      case 0:
        tbe::cli::run_kernel_entropy(in, out);
        break;
      case 1:
        tbe::cli::run_kernel_expected_entropy(in, out);
        break;
      default:
        tbe::cli::run_kernel_likelihood(in, out);
        break;
    }
  } catch (const tbe::cli::UsageError&) {
  }
  return 0;
}
