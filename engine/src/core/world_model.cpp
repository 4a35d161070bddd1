#include "tbe/engine/core/world_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "tbe/engine/core/errors.hpp"

namespace tbe {

std::size_t TimeGrid::steps(double seconds, double dt) {
  return static_cast<std::size_t>(std::lround(seconds / dt));
}

std::size_t TimeGrid::whole_steps(double seconds, double dt) {
  return std::max<std::size_t>(1, steps(seconds, dt));
}

std::size_t TimeGrid::measurement_steps(double dt) const {
  return whole_steps(measurement_period, dt);
}

std::size_t TimeGrid::eval_steps(double dt) const {
  return whole_steps(eval_period, dt);
}

std::size_t TimeGrid::settle_steps(double dt) const {
  return steps(settle_time, dt);
}

double modelled_stop_force(const WorldModel& w) {
  return std::isinf(w.stop_force) ? 0.0 : w.stop_force;
}

void validate(const WorldModel& w) {
  try {
    kernels::validate(w.contact.params);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  const auto positive = [](double v, const char* name) {
    if (!std::isfinite(v) || !(v > 0)) throw InputError(std::string(name) + " must be positive");
  };
  if (std::isnan(w.stop_force) || !(w.stop_force > 0)) {
    throw InputError("early_stop_force must be positive (+inf: none)");
  }
  if (!std::isfinite(w.near_contact_margin) || w.near_contact_margin < 0) {
    throw InputError("near_contact_margin must be finite and >= 0");
  }
  const TimeGrid& t = w.time;
  positive(t.control_period, "control_period");
  positive(t.planning_dt, "planning_dt");
  positive(t.measurement_period, "measurement_period");
  positive(t.eval_period, "eval_period");
  if (!std::isfinite(t.settle_time) || t.settle_time < 0) {
    throw InputError("settle_time must be finite and >= 0");
  }
  const double ratio = t.measurement_period / t.planning_dt;
  if (std::abs(ratio - std::round(ratio)) > 1e-6 || std::round(ratio) < 1) {
    throw InputError("measurement_period must be a whole number of planning_dt steps");
  }
}

}  // namespace tbe
