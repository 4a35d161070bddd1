// The one owner of an mjData: every mjData the engine makes is a DataPtr from make_data.
#pragma once

#include <memory>

#include <mujoco/mujoco.h>

namespace tbe {

struct DataDeleter {
  void operator()(mjData* d) const noexcept { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// mj_makeData inside the error guard. The data must not outlive `m`. Throws MujocoError if
// MuJoCo raises an error or returns no data (`what` starts the message).
DataPtr make_data(const mjModel& m, const char* what = "mj_makeData");

}  // namespace tbe
