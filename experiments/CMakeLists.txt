find_package(CLI11 REQUIRED)
option(BLEND_UNITY_PROGRAM "Compile the blend program's sources in batches (unity build)" ON)
# The blend command-line program: one source per subcommand group.
file(GLOB BLEND_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(blend ${BLEND_EXPERIMENT_SOURCES})
target_link_libraries(blend PRIVATE libblend blend_examples CLI11::CLI11)
target_compile_options(blend PRIVATE -Wall -Wextra)
# Its sources in unity batches: CLI11 and nlohmann-json are header-only, and
# their templates are compiled once per batch instead of once per file.
set_target_properties(blend PROPERTIES UNITY_BUILD ${BLEND_UNITY_PROGRAM} UNITY_BUILD_BATCH_SIZE 6)
blend_precompile(blend ${BLEND_PCH_MESH} <nlohmann/json.hpp> <CLI/CLI.hpp>
                 "${PROJECT_SOURCE_DIR}/experiments/cli.h"
                 "${PROJECT_SOURCE_DIR}/libblend/pipeline/transfer.h")
install(TARGETS blend RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Version string with the git commit, when built from a checkout.
set(BLEND_VERSION_STRING "${PROJECT_VERSION}")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE BLEND_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE git_rc)
  if(git_rc EQUAL 0 AND BLEND_GIT_COMMIT)
    set(BLEND_VERSION_STRING "${PROJECT_VERSION}+${BLEND_GIT_COMMIT}")
  endif()
endif()
target_compile_definitions(blend PRIVATE BLEND_VERSION="${BLEND_VERSION_STRING}")
target_include_directories(blend PRIVATE ${PROJECT_SOURCE_DIR})
