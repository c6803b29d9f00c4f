// Figure drivers of the pipeline's building blocks (paper §2–3.1, §3.3):
// figures 3/8 (thin-plate), 4 (biharmonic deformation), 5 (biharmonic vs
// ARAP), 7 (score and segmentation), 14 (one bump's tilt).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>

#include "experiments/figures_support.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/segment.h"
#include "libblend/pipeline/thinplate.h"
#include "libblend/core/topology.h"
#include "solvers/deform/biharmonic.h"

namespace blend::cli::figures {

namespace {

std::vector<double> column(const Eigen::Ref<const MatX3>& X, int c, double offset = 0.0) {
  std::vector<double> v(static_cast<size_t>(X.rows()));
  for (Eigen::Index i = 0; i < X.rows(); ++i) v[static_cast<size_t>(i)] = X(i, c) - offset;
  return v;
}

const Eigen::Vector3d kPatchView(-0.55, -1.0, 0.9);

}  // namespace

// Figures 3 and 8: P → one implicit smoothing step S → thin-plate 𝒫.
void fig03_thinplate(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::plane);
  const Mesh& P = s.patch.mesh;
  const double z0 = s.frame.origin.z();  // the flat support's height
  const SegmentResult seg = segment(P);
  const ThinPlateResult tp = thin_plate(P, seg);
  rec.options = {{"segment", {{"lambda", SegmentOptions{}.lambda},
                              {"threshold", SegmentOptions{}.threshold}}},
                 {"thin_plate", "biharmonic, Voronoi mass, cholmod"},
                 {"scene", s.description}};
  rec.seeds["patch"] = s.description["patch"]["seed"];

  const auto XP = points(P);
  const MatX3& XT = tp.positions;
  const double amplitude = s.description["patch"]["amplitude"].get<double>();
  double max_h = 0, max_s = 0, max_t = 0, sum_t2 = 0, max_change = 0;
  for (Eigen::Index i = 0; i < XP.rows(); ++i) {
    max_h = std::max(max_h, std::abs(XP(i, 2) - z0));
    max_s = std::max(max_s, std::abs(seg.smoothed(i, 2) - z0));
    const double t = std::abs(XT(i, 2) - z0);
    max_t = std::max(max_t, t);
    sum_t2 += t * t;
    max_change = std::max(max_change, (XT.row(i) - XP.row(i)).norm());
  }
  KeyValues kv;
  kv.add("vertices", static_cast<int>(P.n_vertices()))
      .add("feature_vertices", static_cast<int>(seg.feature.size()))
      .add("feature_components", static_cast<int>(seg.components.size()))
      .add("bump_amplitude", amplitude)
      .add("patch_max_height", max_h)
      .add("smoothed_max_height", max_s)
      .add("thinplate_max_distance_to_support", max_t)
      .add("thinplate_rms_distance_to_support", std::sqrt(sum_t2 / static_cast<double>(XP.rows())))
      .add("thinplate_max_distance_over_amplitude", max_t / amplitude)
      .add("thinplate_max_change", max_change)
      .add("thinplate_relative_residual", tp.diagnostics.relative_residual);
  kv.write(rec.dir / "fig03_thinplate.csv");

  const Mesh S = with_points(P, seg.smoothed);
  const auto hP = column(XP, 2, z0), hS = column(seg.smoothed, 2, z0), hT = column(XT, 2, z0);
  write_mesh(rec, P, "patch.ply", &hP, "height");
  write_mesh(rec, S, "smoothed.ply", &hS, "height");
  write_mesh(rec, tp.mesh, "thinplate.ply", &hT, "height");

  const io::View v = view_from(kPatchView);
  std::vector<io::Image> panels;
  const char* titles[] = {"patch P", "one smoothing step S", "thin-plate"};
  char plate[96];
  std::snprintf(plate, sizeof plate, "max height %.2f%% of the bumps'", 100.0 * max_t / amplitude);
  const std::string captions[] = {"bumps of height " + num(amplitude),
                                  "the features shrink but stay", plate};
  int k = 0;
  for (const auto* item : {&hP, &hS, &hT}) {
    const Mesh& m = item == &hP ? P : (item == &hS ? S : tp.mesh);
    const io::RenderItem it = scalar_item(m, *item);
    panels.push_back(panel(ctx, {it}, v, "viridis", true, 0.0, amplitude,
                           PanelText{titles[k], captions[k], "height above the support"}));
    ++k;
  }
  write_png(rec, "fig03_thinplate", panels);
}

// Figure 4: biharmonic deformation of a flat disk whose centre vertex is
// lifted, boundary held.
void fig04_biharmonic(Context& ctx, FigureRecord& rec) {
  synth::BumpOptions o;
  o.patch.shape = synth::PatchShape::disk;
  o.patch.size = 1.0;
  o.patch.resolution = ctx.quick() ? 21 : 41;
  o.count = 0;  // a flat disk
  const synth::Patch disk = synth::bump_patch(o);
  const int K = o.patch.resolution / 2;
  const double ring_step = o.patch.size / (2.0 * K);
  const double lift = 0.25 * o.patch.size;
  const Mesh& M = disk.mesh;
  const auto loops = boundary_loops(M);
  std::vector<int> constrained = {0};  // the centre vertex
  for (const auto& l : loops)
    for (int v : l) constrained.push_back(v);
  solvers::RowMatX3 targets(static_cast<Eigen::Index>(constrained.size()), 3);
  const auto X = points(M);
  for (size_t k = 0; k < constrained.size(); ++k)
    targets.row(static_cast<Eigen::Index>(k)) = X.row(constrained[k]);
  targets(0, 2) += lift;
  const solvers::RowMatX3 V0 = X;
  const auto r = solvers::biharmonic_deform(V0, faces(M), constrained, targets);
  rec.options = {{"disk", {{"size", o.patch.size}, {"resolution", o.patch.resolution},
                           {"rings", K}, {"vertices", M.n_vertices()}}},
                 {"centre_lift", lift},
                 {"constrained", "centre vertex + boundary loop (held)"},
                 {"operator", "Q = L M^-1 L, Voronoi mass, cholmod"}};

  // Statistics per ring (ring k at radius k·size/(2K)).
  std::vector<double> sum(K + 1, 0.0), lo(K + 1, 1e300), hi(K + 1, -1e300), rad(K + 1, 0.0);
  std::vector<int> count(K + 1, 0);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const int k = static_cast<int>(std::lround(disk.uv.row(i).norm() / ring_step));
    const double dz = r.displacements(i, 2);
    sum[k] += dz;
    lo[k] = std::min(lo[k], dz);
    hi[k] = std::max(hi[k], dz);
    rad[k] = k * ring_step;
    ++count[k];
  }
  Csv csv({"ring", "radius", "vertices", "mean_dz", "min_dz", "max_dz"});
  for (int k = 0; k <= K; ++k)
    csv.add({cell(k), cell(rad[k]), cell(count[k]), cell(sum[k] / count[k]), cell(lo[k]),
             cell(hi[k])});
  csv.write(rec.dir / "fig04_biharmonic.csv");
  KeyValues kv;
  kv.add("target_dz", lift)
      .add("centre_dz", r.displacements(0, 2))
      .add("max_abs_tangential_displacement",
           r.displacements.leftCols<2>().cwiseAbs().maxCoeff())
      .add("relative_residual", r.relative_residual);
  kv.write(rec.dir / "summary.csv");

  const Mesh D = with_points(M, r.positions);
  const auto dz = column(r.displacements, 2);
  write_mesh(rec, M, "rest.ply");
  write_mesh(rec, D, "deformed.ply", &dz, "dz");
  const io::View v = view_from({-0.6, -1.0, 0.55});
  const io::RenderItem rest = solid(M, kPatchGrey, true);
  const io::RenderItem def = scalar_item(D, dz, true);
  write_png(rec, "fig04_biharmonic",
            {panel(ctx, {rest}, view_from({-0.6, -1.0, 0.55}),
                   PanelText{"rest mesh", "the centre vertex is to be lifted by " + num(lift)}),
             panel(ctx, {def}, v, "viridis", true, 0.0, lift,
                   PanelText{"biharmonic deformation", "a smooth bell, C1 at the fixed ring",
                             "vertical displacement dz"})});
}

// Figure 5: the same bump patch reconstructed on a cylinder by biharmonic
// deformation and by ARAP.
void fig05_arap_vs_biharmonic(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::cylinder);
  const MethodRun& bh = ctx.run(PatchKind::bumps, BaseKind::cylinder, "biharmonic");
  const MethodRun& ar = ctx.run(PatchKind::bumps, BaseKind::cylinder, "arap");
  rec.options = {{"scene", s.description}, {"methods", {"biharmonic", "arap"}}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  Csv csv({"method", "tilt_change_max_deg", "tilt_change_mean_deg", "shape_rms", "shape_max",
           "rigid_residual_max", "arap_energy_per_area", "flipped_faces"});
  for (const MethodRun* r : {&bh, &ar})
    csv.add({r->method, cell(r->metrics.tilt_change_max), cell(r->metrics.tilt_change_mean),
             cell(r->metrics.shape_rms), cell(r->metrics.shape_max),
             cell(r->metrics.rigid_residual_max), cell(r->arap_energy),
             cell(r->result.reconstruction.flipped_faces)});
  csv.write(rec.dir / "fig05_arap_vs_biharmonic.csv");
  write_mesh(rec, bh.result.blended, "blended-biharmonic.ply");
  write_mesh(rec, ar.result.blended, "blended-arap.ply");
  write_mesh(rec, ar.result.fit.fitted, "fitted.ply");
  write_mesh(rec, s.patch.mesh, "patch.ply");

  // Exactly along the cylinder's axis: the patch's arc and every bump's
  // profile lie in the image plane, so an upright bump points away from the
  // axis and a tilted one leans along the arc. The third panel draws both
  // results over each other.
  // Turned about the axis (for display only) so that the patch's normal
  // points up in the image and the arc lies across it.
  const Eigen::Vector3d n = s.frame.R.col(2);
  const double turn = M_PI / 2 - std::atan2(n.y(), n.x());
  const Eigen::Matrix3d R = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto upright = [&](const Mesh& m) {
    MatX3 X = points(m) * R.transpose();
    return with_points(m, X);
  };
  const Mesh bh_full = upright(bh.result.blended), ar_full = upright(ar.result.blended);
  // Close on the bump the biharmonic deformation tilts most.
  int apex = -1;
  double most = -1.0;
  for (const auto& comp : bh.metrics.components)
    if (comp.has_axis && comp.tilt_change > most) most = comp.tilt_change, apex = comp.apex;
  const Eigen::Vector3d c =
      apex >= 0 ? Eigen::Vector3d(points(ar_full).row(apex).transpose()) : R * s.frame.origin;
  // A thin slice across the axis through that apex: one bump's profile,
  // not the outline of every bump along the axis.
  const double half = 2.5 * s.patch_size / (patch_resolution(ctx) - 1);
  const auto slice = [&](const Mesh& m) {
    const auto X = points(m);
    const MatX3i F = faces(m);
    std::vector<int> keep;
    const auto near = [&](int i) { return std::abs(X(i, 2) - c.z()) < half; };
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      if (near(F(f, 0)) && near(F(f, 1)) && near(F(f, 2))) keep.push_back(int(f));
    std::vector<int> map;
    return submesh(m, keep, &map);
  };
  const Mesh bh_mesh = slice(bh_full), ar_mesh = slice(ar_full);
  const io::View v = view_at({0.0, 0.0, 1.0}, c, 0.4 * s.patch_size);
  std::vector<io::Image> panels;
  const auto caption = [](const MethodRun& r) {
    char text[96];
    std::snprintf(text, sizeof text, "tilt change max %.1f deg, shape error RMS %.3f",
                  r.metrics.tilt_change_max, r.metrics.shape_rms);
    return std::string(text);
  };
  for (const auto& [r, m] : {std::pair{&bh, &bh_mesh}, std::pair{&ar, &ar_mesh}}) {
    const io::RenderItem it = solid(*m, r == &ar ? io::Rgb{60, 110, 200} : io::Rgb{230, 140, 40});
    panels.push_back(panel(ctx, {it}, v, PanelText{r->method, caption(*r)}));
  }
  io::RenderItem a = solid(ar_mesh, {60, 110, 200});
  io::RenderItem b = solid(bh_mesh, {230, 140, 40});
  // The bump's axis ends: its foot on the fitted thin-plate (black) and its
  // apex in each result (blue, orange).
  std::vector<io::RenderItem> items = {b, a};
  std::vector<Mesh> dots;
  for (const auto& comp : bh.metrics.components)
    if (comp.has_axis && comp.apex == apex && comp.foot >= 0) {
      const Mesh fitted = upright(ar.result.fit.fitted);
      const double r = 0.006 * s.patch_size;
      const Eigen::Vector3d foot = points(fitted).row(comp.foot).transpose();
      dots.push_back(markers({foot}, 2 * r));
      // Each result's axis, foot to apex, as a dotted line.
      for (const Mesh* m : {&ar_full, &bh_full}) {
        const Eigen::Vector3d top = points(*m).row(apex).transpose();
        std::vector<Eigen::Vector3d> line;
        for (int k = 1; k <= 14; ++k) line.push_back(foot + (k / 14.0) * (top - foot));
        dots.push_back(markers(line, r));
      }
    }
  const io::Rgb dot_colors[] = {{20, 20, 20}, {30, 60, 160}, {200, 100, 0}};
  for (std::size_t k = 0; k < dots.size(); ++k) {
    io::RenderItem d = solid(dots[k], dot_colors[k]);
    d.in_front = true;
    items.push_back(d);
  }
  panels.push_back(panel(ctx, items, v,
                         PanelText{"both: arap (blue), biharmonic (orange)",
                                   "a slice through one bump; lines: its axis, foot to apex"}));
  write_png(rec, "fig05_arap_vs_biharmonic", panels);
}

// Figure 7: the score R and the segmentation map (with the ground truth).
void fig07_segmentation(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::plane);
  const Mesh& P = s.patch.mesh;
  const SegmentOptions so;
  const SegmentResult seg = segment(P, so);
  rec.options = {{"segment", {{"lambda", so.lambda}, {"threshold", so.threshold},
                              {"combine", "max"}, {"rotation", "face-min"}}},
                 {"scene", s.description}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  const MaskScore m = mask_score(seg.is_feature, s.patch.feature_mask);
  const auto& q = seg.diagnostics.score_quantiles;
  KeyValues kv;
  kv.add("threshold", so.threshold)
      .add("vertices", static_cast<int>(P.n_vertices()))
      .add("feature_vertices", m.predicted)
      .add("truth_feature_vertices", m.truth)
      .add("feature_components", static_cast<int>(seg.components.size()))
      .add("truth_features", static_cast<int>(s.patch.features.size()))
      .add("iou", m.iou)
      .add("precision", m.precision)
      .add("recall", m.recall)
      .add("score_q0", q[0])
      .add("score_q50", q[1])
      .add("score_q90", q[2])
      .add("score_q99", q[3])
      .add("score_q100", q[4]);
  kv.write(rec.dir / "fig07_segmentation.csv");
  write_mesh(rec, P, "score.ply", &seg.score, "score");
  write_mesh(rec, colored(P, mask_colors(seg.is_feature)), "segmentation.ply");
  const io::View v = view_from({0.0, -0.35, 1.0});
  const io::RenderItem score = scalar_item(P, seg.score);
  const io::RenderItem segm = vertex_item(P, mask_colors(seg.is_feature, {245, 235, 200},
                                                               {70, 70, 90}));
  const io::RenderItem truth = vertex_item(P, mask_colors(s.patch.feature_mask,
                                                                {245, 235, 200}, {70, 70, 90}));
  write_png(rec, "fig07_segmentation",
            {panel(ctx, {score}, v, "magma", true, 0.0, 1.0,
                   PanelText{"score R", "max of displacement and rotation", "R"}),
             panel(ctx, {segm}, v,
                   PanelText{"segmentation", std::to_string(m.predicted) + " feature vertices"}),
             panel(ctx, {truth}, v,
                   PanelText{"ground truth (2% of the peak)", "IoU " + num(m.iou) + " with the segmentation"})});
}

namespace {

// Local frame of the thin-plate X (with P's faces) at vertex `foot`: the
// angle-weighted normal and the projection of the edge to `toward`.
Eigen::Matrix3d local_frame(const Mesh& P, const Eigen::Ref<const MatX3>& X, int foot, int toward) {
  const Mesh m = with_points(P, X);
  const MatX3 N = vertex_normals(m);
  const Eigen::Vector3d n = N.row(foot).transpose().normalized();
  Eigen::Vector3d t = (X.row(toward) - X.row(foot)).transpose();
  t = (t - t.dot(n) * n).normalized();
  Eigen::Matrix3d F;
  F.col(0) = t;
  F.col(1) = n.cross(t);
  F.col(2) = n;
  return F;
}

}  // namespace

// Figure 14: one bump before, after ARAP and after biharmonic, each in the
// local frame of its (fitted) thin-plate at the bump's foot.
void fig14_tilt(Context& ctx, FigureRecord& rec) {
  const Scene& s = ctx.scene(PatchKind::bumps, BaseKind::cylinder);
  const MethodRun& bh = ctx.run(PatchKind::bumps, BaseKind::cylinder, "biharmonic");
  const MethodRun& ar = ctx.run(PatchKind::bumps, BaseKind::cylinder, "arap");
  const auto& comps = bh.result.segmentation.components;
  if (comps.empty()) throw InvalidInput("fig14: the segmentation found no bump");
  // The bump with an upright axis whose biharmonic tilt change is largest
  // (a component without one has no tilt to show, docs/metrics.md).
  const auto& bc = bh.metrics.components;
  size_t shown = comps.size();
  for (size_t c = 0; c < comps.size(); ++c)
    if (bc[c].has_axis && (shown == comps.size() || bc[c].tilt_change > bc[shown].tilt_change))
      shown = c;
  if (shown == comps.size()) throw InvalidInput("fig14: no bump has an upright axis");
  rec.options = {{"scene", s.description}, {"shown_component", shown},
                 {"rule", "largest biharmonic tilt change among the components with an axis"}};
  rec.seeds["patch"] = s.description["patch"]["seed"];
  Csv csv({"component", "vertices", "height", "arap_tilt_change_deg", "biharmonic_tilt_change_deg",
           "arap_shape_rms", "biharmonic_shape_rms", "shown"});
  for (size_t c = 0; c < comps.size(); ++c) {
    const auto& a = ar.metrics.components[c];
    const auto& b = bh.metrics.components[c];
    csv.add({cell(static_cast<int>(c)), cell(a.vertices), cell(b.height), cell(a.tilt_change),
             cell(b.tilt_change), cell(a.shape_rms), cell(b.shape_rms), cell(c == shown)});
  }
  csv.write(rec.dir / "fig14_tilt.csv");

  const Mesh& P = s.patch.mesh;
  const int foot = bh.metrics.components[shown].foot;
  // The bump's body (where it stands above 2% of its peak: the whole split's
  // component runs far down the tails, which would make the picture mostly
  // tail) and one ring around it.
  std::vector<int> body;
  {
    const auto& h = bh.result.segmentation.height;
    double peak = 0.0;
    for (int v : comps[shown].vertices)
      if (static_cast<size_t>(v) < h.size()) peak = std::max(peak, h[static_cast<size_t>(v)]);
    for (int v : comps[shown].vertices)
      if (static_cast<size_t>(v) >= h.size() || h[static_cast<size_t>(v)] >= 0.02 * peak) body.push_back(v);
  }
  std::vector<int> verts = k_ring(P, body, 1);
  std::vector<std::uint8_t> in(P.n_vertices(), 0);
  for (int v : verts) in[static_cast<size_t>(v)] = 1;
  const MatX3i F = faces(P);
  std::vector<int> fsel;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (in[F(f, 0)] && in[F(f, 1)] && in[F(f, 2)]) fsel.push_back(static_cast<int>(f));
  std::vector<int> vmap;
  const Mesh local = submesh(P, fsel, &vmap);
  // A neighbour of the foot fixes the tangent direction in both frames.
  int toward = -1;
  for (const auto h : P.voh_range(P.vertex_handle(static_cast<unsigned>(foot)))) {
    toward = P.to_vertex_handle(h).idx();
    break;
  }
  const MatX3& T0 = bh.result.thin_plate.positions;
  const MatX3 T1 = points(ar.result.fit.fitted);  // same 𝒫′ for both methods
  const Eigen::Matrix3d F0 = local_frame(P, T0, foot, toward);
  const Eigen::Matrix3d F1 = local_frame(P, T1, foot, toward);
  auto in_frame = [&](const Eigen::Ref<const MatX3>& X, const Eigen::Ref<const MatX3>& T,
                      const Eigen::Matrix3d& Fr) {
    MatX3 Y(static_cast<Eigen::Index>(vmap.size()), 3);
    for (size_t i = 0; i < vmap.size(); ++i)
      Y.row(static_cast<Eigen::Index>(i)) = (X.row(vmap[i]) - T.row(foot)) * Fr;
    return with_points(local, Y);
  };
  const Mesh before = in_frame(points(P), T0, F0);
  const Mesh after_arap = in_frame(points(ar.result.blended), T1, F1);
  const Mesh after_bh = in_frame(points(bh.result.blended), T1, F1);
  write_mesh(rec, before, "bump-original.ply");
  write_mesh(rec, after_arap, "bump-arap.ply");
  write_mesh(rec, after_bh, "bump-biharmonic.ply");

  // View from the side, across the biharmonic lean.
  const auto Yb = points(after_bh);
  int apex = 0;
  Yb.col(2).maxCoeff(&apex);
  Eigen::Vector2d lean = Yb.row(apex).head<2>().transpose();
  if (lean.norm() < 1e-12) lean = Eigen::Vector2d(1, 0);
  lean.normalize();
  const Eigen::Vector3d dir(-lean.y(), lean.x(), 0.25);
  const auto Y0 = points(before);
  const double ext = 1.1 * (Y0.colwise().maxCoeff() - Y0.colwise().minCoeff()).head<2>().maxCoeff();
  const Eigen::Vector3d centre(0, 0, 0.5 * Y0.col(2).maxCoeff());
  const io::View v = view_at(dir, centre, ext);
  // The image exaggerates heights 3× (the meshes are written unscaled).
  constexpr double kExaggeration = 3.0;
  rec.options["image_height_exaggeration"] = kExaggeration;
  io::View ve = v;
  ve.center.z() *= kExaggeration;
  std::vector<io::Image> panels;
  const std::string titles[] = {"original", "arap", "biharmonic"};
  const std::string captions[] = {
      "the bump on its thin-plate's frame",
      "tilt max " + num(ar.metrics.tilt_change_max) + " deg, shape RMS " + num(ar.metrics.shape_rms),
      "tilt max " + num(bh.metrics.tilt_change_max) + " deg, shape RMS " + num(bh.metrics.shape_rms)};
  int k = 0;
  for (const Mesh* m : {&before, &after_arap, &after_bh}) {
    MatX3 Y = points(*m);
    Y.col(2) *= kExaggeration;
    const Mesh shown = with_points(*m, Y);
    const io::RenderItem it = solid(shown, kPatchGrey, !ctx.quick());
    panels.push_back(panel(ctx, {it}, ve, PanelText{titles[k], captions[k] + " (heights x3)"}));
    ++k;
  }
  write_png(rec, "fig14_tilt", panels);
}

}  // namespace blend::cli::figures
