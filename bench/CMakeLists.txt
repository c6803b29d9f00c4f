find_package(benchmark REQUIRED)
# Benchmarks are their own binaries; one per *_bench.cpp.
file(GLOB BLEND_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${BLEND_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE libblend benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE BLEND_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
