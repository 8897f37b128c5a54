file(GLOB vigil_tool_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_executable(vigil ${vigil_tool_srcs})
target_link_libraries(vigil PRIVATE vigil_vision CLI11::CLI11)
