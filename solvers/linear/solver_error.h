#pragma once
// Exceptions thrown by the solver layer. The layer depends only on Eigen
// (and CHOLMOD inside its backend), so its error type lives here;
// libblend/core/errors.h re-exports it into the library's error tree.
#include <stdexcept>
#include <string>

namespace blend::solvers {

/// A factorization or solve failed (matrix not SPD, singular, wrong size,
/// unknown backend name). Iterative non-convergence is *not* an exception:
/// it is reported in SolveReport.
class SolverError : public std::runtime_error {
 public:
  explicit SolverError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace blend::solvers
