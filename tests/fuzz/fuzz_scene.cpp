// libFuzzer target: scene loading and validation (tbe::PandaScene::load: MJCF parse, the
// NaN/inf and warning checks, the required names). Any input must give a scene or a
// tbe::SceneError / tbe::InputError; anything else is a finding.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = tbe::fuzz::write_input("scene.xml", data, size);
  try {
    (void)tbe::PandaScene::load(path);
  } catch (const tbe::SceneError&) {
  } catch (const tbe::InputError&) {
  }
  return 0;
}
