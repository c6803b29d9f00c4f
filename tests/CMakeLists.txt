find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per *_test.cpp: one algorithm, one test file.
file(GLOB BLEND_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_library(blend_test_support STATIC test_support.cpp)
target_link_libraries(blend_test_support PUBLIC libblend GTest::gtest)
target_compile_definitions(blend_test_support PUBLIC
  BLEND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BLEND_BINARY_DIR="${PROJECT_BINARY_DIR}")

foreach(src ${BLEND_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE blend_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "BLEND_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()

# find_package(libblend) from an installed tree (cmake --install).
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 300)

# The CLI tests (cli_*_test.cpp) run the blend program.
if(TARGET blend)
  foreach(src ${BLEND_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    if(name MATCHES "^cli_")
      add_dependencies(${name} blend)
    endif()
  endforeach()
endif()
