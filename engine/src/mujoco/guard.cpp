#include "tbe/engine/mujoco/guard.hpp"

#include <cstring>

// Exported by libmujoco 2.2 (engine_util_errmem.c) but not declared in its public headers.
extern "C" {
void _mjPRIVATE__set_tls_error_fn(void (*h)(const char*));
void (*_mjPRIVATE__get_tls_error_fn(void))(const char*);
void _mjPRIVATE__set_tls_warning_fn(void (*h)(const char*));
void (*_mjPRIVATE__get_tls_warning_fn(void))(const char*);
}

namespace tbe {
namespace {

thread_local detail::GuardFrame* tls_innermost = nullptr;
thread_local char tls_error[1024];
thread_local char tls_warning[1024];

void copy_message(char (&dst)[1024], const char* msg) {
  std::strncpy(dst, msg ? msg : "(no message)", sizeof(dst) - 1);
  dst[sizeof(dst) - 1] = '\0';
  // MuJoCo messages sometimes end in a newline; a one-line error reads better without it.
  for (char* p = dst; *p; ++p) {
    if (*p == '\n') *p = ' ';
  }
}

extern "C" void on_mujoco_error(const char* msg) {
  copy_message(tls_error, msg);
  std::longjmp(tls_innermost->jump, 1);
}

extern "C" void on_mujoco_warning(const char* msg) {
  copy_message(tls_warning, msg);
}

}  // namespace

namespace detail {

void enter_guard(GuardFrame& frame) noexcept {
  frame.outer = tls_innermost;
  frame.prev_error = _mjPRIVATE__get_tls_error_fn();
  frame.prev_warning = _mjPRIVATE__get_tls_warning_fn();
  tls_innermost = &frame;
  _mjPRIVATE__set_tls_error_fn(&on_mujoco_error);
  _mjPRIVATE__set_tls_warning_fn(&on_mujoco_warning);
}

void leave_guard(GuardFrame& frame) noexcept {
  tls_innermost = frame.outer;
  _mjPRIVATE__set_tls_error_fn(frame.prev_error);
  _mjPRIVATE__set_tls_warning_fn(frame.prev_warning);
}

std::string take_error_message() {
  std::string msg = tls_error;
  tls_error[0] = '\0';
  return msg;
}

}  // namespace detail

std::string take_last_warning() {
  std::string msg = tls_warning;
  tls_warning[0] = '\0';
  return msg;
}

}  // namespace tbe
