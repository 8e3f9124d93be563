find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 executable per module, so a module's tests build against that module alone.
add_library(tsobs_catch_main STATIC catch_main.cpp)
target_link_libraries(tsobs_catch_main PUBLIC Catch2::Catch2)
# The test code itself is compiled at -O1 in a Release build; the libraries under test keep the
# build's -O3. Measured (GCC 12): tests/model/test_detectability.cpp compiles in 39 s at -O1
# against 57 s at -O3, and the test sources are a third of the build; the tests' run time is the
# libraries' (ctest took the same time within noise).
set(_tsobs_test_opt $<$<CONFIG:Release>:-O1>)
# At -O1 GCC 12 reports the self-initialised `__m512d __Y = __Y;` of its own avx512fintrin.h as
# -Wuninitialized wherever Eigen inlines it (GCC bug 105593, fixed in GCC 13; at -O3 it is the
# -Wmaybe-uninitialized the top level already turns off). The sanitizer stage's clang build still
# checks the tests for uninitialised reads.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13 AND TSOBS_NATIVE_ARCH)
  list(APPEND _tsobs_test_opt $<$<CONFIG:Release>:-Wno-uninitialized>)
endif()
target_compile_options(tsobs_catch_main PRIVATE ${_tsobs_test_opt})

foreach(area model synth verify pipeline codegen)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(_srcs)
    add_executable(test_${area} ${_srcs})
    target_link_libraries(test_${area} PRIVATE tsobs_catch_main tsobs::${area} tsobs_warnings)
    target_compile_definitions(test_${area} PRIVATE TSOBS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_compile_options(test_${area} PRIVATE ${_tsobs_test_opt})
    set_target_properties(test_${area} PROPERTIES TSOBS_TEST_HARNESS ON)
    # --warn NoTests: a ctest filter that matches no test case fails instead of passing empty
    # (tests/cli/test_discovery.sh).
    catch_discover_tests(test_${area} EXTRA_ARGS --warn NoTests PROPERTIES ENVIRONMENT "TSOBS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  endif()
endforeach()
# synth tests may use verify to check their results independently, and run the reference
# solvers on exported problems.
if(TARGET test_synth)
  target_link_libraries(test_synth PRIVATE tsobs::verify tsobs_reference)
endif()
if(TARGET test_pipeline)
  target_link_libraries(test_pipeline PRIVATE tsobs_reference)
endif()

# A plugin of another build (a foreign build id) for tests/cli/plugin.sh, which finds it here.
add_library(tsobs_test_foreign_plugin MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plugin/foreign_plugin.cpp)
set_target_properties(tsobs_test_foreign_plugin PROPERTIES OUTPUT_NAME tsobs_ipopt CXX_VISIBILITY_PRESET hidden
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/foreign-plugin)

# Command-line tests run the real binary (bad input, exit codes, end-to-end runs).
file(GLOB _cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(t ${_cli_tests})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${t} $<TARGET_FILE:tsobs> ${PROJECT_SOURCE_DIR})
endforeach()

# libFuzzer targets for the model- and gains-file readers (clang; run by .ci/fuzz.sh).
option(TSOBS_BUILD_FUZZERS "Build the libFuzzer targets of the file readers (needs clang)" OFF)
if(TSOBS_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# The CMake package (README "Using tsobs from CMake", docs/design.md §9): a consumer project
# built with its own flags (no -march=native) against an install into a temporary prefix, and
# against the source tree with add_subdirectory. Label "package"; each builds with -j2, hence
# PROCESSORS 2. The subdirectory test compiles model, synth, verify and pipeline again. Not in a
# sanitizer build (TSOBS_SANITIZE): its installed libraries would need the sanitizer runtime in
# the consumer, and the release build already runs both tests.
if(NOT TSOBS_SANITIZE)
  set(_package_args ${PROJECT_SOURCE_DIR} ${CMAKE_GENERATOR} ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_COMPILER_LAUNCHER}")
  if(TSOBS_INSTALL)
    add_test(NAME package.install
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/install_consumer.sh ${PROJECT_BINARY_DIR} ${_package_args})
    set_tests_properties(package.install PROPERTIES LABELS package TIMEOUT 1800 PROCESSORS 2)
  endif()
  add_test(NAME package.subdirectory
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/subdirectory_consumer.sh ${_package_args})
  set_tests_properties(package.subdirectory PROPERTIES LABELS package TIMEOUT 3600 PROCESSORS 2)
endif()
