find_package(benchmark REQUIRED)

# The peer comparison (bench/cgal_peer_bench.cpp) needs CGAL, which the top
# level already requires; the option lets a build leave it out.
set(_blend_cgal_default OFF)
if(TARGET CGAL::CGAL)
  set(_blend_cgal_default ON)
endif()
option(BLEND_BENCH_CGAL "Build the CGAL peer comparison (cgal_peer_bench)" ${_blend_cgal_default})

# Benchmarks are their own binaries; one per *_bench.cpp. bench/run runs
# every one of them.
file(GLOB BLEND_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
set(BLEND_BENCH_TARGETS "")
foreach(src ${BLEND_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(name STREQUAL "cgal_peer_bench" AND NOT BLEND_BENCH_CGAL)
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE libblend benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE BLEND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             BLEND_BENCH_CACHE_DEFAULT="${CMAKE_BINARY_DIR}/bench-cache")
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  if(name STREQUAL "cgal_peer_bench")
    target_link_libraries(${name} PRIVATE CGAL::CGAL)
    target_compile_definitions(${name} PRIVATE CGAL_EIGEN3_ENABLED)
  elseif(NOT BLEND_BENCH_PCH)
    # The other benchmarks share their flags: one precompiled header.
    set(BLEND_BENCH_PCH ${name})
    blend_precompile(${name} ${BLEND_PCH_MESH} <benchmark/benchmark.h>
                     "${PROJECT_SOURCE_DIR}/bench/bench_support.h")
  else()
    blend_precompile(${name} REUSE_FROM ${BLEND_BENCH_PCH})
  endif()
  list(APPEND BLEND_BENCH_TARGETS ${name})
endforeach()

# `cmake --build <build> --target blend-bench` builds every benchmark binary;
# `--target blend-bench-run` also runs them through bench/run (results/bench/...).
add_custom_target(blend-bench DEPENDS ${BLEND_BENCH_TARGETS})
add_custom_target(blend-bench-run
  COMMAND ${PROJECT_SOURCE_DIR}/bench/run --build-dir ${CMAKE_BINARY_DIR} --no-build
  DEPENDS ${BLEND_BENCH_TARGETS}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  USES_TERMINAL
  COMMENT "Running the benchmark suite (bench/run)")
