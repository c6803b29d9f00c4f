#include "libblend/pipeline/mapping.h"

#include <limits>
#include <string>

#include "libblend/core/errors.h"
#include "libblend/core/spatial.h"

namespace blend {

MapResult map_barycentric(const Eigen::Ref<const MatX2>& uv, const Eigen::Ref<const MatX2>& region_uv,
                          const Eigen::Ref<const MatX3i>& F, const Eigen::Ref<const MatX3>& region_xyz,
                          const MapOptions& options) {
  if (region_uv.rows() != region_xyz.rows())
    throw InvalidInput("map: region UV has " + std::to_string(region_uv.rows()) +
                       " vertices, region positions " + std::to_string(region_xyz.rows()));
  if (!uv.allFinite() || !region_uv.allFinite() || !region_xyz.allFinite())
    throw InvalidInput("map: non-finite UV or positions");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= region_uv.rows()))
    throw InvalidInput("map: region face index out of range");
  const TriangleLocator2 locator(region_uv, F);
  const double diag = region_uv.rows() > 0
                          ? (region_uv.colwise().maxCoeff() - region_uv.colwise().minCoeff()).norm()
                          : 0.0;
  const double tol = options.tolerance * diag;
  MapResult r;
  const auto n = uv.rows();
  r.positions.resize(n, 3);
  r.bary.resize(n, 3);
  r.face.assign(static_cast<size_t>(n), -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto loc = locator.locate(uv.row(i).transpose(), tol);
    if (loc.face < 0) {
      r.outside.push_back(static_cast<int>(i));
      r.positions.row(i).setConstant(std::numeric_limits<double>::quiet_NaN());
      r.bary.row(i).setZero();
      continue;
    }
    r.face[static_cast<size_t>(i)] = loc.face;
    r.bary.row(i) = loc.bary.transpose();
    r.positions.row(i) = loc.bary[0] * region_xyz.row(F(loc.face, 0)) +
                         loc.bary[1] * region_xyz.row(F(loc.face, 1)) +
                         loc.bary[2] * region_xyz.row(F(loc.face, 2));
  }
  return r;
}

void require_complete(const MapResult& result) {
  if (result.complete()) return;
  throw InvalidInput(std::to_string(result.outside.size()) +
                     " thin-plate vertices fall outside the base region (e.g. vertex " +
                     std::to_string(result.outside.front()) +
                     "); grow the region (more rings or a larger geodesic margin)");
}

}  // namespace blend
