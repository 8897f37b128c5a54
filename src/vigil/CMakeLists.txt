# Library targets are dependency boundaries; folders are for readers.
#   vigil_core : core, sensors, estimator, navigator, sim, eval, pipeline  (Eigen only)
#   vigil_io   : datasets, trajectory files, YAML config, JSON/CSV outputs (yaml-cpp, fmt, json)
#   vigil_vision: image renderer, KLT front end and the image pipeline (OpenCV; the only modules
#                 that use it). Their options files (*_options.cc, OpenCV-free) go into vigil_core,
#                 so that the run configuration (pipeline/config.h) can hold and validate them.
# Each module folder keeps foo.h, foo.cc and foo_test.cc side by side.

set(VIGIL_CORE_MODULES core sensors estimator triangulation integrity navigator sim eval pipeline)
set(VIGIL_IO_MODULES io)
set(VIGIL_VISION_MODULES render frontend imaging)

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
vigil_collect(vision_srcs vision_tests ${VIGIL_VISION_MODULES})
set(vision_options_srcs ${vision_srcs})
list(FILTER vision_options_srcs INCLUDE REGEX "_options\\.cc$")
list(FILTER vision_srcs EXCLUDE REGEX "_options\\.cc$")
list(APPEND core_srcs ${vision_options_srcs})
add_library(vigil_core STATIC ${core_srcs})
target_include_directories(vigil_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(vigil_core PUBLIC Eigen3::Eigen)

vigil_collect(io_srcs io_tests ${VIGIL_IO_MODULES})
list(REMOVE_ITEM io_srcs)
list(REMOVE_ITEM io_tests)
add_library(vigil_io STATIC ${io_srcs})
target_link_libraries(vigil_io PUBLIC vigil_core yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video calib3d)
if(vision_srcs)
  add_library(vigil_vision STATIC ${vision_srcs})
  target_link_libraries(vigil_vision PUBLIC vigil_io ${OpenCV_LIBS})
  target_include_directories(vigil_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
endif()

if(VIGIL_BUILD_TESTS)
  if(vision_tests)
    add_executable(vigil_vision_tests ${vision_tests})
    target_link_libraries(vigil_vision_tests PRIVATE vigil_vision GTest::gtest_main)
    target_compile_definitions(vigil_vision_tests PRIVATE
        VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}")
    gtest_discover_tests(vigil_vision_tests DISCOVERY_TIMEOUT 60)
  endif()
  add_executable(vigil_core_tests ${core_tests})
  target_link_libraries(vigil_core_tests PRIVATE vigil_core GTest::gtest_main)
  gtest_discover_tests(vigil_core_tests DISCOVERY_TIMEOUT 60)

  add_executable(vigil_io_tests ${io_tests})
  target_link_libraries(vigil_io_tests PRIVATE vigil_io GTest::gtest_main)
  target_compile_definitions(vigil_io_tests PRIVATE
      VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}")
  gtest_discover_tests(vigil_io_tests DISCOVERY_TIMEOUT 60)
endif()
