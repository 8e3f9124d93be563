# C99 code generation of the discrete observer (tsobs export-c, docs/design.md §12): model and
# verify's discrete observer and certificates in, C source text out.
file(GLOB TSOBS_CODEGEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tsobs_codegen ${TSOBS_CODEGEN_SOURCES})
add_library(tsobs::codegen ALIAS tsobs_codegen)
target_include_directories(tsobs_codegen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_codegen PUBLIC tsobs::model tsobs::verify PRIVATE tsobs_warnings)
