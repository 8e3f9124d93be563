# Install rules and the CMake package (README "Using tsobs from CMake", docs/design.md §9):
#   cmake --install build --prefix P
# gives P/bin/tsobs, the ipopt plugin in P/lib/tsobs, the static libraries in P/lib, the public
# headers in P/include/tsobs/<module>/ and P/lib/cmake/tsobs/ with tsobsConfig.cmake,
# tsobsConfigVersion.cmake, the exported targets
# tsobs::model, ::synth, ::verify, ::codegen, ::pipeline, ::eigen_abi and the Find modules of the
# dependencies that ship no CMake config of their own (Debian 12: Ipopt, SuiteSparse, GiNaC, MPFI).
include(CMakePackageConfigHelpers)  # GNUInstallDirs: in the top-level CMakeLists.txt

set(TSOBS_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/tsobs)

install(TARGETS tsobs_eigen_abi tsobs_model tsobs_synth tsobs_verify tsobs_codegen tsobs_pipeline
        EXPORT tsobsTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(module model synth verify codegen pipeline)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${module}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
endforeach()
if(TSOBS_BUILD_CLI)
  install(TARGETS tsobs RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
# The ipopt plugin (synth/src/plugin_abi.hpp) in <libdir>/tsobs, where bin/tsobs looks for it
# relative to itself; not an exported target (nothing links it).
install(TARGETS tsobs_ipopt LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/tsobs)

if(TSOBS_NATIVE_ARCH AND TSOBS_HAVE_MARCH_NATIVE)
  set(TSOBS_PACKAGE_NATIVE_ARCH ON)
else()
  set(TSOBS_PACKAGE_NATIVE_ARCH OFF)
endif()
install(EXPORT tsobsTargets NAMESPACE tsobs:: DESTINATION ${TSOBS_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/tsobsConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/tsobsConfig.cmake
                              INSTALL_DESTINATION ${TSOBS_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/tsobsConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/tsobsConfig.cmake ${PROJECT_BINARY_DIR}/tsobsConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/FindIpopt.cmake ${PROJECT_SOURCE_DIR}/cmake/FindSuiteSparse.cmake
              ${PROJECT_SOURCE_DIR}/cmake/FindGiNaC.cmake ${PROJECT_SOURCE_DIR}/cmake/FindMPFI.cmake
        DESTINATION ${TSOBS_INSTALL_CMAKEDIR})
