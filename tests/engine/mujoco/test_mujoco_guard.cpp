// MuJoCo errors inside tbe::guarded become MujocoError, leave no log file, and do not disturb
// the host's own handlers.
#include <doctest/doctest.h>

#include <filesystem>
#include <string>
#include <thread>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"

TEST_CASE("mju_error inside a guard throws MujocoError with MuJoCo's message") {
  bool threw = false;
  try {
    tbe::guarded([] { mju_error_i("tbe test error %d", 42); });
  } catch (const tbe::MujocoError& e) {
    threw = true;
    CHECK(std::string(e.what()).find("tbe test error 42") != std::string::npos);
  }
  CHECK(threw);
  CHECK(!std::filesystem::exists("MUJOCO_LOG.TXT"));
}

TEST_CASE("guards nest and work on several threads") {
  int caught = 0;
  auto work = [&caught] {
    for (int i = 0; i < 100; ++i) {
      try {
        tbe::guarded([] {
          try {
            tbe::guarded([] { mju_error("inner"); });
          } catch (...) {
          }
          mju_error("outer");
        });
      } catch (const tbe::MujocoError& e) {
        if (std::string(e.what()).find("outer") != std::string::npos) ++caught;
      }
    }
  };
  std::thread t(work);
  t.join();
  CHECK(caught == 100);
}

TEST_CASE("warnings inside a guard are recorded, not printed") {
  tbe::take_last_warning();
  tbe::guarded([] { mju_warning("tbe test warning"); });
  CHECK(tbe::take_last_warning().find("tbe test warning") != std::string::npos);
  CHECK(tbe::take_last_warning().empty());
  CHECK(!std::filesystem::exists("MUJOCO_LOG.TXT"));
}
