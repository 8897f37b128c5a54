# Library targets are dependency boundaries; folders are for readers.
#   vigil_core : core, sensors, estimator, sim, eval, pipeline  (Eigen only)
#   vigil_io   : datasets, trajectory files, YAML config, JSON/CSV outputs (yaml-cpp, fmt, json)
# Each module folder keeps foo.h, foo.cc and foo_test.cc side by side.

set(VIGIL_CORE_MODULES core sensors estimator triangulation sim eval pipeline)
set(VIGIL_IO_MODULES io)

function(vigil_collect out_srcs out_tests)
  set(srcs)
  set(tests)
  foreach(m IN LISTS ARGN)
    file(GLOB m_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${m}/*.cc")
    foreach(f IN LISTS m_srcs)
      if(f MATCHES "_test\\.cc$")
        list(APPEND tests ${f})
      else()
        list(APPEND srcs ${f})
      endif()
    endforeach()
  endforeach()
  set(${out_srcs} ${srcs} PARENT_SCOPE)
  set(${out_tests} ${tests} PARENT_SCOPE)
endfunction()

vigil_collect(core_srcs core_tests ${VIGIL_CORE_MODULES})
add_library(vigil_core STATIC ${core_srcs})
target_include_directories(vigil_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(vigil_core PUBLIC Eigen3::Eigen)

vigil_collect(io_srcs io_tests ${VIGIL_IO_MODULES})
list(REMOVE_ITEM io_srcs)
list(REMOVE_ITEM io_tests)
add_library(vigil_io STATIC ${io_srcs})
target_link_libraries(vigil_io PUBLIC vigil_core yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)

if(VIGIL_BUILD_TESTS)
  add_executable(vigil_core_tests ${core_tests})
  target_link_libraries(vigil_core_tests PRIVATE vigil_core GTest::gtest_main)
  gtest_discover_tests(vigil_core_tests DISCOVERY_TIMEOUT 60)

  add_executable(vigil_io_tests ${io_tests})
  target_link_libraries(vigil_io_tests PRIVATE vigil_io GTest::gtest_main)
  target_compile_definitions(vigil_io_tests PRIVATE
      VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}")
  gtest_discover_tests(vigil_io_tests DISCOVERY_TIMEOUT 60)
endif()
