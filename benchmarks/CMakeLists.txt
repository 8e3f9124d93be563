# tsobs_bench: solve time against rule count (docs/design.md §8). Not part of the test suite: no ctest
# registration. Run it with benchmarks/run.sh (see benchmarks/README.md).
file(GLOB TSOBS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(TSOBS_BENCH_SOURCES)
  add_executable(tsobs_bench ${TSOBS_BENCH_SOURCES})
  target_link_libraries(tsobs_bench PRIVATE tsobs::pipeline tsobs_reference CLI11::CLI11
                                            nlohmann_json::nlohmann_json tsobs_warnings)
  target_compile_definitions(tsobs_bench PRIVATE
    TSOBS_BENCH_RESULTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/results"
    TSOBS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TSOBS_CLI_PATH="$<TARGET_FILE:tsobs>")
  add_dependencies(tsobs_bench tsobs)
endif()
