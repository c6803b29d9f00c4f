#include "solvers/linear_solver.h"

#include "solvers/cg_solver.h"
#include "solvers/cholmod_solver.h"
#include "solvers/ldlt_solver.h"

namespace blend::solvers {

std::vector<std::string> linear_solver_names() { return {"cholmod", "ldlt", "cg"}; }

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name,
                                                 const LinearSolverOptions& options) {
  if (name == "cholmod") return std::make_unique<CholmodSolver>(options);
  if (name == "ldlt") return std::make_unique<LdltSolver>(options);
  if (name == "cg") return std::make_unique<CgSolver>(options);
  std::string known;
  for (const std::string& n : linear_solver_names()) known += (known.empty() ? "" : ", ") + n;
  throw SolverError("unknown linear solver backend '" + name + "' (known: " + known + ")");
}

}  // namespace blend::solvers
