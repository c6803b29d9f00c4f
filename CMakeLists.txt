cmake_minimum_required(VERSION 3.20)
project(libblend VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the numerics are unusable in Debug on large meshes.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Static libraries need not wait for the libraries they link to finish
# before their own sources compile.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)

option(BLEND_BUILD_TESTS "Build the GoogleTest suites" ON)
option(BLEND_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(BLEND_BUILD_EXPERIMENTS "Build the blend program" ON)
option(BLEND_BUILD_PYTHON "Build the Python module (python/) when pybind11 and numpy are found" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # The sloppiness lets ccache cache sources compiled with a precompiled
  # header (cmake/BlendLibrary.cmake).
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

# A faster linker when there is one (lld, else gold): two dozen executables
# link the static libraries. -DBLEND_FAST_LINKER=OFF keeps the default.
option(BLEND_FAST_LINKER "Link with lld or gold when available" ON)
if(BLEND_FAST_LINKER AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld BLEND_HAVE_LLD)
  if(BLEND_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  else()
    check_linker_flag(CXX -fuse-ld=gold BLEND_HAVE_GOLD)
    if(BLEND_HAVE_GOLD)
      add_link_options(-fuse-ld=gold)
    endif()
  endif()
endif()
include(GNUInstallDirs)

# BLAS for CHOLMOD's supernodal kernels (and Ceres, whose package config
# looks BLAS up through CMake's FindBLAS): prefer OpenBLAS (Debian's
# libopenblas-pthread-dev, installed by scripts/setup.sh; its threaded build
# is safe to call from several threads at once, which the serial build is
# not: two concurrent CHOLMOD factorizations then fail). FindBLAS would pick
# ATLAS first when both are installed, and Debian's generic ATLAS makes
# CHOLMOD's factorization and back-substitution markedly slower
# (docs/performance.md). Pass -DBLA_VENDOR=... to choose another.
if(NOT DEFINED BLA_VENDOR)
  find_library(BLEND_OPENBLAS_LIBRARY NAMES openblas)
  if(BLEND_OPENBLAS_LIBRARY)
    set(BLA_VENDOR OpenBLAS)
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# CGAL (header-only): constrained Delaunay triangulation for stitching and the
# self-intersection test of the quality report; OpenEXR: displacement maps;
# libpng: the renderer's images.
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL 5 REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(PNG REQUIRED)

include(BlendLibrary)
add_subdirectory(solvers)
add_subdirectory(libblend)
add_subdirectory(io)
add_subdirectory(render)
add_subdirectory(report)

# Umbrella target: what find_package(libblend) consumers link.
add_library(libblend INTERFACE)
add_library(libblend::libblend ALIAS libblend)
set(BLEND_LIBRARIES blend_solvers blend_core blend_pipeline blend_analysis blend_maps
                    blend_merge blend_synth blend_repair blend_io blend_render blend_report)
target_link_libraries(libblend INTERFACE ${BLEND_LIBRARIES})

if(BLEND_BUILD_EXPERIMENTS OR BLEND_BUILD_TESTS OR BLEND_BUILD_BENCH OR BLEND_BUILD_PYTHON)
  add_subdirectory(examples)
endif()
set(BLEND_PYTHON_BUILT OFF)
if(BLEND_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(BLEND_BUILD_EXPERIMENTS)
  add_subdirectory(experiments)
endif()
if(BLEND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BLEND_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- install + package config ------------------------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS ${BLEND_LIBRARIES} libblend
        EXPORT libblendTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(dir libblend solvers io render report)
  install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/libblend/${dir}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(EXPORT libblendTargets NAMESPACE libblend::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libblend)
configure_package_config_file(cmake/libblendConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libblendConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libblend)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libblendConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libblendConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/libblendConfigVersion.cmake
              cmake/FindCHOLMOD.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libblend)
