# blend_add_library(NAME DIR [PUBLIC deps...] [PRIVATE deps...])
# One static library per room: every .cpp under DIR (recursively), the
# repository root as the include root, warnings on.
#
# blend_precompile(TARGET [REUSE_FROM OTHER] HEADERS...)
# Precompiles the heavy third-party headers most of a target's sources
# include (Eigen, OpenMesh, GoogleTest, nlohmann-json, CLI11): parsing them
# once per target instead of once per source file is most of a clean
# build's time. -DBLEND_PRECOMPILE_HEADERS=OFF turns it off.
option(BLEND_PRECOMPILE_HEADERS "Precompile heavy third-party headers per target" ON)

set(BLEND_PCH_EIGEN <algorithm> <functional> <map> <memory> <string> <vector>
    <Eigen/Core> <Eigen/SparseCore>)
set(BLEND_PCH_MESH ${BLEND_PCH_EIGEN} <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>)

function(blend_precompile target)
  if(NOT BLEND_PRECOMPILE_HEADERS)
    return()
  endif()
  cmake_parse_arguments(P "" "REUSE_FROM" "" ${ARGN})
  if(P_REUSE_FROM)
    target_precompile_headers(${target} REUSE_FROM ${P_REUSE_FROM})
  else()
    target_precompile_headers(${target} PRIVATE ${P_UNPARSED_ARGUMENTS})
  endif()
  # GCC 12 reports false -Wmaybe-uninitialized inside OpenMesh's and Eigen's
  # templates (PropertyT<Vec3uc>::push_back, moved fixed-size vectors). The
  # sources silence them with a pragma before their includes, which a
  # precompiled header, included first, does not see.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

function(blend_add_library name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/*.cpp)
  add_library(${name} ${srcs})
  add_library(libblend::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/libblend>)
  target_link_libraries(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endfunction()
