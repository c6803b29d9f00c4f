# Geometry on OpenMesh, one library per room (docs/architecture.md).
find_package(Ceres REQUIRED)

# core/: the mesh type, validation, topology, operators, spatial queries.
blend_add_library(blend_core libblend/core
  PUBLIC blend_solvers OpenMeshCore OpenMeshTools Eigen3::Eigen
  PRIVATE Threads::Threads CGAL::CGAL)
target_compile_definitions(blend_core PUBLIC _USE_MATH_DEFINES)

# pipeline/: the transfer's stages, from segmentation to reconstruction.
blend_add_library(blend_pipeline libblend/pipeline
  PUBLIC blend_core PRIVATE Threads::Threads Ceres::ceres)

# analysis/: distortion metrics and the mesh-quality report.
blend_add_library(blend_analysis libblend/analysis
  PUBLIC blend_pipeline PRIVATE CGAL::CGAL)

# maps/: the detail layer as a displacement map.
blend_add_library(blend_maps libblend/maps PUBLIC blend_pipeline)

# merge/: one mesh out (stitching, morphing).
blend_add_library(blend_merge libblend/merge
  PUBLIC blend_pipeline blend_analysis PRIVATE CGAL::CGAL)

# synth/: generated bases and patches with ground truth.
blend_add_library(blend_synth libblend/synth PUBLIC blend_core PRIVATE nlohmann_json::nlohmann_json)

# repair/: mesh repair with CGAL's Polygon Mesh Processing.
blend_add_library(blend_repair libblend/repair PUBLIC blend_core PRIVATE CGAL::CGAL)

foreach(lib blend_core blend_pipeline blend_analysis blend_maps blend_merge blend_synth
            blend_repair)
  blend_precompile(${lib} ${BLEND_PCH_MESH})
endforeach()
