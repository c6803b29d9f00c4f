#pragma once
// Shared helpers for the test suites: tiny meshes built in code and the
// location of the shared research meshes.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>

#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"

namespace blend::test {

/// Directory of the shared meshes: $BLEND_DATA, else ../shared/data relative
/// to the project root; std::nullopt when neither exists.
std::optional<std::string> data_dir();

/// Path of a shared mesh, or std::nullopt (callers GTEST_SKIP with a message).
std::optional<std::string> data_file(const std::string& name);

/// synth::bump_patch(o) with the first seed (from o.patch.seed on, at most
/// 1000 tries) whose every bump centre lies at least margin_sigmas · σ
/// inside the square patch, so that each bump's tail stays in the patch.
synth::Patch interior_bump_patch(synth::BumpOptions o, double margin_sigmas);

/// Runs the built blend program with `args` (a shell-quoted string);
/// returns its exit code and stdout+stderr.
struct ProgramResult {
  int code = -1;
  std::string output;
};
ProgramResult run_blend(const std::string& args);
/// Runs a shell command line; its exit code and stdout + stderr.
ProgramResult run_shell(const std::string& command);

/// Regular grid of (nx+1)×(ny+1) vertices on [0,sx]×[0,sy] in z = 0, each
/// cell split into two triangles, counter-clockwise (normals +z).
Mesh grid(int nx, int ny, double sx = 1.0, double sy = 1.0);

/// Symmetric tridiagonal n×n matrix: `diag` on the diagonal, `off` beside
/// it. Diagonal 1, off-diagonal 2 is indefinite with a positive diagonal
/// (eigenvalues 1 + 4cos(kπ/(n+1))).
Eigen::SparseMatrix<double> tridiagonal(int n, double diag, double off);

/// Single triangle (0,0,0), (1,0,0), (0,1,0).
Mesh triangle();

/// Regular tetrahedron, closed, outward normals.
Mesh tetrahedron();

/// Unit icosphere after `subdivisions` 1:4 splits, projected on the sphere.
Mesh icosphere(int subdivisions);

/// Moves a patch built in z = 0 facing +z so that it faces along the base
/// normal n at `at`, `gap` above it, its local x along `tangent` (projected
/// onto the tangent plane): a rigid motion.
void place(Mesh& patch, const Eigen::Vector3d& at, const Eigen::Vector3d& n,
           const Eigen::Vector3d& tangent, double gap);

/// Fixture with a fresh, empty temporary directory per test
/// (<tmp>/blend-<suite>-<test>), removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;
  /// Path of `name` inside the directory.
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

}  // namespace blend::test
