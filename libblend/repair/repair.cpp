// Mesh repair (see repair.h and docs/repair.md). CGAL's Polygon Mesh
// Processing does every step; this file converts, counts and reports.
#include "libblend/repair/repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/manifoldness.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/Face_filtered_graph.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "libblend/core/errors.h"

namespace blend {

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
namespace NP = CGAL::parameters;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point3>;
using VI = SurfaceMesh::Vertex_index;
using FI = SurfaceMesh::Face_index;
using Polygon = std::vector<std::size_t>;

// What PMP::orient_polygon_soup did, from its visitor (which it copies: the
// counts live behind a pointer).
struct OrientCounts {
  std::vector<char> reversed;  // per polygon: an odd number of reversals
  std::set<std::pair<std::size_t, std::size_t>> non_manifold_edges;  // reported once per face on it
  int non_manifold_vertices = 0, duplicated_points = 0;
};

struct CountingVisitor : PMP::Default_orientation_visitor {
  OrientCounts* counts = nullptr;
  void non_manifold_edge(std::size_t a, std::size_t b, std::size_t) {
    counts->non_manifold_edges.insert({std::min(a, b), std::max(a, b)});
  }
  void non_manifold_vertex(std::size_t, std::size_t) { ++counts->non_manifold_vertices; }
  void duplicated_vertex(std::size_t, std::size_t) { ++counts->duplicated_points; }
  void polygon_orientation_reversed(std::size_t id) { counts->reversed[id] ^= 1; }
};

std::string plural(int n, const std::string& one, const std::string& many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

// Faces PMP calls degenerate (exactly flat), needles or caps.
int count_degenerate(const SurfaceMesh& sm, double needle, double cap_cos) {
  int n = 0;
  for (const FI f : sm.faces()) {
    n += PMP::is_degenerate_triangle_face(f, sm) ||
         PMP::is_needle_triangle_face(f, sm, needle) != SurfaceMesh::null_halfedge() ||
         PMP::is_cap_triangle_face(f, sm, cap_cos) != SurfaceMesh::null_halfedge();
  }
  return n;
}

int face_count(const SurfaceMesh& sm) { return static_cast<int>(sm.number_of_faces()); }

// The repair proper, on a soup of triangles and polygons with valid indices.
RepairResult repair_soup(std::vector<Point3> points, std::vector<Polygon> polygons,
                         const RepairOptions& o) {
  RepairResult result;
  RepairReport& r = result.report;
  r.vertices_before = static_cast<int>(points.size());
  r.faces_before = static_cast<int>(polygons.size());
  auto& changes = r.changes;

  // ---- 1. polygon soup ------------------------------------------------------------
  if (o.merge_duplicate_points) {
    r.duplicate_points_merged =
        static_cast<int>(PMP::merge_duplicate_points_in_polygon_soup(points, polygons));
    if (r.duplicate_points_merged > 0)
      changes.push_back("merged " +
                        plural(r.duplicate_points_merged, "duplicate point", "duplicate points") +
                        " (same position as another point)");
  }
  std::vector<Point3> kept_isolated;  // with remove_isolated_vertices = false
  {
    std::vector<char> used(points.size(), 0);
    for (const auto& p : polygons)
      for (const std::size_t v : p) used[v] = 1;
    if (!o.remove_isolated_vertices)
      for (std::size_t v = 0; v < points.size(); ++v)
        if (!used[v]) kept_isolated.push_back(points[v]);
    const int isolated =
        static_cast<int>(PMP::remove_isolated_points_in_polygon_soup(points, polygons));
    if (o.remove_isolated_vertices) {
      r.isolated_vertices_removed = isolated;
      if (isolated > 0)
        changes.push_back("removed " + plural(isolated, "isolated vertex", "isolated vertices") +
                          " (used by no face)");
    }
  }
  // A face with a repeated vertex (after merging) has no area.
  const auto before_repeats = polygons.size();
  polygons.erase(std::remove_if(polygons.begin(), polygons.end(),
                                [](Polygon p) {
                                  std::sort(p.begin(), p.end());
                                  return std::adjacent_find(p.begin(), p.end()) != p.end();
                                }),
                 polygons.end());
  const int collapsed = static_cast<int>(before_repeats - polygons.size());
  r.duplicate_faces_removed =
      static_cast<int>(PMP::merge_duplicate_polygons_in_polygon_soup(points, polygons));
  if (r.duplicate_faces_removed > 0)
    changes.push_back("removed " +
                      plural(r.duplicate_faces_removed, "duplicate face", "duplicate faces") +
                      " (same vertices as another face)");
  const int orphans =
      static_cast<int>(PMP::remove_isolated_points_in_polygon_soup(points, polygons));
  if (polygons.empty())
    throw InvalidInput("repair: no face is left after removing the degenerate and duplicate faces");

  // ---- 2. orientation and manifoldness of the soup ---------------------------------
  OrientCounts oc;
  oc.reversed.assign(polygons.size(), 0);
  CountingVisitor visitor;
  visitor.counts = &oc;
  PMP::orient_polygon_soup(points, polygons, NP::visitor(visitor));
  if (!o.split_non_manifold_vertices && oc.duplicated_points > 0)
    throw TopologyError(
        "repair: the mesh has " +
        plural(oc.non_manifold_vertices, "non-manifold vertex", "non-manifold vertices") + " and " +
        plural(static_cast<int>(oc.non_manifold_edges.size()), "non-manifold edge",
               "non-manifold edges") +
        ", and splitting them is off (split_non_manifold_vertices = false)");
  r.non_manifold_edges_split = static_cast<int>(oc.non_manifold_edges.size());
  r.non_manifold_vertices_split = oc.non_manifold_vertices;
  r.vertices_added_by_splitting = oc.duplicated_points;
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons))
    throw Error("repair: internal error: the oriented soup is not a polygon mesh");

  // ---- 3. Surface_mesh (face i = polygon i, vertex i = point i) ---------------------
  SurfaceMesh sm;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
  for (const auto& p : polygons) r.polygons_triangulated += p.size() > 3;
  {
    // orient_polygon_soup keeps the first face of a component and reverses
    // those that disagree with it; where that was the majority, reverse the
    // component back so that the fewest faces change.
    auto fcc = sm.add_property_map<FI, std::size_t>("f:repair_cc", 0).first;
    const std::size_t ncc = PMP::connected_components(sm, fcc);
    std::vector<int> size(ncc, 0), reversed(ncc, 0);
    for (const FI f : sm.faces()) {
      ++size[fcc[f]];
      reversed[fcc[f]] += oc.reversed[static_cast<std::size_t>(f.idx())];
    }
    std::vector<std::vector<FI>> back(ncc);
    for (const FI f : sm.faces())
      if (2 * reversed[fcc[f]] > size[fcc[f]]) back[fcc[f]].push_back(f);
    for (std::size_t c = 0; c < ncc; ++c) {
      if (!back[c].empty()) PMP::reverse_face_orientations(back[c], sm);
      r.faces_reoriented += std::min(reversed[c], size[c] - reversed[c]);
    }
    sm.remove_property_map(fcc);
  }
  if (r.non_manifold_edges_split > 0)
    changes.push_back(
        "split " + plural(r.non_manifold_edges_split, "non-manifold edge", "non-manifold edges") +
        " (three or more faces)");
  if (r.non_manifold_vertices_split > 0)
    changes.push_back(
        "split " +
        plural(r.non_manifold_vertices_split, "non-manifold vertex", "non-manifold vertices") +
        " into one per fan");
  if (r.faces_reoriented > 0)
    changes.push_back("reversed " + plural(r.faces_reoriented, "face", "faces") +
                      " that disagreed with their neighbours' orientation");
  if (r.polygons_triangulated > 0) {
    if (!PMP::triangulate_faces(sm))
      throw InvalidInput("repair: a polygon of the soup could not be triangulated");
    changes.push_back("triangulated " + plural(r.polygons_triangulated, "polygon", "polygons"));
  }

  // ---- 4. degenerate faces ---------------------------------------------------------
  const double cap_cos = std::max(-1.0, std::cos(o.cap_angle_deg * M_PI / 180.0));
  r.degenerate_faces_removed = collapsed;
  if (o.remove_degenerate_faces) {
    const int before = count_degenerate(sm, o.needle_threshold, cap_cos);
    if (before > 0) {
      PMP::experimental::remove_almost_degenerate_faces(sm, cap_cos, o.needle_threshold, 0.0);
      PMP::remove_degenerate_faces(sm);
      sm.collect_garbage();
    }
    r.degenerate_faces_left = count_degenerate(sm, o.needle_threshold, cap_cos);
    r.degenerate_faces_removed += before - r.degenerate_faces_left;
  } else {
    r.degenerate_faces_left = count_degenerate(sm, o.needle_threshold, cap_cos);
  }
  if (r.degenerate_faces_removed > 0)
    changes.push_back("removed or reshaped " +
                      plural(r.degenerate_faces_removed, "degenerate face", "degenerate faces") +
                      " (zero area, needle or cap)");

  // ---- 5. non-manifold vertices the collapses made ---------------------------------
  if (o.split_non_manifold_vertices) {
    std::vector<std::vector<VI>> split;
    const auto added =
        PMP::duplicate_non_manifold_vertices(sm, NP::output_iterator(std::back_inserter(split)));
    if (!split.empty()) {
      r.non_manifold_vertices_split += static_cast<int>(split.size());
      r.vertices_added_by_splitting += static_cast<int>(added);
      changes.push_back(
          "split " +
          plural(static_cast<int>(split.size()), "non-manifold vertex", "non-manifold vertices") +
          " left by the degenerate-face repair");
    }
  }

  // ---- 6. connected components -----------------------------------------------------
  {
    auto fcc = sm.add_property_map<FI, std::size_t>("f:repair_cc", 0).first;
    r.components_before = static_cast<int>(PMP::connected_components(sm, fcc));
    sm.remove_property_map(fcc);
  }
  const int faces_before_components = face_count(sm);
  if (o.keep == KeepComponents::Largest && o.keep_count < r.components_before) {
    r.components_removed = static_cast<int>(
        PMP::keep_largest_connected_components(sm, static_cast<std::size_t>(o.keep_count)));
  } else if (o.keep == KeepComponents::Significant && o.negligible_size > 0 &&
             r.components_before > 1) {
    const CGAL::Bbox_3 b = PMP::bbox(sm);
    const double d =
        std::sqrt(CGAL::square(b.xmax() - b.xmin()) + CGAL::square(b.ymax() - b.ymin()) +
                  CGAL::square(b.zmax() - b.zmin()));
    const double area = CGAL::square(o.negligible_size * d);
    const auto np = NP::area_threshold(area).volume_threshold(0.0);
    // When every component is negligible, none is removed.
    const auto would = PMP::remove_connected_components_of_negligible_size(sm, np.dry_run(true));
    if (static_cast<int>(would) < r.components_before)
      r.components_removed =
          static_cast<int>(PMP::remove_connected_components_of_negligible_size(sm, np));
  }
  if (r.components_removed > 0) {
    sm.collect_garbage();
    r.faces_in_removed_components = faces_before_components - face_count(sm);
    changes.push_back(
        "removed " + plural(r.components_removed, "connected component", "connected components") +
        " of " + std::to_string(r.components_before) + " (" +
        plural(r.faces_in_removed_components, "face", "faces") + ", " +
        (o.keep == KeepComponents::Largest ? "kept the " + std::to_string(o.keep_count) + " largest"
                                           : std::string("negligible area")) +
        ")");
  }
  r.components_after = r.components_before - r.components_removed;

  // ---- 7. closed components face outward ---------------------------------------------
  if (o.fix_orientation) {
    auto fcc = sm.add_property_map<FI, std::size_t>("f:repair_cc", 0).first;
    const std::size_t ncc = PMP::connected_components(sm, fcc);
    std::vector<char> closed(ncc, 1);
    for (const auto h : sm.halfedges())
      if (sm.is_border(h)) closed[fcc[sm.face(sm.opposite(h))]] = 0;
    std::vector<std::vector<FI>> members(ncc);
    for (const FI f : sm.faces())
      if (closed[fcc[f]]) members[fcc[f]].push_back(f);
    for (std::size_t c = 0; c < ncc; ++c) {
      if (!closed[c]) continue;
      const CGAL::Face_filtered_graph<SurfaceMesh> component(sm, members[c]);
      if (PMP::is_outward_oriented(component)) continue;
      PMP::reverse_face_orientations(members[c], sm);
      ++r.components_reoriented;
      r.faces_in_reoriented_components += static_cast<int>(members[c].size());
    }
    sm.remove_property_map(fcc);
    if (r.components_reoriented > 0)
      changes.push_back(
          "turned " + plural(r.components_reoriented, "closed component", "closed components") +
          " outward (" + plural(r.faces_in_reoriented_components, "face", "faces") + ")");
  }

  // ---- 8. back to a blend::Mesh --------------------------------------------------------
  const int stray = static_cast<int>(PMP::remove_isolated_vertices(sm));
  sm.collect_garbage();
  if (orphans + stray > 0) {
    r.isolated_vertices_removed += orphans + stray;
    changes.push_back("removed " + plural(orphans + stray, "vertex", "vertices") +
                      " left without faces by the removals");
  }
  if (sm.number_of_faces() == 0) throw InvalidInput("repair: no face is left");
  const auto nv = static_cast<Eigen::Index>(sm.number_of_vertices());
  MatX3 V(nv + static_cast<Eigen::Index>(kept_isolated.size()), 3);
  for (const VI v : sm.vertices()) {
    const Point3& p = sm.point(v);
    V.row(static_cast<Eigen::Index>(v.idx())) << p.x(), p.y(), p.z();
  }
  for (std::size_t i = 0; i < kept_isolated.size(); ++i)
    V.row(nv + static_cast<Eigen::Index>(i)) << kept_isolated[i].x(), kept_isolated[i].y(),
        kept_isolated[i].z();
  MatX3i F(static_cast<Eigen::Index>(sm.number_of_faces()), 3);
  for (const FI f : sm.faces()) {
    int k = 0;
    for (const VI v : sm.vertices_around_face(sm.halfedge(f)))
      F(static_cast<Eigen::Index>(f.idx()), k++) = static_cast<int>(v.idx());
  }
  try {
    result.mesh = make_mesh(V, F);
  } catch (const Error& e) {
    throw Error(std::string("repair: internal error: the repaired mesh cannot be built: ") +
                e.what());
  }
  r.vertices_after = static_cast<int>(result.mesh.n_vertices());
  r.faces_after = static_cast<int>(result.mesh.n_faces());
  const ValidationReport check = validate(result.mesh);
  r.valid = check.ok();
  r.problems = check.problems();
  return result;
}

void check_finite(const Eigen::Ref<const MatX3>& V) {
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (!V.row(i).allFinite())
      throw InvalidInput("repair: vertex " + std::to_string(i) + " has a non-finite coordinate");
}

}  // namespace

void validate(const RepairOptions& o) {
  if (!(o.needle_threshold >= 1.0) || !std::isfinite(o.needle_threshold))
    throw InvalidOption("needle_threshold",
                        "must be finite and >= 1, got " + std::to_string(o.needle_threshold));
  if (!(o.cap_angle_deg > 90.0 && o.cap_angle_deg <= 180.0))
    throw InvalidOption("cap_angle_deg",
                        "must be in (90, 180], got " + std::to_string(o.cap_angle_deg));
  if (o.keep != KeepComponents::All && o.keep != KeepComponents::Significant &&
      o.keep != KeepComponents::Largest)
    throw InvalidOption("keep", "unknown value");
  if (o.keep_count < 1)
    throw InvalidOption("keep_count", "must be >= 1, got " + std::to_string(o.keep_count));
  if (!(o.negligible_size >= 0.0) || !std::isfinite(o.negligible_size))
    throw InvalidOption("negligible_size",
                        "must be finite and >= 0, got " + std::to_string(o.negligible_size));
}

RepairResult repair(const Mesh& mesh, const RepairOptions& options) {
  validate(options);
  if (mesh.n_vertices() == 0 || mesh.n_faces() == 0)
    throw InvalidInput("repair: the mesh is empty (" + std::to_string(mesh.n_vertices()) +
                       " vertices, " + std::to_string(mesh.n_faces()) + " faces)");
  // Live (not deleted) vertices, renumbered in order.
  std::vector<std::size_t> index(mesh.n_vertices(), 0);
  std::vector<Point3> points;
  points.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw InvalidInput("repair: vertex " + std::to_string(v.idx()) +
                         " has a non-finite coordinate");
    index[static_cast<std::size_t>(v.idx())] = points.size();
    points.emplace_back(p[0], p[1], p[2]);
  }
  std::vector<Polygon> polygons;
  polygons.reserve(mesh.n_faces());
  for (const auto f : mesh.faces()) {
    Polygon p;
    for (const auto v : mesh.fv_range(f)) p.push_back(index[static_cast<std::size_t>(v.idx())]);
    polygons.push_back(std::move(p));
  }
  return repair_soup(std::move(points), std::move(polygons), options);
}

RepairResult repair(const Eigen::Ref<const MatX3>& V, const std::vector<std::vector<int>>& faces,
                    const RepairOptions& options) {
  validate(options);
  if (V.rows() == 0 || faces.empty())
    throw InvalidInput("repair: the mesh is empty (" + std::to_string(V.rows()) + " vertices, " +
                       std::to_string(faces.size()) + " faces)");
  check_finite(V);
  const auto n = static_cast<int>(V.rows());
  std::vector<Polygon> polygons;
  polygons.reserve(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (faces[f].size() < 3)
      throw InvalidInput("repair: face " + std::to_string(f) + " has " +
                         std::to_string(faces[f].size()) + " vertices (at least 3 needed)");
    Polygon p;
    for (const int v : faces[f]) {
      if (v < 0 || v >= n)
        throw InvalidInput("repair: face " + std::to_string(f) + " has vertex index " +
                           std::to_string(v) + " out of range [0, " + std::to_string(n) + ")");
      p.push_back(static_cast<std::size_t>(v));
    }
    polygons.push_back(std::move(p));
  }
  std::vector<Point3> points;
  points.reserve(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < V.rows(); ++i) points.emplace_back(V(i, 0), V(i, 1), V(i, 2));
  return repair_soup(std::move(points), std::move(polygons), options);
}

}  // namespace blend
