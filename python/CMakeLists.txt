# The Python module `vigil` (pybind11): configuration, simulated and dataset runs, the dataset
# reader, metrics and the streaming Navigator. It lands in <build>/python, so that
# `PYTHONPATH=<build>/python python3 -c "import vigil"` works without installing anything.
# Skipped, with the reason, when pybind11 (Debian pybind11-dev) or the Python headers
# (python3-dev) are missing, or in a sanitizer build (an instrumented extension cannot be loaded
# into an uninstrumented interpreter without preloading the ASan runtime).
if(VIGIL_SANITIZE)
  message(STATUS "vigil: Python module skipped: VIGIL_SANITIZE is on (the module would need the "
                 "ASan runtime preloaded into python3)")
  return()
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development.Module)
if(NOT Python3_Development.Module_FOUND)
  message(STATUS "vigil: Python module skipped: Python 3 headers not found "
                 "(apt-get install python3-dev)")
  return()
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "vigil: Python module skipped: pybind11 not found (apt-get install pybind11-dev)")
  return()
endif()
message(STATUS "vigil: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION}), "
               "pybind11 ${pybind11_VERSION}")

# The static libraries go into a shared object: their code must be position-independent. Set on
# the targets rather than globally, so that a build without the module keeps its objects as they
# were; the executables linking them are unaffected.
set(vigil_python_libraries vigil_core vigil_backend vigil_io)
if(TARGET vigil_vision)
  list(APPEND vigil_python_libraries vigil_vision)
endif()
set_target_properties(${vigil_python_libraries} PROPERTIES POSITION_INDEPENDENT_CODE ON)

# NO_EXTRAS: no LTO (the static libraries are not LTO objects, so it would only slow the link)
# and no stripping (readable backtraces from a crash inside the library).
pybind11_add_module(vigil_python NO_EXTRAS
    vigil_module.cc bind_config.cc bind_data.cc bind_navigator.cc bind_run.cc)
set_target_properties(vigil_python PROPERTIES
    OUTPUT_NAME vigil
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(vigil_python PRIVATE vigil_io)
target_compile_definitions(vigil_python PRIVATE VIGIL_VERSION="${PROJECT_VERSION}"
                                                  VIGIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET vigil_vision)
  # Runs with images (rendered or a dataset's camera folder) and map matching, as `vigil run`.
  target_link_libraries(vigil_python PRIVATE vigil_vision)
  target_compile_definitions(vigil_python PRIVATE VIGIL_PYTHON_WITH_VISION)
endif()
vigil_target_options(vigil_python)

# `cmake --install` puts the module under <prefix>/${VIGIL_PYTHON_INSTALL_DIR}.
set(VIGIL_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the Python module, relative to the prefix")
install(TARGETS vigil_python LIBRARY DESTINATION ${VIGIL_PYTHON_INSTALL_DIR})

if(VIGIL_BUILD_TESTS)
  # Plain unittest (no pytest needed): imports the module from the build tree and checks a short
  # simulated flight's metrics. Run as a script, so that no __pycache__ lands in the source tree.
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_vigil.py -v)
  set_tests_properties(python_module PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;VIGIL_SHARED_DATA_DIR=${VIGIL_SHARED_DATA_DIR}"
      TIMEOUT 300)
endif()
