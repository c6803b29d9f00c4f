// Tests of the synthetic generators (libblend/synth/synth.h): topology, orientation,
// analytic geometry, ground truth and determinism.
#include "libblend/synth/synth.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "libblend/core/errors.h"

namespace blend::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- topology / geometry helpers, with OpenMesh directly --------------------

int boundary_loops(const Mesh& mesh) {
  std::set<int> seen;
  int loops = 0;
  for (auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || seen.count(h.idx())) continue;
    ++loops;
    auto g = h;
    do {
      seen.insert(g.idx());
      g = mesh.next_halfedge_handle(g);
    } while (g != h);
  }
  return loops;
}

int euler(const Mesh& mesh) {
  return static_cast<int>(mesh.n_vertices()) - static_cast<int>(mesh.n_edges()) +
         static_cast<int>(mesh.n_faces());
}

bool all_vertices_manifold(const Mesh& mesh) {
  for (auto v : mesh.vertices()) {
    if (!mesh.is_manifold(v) || mesh.is_isolated(v)) return false;
  }
  return true;
}

Eigen::Vector3d pos(const Mesh& mesh, int i) {
  const auto& p = mesh.point(VH(i));
  return {p[0], p[1], p[2]};
}

std::array<int, 3> tri(const Mesh& mesh, FH f) {
  std::array<int, 3> t{};
  int k = 0;
  for (auto v : mesh.fv_range(f)) t[static_cast<size_t>(k++)] = v.idx();
  return t;
}

Eigen::Vector3d area_vector(const Mesh& mesh, FH f) {  // ½ (b−a)×(c−a)
  const auto t = tri(mesh, f);
  const Eigen::Vector3d a = pos(mesh, t[0]), b = pos(mesh, t[1]), c = pos(mesh, t[2]);
  return 0.5 * (b - a).cross(c - a);
}

double min_area(const Mesh& mesh) {
  double m = 1e300;
  for (auto f : mesh.faces()) m = std::min(m, area_vector(mesh, f).norm());
  return m;
}

double total_area(const Mesh& mesh) {
  double s = 0.0;
  for (auto f : mesh.faces()) s += area_vector(mesh, f).norm();
  return s;
}

double signed_volume(const Mesh& mesh) {
  double v = 0.0;
  for (auto f : mesh.faces()) {
    const auto t = tri(mesh, f);
    v += pos(mesh, t[0]).dot(pos(mesh, t[1]).cross(pos(mesh, t[2]))) / 6.0;
  }
  return v;
}

bool has_boundary(const Mesh& mesh) {
  for (auto h : mesh.halfedges())
    if (mesh.is_boundary(h)) return true;
  return false;
}

/// Angle (degrees) at vertex b between b→a and b→c.
double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d u = (a - b).normalized(), w = (c - b).normalized();
  return std::acos(std::clamp(u.dot(w), -1.0, 1.0)) * 180.0 / kPi;
}

/// Radius of the circle through three points.
double circumradius(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double ab = (a - b).norm(), bc = (b - c).norm(), ca = (c - a).norm();
  return ab * bc * ca / (2.0 * (b - a).cross(c - a).norm());
}

void expect_invalid(const std::function<void()>& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected InvalidInput mentioning '" << needle << "'";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' lacks '" << needle << "'";
  }
}

// ---- blade ----------------------------------------------------------------

TEST(SynthBlade, IsClosedManifoldGenusZeroWithOutwardNormals) {
  const BladeOptions o;
  const Mesh m = blade(o);
  EXPECT_EQ(m.n_vertices(), static_cast<size_t>(o.n_around * o.n_span));
  EXPECT_FALSE(has_boundary(m));
  EXPECT_TRUE(all_vertices_manifold(m));
  EXPECT_EQ(euler(m), 2);
  EXPECT_GT(min_area(m), 1e-12);
  EXPECT_GT(signed_volume(m), 0.0);
  // Caps: planar and facing away from the body.
  int top = 0, bottom = 0;
  for (auto f : m.faces()) {
    const auto t = tri(m, f);
    const Eigen::Vector3d n = area_vector(m, f).normalized();
    const double z0 = pos(m, t[0]).z(), z1 = pos(m, t[1]).z(), z2 = pos(m, t[2]).z();
    if (z0 == o.span && z1 == o.span && z2 == o.span) {
      ++top;
      EXPECT_GT(n.z(), 1.0 - 1e-12);
    }
    if (z0 == 0.0 && z1 == 0.0 && z2 == 0.0) {
      ++bottom;
      EXPECT_LT(n.z(), -1.0 + 1e-12);
    }
  }
  EXPECT_EQ(top, o.n_around - 2);
  EXPECT_EQ(bottom, o.n_around - 2);
}

/// Sum of |cap triangle areas| at z = span minus the shoelace area of the tip
/// section polygon: zero iff the cap triangles tile the section without overlap.
double cap_overlap(const Mesh& m, const BladeOptions& o) {
  const int tip = (o.n_span - 1) * o.n_around;
  double poly = 0.0;
  for (int j = 0; j < o.n_around; ++j) {
    const Eigen::Vector3d a = pos(m, tip + j), b = pos(m, tip + (j + 1) % o.n_around);
    poly += 0.5 * (a.x() * b.y() - a.y() * b.x());
  }
  double tris = 0.0;
  for (auto f : m.faces()) {
    const auto t = tri(m, f);
    if (t[0] >= tip && t[1] >= tip && t[2] >= tip) tris += area_vector(m, f).norm();
  }
  return tris - poly;
}

TEST(SynthBlade, ExtremeSectionsStayClosedAndCapsTile) {
  for (double m : {0.0, 0.02, 0.095})
    for (double p : {0.1, 0.4, 0.9})
      for (double t : {0.01, 0.12, 0.4})
        for (int a : {8, 64}) {
          SCOPED_TRACE("m " + std::to_string(m) + " p " + std::to_string(p) + " t " +
                       std::to_string(t) + " n_around " + std::to_string(a));
          const BladeOptions o{
              .max_camber = m, .camber_position = p, .thickness = t, .n_around = a, .n_span = 16};
          const Mesh mesh = blade(o);
          EXPECT_FALSE(has_boundary(mesh));
          EXPECT_EQ(euler(mesh), 2);
          EXPECT_GT(signed_volume(mesh), 0.0);
          EXPECT_GT(min_area(mesh), 0.0);
          EXPECT_NEAR(cap_overlap(mesh, o), 0.0, 1e-12);
        }
}

TEST(SynthBlade, VolumeMatchesNacaSectionArea) {
  // NACA section area (closed TE) = 0.68088·t·c²; with linear taper the
  // volume is 0.68088·t·c0²·span·(τ² + τ + 1)/3.
  for (double twist : {0.0, 15.0}) {
    BladeOptions o{.max_camber = 0.0,
                   .thickness = 0.15,
                   .chord = 1.5,
                   .span = 4.0,
                   .twist_deg = twist,
                   .taper = 0.5,
                   .n_around = 400,
                   .n_span = 60};
    const double tau = o.taper;
    const double expected =
        0.68088 * o.thickness * o.chord * o.chord * o.span * (tau * tau + tau + 1.0) / 3.0;
    EXPECT_NEAR(signed_volume(blade(o)) / expected, 1.0, 1e-3) << twist;
  }
}

TEST(SynthBlade, TrailingEdgeIsASharpWedge) {
  const BladeOptions o;  // NACA 4412: closed-TE wedge ≈ 2·atan(1.211·0.12) ≈ 16.5°
  const Mesh m = blade(o);
  const int A = o.n_around;
  for (int k : {0, o.n_span - 1}) {
    const int te = k * A;
    const double wedge = angle_deg(pos(m, te + 1), pos(m, te), pos(m, te + A - 1));
    EXPECT_GT(wedge, 8.0) << "section " << k;
    EXPECT_LT(wedge, 25.0) << "section " << k;
  }
  // 3-D: the two side faces on the trailing-edge edge fold back on each other.
  const auto he = m.find_halfedge(VH(0), VH(A));
  ASSERT_TRUE(he.is_valid());
  const Eigen::Vector3d n0 = area_vector(m, m.face_handle(he)).normalized();
  const Eigen::Vector3d n1 =
      area_vector(m, m.face_handle(m.opposite_halfedge_handle(he))).normalized();
  EXPECT_GT(std::acos(std::clamp(n0.dot(n1), -1.0, 1.0)) * 180.0 / kPi, 150.0);
}

TEST(SynthBlade, LeadingEdgeIsRoundWithNacaRadius) {
  // Default resolution: the leading-edge vertex is nearly flat (no corner).
  {
    const BladeOptions o;
    const Mesh m = blade(o);
    const int N = o.n_around / 2;
    EXPECT_GT(angle_deg(pos(m, N - 1), pos(m, N), pos(m, N + 1)), 150.0);
  }
  // Fine resolution: circle through the LE vertex and its neighbours has the
  // NACA leading-edge radius 1.1019·t²·c (c = 2 here: the radius scales with chord).
  for (double camber : {0.0, 0.04}) {
    BladeOptions o{.max_camber = camber,
                   .thickness = 0.12,
                   .chord = 2.0,
                   .twist_deg = 0.0,
                   .n_around = 1024,
                   .n_span = 2};
    const Mesh m = blade(o);
    const int N = o.n_around / 2;
    const double r = circumradius(pos(m, N - 1), pos(m, N), pos(m, N + 1));
    // With camber the thickness is laid off normal to the camber line, whose
    // slope at the leading edge is 2m/p: the radius shrinks by cos(atan(2m/p)).
    const double slope = camber > 0.0 ? 2.0 * camber / o.camber_position : 0.0;
    const double expected =
        1.1019 * o.thickness * o.thickness * o.chord * std::cos(std::atan(slope));
    EXPECT_NEAR(r / expected, 1.0, 0.01) << "camber " << camber;
    // The trailing edge, by contrast, has a vanishing radius.
    EXPECT_LT(circumradius(pos(m, 1), pos(m, 0), pos(m, o.n_around - 1)), 0.01 * expected);
  }
}

TEST(SynthBlade, TwistRotatesAndTaperScalesTheTipChord) {
  const BladeOptions o{.chord = 1.2, .span = 2.5, .twist_deg = 27.0, .taper = 0.6};
  const Mesh m = blade(o);
  const int A = o.n_around, N = A / 2, tip = (o.n_span - 1) * A;
  const Eigen::Vector3d root_chord = pos(m, 0) - pos(m, N);
  const Eigen::Vector3d tip_chord = pos(m, tip) - pos(m, tip + N);
  const double rotation =
      std::atan2(root_chord.x() * tip_chord.y() - root_chord.y() * tip_chord.x(),
                 root_chord.x() * tip_chord.x() + root_chord.y() * tip_chord.y());
  EXPECT_NEAR(rotation * 180.0 / kPi, o.twist_deg, 1e-9);
  EXPECT_NEAR(root_chord.norm(), o.chord, 1e-12);
  EXPECT_NEAR(tip_chord.norm(), o.chord * o.taper, 1e-12);
  EXPECT_EQ(pos(m, 0).z(), 0.0);
  EXPECT_EQ(pos(m, tip).z(), o.span);
  // The twist axis point (quarter chord) stays on the z axis.
  const Eigen::Vector3d quarter = pos(m, tip + N) + o.twist_axis * tip_chord;
  EXPECT_NEAR(std::hypot(quarter.x(), quarter.y()), 0.0, 1e-12);
}

TEST(SynthBlade, ResolutionScalesVertexCount) {
  for (int a : {8, 10, 64})
    for (int s : {2, 3, 17}) {
      const Mesh m = blade({.twist_deg = 10.0, .n_around = a, .n_span = s});
      EXPECT_EQ(m.n_vertices(), static_cast<size_t>(a * s));
      EXPECT_EQ(m.n_faces(), static_cast<size_t>(2 * a * (s - 1) + 2 * (a - 2)));
      EXPECT_EQ(euler(m), 2);
    }
}

TEST(SynthBlade, RejectsBadOptions) {
  expect_invalid([] { blade({.n_around = 6}); }, "n_around");
  expect_invalid([] { blade({.n_around = 33}); }, "even");
  expect_invalid([] { blade({.n_span = 1}); }, "n_span");
  expect_invalid([] { blade({.thickness = 0.0}); }, "thickness");
  expect_invalid([] { blade({.chord = std::nan("")}); }, "chord");
  expect_invalid([] { blade({.span = -1.0}); }, "span");
  expect_invalid([] { blade({.taper = 0.0}); }, "taper");
  expect_invalid([] { blade({.max_camber = 0.2}); }, "max_camber");
  expect_invalid([] { blade({.camber_position = 1.0}); }, "camber_position");
  // 15° in one step would let the thin trailing-edge sides cross.
  expect_invalid([] { blade({.thickness = 0.05, .twist_deg = 15.0, .n_span = 2}); }, "n_span >= 4");
}

// ---- cylinder, sphere, plane ---------------------------------------------------

TEST(SynthCylinder, OpenTubeHasTwoBoundaryLoopsAndExactRadius) {
  const CylinderOptions o{.radius = 1.7, .height = 3.0, .n_around = 40, .n_along = 11};
  const Mesh m = cylinder(o);
  EXPECT_EQ(m.n_vertices(), 440u);
  EXPECT_EQ(boundary_loops(m), 2);
  EXPECT_EQ(euler(m), 0);
  EXPECT_TRUE(all_vertices_manifold(m));
  for (auto v : m.vertices()) {
    const Eigen::Vector3d p = pos(m, v.idx());
    EXPECT_NEAR(std::hypot(p.x(), p.y()), o.radius, 1e-12);
    EXPECT_GE(p.z(), 0.0);
    EXPECT_LE(p.z(), o.height);
  }
  for (auto f : m.faces()) {  // outward: normal along the radial direction
    const auto t = tri(m, f);
    Eigen::Vector3d c = (pos(m, t[0]) + pos(m, t[1]) + pos(m, t[2])) / 3.0;
    c.z() = 0.0;
    EXPECT_GT(area_vector(m, f).normalized().dot(c.normalized()), 0.99);
  }
}

TEST(SynthCylinder, CappedIsClosedWithPrismVolume) {
  const CylinderOptions o{
      .radius = 0.8, .height = 2.5, .n_around = 24, .n_along = 5, .capped = true};
  const Mesh m = cylinder(o);
  EXPECT_FALSE(has_boundary(m));
  EXPECT_TRUE(all_vertices_manifold(m));
  EXPECT_EQ(euler(m), 2);
  const double prism =
      0.5 * o.n_around * o.radius * o.radius * std::sin(2 * kPi / o.n_around) * o.height;
  EXPECT_NEAR(signed_volume(m), prism, 1e-12 * prism);
}

TEST(SynthCylinder, RejectsBadOptions) {
  expect_invalid([] { cylinder({.radius = 0.0}); }, "radius");
  expect_invalid([] { cylinder({.height = std::nan("")}); }, "height");
  expect_invalid([] { cylinder({.n_around = 2}); }, "n_around");
  expect_invalid([] { cylinder({.n_along = 1}); }, "n_along");
}

TEST(SynthSphere, IsClosedGenusZeroOnTheRadius) {
  for (int s : {0, 1, 3}) {
    const SphereOptions o{.radius = 2.5, .subdivisions = s};
    const Mesh m = sphere(o);
    EXPECT_EQ(m.n_vertices(), static_cast<size_t>(10 * (1 << (2 * s)) + 2));
    EXPECT_FALSE(has_boundary(m));
    EXPECT_TRUE(all_vertices_manifold(m));
    EXPECT_EQ(euler(m), 2);
    EXPECT_GT(signed_volume(m), 0.0);
    for (auto v : m.vertices()) EXPECT_NEAR(pos(m, v.idx()).norm(), o.radius, 1e-12);
  }
}

TEST(SynthSphere, AreaConvergesToFourPiRSquared) {
  const double R = 1.3, exact = 4.0 * kPi * R * R;
  const double def = std::abs(total_area(sphere({.radius = R})) / exact - 1.0);
  EXPECT_LT(def, 0.01);
  double prev = 1.0;
  for (int s = 0; s <= 5; ++s) {
    const double err = std::abs(total_area(sphere({.radius = R, .subdivisions = s})) / exact - 1.0);
    EXPECT_LT(err, prev) << "subdivisions " << s;
    if (s > 0) {
      EXPECT_LT(err, 0.35 * prev) << "subdivisions " << s;  // ~4× per level
    }
    prev = err;
  }
  EXPECT_LT(prev, 1e-3);
}

TEST(SynthSphere, RejectsBadOptions) {
  expect_invalid([] { sphere({.radius = -1.0}); }, "radius");
  expect_invalid([] { sphere({.subdivisions = -1}); }, "subdivisions");
  expect_invalid([] { sphere({.subdivisions = 11}); }, "subdivisions");
}

TEST(SynthPlane, IsAFlatGridWithUpwardNormals) {
  const PlaneOptions o{.size_x = 2.0, .size_y = 0.5, .nx = 9, .ny = 4};
  const Mesh m = plane(o);
  EXPECT_EQ(m.n_vertices(), 36u);
  EXPECT_EQ(m.n_faces(), 48u);
  EXPECT_EQ(boundary_loops(m), 1);
  EXPECT_EQ(euler(m), 1);
  for (auto v : m.vertices()) EXPECT_EQ(pos(m, v.idx()).z(), 0.0);
  for (auto f : m.faces()) EXPECT_GT(area_vector(m, f).z(), 0.0);
  EXPECT_NEAR(total_area(m), 1.0, 1e-12);
  expect_invalid([] { plane({.nx = 1}); }, "nx");
  expect_invalid([] { plane({.size_y = 0.0}); }, "size_y");
}

// ---- patches ----------------------------------------------------------------

enum class Gen { bump, scratch, cage, noise };
const Gen kGens[] = {Gen::bump, Gen::scratch, Gen::cage, Gen::noise};
const char* name(Gen g) {
  switch (g) {
    case Gen::bump:
      return "bump";
    case Gen::scratch:
      return "scratch";
    case Gen::cage:
      return "cage";
    case Gen::noise:
      return "noise";
  }
  return "?";
}

Patch generate(Gen g, const PatchOptions& p) {
  switch (g) {
    case Gen::bump:
      return bump_patch({.patch = p});
    case Gen::scratch:
      return scratch_patch({.patch = p});
    case Gen::cage:
      return cage_patch({.patch = p});
    case Gen::noise:
      return noise_patch({.patch = p});
  }
  return {};
}

std::vector<PatchOptions> all_layouts(int resolution) {
  std::vector<PatchOptions> out;
  for (auto shape : {PatchShape::square, PatchShape::disk})
    for (auto support : {SupportKind::flat, SupportKind::cylinder, SupportKind::sphere})
      out.push_back({.shape = shape,
                     .resolution = resolution,
                     .support = support,
                     .support_radius = 1.5,
                     .seed = 7});
  return out;
}

std::string label(Gen g, const PatchOptions& p) {
  return std::string(name(g)) + (p.shape == PatchShape::square ? " square" : " disk") +
         (p.support == SupportKind::flat       ? " flat"
          : p.support == SupportKind::cylinder ? " cylinder"
                                               : " sphere");
}

TEST(SynthPatch, EveryGeneratorShapeAndSupportGivesAnOrientedDisk) {
  for (Gen g : kGens)
    for (const auto& opt : all_layouts(41)) {
      SCOPED_TRACE(label(g, opt));
      const Patch p = generate(g, opt);
      const Mesh& m = p.mesh;
      const auto n = m.n_vertices();
      ASSERT_EQ(p.feature_mask.size(), n);
      ASSERT_EQ(p.feature_id.size(), n);
      ASSERT_EQ(p.height.size(), n);
      ASSERT_EQ(static_cast<size_t>(p.support.rows()), n);
      ASSERT_EQ(static_cast<size_t>(p.normal.rows()), n);
      ASSERT_EQ(static_cast<size_t>(p.uv.rows()), n);
      EXPECT_EQ(boundary_loops(m), 1);
      EXPECT_EQ(euler(m), 1);
      EXPECT_TRUE(all_vertices_manifold(m));
      EXPECT_GT(min_area(m), 1e-8);
      // p = support + h·n, n unit.
      double worst = 0.0;
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d s = p.support.row(static_cast<Eigen::Index>(i)).transpose();
        const Eigen::Vector3d nn = p.normal.row(static_cast<Eigen::Index>(i)).transpose();
        EXPECT_NEAR(nn.norm(), 1.0, 1e-12);
        worst = std::max(worst, (pos(m, static_cast<int>(i)) - s - p.height[i] * nn).norm());
      }
      EXPECT_LT(worst, 1e-12);
      // Orientation: every face with positive (u, v) area faces along the
      // support normal; only vertical cage walls have zero (u, v) area.
      int walls = 0;
      for (auto f : m.faces()) {
        const auto t = tri(m, f);
        const Eigen::Vector2d a = p.uv.row(t[0]).transpose(), b = p.uv.row(t[1]).transpose(),
                              c = p.uv.row(t[2]).transpose();
        const Eigen::Vector2d u = b - a, w = c - a;
        const double uv_area = 0.5 * (u.x() * w.y() - u.y() * w.x());
        if (std::abs(uv_area) < 1e-15) {
          ++walls;
          continue;
        }
        EXPECT_GT(uv_area, 0.0);
        const Eigen::Vector3d nn = p.normal.row(t[0]).transpose();
        EXPECT_GT(area_vector(m, f).normalized().dot(nn), 0.0);
      }
      if (g != Gen::cage || opt.shape == PatchShape::disk) {
        EXPECT_EQ(walls, 0);
      } else {
        EXPECT_GT(walls, 0);
      }
      // Ground-truth consistency.
      for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(p.feature_mask[i] != 0, p.feature_id[i] >= 0);
        EXPECT_LT(p.feature_id[i], static_cast<int>(p.features.size()));
      }
    }
}

TEST(SynthPatch, SupportLiesOnTheAnalyticSurface) {
  for (Gen g : kGens)
    for (const auto& opt : all_layouts(25)) {
      SCOPED_TRACE(label(g, opt));
      const Patch p = generate(g, opt);
      const double R = opt.support_radius;
      for (Eigen::Index i = 0; i < p.support.rows(); ++i) {
        const Eigen::Vector3d s = p.support.row(i).transpose();
        switch (opt.support) {
          case SupportKind::flat:
            EXPECT_EQ(s.z(), 0.0);
            break;
          case SupportKind::cylinder:  // axis: parallel to y through (0, 0, −R)
            EXPECT_NEAR(std::hypot(s.x(), s.z() + R), R, 1e-12);
            EXPECT_DOUBLE_EQ(s.y(), p.uv(i, 1));
            break;
          case SupportKind::sphere:  // centre (0, 0, −R)
            EXPECT_NEAR((s - Eigen::Vector3d(0, 0, -R)).norm(), R, 1e-12);
            break;
        }
      }
    }
}

TEST(SynthPatch, SameSeedIsIdenticalAndOtherSeedDiffers) {
  for (Gen g : kGens)
    for (auto shape : {PatchShape::square, PatchShape::disk}) {
      SCOPED_TRACE(std::string(name(g)) + (shape == PatchShape::square ? " square" : " disk"));
      const PatchOptions a{.shape = shape, .resolution = 33, .seed = 11};
      PatchOptions b = a;
      b.seed = 12;
      const Patch p1 = generate(g, a), p2 = generate(g, a), p3 = generate(g, b);
      ASSERT_EQ(p1.mesh.n_vertices(), p2.mesh.n_vertices());
      EXPECT_TRUE(points(p1.mesh) == points(p2.mesh));
      EXPECT_EQ(p1.feature_mask, p2.feature_mask);
      EXPECT_EQ(p1.height, p2.height);
      if (p1.mesh.n_vertices() == p3.mesh.n_vertices()) {
        EXPECT_GT((points(p1.mesh) - points(p3.mesh)).cwiseAbs().maxCoeff(), 1e-4);
      }
      EXPECT_NE(p1.height, p3.height);
    }
}

TEST(SynthPatch, ResolutionScalesVertexCount) {
  for (int r : {3, 9, 10, 64}) {
    const int K = r / 2;
    EXPECT_EQ(bump_patch({.patch = {.resolution = r}, .count = 0}).mesh.n_vertices(),
              static_cast<size_t>(r * r));
    EXPECT_EQ(bump_patch({.patch = {.shape = PatchShape::disk, .resolution = r}, .count = 0})
                  .mesh.n_vertices(),
              static_cast<size_t>(1 + 3 * K * (K + 1)));
  }
}

TEST(SynthPatch, RejectsBadOptions) {
  expect_invalid([] { bump_patch({.patch = {.resolution = 2}}); }, "resolution");
  expect_invalid([] { bump_patch({.patch = {.size = 0.0}}); }, "size");
  expect_invalid([] { noise_patch({.patch = {.size = std::nan("")}}); }, "size");
  expect_invalid([] { bump_patch({.patch = {.mask_fraction = 0.0}}); }, "mask_fraction");
  expect_invalid(
      [] {
        bump_patch(
            {.patch = {.size = 7.0, .support = SupportKind::cylinder, .support_radius = 1.0}});
      },
      "cylinder");
  expect_invalid(
      [] {
        bump_patch({.patch = {.size = 2.5, .support = SupportKind::sphere, .support_radius = 1.0}});
      },
      "hemisphere");
  expect_invalid(
      [] { bump_patch({.patch = {.support = SupportKind::sphere, .support_radius = -1.0}}); },
      "support_radius");
  expect_invalid([] { bump_patch({.sigma = -0.1}); }, "sigma");
  expect_invalid([] { bump_patch({.amplitude = 0.0}); }, "amplitude");
  expect_invalid([] { bump_patch({.count = 50, .sigma = 0.05}); }, "placed only");
  expect_invalid([] { bump_patch({.count = -1}); }, "count");
  expect_invalid([] { scratch_patch({.width = 0.0}); }, "width");
  expect_invalid([] { scratch_patch({.fade = 0.0}); }, "fade");
  expect_invalid([] { scratch_patch({.max_bend_deg = 120.0}); }, "max_bend_deg");
  expect_invalid([] { scratch_patch({.count = 40}); }, "placed only");
  expect_invalid([] { cage_patch({.side = 0.001}); }, "grid spacing");
  expect_invalid([] { cage_patch({.height = 0.0}); }, "height");
  expect_invalid([] { cage_patch({.count = 30}); }, "placed only");
  expect_invalid([] { noise_patch({.octaves = 0}); }, "octaves");
  expect_invalid([] { noise_patch({.wavelength = -1.0}); }, "wavelength");
  expect_invalid([] { noise_patch({.band = 0.3}); }, "band");
  // A dent deeper than the curved support's radius would turn it inside out.
  expect_invalid(
      [] {
        bump_patch(
            {.patch = {.support = SupportKind::sphere, .support_radius = 0.8}, .amplitude = -1.0});
      },
      "radius");
}

// ---- bumps -------------------------------------------------------------------

TEST(SynthBump, PeaksReachTheAmplitudeAndMaskFollowsHeight) {
  const BumpOptions o{
      .patch = {.resolution = 129, .seed = 3}, .count = 4, .amplitude = 0.04, .sigma = 0.05};
  const Patch p = bump_patch(o);
  ASSERT_EQ(p.features.size(), 4u);
  std::vector<double> peak(4, 0.0);
  int masked = 0;
  for (size_t i = 0; i < p.height.size(); ++i) {
    const Eigen::Vector2d uv = p.uv.row(static_cast<Eigen::Index>(i)).transpose();
    double sum = 0.0;
    for (const auto& f : p.features) sum += feature_height(f, uv);
    EXPECT_NEAR(p.height[i], sum, 1e-15);
    EXPECT_EQ(p.feature_mask[i] != 0, std::abs(p.height[i]) > o.patch.mask_fraction * o.amplitude);
    EXPECT_LE(p.height[i], o.amplitude * (1.0 + 1e-6));
    EXPECT_GE(p.height[i], 0.0);
    if (p.feature_id[i] >= 0) {
      peak[static_cast<size_t>(p.feature_id[i])] =
          std::max(peak[static_cast<size_t>(p.feature_id[i])], p.height[i]);
    }
    masked += p.feature_mask[i];
  }
  // Spacing 1/128 vs σ = 0.05: the nearest vertex is within ½√2 spacing.
  for (double pk : peak) EXPECT_GT(pk, 0.99 * o.amplitude);
  // Each mask disk has radius σ·sqrt(2 ln 50) ≈ 2.8σ: area ≈ 4·π·(2.8σ)².
  const double expected = 4.0 * kPi * std::pow(p.features[0].radius, 2) * 128.0 * 128.0;
  EXPECT_NEAR(masked / expected, 1.0, 0.05);
  // The boundary is smooth (no feature there).
  for (auto v : p.mesh.vertices()) {
    if (p.mesh.is_boundary(v)) {
      EXPECT_EQ(p.feature_mask[static_cast<size_t>(v.idx())], 0);
    }
  }
}

TEST(SynthBump, BumpsDoNotOverlapAndStayInside) {
  for (auto shape : {PatchShape::square, PatchShape::disk})
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const BumpOptions o{.patch = {.shape = shape, .seed = seed}, .count = 6, .sigma = 0.03};
      const Patch p = bump_patch(o);
      ASSERT_EQ(p.features.size(), 6u);
      for (size_t a = 0; a < p.features.size(); ++a) {
        const Eigen::Vector2d c = p.features[a].center;
        const double d =
            shape == PatchShape::square ? 0.5 - c.cwiseAbs().maxCoeff() : 0.5 - c.norm();
        EXPECT_GE(d, 3.0 * o.sigma - 1e-15);
        for (size_t b = 0; b < a; ++b) EXPECT_GE((c - p.features[b].center).norm(), 6.0 * o.sigma);
      }
    }
}

TEST(SynthBump, NegativeAmplitudeMakesDents) {
  const Patch p = bump_patch({.patch = {.resolution = 65}, .count = 2, .amplitude = -0.03});
  EXPECT_LT(*std::min_element(p.height.begin(), p.height.end()), -0.9 * 0.03);
  EXPECT_LE(*std::max_element(p.height.begin(), p.height.end()), 0.0);
}

// ---- scratches -------------------------------------------------------------------

TEST(SynthScratch, GroovesAreNegativeAndReachTheDepth) {
  const ScratchOptions o{.patch = {.resolution = 257, .seed = 5},
                         .count = 3,
                         .length = 0.4,
                         .width = 0.03,
                         .depth = 0.008};
  const Patch p = scratch_patch(o);
  ASSERT_EQ(p.features.size(), 3u);
  std::vector<double> deepest(3, 0.0);
  for (size_t i = 0; i < p.height.size(); ++i) {
    EXPECT_LE(p.height[i], 0.0);
    EXPECT_GE(p.height[i], -o.depth * (1.0 + 1e-9));
    EXPECT_EQ(p.feature_mask[i] != 0, -p.height[i] > o.patch.mask_fraction * o.depth);
    if (p.feature_id[i] >= 0) {
      auto& d = deepest[static_cast<size_t>(p.feature_id[i])];
      d = std::min(d, p.height[i]);
    }
  }
  // σ = width/4 = 0.0075 vs half spacing 0.002: sampled depth ≥ 0.96·depth.
  for (double d : deepest) EXPECT_LT(d, -0.95 * o.depth);
  for (const auto& f : p.features) {
    EXPECT_EQ(f.kind, FeatureKind::scratch);
    EXPECT_EQ(feature_height(f, f.center), -o.depth);
    EXPECT_LE(std::abs(f.bend), o.max_bend_deg * kPi / 180.0);
    EXPECT_NEAR(f.direction.norm(), 1.0, 1e-12);
    // Narrow: a few widths to the side of the midpoint there is no groove.
    const Eigen::Vector2d side(-f.direction.y(), f.direction.x());
    EXPECT_GT(feature_height(f, f.center + 2.0 * o.width * side), -1e-6 * o.depth);
  }
  // The grooves are narrow: only a small fraction of the patch is marked.
  const auto marked =
      static_cast<double>(std::count(p.feature_mask.begin(), p.feature_mask.end(), 1));
  EXPECT_LT(marked / static_cast<double>(p.height.size()), 0.1);
  EXPECT_GT(marked, 0.0);
}

TEST(SynthScratch, StraightGroovesFadeAtTheirEnds) {
  const ScratchOptions o{.patch = {.seed = 9}, .count = 2, .max_bend_deg = 0.0};
  const Patch p = scratch_patch(o);
  for (const auto& f : p.features) {
    EXPECT_EQ(f.bend, 0.0);
    const double half = 0.5 * f.length;
    EXPECT_NEAR(feature_height(f, f.center + half * f.direction), 0.0, 1e-20);
    EXPECT_EQ(feature_height(f, f.center - (half + 0.01) * f.direction), 0.0);
    // Fully deep over the middle, partly faded inside the fade zone.
    EXPECT_NEAR(feature_height(f, f.center + 0.25 * half * f.direction), -o.depth, 1e-15);
    const double mid_fade =
        feature_height(f, f.center + (half - 0.5 * o.fade * f.length) * f.direction);
    EXPECT_NEAR(mid_fade, -0.5 * o.depth, 1e-12);  // smoothstep(½) = ½
  }
}

// ---- cages -------------------------------------------------------------------------

TEST(SynthCage, FootprintIsLiftedByExactlyTheHeightWithVerticalWalls) {
  const CageOptions o{
      .patch = {.resolution = 81, .seed = 4}, .count = 3, .side = 0.15, .height = 0.05};
  const Patch p = cage_patch(o);
  ASSERT_EQ(p.features.size(), 3u);
  const int n = o.patch.resolution;
  const double h = o.patch.size / (n - 1);
  const long long m = std::llround(o.side / h), L = std::max(1LL, std::llround(o.height / h));
  EXPECT_EQ(p.mesh.n_vertices(), static_cast<size_t>(n * n + 3 * 4 * m * L));
  for (const auto& f : p.features) EXPECT_NEAR(f.width, static_cast<double>(m) * h, 1e-12);
  int interior = 0;
  for (size_t i = 0; i < p.height.size(); ++i) {
    const Eigen::Vector2d uv = p.uv.row(static_cast<Eigen::Index>(i)).transpose();
    int inside = -1, closed = -1;
    for (size_t k = 0; k < p.features.size(); ++k) {
      const Eigen::Vector2d d = (uv - p.features[k].center).cwiseAbs();
      const double half = 0.5 * p.features[k].width;
      if (d.maxCoeff() < half - 1e-9) inside = static_cast<int>(k);
      if (d.maxCoeff() <= half + 1e-9) closed = static_cast<int>(k);
    }
    EXPECT_EQ(p.feature_id[i], closed);
    if (inside >= 0) {
      ++interior;
      EXPECT_EQ(p.height[i], o.height);
      EXPECT_EQ(pos(p.mesh, static_cast<int>(i)).z(), o.height);
    } else if (closed >= 0) {
      EXPECT_GE(p.height[i], 0.0);
      EXPECT_LE(p.height[i], o.height);
    } else {
      EXPECT_EQ(p.height[i], 0.0);
    }
  }
  EXPECT_EQ(interior, static_cast<int>(3 * (m - 1) * (m - 1)));
  // Walls are exactly vertical and there are 2·4m·L wall triangles per cage.
  int vertical = 0;
  for (auto f : p.mesh.faces())
    if (std::abs(area_vector(p.mesh, f).normalized().z()) < 1e-12) ++vertical;
  EXPECT_EQ(vertical, static_cast<int>(3 * 8 * m * L));
  // Footprint borders sit on grid lines.
  for (const auto& f : p.features) {
    const double i0 = (f.center.x() - 0.5 * f.width + 0.5) / h;
    EXPECT_NEAR(i0, std::round(i0), 1e-9);
  }
}

TEST(SynthCage, LiftedFootprintsOnDiskAndCurvedSupport) {
  for (auto shape : {PatchShape::disk, PatchShape::square})
    for (auto support : {SupportKind::flat, SupportKind::cylinder}) {
      const CageOptions o{.patch = {.shape = shape, .resolution = 61, .support = support},
                          .count = 2,
                          .side = 0.15,
                          .height = 0.04,
                          .vertical_walls = false};
      const Patch p = cage_patch(o);
      ASSERT_EQ(p.mesh.n_vertices(), shape == PatchShape::square ? 61u * 61u : 1u + 3u * 30u * 31u);
      EXPECT_EQ(euler(p.mesh), 1);
      ASSERT_EQ(p.features.size(), 2u);
      int lifted = 0;
      for (size_t i = 0; i < p.height.size(); ++i) {
        EXPECT_TRUE(p.height[i] == 0.0 || p.height[i] == o.height);
        EXPECT_EQ(p.feature_mask[i] != 0, p.height[i] == o.height);
        lifted += p.height[i] == o.height;
      }
      EXPECT_GT(lifted, 20);
    }
}

// ---- noise ---------------------------------------------------------------------

TEST(SynthNoise, BoundedNonTrivialAndFadedToZeroInTheBand) {
  for (auto shape : {PatchShape::square, PatchShape::disk}) {
    const NoiseOptions o{
        .patch = {.shape = shape, .resolution = 101, .seed = 2}, .amplitude = 0.02, .band = 0.06};
    const Patch p = noise_patch(o);
    ASSERT_EQ(p.features.size(), 1u);
    double sum = 0.0, sum2 = 0.0;
    for (size_t i = 0; i < p.height.size(); ++i) {
      const Eigen::Vector2d uv = p.uv.row(static_cast<Eigen::Index>(i)).transpose();
      const double d =
          shape == PatchShape::square ? 0.5 - uv.cwiseAbs().maxCoeff() : 0.5 - uv.norm();
      EXPECT_LE(std::abs(p.height[i]), o.amplitude);
      EXPECT_EQ(p.feature_mask[i] != 0, d > o.band);
      if (d <= o.band) {
        EXPECT_EQ(p.height[i], 0.0);
      }
      if (d >= 2.0 * o.band) {
        EXPECT_NEAR(p.height[i], feature_height(p.features[0], uv), 1e-15);
      }
      sum += p.height[i];
      sum2 += p.height[i] * p.height[i];
    }
    const double N = static_cast<double>(p.height.size());
    const double stddev = std::sqrt(sum2 / N - (sum / N) * (sum / N));
    EXPECT_GT(stddev, 0.05 * o.amplitude);
  }
}

TEST(SynthNoise, OctavesAddFinerDetail) {
  // More octaves ⇒ rougher: larger mean squared difference between neighbours.
  auto roughness = [](int octaves) {
    const Patch p = noise_patch({.patch = {.resolution = 129}, .octaves = octaves});
    double s = 0.0;
    for (auto e : p.mesh.edges()) {
      const auto h = p.mesh.halfedge_handle(e, 0);
      const double d = p.height[static_cast<size_t>(p.mesh.to_vertex_handle(h).idx())] -
                       p.height[static_cast<size_t>(p.mesh.from_vertex_handle(h).idx())];
      s += d * d;
    }
    return s;
  };
  const double r1 = roughness(1), r4 = roughness(4);
  EXPECT_GT(r4, r1);
}

}  // namespace
}  // namespace blend::synth
