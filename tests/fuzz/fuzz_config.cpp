// libFuzzer target: the YAML config loaders (tbe::load_simulated_config, which reads every key,
// and tbe::load_episode_config). Any input must
// give a config or a tbe::InputError; anything else (another exception, a crash, a sanitizer
// report) is a finding.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/sim/simulated_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = tbe::fuzz::write_input("config.yaml", data, size);
  try {
    (void)tbe::load_simulated_config(path);
  } catch (const tbe::InputError&) {
  }
  try {
    (void)tbe::load_episode_config(path);
  } catch (const tbe::InputError&) {
  }
  return 0;
}
