// Links against the installed libblend and checks one property end to end:
// the cotangent Laplacian of a generated mesh annihilates constants, and a
// solver backend from the installed solver layer solves a system with it.
#include <libblend/core/laplacian.h>
#include <libblend/core/mesh.h>
#include <solvers/linear/linear_solver.h>

#include <cstdio>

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
  auto solver = blend::solvers::make_linear_solver("cholmod");
  solver->compute(A);
  const Eigen::MatrixXd x = solver->solve(Eigen::MatrixXd::Ones(4, 1));
  const double err = (x - Eigen::MatrixXd::Ones(4, 1)).cwiseAbs().maxCoeff();
  std::printf("row sum %.3g, solve error %.3g\n", row_sum, err);
  return row_sum < 1e-12 && err < 1e-12 ? 0 : 1;
}
