#pragma once
// An example linear solver backend that lives outside the library and is
// registered by name, as a user's own backend would be: it delegates to
// another registered backend and counts the calls, e.g. to see how often a
// pipeline stage factors and solves.
#include <string>

namespace blend::examples {

struct SolverCalls {
  int created = 0, analyses = 0, factorizations = 0, solves = 0;
};

/// Registers `name` (e.g. "counting-cholmod") with
/// blend::solvers::register_linear_solver: a backend that runs `inner` (any
/// registered name) and counts its calls. Call it from code the program runs
/// (main(), a test): a registration in a static initializer of a static
/// library's object file is dropped by the linker when nothing else in that
/// file is referenced.
void register_counting_solver(const std::string& name, const std::string& inner);

/// The calls counted so far for `name` (zeros for a name never registered).
SolverCalls counting_solver_calls(const std::string& name);

/// Sets the counts of `name` back to zero.
void reset_counting_solver_calls(const std::string& name);

}  // namespace blend::examples
