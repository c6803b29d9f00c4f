# The Python module `libblend` (pybind11), for the interpreter that has
# Debian's numpy: /usr/bin/python3 unless -DPython3_EXECUTABLE=... says
# otherwise (the first python3 on PATH can be another installation without
# it). Built by default when pybind11, the interpreter's headers and numpy
# are found; -DBLEND_BUILD_PYTHON=OFF leaves it out.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG QUIET)
set(BLEND_PYTHON_MISSING "")
if(NOT Python3_FOUND)
  set(BLEND_PYTHON_MISSING "the Python 3 interpreter or its headers (python3-dev)")
elseif(NOT pybind11_FOUND)
  set(BLEND_PYTHON_MISSING "pybind11 (pybind11-dev)")
else()
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy"
                  RESULT_VARIABLE BLEND_NUMPY_RC OUTPUT_QUIET ERROR_QUIET)
  if(BLEND_NUMPY_RC)
    set(BLEND_PYTHON_MISSING "numpy for ${Python3_EXECUTABLE} (python3-numpy)")
  endif()
endif()
if(BLEND_PYTHON_MISSING)
  message(STATUS "libblend Python module: off (missing ${BLEND_PYTHON_MISSING}; "
                 "scripts/setup.sh installs it)")
  set(BLEND_PYTHON_BUILT OFF PARENT_SCOPE)
  return()
endif()
message(STATUS "libblend Python module: on, for ${Python3_EXECUTABLE} (${Python3_VERSION})")
set(BLEND_PYTHON_BUILT ON PARENT_SCOPE)
set(BLEND_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)

file(GLOB BLEND_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no link-time optimization (GCC LTO objects do not link with lld).
pybind11_add_module(blend_python MODULE NO_EXTRAS ${BLEND_PYTHON_SOURCES})
# The module is imported as `libblend`; the target has another name because
# `libblend` is the C++ umbrella target.
set_target_properties(blend_python PROPERTIES OUTPUT_NAME libblend
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(blend_python PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(blend_python PRIVATE libblend blend_examples nlohmann_json::nlohmann_json)
target_compile_definitions(blend_python PRIVATE BLEND_VERSION="${PROJECT_VERSION}")
target_compile_options(blend_python PRIVATE -Wall -Wextra)
blend_precompile(blend_python ${BLEND_PCH_MESH} <nlohmann/json.hpp> <pybind11/pybind11.h>
                 <pybind11/numpy.h> <pybind11/stl.h>)

# Installed into the interpreter's site-packages layout under the prefix
# (lib/python3.X/site-packages): PYTHONPATH=<prefix>/lib/python3.X/site-packages.
if(NOT DEFINED BLEND_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
            "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', {'platbase': '', 'base': ''}).lstrip('/'))"
    OUTPUT_VARIABLE BLEND_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
set(BLEND_PYTHON_INSTALL_DIR ${BLEND_PYTHON_INSTALL_DIR} CACHE STRING
    "Install folder of the Python module, relative to the prefix")
set(BLEND_PYTHON_INSTALL_DIR ${BLEND_PYTHON_INSTALL_DIR} PARENT_SCOPE)
install(TARGETS blend_python LIBRARY DESTINATION ${BLEND_PYTHON_INSTALL_DIR})
