#include "solvers/linear/linear_solver.h"

#include <utility>

#include "solvers/common/registry.h"
#include "solvers/linear/cg_solver.h"
#include "solvers/linear/cholmod_solver.h"
#include "solvers/linear/ldlt_solver.h"
#include "solvers/multigrid/multigrid.h"

namespace blend::solvers {

namespace {

using SolverRegistry = Registry<LinearSolver, LinearSolverInfo, const LinearSolverOptions&>;

void add_builtin(SolverRegistry& r, const std::string& name, LinearSolverFactory f,
                 LinearSolverInfo info) {
  r.add(name, std::move(f), std::move(info), /*builtin=*/true);
}

// The built-in backends, added exactly as a user's are, on first use.
void register_builtins(SolverRegistry& r) {
  add_builtin(r, "cholmod",
              [](const LinearSolverOptions& o) { return std::make_unique<CholmodSolver>(o); },
              {"SuiteSparse CHOLMOD supernodal Cholesky", true});
  add_builtin(r, "ldlt",
              [](const LinearSolverOptions& o) { return std::make_unique<LdltSolver>(o); },
              {"Eigen SimplicialLDLT", true});
  add_builtin(r, "cg", [](const LinearSolverOptions& o) { return std::make_unique<CgSolver>(o); },
              {"conjugate gradients, incomplete-Cholesky preconditioner", false});
  add_builtin(r, "cg-jacobi",
              [](const LinearSolverOptions& o) {
                return std::make_unique<CgSolver>(o, CgPreconditioner::Jacobi);
              },
              {"conjugate gradients, Jacobi preconditioner", false});
  add_builtin(r, "multigrid",
              [](const LinearSolverOptions& o) {
                return std::make_unique<MultigridSolver>(o, MultigridOptions{});
              },
              {"smoothed-aggregation multigrid cycles", false});
  add_builtin(r, "mg-pcg",
              [](const LinearSolverOptions& o) {
                return std::make_unique<MultigridSolver>(o, MultigridOptions{.pcg = true});
              },
              {"conjugate gradients preconditioned by a multigrid cycle", false});
}

SolverRegistry& registry() {
  static SolverRegistry* r = [] {
    auto* reg = new SolverRegistry;  // never destroyed: usable from other statics' destructors
    register_builtins(*reg);
    return reg;
  }();
  return *r;
}

[[noreturn]] void unknown(const std::string& name) {
  throw SolverError("unknown linear solver backend '" + name + "' (known: " +
                    registry().joined_names() + ")");
}

}  // namespace

std::vector<std::string> linear_solver_names() { return registry().names(); }

bool has_linear_solver(const std::string& name) { return registry().contains(name); }

LinearSolverInfo linear_solver_info(const std::string& name) {
  auto info = registry().info(name);
  if (!info) unknown(name);
  return *info;
}

bool register_linear_solver(const std::string& name, LinearSolverFactory factory,
                            LinearSolverInfo info) {
  if (name.empty()) throw SolverError("register_linear_solver: empty name");
  if (!factory) throw SolverError("register_linear_solver: empty factory for '" + name + "'");
  SolverRegistry& r = registry();
  if (r.is_builtin(name))
    throw SolverError("register_linear_solver: '" + name + "' is a built-in backend");
  return r.add(name, std::move(factory), std::move(info));
}

bool unregister_linear_solver(const std::string& name) {
  SolverRegistry& r = registry();
  if (r.is_builtin(name))
    throw SolverError("unregister_linear_solver: '" + name + "' is a built-in backend");
  return r.remove(name);
}

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name,
                                                 const LinearSolverOptions& options) {
  SolverRegistry& r = registry();
  if (!r.contains(name)) unknown(name);
  std::unique_ptr<LinearSolver> s = r.make(name, options);
  if (!s) throw SolverError("linear solver factory '" + name + "' returned no solver");
  return s;
}

}  // namespace blend::solvers
