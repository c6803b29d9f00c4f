// Figure drivers of the merging variants and the example cases (paper §3.3
// "Stitching vs Morphing", §4): figures 15 (stitching), 16 (morphing), 19
// (cage segmentation), 20 (cages blended), 21 (noise texture).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <algorithm>
#include <cmath>

#include "experiments/figures_support.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/merge/morph.h"
#include "libblend/merge/stitch.h"
#include "libblend/analysis/quality.h"
#include "libblend/pipeline/segment.h"

namespace blend::cli::figures {

namespace {

void quality_rows(KeyValues& kv, const std::string& p, const QualityReport& q) {
  kv.add(p + "vertices", q.vertices)
      .add(p + "faces", q.faces)
      .add(p + "min_angle_deg", q.min_angle_deg)
      .add(p + "mean_angle_deg", q.mean_angle_deg)
      .add(p + "share_below_10deg", q.share_below_10deg)
      .add(p + "share_above_150deg", q.share_above_150deg)
      .add(p + "aspect_p50", q.aspect_p50)
      .add(p + "aspect_p90", q.aspect_p90)
      .add(p + "aspect_max", q.aspect_max)
      .add(p + "degenerate_faces", q.degenerate_faces)
      .add(p + "flipped_faces", q.flipped_faces)
      .add(p + "non_manifold_edges", q.non_manifold_edges)
      .add(p + "non_manifold_vertices", q.non_manifold_vertices)
      .add(p + "boundary_loops", q.boundary_loops)
      .add(p + "genus", q.genus)
      .add(p + "components", q.components)
      .add(p + "self_intersections", q.self_intersections);
}

TransferOptions arap_options(Context& ctx, PatchKind k) { return ctx.transfer_options(k, "arap"); }

const Eigen::Vector3d kTopView(-0.35, -0.6, 1.0);

}  // namespace

// Figure 15: a flat bump patch stitched into a coarse plane (low-quality base
// on purpose, as in the paper): the gap triangulated by a constrained
// Delaunay triangulation in UV.
void fig15_stitch(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::plane);
  synth::PlaneOptions po{.size_x = 2.0, .size_y = 2.0, .nx = 17, .ny = 17};
  const Mesh base = synth::plane(po);
  const StitchOptions so;
  rec.options = {{"patch", s.description["patch"]},
                 {"placement", s.description["placement"]},
                 {"base", {{"kind", "plane"}, {"size", 2.0}, {"nx", po.nx}, {"ny", po.ny}}},
                 {"method", "arap"},
                 {"stitch", {{"band", so.band}, {"relax_iterations", so.relax_iterations},
                             {"relax_step", so.relax_step}}}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  log("    transfer bumps onto a coarse plane (" + std::to_string(base.n_vertices()) + " vertices)");
  const TransferResult tr = transfer(s.patch.mesh, base, {}, arap_options(ctx, PatchKind::bumps));
  const StitchResult st = stitch(base, tr, so);
  const QualityReport q = mesh_quality(st.mesh);
  // Faces: patch (all three vertices from P′), base (none), gap (mixed).
  std::vector<std::uint8_t> from_patch(st.mesh.n_vertices(), 0);
  for (int v : st.patch_vertex) from_patch[static_cast<size_t>(v)] = 1;
  const MatX3i F = faces(st.mesh);
  std::vector<io::Rgb> fc(static_cast<size_t>(F.rows()));
  std::vector<int> gap;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = from_patch[F(f, 0)] + from_patch[F(f, 1)] + from_patch[F(f, 2)];
    fc[static_cast<size_t>(f)] = n == 3 ? kPatchGrey : (n == 0 ? kBaseBlue : kFitGold);
    if (n != 0 && n != 3) gap.push_back(static_cast<int>(f));
  }
  KeyValues kv;
  kv.add("base_vertices", static_cast<int>(base.n_vertices()))
      .add("patch_vertices", static_cast<int>(s.patch.mesh.n_vertices()))
      .add("base_faces_removed", st.base_faces_removed)
      .add("gap_triangles", st.gap_triangles)
      .add("hole_boundary_vertices", st.hole_boundary_vertices)
      .add("patch_boundary_vertices", st.patch_boundary_vertices);
  quality_rows(kv, "stitched_", q);
  if (!gap.empty()) {
    const QualityReport g = mesh_quality(submesh(st.mesh, gap));
    kv.add("gap_min_angle_deg", g.min_angle_deg)
        .add("gap_share_below_10deg", g.share_below_10deg)
        .add("gap_aspect_max", g.aspect_max);
  }
  kv.write(rec.dir / "fig15_stitch.csv");
  write_mesh(rec, base, "base.ply");
  write_mesh(rec, st.mesh, "stitched.ply");
  // The patch without edges (it is much finer), base and gap as wireframe.
  std::vector<int> patch_faces, other_faces;
  std::vector<io::Rgb> other_colors;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (fc[static_cast<size_t>(f)] == kPatchGrey) {
      patch_faces.push_back(static_cast<int>(f));
    } else {
      other_faces.push_back(static_cast<int>(f));
      other_colors.push_back(fc[static_cast<size_t>(f)]);
    }
  }
  const Mesh pm = submesh(st.mesh, patch_faces), om = submesh(st.mesh, other_faces);
  const io::RenderItem a = solid(pm, kPatchGrey);
  const io::RenderItem b = face_item(om, other_colors, true);
  const Eigen::Vector3d c = s.frame.origin;
  write_png(rec, "fig15_stitch",
            {panel(ctx, {a, b}, view_from({0, 0, 1}),
                   PanelText{"patch stitched into the base", "grey: P'; wireframe: the base"}),
             panel(ctx, {a, b}, view_at(kTopView, c, 1.2 * s.patch_size),
                   PanelText{"close-up of the seam", "the gap filled by constrained Delaunay"})});
}

// Figure 16: a coarse cylinder morphed onto the wrapped bump patch, without
// and with local refinement to the patch's resolution.
void fig16_morph(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::cylinder);
  synth::CylinderOptions co{.radius = 0.6, .height = 2.4, .n_around = 40, .n_along = 21};
  const Mesh base = synth::cylinder(co);
  rec.options = {{"patch", s.description["patch"]},
                 {"placement", s.description["placement"]},
                 {"base", {{"kind", "cylinder"}, {"radius", co.radius}, {"height", co.height},
                           {"n_around", co.n_around}, {"n_along", co.n_along}}},
                 {"method", "arap"},
                 {"refine_edge", "0 (none) and refine_edge_for(transfer, 1.0)"}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  log("    transfer bumps onto a coarse cylinder (" + std::to_string(base.n_vertices()) +
      " vertices)");
  const TransferResult tr = transfer(s.patch.mesh, base, {}, arap_options(ctx, PatchKind::bumps));
  const MorphResult plain = morph(base, tr);
  const double edge = refine_edge_for(tr, 1.0);
  const MorphResult fine = morph(base, tr, MorphOptions{.refine_edge = edge});
  Csv csv({"variant", "refine_edge", "vertices", "faces", "vertices_added", "moved",
           "footprint_faces", "flipped_faces", "patch_to_mesh", "mesh_to_patch", "rms",
           "feature_height", "hausdorff_over_height", "min_angle_deg"});
  for (const auto* m : {&plain, &fine}) {
    const MorphDeviation d = morph_deviation(base, tr, *m);
    const QualityReport q = mesh_quality(m->mesh, {.self_intersections = false});
    csv.add({m == &plain ? "coarse" : "refined", cell(m == &plain ? 0.0 : edge),
             cell(static_cast<int>(m->mesh.n_vertices())), cell(static_cast<int>(m->mesh.n_faces())),
             cell(m->vertices_added), cell(static_cast<int>(m->moved.size())),
             cell(m->footprint_faces), cell(m->flipped_faces), cell(d.patch_to_mesh),
             cell(d.mesh_to_patch), cell(d.rms), cell(d.feature_height), cell(d.relative()),
             cell(q.min_angle_deg)});
  }
  csv.write(rec.dir / "fig16_morph.csv");
  write_mesh(rec, base, "base.ply");
  write_mesh(rec, tr.blended, "blended.ply");
  write_mesh(rec, plain.mesh, "morphed.ply");
  write_mesh(rec, fine.mesh, "morphed-refined.ply");
  const io::View v = view_at({1.0, -0.3, 0.35}, s.frame.origin, 1.1 * s.patch_size);
  const Mesh shown = lifted(tr.blended, 0.004 * s.patch_size);
  const io::RenderItem wire = solid(shown, kFitGold);
  const io::RenderItem b0 = solid(base, kBaseBlue, true);
  const io::RenderItem m0 = solid(plain.mesh, kBaseBlue, true);
  const io::RenderItem m1 = solid(fine.mesh, kBaseBlue, !ctx.quick());
  write_png(rec, "fig16_morph",
            {panel(ctx, {b0, wire}, v, PanelText{"coarse base and P'", "gold: the blended patch"}),
             panel(ctx, {m0}, v, PanelText{"morphed", "the base's vertices moved onto P'"}),
             panel(ctx, {m1}, v,
                   PanelText{"refined, then morphed", "edges split to the patch's resolution"})});
}

// Figure 19: the cage patch and its segmentation map (with the ground truth).
void fig19_cage_segmentation(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::cages, BaseKind::plane);
  const Mesh& P = s.patch.mesh;
  const SegmentOptions so;
  const SegmentResult seg = segment(P, so);
  rec.options = {{"segment", {{"threshold", so.threshold}, {"lambda", so.lambda}}},
                 {"scene", s.description}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  const MaskScore m = mask_score(seg.is_feature, s.patch.feature_mask);
  KeyValues kv;
  kv.add("vertices", static_cast<int>(P.n_vertices()))
      .add("cages", static_cast<int>(s.patch.features.size()))
      .add("feature_components", static_cast<int>(seg.components.size()))
      .add("feature_vertices", m.predicted)
      .add("truth_feature_vertices", m.truth)
      .add("iou", m.iou)
      .add("precision", m.precision)
      .add("recall", m.recall);
  kv.write(rec.dir / "fig19_cage_segmentation.csv");
  write_mesh(rec, colored(P, mask_colors(seg.is_feature)), "segmentation.ply");
  write_mesh(rec, colored(P, mask_colors(s.patch.feature_mask)), "truth.ply");
  const io::View v = view_from({-0.5, -1.0, 0.8});
  const io::RenderItem a = vertex_item(P, mask_colors(seg.is_feature));
  const io::RenderItem b = vertex_item(P, mask_colors(s.patch.feature_mask));
  write_png(rec, "fig19_cage_segmentation",
            {panel(ctx, {a}, v, PanelText{"segmentation", "IoU " + num(m.iou) + " with the truth"}),
             panel(ctx, {b}, v, PanelText{"ground truth", "the cages' footprints and walls"})});
}

// Figure 20: the cages blended onto a cylinder, ARAP and biharmonic.
void fig20_cage_blend(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::cages, BaseKind::cylinder);
  const MethodRun& ar = ctx.run(PatchKind::cages, BaseKind::cylinder, "arap");
  const MethodRun& bh = ctx.run(PatchKind::cages, BaseKind::cylinder, "biharmonic");
  rec.options = {{"scene", s.description}, {"methods", {"arap", "biharmonic"}}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  KeyValues kv;
  add_metrics(kv, "arap_", ar);
  add_metrics(kv, "biharmonic_", bh);
  kv.write(rec.dir / "fig20_cage_blend.csv");
  write_mesh(rec, s.patch.mesh, "patch.ply");
  write_mesh(rec, ar.result.blended, "blended-arap.ply");
  write_mesh(rec, bh.result.blended, "blended-biharmonic.ply");
  const io::View v = view_at({1.0, -0.45, 0.45}, s.frame.origin, 1.1 * s.patch_size);
  std::vector<io::Image> panels;
  for (const MethodRun* r : {&ar, &bh}) {
    const Mesh shown = lifted(r->result.blended, 0.004 * s.patch_size);
    const io::RenderItem it = vertex_item(shown, mask_colors(r->result.segmentation.is_feature));
    const io::RenderItem base = solid(s.base, kBaseBlue);
    panels.push_back(panel(ctx, {base, it}, v,
                           PanelText{r->method, "shape error RMS " + num(r->metrics.shape_rms) +
                                                    ", tilt max " +
                                                    num(r->metrics.tilt_change_max) + " deg"}));
  }
  write_png(rec, "fig20_cage_blend", panels);
}

// Figure 21: a patch covered by noise texture blended onto a cylinder.
void fig21_noise(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::noise, BaseKind::cylinder);
  const MethodRun& ar = ctx.run(PatchKind::noise, BaseKind::cylinder, "arap");
  rec.options = {{"scene", s.description}, {"method", "arap"}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  const MaskScore m = mask_score(ar.result.segmentation.is_feature, s.patch.feature_mask);
  KeyValues kv;
  kv.add("vertices", static_cast<int>(s.patch.mesh.n_vertices()))
      .add("feature_vertices", m.predicted)
      .add("truth_feature_vertices", m.truth)
      .add("iou", m.iou)
      .add("precision", m.precision)
      .add("recall", m.recall)
      .add("boundary_blend_applied", ar.result.reconstruction.blend.applied)
      .add("boundary_blend_max_removed", ar.result.reconstruction.blend.max_removed);
  add_metrics(kv, "arap_", ar);
  kv.write(rec.dir / "fig21_noise.csv");
  const auto colors = mask_colors(ar.result.segmentation.is_feature);
  write_mesh(rec, colored(s.patch.mesh, colors), "patch.ply");
  write_mesh(rec, ar.result.blended, "blended.ply");
  const io::RenderItem p = vertex_item(s.patch.mesh, colors);
  const Mesh shown = lifted(ar.result.blended, 0.004 * s.patch_size);
  const io::RenderItem b = solid(shown, kPatchGrey);
  const io::RenderItem base = solid(s.base, kBaseBlue);
  const io::View v = view_at({1.0, -0.45, 0.45}, s.frame.origin, 1.1 * s.patch_size);
  write_png(rec, "fig21_noise",
            {panel(ctx, {base, p}, v,
                   PanelText{"noise patch over the base", "red: segmented as features"}),
             panel(ctx, {base, b}, v,
                   PanelText{"result P' (arap)", "shape error RMS " + num(ar.metrics.shape_rms)})});
}

}  // namespace blend::cli::figures
