// Calls into MuJoCo 2.2 with its error handling redirected for the calling thread only.
//
// MuJoCo's default mju_error writes MUJOCO_LOG.TXT, waits for Enter and exits; its default
// mju_warning prints and writes the same log. Inside `guarded` both go to thread-local handlers
// installed through the exported `_mjPRIVATE__set_tls_*_fn` hooks: an error leaves MuJoCo by
// longjmp and is rethrown here as tbe::MujocoError; a warning is recorded (see last_warning()).
// The previous thread-local handlers are restored on exit, so a host's own handlers survive. The
// process-wide mju_user_error / mju_user_warning / mjcb_* pointers are never touched.
#pragma once

#include <csetjmp>
#include <string>
#include <utility>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace detail {

struct GuardFrame {
  std::jmp_buf jump;
  GuardFrame* outer = nullptr;
  void (*prev_error)(const char*) = nullptr;
  void (*prev_warning)(const char*) = nullptr;
};

// Installs the thread-local handlers and links `frame` as the innermost guard of this thread.
void enter_guard(GuardFrame& frame) noexcept;
// Restores the handlers that were active before the matching enter_guard.
void leave_guard(GuardFrame& frame) noexcept;
// The message of the error that made the innermost guard's setjmp return non-zero.
std::string take_error_message();

}  // namespace detail

// The last MuJoCo warning text seen on this thread inside a guard ("" if none); cleared by the
// call.
std::string take_last_warning();

// Runs `fn` (which must only call MuJoCo's C API and hold no objects with destructors, since an
// error leaves it by longjmp) and converts a MuJoCo error into tbe::MujocoError.
template <class Fn>
void guarded(Fn&& fn) {
  detail::GuardFrame frame;
  detail::enter_guard(frame);
  if (setjmp(frame.jump) == 0) {
    std::forward<Fn>(fn)();
    detail::leave_guard(frame);
  } else {
    detail::leave_guard(frame);
    throw MujocoError("MuJoCo error: " + detail::take_error_message());
  }
}

}  // namespace tbe
