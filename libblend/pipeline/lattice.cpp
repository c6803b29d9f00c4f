#include "libblend/pipeline/lattice.h"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModEdgeLengthT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/spatial.h"
#include "libblend/pipeline/parameterize.h"
#include "solvers/common/parallel.h"
#include "solvers/common/timer.h"
#include "solvers/linear/linear_solver.h"

namespace blend {

namespace {

void check_options(const LatticeOptions& o) {
  if (!(o.ratio > 0.0 && o.ratio <= 1.0))
    throw InvalidInput("lattice: ratio must be in (0, 1], got " + std::to_string(o.ratio));
  if (o.min_vertices < 4)
    throw InvalidInput("lattice: min_vertices must be >= 4, got " + std::to_string(o.min_vertices));
  if (!(o.max_normal_deviation_deg > 0.0 && o.max_normal_deviation_deg <= 180.0))
    throw InvalidInput("lattice: max_normal_deviation_deg must be in (0, 180]");
  if (!(o.min_aspect_ratio == 0.0 || o.min_aspect_ratio >= 1.0))
    throw InvalidInput("lattice: min_aspect_ratio must be 0 (off) or >= 1");
  if (!(o.locate_tolerance > 0.0) || !std::isfinite(o.locate_tolerance))
    throw InvalidInput("lattice: locate_tolerance must be finite and > 0");
}

// Per lattice vertex: best rotation from rest ring to deformed ring (see the
// header comment).
std::vector<Eigen::Matrix3d> vertex_rotations(const Mesh& coarse, const MatX3& rest,
                                              const MatX3& deformed) {
  const Mesh def = with_points(coarse, deformed);
  const MatX3 n0 = vertex_normals(coarse), n1 = vertex_normals(def);
  std::vector<Eigen::Matrix3d> R(coarse.n_vertices());
  for (auto v : coarse.vertices()) {
    const int j = v.idx();
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    double e2 = 0.0;
    int k = 0;
    for (auto u : coarse.vv_range(v)) {
      const Eigen::Vector3d e = (rest.row(u.idx()) - rest.row(j)).transpose();
      const Eigen::Vector3d f = (deformed.row(u.idx()) - deformed.row(j)).transpose();
      C += f * e.transpose();
      e2 += e.squaredNorm();
      ++k;
    }
    if (k > 0) e2 /= k;
    C += e2 * n1.row(j).transpose() * n0.row(j);
    R[j] = solvers::closest_rotation(C);
  }
  return R;
}

}  // namespace

Lattice build_lattice(const Mesh& patch, const Mesh& thin_plate, const MatX2& thin_plate_uv,
                      const LatticeOptions& options) {
  check_options(options);
  const auto n = static_cast<Eigen::Index>(thin_plate.n_vertices());
  if (static_cast<Eigen::Index>(patch.n_vertices()) != n || patch.n_faces() != thin_plate.n_faces())
    throw InvalidInput("lattice: the patch and the thin-plate differ in size (" +
                       std::to_string(patch.n_vertices()) + " vs " + std::to_string(n) +
                       " vertices)");
  if (thin_plate_uv.size() != 0 && thin_plate_uv.rows() != n)
    throw InvalidInput("lattice: the thin-plate UV map has " +
                       std::to_string(thin_plate_uv.rows()) + " rows, expected " +
                       std::to_string(n));
  Lattice L;

  // 1. Decimate a copy of the thin-plate.
  Timer t0;
  Mesh coarse = thin_plate;
  {
    OpenMesh::VPropHandleT<int> orig;
    coarse.add_property(orig);
    for (auto v : coarse.vertices()) coarse.property(orig, v) = v.idx();
    // The ratio applies to the vertices that may be collapsed; locked
    // boundary vertices come on top.
    Eigen::Index locked = 0;
    if (options.keep_boundary)
      for (auto v : coarse.vertices()) locked += coarse.is_boundary(v) ? 1 : 0;
    const int target = static_cast<int>(std::min<Eigen::Index>(
        n, locked + std::max<Eigen::Index>(
                        options.min_vertices,
                        static_cast<Eigen::Index>(std::ceil(options.ratio * (n - locked))))));
    if (target < n) {
      coarse.request_face_normals();
      coarse.update_face_normals();
      if (options.keep_boundary)
        for (auto v : coarse.vertices())
          if (coarse.is_boundary(v)) coarse.status(v).set_locked(true);
      using Decimater = OpenMesh::Decimater::DecimaterT<Mesh>;
      Decimater dec(coarse);
      OpenMesh::Decimater::ModQuadricT<Mesh>::Handle hq;
      OpenMesh::Decimater::ModEdgeLengthT<Mesh>::Handle he;
      OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle hn;
      OpenMesh::Decimater::ModAspectRatioT<Mesh>::Handle ha;
      if (options.priority == LatticePriority::Quadric) {
        dec.add(hq);
        dec.module(hq).unset_max_err();
      } else {
        dec.add(he);
        dec.module(he).set_edge_length(std::numeric_limits<double>::max());
        dec.module(he).set_binary(false);
      }
      dec.add(hn);
      dec.module(hn).set_max_normal_deviation(options.max_normal_deviation_deg);
      if (options.min_aspect_ratio > 0.0) {
        dec.add(ha);
        dec.module(ha).set_aspect_ratio(static_cast<float>(options.min_aspect_ratio));
        dec.module(ha).set_binary(true);
      }
      if (!dec.initialize()) throw InvalidInput("lattice: the decimater could not be initialised");
      dec.decimate_to(static_cast<size_t>(target));
      for (auto v : coarse.vertices()) coarse.status(v).set_locked(false);
      coarse.garbage_collection();
      coarse.release_face_normals();
    }
    L.fine_vertex.resize(coarse.n_vertices());
    for (auto v : coarse.vertices()) L.fine_vertex[v.idx()] = coarse.property(orig, v);
    coarse.remove_property(orig);
  }
  L.coarse_faces = faces(coarse);
  // Rebuild as a clean mesh (no properties / status left over).
  L.coarse = make_mesh(points(coarse), L.coarse_faces);
  L.seconds_decimate = t0.seconds();

  // 2. Skin every fine vertex in the coarse UV triangulation.
  t0.restart();
  MatX2 uv = thin_plate_uv;
  if (uv.size() == 0) {
    ParameterizeOptions po;
    po.what = "lattice thin-plate";
    uv = parameterize(thin_plate, po).uv;
  }
  MatX2 cuv(static_cast<Eigen::Index>(L.fine_vertex.size()), 2);
  for (size_t j = 0; j < L.fine_vertex.size(); ++j)
    cuv.row(static_cast<Eigen::Index>(j)) = uv.row(L.fine_vertex[j]);
  const TriangleLocator2 locator(cuv, L.coarse_faces);
  const double diag = (uv.colwise().maxCoeff() - uv.colwise().minCoeff()).norm();
  const auto C = points(L.coarse);
  const auto P = points(patch);
  L.face.assign(static_cast<size_t>(n), -1);
  L.bary.resize(n, 3);
  L.offset.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    // Own grid cell first (the common case, O(1)); the wide search only for
    // vertices outside the coarse triangulation.
    auto loc = locator.locate(uv.row(i).transpose(), 0.0);
    if (loc.face < 0) loc = locator.locate(uv.row(i).transpose(), options.locate_tolerance * diag);
    if (loc.face < 0 || loc.distance > 0.0) ++L.snapped_outside;
    if (loc.face < 0) {
      // Far outside: the nearest coarse vertex's first face, weight 1 there.
      double best = std::numeric_limits<double>::infinity();
      int bj = 0;
      for (Eigen::Index j = 0; j < cuv.rows(); ++j) {
        const double d = (cuv.row(j) - uv.row(i)).squaredNorm();
        if (d < best) best = d, bj = static_cast<int>(j);
      }
      for (auto f : L.coarse.vf_range(VH(bj))) {
        loc.face = f.idx();
        break;
      }
      loc.bary.setZero();
      for (int k = 0; k < 3; ++k)
        if (L.coarse_faces(loc.face, k) == bj) loc.bary[k] = 1.0;
    }
    L.face[static_cast<size_t>(i)] = loc.face;
    L.bary.row(i) = loc.bary.transpose();
    Eigen::RowVector3d x = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) x += loc.bary[k] * C.row(L.coarse_faces(loc.face, k));
    L.offset.row(i) = P.row(i) - x;
  }
  L.seconds_skin = t0.seconds();
  return L;
}

LatticeResult deform_lattice(const Lattice& L, const Mesh& patch,
                             const Eigen::Ref<const MatX3>& fitted, const std::vector<int>& smooth,
                             const LatticeOptions& options, const std::vector<int>& pinned) {
  check_options(options);
  const auto n = static_cast<Eigen::Index>(patch.n_vertices());
  if (fitted.rows() != n || L.bary.rows() != n)
    throw InvalidInput("lattice: the fitted thin-plate has " + std::to_string(fitted.rows()) +
                       " rows and the lattice skins " + std::to_string(L.bary.rows()) +
                       " vertices, expected " + std::to_string(n));
  std::vector<std::uint8_t> is_smooth(static_cast<size_t>(n), 0);
  for (int i : smooth) {
    if (i < 0 || i >= n) throw InvalidInput("lattice: smooth vertex " + std::to_string(i) +
                                            " out of range");
    is_smooth[static_cast<size_t>(i)] = 1;
  }
  std::vector<std::uint8_t> is_pinned = is_smooth;
  for (int i : pinned) {
    if (i < 0 || i >= n) throw InvalidInput("lattice: pinned vertex " + std::to_string(i) +
                                            " out of range");
    is_pinned[static_cast<size_t>(i)] = 1;
  }
  LatticeResult r;

  // 3. Lattice ARAP: smooth (and pinned) lattice vertices on 𝒫′, the others free.
  Timer t0;
  const MatX3 rest = points(L.coarse);
  const auto m = static_cast<Eigen::Index>(L.fine_vertex.size());
  MatX3 guess(m, 3);
  std::vector<int> constrained;
  for (Eigen::Index j = 0; j < m; ++j) {
    guess.row(j) = fitted.row(L.fine_vertex[static_cast<size_t>(j)]);
    if (is_pinned[static_cast<size_t>(L.fine_vertex[static_cast<size_t>(j)])])
      constrained.push_back(static_cast<int>(j));
  }
  if (constrained.empty())
    throw InvalidInput("lattice: no lattice vertex lies on a smooth vertex (raise ratio)");
  r.constrained_lattice_vertices = static_cast<int>(constrained.size());
  MatX3 targets(static_cast<Eigen::Index>(constrained.size()), 3);
  for (size_t k = 0; k < constrained.size(); ++k)
    targets.row(static_cast<Eigen::Index>(k)) = guess.row(constrained[k]);
  if (static_cast<Eigen::Index>(constrained.size()) < m) {
    r.arap = solvers::arap_deform(rest, L.coarse_faces, constrained, targets, guess, options.arap);
    r.lattice_positions = r.arap.positions;
  } else {
    r.lattice_positions = guess;  // every lattice vertex constrained
    r.arap.positions = guess;
    r.arap.converged = true;
  }
  r.seconds_arap = t0.seconds();

  // 4. Reconstruct the fine vertices.
  t0.restart();
  const auto R = vertex_rotations(L.coarse, rest, r.lattice_positions);
  r.positions.resize(n, 3);
  solvers::parallel_ranges(solvers::resolve_threads(options.arap.num_threads), n, 4096,
                           [&](Eigen::Index b, Eigen::Index e) {
    for (Eigen::Index i = b; i < e; ++i) {
      const int f = L.face[static_cast<size_t>(i)];
      Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
      Eigen::RowVector3d x = Eigen::RowVector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        const int j = L.coarse_faces(f, k);
        const double w = L.bary(i, k);
        B += w * R[static_cast<size_t>(j)];
        x += w * r.lattice_positions.row(j);
      }
      const Eigen::Matrix3d Rw = solvers::closest_rotation(B);
      r.positions.row(i) = x + (Rw * L.offset.row(i).transpose()).transpose();
    }
  });
  r.seconds_reconstruct = t0.seconds();

  // 5. Snap smooth vertices onto 𝒫′. The correction is fitted as a field on
  // the lattice (least squares over the smooth vertices, a small graph-
  // Laplacian regularisation for lattice vertices without smooth data) and
  // applied through the skinning weights, so it is affine inside every
  // coarse triangle: smooth in space whatever the fine triangles look like.
  if (options.snap_smooth) {
    t0.restart();
    std::vector<Triplet> trip;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m, 3);
    MatX3 delta(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!is_smooth[static_cast<size_t>(i)]) continue;
      delta.row(i) = fitted.row(i) - r.positions.row(i);
      r.max_snap = std::max(r.max_snap, delta.row(i).norm());
      const int f = L.face[static_cast<size_t>(i)];
      for (int a = 0; a < 3; ++a) {
        const int ja = L.coarse_faces(f, a);
        rhs.row(ja) += L.bary(i, a) * delta.row(i);
        for (int b = 0; b < 3; ++b)
          trip.emplace_back(ja, L.coarse_faces(f, b), L.bary(i, a) * L.bary(i, b));
      }
    }
    SparseMatrix AtA(m, m), K(m, m);
    AtA.setFromTriplets(trip.begin(), trip.end());
    std::vector<Triplet> kt;
    for (auto v : L.coarse.vertices()) {
      double deg = 0.0;
      for (auto u : L.coarse.vv_range(v)) {
        kt.emplace_back(v.idx(), u.idx(), -1.0);
        deg += 1.0;
      }
      kt.emplace_back(v.idx(), v.idx(), deg);
    }
    K.setFromTriplets(kt.begin(), kt.end());
    const double lambda = 1e-3 * AtA.diagonal().mean() / std::max(1.0, K.diagonal().mean());
    // Diagonal shift keeps the system definite even where neither term
    // reaches (it is 1e-9 of the data term).
    SparseMatrix I(m, m);
    I.setIdentity();
    const SparseMatrix A = AtA + lambda * K + 1e-9 * AtA.diagonal().mean() * I;
    auto solver = solvers::make_linear_solver(options.snap_solver);
    solver->compute(A);
    const Eigen::MatrixXd Dc = solver->solve(rhs);
    for (Eigen::Index i = 0; i < n; ++i) {
      const int f = L.face[static_cast<size_t>(i)];
      Eigen::RowVector3d d = Eigen::RowVector3d::Zero();
      for (int k = 0; k < 3; ++k) d += L.bary(i, k) * Dc.row(L.coarse_faces(f, k));
      if (is_smooth[static_cast<size_t>(i)]) {
        r.max_snap_residual = std::max(r.max_snap_residual, (delta.row(i) - d).norm());
        r.positions.row(i) = fitted.row(i);
      } else {
        r.positions.row(i) += d;
      }
    }
    r.seconds_snap = t0.seconds();
  }
  return r;
}

}  // namespace blend
