#include "libblend/pipeline/fit.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <future>
#include <limits>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/spatial.h"
#include "libblend/core/topology.h"
#include "libblend/core/validate.h"
#include "solvers/common/parallel.h"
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

// Largest UV distance of an outside vertex from the region's vertices (an
// upper bound of its distance from the region, tight for fine regions).
double uv_overhang(const MatX2& aligned, const std::vector<int>& outside, const MatX2& region_uv) {
  MatX3 R = MatX3::Zero(region_uv.rows(), 3);
  R.leftCols(2) = region_uv;
  const PointTree tree(R);
  double worst = 0.0;
  for (int v : outside) {
    const Eigen::Vector3d q(aligned(v, 0), aligned(v, 1), 0.0);
    worst = std::max(worst, std::sqrt(tree.nearest(q).squared_distance));
  }
  return worst;
}

// The patch-UV positions of the references' patch vertices.
MatX2 reference_uv(const std::vector<Reference>& refs, const MatX2& uv) {
  MatX2 src(static_cast<Eigen::Index>(refs.size()), 2);
  for (size_t i = 0; i < refs.size(); ++i)
    src.row(static_cast<Eigen::Index>(i)) = uv.row(refs[i].patch_vertex);
  return src;
}

// Largest patch size that fits the fit's region: the region's inner radius
// about the aligned footprint's centroid over the footprint's outer radius
// about it, times the patch size.
double largest_fitting_size(const FitResult& r, double size) {
  const Eigen::RowVector2d c = r.aligned_uv.colwise().mean();
  double inner = std::numeric_limits<double>::infinity();
  for (const auto& loop : boundary_loops(r.region.mesh))
    for (int v : loop) inner = std::min(inner, (r.region_uv.uv.row(v) - c).norm());
  double outer = 0.0;
  for (Eigen::Index i = 0; i < r.aligned_uv.rows(); ++i)
    outer = std::max(outer, (r.aligned_uv.row(i) - c).norm());
  if (!(outer > 0) || !std::isfinite(inner)) return 0.0;
  return size * std::min(1.0, inner / outer);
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
  // The thin-plate itself, or its copy with the faces reversed.
  const Mesh flipped_plate = r.patch_flipped ? reversed_faces(thin_plate) : Mesh();
  const Mesh& plate = r.patch_flipped ? flipped_plate : thin_plate;
  const std::vector<int> seeds = reference_seeds(base, refs);
  r.seconds.placement = t0.seconds();

  // 5a. Flatten the thin-plate (once). It needs only the thin-plate, so it
  // runs on a thread of its own beside the region's sizing, extraction and
  // flattening; its seconds are its own, overlapping theirs. The alignment
  // waits for it.
  ParameterizeOptions patch_po = options.parameterize;
  patch_po.arap.init = options.patch_init;
  patch_po.arap.energy_tolerance = options.patch_energy_tolerance;
  patch_po.what = "patch";
  double patch_seconds = 0.0;
  std::future<ParameterizeResult> patch_job = std::async(std::launch::async, [&] {
    const Timer tp;
    auto res = in_stage("parameterize (patch)", [&] { return parameterize(plate, patch_po); });
    patch_seconds = tp.seconds();
    return res;
  });
  std::string ceiling_reason;  // why the region stopped growing
  bool have_patch_uv = false;
  MatX2 src;  // the references' thin-plate UV
  auto await_patch_uv = [&] {
    if (have_patch_uv) return;
    have_patch_uv = true;  // the future is consumed, even if get() throws
    r.patch_uv = patch_job.get();
    r.seconds.parameterize_patch = patch_seconds;
    src = reference_uv(refs, r.patch_uv.uv);
    r.reference_spread = solvers::reference_spread(src);
  };
  // An error of the region steps while the flattening runs: the
  // flattening's own error, if it has one, comes first, as when the steps
  // run in order.
  try {
    // Region size.
    // Geodesic: each reference covers the thin-plate vertices nearest to it;
    // its base seeds get (1 + margin) × the farthest of those as radius, plus
    // the gap between the reference's patch vertex and its base point.
    t0.restart();
    RegionOptions ro = options.region;
    std::vector<int> region_seeds = seeds;
    if (ro.method == RegionMethod::Geodesic && options.footprint_region) {
      const PointTree tree(points(base));
      const auto P = points(plate);
      // Independent queries, in fixed blocks on all threads.
      std::vector<int> nearest(static_cast<size_t>(P.rows()));
      constexpr Eigen::Index kBlock = 4096;
      solvers::parallel_blocks(solvers::resolve_threads(0),
                               static_cast<size_t>((P.rows() + kBlock - 1) / kBlock),
                               [&](size_t b) {
                                 const Eigen::Index i0 = static_cast<Eigen::Index>(b) * kBlock;
                                 const Eigen::Index i1 = std::min(P.rows(), i0 + kBlock);
                                 for (Eigen::Index i = i0; i < i1; ++i)
                                   nearest[static_cast<size_t>(i)] =
                                       static_cast<int>(tree.nearest(P.row(i).transpose()).index);
                               });
      region_seeds.insert(region_seeds.end(), nearest.begin(), nearest.end());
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
        const double gap =
            (points(plate).row(refs[k].patch_vertex).transpose() - reference_point(base, refs[k]))
                .norm();
        const double rad = (1.0 + options.geodesic_margin) * std::max(extent[k], floor) + gap;
        for (int s : reference_seeds(base, {refs[k]})) {
          const auto at = std::lower_bound(seeds.begin(), seeds.end(), s) - seeds.begin();
          seed_radius[static_cast<size_t>(at)] =
              std::max(seed_radius[static_cast<size_t>(at)], rad);
        }
      }
      ro.seed_radius = seed_radius;
      ro.radius = *std::max_element(seed_radius.begin(), seed_radius.end());
    }

    r.seconds.region = t0.seconds();  // the region's size
    // Radii (or rings) as scale × the starting ones.
    const RegionOptions start = ro;
    auto set_scale = [&](double scale) {
      ro.radius = start.radius * scale;
      for (size_t i = 0; i < ro.seed_radius.size(); ++i)
        ro.seed_radius[i] = start.seed_radius[i] * scale;
      ro.rings = std::max(1, static_cast<int>(std::ceil(start.rings * scale)));
    };
    const double base_edge = mean_edge_length(base);
    const double reach = ro.method == RegionMethod::Rings ? std::max(1, start.rings) * base_edge
                                                          : std::max(start.radius, 1e-12);
    double scale = 1.0;
    double ceiling = std::numeric_limits<double>::infinity();  // smallest scale known not a disk
    // r.region, region_uv, alignment and map always describe the last region
    // that was mapped: a new region replaces them only once it is mapped.
    bool have_fit = false;
    size_t previous_faces = 0;  // faces of the last mapped region
    auto stop_growing = [&](const std::string& why) {
      ceiling = scale;
      ceiling_reason = why;
    };

    for (int attempt = 0;; ++attempt) {
      // 4. Region.
      t0.restart();
      set_scale(scale);
      bool is_disk = true;
      Region region;
      try {
        region = in_stage("region", [&] { return extract_region(base, region_seeds, ro); });
      } catch (const TopologyError& e) {
        is_disk = false;
        const std::string what = e.what();
        // Radii smaller than the base's edges select no face: grow, that is
        // no limit of the base (extract_region's message for this case).
        if (what.find("no base face") != std::string::npos) {
          r.seconds.region += t0.seconds();
          if (attempt >= options.max_growths) throw;
          ++r.region_growths;
          scale *= 2.0;
          continue;
        }
        stop_growing(what);
      }
      r.seconds.region += t0.seconds();
      if (!is_disk) {
        if (have_fit) break;  // the last disk is the largest there is
        if (r.region_shrinks >= 6)
          throw CannotFit("region: no disk-shaped region of the base holds the references here: " +
                              ceiling_reason,
                          0.0);
        ++r.region_shrinks;
        scale *= 0.75;
        continue;
      }
      // Seeds left out of the kept piece. Footprint seeds of a part the ball
      // wrapped around (the far side of a thin part) are simply dropped; a
      // reference left out is dropped too when the references were automatic
      // and enough remain, else the region grows to join it.
      {
        std::vector<char> in_region(base.n_vertices(), 0);
        for (int v : region.base_vertex) in_region[static_cast<size_t>(v)] = 1;
        std::vector<Reference> kept;
        for (const auto& ref : refs) {
          bool inside = true;
          for (int sd : reference_seeds(base, {ref}))
            inside = inside && in_region[static_cast<size_t>(sd)];
          if (inside) kept.push_back(ref);
        }
        const size_t dropped = refs.size() - kept.size();
        if (dropped > 0 && r.auto_references && kept.size() >= 3 &&
            2 * kept.size() >= refs.size()) {
          r.warnings.push_back("region: " + std::to_string(dropped) +
                               " automatic references on a part of the base not joined to the "
                               "others within the region were dropped");
          await_patch_uv();
          refs = std::move(kept);
          r.references = refs;
          src = reference_uv(refs, r.patch_uv.uv);
          r.reference_spread = solvers::reference_spread(src);
        } else if (dropped > 0) {
          if (attempt >= options.max_growths || scale * options.grow_factor >= ceiling)
            throw CannotFit("region: " + std::to_string(dropped) +
                                " references are not connected to the others within the largest "
                                "disk-shaped region; the patch spans parts of the base that no "
                                "disk joins here (check the references or place it elsewhere)",
                            0.0);
          ++r.region_growths;
          scale *= options.grow_factor;
          continue;
        }
      }

      r.region = std::move(region);
      r.region_radius = ro.radius;
      r.region_rings = ro.rings;

      // 5b. Flatten the region.
      t0.restart();
      {
        ParameterizeOptions po = options.parameterize;
        po.what = "base region";
        r.region_uv =
            in_stage("parameterize (base region)", [&] { return parameterize(r.region.mesh, po); });
      }
      r.seconds.parameterize_region += t0.seconds();

      // 6. Align.
      await_patch_uv();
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
      have_fit = true;
      if (r.map.complete()) break;
      if (r.region.mesh.n_faces() == previous_faces) {
        stop_growing("the region holds all of the base it can reach");
        break;
      }
      previous_faces = r.region.mesh.n_faces();
      if (attempt >= options.max_growths) {
        stop_growing("the most growths (max_growths = " + std::to_string(options.max_growths) +
                     ") were made");
        break;
      }
      // Grow by what is missing: the overhang, as a UV (≈ surface) distance,
      // and at least one base edge, so that every growth adds faces.
      const double overhang = uv_overhang(r.aligned_uv, r.map.outside, r.region_uv.uv);
      double next =
          std::max(scale * options.grow_factor, scale + (1.25 * overhang + base_edge) / reach);
      if (next >= ceiling) next = 0.5 * (scale + ceiling);
      if (next - scale < 0.02 * scale) {
        stop_growing(ceiling_reason.empty() ? "the region cannot grow further" : ceiling_reason);
        break;
      }
      ++r.region_growths;
      scale = next;
    }
  } catch (...) {
    if (!have_patch_uv) {
      have_patch_uv = true;
      patch_job.get();  // rethrows the flattening's error, if it has one
    }
    throw;
  }
  await_patch_uv();
  if (!r.map.complete()) {
    // The largest disk (the last one mapped) does not hold the patch.
    const int n_out = static_cast<int>(r.map.outside.size());
    const double n = static_cast<double>(plate.n_vertices());
    if (n_out <= static_cast<int>(std::floor(options.project_outside * n))) {
      MapOptions snap = options.map;
      const double diag = (r.region_uv.uv.colwise().maxCoeff() - r.region_uv.uv.colwise().minCoeff()).norm();
      snap.tolerance = 1.01 * uv_overhang(r.aligned_uv, r.map.outside, r.region_uv.uv) / diag + options.map.tolerance;
      r.map = map_barycentric(r.aligned_uv, r.region_uv.uv, faces(r.region.mesh),
                              points(r.region.mesh), snap);
      r.projected_outside = n_out;
      r.warnings.push_back("map: " + std::to_string(n_out) + " thin-plate vertices (" +
                           std::to_string(100.0 * n_out / n) +
                           "%) fell outside the largest region and were snapped onto its rim");
    } else {
      const double size = bounding_box_diagonal(plate);
      const double fits = largest_fitting_size(r, size);
      throw CannotFit("region: the patch does not fit on the base here: it is larger than the "
                      "largest disk the base offers around the references (" +
                          std::to_string(n_out) + " of " + std::to_string(plate.n_vertices()) +
                          " thin-plate vertices outside after " +
                          std::to_string(r.region_growths) + " growths; growth stopped because " +
                          ceiling_reason + "); a patch up to about " + std::to_string(fits) +
                          " across (bounding-box diagonal; this one is " + std::to_string(size) +
                          ") would fit, or place it elsewhere",
                      fits);
    }
  }
  r.fitted = with_points(plate, r.map.positions);
  r.seconds.total = t_total.seconds();
  return r;
}

}  // namespace blend
