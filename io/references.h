#pragma once
// Placement reference files (JSON):
//
//   {"references": [
//      {"patch": 12, "base": 3456},                              // vertex → vertex
//      {"patch": 40, "base_face": 812, "bary": [0.2, 0.3, 0.5]}  // vertex → surface point
//   ]}
//
// A bare array of such objects is accepted too. Indices are 0-based.
#include <filesystem>
#include <vector>

#include "libblend/pipeline/placement.h"

namespace blend::io {

/// Parses a reference file. Throws IoError (unreadable, not JSON, wrong
/// shape, naming the file and the entry). Range checks against the meshes
/// are check_references()'s job.
std::vector<Reference> read_references(const std::filesystem::path& path);

/// Writes references in the format above (atomically).
void write_references(const std::filesystem::path& path, const std::vector<Reference>& refs);

}  // namespace blend::io
