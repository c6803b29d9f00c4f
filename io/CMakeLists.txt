# Files: meshes, JSON, references, EXR maps, atomic writes, content hashes.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
blend_add_library(blend_io io
  PUBLIC blend_core blend_pipeline blend_maps nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto OpenEXR::OpenEXR)
blend_precompile(blend_io ${BLEND_PCH_MESH} <nlohmann/json.hpp>)
