#pragma once
// Shared helpers for the test suites: tiny meshes built in code and the
// location of the shared research meshes.
#include <optional>
#include <string>

#include "libblend/mesh.h"

namespace blend::test {

/// Directory of the shared meshes: $BLEND_DATA, else ../shared/data relative
/// to the project root; std::nullopt when neither exists.
std::optional<std::string> data_dir();

/// Path of a shared mesh, or std::nullopt (callers GTEST_SKIP with a message).
std::optional<std::string> data_file(const std::string& name);

/// Runs the built blend program with `args` (a shell-quoted string);
/// returns its exit code and stdout+stderr.
struct ProgramResult {
  int code = -1;
  std::string output;
};
ProgramResult run_blend(const std::string& args);

/// Regular grid of (nx+1)×(ny+1) vertices on [0,sx]×[0,sy] in z = 0, each
/// cell split into two triangles, counter-clockwise (normals +z).
Mesh grid(int nx, int ny, double sx = 1.0, double sy = 1.0);

/// Single triangle (0,0,0), (1,0,0), (0,1,0).
Mesh triangle();

/// Regular tetrahedron, closed, outward normals.
Mesh tetrahedron();

/// Unit icosphere after `subdivisions` 1:4 splits, projected on the sphere.
Mesh icosphere(int subdivisions);

}  // namespace blend::test
