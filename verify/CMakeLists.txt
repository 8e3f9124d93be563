# verify depends on model only: it must never include synth (docs/design.md §9).
file(GLOB TSOBS_VERIFY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_verify ${TSOBS_VERIFY_SOURCES})
add_library(tsobs::verify ALIAS tsobs_verify)
set_target_properties(tsobs_verify PROPERTIES EXPORT_NAME verify)  # tsobs::verify when installed too
target_include_directories(tsobs_verify PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_verify PUBLIC tsobs::model PRIVATE $<BUILD_INTERFACE:tsobs_warnings>)
