# End-to-end tests: scenarios driven through the simulator and the estimator, and the CLI.
file(GLOB e2e_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
if(e2e_srcs)
  add_executable(vigil_e2e_tests ${e2e_srcs})
  target_link_libraries(vigil_e2e_tests PRIVATE vigil_vision GTest::gtest_main)
  target_compile_definitions(vigil_e2e_tests PRIVATE
      VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}"
      VIGIL_TOOL_PATH="$<TARGET_FILE:vigil>"
      VIGIL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # The report render test decodes Chromium's screenshot (OpenCV is a test-only dependency here).
  find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
  target_link_libraries(vigil_e2e_tests PRIVATE opencv_imgcodecs opencv_core)
  add_dependencies(vigil_e2e_tests vigil)
  gtest_discover_tests(vigil_e2e_tests DISCOVERY_TIMEOUT 60)
endif()
