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

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# -Wno-restrict: GCC 12 false positive on std::string concatenation (GCC bug 105329).
add_compile_options(-Wall -Wextra -Wpedantic -Wno-restrict)

# Where the shared third-party data lives (tests skip visibly when it is absent).
set(VIGIL_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared real data (EuRoC snippet, trajectories, textures)")

if(VIGIL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(src/vigil)
add_subdirectory(tools/vigil)
if(VIGIL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(VIGIL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
