#pragma once
// The library's exception tree. Every public entry point checks its
// preconditions and throws one of these with a specific, human-readable
// message; the blend program maps them to non-zero exit codes.
//
//   std::runtime_error
//   ├── blend::Error                 (any libblend failure)
//   │   ├── blend::InvalidInput      bad arguments or options, NaN data, ...
//   │   ├── blend::TopologyError     non-manifold, not a disk, handles, ...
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

class TopologyError : public Error {
 public:
  explicit TopologyError(const std::string& what) : Error(what) {}
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& what) : Error(what) {}
};

using solvers::SolverError;

}  // namespace blend
