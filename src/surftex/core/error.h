// Typed errors. Input is checked once, at the library boundary; each message is one line that
// says what is wrong and, where it can, what to do. Internal invariants use assert().
#pragma once

#include <stdexcept>
#include <string>

namespace surftex {

/// Base of every error surftex throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file could not be opened, read or written (missing, unreadable, unwritable).
class IoError : public Error {
 public:
  using Error::Error;
};

/// A file was read but its content is not valid (wrong format, truncated, garbage).
class FormatError : public Error {
 public:
  using Error::Error;
};

/// A mesh whose topology the method cannot work with (non-manifold, empty, ...).
class TopologyError : public Error {
 public:
  using Error::Error;
};

/// A parameter or option value out of its range, or options that contradict each other.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

}  // namespace surftex
