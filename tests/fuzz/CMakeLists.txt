# libFuzzer targets for the model-file, gains-file and log readers (TSOBS_BUILD_FUZZERS, clang only).
# Run them with .ci/fuzz.sh. The readers are compiled again here, into an instrumented copy of
# the model library (coverage for libFuzzer, ASan, UBSan, assertions on), so that turning the
# option on changes no other target of the build.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TSOBS_BUILD_FUZZERS needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

# -O1 and assertions on (-UNDEBUG): Eigen's bounds checks and nlohmann's JSON_ASSERT turn silent
# misuse into crashes the fuzzer sees. No recovery: any UBSan report aborts the run.
set(_fuzz_flags -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1 -UNDEBUG)

# In the sanitizer build (TSOBS_SANITIZE, as .ci/sanitize.sh configures it: clang, -O1, no
# NDEBUG) the model library already has every instrumentation but libFuzzer's coverage: it gets
# that too (a few per cent more test time) instead of a second instrumented copy, which saves CI
# the compile of the whole library again. Elsewhere the copy keeps this option from changing
# any other target of the build.
if(TSOBS_SANITIZE)
  target_compile_options(tsobs_model PRIVATE -fsanitize=fuzzer-no-link)
  set(_fuzz_model tsobs_model)
else()
  file(GLOB _model_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/model/src/*.cpp)
  add_library(tsobs_model_fuzz STATIC ${_model_sources})
  target_include_directories(tsobs_model_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/model/include ${PROJECT_SOURCE_DIR}/model/src)
  target_link_libraries(tsobs_model_fuzz PUBLIC tsobs::eigen_abi nlohmann_json::nlohmann_json GiNaC::GiNaC MPFI::MPFI PRIVATE tsobs_warnings)
  target_compile_definitions(tsobs_model_fuzz PUBLIC TSOBS_VERSION="${PROJECT_VERSION}")
  target_compile_options(tsobs_model_fuzz PRIVATE ${_fuzz_flags} -fsanitize=fuzzer-no-link)
  set(_fuzz_model tsobs_model_fuzz)
endif()

foreach(name fuzz_model_file fuzz_gains_file)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${_fuzz_model} tsobs_warnings)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/model/src)  # json_text.hpp
  target_compile_options(${name} PRIVATE ${_fuzz_flags} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()

# The log reader of the discrete observer (verify/src/log_csv.cpp, which needs only the model
# library), compiled into its target with the same instrumentation.
add_executable(fuzz_log_csv fuzz_log_csv.cpp ${PROJECT_SOURCE_DIR}/verify/src/log_csv.cpp)
target_include_directories(fuzz_log_csv PRIVATE ${PROJECT_SOURCE_DIR}/verify/include)
target_link_libraries(fuzz_log_csv PRIVATE ${_fuzz_model} tsobs_warnings)
target_compile_options(fuzz_log_csv PRIVATE ${_fuzz_flags} -fsanitize=fuzzer)
target_link_options(fuzz_log_csv PRIVATE -fsanitize=fuzzer,address,undefined)
