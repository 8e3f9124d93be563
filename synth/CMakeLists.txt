file(GLOB TSOBS_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/barrier/*.cpp)
add_library(tsobs_synth ${TSOBS_SYNTH_SOURCES})
add_library(tsobs::synth ALIAS tsobs_synth)
set_target_properties(tsobs_synth PROPERTIES EXPORT_NAME synth)  # tsobs::synth when installed too
target_include_directories(tsobs_synth PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_synth PUBLIC tsobs::model PRIVATE Ipopt::Ipopt NLopt::nlopt SuiteSparse::CHOLMOD Threads::Threads
                                                   $<BUILD_INTERFACE:tsobs_warnings>)

# The runner of the reference SDP solvers (SDPA, CSDP, DSDP) on exported problems: for the tests
# and the benchmark, not part of the public API (its header is outside include/).
add_library(tsobs_reference STATIC ${CMAKE_CURRENT_SOURCE_DIR}/reference/reference_solvers.cpp)
target_include_directories(tsobs_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/reference)
target_link_libraries(tsobs_reference PUBLIC tsobs::synth PRIVATE tsobs_warnings)
