#include "examples/counting_solver.h"

#include <map>
#include <memory>
#include <mutex>

#include "solvers/linear/linear_solver.h"

namespace blend::examples {

namespace {

std::mutex& calls_mutex() {
  static std::mutex m;
  return m;
}

std::map<std::string, SolverCalls>& calls() {
  static std::map<std::string, SolverCalls> c;
  return c;
}

template <typename Fn>
void count(const std::string& name, Fn&& fn) {
  std::lock_guard<std::mutex> lock(calls_mutex());
  fn(calls()[name]);
}

// Delegates every call to the inner backend and copies its bookkeeping.
class CountingSolver : public solvers::LinearSolver {
 public:
  CountingSolver(std::string name, std::unique_ptr<solvers::LinearSolver> inner)
      : name_(std::move(name)), inner_(std::move(inner)) {}

  std::string name() const override { return name_; }

  void analyze(const solvers::SpMat& A) override {
    count(name_, [](SolverCalls& c) { ++c.analyses; });
    inner_->analyze(A);
    sync();
  }
  void factor(const solvers::SpMat& A) override {
    count(name_, [](SolverCalls& c) { ++c.factorizations; });
    inner_->factor(A);
    sync();
  }
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) override {
    count(name_, [](SolverCalls& c) { ++c.solves; });
    Eigen::MatrixXd X = inner_->solve(B);
    sync();
    return X;
  }

 private:
  void sync() {
    report_ = inner_->last_report();
    n_ = inner_->size();
    analyses_ = inner_->analysis_count();
  }
  std::string name_;
  std::unique_ptr<solvers::LinearSolver> inner_;
};

}  // namespace

void register_counting_solver(const std::string& name, const std::string& inner) {
  const solvers::LinearSolverInfo inner_info = solvers::linear_solver_info(inner);
  solvers::register_linear_solver(
      name,
      [name, inner](const solvers::LinearSolverOptions& o) {
        count(name, [](SolverCalls& c) { ++c.created; });
        return std::make_unique<CountingSolver>(name, solvers::make_linear_solver(inner, o));
      },
      {"'" + inner + "', counting its calls (example plug-in, examples/counting_solver.cpp)",
       inner_info.direct});
}

SolverCalls counting_solver_calls(const std::string& name) {
  std::lock_guard<std::mutex> lock(calls_mutex());
  const auto it = calls().find(name);
  return it == calls().end() ? SolverCalls{} : it->second;
}

void reset_counting_solver_calls(const std::string& name) {
  std::lock_guard<std::mutex> lock(calls_mutex());
  calls()[name] = SolverCalls{};
}

}  // namespace blend::examples
