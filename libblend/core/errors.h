#pragma once
// The library's exception tree. Every public entry point checks its
// preconditions and throws one of these with a specific, human-readable
// message; the blend program maps them to non-zero exit codes.
//
//   std::runtime_error
//   ├── blend::Error                 (any libblend failure)
//   │   ├── blend::InvalidInput      bad arguments or options, NaN data, ...
//   │   │   └── blend::InvalidOption an option, named by its path
//   │   │                             ("reconstruct.arap.tolerance")
//   │   ├── blend::TopologyError     non-manifold, not a disk, handles, ...
//   │   │   └── blend::CannotFit     the patch is larger than the disk the
//   │   │                             base offers where it is placed
//   │   └── blend::IoError           unreadable / unwritable / wrong format
//   └── blend::solvers::SolverError  factorization or solve failure
#include <stdexcept>
#include <string>

#include "solvers/linear/solver_error.h"

namespace blend {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

class InvalidInput : public Error {
 public:
  explicit InvalidInput(const std::string& what) : Error(what) {}
};

/// A bad option value, named by its path in the options' JSON form
/// (libblend/pipeline/json.h), so a front end can show its own spelling of
/// it (the blend program adds the command-line flag).
class InvalidOption : public InvalidInput {
 public:
  InvalidOption(const std::string& option, const std::string& reason)
      : InvalidInput("option " + option + ": " + reason), option_(option), reason_(reason) {}
  /// The option's path, e.g. "reconstruct.arap.tolerance".
  const std::string& option() const { return option_; }
  /// What is wrong with it, e.g. "must be finite and > 0, got -1".
  const std::string& reason() const { return reason_; }

 private:
  std::string option_, reason_;
};

class TopologyError : public Error {
 public:
  explicit TopologyError(const std::string& what) : Error(what) {}
};

/// The fit found no region of the base that is a topological disk and holds
/// the whole patch: the base is too small, thin or handled there for a patch
/// this size. largest_size() estimates the largest patch (bounding-box
/// diagonal, patch units) that would fit at that place; 0 when unknown.
class CannotFit : public TopologyError {
 public:
  CannotFit(const std::string& what, double largest_size)
      : TopologyError(what), largest_size_(largest_size) {}
  double largest_size() const { return largest_size_; }

 private:
  double largest_size_ = 0.0;
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& what) : Error(what) {}
};

using solvers::SolverError;

}  // namespace blend
