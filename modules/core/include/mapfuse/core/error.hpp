#pragma once
// Typed errors (DESIGN §5). Configuration and input problems throw at load time with a message
// that tells the user what to change; per-frame failures are values in stage results instead.
#include <stdexcept>
#include <string>

namespace mapfuse {

/// Base of every error mapfuse throws on purpose. The CLI prints what() and exits non-zero.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A pipeline, parameter or command-line value is wrong (unknown type or key, out of range, ...).
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// A file or device cannot be read or written, or its content is malformed.
class IoError : public Error {
 public:
  using Error::Error;
};

/// An input value is invalid (NaN pose, zero intrinsics, empty sequence, ...).
class InputError : public Error {
 public:
  using Error::Error;
};

/// A feature needs something this machine does not have (a device, a display, an optional library).
class UnavailableError : public Error {
 public:
  using Error::Error;
};

}  // namespace mapfuse
