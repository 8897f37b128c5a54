# libFuzzer targets of every reader (scripts/fuzz.sh). Built only with VIGIL_BUILD_FUZZ=ON and
# clang, in a build folder of their own; the readers' libraries and these targets are compiled
# with -fsanitize=fuzzer-no-link,address,undefined (vigil_fuzz_instrument, top-level CMake).
set(vigil_fuzz_io_targets csv_fuzz tum_fuzz euroc_fuzz config_fuzz camera_yaml_fuzz
    geodetic_gps_fuzz run_folder_fuzz mavlink_fuzz)
set(vigil_fuzz_vision_targets image_fuzz)
foreach(name IN LISTS vigil_fuzz_io_targets vigil_fuzz_vision_targets)
  add_executable(${name} ${name}.cc)
  vigil_fuzz_instrument(${name})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  if(name IN_LIST vigil_fuzz_vision_targets)
    target_link_libraries(${name} PRIVATE vigil::vision)
  else()
    target_link_libraries(${name} PRIVATE vigil::io)
  endif()
endforeach()
