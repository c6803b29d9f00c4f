// Mesh-side parameterization (libblend/pipeline/parameterize.h): topology checks with
// the library's error types, orientation, distortion reporting, and the
// real camelhead.off disk.
#include "libblend/pipeline/parameterize.h"

#include <gtest/gtest.h>

#include <OpenMesh/Core/IO/MeshIO.hh>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

namespace {

using blend::Mesh;
using blend::parameterize;

Mesh bump_on_cylinder(int resolution) {
  blend::synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.support = blend::synth::SupportKind::cylinder;
  o.patch.support_radius = 1.0;
  o.count = 2;
  o.amplitude = 0.05;
  return blend::synth::bump_patch(o).mesh;
}

TEST(Parameterize, DevelopableSupportIsFlattenedIsometrically) {
  blend::synth::BumpOptions o;
  o.patch.resolution = 17;
  o.patch.support = blend::synth::SupportKind::cylinder;
  o.patch.support_radius = 0.7;
  o.count = 0;
  const auto p = blend::synth::bump_patch(o);
  const Mesh support = blend::with_points(p.mesh, p.support);
  const auto r = parameterize(support, {.arap = {.max_iterations = 20000,
                                                 .relative_tolerance = 0.0,
                                                 .energy_tolerance = 1e-20}});
  EXPECT_TRUE(r.report.converged);
  EXPECT_LE(r.distortion.edge_length_error_max, 1e-6);
  EXPECT_EQ(r.distortion.flipped, 0);
}

TEST(Parameterize, KeepsTheOrientationOfTheNormals) {
  const Mesh m = bump_on_cylinder(33);
  const auto r = parameterize(m, {.arap = {.max_iterations = 100}});
  const auto a = blend::solvers::signed_uv_areas(blend::faces(m), r.uv);
  EXPECT_GT(a.minCoeff(), 0.0);
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_EQ(r.distortion.flipped, 0);
  EXPECT_TRUE(r.report.converged) << to_string(r.report.stop);
  // The UV mesh's normals are +z everywhere.
  const Mesh uvm = blend::uv_mesh(m, r.uv);
  const blend::MatX3 n = blend::face_normals(uvm);
  EXPECT_GT(n.col(2).minCoeff(), 0.999999);
  // Mild bumps: little distortion.
  EXPECT_LT(r.distortion.area_max, 1.5);
  EXPECT_LT(r.distortion.symmetric_dirichlet, 4.1);

  // Reversed faces (normals flipped): positive w.r.t. the reversed faces.
  blend::MatX3i F = blend::faces(m);
  F.col(1).swap(F.col(2));
  const Mesh rev = blend::make_mesh(blend::points(m), F);
  const auto rr = parameterize(rev, {.arap = {.max_iterations = 100}});
  EXPECT_GT(blend::solvers::signed_uv_areas(F, rr.uv).minCoeff(), 0.0);
}

void print(const char* label, const blend::ParameterizeResult& r) {
  const auto& d = r.distortion;
  std::printf(
      "camelhead %s: stop %s after %d iterations (converged %d), E %.4g -> %.4g, flipped %d, "
      "area distortion max %.4g mean %.4g, conformal max %.4g mean %.4g, angle error max %.2f "
      "mean %.3f deg, symmetric Dirichlet %.5g, %.3f s/iteration\n",
      label, to_string(r.report.stop).c_str(), r.report.iterations, r.report.converged,
      r.report.initial_energy, r.report.energy, d.flipped, d.area_max, d.area_mean,
      d.conformal_max, d.conformal_mean, d.angle_error_deg_max, d.angle_error_deg_mean,
      d.symmetric_dirichlet, r.report.seconds_per_iteration());
}

TEST(Parameterize, CamelheadConvergesWithoutFlippedTriangles) {
  const auto path = blend::test::data_file("camelhead.off");
  if (!path) GTEST_SKIP() << "camelhead.off not found (set BLEND_DATA)";
  Mesh m;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(m, *path));
  const blend::MatX3i F = blend::faces(m);

  // Symmetric Dirichlet (barrier energy, SLIM): converges, injective, with
  // bounded distortion.
  const auto r = parameterize(
      m, {.arap = {.init = blend::solvers::ArapInit::harmonic,
                   .energy = blend::solvers::ParamEnergy::symmetric_dirichlet,
                   .max_iterations = 200, .relative_tolerance = 1e-4},
          .what = "camelhead"});
  print("symmetric Dirichlet", r);
  EXPECT_TRUE(r.report.converged) << to_string(r.report.stop);
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_EQ(r.distortion.flipped, 0);
  EXPECT_GT(blend::solvers::signed_uv_areas(F, r.uv).minCoeff(), 0.0);
  EXPECT_LT(r.distortion.area_max, 50.0);
  EXPECT_LT(r.distortion.symmetric_dirichlet, 10.0);

  // ARAP: zero flips too, but its unconstrained minimum has flipped
  // triangles (the peers leave ~700), so the injective iterations report
  // `blocked` rather than pretending to converge.
  const auto a = parameterize(m, {.arap = {.max_iterations = 300}, .what = "camelhead"});
  print("ARAP", a);
  EXPECT_EQ(a.report.flipped, 0);
  EXPECT_EQ(a.distortion.flipped, 0);
  EXPECT_GT(blend::solvers::signed_uv_areas(F, a.uv).minCoeff(), 0.0);
  EXPECT_LE(a.report.energy, a.report.initial_energy);
  EXPECT_EQ(a.report.stop, blend::solvers::ArapStop::blocked);
  EXPECT_FALSE(a.report.converged);
}

TEST(Parameterize, RefusesMeshesThatAreNotDisks) {
  const Mesh tube = blend::synth::cylinder({.n_around = 16, .n_along = 5});
  try {
    parameterize(tube, {.what = "base region"});
    FAIL();
  } catch (const blend::TopologyError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("base region"), std::string::npos) << msg;
    EXPECT_NE(msg.find("2 boundary loop"), std::string::npos) << msg;
  }
  EXPECT_THROW(parameterize(blend::test::icosphere(1)), blend::TopologyError);
  // Two disjoint disks: one boundary loop each, two components.
  const Mesh g = blend::test::grid(2, 2);
  blend::MatX3 V(2 * g.n_vertices(), 3);
  V << blend::points(g), blend::points(g).rowwise() + Eigen::RowVector3d(5, 0, 0);
  blend::MatX3i F(2 * g.n_faces(), 3);
  const blend::MatX3i Fg = blend::faces(g);
  F << Fg, Fg.array() + static_cast<int>(g.n_vertices());
  EXPECT_THROW(parameterize(blend::make_mesh(V, F)), blend::TopologyError);
}

TEST(Parameterize, RefusesInvalidInput) {
  Mesh m = blend::test::grid(3, 3);
  {
    Mesh iso = m;
    iso.add_vertex(Mesh::Point(9, 9, 9));
    EXPECT_THROW(parameterize(iso), blend::InvalidInput);
  }
  {
    Mesh nan = m;
    blend::points(nan)(5, 2) = std::nan("");
    EXPECT_THROW(parameterize(nan), blend::InvalidInput);
  }
  EXPECT_THROW(parameterize(m, {.arap = {.max_iterations = -1}}), blend::InvalidInput);
  EXPECT_THROW(parameterize(m, {.arap = {.backend = "nope"}}), blend::InvalidInput);
  EXPECT_THROW(blend::uv_mesh(m, blend::solvers::MatX2(3, 2)), blend::InvalidInput);
}

}  // namespace
