#include "tbe/engine/mujoco/data.hpp"

#include <string>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {

DataPtr make_data(const mjModel& m, const char* what) {
  mjData* d = nullptr;
  guarded([&] { d = mj_makeData(&m); });
  if (!d) throw MujocoError(std::string(what) + ": mj_makeData failed");
  return DataPtr(d);
}

}  // namespace tbe
