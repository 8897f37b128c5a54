set(vigil_tool_srcs
    main.cc common.cc image_output.cc cmd_bench.cc cmd_bench_integrity.cc cmd_bench_optimum.cc cmd_config.cc
    cmd_eval.cc cmd_live.cc cmd_replay.cc cmd_report.cc cmd_run.cc cmd_simulate.cc)
add_executable(vigil ${vigil_tool_srcs})
target_link_libraries(vigil PRIVATE vigil::vision CLI11::CLI11)
# A relative texture folder is also looked for from the source tree (common.cc ResolveTextureDir).
target_compile_definitions(vigil PRIVATE VIGIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vigil_target_options(vigil)
install(TARGETS vigil RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
