file(GLOB TSOBS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tsobs ${TSOBS_CLI_SOURCES})
target_link_libraries(tsobs PRIVATE tsobs::pipeline tsobs::codegen CLI11::CLI11 tsobs_warnings)
set_target_properties(tsobs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})  # build/tsobs
