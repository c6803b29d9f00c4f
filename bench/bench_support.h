#pragma once
// Shared inputs for the benchmark binaries: camelhead.off Loop-subdivided
// 0–3 times (about 11k, 45k, 180k and 720k vertices), built once per process
// and kept in memory so that generation is never timed.
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "libblend/mesh.h"

namespace blend::bench {

inline std::string shared_mesh_path(const std::string& name) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("BLEND_DATA")) {
    const fs::path p = fs::path(env) / name;
    if (fs::exists(p)) return p.string();
  }
  const fs::path p = fs::path(BLEND_SOURCE_DIR) / ".." / "shared" / "data" / name;
  if (fs::exists(p)) return p.string();
  throw std::runtime_error(name + " not found: set BLEND_DATA to the shared data folder");
}

/// Subdivision levels to run: 0, 1, 2 (11k–182k vertices), plus 3 (727k)
/// when the environment sets BLEND_BENCH_LARGE=1.
inline std::vector<int64_t> levels() {
  std::vector<int64_t> l = {0, 1, 2};
  if (const char* e = std::getenv("BLEND_BENCH_LARGE"); e && std::string(e) == "1") l.push_back(3);
  return l;
}

/// camelhead.off after `levels` Loop subdivisions (cached per process).
inline const Mesh& camelhead(int levels) {
  static std::map<int, std::unique_ptr<Mesh>> cache;
  auto& slot = cache[levels];
  if (!slot) {
    auto m = std::make_unique<Mesh>();
    if (levels == 0) {
      if (!OpenMesh::IO::read_mesh(*m, shared_mesh_path("camelhead.off")))
        throw std::runtime_error("cannot read camelhead.off");
    } else {
      *m = camelhead(levels - 1);
      OpenMesh::Subdivider::Uniform::LoopT<Mesh> loop;
      loop.attach(*m);
      loop(1);
      loop.detach();
      m->garbage_collection();
    }
    slot = std::move(m);
  }
  return *slot;
}

}  // namespace blend::bench
