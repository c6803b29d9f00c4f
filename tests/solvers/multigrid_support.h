#pragma once
// Shared by the multigrid test files (multigrid_test.cpp,
// multigrid_bilaplacian_test.cpp): the three systems of the surface
// multigrid on generated meshes and camelhead.off, their right-hand sides,
// fixed sets, and error measures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "libblend/core/geometry.h"
#include "libblend/core/hierarchy.h"
#include "libblend/core/laplacian.h"
#include "libblend/core/topology.h"
#include "libblend/synth/synth.h"
#include "solvers/linear/linear_solver.h"
#include "solvers/linear/quadratic.h"
#include "solvers/multigrid/multigrid.h"
#include "test_support.h"

namespace blend::multigrid_test {

using solvers::FixedQuadratic;
using solvers::LinearSolverOptions;
using solvers::MultigridOptions;
using solvers::MultigridSolver;
using solvers::SpMat;

inline constexpr double kTol = 1e-8;

inline LinearSolverOptions tight() {
  LinearSolverOptions o;
  o.tolerance = kTol;
  return o;
}

/// Smooth test function of position (n×1).
inline Eigen::VectorXd smooth_field(const Mesh& mesh) {
  const ConstPointsMap V = points(mesh);
  Eigen::VectorXd f(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    f[i] = std::sin(3.0 * V(i, 0)) + std::cos(2.0 * V(i, 1)) + V(i, 2) * V(i, 0);
  }
  return f;
}

/// n×3 right-hand side: M·(three smooth fields).
inline Eigen::MatrixXd rhs3(const Mesh& mesh) {
  const Eigen::VectorXd f = smooth_field(mesh);
  const ConstPointsMap V = points(mesh);
  Eigen::MatrixXd F(V.rows(), 3);
  F.col(0) = f;
  F.col(1) = V.col(1).array().square().matrix();
  F.col(2) = (4.0 * V.col(0)).array().cos().matrix();
  return mass_matrix(mesh) * F;
}

/// Screened Laplacian M − tL with t = t_scale · (mean edge length)².
inline SpMat screened(const Mesh& mesh, double t_scale) {
  const double h = mean_edge_length(mesh);
  return SpMat(mass_matrix(mesh) - t_scale * h * h * cotan_laplacian(mesh));
}

/// L M⁻¹ L (positive semi-definite).
inline SpMat bilaplacian(const Mesh& mesh) {
  const SpMat L = cotan_laplacian(mesh);
  const Eigen::VectorXd minv = mass_diagonal(mesh).cwiseInverse();
  return SpMat(L * minv.asDiagonal() * L);
}

/// Boundary vertices (closed meshes: a cap of vertices with z above
/// `cap_z`, and the lowest vertex, so every component is pinned).
inline std::vector<int> fixed_set(const Mesh& mesh, int rings, double cap_z = 0.7) {
  std::vector<int> seeds;
  for (const auto& loop : boundary_loops(mesh)) seeds.insert(seeds.end(), loop.begin(), loop.end());
  if (seeds.empty()) {
    const ConstPointsMap V = points(mesh);
    const double zmax = V.col(2).maxCoeff(), zmin = V.col(2).minCoeff();
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      if (V(i, 2) > zmin + cap_z * (zmax - zmin)) seeds.push_back(static_cast<int>(i));
    }
  }
  std::sort(seeds.begin(), seeds.end());
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  if (rings <= 1) return seeds;
  std::vector<int> ring = k_ring(mesh, seeds, rings - 1);
  std::sort(ring.begin(), ring.end());
  return ring;
}

inline std::vector<int> complement(Eigen::Index n, const std::vector<int>& known) {
  std::vector<char> is(static_cast<std::size_t>(n), 0);
  for (int k : known) is[static_cast<std::size_t>(k)] = 1;
  std::vector<int> free;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!is[static_cast<std::size_t>(i)]) free.push_back(static_cast<int>(i));
  }
  return free;
}

inline double rel_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& ref) {
  return (X - ref).norm() / ref.norm();
}

inline double true_residual(const SpMat& A, const Eigen::MatrixXd& X, const Eigen::MatrixXd& B) {
  const Eigen::MatrixXd R = Eigen::MatrixXd(A * X) - B;
  double m = 0.0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) m = std::max(m, R.col(j).norm() / B.col(j).norm());
  return m;
}

/// Positions of the vertices `rows` (|rows| × 3).
inline Eigen::MatrixXd positions(const Mesh& mesh, const std::vector<int>& rows) {
  return points(mesh)(rows, Eigen::all);
}

/// A(rows, cols) as a sparse submatrix.
inline SpMat submatrix(const SpMat& A, const std::vector<int>& rows, const std::vector<int>& cols) {
  std::vector<int> cmap(static_cast<std::size_t>(A.cols()), -1),
      rmap(static_cast<std::size_t>(A.rows()), -1);
  for (std::size_t k = 0; k < cols.size(); ++k)
    cmap[static_cast<std::size_t>(cols[k])] = static_cast<int>(k);
  for (std::size_t k = 0; k < rows.size(); ++k)
    rmap[static_cast<std::size_t>(rows[k])] = static_cast<int>(k);
  std::vector<Triplet> t;
  for (Eigen::Index j = 0; j < A.outerSize(); ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      const int r = rmap[static_cast<std::size_t>(it.row())], c = cmap[static_cast<std::size_t>(j)];
      if (r >= 0 && c >= 0) t.emplace_back(r, c, it.value());
    }
  }
  SpMat S(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols.size()));
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

struct NamedMesh {
  std::string name;
  Mesh mesh;
};

/// ~10k-vertex generated meshes and camelhead.off (when present).
inline const std::vector<NamedMesh>& meshes() {
  static const std::vector<NamedMesh> m = [] {
    std::vector<NamedMesh> v;
    v.push_back({"plane100", synth::plane({.nx = 100, .ny = 100})});
    v.push_back({"sphere5", synth::sphere({.subdivisions = 5})});
    synth::BumpOptions bo;
    bo.patch.resolution = 100;
    bo.patch.support = synth::SupportKind::cylinder;
    v.push_back({"bump_cylinder100", synth::bump_patch(bo).mesh});
    if (const auto path = test::data_file("camelhead.off")) {
      v.push_back({"camelhead", io::read_mesh(*path)});
    }
    return v;
  }();
  return m;
}

inline const MeshHierarchy& hierarchy_of(std::size_t i) {
  static std::vector<std::unique_ptr<MeshHierarchy>> cache(8);
  if (!cache[i]) cache[i] = std::make_unique<MeshHierarchy>(build_hierarchy(meshes()[i].mesh));
  return *cache[i];
}

inline void print(const std::string& what, const std::string& mesh, const std::string& backend,
           const solvers::SolveReport& r, double err) {
  std::printf("[mg] %-22s %-18s %-10s it=%3d res=%.2e err=%.2e\n", what.c_str(), mesh.c_str(),
              backend.c_str(), r.iterations, r.relative_residual, err);
}

}  // namespace blend::multigrid_test
