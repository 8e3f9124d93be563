# The design pipeline (docs/design.md §9): above synth and verify, below the command line and the
# benchmark. Neither synth nor verify may include it.
file(GLOB TSOBS_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_pipeline ${TSOBS_PIPELINE_SOURCES})
add_library(tsobs::pipeline ALIAS tsobs_pipeline)
set_target_properties(tsobs_pipeline PROPERTIES EXPORT_NAME pipeline)  # tsobs::pipeline when installed too
target_include_directories(tsobs_pipeline PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(tsobs_pipeline PUBLIC tsobs::synth tsobs::verify PRIVATE $<BUILD_INTERFACE:tsobs_warnings>)
