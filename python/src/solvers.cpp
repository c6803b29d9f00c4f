// The linear solver backends by name, on scipy.sparse matrices.
#include <pybind11/stl.h>

#include <cmath>

#include "libblend/pipeline/json.h"
#include "python/src/bindings.h"
#include "solvers/linear/linear_solver.h"

namespace blend::python {

namespace {

/// A square scipy.sparse matrix as Eigen's compressed-column matrix, read
/// through its CSC buffers (data, indices, indptr).
solvers::SpMat read_sparse(py::handle A) {
  const py::module_ sp = py::module_::import("scipy.sparse");
  if (!sp.attr("issparse")(A).cast<bool>())
    throw InvalidInput("A: expected a scipy.sparse matrix (e.g. csc_matrix), got " +
                       std::string(py::str(py::type::of(A).attr("__name__"))));
  py::object csc = A.attr("tocsc")();
  if (!csc.attr("has_canonical_format").cast<bool>()) {
    csc = csc.attr("copy")();
    csc.attr("sum_duplicates")();
  }
  const auto shape = csc.attr("shape").cast<std::pair<long long, long long>>();
  if (shape.first != shape.second || shape.first == 0)
    throw InvalidInput("A: expected a non-empty square matrix, got shape (" +
                       std::to_string(shape.first) + ", " + std::to_string(shape.second) + ")");
  const py::array data = csc.attr("data");
  if (!data.dtype().is(py::dtype::of<double>()))
    throw InvalidInput("A: expected float64 entries, got " + std::string(py::str(data.dtype())));
  const py::array_t<double, py::array::c_style> values(data);
  const py::array_t<long long, py::array::c_style | py::array::forcecast> inner(
      csc.attr("indices")),
      outer(csc.attr("indptr"));
  const long long n = shape.first;
  const long long nnz = values.size();
  solvers::SpMat M(n, n);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(std::size_t(nnz));
  for (long long c = 0; c < n; ++c)
    for (long long k = outer.data()[c]; k < outer.data()[c + 1]; ++k) {
      const double v = values.data()[k];
      if (!std::isfinite(v))
        throw InvalidInput("A: entry (" + std::to_string(inner.data()[k]) + ", " +
                           std::to_string(c) + ") is not finite");
      t.emplace_back(int(inner.data()[k]), int(c), v);
    }
  M.setFromTriplets(t.begin(), t.end());
  // The backends read one triangle of a symmetric matrix: a non-symmetric
  // one would give a wrong answer without an error.
  const solvers::SpMat At = M.transpose();
  const double asym = (M - At).norm(), scale = M.norm();
  if (!(asym <= 1e-12 * scale))
    throw InvalidInput("A: the solvers need a symmetric positive definite matrix; A is not "
                       "symmetric (||A - A^T|| / ||A|| = " + std::to_string(asym / scale) + ")");
  return M;
}

Eigen::MatrixXd read_rhs(py::handle b, Eigen::Index n, bool& vector) {
  const py::array a = py::module_::import("numpy").attr("asarray")(b);
  if (!a.dtype().is(py::dtype::of<double>()) || a.ndim() < 1 || a.ndim() > 2 || a.shape(0) != n)
    throw InvalidInput("b: expected float64 of shape (" + std::to_string(n) + ",) or (" +
                       std::to_string(n) + ", k)");
  vector = a.ndim() == 1;
  const Eigen::Index k = vector ? 1 : a.shape(1);
  const py::array_t<double, py::array::c_style> c(a);
  Eigen::MatrixXd B(n, k);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < k; ++j) {
      const double x = c.data()[i * k + j];
      if (!std::isfinite(x)) throw InvalidInput("b: entry " + std::to_string(i) + " is not finite");
      B(i, j) = x;
    }
  return B;
}

py::array to_numpy(const Eigen::MatrixXd& X, bool vector) {
  if (vector) {
    py::array_t<double> a(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i) a.mutable_data()[i] = X(i, 0);
    return a;
  }
  py::array_t<double> a({X.rows(), X.cols()});
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    for (Eigen::Index j = 0; j < X.cols(); ++j) a.mutable_data()[i * X.cols() + j] = X(i, j);
  return a;
}

struct PySolver {
  std::unique_ptr<solvers::LinearSolver> solver;
};

}  // namespace

void bind_solvers(py::module_& m) {
  bind_options<solvers::LinearSolverOptions>(m, "LinearSolverOptions",
                                             "Options of a linear solver backend.");
  py::class_<PySolver>(m, "LinearSolver",
                       "A symmetric positive definite solver by name (list_solvers()): "
                       "LinearSolver(name, **LinearSolverOptions); compute(A) analyses and "
                       "factors a scipy.sparse matrix once; solve(b) for any right-hand sides.")
      .def(py::init([](const std::string& name, py::object options, py::kwargs kw) {
             const auto o = options_from<solvers::LinearSolverOptions>(options, kw);
             return PySolver{solvers::make_linear_solver(name, o)};
           }),
           py::arg("name") = "cholmod", py::arg("options") = py::none())
      .def_property_readonly("name", [](const PySolver& s) { return s.solver->name(); })
      .def_property_readonly("size", [](const PySolver& s) { return s.solver->size(); })
      .def(
          "compute",
          [](PySolver& s, py::object A) {
            const solvers::SpMat M = read_sparse(A);
            nogil([&] {
              s.solver->compute(M);
              return 0;
            });
          },
          py::arg("A"), "Analyses and factors A (scipy.sparse, square, SPD).")
      .def(
          "solve",
          [](PySolver& s, py::object b) {
            if (s.solver->size() == 0) throw InvalidInput("solve: call compute(A) first");
            bool vector = false;
            const Eigen::MatrixXd B = read_rhs(b, s.solver->size(), vector);
            const Eigen::MatrixXd X = nogil([&] { return s.solver->solve(B); });
            return to_numpy(X, vector);
          },
          py::arg("b"), "Solves A x = b for b of shape (n,) or (n, k).")
      .def_property_readonly("report",
                             [](const PySolver& s) { return to_python(json(s.solver->last_report())); },
                             "converged, iterations, relative_residual, refinement_steps of the "
                             "last solve");
  m.def(
      "solve",
      [](py::object A, py::object b, const std::string& solver, py::object options,
         py::kwargs kw) {
        const auto o = options_from<solvers::LinearSolverOptions>(options, kw);
        const solvers::SpMat M = read_sparse(A);
        bool vector = false;
        const Eigen::MatrixXd B = read_rhs(b, M.rows(), vector);
        auto s = solvers::make_linear_solver(solver, o);
        const Eigen::MatrixXd X = nogil([&] {
          s->compute(M);
          return s->solve(B);
        });
        return to_numpy(X, vector);
      },
      py::arg("A"), py::arg("b"), py::arg("solver") = "cholmod", py::arg("options") = py::none(),
      "solve(A, b, solver='cholmod', options=None, **LinearSolverOptions) -> x\n\nSolves the "
      "SPD system A x = b (A scipy.sparse, read through its CSC buffers; b (n,) or (n, k)) "
      "with a registered backend by name.");
}

}  // namespace blend::python
