// repair(): each defect on a small mesh built for it (repaired, counted,
// valid afterwards), the options, the errors, and the real messy meshes.
#include "libblend/repair/repair.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/validate.h"
#include "libblend/repair/json.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

struct Soup {
  MatX3 V;
  std::vector<std::vector<int>> faces;
};

Soup soup_of(const Mesh& mesh) {
  Soup s;
  s.V = points(mesh);
  const MatX3i F = faces(mesh);
  for (Eigen::Index f = 0; f < F.rows(); ++f) s.faces.push_back({F(f, 0), F(f, 1), F(f, 2)});
  return s;
}

// Positions and faces of an OBJ file as they are in the file (polygons kept,
// no face skipped): what the mesh reader cannot hold.
Soup read_obj_soup(const std::string& file) {
  std::ifstream in(file);
  std::vector<Eigen::Vector3d> v;
  Soup s;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Eigen::Vector3d p;
      ls >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (tag == "f") {
      std::vector<int> f;
      std::string corner;
      while (ls >> corner) {
        const int i = std::stoi(corner.substr(0, corner.find('/')));
        f.push_back(i > 0 ? i - 1 : static_cast<int>(v.size()) + i);
      }
      s.faces.push_back(f);
    }
  }
  s.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  return s;
}

RepairOptions keep_all() {
  RepairOptions o;
  o.keep = KeepComponents::All;
  return o;
}

void expect_valid(const RepairResult& r) {
  const auto v = validate(r.mesh);
  EXPECT_TRUE(v.ok()) << v.summary();
  EXPECT_TRUE(r.report.valid);
  EXPECT_TRUE(r.report.problems.empty());
  EXPECT_EQ(r.report.vertices_after, static_cast<int>(r.mesh.n_vertices()));
  EXPECT_EQ(r.report.faces_after, static_cast<int>(r.mesh.n_faces()));
}

// Number of faces whose normal points along +z.
int faces_up(const Mesh& mesh) {
  const auto X = points(mesh);
  const MatX3i F = faces(mesh);
  int up = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    up += (b - a).cross(c - a).z() > 0;
  }
  return up;
}

}  // namespace

TEST(Repair, CleanMeshIsUnchanged) {
  const Mesh sphere = test::icosphere(2);
  const auto r = repair(sphere);
  expect_valid(r);
  EXPECT_TRUE(r.report.changes.empty()) << r.report.changes.front();
  EXPECT_EQ(r.report.vertices_after, r.report.vertices_before);
  EXPECT_EQ(r.report.faces_after, r.report.faces_before);
  EXPECT_EQ(r.report.components_before, 1);
  EXPECT_EQ(r.report.components_reoriented, 0);
  EXPECT_EQ((points(r.mesh) - points(sphere)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(signed_volume(r.mesh), 0.0);
}

TEST(Repair, IsolatedVertexIsRemoved) {
  Mesh m = test::grid(2, 2);
  m.add_vertex(Mesh::Point(5, 5, 5));
  ASSERT_EQ(validate(m).isolated_vertices, 1);
  const auto r = repair(m);
  expect_valid(r);
  EXPECT_EQ(r.report.isolated_vertices_removed, 1);
  EXPECT_EQ(r.report.vertices_before, 10);
  EXPECT_EQ(r.report.vertices_after, 9);
  EXPECT_EQ(r.report.faces_after, 8);
  ASSERT_EQ(r.report.changes.size(), 1u);
  EXPECT_NE(r.report.changes[0].find("1 isolated vertex"), std::string::npos)
      << r.report.changes[0];
}

TEST(Repair, IsolatedVertexIsKeptOnRequest) {
  Mesh m = test::grid(2, 2);
  m.add_vertex(Mesh::Point(5, 5, 5));
  RepairOptions o;
  o.remove_isolated_vertices = false;
  const auto r = repair(m, o);
  EXPECT_EQ(r.report.isolated_vertices_removed, 0);
  EXPECT_EQ(r.report.vertices_after, 10);
  EXPECT_EQ(validate(r.mesh).isolated_vertices, 1);
  EXPECT_FALSE(r.report.valid);
  EXPECT_EQ(r.mesh.point(VH(9)), Mesh::Point(5, 5, 5));
}

namespace {

// Two triangle fans (three triangles each) sharing only vertex 0: a bow-tie.
Mesh bow_tie() {
  MatX3 V(9, 3);
  V.row(0) << 0, 0, 0;
  for (int k = 0; k < 4; ++k) {
    const double a = -0.6 + 0.4 * k;
    V.row(1 + k) << std::cos(a), std::sin(a), 0;
    V.row(5 + k) << -std::cos(a), -std::sin(a), 0;
  }
  MatX3i F(6, 3);
  F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 5, 6, 0, 6, 7, 0, 7, 8;
  return make_mesh(V, F);
}

}  // namespace

TEST(Repair, BowTieVertexIsSplit) {
  const Mesh m = bow_tie();
  ASSERT_EQ(validate(m).non_manifold_vertices, 1);
  const auto r = repair(m, keep_all());
  expect_valid(r);
  EXPECT_EQ(r.report.non_manifold_vertices_split, 1);
  EXPECT_EQ(r.report.vertices_added_by_splitting, 1);
  EXPECT_EQ(r.report.vertices_after, 10);
  EXPECT_EQ(r.report.faces_after, 6);
  EXPECT_EQ(r.report.components_after, 2);
  EXPECT_EQ(validate(r.mesh).components, 2);
  // Both fans have the same area: the default (significant) keeps both.
  EXPECT_EQ(repair(m).report.components_removed, 0);
}

TEST(Repair, BowTieIsRefusedWhenSplittingIsOff) {
  RepairOptions o;
  o.split_non_manifold_vertices = false;
  EXPECT_THROW(repair(bow_tie(), o), TopologyError);
}

TEST(Repair, BowTieLargestKeepsOneFan) {
  RepairOptions o;
  o.keep = KeepComponents::Largest;
  const auto r = repair(bow_tie(), o);
  expect_valid(r);
  EXPECT_EQ(r.report.components_before, 2);
  EXPECT_EQ(r.report.components_removed, 1);
  EXPECT_EQ(r.report.faces_in_removed_components, 3);
  EXPECT_EQ(r.report.faces_after, 3);
  EXPECT_EQ(r.report.vertices_after, 5);
}

TEST(Repair, ZeroAreaFaceIsRemoved) {
  // A square cut into three triangles through vertex 4 on its bottom edge,
  // and a flat triangle (1, 4, 0) along that edge.
  MatX3 V(5, 3);
  V << 0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0, 1, 0, 0;
  MatX3i F(4, 3);
  F << 0, 4, 3, 4, 1, 2, 4, 2, 3, 1, 4, 0;
  const Mesh m = make_mesh(V, F);
  ASSERT_EQ(validate(m).degenerate_faces, 1);
  const auto r = repair(m);
  expect_valid(r);
  EXPECT_EQ(r.report.degenerate_faces_removed, 1);
  EXPECT_EQ(r.report.degenerate_faces_left, 0);
  EXPECT_EQ(r.report.faces_after, 3);
  EXPECT_EQ(validate(r.mesh).boundary_loops, 1);
  EXPECT_NEAR(surface_area(r.mesh), 4.0, 1e-12);
}

TEST(Repair, DegenerateFacesAreKeptOnRequest) {
  MatX3 V(5, 3);
  V << 0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0, 1, 0, 0;
  MatX3i F(4, 3);
  F << 0, 4, 3, 4, 1, 2, 4, 2, 3, 1, 4, 0;
  RepairOptions o;
  o.remove_degenerate_faces = false;
  const auto r = repair(make_mesh(V, F), o);
  EXPECT_EQ(r.report.degenerate_faces_removed, 0);
  EXPECT_EQ(r.report.degenerate_faces_left, 1);
  EXPECT_EQ(r.report.faces_after, 4);
  EXPECT_FALSE(r.report.valid);
}

TEST(Repair, NeedleIsCollapsed) {
  // Grid vertex (1,1) moved to within 1e-5 of its neighbour (2,1): the two
  // faces on that edge are needles (edge ratio 1e5).
  Mesh m = test::grid(4, 4, 4.0, 4.0);
  m.set_point(VH(6), Mesh::Point(2 - 1e-5, 1, 0));
  const auto before = validate(m);
  ASSERT_TRUE(before.ok()) << "a needle is not degenerate for validate(); PMP calls it one";
  const auto r = repair(m);
  expect_valid(r);
  EXPECT_EQ(r.report.degenerate_faces_removed, 2);
  EXPECT_EQ(r.report.faces_after, 30);
  EXPECT_EQ(r.report.vertices_after, 24);
  EXPECT_NEAR(surface_area(r.mesh), 16.0, 1e-9);
  // A higher threshold leaves it.
  RepairOptions o;
  o.needle_threshold = 1e6;
  EXPECT_EQ(repair(m, o).report.faces_after, 32);
}

TEST(Repair, CoincidentPointsAreMergedAndTheirFaceDropped) {
  // Vertex 4 of a grid duplicated at the same position, used by one extra
  // face (4, 5, dup): after merging, that face repeats a vertex.
  Soup s = soup_of(test::grid(2, 2));
  s.V.conservativeResize(10, 3);
  s.V.row(9) = s.V.row(4);
  s.faces.push_back({4, 9, 5});
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.duplicate_points_merged, 1);
  EXPECT_EQ(r.report.degenerate_faces_removed, 1);
  EXPECT_EQ(r.report.faces_after, 8);
  EXPECT_EQ(r.report.vertices_after, 9);
}

TEST(Repair, FlippedFaceIsReversed) {
  Soup s = soup_of(test::grid(3, 3));
  std::swap(s.faces[7][1], s.faces[7][2]);
  ASSERT_GT(validate(s.V, s.faces).inconsistent_edges, 0);
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.faces_reoriented, 1);
  EXPECT_EQ(r.report.components_reoriented, 0);
  EXPECT_EQ(r.report.faces_after, 18);
  EXPECT_EQ(faces_up(r.mesh), 18);  // the majority's orientation
}

TEST(Repair, FlippedFirstFaceKeepsTheMajority) {
  // orient_polygon_soup keeps the first face; repair() keeps the majority.
  Soup s = soup_of(test::grid(3, 3));
  std::swap(s.faces[0][1], s.faces[0][2]);
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.faces_reoriented, 1);
  EXPECT_EQ(faces_up(r.mesh), 18);
}

TEST(Repair, InsideOutClosedComponentIsTurnedOutward) {
  Mesh tet = test::tetrahedron();
  Soup s = soup_of(tet);
  for (auto& f : s.faces) std::swap(f[1], f[2]);
  MatX3i F(4, 3);
  for (int f = 0; f < 4; ++f) F.row(f) << s.faces[f][0], s.faces[f][1], s.faces[f][2];
  const Mesh inside_out = make_mesh(s.V, F);
  ASSERT_LT(signed_volume(inside_out), 0.0);
  const auto r = repair(inside_out);
  expect_valid(r);
  EXPECT_EQ(r.report.components_reoriented, 1);
  EXPECT_EQ(r.report.faces_in_reoriented_components, 4);
  EXPECT_EQ(r.report.faces_reoriented, 0);
  EXPECT_GT(signed_volume(r.mesh), 0.0);
  RepairOptions o;
  o.fix_orientation = false;
  const auto kept = repair(inside_out, o);
  EXPECT_EQ(kept.report.components_reoriented, 0);
  EXPECT_LT(signed_volume(kept.mesh), 0.0);
}

TEST(Repair, OpenSurfaceIsNotReorientedNorClosed) {
  // A grid facing −z stays as it is: only closed components have an outside.
  Soup s = soup_of(test::grid(3, 3));
  for (auto& f : s.faces) std::swap(f[1], f[2]);
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.components_reoriented, 0);
  EXPECT_EQ(faces_up(r.mesh), 0);
  EXPECT_EQ(validate(r.mesh).boundary_loops, 1);
}

namespace {

// A 3×3 grid on [0,1]² and, far away, a second mesh: `other`.
Soup two_components(const Mesh& other, const Eigen::Vector3d& shift) {
  Soup a = soup_of(test::grid(3, 3));
  const Soup b = soup_of(other);
  const auto n = static_cast<int>(a.V.rows());
  a.V.conservativeResize(n + b.V.rows(), 3);
  for (Eigen::Index i = 0; i < b.V.rows(); ++i) a.V.row(n + i) = b.V.row(i) + shift.transpose();
  for (auto f : b.faces) {
    for (int& v : f) v += n;
    a.faces.push_back(f);
  }
  return a;
}

}  // namespace

TEST(Repair, DebrisComponentIsRemovedByDefault) {
  // A triangle of area 1.25e-7 far away: (0.1% of the ~17.3 diagonal)² ≈ 3e-4.
  Mesh speck = test::triangle();
  points(speck) *= 5e-4;
  const Soup s = two_components(speck, {10, 10, 10});
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.components_before, 2);
  EXPECT_EQ(r.report.components_removed, 1);
  EXPECT_EQ(r.report.faces_in_removed_components, 1);
  EXPECT_EQ(r.report.components_after, 1);
  EXPECT_EQ(r.report.faces_after, 18);
  EXPECT_EQ(r.report.vertices_after, 16);
  // Kept with keep = all, and with negligible_size = 0.
  EXPECT_EQ(repair(s.V, s.faces, keep_all()).report.faces_after, 19);
  RepairOptions o;
  o.negligible_size = 0;
  EXPECT_EQ(repair(s.V, s.faces, o).report.components_removed, 0);
}

TEST(Repair, LargestComponentsAreKept) {
  // The grid (18 faces) and an icosphere (80 faces).
  const Soup s = two_components(test::icosphere(1), {5, 0, 0});
  RepairOptions o;
  o.keep = KeepComponents::Largest;
  const auto one = repair(s.V, s.faces, o);
  expect_valid(one);
  EXPECT_EQ(one.report.components_removed, 1);
  EXPECT_EQ(one.report.faces_after, 80);
  EXPECT_EQ(validate(one.mesh).boundary_loops, 0);
  o.keep_count = 2;
  const auto two = repair(s.V, s.faces, o);
  EXPECT_EQ(two.report.components_removed, 0);
  EXPECT_EQ(two.report.faces_after, 98);
  // Both are significant.
  EXPECT_EQ(repair(s.V, s.faces).report.faces_after, 98);
}

TEST(Repair, NonManifoldEdgeIsSplit) {
  // Three triangles on the edge 0–1.
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
  const std::vector<std::vector<int>> faces{{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  ASSERT_EQ(validate(V, faces).non_manifold_edges, 1);
  const auto r = repair(V, faces, keep_all());
  expect_valid(r);
  EXPECT_EQ(r.report.non_manifold_edges_split, 1);
  EXPECT_GE(r.report.vertices_added_by_splitting, 2);
  EXPECT_EQ(r.report.faces_after, 3);
}

TEST(Repair, DuplicateFaceIsRemoved) {
  Soup s = soup_of(test::grid(2, 2));
  s.faces.push_back(s.faces[3]);
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  EXPECT_EQ(r.report.duplicate_faces_removed, 1);
  EXPECT_EQ(r.report.faces_after, 8);
}

TEST(Repair, PolygonsAreTriangulated) {
  MatX3 V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  const auto r = repair(V, {{0, 1, 2, 3}});
  expect_valid(r);
  EXPECT_EQ(r.report.polygons_triangulated, 1);
  EXPECT_EQ(r.report.faces_after, 2);
}

TEST(Repair, ErrorsBeforeAnyWork) {
  EXPECT_THROW(repair(Mesh{}), InvalidInput);
  Mesh vertices_only;
  vertices_only.add_vertex(Mesh::Point(0, 0, 0));
  EXPECT_THROW(repair(vertices_only), InvalidInput);
  Mesh nan = test::grid(2, 2);
  nan.set_point(VH(4), Mesh::Point(std::numeric_limits<double>::quiet_NaN(), 0, 0));
  EXPECT_THROW(repair(nan), InvalidInput);
  MatX3 V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  EXPECT_THROW(repair(V, {{0, 1, 3}}), InvalidInput);
  EXPECT_THROW(repair(V, {{0, 1}}), InvalidInput);
  V(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(repair(V, {{0, 1, 2}}), InvalidInput);
  RepairOptions o;
  o.needle_threshold = 0.5;
  try {
    repair(test::triangle(), o);
    FAIL() << "expected InvalidOption";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.option(), "needle_threshold");
  }
  o = {};
  o.keep_count = 0;
  EXPECT_THROW(repair(test::triangle(), o), InvalidOption);
  o = {};
  o.cap_angle_deg = 90;
  EXPECT_THROW(repair(test::triangle(), o), InvalidOption);
}

TEST(Repair, NothingLeftIsAnError) {
  // Only a flat triangle.
  MatX3 V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  EXPECT_THROW(repair(V, {{0, 1, 2}}), InvalidInput);
}

TEST(RepairJson, OptionsRoundTripAndStrictReading) {
  RepairOptions o;
  o.keep = KeepComponents::Largest;
  o.keep_count = 3;
  o.needle_threshold = 50;
  const nlohmann::json j = o;
  EXPECT_EQ(j["keep"], "largest");
  const auto back = j.get<RepairOptions>();
  EXPECT_EQ(back.keep, KeepComponents::Largest);
  EXPECT_EQ(back.keep_count, 3);
  EXPECT_EQ(back.needle_threshold, 50);
  EXPECT_THROW(nlohmann::json({{"needle", 3}}).get<RepairOptions>(), InvalidOption);
  EXPECT_THROW(nlohmann::json({{"keep", "biggest"}}).get<RepairOptions>(), InvalidOption);
  const nlohmann::json report = repair(test::tetrahedron()).report;
  EXPECT_EQ(report["faces_after"], 4);
  EXPECT_EQ(report["valid"], true);
}

// ---- the real messy meshes (../shared/data) -----------------------------------

TEST(RepairData, Ogre) {
  const auto file = test::data_file("ogre.obj");
  if (!file) GTEST_SKIP() << "ogre.obj not found (../shared/data or $BLEND_DATA)";
  const Mesh m = io::read_mesh(*file);
  const auto before = validate(m);
  ASSERT_EQ(before.non_manifold_vertices, 3);
  ASSERT_EQ(before.degenerate_faces, 4);
  ASSERT_EQ(before.boundary_loops, 14);
  ASSERT_EQ(before.components, 44);
  const auto r = repair(m);
  expect_valid(r);
  for (const auto& line : r.report.changes) std::cout << "  ogre: " << line << "\n";
  // Nine vertices of the file repeat the position of another: merged, they
  // close nine cracks (14 → 5 boundary loops), and the three non-manifold
  // vertices, where cracks met, become manifold.
  EXPECT_EQ(r.report.duplicate_points_merged, 9);
  EXPECT_EQ(r.report.non_manifold_vertices_split, 0);
  EXPECT_GE(r.report.degenerate_faces_removed, 4);
  EXPECT_EQ(r.report.degenerate_faces_left, 0);
  EXPECT_EQ(r.report.isolated_vertices_removed, 0);
  // Open stays open; every part is significant and stays.
  const auto after = validate(r.mesh);
  EXPECT_EQ(after.boundary_loops, 5);
  EXPECT_EQ(r.report.components_removed, 0);
  EXPECT_EQ(after.components, 44);
  EXPECT_EQ(r.report.vertices_after, 62194 - 9);
  EXPECT_EQ(r.report.faces_after, 124008);

  // Without merging, the non-manifold vertices are split instead.
  RepairOptions o;
  o.merge_duplicate_points = false;
  const auto split = repair(m, o);
  expect_valid(split);
  EXPECT_EQ(split.report.non_manifold_vertices_split, 3);
  EXPECT_EQ(split.report.vertices_added_by_splitting, 3);
  EXPECT_EQ(validate(split.mesh).boundary_loops, 13);
  EXPECT_EQ(validate(split.mesh).components, 45);

  // PMP's default negligible size (1%) would drop a 768-face part.
  o = {};
  o.negligible_size = 0.01;
  const auto coarse = repair(m, o);
  EXPECT_EQ(coarse.report.components_removed, 1);
  EXPECT_EQ(coarse.report.faces_in_removed_components, 768);
  // Keeping only the largest keeps 51992 faces.
  o = {};
  o.keep = KeepComponents::Largest;
  const auto largest = repair(m, o);
  expect_valid(largest);
  EXPECT_EQ(largest.report.components_removed, 43);
  EXPECT_EQ(largest.report.faces_after, 51992);
}

TEST(RepairData, BeastAsReadAndAsInTheFile) {
  const auto file = test::data_file("beast.obj");
  if (!file) GTEST_SKIP() << "beast.obj not found (../shared/data or $BLEND_DATA)";
  // Two pairs of quads share their v0–v2 diagonal; the reader splits those
  // along v1–v3 instead (io/mesh_io.h), so no face is lost and the surface
  // is closed. repair() finds nothing to change.
  io::ReadInfo info;
  const Mesh read = io::read_mesh(*file, {}, &info);
  ASSERT_EQ(info.skipped_faces, 0u);
  ASSERT_EQ(validate(read).boundary_loops, 0);
  EXPECT_EQ(read.n_faces(), 64618u);
  const auto r_read = repair(read);
  expect_valid(r_read);
  EXPECT_EQ(validate(r_read.mesh).boundary_loops, 0);
  EXPECT_EQ(r_read.report.faces_after, static_cast<int>(read.n_faces()));
  // The file's own faces as a soup: PMP::triangulate_faces picks diagonals
  // by geometry, and the surface is closed, genus 0, with every face.
  const Soup s = read_obj_soup(*file);
  ASSERT_EQ(s.faces.size(), 32364u);
  const auto r = repair(s.V, s.faces);
  expect_valid(r);
  for (const auto& line : r.report.changes) std::cout << "  beast: " << line << "\n";
  EXPECT_EQ(r.report.polygons_triangulated, 32240);
  EXPECT_EQ(r.report.faces_after, 64618);
  const auto after = validate(r.mesh);
  EXPECT_EQ(after.boundary_loops, 0);
  EXPECT_EQ(after.genus, 0);
  EXPECT_EQ(after.components, 1);
}
