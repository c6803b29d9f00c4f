// Figure drivers of the fitting stages and the blade examples (paper §3.2,
// §3.3, §4): figures 9 (references), 10 (region), 11 (UV maps), 12 (aligned
// maps and fitted thin-plate), 13 (reconstruction), 17 (bumps onto the
// blade's leading edge), 18 (scratches onto it). All use the bump (or
// scratch) patch placed just off the blade's leading edge at mid-span.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <algorithm>
#include <cmath>
#include <map>

#include "experiments/figures_support.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/parameterize.h"
#include "libblend/pipeline/placement.h"

namespace blend::cli::figures {

namespace {

// Camera for the blade scenes: oblique, from the leading edge's normal
// turned towards the suction side (the patch's v wraps around the nose) and
// along the span, framed on the patch.
io::View blade_view(const Scene& s, double zoom = 1.6) {
  const Eigen::Vector3d n = s.frame.R.col(2), u = s.frame.R.col(0), v = s.frame.R.col(1);
  return view_at(n + 0.5 * u + 1.1 * v, s.frame.origin, zoom * s.patch_size);
}

// Display offset of meshes lying on the base.
double lift(const Scene& s) { return 0.004 * s.patch_size; }

// The blade near the patch (faces within 0.6 patch sizes of the anchor), so
// that views along the span are not hidden by the rest of the blade.
const Mesh& blade_slab(const Scene& s) {
  static std::map<const Scene*, Mesh> cache;
  auto it = cache.find(&s);
  if (it != cache.end()) return it->second;
  const MatX3i F = faces(s.base);
  const auto X = points(s.base);
  std::vector<int> keep;
  // Whole faces between two sections (all three vertices in the band): the
  // cut runs along the sections instead of zig-zagging through their quads.
  const auto in_band = [&](int v) {
    return std::abs(X(v, 2) - s.frame.origin.z()) < 0.6 * s.patch_size;
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (in_band(F(f, 0)) && in_band(F(f, 1)) && in_band(F(f, 2))) keep.push_back(static_cast<int>(f));
  return cache.emplace(&s, submesh(s.base, keep)).first->second;
}

io::RenderItem base_item(const Scene& s) { return solid(blade_slab(s), kBaseBlue); }

void uv_rows(KeyValues& kv, const std::string& p, const ParameterizeResult& r) {
  const auto& d = r.distortion;
  kv.add(p + "iterations", r.report.iterations)
      .add(p + "flipped", d.flipped)
      .add(p + "area_distortion_max", d.area_max)
      .add(p + "area_distortion_mean", d.area_mean)
      .add(p + "conformal_max", d.conformal_max)
      .add(p + "conformal_mean", d.conformal_mean)
      .add(p + "angle_error_deg_max", d.angle_error_deg_max)
      .add(p + "angle_error_deg_mean", d.angle_error_deg_mean)
      .add(p + "symmetric_dirichlet", d.symmetric_dirichlet)
      .add(p + "edge_length_error_max", d.edge_length_error_max);
}

void describe(FigureRecord& rec, const Scene& s, const std::string& method) {
  rec.options = {{"scene", s.description}, {"method", method},
                 {"references", "automatic: 20 closest thin-plate/base vertex pairs"}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
}

}  // namespace

// Figure 9: the placement references m(i), closest thin-plate/base pairs.
void fig09_references(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::blade);
  const MethodRun& r = ctx.run(PatchKind::bumps, BaseKind::blade, "arap");
  describe(rec, s, "arap");
  const auto& refs = r.result.fit.references;
  const auto T = points(r.result.thin_plate.mesh);
  Csv csv({"reference", "patch_vertex", "base_vertex", "distance"});
  std::vector<Eigen::Vector3d> pp, bp;
  for (size_t k = 0; k < refs.size(); ++k) {
    const Eigen::Vector3d a = T.row(refs[k].patch_vertex).transpose();
    const Eigen::Vector3d b = reference_point(s.base, refs[k]);
    pp.push_back(a);
    bp.push_back(b);
    csv.add({cell(static_cast<int>(k)), cell(refs[k].patch_vertex), cell(refs[k].base_vertex),
             cell((a - b).norm())});
  }
  csv.write(rec.dir / "fig09_references.csv");
  const double mr = 0.012 * s.patch_size;
  const Mesh mp = markers(pp, mr), mb = markers(bp, mr);
  write_mesh(rec, r.result.thin_plate.mesh, "thinplate.ply");
  write_mesh(rec, s.base, "base.ply");
  write_mesh(rec, mp, "references-patch.ply");
  write_mesh(rec, mb, "references-base.ply");
  const io::RenderItem tp = solid(r.result.thin_plate.mesh, kPatchGrey);
  const io::RenderItem red = solid(mp, kFeatureRed);
  const io::RenderItem green = solid(mb, kGreen);
  const Eigen::Vector3d n = s.frame.R.col(2);
  write_png(rec, "fig09_references",
            {panel(ctx, {base_item(s), tp, red, green}, blade_view(s, 4.0),
                   PanelText{"placement references", std::to_string(pp.size()) +
                                                         " pairs: patch (red), base (green)"}),
             panel(ctx, {base_item(s), tp, red, green},
                   view_at(n + 0.2 * s.frame.R.col(0) + 1.5 * s.frame.R.col(1), s.frame.origin,
                           0.9 * s.patch_size),
                   PanelText{"close-up", "each red point over its green base point"})});
}

// Figure 10: the thin-plate and the base region cut for the blend.
void fig10_region(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::blade);
  const MethodRun& r = ctx.run(PatchKind::bumps, BaseKind::blade, "arap");
  describe(rec, s, "arap");
  const auto& fit = r.result.fit;
  const Region& g = fit.region;
  KeyValues kv;
  kv.add("base_vertices", static_cast<int>(s.base.n_vertices()))
      .add("region_vertices", static_cast<int>(g.mesh.n_vertices()))
      .add("region_faces", static_cast<int>(g.mesh.n_faces()))
      .add("region_growths", fit.region_growths)
      .add("region_radius", fit.region_radius)
      .add("holes_filled", g.holes_filled)
      .add("bowties_fixed", g.bowties_fixed)
      .add("seeds_excluded", g.seeds_excluded)
      .add("touches_base_boundary", g.touches_base_boundary);
  kv.write(rec.dir / "fig10_region.csv");
  write_mesh(rec, g.mesh, "region.ply");
  std::vector<io::Rgb> fc(s.base.n_faces(), kBaseBlue);
  for (int f : g.base_face) fc[static_cast<size_t>(f)] = kFitGold;
  const io::RenderItem base = face_item(s.base, fc);
  const io::RenderItem tp = solid(r.result.thin_plate.mesh, kPatchGrey);
  write_png(rec, "fig10_region",
            {panel(ctx, {base, tp}, blade_view(s, 2.2),
                   PanelText{"thin-plate over the base", "gold: the base region"}),
             panel(ctx, {base}, blade_view(s, 2.2),
                   PanelText{"base region", std::to_string(g.mesh.n_vertices()) +
                                                " vertices, a disk"})});
}

// Figure 11: the thin-plate and its planarisation 𝒫_uv (checkerboard of
// the UV coordinates on both).
void fig11_uv_maps(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::blade);
  const MethodRun& r = ctx.run(PatchKind::bumps, BaseKind::blade, "arap");
  describe(rec, s, "arap");
  const auto& fit = r.result.fit;
  KeyValues kv;
  uv_rows(kv, "thinplate_", fit.patch_uv);
  uv_rows(kv, "region_", fit.region_uv);
  kv.write(rec.dir / "fig11_uv_maps.csv");
  const Mesh& T = r.result.thin_plate.mesh;
  const Mesh uv = flat_uv_mesh(T, fit.patch_uv.uv);
  const Mesh ruv = flat_uv_mesh(fit.region.mesh, fit.region_uv.uv);
  write_mesh(rec, uv, "thinplate-uv.ply");
  write_mesh(rec, ruv, "region-uv.ply");
  const double cellsz = s.patch_size / 8.0;
  const auto chk = checker_faces(T, fit.patch_uv.uv, cellsz);
  const io::RenderItem t3 = face_item(T, chk);
  const io::RenderItem t2 = face_item(uv, chk, !ctx.quick());
  const io::RenderItem r2 = solid(ruv, kBaseBlue, true);
  write_png(rec, "fig11_uv_maps",
            {panel(ctx, {t3}, blade_view(s, 1.3),
                   PanelText{"thin-plate", "checkerboard of its UV coordinates"}),
             panel(ctx, {t2}, view_from({0, 0, 1}),
                   PanelText{"its ARAP planarisation", "squares stay squares: near isometric"}),
             panel(ctx, {r2}, view_from({0, 0, 1}),
                   PanelText{"base region's planarisation", "wireframe"})});
}

// Figure 12: planar base B_uv (wireframe) with the aligned 𝒫′_uv, and the
// fitted thin-plate 𝒫′ on the base.
void fig12_fitted(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::blade);
  const MethodRun& r = ctx.run(PatchKind::bumps, BaseKind::blade, "arap");
  describe(rec, s, "arap");
  const auto& fit = r.result.fit;
  KeyValues kv;
  kv.add("references", static_cast<int>(fit.references.size()))
      .add("align_angle_deg", fit.alignment.angle * 180.0 / M_PI)
      .add("align_rms", fit.alignment.rms)
      .add("align_max_residual", fit.alignment.max_residual)
      .add("outside_vertices", static_cast<int>(fit.map.outside.size()))
      .add("region_growths", fit.region_growths)
      .add("patch_flipped", fit.patch_flipped)
      .add("fitted_base_distance_rms_rel", r.metrics.base.rms_relative)
      .add("fitted_base_distance_max_rel", r.metrics.base.max_relative)
      .add("edge_ratio_p05", r.metrics.stretch.edge_ratio[1])
      .add("edge_ratio_p95", r.metrics.stretch.edge_ratio[3])
      .add("support_flipped_faces", r.metrics.stretch.flipped_faces);
  kv.write(rec.dir / "fig12_fitted.csv");
  const Mesh& T = r.result.thin_plate.mesh;
  Mesh auv = flat_uv_mesh(T, fit.aligned_uv);
  points(auv).col(2).setConstant(1e-3 * s.patch_size);  // above the base's UV map
  const Mesh ruv = flat_uv_mesh(fit.region.mesh, fit.region_uv.uv);
  write_mesh(rec, auv, "aligned-uv.ply");
  write_mesh(rec, ruv, "region-uv.ply");
  write_mesh(rec, fit.fitted, "fitted.ply");
  const auto chk = checker_faces(T, fit.patch_uv.uv, s.patch_size / 8.0);
  const io::RenderItem a = face_item(auv, chk);
  const io::RenderItem b = solid(ruv, {235, 235, 240}, true);
  const Mesh shown = lifted(fit.fitted, lift(s));
  const io::RenderItem f = face_item(shown, chk);
  write_png(rec, "fig12_fitted",
            {panel(ctx, {a, b}, view_from({0, 0, 1}),
                   PanelText{"aligned UV maps", "thin-plate (checker) on the base region"}),
             panel(ctx, {base_item(s), f}, blade_view(s, 1.6),
                   PanelText{"fitted thin-plate", "mapped onto the base through the UV maps"})});
}

// Figure 13: the segmentation map on P and on the fitted 𝒫′, and P′.
void fig13_reconstruction(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::blade);
  const MethodRun& r = ctx.run(PatchKind::bumps, BaseKind::blade, "arap");
  describe(rec, s, "arap");
  KeyValues kv;
  add_metrics(kv, "arap_", r);
  kv.write(rec.dir / "fig13_reconstruction.csv");
  Csv comps({"component", "vertices", "height", "tilt_change_deg", "shape_rms", "shape_max",
             "rigid_residual"});
  for (size_t c = 0; c < r.metrics.components.size(); ++c) {
    const auto& k = r.metrics.components[c];
    comps.add({cell(static_cast<int>(c)), cell(k.vertices), cell(k.height), cell(k.tilt_change),
               cell(k.shape_rms), cell(k.shape_max), cell(k.rigid_residual)});
  }
  comps.write(rec.dir / "components.csv");
  const auto colors = mask_colors(r.result.segmentation.is_feature);
  write_mesh(rec, colored(r.result.blended, colors), "blended.ply");
  write_mesh(rec, colored(r.result.fit.fitted, colors), "fitted.ply");
  write_mesh(rec, colored(s.patch.mesh, colors), "patch.ply");
  const Mesh fitted = lifted(r.result.fit.fitted, lift(s));
  const Mesh blended = lifted(r.result.blended, lift(s));
  const io::RenderItem p = vertex_item(s.patch.mesh, colors);
  const io::RenderItem f = vertex_item(fitted, colors);
  const io::RenderItem b = vertex_item(blended, colors);
  write_png(rec, "fig13_reconstruction",
            {panel(ctx, {base_item(s), p, f}, blade_view(s, 1.8),
                   PanelText{"segmentation on P and the fit", "red: features, on P and on the fitted thin-plate"}),
             panel(ctx, {base_item(s), b}, blade_view(s, 1.6),
                   PanelText{"result P' (arap)", "shape error RMS " + num(r.metrics.shape_rms)})});
}

namespace {

// Figures 17 and 18: (a) patch and base, (b) thin-plate mapped, (c) P′.
void blade_example(Context& ctx, FigureRecord& rec, PatchKind kind, const std::string& name) {
  const Scene& s = ctx.scene(kind, BaseKind::blade);
  const MethodRun& ar = ctx.run(kind, BaseKind::blade, "arap");
  const MethodRun& bh = ctx.run(kind, BaseKind::blade, "biharmonic");
  describe(rec, s, "arap");
  KeyValues kv;
  kv.add("patch_vertices", static_cast<int>(s.patch.mesh.n_vertices()))
      .add("base_vertices", static_cast<int>(s.base.n_vertices()))
      .add("feature_vertices", static_cast<int>(ar.result.segmentation.feature.size()))
      .add("truth_iou", mask_score(ar.result.segmentation.is_feature, s.patch.feature_mask).iou)
      .add("region_vertices", static_cast<int>(ar.result.fit.region.mesh.n_vertices()));
  add_metrics(kv, "arap_", ar);
  add_metrics(kv, "biharmonic_", bh);
  kv.write(rec.dir / (name + ".csv"));
  const auto colors = mask_colors(ar.result.segmentation.is_feature);
  write_mesh(rec, s.base, "base.ply");
  write_mesh(rec, s.patch.mesh, "patch.ply");
  write_mesh(rec, ar.result.fit.fitted, "fitted.ply");
  write_mesh(rec, ar.result.blended, "blended-arap.ply");
  write_mesh(rec, bh.result.blended, "blended-biharmonic.ply");
  const Mesh fitted = lifted(ar.result.fit.fitted, lift(s));
  const Mesh blended = lifted(ar.result.blended, lift(s));
  const io::RenderItem p = vertex_item(s.patch.mesh, colors);
  io::RenderItem f = solid(fitted, kFitGold);
  io::RenderItem b = vertex_item(blended, colors);
  // Over the base even where the detail dips into it (a scratch's groove).
  f.in_front = b.in_front = true;
  // (b) and (c) face the leading edge, where the patch wraps around the nose.
  const Eigen::Vector3d n = s.frame.R.col(2), v = s.frame.R.col(1);
  const io::View nose = view_at(n + 0.35 * v, s.frame.origin, 1.35 * s.patch_size);
  char caption[128];
  std::snprintf(caption, sizeof caption, "shape error RMS %.4f (biharmonic %.4f)",
                ar.metrics.shape_rms, bh.metrics.shape_rms);
  write_png(rec, name,
            {panel(ctx, {base_item(s), p}, blade_view(s, 1.8),
                   PanelText{"patch over the blade", "red: its feature vertices"}),
             panel(ctx, {base_item(s), f}, nose,
                   PanelText{"fitted thin-plate", "mapped onto the leading edge"}),
             panel(ctx, {base_item(s), b}, nose, PanelText{"result P' (arap)", caption})});
}

}  // namespace

void fig17_blade_bumps(Context& ctx, FigureRecord& rec) {
  blade_example(ctx, rec, PatchKind::bumps, "fig17_blade_bumps");
}

void fig18_blade_scratches(Context& ctx, FigureRecord& rec) {
  blade_example(ctx, rec, PatchKind::scratches, "fig18_blade_scratches");
}

}  // namespace blend::cli::figures
