# C99 code generation of the discrete observer (tsobs export-c, docs/design.md §12): model and
# verify's discrete observer and certificates in, C source text out.
file(GLOB TSOBS_CODEGEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_codegen ${TSOBS_CODEGEN_SOURCES})
add_library(tsobs::codegen ALIAS tsobs_codegen)
set_target_properties(tsobs_codegen PROPERTIES EXPORT_NAME codegen)  # tsobs::codegen when installed too
target_include_directories(tsobs_codegen PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_codegen PUBLIC tsobs::model tsobs::verify PRIVATE $<BUILD_INTERFACE:tsobs_warnings>)
