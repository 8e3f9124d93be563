# The design pipeline (docs/design.md §9): above synth and verify, below the command line and the
# benchmark. Neither synth nor verify may include it.
file(GLOB TSOBS_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_pipeline ${TSOBS_PIPELINE_SOURCES})
add_library(tsobs::pipeline ALIAS tsobs_pipeline)
target_include_directories(tsobs_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tsobs_pipeline PUBLIC tsobs::synth tsobs::verify PRIVATE tsobs_warnings)
