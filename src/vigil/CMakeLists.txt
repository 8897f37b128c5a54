# Library targets are dependency boundaries; folders are for readers.
#   vigil_core   (vigil::core)  : core, sensors, geodesy, estimator, triangulation, integrity,
#                                 navigator, sim, eval, vision_options, pipeline (Eigen,
#                                 GeographicLib; no OpenCV, no yaml, no file I/O, no threads)
#   vigil_backend (vigil::backend): the global back end, a pose graph over the front end's
#                                 keyframes (Ceres; the only module that uses it)
#   vigil_io     (vigil::io)    : what touches the operating system: io (datasets, trajectory
#                                 files, YAML config, JSON/CSV outputs, the report file; yaml-cpp,
#                                 fmt, json) and runtime (threads for the Monte Carlo)
#   vigil_vision (vigil::vision): image renderer, KLT front end, the image pipeline and map
#                                 matching (OpenCV; the
#                                 only modules that use it; VIGIL_WITH_VISION). Their options
#                                 (vision_options/, plain OpenCV-free structs) are a module of
#                                 vigil_core, so that the run configuration (pipeline/config.h) holds
#                                 and validates them without depending on the vision modules.
# Each module folder keeps foo.h, foo.cc and foo_test.cc side by side. Sources are listed, one
# list per module (no globs): a new file is added to its module's list.

# ---- core modules ---------------------------------------------------------------------------
set(vigil_core_srcs
    core/chi2.cc core/error.cc core/ned_axes.cc core/so3.cc core/validate.cc)
set(vigil_sensors_srcs
    sensors/camera.cc sensors/dataset_options.cc sensors/stream.cc sensors/types.cc)
set(vigil_geodesy_srcs
    geodesy/geodetic.cc)
set(vigil_estimator_srcs
    estimator/air_data.cc estimator/estimator.cc estimator/map_update.cc estimator/msckf.cc
    estimator/options.cc estimator/paper_update.cc estimator/propagation.cc estimator/update.cc estimator/zupt.cc)
set(vigil_triangulation_srcs
    triangulation/lost.cc)
set(vigil_integrity_srcs
    integrity/monitor.cc integrity/spoof_tests.cc)
set(vigil_navigator_srcs
    navigator/navigator.cc navigator/zupt_detector.cc navigator/in_flight_alignment.cc
    navigator/mag_orientation.cc navigator/keyframes.cc)
set(vigil_sim_srcs
    sim/air_data.cc sim/gps_faults.cc sim/height_grid.cc sim/landmarks.cc sim/simulator.cc sim/spline_trajectory.cc
    sim/trajectory.cc)
set(vigil_eval_srcs
    eval/align.cc eval/metrics.cc eval/metrics_stream.cc eval/outage_metrics.cc eval/report.cc
    eval/svg_plot.cc)
set(vigil_pipeline_srcs
    pipeline/config.cc pipeline/integrity_gate.cc
    pipeline/monte_carlo.cc pipeline/run.cc pipeline/scenario_presets.cc
    pipeline/smoother.cc pipeline/stream_run.cc)
# OpenCV-free options of the vision modules (see above).
set(vigil_vision_options_srcs
    vision_options/render_options.cc vision_options/frontend_options.cc
    vision_options/image_pipeline_options.cc vision_options/map_options.cc)

set(vigil_core_tests
    core/core_test.cc sensors/camera_test.cc geodesy/geodetic_test.cc
    estimator/air_data_test.cc estimator/estimator_test.cc estimator/map_update_test.cc
    estimator/msckf_test.cc estimator/paper_update_test.cc triangulation/lost_test.cc
    integrity/monitor_test.cc integrity/spoof_tests_test.cc navigator/navigator_test.cc
    navigator/zupt_detector_test.cc estimator/zupt_test.cc navigator/in_flight_alignment_test.cc
    navigator/mag_orientation_test.cc
    sim/air_data_test.cc sim/gps_faults_test.cc
    sim/height_grid_test.cc sim/simulator_test.cc sim/spline_trajectory_test.cc
    eval/metrics_test.cc
    eval/outage_metrics_test.cc eval/outage_rms_test.cc
    eval/report_test.cc pipeline/air_data_run_test.cc pipeline/integrity_gate_test.cc
    pipeline/monte_carlo_test.cc
    pipeline/stream_run_test.cc navigator/keyframes_test.cc)

# ---- back end ---------------------------------------------------------------------------------
set(vigil_backend_srcs
    backend/pose_graph.cc backend/backend.cc backend/batch_map.cc backend/preintegration.cc)
set(vigil_backend_tests
    backend/pose_graph_test.cc backend/backend_test.cc backend/batch_map_test.cc
    backend/preintegration_test.cc)

# ---- io ---------------------------------------------------------------------------------------
set(vigil_io_srcs
    io/camera_yaml.cc io/config_yaml.cc io/csv.cc io/euroc.cc io/geodetic_gps_csv.cc
    io/io_util.cc io/report_file.cc io/run_extras_json.cc io/run_io.cc io/trajectory_io.cc
    runtime/async_smoother.cc runtime/parallel.cc mavlink/codec.cc mavlink/messages.cc)
# The autopilot link (issue 16): transports, the sensors from MAVLink, the outputs to it.
set(vigil_link_srcs
    link/byte_link.cc link/clock_sync.cc link/latency.cc link/live_stream.cc
    link/mavlink_input.cc link/mavlink_output.cc)
set(vigil_io_tests
    io/camera_yaml_test.cc io/config_yaml_test.cc io/csv_test.cc io/euroc_test.cc
    io/geodetic_gps_csv_test.cc io/report_file_test.cc runtime/async_smoother_test.cc runtime/parallel_test.cc
    io/run_io_integrity_test.cc io/run_io_test.cc io/run_stream_test.cc io/scenario_preset_test.cc
    io/sim_from_file_test.cc io/sim_gps_file_test.cc io/trajectory_io_test.cc
    mavlink/codec_test.cc mavlink/messages_test.cc link/link_test.cc)

# ---- vision -----------------------------------------------------------------------------------
set(vigil_render_srcs
    render/flight.cc render/ground_texture.cc render/image_folder.cc render/renderer.cc
    render/world.cc)
set(vigil_frontend_srcs
    frontend/klt_tracker.cc frontend/track_stats.cc)
set(vigil_imaging_srcs
    imaging/image_pipeline.cc imaging/live_camera.cc)
set(vigil_map_srcs
    map/geotiff_map.cc map/map_matcher.cc map/rendered_map_fixes.cc map/terrain_grid.cc
    map/texture_map.cc)
set(vigil_vision_tests
    render/flight_test.cc render/ground_texture_test.cc render/image_folder_test.cc
    render/renderer_test.cc frontend/camera_opencv_test.cc frontend/klt_tracker_euroc_test.cc
    frontend/klt_tracker_test.cc
    frontend/track_stats_test.cc imaging/image_pipeline_test.cc map/geotiff_map_test.cc
    map/terrain_grid_test.cc
    map/map_matcher_test.cc)

# ---- targets ----------------------------------------------------------------------------------
find_package(Boost 1.74 REQUIRED)  # header-only Boost.Math (χ² quantiles), private to the core

add_library(vigil_core STATIC
    ${vigil_core_srcs} ${vigil_sensors_srcs} ${vigil_geodesy_srcs} ${vigil_estimator_srcs}
    ${vigil_triangulation_srcs} ${vigil_integrity_srcs} ${vigil_navigator_srcs} ${vigil_sim_srcs}
    ${vigil_eval_srcs} ${vigil_pipeline_srcs} ${vigil_vision_options_srcs})
target_include_directories(vigil_core PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vigil_core PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:Boost::headers>)
# Consumers of the package compile the headers as C++20 too (CMAKE_CXX_STANDARD is ours only).
target_compile_features(vigil_core PUBLIC cxx_std_20)
# GeographicLib (Debian libgeographiclib-dev) ships a find module, not a config package; only
# geodesy/*.cc include it.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
target_include_directories(vigil_core SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(vigil_core PRIVATE ${GeographicLib_LIBRARIES})
if(VIGIL_CHECK_COVARIANCE)
  target_compile_definitions(vigil_core PRIVATE VIGIL_CHECK_COVARIANCE)
endif()

# Ceres (Debian libceres-dev): the back end's solver.
find_package(Ceres REQUIRED)
add_library(vigil_backend STATIC ${vigil_backend_srcs})
target_link_libraries(vigil_backend PUBLIC vigil_core PRIVATE Ceres::ceres)

find_package(Threads REQUIRED)
add_library(vigil_io STATIC ${vigil_io_srcs} ${vigil_link_srcs})
target_link_libraries(vigil_io PUBLIC vigil_core vigil_backend yaml-cpp fmt::fmt
                      nlohmann_json::nlohmann_json Threads::Threads)

set(vigil_libraries vigil_core vigil_backend vigil_io)
if(VIGIL_WITH_VISION)
  add_library(vigil_vision STATIC ${vigil_render_srcs} ${vigil_frontend_srcs} ${vigil_imaging_srcs}
              ${vigil_map_srcs})
  target_link_libraries(vigil_vision PUBLIC vigil_io ${OpenCV_LIBS})
  # GDAL (Debian libgdal-dev; CMake's FindGDAL): only map/geotiff_map.cc includes it.
  find_package(GDAL REQUIRED)
  target_link_libraries(vigil_vision PRIVATE GDAL::GDAL)
  target_include_directories(vigil_vision SYSTEM PUBLIC $<BUILD_INTERFACE:${OpenCV_INCLUDE_DIRS}>)
  list(APPEND vigil_libraries vigil_vision)
endif()

foreach(lib IN LISTS vigil_libraries)
  string(REPLACE "vigil_" "" short ${lib})
  set_target_properties(${lib} PROPERTIES EXPORT_NAME ${short})
  add_library(vigil::${short} ALIAS ${lib})
  vigil_target_options(${lib})
  if(NOT lib STREQUAL "vigil_core")
    vigil_fuzz_instrument(${lib})
  endif()
endforeach()

install(TARGETS ${vigil_libraries} EXPORT vigilTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# Headers keep their vigil/<module>/ paths; test-only headers are not installed.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vigil
        FILES_MATCHING PATTERN "*.h"
        PATTERN "*_test_util.h" EXCLUDE PATTERN "test_scene.h" EXCLUDE)

# ---- unit tests -------------------------------------------------------------------------------
if(VIGIL_BUILD_TESTS)
  add_executable(vigil_core_tests ${vigil_core_tests})
  target_link_libraries(vigil_core_tests PRIVATE vigil_core GTest::gtest_main)
  vigil_target_options(vigil_core_tests)
  gtest_discover_tests(vigil_core_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "${VIGIL_TEST_ENVIRONMENT}")

  add_executable(vigil_backend_tests ${vigil_backend_tests})
  target_link_libraries(vigil_backend_tests PRIVATE vigil_backend Ceres::ceres GTest::gtest_main)
  vigil_target_options(vigil_backend_tests)
  gtest_discover_tests(vigil_backend_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "${VIGIL_TEST_ENVIRONMENT}")

  add_executable(vigil_io_tests ${vigil_io_tests})
  target_link_libraries(vigil_io_tests PRIVATE vigil_io GTest::gtest_main)
  target_compile_definitions(vigil_io_tests PRIVATE
      VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}")
  target_compile_definitions(vigil_io_tests PRIVATE
      VIGIL_MAVLINK_SPEC_DIR="${PROJECT_SOURCE_DIR}/../shared/spec/mavlink")
  vigil_target_options(vigil_io_tests)
  gtest_discover_tests(vigil_io_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "${VIGIL_TEST_ENVIRONMENT}")

  if(VIGIL_WITH_VISION)
    add_executable(vigil_vision_tests ${vigil_vision_tests})
    target_link_libraries(vigil_vision_tests PRIVATE vigil_vision GTest::gtest_main)
    target_link_libraries(vigil_vision_tests PRIVATE GDAL::GDAL)  # the test writes GeoTIFFs
    target_compile_definitions(vigil_vision_tests PRIVATE
        VIGIL_SHARED_DATA_DIR="${VIGIL_SHARED_DATA_DIR}")
    vigil_target_options(vigil_vision_tests)
    gtest_discover_tests(vigil_vision_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "${VIGIL_TEST_ENVIRONMENT}")
  endif()
endif()
