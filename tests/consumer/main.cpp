// Links against the installed libblend and checks, end to end: the
// cotangent Laplacian of a generated mesh annihilates constants; a backend
// this program registers is listed and solves a system with it; the
// transfer's options round-trip through their JSON form.
#include <libblend/core/laplacian.h>
#include <libblend/core/mesh.h>
#include <libblend/pipeline/json.h>
#include <libblend/pipeline/transfer.h>
#include <solvers/linear/linear_solver.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

int main() {
  blend::MatX3 V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  blend::MatX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const blend::Mesh mesh = blend::make_mesh(V, F);
  const blend::SparseMatrix L = blend::cotan_laplacian(mesh);
  const double row_sum = (L * Eigen::VectorXd::Ones(4)).cwiseAbs().maxCoeff();
  blend::SparseMatrix A(4, 4);
  A.setIdentity();
  A = A - 0.1 * L;
  // A backend of this program's own, registered by name.
  blend::solvers::register_linear_solver(
      "consumer-ldlt",
      [](const blend::solvers::LinearSolverOptions& o) {
        return blend::solvers::make_linear_solver("ldlt", o);
      },
      {"ldlt, registered by the consumer", true});
  const auto names = blend::solvers::linear_solver_names();
  const bool listed = std::find(names.begin(), names.end(), "consumer-ldlt") != names.end();
  auto solver = blend::solvers::make_linear_solver("consumer-ldlt");
  solver->compute(A);
  const Eigen::MatrixXd x = solver->solve(Eigen::MatrixXd::Ones(4, 1));
  const double err = (x - Eigen::MatrixXd::Ones(4, 1)).cwiseAbs().maxCoeff();
  // Options through JSON, and the backend accepted by validate().
  blend::TransferOptions o;
  o.solver = "consumer-ldlt";
  o.reconstruct.arap.tolerance = 1e-8;
  const nlohmann::json j = o;
  const auto back = j.get<blend::TransferOptions>();
  blend::validate(back);
  const bool round_trip = back.solver == "consumer-ldlt" && back.reconstruct.arap.tolerance == 1e-8;
  std::printf("row sum %.3g, solve error %.3g, listed %d, round trip %d\n", row_sum, err, listed,
              round_trip);
  return row_sum < 1e-12 && err < 1e-12 && listed && round_trip ? 0 : 1;
}
