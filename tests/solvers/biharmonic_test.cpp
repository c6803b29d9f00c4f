// Tests of solvers/deform/biharmonic.h (and the solvers/common/cotan.h operators it
// builds on): affine fields are reproduced exactly, the factorization is
// reused and the problem is linear in the displacements, the residual is
// reported, and on a bump patch bent onto a cylinder ARAP keeps the bumps'
// axis and shape better than biharmonic deformation (paper figure 14).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "libblend/core/laplacian.h"
#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "solvers/deform/arap.h"
#include "solvers/deform/biharmonic.h"
#include "solvers/common/cotan.h"
#include "tests/test_support.h"

namespace blend::solvers {
namespace {

struct Arrays {
  RowMatX3 V;
  RowMatX3i F;
};

Arrays arrays(const Mesh& mesh) { return {RowMatX3(points(mesh)), RowMatX3i(faces(mesh))}; }

RowMatX3 gather(const RowMatX3& X, const std::vector<int>& idx) {
  RowMatX3 Y(static_cast<Eigen::Index>(idx.size()), 3);
  for (std::size_t k = 0; k < idx.size(); ++k) Y.row(static_cast<Eigen::Index>(k)) = X.row(idx[k]);
  return Y;
}

// ---------------------------------------------------------------------------
// cotan.h agrees with libblend/core/laplacian.h
// ---------------------------------------------------------------------------

TEST(Cotan, MatchesTheMeshOperators) {
  for (const Mesh& mesh : {test::icosphere(2), test::grid(7, 5, 1.0, 0.6)}) {
    const Arrays m = arrays(mesh);
    const SparseMatrix L_mesh = cotan_laplacian(mesh);
    const Eigen::SparseMatrix<double> L = cotan_laplacian(m.V, m.F);
    EXPECT_LE((Eigen::MatrixXd(L) - Eigen::MatrixXd(L_mesh)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((L * Eigen::VectorXd::Ones(L.rows())).cwiseAbs().maxCoeff(), 1e-12);
    for (auto [kind, type] : {std::pair{MassKind::Voronoi, MassType::Voronoi},
                              std::pair{MassKind::Barycentric, MassType::Barycentric}}) {
      const Eigen::VectorXd a = mass_diagonal(m.V, m.F, kind);
      const Eigen::VectorXd b = blend::mass_diagonal(mesh, type);
      EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
  int count = 0;
  RowMatX3i F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  const Eigen::VectorXi label = vertex_components(7, F, count);
  EXPECT_EQ(count, 3);
  EXPECT_EQ(label[2], 0);
  EXPECT_EQ(label[5], 1);
  EXPECT_EQ(label[6], 2);
}

// The breadth-first order is a permutation, keeps each component contiguous
// (from its smallest vertex) and lists every vertex's neighbours within the
// breadth-first front: on a 30×30 grid numbered column by column backwards
// (so the input numbering is nothing like the order), grid neighbours lie
// at most 2·30 + 1 apart in the order.
TEST(Cotan, BreadthFirstOrderIsALocalPermutationPerComponent) {
  const int nx = 30;
  auto id = [&](int x, int y) { return (nx - 1 - x) * nx + (nx - 1 - y); };
  std::vector<Eigen::RowVector3i> tris;
  for (int x = 0; x + 1 < nx; ++x)
    for (int y = 0; y + 1 < nx; ++y) {
      tris.emplace_back(id(x, y), id(x + 1, y), id(x + 1, y + 1));
      tris.emplace_back(id(x, y), id(x + 1, y + 1), id(x, y + 1));
    }
  tris.emplace_back(nx * nx, nx * nx + 1, nx * nx + 2);  // a second component
  RowMatX3i F(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t) F.row(static_cast<Eigen::Index>(t)) = tris[t];
  const int n = nx * nx + 4;  // and an isolated vertex
  const std::vector<int> order = breadth_first_order(n, F);
  ASSERT_EQ(static_cast<int>(order.size()), n);
  std::vector<int> rank(n, -1);
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(rank[order[k]], -1) << "vertex " << order[k] << " listed twice";
    rank[order[k]] = k;
  }
  EXPECT_EQ(order[0], 0);
  EXPECT_EQ(rank[nx * nx], nx * nx);  // the triangle after the grid, then the isolated vertex
  EXPECT_EQ(rank[nx * nx + 3], n - 1);
  int widest = 0;
  for (int x = 0; x + 1 < nx; ++x)
    for (int y = 0; y < nx; ++y) widest = std::max(widest, std::abs(rank[id(x, y)] - rank[id(x + 1, y)]));
  EXPECT_LE(widest, 2 * nx + 1);
  EXPECT_GT(widest, 1);  // the order is not the identity of a row scan
}

// ---------------------------------------------------------------------------
// Accuracy
// ---------------------------------------------------------------------------

TEST(Biharmonic, TranslationIsExact) {
  const Arrays m = arrays(test::icosphere(3));
  std::vector<int> c;
  for (int i = 0; i < m.V.rows(); i += 11) c.push_back(i);
  const Eigen::RowVector3d t(0.7, -2.0, 0.25);
  RowMatX3 d(static_cast<Eigen::Index>(c.size()), 3);
  d.rowwise() = t;
  const BiharmonicResult r = biharmonic_deform(m.V, m.F, c, gather(m.V, c) + d);
  EXPECT_LE(((r.positions - m.V).rowwise() - t).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LE(r.relative_residual, 1e-10);
}

TEST(Biharmonic, LinearFieldFromABoundaryBandIsReproduced) {
  // Flat grid, boundary band two rings wide: Q = L M⁻¹ L annihilates linear
  // fields on every free row (L x is non-zero only on the boundary ring).
  const int nx = 24, ny = 18;
  const Arrays m = arrays(test::grid(nx, ny, 1.2, 0.9));
  std::vector<int> band;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      if (i < 2 || j < 2 || i > nx - 2 || j > ny - 2) band.push_back(j * (nx + 1) + i);
  Eigen::Matrix3d A;
  A << 0.3, -0.2, 0.1, 0.05, 0.4, -0.3, 0.2, 0.7, 0.0;
  const Eigen::RowVector3d t(0.1, 0.2, -0.3);
  const RowMatX3 field = (m.V * A.transpose()).rowwise() + t;
  BiharmonicDeformer bh;
  bh.precompute(m.V, m.F, band);
  const BiharmonicResult r = bh.solve(gather(field, band));
  EXPECT_LE((r.displacements - field).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LE((r.positions - (m.V + field)).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LE(r.relative_residual, 1e-10);

  // Linear in the data, same factorization: twice the data, twice the field;
  // solve_targets is solve of (targets − V0).
  const BiharmonicResult r2 = bh.solve(2.0 * gather(field, band));
  EXPECT_LE((r2.displacements - 2.0 * r.displacements).cwiseAbs().maxCoeff(), 1e-10);
  const BiharmonicResult r3 = bh.solve_targets(gather(m.V + field, band));
  EXPECT_LE((r3.positions - r.positions).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Biharmonic, NonAffineDataIsSmoothAndInterpolated) {
  const Arrays m = arrays(test::grid(20, 20));
  std::vector<int> c;
  for (int i = 0; i < m.V.rows(); ++i)
    if (m.V(i, 0) < 0.11 || m.V(i, 0) > 0.89) c.push_back(i);
  RowMatX3 d = RowMatX3::Zero(static_cast<Eigen::Index>(c.size()), 3);
  for (std::size_t k = 0; k < c.size(); ++k)
    d(static_cast<Eigen::Index>(k), 2) = m.V(c[k], 0) > 0.5 ? 0.2 : 0.0;  // lift one side
  const BiharmonicResult r = biharmonic_deform(m.V, m.F, c, gather(m.V, c) + d);
  for (std::size_t k = 0; k < c.size(); ++k)
    EXPECT_EQ(r.displacements.row(c[k]), d.row(static_cast<Eigen::Index>(k)));
  // Strictly between the sides, monotone in x (a smooth ramp).
  for (int i = 0; i < m.V.rows(); ++i) {
    if (m.V(i, 0) > 0.2 && m.V(i, 0) < 0.8) {
      EXPECT_GT(r.displacements(i, 2), 0.0);
      EXPECT_LT(r.displacements(i, 2), 0.2);
    }
  }
  EXPECT_LE(r.relative_residual, 1e-10);
}

// ---------------------------------------------------------------------------
// ARAP vs biharmonic on bumps bent onto a cylinder (paper figure 14)
// ---------------------------------------------------------------------------

TEST(Biharmonic, ArapKeepsBumpsBetterThanBiharmonicOnACylinder) {
  synth::BumpOptions o;
  o.patch.resolution = 49;
  o.count = 3;
  o.amplitude = 0.06;
  o.sigma = 0.05;
  o.patch.seed = 7;
  const synth::Patch p = synth::bump_patch(o);
  const Arrays m = arrays(p.mesh);
  synth::PatchOptions cyl = o.patch;
  cyl.support = synth::SupportKind::cylinder;
  cyl.support_radius = 0.5;  // ≈ 3.5 bump radii
  RowMatX3 truth(m.V.rows(), 3);
  std::vector<int> smooth;
  for (int i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector2d uv = p.uv.row(i).transpose();
    truth.row(i) =
        (synth::support_point(cyl, uv) + p.height[i] * synth::support_normal(cyl, uv)).transpose();
    if (!p.feature_mask[i]) smooth.push_back(i);
  }
  const RowMatX3 targets = gather(truth, smooth);
  const ArapResult arap = arap_deform(m.V, m.F, smooth, targets);
  const BiharmonicResult bih = biharmonic_deform(m.V, m.F, smooth, targets);

  // Per bump, against the ground truth: the bump's height (largest radial
  // height above the cylinder over its vertices), its axis (height-weighted
  // mean of its vertices minus the centroid of the smooth ring around it)
  // and the RMS position error of its vertices.
  struct Score {
    double height_error = 0.0, tilt_deg = 0.0, rms = 0.0;
  };
  const double R = cyl.support_radius;
  auto radial_height = [&](const RowMatX3& X, int i) {
    return std::hypot(X(i, 0), X(i, 2) + R) - R;
  };
  auto axis = [&](const RowMatX3& X, std::size_t b) {
    Eigen::Vector3d base = Eigen::Vector3d::Zero(), top = Eigen::Vector3d::Zero();
    double nbase = 0, wsum = 0;
    for (int i = 0; i < m.V.rows(); ++i) {
      const double r = (p.uv.row(i).transpose() - p.features[b].center).norm();
      if (!p.feature_mask[i] && r < p.features[b].radius + 0.05) {
        base += X.row(i).transpose();
        nbase += 1;
      }
      if (p.feature_id[i] == static_cast<int>(b)) {
        top += p.height[i] * X.row(i).transpose();
        wsum += p.height[i];
      }
    }
    return Eigen::Vector3d(top / wsum - base / nbase);
  };
  auto score = [&](const RowMatX3& X) {
    Score s;
    int count = 0;
    for (std::size_t b = 0; b < p.features.size(); ++b) {
      double h = 0, h_true = 0;
      for (int i = 0; i < m.V.rows(); ++i) {
        if (p.feature_id[i] != static_cast<int>(b)) continue;
        h = std::max(h, radial_height(X, i));
        h_true = std::max(h_true, radial_height(truth, i));
        s.rms += (X.row(i) - truth.row(i)).squaredNorm();
        ++count;
      }
      s.height_error = std::max(s.height_error, std::abs(h - h_true) / h_true);
      const double cosang = std::clamp(axis(X, b).normalized().dot(axis(truth, b).normalized()), -1.0, 1.0);
      s.tilt_deg = std::max(s.tilt_deg, std::acos(cosang) * 180.0 / M_PI);
    }
    s.rms = std::sqrt(s.rms / count);
    return s;
  };
  const Score sa = score(arap.positions), sb = score(bih.positions);
  RecordProperty("arap_height_error", std::to_string(sa.height_error));
  RecordProperty("biharmonic_height_error", std::to_string(sb.height_error));
  RecordProperty("arap_tilt_deg", std::to_string(sa.tilt_deg));
  RecordProperty("biharmonic_tilt_deg", std::to_string(sb.tilt_deg));
  std::printf("bumps (amplitude 0.06, radius 0.14) on a cylinder R = 0.5: relative height error "
              "arap %.4f biharmonic %.4f; axis tilt vs truth arap %.3f deg biharmonic %.3f deg; "
              "RMS error arap %.5f biharmonic %.5f\n",
              sa.height_error, sb.height_error, sa.tilt_deg, sb.tilt_deg, sa.rms, sb.rms);
  // ARAP keeps the bumps upright where biharmonic tilts them, with a
  // smaller RMS shape error; biharmonic keeps the radial height about as
  // well or slightly better: ARAP keeps each bump nearly rigid, so its apex
  // loses part of the base's sagitta.
  EXPECT_LT(sa.height_error, 0.15);
  EXPECT_LT(sb.height_error, 0.15);
  EXPECT_LT(sa.tilt_deg, 0.25 * sb.tilt_deg);
  EXPECT_LT(sa.rms, 0.5 * sb.rms);
  EXPECT_LT(sa.tilt_deg, 2.0);  // ARAP keeps a feature within 2° of the normal
}

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

void expect_error(const std::function<void()>& fn, const std::string& fragment) {
  try {
    fn();
    ADD_FAILURE() << "no exception, expected one mentioning: " << fragment;
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("biharmonic: ", 0), 0u) << e.what();
  }
}

TEST(Biharmonic, InvalidInputThrowsClearErrors) {
  const Arrays m = arrays(test::grid(4, 4));
  const std::vector<int> c = {0, 5, 24};
  BiharmonicDeformer b;
  const RowMatX3 d = RowMatX3::Zero(3, 3);
  expect_error([&] { b.solve(d); }, "before a successful precompute");
  expect_error([&] { b.precompute(m.V, m.F, {}); }, "empty");
  expect_error([&] { b.precompute(m.V, m.F, {25}); }, "outside [0, 25)");
  expect_error([&] { b.precompute(m.V, m.F, {1, 1}); }, "listed twice");
  RowMatX3 Vnan = m.V;
  Vnan(3, 0) = std::nan("");
  expect_error([&] { b.precompute(Vnan, m.F, c); }, "non-finite");
  RowMatX3i Fbad = m.F;
  Fbad(1, 0) = -1;
  expect_error([&] { b.precompute(m.V, Fbad, c); }, "face 1");
  RowMatX3 V2(7, 3);
  V2 << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0, 9, 9, 9;
  RowMatX3i F2(2, 3);
  F2 << 0, 1, 2, 3, 4, 5;
  expect_error([&] { b.precompute(V2, F2, {0, 6}); }, "component containing vertex 3");
  expect_error([&] { b.precompute(V2, F2, {0, 3}); }, "vertex 6 is in no triangle");
  BiharmonicOptions bad;
  bad.max_refinement_steps = -2;
  expect_error([&] { b.precompute(m.V, m.F, c, bad); }, "max_refinement_steps");
  EXPECT_FALSE(b.ready());

  b.precompute(m.V, m.F, c);
  expect_error([&] { b.solve(d.topRows(2)); }, "expected one per constrained vertex (3)");
  RowMatX3 dnan = d;
  dnan(2, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_error([&] { b.solve(dnan); }, "2 (vertex 24) is not finite");
  expect_error([&] { b.solve_targets(dnan); }, "is not finite");
  EXPECT_TRUE(b.ready());
}

}  // namespace
}  // namespace blend::solvers
