#include "libblend/pipeline/parameterize.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "libblend/core/errors.h"
#include "libblend/core/validate.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {

// Exact flattening of a planar mesh by projection onto its plane, oriented so
// that the faces keep positive signed area. False when the mesh is not
// planar within tol × its bounding-box diagonal or the projection flips a
// triangle (a folded planar mesh).
bool planar_map(const ConstPointsMap& V, const MatX3i& F, double tol, solvers::MatX2& uv) {
  const Eigen::RowVector3d c = V.colwise().mean();
  const MatX3 X = V.rowwise() - c;
  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(X.transpose() * X);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  if ((X * n).cwiseAbs().maxCoeff() > tol * diag) return false;
  Eigen::Vector3d area = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(),
                          d = V.row(F(f, 2)).transpose();
    area += (b - a).cross(d - a);
  }
  if (area.dot(n) < 0) n = -n;
  const Eigen::Vector3d e1 = eig.eigenvectors().col(2);
  const Eigen::Vector3d e2 = n.cross(e1);
  uv.resize(V.rows(), 2);
  uv.col(0) = X * e1;
  uv.col(1) = X * e2;
  return solvers::signed_uv_areas(F, uv).minCoeff() > 0;
}

}  // namespace

ParameterizeResult parameterize(const Mesh& mesh, const ParameterizeOptions& options) {
  const Timer timer;
  const std::string& what = options.what;
  const ValidationReport vr = validate(mesh);
  // Non-finite, degenerate -> InvalidInput; non-manifold, inconsistent,
  // non-triangles -> TopologyError; isolated vertices refused (they would be
  // unconstrained in the global system).
  require_valid(vr, what + " (parameterize)", /*allow_isolated=*/false);
  if (vr.faces == 0) throw InvalidInput(what + " (parameterize): the mesh has no faces");
  if (vr.boundary_loops != 1 || vr.euler_characteristic != 1 || vr.components != 1) {
    throw TopologyError(what + " (parameterize): not a topological disk: " +
                        std::to_string(vr.boundary_loops) + " boundary loop(s), Euler characteristic " +
                        std::to_string(vr.euler_characteristic) + ", " +
                        std::to_string(vr.components) +
                        " component(s) (a disk has 1, 1 and 1; genus " + std::to_string(vr.genus) +
                        ")");
  }
  const auto V = points(mesh);
  const MatX3i F = faces(mesh);
  ParameterizeResult res;
  res.validate_seconds = timer.seconds();
  try {
    solvers::check_options(options.arap);
  } catch (const SolverError& e) {
    throw InvalidInput(what + " (parameterize): " + e.what());
  }
  if (options.planar_tolerance > 0 && planar_map(V, F, options.planar_tolerance, res.uv)) {
    res.planar = true;
    res.report.iterations = 0;
    res.report.converged = true;
    res.report.stop = solvers::ArapStop::energy_tolerance;
    res.report.initial_energy = res.report.energy = 0.0;
    res.distortion = solvers::uv_distortion(V, F, res.uv);
    res.total_seconds = timer.seconds();
    return res;
  }
  solvers::ArapParameterizer p;
  try {
    p.precompute(V, F, options.arap);
  } catch (const SolverError& e) {
    // Options and input were checked above except the solver options; report
    // those as invalid input, factorization failures stay SolverError.
    const std::string msg = e.what();
    if (msg.find("factorization") != std::string::npos) throw;
    throw InvalidInput(what + " (parameterize): " + msg);
  }
  res.uv = p.initialize();
  res.report = p.solve(res.uv);
  res.distortion = solvers::uv_distortion(V, F, res.uv);
  res.total_seconds = timer.seconds();
  return res;
}

Mesh uv_mesh(const Mesh& mesh, const Eigen::Ref<const solvers::MatX2>& uv) {
  if (uv.rows() != static_cast<Eigen::Index>(mesh.n_vertices())) {
    throw InvalidInput("uv_mesh: uv has " + std::to_string(uv.rows()) + " rows, the mesh has " +
                       std::to_string(mesh.n_vertices()) + " vertices");
  }
  MatX3 P = MatX3::Zero(uv.rows(), 3);
  P.leftCols(2) = uv;
  return with_points(mesh, P);
}

}  // namespace blend
