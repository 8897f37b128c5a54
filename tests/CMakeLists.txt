# End-to-end tests: scenarios driven through the simulator and the estimator, and the CLI.
set(vigil_e2e_tests
    cli_test.cc golden_test.cc gps_consistency_test.cc image_runs_test.cc inertial_truth_test.cc
    map_matching_test.cc report_render_test.cc visual_flight_test.cc)
if(VIGIL_WITH_VISION)
  # An end-to-end test executable: it runs the built tool and reads the shared data.
  # vigil_e2e_executable(NAME SOURCES... [PROPERTIES ...]): the PROPERTIES go to every test.
  function(vigil_e2e_executable name)
    cmake_parse_arguments(E "" "" "SOURCES;PROPERTIES" ${ARGN})
    add_executable(${name} ${E_SOURCES})
    target_link_libraries(${name} PRIVATE vigil::vision GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE
        VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}"
        VIGIL_TOOL_PATH="$<TARGET_FILE:vigil>"
        VIGIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    vigil_target_options(${name})
    add_dependencies(${name} vigil)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "${VIGIL_TEST_ENVIRONMENT}" ${E_PROPERTIES})
  endfunction()

  vigil_e2e_executable(vigil_e2e_tests SOURCES ${vigil_e2e_tests})
  # The live loopback flights are paced by the wall clock: a verdict compared fix for fix with the
  # batch run holds only when the run gets the cores it asks for, so these run alone (RUN_SERIAL),
  # not beside the other tests of `ctest -j`.
  vigil_e2e_executable(vigil_live_tests SOURCES live_loopback_test.cc PROPERTIES RUN_SERIAL TRUE)
endif()

# The installed package works for an outside project: install this build into a scratch prefix,
# configure tests/consumer against it with find_package(vigil), build it and run it.
add_test(NAME package_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DVIGIL_BUILD_DIR=${PROJECT_BINARY_DIR}
                 -DVIGIL_CONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DVIGIL_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/package_consumer
                 -DVIGIL_GENERATOR=${CMAKE_GENERATOR}
                 -DVIGIL_CXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(package_consumer PROPERTIES TIMEOUT 600)

# The module graph drawn from the includes is one-way and keeps the library rules
# (scripts/module_graph.py; docs/architecture.md shows the graph).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME module_graph
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/module_graph.py --check
                 ${PROJECT_SOURCE_DIR}/src/vigil)

# The tree stays formatted (.clang-format; skipped with the reason when clang-format is absent).
add_test(NAME format_check COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
set_tests_properties(format_check PROPERTIES SKIP_RETURN_CODE 77)
