# A project outside vigil's tree that uses the installed package (ctest package_consumer).
cmake_minimum_required(VERSION 3.25)
project(vigil_consumer LANGUAGES CXX)
# No C++ standard set here: vigil::core carries cxx_std_20 to its users.
find_package(vigil 0.1 REQUIRED)
add_executable(vigil_consumer main.cc)
target_link_libraries(vigil_consumer PRIVATE vigil::core vigil::io)
