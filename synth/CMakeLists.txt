file(GLOB TSOBS_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/barrier/*.cpp)
add_library(tsobs_synth ${TSOBS_SYNTH_SOURCES})
add_library(tsobs::synth ALIAS tsobs_synth)
set_target_properties(tsobs_synth PROPERTIES EXPORT_NAME synth)  # tsobs::synth when installed too
target_include_directories(tsobs_synth PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tsobs_synth PUBLIC tsobs::model PRIVATE NLopt::nlopt SuiteSparse::CHOLMOD Threads::Threads
                                                   ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:tsobs_warnings>)

# The ipopt backend is a plugin, libtsobs_ipopt.so (src/plugin_abi.hpp): linked into every program,
# Ipopt and its ten shared libraries made each start of tsobs several milliseconds slower (a
# program that links tsobs's libraries and does nothing: 8.9-12.6 ms, 5.4-8.8 ms without Ipopt
# and NLopt; docs/design.md §9) for a backend the default path never uses. backend.cpp loads it
# on first use, from the places listed there, and only when its build id is this build's. It
# compiles its own copies of the two sources it needs (hidden, so they never interpose the
# program's) and is linked with --no-undefined, so a missing symbol fails the build, not the
# first ipopt run. Not under the sanitizers: there the runtime lives in the executable and the
# module leaves its symbols open.
set(TSOBS_PLUGIN_BUILD_DIR ${PROJECT_BINARY_DIR}/lib/tsobs)
set(TSOBS_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/tsobs)
file(RELATIVE_PATH _tsobs_plugin_reldir ${CMAKE_INSTALL_FULL_BINDIR} ${TSOBS_PLUGIN_INSTALL_DIR})
add_library(tsobs_ipopt MODULE ${CMAKE_CURRENT_SOURCE_DIR}/src/ipopt/ipopt_backend.cpp
                               ${CMAKE_CURRENT_SOURCE_DIR}/src/lmi.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/solver_settings.cpp)
target_include_directories(tsobs_ipopt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src
                                               $<TARGET_PROPERTY:tsobs_model,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(tsobs_ipopt PRIVATE TSOBS_BUILD_ID="${TSOBS_BUILD_ID}"
                                               $<TARGET_PROPERTY:tsobs_model,INTERFACE_COMPILE_DEFINITIONS>)
target_link_libraries(tsobs_ipopt PRIVATE tsobs::eigen_abi nlohmann_json::nlohmann_json Ipopt::Ipopt ${CMAKE_DL_LIBS}
                                          tsobs_warnings)
set_target_properties(tsobs_ipopt PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                             LIBRARY_OUTPUT_DIRECTORY ${TSOBS_PLUGIN_BUILD_DIR})
if(NOT TSOBS_SANITIZE)
  target_link_options(tsobs_ipopt PRIVATE LINKER:--no-undefined)
endif()
add_dependencies(tsobs_synth tsobs_ipopt)  # whoever links the library gets the plugin built too
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/backend.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             TSOBS_BUILD_ID="${TSOBS_BUILD_ID}" TSOBS_IPOPT_PLUGIN_NAME="$<TARGET_FILE_NAME:tsobs_ipopt>"
             TSOBS_PLUGIN_BUILD_DIR="${TSOBS_PLUGIN_BUILD_DIR}" TSOBS_PLUGIN_INSTALL_DIR="${TSOBS_PLUGIN_INSTALL_DIR}"
             TSOBS_PLUGIN_EXE_RELDIR="${_tsobs_plugin_reldir}")

# The runner of the reference SDP solvers (SDPA, CSDP, DSDP) on exported problems: for the tests
# and the benchmark, not part of the public API (its header is outside include/).
add_library(tsobs_reference STATIC ${CMAKE_CURRENT_SOURCE_DIR}/reference/reference_solvers.cpp)
target_include_directories(tsobs_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/reference)
target_link_libraries(tsobs_reference PUBLIC tsobs::synth PRIVATE tsobs_warnings)
