// Typed errors thrown by the engine. The engine never prints or exits; a host catches these.
#pragma once

#include <stdexcept>
#include <string>

namespace tbe {

// Base of every error the engine throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input from the caller: a config value, a size, a NaN.
class InputError : public Error {
 public:
  using Error::Error;
};

// A scene that cannot be used: unreadable file, MJCF that does not compile, a required name
// missing, a non-finite number, a warning from MuJoCo's compiler.
class SceneError : public Error {
 public:
  using Error::Error;
};

// mju_error raised inside MuJoCo during a call (carries MuJoCo's message). The mjData the call
// used is in an undefined state and must be reset before reuse.
class MujocoError : public Error {
 public:
  using Error::Error;
};

}  // namespace tbe
