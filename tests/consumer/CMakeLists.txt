# A project outside vigil's tree that uses the installed package (ctest package_consumer).
cmake_minimum_required(VERSION 3.25)
project(vigil_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(vigil 0.1 REQUIRED)
add_executable(vigil_consumer main.cc)
target_link_libraries(vigil_consumer PRIVATE vigil::core)
