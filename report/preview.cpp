#include "report/preview.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "libblend/core/errors.h"

namespace blend::report {

namespace {

struct Clustering {
  std::vector<std::uint32_t> cluster;  ///< per vertex
  int clusters = 0;
  int faces = 0;  ///< triangles with three distinct clusters
};

Clustering cluster(const ConstPointsMap& P, const MatX3i& F, const Eigen::Vector3d& lo, double cell) {
  Clustering c;
  c.cluster.resize(std::size_t(P.rows()));
  std::unordered_map<std::uint64_t, std::uint32_t> ids;
  ids.reserve(std::size_t(P.rows()) / 4 + 16);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const auto q = [&](int k) {
      return std::uint64_t(std::max(0.0, std::floor((P(i, k) - lo[k]) / cell))) & 0x1fffff;
    };
    const std::uint64_t key = q(0) | (q(1) << 21) | (q(2) << 42);
    const auto [it, added] = ids.emplace(key, std::uint32_t(ids.size()));
    c.cluster[std::size_t(i)] = it->second;
  }
  c.clusters = int(ids.size());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const auto a = c.cluster[std::size_t(F(f, 0))], b = c.cluster[std::size_t(F(f, 1))],
               d = c.cluster[std::size_t(F(f, 2))];
    c.faces += (a != b && b != d && a != d) ? 1 : 0;
  }
  return c;
}

}  // namespace

PreviewMesh make_preview(const Mesh& mesh, const std::vector<io::Rgb>* colors, int max_faces) {
  if (max_faces < 1) throw InvalidInput("preview: max_faces must be >= 1, got " + std::to_string(max_faces));
  if (colors && colors->size() != mesh.n_vertices())
    throw InvalidInput("preview: " + std::to_string(colors->size()) + " colours for " +
                       std::to_string(mesh.n_vertices()) + " vertices");
  const ConstPointsMap P = points(mesh);
  const MatX3i F = faces(mesh);
  PreviewMesh out;
  out.source_vertices = int(P.rows());
  out.source_faces = int(F.rows());
  if (F.rows() <= max_faces) {
    out.positions.resize(std::size_t(P.size()));
    for (Eigen::Index i = 0; i < P.rows(); ++i)
      for (int k = 0; k < 3; ++k) out.positions[std::size_t(3 * i + k)] = float(P(i, k));
    out.indices.assign(F.data(), F.data() + F.size());
    if (colors)
      for (const auto& c : *colors) out.colors.insert(out.colors.end(), {c.r, c.g, c.b});
    return out;
  }
  const Eigen::Vector3d lo = P.colwise().minCoeff().transpose();
  const double diag = (P.colwise().maxCoeff() - P.colwise().minCoeff()).norm();
  // Cells of about the size that leaves max_faces triangles on a fair
  // surface mesh (faces ≈ 2 · area / cell², area ≈ faces · mean triangle),
  // then doubled until the count fits.
  double cell = std::max(diag * 1e-6, diag / std::sqrt(double(max_faces)) / 2.0);
  Clustering c = cluster(P, F, lo, cell);
  for (int k = 0; k < 40 && c.faces > max_faces; ++k) {
    cell *= 1.25;
    c = cluster(P, F, lo, cell);
  }
  out.decimated = true;
  out.cell = cell;
  std::vector<double> sum(std::size_t(3 * c.clusters), 0.0), rgb;
  std::vector<int> count(std::size_t(c.clusters), 0);
  if (colors) rgb.assign(std::size_t(3 * c.clusters), 0.0);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const std::size_t id = c.cluster[std::size_t(i)];
    for (int k = 0; k < 3; ++k) sum[3 * id + k] += P(i, k);
    if (colors) {
      const auto& col = (*colors)[std::size_t(i)];
      rgb[3 * id] += col.r, rgb[3 * id + 1] += col.g, rgb[3 * id + 2] += col.b;
    }
    ++count[id];
  }
  out.positions.resize(sum.size());
  for (std::size_t id = 0; id < count.size(); ++id)
    for (int k = 0; k < 3; ++k) {
      out.positions[3 * id + k] = float(sum[3 * id + k] / count[id]);
      if (colors)
        out.colors.push_back(std::uint8_t(std::lround(rgb[3 * id + k] / count[id])));
    }
  out.indices.reserve(std::size_t(3 * c.faces));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const auto a = c.cluster[std::size_t(F(f, 0))], b = c.cluster[std::size_t(F(f, 1))],
               d = c.cluster[std::size_t(F(f, 2))];
    if (a != b && b != d && a != d) out.indices.insert(out.indices.end(), {a, b, d});
  }
  return out;
}

}  // namespace blend::report
