cmake_minimum_required(VERSION 3.25)
project(vigil VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VIGIL_BUILD_TESTS "Build the unit and scenario tests" ON)
option(VIGIL_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(VIGIL_WITH_VISION
       "Build the OpenCV modules (renderer, KLT front end, image pipeline), the CLI and its tests"
       ON)
option(VIGIL_BUILD_FUZZ "Build the libFuzzer targets of the readers (clang only; scripts/fuzz.sh)"
       OFF)
option(VIGIL_SANITIZE "Instrument everything with AddressSanitizer + UndefinedBehaviorSanitizer"
       OFF)
option(VIGIL_CHECK_COVARIANCE
       "Check P symmetric PSD after every EKF update also when NDEBUG is set (always on in Debug)"
       OFF)
option(VIGIL_BUILD_PYTHON
       "Build the Python module into <build>/python (skipped when pybind11 or Python is missing)"
       ON)

if(VIGIL_SANITIZE)
  # Global on purpose: every translation unit (library, tests, tools) must be instrumented, or
  # ASan misses accesses and container-overflow reports turn into false positives. Any report is
  # fatal (-fno-sanitize-recover), so a sanitized test binary fails on the first one.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Warnings of vigil's own targets (not global: a project that adds vigil as a subdirectory keeps
# its own flags). -Wno-restrict: GCC 12 false positive on std::string concatenation (GCC bug
# 105329).
function(vigil_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
endfunction()

if(VIGIL_WITH_VISION)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video videoio calib3d)
endif()

if(VIGIL_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VIGIL_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
endif()
# Coverage instrumentation and sanitizers for the code the fuzz targets exercise: the readers
# (vigil_io, vigil_vision) and the targets themselves (fuzz/CMakeLists.txt). The core is left
# uninstrumented in the fuzz build to keep it small; scripts/sanitize.sh covers it with ASan.
function(vigil_fuzz_instrument target)
  if(VIGIL_BUILD_FUZZ AND NOT VIGIL_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                           -fno-sanitize-recover=all -fno-omit-frame-pointer)
  elseif(VIGIL_BUILD_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# Where the shared third-party data lives (tests skip visibly when it is absent).
set(VIGIL_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared real data (EuRoC snippet, trajectories, textures)")

if(VIGIL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # The test binaries keep the filters' large temporaries in the heap as the vigil tool does
  # (tools/vigil/main.cc, docs/architecture.md "Heap"): the same results, about twice as fast.
  set(VIGIL_TEST_ENVIRONMENT
      "GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=134217728")
endif()

add_subdirectory(src/vigil)
if(VIGIL_WITH_VISION)
  add_subdirectory(tools/vigil)
endif()
if(VIGIL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(VIGIL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(VIGIL_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(VIGIL_BUILD_PYTHON)
  add_subdirectory(python)  # finds pybind11 and Python itself; skips with a message without them
endif()

# Package: `find_package(vigil)` gives vigil::core, vigil::io and (when built) vigil::vision.
set(VIGIL_PACKAGE_WITH_VISION ${VIGIL_WITH_VISION})
install(EXPORT vigilTargets NAMESPACE vigil:: FILE vigilTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vigil)
configure_package_config_file(cmake/vigilConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/vigilConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vigil)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vigilConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vigilConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vigilConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vigil)
