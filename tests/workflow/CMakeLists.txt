# The study workflow (experiments/workflow, docs/studies.md) under Snakemake:
# one ctest per group of tests/workflow/test_workflow.py, so that they run
# beside the others. They run with the interpreter Snakemake runs with (its
# script's first line), which has the workflow's modules (yaml, matplotlib).
# A test whose data is absent (workflow_real_data without beast.obj) exits
# with WORKFLOW_SKIP_RETURN_CODE, which ctest reports as skipped.
find_program(BLEND_SNAKEMAKE snakemake)
if(NOT BLEND_SNAKEMAKE)
  message(STATUS "snakemake not found: the workflow tests are not registered")
  return()
endif()
file(STRINGS ${BLEND_SNAKEMAKE} blend_snakemake_shebang LIMIT_COUNT 1)
string(REGEX REPLACE "^#! *([^ ]+).*$" "\\1" BLEND_WORKFLOW_PYTHON "${blend_snakemake_shebang}")
foreach(group failed_cases malformed estimates resume cluster figures_rows disks real_data)
  add_test(NAME workflow_${group}
           COMMAND ${CMAKE_COMMAND} -E env BLEND_CLI=$<TARGET_FILE:blend> PYTHONDONTWRITEBYTECODE=1
                   WORKFLOW_SKIP_RETURN_CODE=77
                   ${BLEND_WORKFLOW_PYTHON} -m pytest -q -p no:cacheprovider -k ${group}
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_workflow.py)
  set_tests_properties(workflow_${group} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
