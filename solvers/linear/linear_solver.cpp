#include "solvers/linear/linear_solver.h"

#include <algorithm>
#include <mutex>
#include <utility>

#include "solvers/linear/cg_solver.h"
#include "solvers/linear/cholmod_solver.h"
#include "solvers/linear/ldlt_solver.h"
#include "solvers/multigrid/multigrid.h"

namespace blend::solvers {

namespace {

struct Registry {
  std::mutex mutex;
  std::vector<std::pair<std::string, LinearSolverFactory>> entries;
};

Registry& registry() {
  static Registry r;
  return r;
}

bool builtin(const std::string& name) {
  return name == "cholmod" || name == "ldlt" || name == "cg" || name == "cg-jacobi" ||
         name == "multigrid" || name == "mg-pcg";
}

}  // namespace

std::vector<std::string> linear_solver_names() { return {"cholmod", "ldlt", "cg"}; }

std::vector<std::string> available_linear_solver_names() {
  std::vector<std::string> names = linear_solver_names();
  names.push_back("cg-jacobi");
  names.push_back("multigrid");
  names.push_back("mg-pcg");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& e : r.entries) names.push_back(e.first);
  return names;
}

void register_linear_solver(const std::string& name, LinearSolverFactory factory) {
  if (name.empty()) throw SolverError("register_linear_solver: empty name");
  if (builtin(name)) {
    throw SolverError("register_linear_solver: '" + name + "' is a built-in backend");
  }
  if (!factory) throw SolverError("register_linear_solver: empty factory for '" + name + "'");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (auto& e : r.entries) {
    if (e.first == name) {
      e.second = std::move(factory);
      return;
    }
  }
  r.entries.emplace_back(name, std::move(factory));
}

bool unregister_linear_solver(const std::string& name) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = std::find_if(r.entries.begin(), r.entries.end(),
                         [&](const auto& e) { return e.first == name; });
  if (it == r.entries.end()) return false;
  r.entries.erase(it);
  return true;
}

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name,
                                                 const LinearSolverOptions& options) {
  if (name == "cholmod") return std::make_unique<CholmodSolver>(options);
  if (name == "ldlt") return std::make_unique<LdltSolver>(options);
  if (name == "cg") return std::make_unique<CgSolver>(options);
  if (name == "cg-jacobi") return std::make_unique<CgSolver>(options, CgPreconditioner::Jacobi);
  if (name == "multigrid") return std::make_unique<MultigridSolver>(options, MultigridOptions{});
  if (name == "mg-pcg") {
    return std::make_unique<MultigridSolver>(options, MultigridOptions{.pcg = true});
  }
  LinearSolverFactory factory;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    for (const auto& e : r.entries) {
      if (e.first == name) factory = e.second;
    }
  }
  if (factory) {
    std::unique_ptr<LinearSolver> s = factory(options);
    if (!s) throw SolverError("linear solver factory '" + name + "' returned no solver");
    return s;
  }
  std::string known;
  for (const std::string& n : available_linear_solver_names()) {
    known += (known.empty() ? "" : ", ") + n;
  }
  throw SolverError("unknown linear solver backend '" + name + "' (known: " + known + ")");
}

}  // namespace blend::solvers
