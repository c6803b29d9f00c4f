# Installs the built tree into a scratch prefix, then configures, builds and
# runs tests/consumer against it. Invoked by ctest (test "install_consumer").
set(prefix "${BIN}/consumer-test/prefix")
set(cbuild "${BIN}/consumer-test/build")
file(REMOVE_RECURSE "${BIN}/consumer-test")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BIN}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S "${SRC}/tests/consumer" -B "${cbuild}"
                        -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer against the installed libblend failed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build "${cbuild}" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer failed")
endif()
execute_process(COMMAND "${cbuild}/consumer" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the consumer ran but its check failed")
endif()

# The Python module from the same prefix: imported from there, not from the
# build tree.
if(PYTHON)
  execute_process(
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_DIR} PYTHONDONTWRITEBYTECODE=1
            ${PYTHON} -c "import libblend, sys; f = libblend.__file__; print(libblend.__version__, libblend.list_solvers(), f); sys.exit(0 if f.startswith('${prefix}') and 'cholmod' in libblend.list_solvers() else 1)"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "python: ${out}${err}")
  if(rc)
    message(FATAL_ERROR "import libblend from ${prefix}/${PYTHON_DIR} failed: ${out}${err}")
  endif()
endif()
