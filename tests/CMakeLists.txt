find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per room (tests/ROOM/*_test.cpp → ROOM_tests), one
# test file per algorithm inside it: few executables to link.
add_library(blend_test_support STATIC test_support.cpp)
target_link_libraries(blend_test_support PUBLIC libblend blend_examples GTest::gtest)
target_include_directories(blend_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(blend_test_support PUBLIC
  BLEND_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BLEND_BINARY_DIR="${PROJECT_BINARY_DIR}")

option(BLEND_UNITY_TESTS "Compile the test files of a room in batches (unity build)" ON)

file(GLOB BLEND_TEST_ROOMS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${BLEND_TEST_ROOMS})
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  get_filename_component(room ${dir} NAME)
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  if(NOT srcs)
    continue()
  endif()
  set(name ${room}_tests)
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE blend_test_support GTest::gtest_main)
  # A few test files per compiler run: gtest's and Eigen's templates are
  # instantiated and compiled once per batch, not once per file.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ${BLEND_UNITY_TESTS}
                                           UNITY_BUILD_BATCH_SIZE 4)
  # In a batch, GCC takes the included test files for headers and warns that
  # fixtures in their anonymous namespaces have internal linkage.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${name} PRIVATE -Wno-subobject-linkage)
  endif()
  # Every test executable has the same flags: one precompiled header for all.
  if(NOT BLEND_TEST_PCH)
    set(BLEND_TEST_PCH ${name})
    blend_precompile(${name} ${BLEND_PCH_MESH} <gtest/gtest.h> <nlohmann/json.hpp>
                     "${PROJECT_SOURCE_DIR}/libblend/pipeline/transfer.h"
                     "${PROJECT_SOURCE_DIR}/libblend/synth/synth.h"
                     "${PROJECT_SOURCE_DIR}/tests/test_support.h")
  else()
    blend_precompile(${name} REUSE_FROM ${BLEND_TEST_PCH})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "BLEND_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()

# The CLI tests run the blend program.
if(TARGET cli_tests AND TARGET blend)
  add_dependencies(cli_tests blend)
endif()

# find_package(libblend) from an installed tree (cmake --install).
# With the Python module, also `import libblend` from the installed prefix.
set(BLEND_CONSUMER_PYTHON "")
if(BLEND_PYTHON_BUILT)
  set(BLEND_CONSUMER_PYTHON -DPYTHON=${BLEND_PYTHON_EXECUTABLE}
                            -DPYTHON_DIR=${BLEND_PYTHON_INSTALL_DIR})
endif()
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
                 ${BLEND_CONSUMER_PYTHON}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 300)

# The Python module's pytest suite (python/tests), one ctest per file so that
# they run in parallel with the rest. The tests compare every stage with the
# blend program's output.
if(BLEND_PYTHON_BUILT AND TARGET blend)
  file(GLOB BLEND_PYTHON_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/tests/test_*.py)
  foreach(file ${BLEND_PYTHON_TESTS})
    get_filename_component(name ${file} NAME_WE)
    add_test(NAME python_${name}
             COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=$<TARGET_FILE_DIR:blend_python>
                     BLEND_CLI=$<TARGET_FILE:blend> PYTHONDONTWRITEBYTECODE=1
                     ${BLEND_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file})
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 600)
  endforeach()
endif()

# The HTML reports in headless Chromium (tests/report/test_browser.py; it
# skips where Chromium is absent).
if(TARGET blend)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  set(BLEND_TEST_PYTHON ${Python3_EXECUTABLE})
  if(BLEND_PYTHON_BUILT)
    set(BLEND_TEST_PYTHON ${BLEND_PYTHON_EXECUTABLE})
  endif()
  if(BLEND_TEST_PYTHON)
    add_test(NAME report_browser
             COMMAND ${CMAKE_COMMAND} -E env BLEND_CLI=$<TARGET_FILE:blend> PYTHONDONTWRITEBYTECODE=1
                     ${BLEND_TEST_PYTHON} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/report/test_browser.py)
    # Started first: it is the longest test, and it runs beside the others.
    set_tests_properties(report_browser PROPERTIES TIMEOUT 900 COST 10000)
  endif()
endif()

# The study workflow through Snakemake (tests/workflow).
if(TARGET blend)
  add_subdirectory(workflow)
endif()
