#include "libblend/core/hierarchy.h"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "libblend/core/errors.h"
#include "libblend/core/spatial.h"
#include "solvers/common/parallel.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {



void check_options(const HierarchyOptions& o) {
  if (!(o.ratio > 0.0 && o.ratio < 1.0)) {
    throw InvalidInput("HierarchyOptions: ratio must be in (0, 1), got " + std::to_string(o.ratio));
  }
  if (o.coarsest_vertices < 4) throw InvalidInput("HierarchyOptions: coarsest_vertices must be >= 4");
  if (o.max_levels < 1) throw InvalidInput("HierarchyOptions: max_levels must be >= 1");
  if (!(o.max_normal_deviation_deg > 0.0 && o.max_normal_deviation_deg <= 180.0)) {
    throw InvalidInput("HierarchyOptions: max_normal_deviation_deg must be in (0, 180]");
  }
  if (o.search_neighbours < 1) throw InvalidInput("HierarchyOptions: search_neighbours must be >= 1");
  if (o.threads < 1) throw InvalidInput("HierarchyOptions: threads must be >= 1");
}

void check_mesh(const Mesh& mesh, const char* what) {
  if (mesh.n_vertices() == 0 || mesh.n_faces() == 0) {
    throw InvalidInput(std::string(what) + ": mesh is empty");
  }
  if (!points(mesh).allFinite()) throw InvalidInput(std::string(what) + ": non-finite points");
  (void)faces(mesh);  // throws InvalidInput on a non-triangle face
}

/// Decimates a copy of `fine` to about `target` vertices.
Mesh decimate(const Mesh& fine, std::size_t target, double max_deviation_deg,
              double max_aspect) {
  Mesh m = fine;
  m.request_face_normals();
  m.update_face_normals();
  using Decimater = OpenMesh::Decimater::DecimaterT<Mesh>;
  Decimater dec(m);
  OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle flip;
  OpenMesh::Decimater::ModAspectRatioT<Mesh>::Handle aspect;
  dec.add(quadric);
  dec.add(flip);
  if (max_aspect > 0.0) {
    dec.add(aspect);
    dec.module(aspect).set_aspect_ratio(static_cast<float>(max_aspect));
  }
  dec.module(quadric).unset_max_err();
  dec.module(flip).set_max_normal_deviation(max_deviation_deg);
  dec.initialize();
  dec.decimate_to(target);
  m.garbage_collection();
  m.release_face_normals();
  return m;
}

}  // namespace

SparseMatrix projection_prolongation(const Mesh& fine, const Mesh& coarse, int search_neighbours,
                                     int threads) {
  check_mesh(fine, "projection_prolongation");
  check_mesh(coarse, "projection_prolongation");
  if (search_neighbours < 1 || threads < 1) {
    throw InvalidInput("projection_prolongation: search_neighbours and threads must be >= 1");
  }
  const ConstPointsMap Vf = points(fine);
  const ConstPointsMap Vc = points(coarse);
  const MatX3i Fc = faces(coarse);
  const auto nc = static_cast<int>(Vc.rows());
  const auto nf = static_cast<int>(Vf.rows());
  // Coarse vertex → incident faces (CSR).
  std::vector<int> start(static_cast<std::size_t>(nc) + 1, 0), vf;
  for (Eigen::Index f = 0; f < Fc.rows(); ++f) {
    for (int k = 0; k < 3; ++k) ++start[static_cast<std::size_t>(Fc(f, k)) + 1];
  }
  for (int v = 0; v < nc; ++v) start[v + 1] += start[v];
  vf.resize(static_cast<std::size_t>(start[nc]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (Eigen::Index f = 0; f < Fc.rows(); ++f) {
      for (int k = 0; k < 3; ++k) vf[fill[Fc(f, k)]++] = static_cast<int>(f);
    }
  }
  const PointTree tree(Vc);
  const int k = std::min(search_neighbours, nc);
  // Per fine vertex: 3 (coarse vertex, weight) pairs.
  std::vector<int> cols(static_cast<std::size_t>(nf) * 3, 0);
  std::vector<double> weights(static_cast<std::size_t>(nf) * 3, 0.0);
  auto work = [&](int begin, int end) {
    std::vector<int> cand;
    for (int i = begin; i < end; ++i) {
      const Eigen::Vector3d p = Vf.row(i).transpose();
      const std::vector<PointTree::Hit> hits = tree.nearest(p, k);
      cand.clear();
      for (const PointTree::Hit& h : hits) {
        for (int q = start[h.index]; q < start[h.index + 1]; ++q) cand.push_back(vf[q]);
      }
      std::sort(cand.begin(), cand.end());
      cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
      double best = std::numeric_limits<double>::infinity();
      int best_face = -1;
      Eigen::Vector3d best_w(1.0, 0.0, 0.0);
      for (int f : cand) {
        const Eigen::Vector3d a = Vc.row(Fc(f, 0)).transpose();
        const Eigen::Vector3d b = Vc.row(Fc(f, 1)).transpose();
        const Eigen::Vector3d c = Vc.row(Fc(f, 2)).transpose();
        const Eigen::Vector3d w = closest_point_on_triangle(p, a, b, c).bary;
        const double d2 = (w[0] * a + w[1] * b + w[2] * c - p).squaredNorm();
        if (d2 < best) {
          best = d2;
          best_face = f;
          best_w = w;
        }
      }
      const std::size_t o = static_cast<std::size_t>(i) * 3;
      if (best_face < 0) {  // no face near: the nearest coarse vertex
        cols[o] = hits.front().index;
        weights[o] = 1.0;
        continue;
      }
      // Drop round-off weights and renormalise (rows sum to 1).
      double sum = 0.0;
      for (int j = 0; j < 3; ++j) {
        if (best_w[j] < 1e-10) best_w[j] = 0.0;
        sum += best_w[j];
      }
      for (int j = 0; j < 3; ++j) {
        cols[o + j] = Fc(best_face, j);
        weights[o + j] = best_w[j] / sum;
      }
    }
  };
  // Every fine vertex is projected independently: the same rows for any
  // partition into ranges.
  solvers::parallel_ranges(threads, nf, 2048, [&](Eigen::Index begin, Eigen::Index end) {
    work(static_cast<int>(begin), static_cast<int>(end));
  });
  std::vector<Triplet> t;
  t.reserve(static_cast<std::size_t>(nf) * 3);
  for (int i = 0; i < nf; ++i) {
    for (int j = 0; j < 3; ++j) {
      const std::size_t o = static_cast<std::size_t>(i) * 3 + j;
      if (weights[o] > 0.0) t.emplace_back(i, cols[o], weights[o]);
    }
  }
  SparseMatrix P(nf, nc);
  P.setFromTriplets(t.begin(), t.end());
  return P;
}

MeshHierarchy build_hierarchy(const Mesh& mesh, const HierarchyOptions& options) {
  check_options(options);
  check_mesh(mesh, "build_hierarchy");
  MeshHierarchy h;
  h.level_vertices.push_back(static_cast<int>(mesh.n_vertices()));
  const Mesh* current = &mesh;
  while (static_cast<int>(current->n_vertices()) > options.coarsest_vertices &&
         static_cast<int>(h.level_vertices.size()) < options.max_levels) {
    const std::size_t n = current->n_vertices();
    const auto target = std::max<std::size_t>(
        static_cast<std::size_t>(options.coarsest_vertices) / 2,
        static_cast<std::size_t>(std::llround(options.ratio * static_cast<double>(n))));
    Timer t0;
    Mesh c = decimate(*current, target, options.max_normal_deviation_deg, options.max_aspect_ratio);
    h.decimation_seconds += t0.seconds();
    if (c.n_faces() == 0 || static_cast<double>(c.n_vertices()) > 0.9 * static_cast<double>(n)) {
      break;  // the decimater is stuck (boundary / fold-over limits)
    }
    t0.restart();
    h.prolongation.prolongations.push_back(
        projection_prolongation(*current, c, options.search_neighbours, options.threads));
    h.projection_seconds += t0.seconds();
    h.level_vertices.push_back(static_cast<int>(c.n_vertices()));
    h.coarse.push_back(std::move(c));
    current = &h.coarse.back();
  }
  return h;
}

std::unique_ptr<solvers::LinearSolver> make_geometric_multigrid(
    const MeshHierarchy& hierarchy, const std::vector<int>& free,
    const solvers::LinearSolverOptions& options, const solvers::MultigridOptions& mg) {
  solvers::MultigridHierarchy h = free.empty()
                                      ? hierarchy.prolongation
                                      : solvers::restrict_hierarchy(hierarchy.prolongation, free);
  return std::make_unique<solvers::MultigridSolver>(options, mg, std::move(h));
}

void register_geometric_multigrid(const std::string& name, const MeshHierarchy& hierarchy,
                                  const std::vector<int>& free,
                                  const solvers::MultigridOptions& mg) {
  solvers::MultigridHierarchy h = free.empty()
                                      ? hierarchy.prolongation
                                      : solvers::restrict_hierarchy(hierarchy.prolongation, free);
  solvers::register_linear_solver(
      name, [h = std::move(h), mg](const solvers::LinearSolverOptions& o) {
        return std::make_unique<solvers::MultigridSolver>(o, mg, h);
      });
}

}  // namespace blend
