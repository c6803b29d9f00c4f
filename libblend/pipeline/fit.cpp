#include "libblend/pipeline/fit.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/spatial.h"
#include "libblend/core/validate.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {

// Re-throws e with the stage name in front, keeping its type.
template <typename Fn>
auto in_stage(const std::string& stage, Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const InvalidInput& e) {
    throw InvalidInput(stage + ": " + e.what());
  } catch (const TopologyError& e) {
    throw TopologyError(stage + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError(stage + ": " + e.what());
  }
}

// UV of a reference's base point in the region's UV map.
Eigen::Vector2d region_uv_of(const Reference& ref, const Mesh& base, const Region& region,
                             const MatX2& uv, const std::vector<int>& local) {
  if (ref.base_vertex >= 0) {
    const int l = local[ref.base_vertex];
    if (l < 0) throw InvalidInput("reference base vertex " + std::to_string(ref.base_vertex) +
                                  " is not in the region");
    return uv.row(l).transpose();
  }
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  int k = 0;
  for (auto v : base.fv_range(FH(ref.base_face))) {
    const int l = local[v.idx()];
    if (l < 0) throw InvalidInput("reference base face " + std::to_string(ref.base_face) +
                                  " is not in the region");
    p += ref.bary[k++] * uv.row(l).transpose();
  }
  (void)region;
  return p;
}

}  // namespace

Mesh reversed_faces(const Mesh& mesh) {
  MatX3i F = faces(mesh);
  F.col(1).swap(F.col(2));
  return make_mesh(points(mesh), F);
}

FitResult fit_thin_plate(const Mesh& thin_plate, const Mesh& base, std::vector<Reference> refs,
                         const FitOptions& options) {
  const Timer t_total;
  FitResult r;
  in_stage("base", [&] { require_valid(validate(base), "base"); });

  // 3. Placement.
  Timer t0;
  in_stage("placement", [&] {
    if (refs.empty()) {
      refs = auto_references(thin_plate, base, options.auto_references);
      r.auto_references = true;
    }
    check_references(refs, thin_plate, base);
  });
  r.references = refs;
  // Orientation of the patch relative to the base at the references (area-
  // weighted normals of the touched vertices only: the base may be large).
  {
    auto normal_at = [](const Mesh& m, int v) {
      const auto X = points(m);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (auto f : m.vf_range(VH(v))) {
        Eigen::Vector3d p[3];
        int k = 0;
        for (auto w : m.fv_range(f)) p[k++] = X.row(w.idx()).transpose();
        n += (p[1] - p[0]).cross(p[2] - p[0]);
      }
      return n.normalized();
    };
    double cos_sum = 0.0;
    for (const auto& ref : refs) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      if (ref.base_vertex >= 0) {
        n = normal_at(base, ref.base_vertex);
      } else {
        int k = 0;
        for (auto v : base.fv_range(FH(ref.base_face))) n += ref.bary[k++] * normal_at(base, v.idx());
      }
      cos_sum += normal_at(thin_plate, ref.patch_vertex).dot(n.normalized());
    }
    r.patch_flipped = cos_sum < 0;
  }
  const Mesh plate = r.patch_flipped ? reversed_faces(thin_plate) : thin_plate;
  const std::vector<int> seeds = reference_seeds(base, refs);
  r.seconds.placement = t0.seconds();

  // 5a. Flatten the thin-plate (once).
  t0.restart();
  {
    ParameterizeOptions po = options.parameterize;
    po.arap.init = options.patch_init;
    po.what = "patch";
    r.patch_uv = in_stage("parameterize (patch)", [&] { return parameterize(plate, po); });
  }
  r.seconds.parameterize_patch = t0.seconds();
  MatX2 src(static_cast<Eigen::Index>(refs.size()), 2);
  for (size_t i = 0; i < refs.size(); ++i)
    src.row(static_cast<Eigen::Index>(i)) = r.patch_uv.uv.row(refs[i].patch_vertex);

  // Region size.
  // Geodesic: each reference covers the thin-plate vertices nearest to it;
  // its base seeds get (1 + margin) × the farthest of those as radius, plus
  // the gap between the reference's patch vertex and its base point.
  RegionOptions ro = options.region;
  std::vector<int> region_seeds = seeds;
  if (ro.method == RegionMethod::Geodesic && options.footprint_region) {
    const PointTree tree(points(base));
    const auto P = points(plate);
    for (Eigen::Index i = 0; i < P.rows(); ++i)
      region_seeds.push_back(tree.nearest(P.row(i).transpose()).index);
    std::sort(region_seeds.begin(), region_seeds.end());
    region_seeds.erase(std::unique(region_seeds.begin(), region_seeds.end()), region_seeds.end());
    ro.radius = options.footprint_margin * bounding_box_diagonal(plate);
    ro.seed_radius.assign(region_seeds.size(), ro.radius);
  } else if (ro.method == RegionMethod::Geodesic) {
    std::vector<int> sources;
    for (const auto& ref : refs) sources.push_back(ref.patch_vertex);
    std::vector<int> nearest;
    const auto d = edge_geodesic_distance(plate, sources, 0.0, nullptr, &nearest);
    std::vector<double> extent(refs.size(), 0.0);
    for (size_t v = 0; v < d.size(); ++v)
      if (nearest[v] >= 0) extent[nearest[v]] = std::max(extent[nearest[v]], d[v]);
    const double floor = 1e-3 * bounding_box_diagonal(plate);
    std::vector<double> seed_radius(seeds.size(), 0.0);
    for (size_t k = 0; k < refs.size(); ++k) {
      const double gap = (points(plate).row(refs[k].patch_vertex).transpose() -
                          reference_point(base, refs[k]))
                             .norm();
      const double rad = (1.0 + options.geodesic_margin) * std::max(extent[k], floor) + gap;
      for (int s : reference_seeds(base, {refs[k]})) {
        const auto at = std::lower_bound(seeds.begin(), seeds.end(), s) - seeds.begin();
        seed_radius[static_cast<size_t>(at)] = std::max(seed_radius[static_cast<size_t>(at)], rad);
      }
    }
    ro.seed_radius = seed_radius;
    ro.radius = *std::max_element(seed_radius.begin(), seed_radius.end());
  }

  for (int attempt = 0;; ++attempt) {
    // 4. Region.
    t0.restart();
    r.region = in_stage("region", [&] { return extract_region(base, region_seeds, ro); });
    r.region_radius = ro.radius;
    r.region_rings = ro.rings;
    r.seconds.region += t0.seconds();
    auto grow = [&] {
      ++r.region_growths;
      if (ro.method == RegionMethod::Geodesic) {
        ro.radius *= options.grow_factor;
        for (auto& x : ro.seed_radius) x *= options.grow_factor;
      } else
        ro.rings = std::max(ro.rings + 1,
                            static_cast<int>(std::ceil(ro.rings * options.grow_factor)));
    };
    if (r.region.seeds_excluded > 0) {
      if (attempt >= options.max_growths)
        throw TopologyError("region: " + std::to_string(r.region.seeds_excluded) +
                            " reference base vertices are not connected to the others within "
                            "the region; grow the region or check the references");
      grow();
      continue;
    }

    // 5b. Flatten the region.
    t0.restart();
    {
      ParameterizeOptions po = options.parameterize;
      po.what = "base region";
      r.region_uv = in_stage("parameterize (base region)", [&] { return parameterize(r.region.mesh, po); });
    }
    r.seconds.parameterize_region += t0.seconds();

    // 6. Align.
    t0.restart();
    std::vector<int> local(base.n_vertices(), -1);
    for (size_t i = 0; i < r.region.base_vertex.size(); ++i)
      local[r.region.base_vertex[i]] = static_cast<int>(i);
    MatX2 dst(src.rows(), 2);
    in_stage("align", [&] {
      for (size_t i = 0; i < refs.size(); ++i)
        dst.row(static_cast<Eigen::Index>(i)) =
            region_uv_of(refs[i], base, r.region, r.region_uv.uv, local).transpose();
      if (options.align_method == AlignMethod::Procrustes) {
        const auto p = solvers::procrustes_2d(src, dst);
        r.alignment = {};
        r.alignment.transform = p.transform;
        r.alignment.angle = p.angle;
        r.alignment.rms = p.rms;
        r.alignment.max_residual = p.max_residual;
        r.alignment.spread = p.spread;
        r.alignment.converged = true;
        r.alignment.message = "procrustes (closed form)";
      } else {
        solvers::AlignOptions ao = options.align;
        if (ao.model == solvers::AlignModel::warp && ao.warp_box.isEmpty()) {
          const auto& uv = r.patch_uv.uv;
          ao.warp_box = Eigen::AlignedBox2d(uv.colwise().minCoeff().transpose(),
                                            uv.colwise().maxCoeff().transpose());
        }
        r.alignment = solvers::align_2d(src, dst, {}, ao);
      }
    });
    r.aligned_uv = r.alignment.transform.apply_rows(r.patch_uv.uv);
    r.seconds.align += t0.seconds();

    // 7. Map.
    t0.restart();
    r.map = in_stage("map", [&] {
      return map_barycentric(r.aligned_uv, r.region_uv.uv, faces(r.region.mesh),
                             points(r.region.mesh), options.map);
    });
    r.seconds.map += t0.seconds();
    if (r.map.complete()) break;
    if (attempt >= options.max_growths) {
      in_stage("map", [&] { require_complete(r.map); });
    }
    grow();
  }
  r.fitted = with_points(plate, r.map.positions);
  r.seconds.total = t_total.seconds();
  return r;
}

}  // namespace blend
