// Stitching the blended patch into the base: hole under the footprint,
// constrained Delaunay triangulation of the annulus between the two loops
// (CGAL), lift, tangential relaxation. See stitch.h.
#include "libblend/merge/stitch.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/core/spatial.h"
#include "libblend/core/topology.h"
#include "libblend/pipeline/parameterize.h"
#include "libblend/pipeline/region.h"

namespace blend {

namespace {

using Vec2 = Eigen::Vector2d;
using MatX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

// ---- CGAL constrained Delaunay triangulation -------------------------------

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct VertexInfo {
  int id = -1;  ///< index into the gap's vertex list; −1: created by CGAL
};
struct FaceInfo {
  int nesting = -1;  ///< constraint crossings from the outside; −1: not reached
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, K>;
using Fbb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Exact_predicates_tag: crossing constraints are resolved by inserting their
// intersection point (instead of aborting), which we detect and report.
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;

// Flood fill of the triangulation by nesting level: faces reachable from the
// infinite face without crossing a constraint get 0, the next layer 1, ...
void mark_nesting(CDT& cdt) {
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().nesting = -1;
  std::deque<CDT::Face_handle> layer{cdt.infinite_face()};
  int level = 0;
  while (!layer.empty()) {
    std::deque<CDT::Face_handle> next;
    std::deque<CDT::Face_handle> queue;
    for (auto f : layer)
      if (f->info().nesting == -1) {
        f->info().nesting = level;
        queue.push_back(f);
      }
    while (!queue.empty()) {
      const auto f = queue.front();
      queue.pop_front();
      for (int i = 0; i < 3; ++i) {
        const auto g = f->neighbor(i);
        if (g->info().nesting != -1) continue;
        if (cdt.is_constrained(CDT::Edge(f, i))) {
          next.push_back(g);
        } else {
          g->info().nesting = level;
          queue.push_back(g);
        }
      }
    }
    layer = std::move(next);
    ++level;
  }
}

// ---- 2-D geometry ----------------------------------------------------------

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

double signed_area2(const Vec2& a, const Vec2& b, const Vec2& c) { return cross2(b - a, c - a); }

double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = signed_area2(c, d, a), d2 = signed_area2(c, d, b);
  const double d3 = signed_area2(a, b, c), d4 = signed_area2(a, b, d);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 &&
         d4 != 0;
}

double segment_distance(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  if (segments_intersect(a, b, c, d)) return 0.0;
  return std::min({point_segment_distance(a, c, d), point_segment_distance(b, c, d),
                   point_segment_distance(c, a, b), point_segment_distance(d, a, b)});
}

// Even-odd rule.
bool inside_polygon(const Vec2& p, const std::vector<Vec2>& poly) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2 &a = poly[i], &b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

bool inside_triangle(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const double s = signed_area2(a, b, c);
  const double d1 = signed_area2(a, b, p), d2 = signed_area2(b, c, p), d3 = signed_area2(c, a, p);
  return s > 0 ? (d1 >= 0 && d2 >= 0 && d3 >= 0) : (d1 <= 0 && d2 <= 0 && d3 <= 0);
}

struct Box2 {
  Vec2 lo = Vec2::Constant(std::numeric_limits<double>::infinity());
  Vec2 hi = Vec2::Constant(-std::numeric_limits<double>::infinity());
  void add(const Vec2& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool overlaps(const Box2& o, double grow) const {
    return lo.x() <= o.hi.x() + grow && o.lo.x() <= hi.x() + grow && lo.y() <= o.hi.y() + grow &&
           o.lo.y() <= hi.y() + grow;
  }
};

// Whether triangle (a, b, c) comes within `delta` of the filled polygon.
bool triangle_near_polygon(const Vec2& a, const Vec2& b, const Vec2& c,
                           const std::vector<Vec2>& poly, double delta) {
  if (inside_polygon(a, poly) || inside_polygon(b, poly) || inside_polygon(c, poly)) return true;
  Box2 tb;
  tb.add(a);
  tb.add(b);
  tb.add(c);
  const Vec2 t[3] = {a, b, c};
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2 &p = poly[j], &q = poly[i];
    Box2 eb;
    eb.add(p);
    eb.add(q);
    if (!tb.overlaps(eb, delta)) continue;
    if (inside_triangle(p, a, b, c)) return true;
    for (int k = 0; k < 3; ++k)
      if (segment_distance(t[k], t[(k + 1) % 3], p, q) <= delta) return true;
  }
  return false;
}

std::string count(size_t n, const std::string& what) {
  if (n == 1) return "1 " + what;
  // "vertex" → "vertices"; the other nouns take an s.
  const std::string suffix = " vertex";
  if (what.size() >= suffix.size() && what.compare(what.size() - suffix.size(), suffix.size(), suffix) == 0)
    return std::to_string(n) + " " + what.substr(0, what.size() - 2) + "ices";
  return std::to_string(n) + " " + what + "s";
}

// ---- the hole --------------------------------------------------------------

// Grows the removed face set of the region until it is a closed-up disk:
// kept pieces enclosed by removed faces and pinched (bow-tie) hole vertices
// are removed too.
void close_hole(const Mesh& region, std::vector<char>& removed) {
  const int nf = static_cast<int>(region.n_faces());
  for (bool changed = true; changed;) {
    changed = false;
    // Kept pieces that do not touch the region's boundary are enclosed.
    std::vector<int> piece(static_cast<size_t>(nf), -1);
    for (int s = 0; s < nf; ++s) {
      if (removed[static_cast<size_t>(s)] || piece[static_cast<size_t>(s)] >= 0) continue;
      std::vector<int> members{s};
      piece[static_cast<size_t>(s)] = s;
      bool touches = false;
      for (size_t k = 0; k < members.size(); ++k) {
        const FH f = region.face_handle(members[k]);
        for (const auto v : region.fv_range(f)) touches = touches || region.is_boundary(v);
        for (const auto g : region.ff_range(f)) {
          const int gi = g.idx();
          if (removed[static_cast<size_t>(gi)] || piece[static_cast<size_t>(gi)] >= 0) continue;
          piece[static_cast<size_t>(gi)] = s;
          members.push_back(gi);
        }
      }
      if (!touches) {
        for (int m : members) removed[static_cast<size_t>(m)] = 1;
        changed = true;
      }
    }
    // Pinched vertices: removed faces around an interior vertex in several fans.
    for (const auto v : region.vertices()) {
      if (region.is_boundary(v)) continue;
      int transitions = 0, any = 0;
      for (const auto h : region.voh_range(v)) {
        const FH f = region.face_handle(h);
        const FH g = region.face_handle(region.opposite_halfedge_handle(h));
        if (!f.is_valid() || !g.is_valid()) continue;
        const bool rf = removed[static_cast<size_t>(f.idx())],
                   rg = removed[static_cast<size_t>(g.idx())];
        transitions += rf != rg;
        any += rf;
      }
      if (any > 0 && transitions > 2) {
        for (const auto f : region.vf_range(v)) removed[static_cast<size_t>(f.idx())] = 1;
        changed = true;
      }
    }
  }
}

// The boundary loop of the removed faces, as region vertex indices; throws
// when it is not one loop.
std::vector<int> hole_loop(const Mesh& region, const std::vector<char>& removed) {
  std::vector<HH> next_out(region.n_vertices(), HH());
  int boundary_halfedges = 0;
  for (const auto h : region.halfedges()) {
    const FH f = region.face_handle(h);
    const FH g = region.face_handle(region.opposite_halfedge_handle(h));
    if (!f.is_valid() || !removed[static_cast<size_t>(f.idx())]) continue;
    if (g.is_valid() && removed[static_cast<size_t>(g.idx())]) continue;
    const int from = region.from_vertex_handle(h).idx();
    if (next_out[static_cast<size_t>(from)].is_valid())
      throw TopologyError("stitch: the removed base faces meet at vertex " + std::to_string(from) +
                          " of the region in several fans; try a different band");
    next_out[static_cast<size_t>(from)] = h;
    ++boundary_halfedges;
  }
  if (boundary_halfedges == 0)
    throw TopologyError("stitch: the removed base faces have no boundary");
  HH start;
  for (const auto& h : next_out)
    if (h.is_valid()) {
      start = h;
      break;
    }
  std::vector<int> loop;
  HH h = start;
  do {
    loop.push_back(region.from_vertex_handle(h).idx());
    h = next_out[static_cast<size_t>(region.to_vertex_handle(h).idx())];
    if (!h.is_valid() || static_cast<int>(loop.size()) > boundary_halfedges)
      throw TopologyError("stitch: the boundary of the removed base faces is not a closed loop");
  } while (h != start);
  if (static_cast<int>(loop.size()) != boundary_halfedges)
    throw TopologyError("stitch: the removed base faces have several boundary loops (" +
                        std::to_string(boundary_halfedges) +
                        " boundary edges, the first loop has " + std::to_string(loop.size()) +
                        "); the hole under the patch must be a disk — try a different band");
  return loop;
}

// ---- the steps -------------------------------------------------------------

// The UV frame of the stitch: a base region, its UV map and the patch's UV in
// it, then the counter-clockwise copies, the footprint and the hole in it.
struct Frame {
  Region region;
  MatX2 ruv;              ///< region UV as parameterized (the frame of the relaxation's locator)
  MatX2 puv;              ///< patch UV in the region's map
  MatX3i RF;              ///< region faces
  MatX2 R, U;             ///< ruv and puv, mirrored together when `mirrored`
  MatX3i PF;              ///< patch faces, counter-clockwise in U
  bool mirrored = false;  ///< R and U have v negated
  std::vector<Vec2> footprint;  ///< the patch's boundary loop in U
  Box2 fbox;                    ///< bounding box of the footprint
  double diag = 0.0;            ///< diagonal of fbox
  std::vector<char> removed;    ///< per region face: in the hole
};

// The annulus between the hole's boundary loop and the patch's. Gap vertex
// ids: [0, nh) the hole loop, then the patch loop.
struct Gap {
  int nh = 0, npl = 0;
  std::vector<Vec2> uv;                       ///< position in the frame (R, U)
  std::vector<int> merged;                    ///< merged-mesh vertex
  std::vector<std::array<int, 3>> triangles;  ///< gap vertex ids
};

// The merged mesh being built: kept base vertices first, then the patch's.
struct Merged {
  int n_kept = 0;
  MatX3 V;
  std::vector<std::array<int, 3>> F;
};

// Throws InvalidInput for an option out of its range.
void check_options(const StitchOptions& options) {
  if (!(options.band >= 0) || !std::isfinite(options.band))
    throw InvalidInput("stitch: band must be a finite number >= 0 (got " +
                       std::to_string(options.band) + ")");
  if (options.relax_iterations < 0)
    throw InvalidInput("stitch: relax_iterations must be >= 0 (got " +
                       std::to_string(options.relax_iterations) + ")");
  if (!(options.relax_step > 0 && options.relax_step <= 1))
    throw InvalidInput("stitch: relax_step must be in (0, 1] (got " +
                       std::to_string(options.relax_step) + ")");
  if (options.max_region_growths < 0)
    throw InvalidInput("stitch: max_region_growths must be >= 0 (got " +
                       std::to_string(options.max_region_growths) + ")");
}

// Throws InvalidInput unless the base, the blended patch, the fit region and
// the two UV maps belong together and are finite.
void check_inputs(const Mesh& base, const MatX3i& BF, const TransferResult& transfer) {
  const Mesh& patch = transfer.blended;
  const Region& fit_region = transfer.fit.region;
  const MatX2& fit_ruv = transfer.fit.region_uv.uv;
  const MatX2& fit_puv = transfer.fit.aligned_uv;
  const int nb = static_cast<int>(base.n_vertices()), np = static_cast<int>(patch.n_vertices());
  const int fit_nr = static_cast<int>(fit_region.mesh.n_vertices());
  if (nb == 0 || base.n_faces() == 0) throw InvalidInput("stitch: the base has no faces");
  if (np == 0 || patch.n_faces() == 0)
    throw InvalidInput(
        "stitch: the blended patch has no faces (pass the result of "
        "blend::transfer)");
  if (fit_puv.rows() != np)
    throw InvalidInput("stitch: fit.aligned_uv has " + std::to_string(fit_puv.rows()) +
                       " rows but the blended patch has " + std::to_string(np) +
                       " vertices; pass the TransferResult of this patch");
  if (fit_nr == 0 || fit_ruv.rows() != fit_nr ||
      static_cast<int>(fit_region.base_vertex.size()) != fit_nr ||
      fit_region.base_face.size() != fit_region.mesh.n_faces())
    throw InvalidInput("stitch: fit.region and fit.region_uv do not match (" +
                       std::to_string(fit_nr) + " region vertices, " +
                       std::to_string(fit_ruv.rows()) + " UV rows, " +
                       std::to_string(fit_region.base_vertex.size()) +
                       " base-vertex entries); pass the TransferResult of this base");
  for (int b : fit_region.base_vertex)
    if (b < 0 || b >= nb)
      throw InvalidInput("stitch: the fit region refers to base vertex " + std::to_string(b) +
                         " but the base has " + std::to_string(nb) +
                         "; pass the base the transfer was run on");
  for (int f : fit_region.base_face)
    if (f < 0 || f >= static_cast<int>(base.n_faces()))
      throw InvalidInput("stitch: the fit region refers to base face " + std::to_string(f) +
                         " but the base has " + std::to_string(base.n_faces()) +
                         "; pass the base the transfer was run on");
  if (!fit_ruv.allFinite() || !fit_puv.allFinite())
    throw InvalidInput("stitch: the fit's UV coordinates are not finite");
  if (!points(patch).allFinite() || !points(base).allFinite())
    throw InvalidInput("stitch: non-finite vertex positions in the base or the blended patch");
  const MatX3i RF = faces(fit_region.mesh);
  for (Eigen::Index f = 0; f < RF.rows(); ++f) {
    const auto bf = BF.row(fit_region.base_face[static_cast<size_t>(f)]);
    for (int k = 0; k < 3; ++k) {
      const int b = fit_region.base_vertex[static_cast<size_t>(RF(f, k))];
      if (b != bf(0) && b != bf(1) && b != bf(2))
        throw InvalidInput("stitch: region face " + std::to_string(f) +
                           " does not match its base face; pass the base the transfer was run on");
    }
  }
}

// The patch's boundary loop; TopologyError unless it is a single loop.
std::vector<int> patch_boundary_loop(const Mesh& patch) {
  auto ploops = boundary_loops(patch);
  if (ploops.size() != 1)
    throw TopologyError("stitch: the blended patch's boundary must be a single loop (it has " +
                        std::to_string(ploops.size()) +
                        "); only a disk-topology patch can be stitched into the base");
  return std::move(ploops[0]);
}

// Length of the mesh's longest edge.
double longest_edge(const Mesh& mesh) {
  double l = 0.0;
  for (const auto e : mesh.edges()) l = std::max(l, mesh.calc_edge_length(e));
  return l;
}

// Makes every UV triangle counter-clockwise. Region faces keep the base's
// vertex order and the parameterization makes them positive; should they be
// mostly negative (a mirrored map), both UV maps, which share one frame, are
// mirrored. Patch faces mostly negative in U are flipped; the patch faces
// still flipped after that are reported in `warnings` when it is not null.
void orient_frame(Frame& fr, const MatX3i& PF0, std::vector<std::string>* warnings) {
  fr.R = fr.ruv;
  fr.U = fr.puv;
  fr.mirrored = false;
  {
    int negative = 0;
    for (Eigen::Index f = 0; f < fr.RF.rows(); ++f)
      negative +=
          signed_area2(fr.R.row(fr.RF(f, 0)), fr.R.row(fr.RF(f, 1)), fr.R.row(fr.RF(f, 2))) < 0;
    if (2 * negative > fr.RF.rows()) {
      fr.R.col(1) *= -1.0;
      fr.U.col(1) *= -1.0;
      fr.mirrored = true;
    }
  }
  fr.PF = PF0;
  int negative = 0;
  for (Eigen::Index f = 0; f < fr.PF.rows(); ++f)
    negative +=
        signed_area2(fr.U.row(fr.PF(f, 0)), fr.U.row(fr.PF(f, 1)), fr.U.row(fr.PF(f, 2))) < 0;
  if (2 * negative > fr.PF.rows()) {
    fr.PF.col(1).swap(fr.PF.col(2));
    negative = static_cast<int>(fr.PF.rows()) - negative;
  }
  if (negative > 0 && warnings)
    warnings->push_back("stitch: " + count(static_cast<size_t>(negative), "patch face") +
                        " flipped in the aligned UV map");
}

// The footprint: the patch's boundary loop in U, its box and diagonal.
void trace_footprint(Frame& fr, const std::vector<int>& ploop) {
  fr.footprint.clear();
  fr.fbox = Box2{};
  for (int v : ploop) {
    fr.footprint.push_back(fr.U.row(v).transpose());
    fr.fbox.add(fr.footprint.back());
  }
  fr.diag = (fr.fbox.hi - fr.fbox.lo).norm();
  if (!(fr.diag > 0))
    throw InvalidInput("stitch: the patch's aligned UV footprint has zero extent");
}

// The hole: the region faces within `delta` of the footprint in UV, closed up
// into a disk (close_hole).
void cut_hole(Frame& fr, double delta) {
  fr.removed.assign(fr.region.mesh.n_faces(), 0);
  for (Eigen::Index f = 0; f < fr.RF.rows(); ++f) {
    const Vec2 a = fr.R.row(fr.RF(f, 0)), b = fr.R.row(fr.RF(f, 1)), c = fr.R.row(fr.RF(f, 2));
    Box2 tb;
    tb.add(a);
    tb.add(b);
    tb.add(c);
    if (!tb.overlaps(fr.fbox, delta)) continue;
    fr.removed[static_cast<size_t>(f)] = triangle_near_polygon(a, b, c, fr.footprint, delta);
  }
  if (std::none_of(fr.removed.begin(), fr.removed.end(), [](char r) { return r; }))
    throw InvalidInput("stitch: no base face lies under the patch's footprint");
  close_hole(fr.region.mesh, fr.removed);
}

// A region boundary vertex of a removed face (the hole reaches the region's
// boundary), or −1.
int hole_touches_region_boundary(const Frame& fr) {
  const Mesh& rm = fr.region.mesh;
  int touching = -1;
  for (Eigen::Index f = 0; f < fr.RF.rows() && touching < 0; ++f) {
    if (!fr.removed[static_cast<size_t>(f)]) continue;
    for (const auto v : rm.fv_range(rm.face_handle(static_cast<int>(f))))
      if (rm.is_boundary(v)) touching = v.idx();
  }
  return touching;
}

// Replaces the frame's region by a larger one around the fit's (growth k:
// geodesic radius (delta + 4 × grow_edge) × 2^k), flattened, with the patch
// carried into its UV map through its barycentric positions (fit.map).
// InvalidInput when no more growth is allowed or possible.
void grow_frame(const Mesh& base, const TransferResult& transfer, const StitchOptions& options,
                int growth, double delta, double grow_edge, int touching, Frame& fr) {
  const Region& fit_region = transfer.fit.region;
  const int nb = static_cast<int>(base.n_vertices());
  const int np = static_cast<int>(transfer.blended.n_vertices());
  const std::string reaches =
      "stitch: the footprint plus its band (" + std::to_string(options.band) +
      " of the footprint's UV diagonal) reaches the boundary of the base region";
  const std::string advice =
      "; use a larger region (e.g. a larger fit.footprint_margin), a smaller band, or more "
      "max_region_growths";
  if (fr.region.touches_base_boundary && growth > 0)
    throw InvalidInput(reaches + " at the base's own boundary" + advice);
  if (growth >= options.max_region_growths)
    throw InvalidInput(reaches + (growth == 0 ? " of the fit" : "") + " (region vertex " +
                       std::to_string(touching) + ", after " + std::to_string(growth) +
                       " growths)" + advice);
  const auto& map = transfer.fit.map;
  if (static_cast<int>(map.face.size()) != np || map.bary.rows() != np)
    throw InvalidInput(
        "stitch: fit.map does not match the blended patch (needed to grow the "
        "region); pass the TransferResult of this patch");
  const MatX3i FRF = faces(fit_region.mesh);
  RegionOptions ro;
  ro.method = RegionMethod::Geodesic;
  ro.radius = (delta + 4.0 * grow_edge) * std::pow(2.0, growth);
  Region grown;
  try {
    grown = extract_region(base, fit_region.base_vertex, ro);
  } catch (const TopologyError& e) {
    throw InvalidInput(reaches + " and a larger region cannot be made (" + e.what() + ")" + advice);
  }
  ParameterizeOptions po = options.parameterize;
  po.what = "stitch region";
  const ParameterizeResult gp = parameterize(grown.mesh, po);
  std::vector<int> of_base(static_cast<size_t>(nb), -1);
  for (size_t v = 0; v < grown.base_vertex.size(); ++v)
    of_base[static_cast<size_t>(grown.base_vertex[v])] = static_cast<int>(v);
  MatX2 gpuv(np, 2);
  for (int i = 0; i < np; ++i) {
    const int f = map.face[static_cast<size_t>(i)];
    if (f < 0 || f >= FRF.rows())
      throw InvalidInput("stitch: patch vertex " + std::to_string(i) +
                         " has no face in fit.map; pass the TransferResult of this patch");
    Vec2 q = Vec2::Zero();
    for (int k = 0; k < 3; ++k) {
      const int g =
          of_base[static_cast<size_t>(fit_region.base_vertex[static_cast<size_t>(FRF(f, k))])];
      if (g < 0) throw TopologyError("stitch: the grown region lost part of the fit region");
      q += map.bary(i, k) * gp.uv.row(g).transpose();
    }
    gpuv.row(i) = q.transpose();
  }
  fr.region = std::move(grown);
  fr.ruv = gp.uv;
  fr.puv = gpuv;
  fr.RF = faces(fr.region.mesh);
}

// The frame with the hole under the footprint: the fit's region, or a larger
// one (grow_frame) while the hole reaches the region's boundary.
Frame frame_with_hole(const Mesh& base, const TransferResult& transfer,
                      const std::vector<int>& ploop, const StitchOptions& options,
                      StitchResult& result) {
  Frame fr;
  fr.region = transfer.fit.region;
  fr.ruv = transfer.fit.region_uv.uv;
  fr.puv = transfer.fit.aligned_uv;
  fr.RF = faces(fr.region.mesh);
  const MatX3i PF0 = faces(transfer.blended);
  const double grow_edge = longest_edge(fr.region.mesh);
  for (int growth = 0;; ++growth) {
    orient_frame(fr, PF0, growth == 0 ? &result.warnings : nullptr);
    trace_footprint(fr, ploop);
    const double delta = options.band * fr.diag;
    cut_hole(fr, delta);
    const int touching = hole_touches_region_boundary(fr);
    if (touching < 0) return fr;
    grow_frame(base, transfer, options, growth, delta, grow_edge, touching, fr);
    result.region_growths = growth + 1;
  }
}

// TopologyError unless the removed faces form a disk (Euler characteristic 1).
void check_hole_is_disk(const Frame& fr) {
  const Mesh& rmesh = fr.region.mesh;
  std::vector<char> vused(rmesh.n_vertices(), 0);
  long nf = 0, ne2 = 0;
  for (Eigen::Index f = 0; f < fr.RF.rows(); ++f) {
    if (!fr.removed[static_cast<size_t>(f)]) continue;
    ++nf;
    for (int k = 0; k < 3; ++k) vused[static_cast<size_t>(fr.RF(f, k))] = 1;
  }
  for (const auto e : rmesh.edges()) {
    const FH f0 = rmesh.face_handle(rmesh.halfedge_handle(e, 0));
    const FH f1 = rmesh.face_handle(rmesh.halfedge_handle(e, 1));
    ne2 += (f0.is_valid() && fr.removed[static_cast<size_t>(f0.idx())]) ||
           (f1.is_valid() && fr.removed[static_cast<size_t>(f1.idx())]);
  }
  const long nv = std::count(vused.begin(), vused.end(), 1);
  if (nv - ne2 + nf != 1)
    throw TopologyError("stitch: the removed base faces are not a disk (Euler characteristic " +
                        std::to_string(nv - ne2 + nf) + "); try a different band");
}

// Removes the footprint from the base: the base faces of the hole, per base
// face (counted in result.base_faces_removed).
std::vector<char> remove_footprint(const Mesh& base, const Frame& fr, StitchResult& result) {
  std::vector<char> base_face_removed(base.n_faces(), 0);
  for (Eigen::Index f = 0; f < fr.RF.rows(); ++f)
    if (fr.removed[static_cast<size_t>(f)]) {
      base_face_removed[static_cast<size_t>(fr.region.base_face[static_cast<size_t>(f)])] = 1;
      ++result.base_faces_removed;
    }
  return base_face_removed;
}

// Numbers the merged vertices: the base vertices that keep a face (in base
// order), then the patch's; returns the count of kept base vertices.
int number_merged_vertices(const MatX3i& BF, const std::vector<char>& base_face_removed, int nb,
                           int np, StitchResult& result) {
  std::vector<char> base_used(static_cast<size_t>(nb), 0);
  for (Eigen::Index f = 0; f < BF.rows(); ++f)
    if (!base_face_removed[static_cast<size_t>(f)])
      for (int k = 0; k < 3; ++k) base_used[static_cast<size_t>(BF(f, k))] = 1;
  result.base_vertex.assign(static_cast<size_t>(nb), -1);
  int n_kept = 0;
  for (int v = 0; v < nb; ++v)
    if (base_used[static_cast<size_t>(v)]) result.base_vertex[static_cast<size_t>(v)] = n_kept++;
  result.patch_vertex.resize(static_cast<size_t>(np));
  for (int v = 0; v < np; ++v) result.patch_vertex[static_cast<size_t>(v)] = n_kept + v;
  return n_kept;
}

// The gap's vertices: the hole loop at its region UV, the patch loop at its
// aligned UV. Throws unless every hole vertex keeps a face and the footprint
// lies inside the hole.
Gap gap_loops(const Frame& fr, const std::vector<int>& hloop, const std::vector<int>& ploop,
              StitchResult& result) {
  Gap gap;
  gap.nh = static_cast<int>(hloop.size());
  gap.npl = static_cast<int>(ploop.size());
  result.hole_boundary_vertices = gap.nh;
  result.patch_boundary_vertices = gap.npl;
  std::vector<Vec2> hole_polygon;
  for (int rv : hloop) {
    gap.uv.push_back(fr.R.row(rv).transpose());
    hole_polygon.push_back(gap.uv.back());
    gap.merged.push_back(
        result.base_vertex[static_cast<size_t>(fr.region.base_vertex[static_cast<size_t>(rv)])]);
  }
  for (int pv : ploop) {
    gap.uv.push_back(fr.U.row(pv).transpose());
    gap.merged.push_back(result.patch_vertex[static_cast<size_t>(pv)]);
  }
  for (int i = 0; i < gap.nh; ++i)
    if (gap.merged[static_cast<size_t>(i)] < 0)
      throw TopologyError("stitch: a vertex of the hole's boundary has no face left");
  for (const Vec2& p : fr.footprint)
    if (!inside_polygon(p, hole_polygon))
      throw InvalidInput(
          "stitch: the patch's boundary leaves the hole cut into the base region's UV map (the "
          "patch is not fully over the fit region); use a larger region");
  return gap;
}

// Inserts gap vertices [first, first + n) into the CDT as a closed loop of
// constraints; TopologyError when one coincides with an earlier vertex.
void insert_loop(CDT& cdt, const std::vector<Vec2>& uv, int first, int n, const char* what) {
  std::vector<CDT::Vertex_handle> vh;
  for (int i = 0; i < n; ++i) {
    const Vec2& p = uv[static_cast<size_t>(first + i)];
    const auto h = cdt.insert(K::Point_2(p.x(), p.y()));
    if (h->info().id != -1)
      throw TopologyError(std::string("stitch: two vertices of the ") + what +
                          " loop coincide in UV with an earlier loop vertex; the annulus "
                          "between the patch and the hole cannot be triangulated");
    h->info().id = first + i;
    vh.push_back(h);
  }
  for (int i = 0; i < n; ++i)
    cdt.insert_constraint(vh[static_cast<size_t>(i)], vh[static_cast<size_t>((i + 1) % n)]);
}

// Builds the gap in UV: CGAL's constrained Delaunay triangulation of the two
// loops, the faces at nesting level 1 (between them), no Steiner points.
void triangulate_gap(Gap& gap) {
  const int nh = gap.nh, npl = gap.npl;
  CDT cdt;
  insert_loop(cdt, gap.uv, 0, nh, "hole");
  insert_loop(cdt, gap.uv, nh, npl, "patch boundary");
  if (static_cast<int>(cdt.number_of_vertices()) != nh + npl)
    throw TopologyError(
        "stitch: triangulation of the gap failed: the patch's boundary loop crosses itself or the "
        "hole's boundary in UV (" +
        count(cdt.number_of_vertices() - static_cast<size_t>(nh + npl), "intersection point") +
        "); check the fit (aligned UV) or use a larger band");
  mark_nesting(cdt);
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().nesting != 1) continue;
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k) t[static_cast<size_t>(k)] = f->vertex(k)->info().id;
    gap.triangles.push_back(t);
  }
  if (static_cast<int>(gap.triangles.size()) != nh + npl)
    throw TopologyError(
        "stitch: triangulation of the gap failed: " + count(gap.triangles.size(), "triangle") +
        " between the loops instead of " + std::to_string(nh + npl) +
        " (the loops are not nested as an annulus in UV)");
}

// Lifts everything to 3-D: kept base vertices and faces, P′'s vertices and
// faces, and the gap triangles on the loop vertices' positions.
Merged lift(const Mesh& base, const Mesh& patch, const MatX3i& BF, const MatX3i& PF,
            const std::vector<char>& base_face_removed, const Gap& gap, int n_kept,
            const StitchResult& result) {
  const int nb = static_cast<int>(base.n_vertices()), np = static_cast<int>(patch.n_vertices());
  Merged m;
  m.n_kept = n_kept;
  m.V.resize(n_kept + np, 3);
  const auto BX = points(base);
  const auto PX = points(patch);
  for (int v = 0; v < nb; ++v)
    if (result.base_vertex[static_cast<size_t>(v)] >= 0)
      m.V.row(result.base_vertex[static_cast<size_t>(v)]) = BX.row(v);
  for (int v = 0; v < np; ++v) m.V.row(n_kept + v) = PX.row(v);
  m.F.reserve(static_cast<size_t>(BF.rows() + PF.rows()) + gap.triangles.size());
  for (Eigen::Index f = 0; f < BF.rows(); ++f)
    if (!base_face_removed[static_cast<size_t>(f)])
      m.F.push_back({result.base_vertex[static_cast<size_t>(BF(f, 0))],
                     result.base_vertex[static_cast<size_t>(BF(f, 1))],
                     result.base_vertex[static_cast<size_t>(BF(f, 2))]});
  for (Eigen::Index f = 0; f < PF.rows(); ++f)
    m.F.push_back({n_kept + PF(f, 0), n_kept + PF(f, 1), n_kept + PF(f, 2)});
  for (const auto& t : gap.triangles)
    m.F.push_back({gap.merged[static_cast<size_t>(t[0])], gap.merged[static_cast<size_t>(t[1])],
                   gap.merged[static_cast<size_t>(t[2])]});
  return m;
}

// UV of every merged vertex in the frame (R for region vertices, U for patch
// vertices); NaN for base vertices outside the region.
std::vector<Vec2> merged_uv(const Frame& fr, const Merged& m, const StitchResult& result) {
  const int nr = static_cast<int>(fr.region.mesh.n_vertices());
  const int np = static_cast<int>(fr.U.rows());
  std::vector<Vec2> muv(static_cast<size_t>(m.V.rows()), Vec2::Constant(std::nan("")));
  for (int rv = 0; rv < nr; ++rv) {
    const int v =
        result.base_vertex[static_cast<size_t>(fr.region.base_vertex[static_cast<size_t>(rv)])];
    if (v >= 0) muv[static_cast<size_t>(v)] = fr.R.row(rv).transpose();
  }
  for (int v = 0; v < np; ++v) muv[static_cast<size_t>(m.n_kept + v)] = fr.U.row(v).transpose();
  return muv;
}

// Per merged vertex on the hole's loop: the merged faces around it (empty
// for every other vertex).
std::vector<std::vector<int>> hole_vertex_stars(const Merged& m, const Gap& gap) {
  std::vector<char> on_hole(static_cast<size_t>(m.V.rows()), 0);
  for (int i = 0; i < gap.nh; ++i)
    on_hole[static_cast<size_t>(gap.merged[static_cast<size_t>(i)])] = 1;
  std::vector<std::vector<int>> star(static_cast<size_t>(m.V.rows()));
  for (size_t f = 0; f < m.F.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = m.F[f][static_cast<size_t>(k)];
      if (on_hole[static_cast<size_t>(v)])
        star[static_cast<size_t>(v)].push_back(static_cast<int>(f));
    }
  return star;
}

// Per region vertex: on an interior region edge whose base faces meet at a
// dihedral angle above `angle_deg` (a sharp crease of the base).
std::vector<char> crease_vertices(const Mesh& base, const MatX3i& BF, const Frame& fr,
                                  double angle_deg) {
  const Mesh& rmesh = fr.region.mesh;
  const auto BX = points(base);
  const double crease_cos = std::cos(angle_deg * M_PI / 180.0);
  std::vector<char> crease(rmesh.n_vertices(), 0);
  auto normal = [&](FH f) {
    const int bf = fr.region.base_face[static_cast<size_t>(f.idx())];
    const Eigen::Vector3d a = BX.row(BF(bf, 0)), b = BX.row(BF(bf, 1)), c = BX.row(BF(bf, 2));
    return (b - a).cross(c - a).normalized().eval();
  };
  for (const auto e : rmesh.edges()) {
    if (rmesh.is_boundary(e)) continue;
    const HH h0 = rmesh.halfedge_handle(e, 0), h1 = rmesh.halfedge_handle(e, 1);
    if (normal(rmesh.face_handle(h0)).dot(normal(rmesh.face_handle(h1))) < crease_cos) {
      crease[static_cast<size_t>(rmesh.to_vertex_handle(h0).idx())] = 1;
      crease[static_cast<size_t>(rmesh.to_vertex_handle(h1).idx())] = 1;
    }
  }
  return crease;
}

// The base surface under the frame: the 3-D point at a frame UV point
// (located in the unmirrored region UV), or false outside the region.
struct BaseSurface {
  const Frame& fr;
  ConstPointsMap BX;
  TriangleLocator2 locator;
  double mirror;
  BaseSurface(const Frame& frame, const Mesh& base)
      : fr(frame),
        BX(points(base)),
        locator(frame.ruv, frame.RF),
        mirror(frame.mirrored ? -1.0 : 1.0) {}
  bool at(const Vec2& q, Eigen::Vector3d& x) const {
    const auto loc = locator.locate(Vec2(q.x(), mirror * q.y()), 0.0);
    if (loc.face < 0) return false;
    x = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      x += loc.bary(k) *
           BX.row(fr.region.base_vertex[static_cast<size_t>(fr.RF(loc.face, k))]).transpose();
    return true;
  }
};

// Moves merged vertex v towards the mean of its neighbours in UV, halving the
// step from relax_step until its star keeps every triangle's UV area above
// min_area and the point lies on the base; keeps it put when no step does.
void relax_vertex(int v, const std::vector<int>& star, const BaseSurface& surface,
                  double relax_step, double min_area, std::vector<Vec2>& muv, Merged& m) {
  // Uniform average of the neighbours in the merged mesh.
  Vec2 sum = Vec2::Zero();
  int n = 0;
  for (int f : star)
    for (int w : m.F[static_cast<size_t>(f)])
      if (w != v) {
        sum += muv[static_cast<size_t>(w)];
        ++n;
      }
  if (n == 0) return;
  const Vec2 old = muv[static_cast<size_t>(v)];
  const Vec2 target = sum / n;
  bool accepted = false;
  for (double step = relax_step; step > relax_step / 16 && !accepted; step *= 0.5) {
    const Vec2 q = old + step * (target - old);
    muv[static_cast<size_t>(v)] = q;
    bool ok = true;
    for (int f : star) {
      const auto& t = m.F[static_cast<size_t>(f)];
      ok = ok && signed_area2(muv[static_cast<size_t>(t[0])], muv[static_cast<size_t>(t[1])],
                              muv[static_cast<size_t>(t[2])]) > min_area;
    }
    if (!ok) continue;
    Eigen::Vector3d x;
    if (!surface.at(q, x)) continue;
    m.V.row(v) = x.transpose();
    accepted = true;
  }
  if (!accepted) muv[static_cast<size_t>(v)] = old;
}

// Relaxes the hole-boundary vertices: relax_iterations rounds of tangential
// Laplacian smoothing in UV, each vertex re-projected onto the base; vertices
// on sharp creases stay (sliding them would cut the crease), patch vertices
// never move.
void relax_hole_boundary(const Mesh& base, const MatX3i& BF, const Frame& fr,
                         const std::vector<int>& hloop, const Gap& gap,
                         const StitchOptions& options, Merged& m, StitchResult& result) {
  std::vector<Vec2> muv = merged_uv(fr, m, result);
  const std::vector<std::vector<int>> star = hole_vertex_stars(m, gap);
  // Every star vertex must have a UV (they are region vertices or patch vertices).
  bool have_uv = true;
  for (int i = 0; i < gap.nh; ++i)
    for (int f : star[static_cast<size_t>(gap.merged[static_cast<size_t>(i)])])
      for (int v : m.F[static_cast<size_t>(f)])
        have_uv = have_uv && std::isfinite(muv[static_cast<size_t>(v)].x());
  if (!have_uv) return;
  const std::vector<char> crease = crease_vertices(base, BF, fr, options.relax_feature_angle_deg);
  const BaseSurface surface(fr, base);
  const double min_area = 1e-10 * fr.diag * fr.diag;
  int frozen = 0;
  for (int it = 0; it < options.relax_iterations; ++it)
    for (int i = 0; i < gap.nh; ++i) {
      if (crease[static_cast<size_t>(hloop[static_cast<size_t>(i)])]) {
        frozen += it == 0;
        continue;
      }
      const int v = gap.merged[static_cast<size_t>(i)];
      relax_vertex(v, star[static_cast<size_t>(v)], surface, options.relax_step, min_area, muv, m);
    }
  if (frozen > 0)
    result.warnings.push_back(
        "stitch: " + count(static_cast<size_t>(frozen), "hole-boundary vertex") +
        " on sharp creases of the base not relaxed");
}

// The merged mesh; TopologyError unless it is manifold, consistently oriented
// and has as many boundary loops as the base.
Mesh assemble(const Merged& m, const Mesh& base) {
  MatX3i FM(static_cast<Eigen::Index>(m.F.size()), 3);
  for (size_t f = 0; f < m.F.size(); ++f)
    for (int k = 0; k < 3; ++k)
      FM(static_cast<Eigen::Index>(f), k) = m.F[f][static_cast<size_t>(k)];
  Mesh mesh;
  try {
    mesh = make_mesh(m.V, FM);
  } catch (const InvalidInput& e) {
    throw TopologyError(std::string("stitch: the merged mesh is not manifold or not consistently "
                                    "oriented (") +
                        e.what() + "); check the fit's UV maps for flipped triangles");
  }
  for (const auto v : mesh.vertices())
    if (!mesh.is_manifold(v))
      throw TopologyError("stitch: the merged mesh has a non-manifold vertex (" +
                          std::to_string(v.idx()) + ")");
  const size_t base_loops = boundary_loops(base).size();
  const size_t merged_loops = boundary_loops(mesh).size();
  if (merged_loops != base_loops)
    throw TopologyError("stitch: the merged mesh has " + std::to_string(merged_loops) +
                        " boundary loops but the base has " + std::to_string(base_loops));
  return mesh;
}

}  // namespace

StitchResult stitch(const Mesh& base, const TransferResult& transfer,
                    const StitchOptions& options) {
  const Mesh& patch = transfer.blended;
  const MatX3i BF = faces(base);
  check_options(options);
  check_inputs(base, BF, transfer);
  StitchResult result;
  const std::vector<int> ploop = patch_boundary_loop(patch);
  const Frame fr = frame_with_hole(base, transfer, ploop, options, result);
  const std::vector<int> hloop = hole_loop(fr.region.mesh, fr.removed);
  check_hole_is_disk(fr);
  const std::vector<char> base_face_removed = remove_footprint(base, fr, result);
  const int n_kept =
      number_merged_vertices(BF, base_face_removed, static_cast<int>(base.n_vertices()),
                             static_cast<int>(patch.n_vertices()), result);
  Gap gap = gap_loops(fr, hloop, ploop, result);
  triangulate_gap(gap);
  result.gap_triangles = static_cast<int>(gap.triangles.size());
  Merged merged = lift(base, patch, BF, fr.PF, base_face_removed, gap, n_kept, result);
  if (options.relax_iterations > 0)
    relax_hole_boundary(base, BF, fr, hloop, gap, options, merged, result);
  result.mesh = assemble(merged, base);
  return result;
}

}  // namespace blend
