#!/usr/bin/env bash
# Configures (once) the instrumented build that the sanitizer and fuzz stages share, in
# ${TSOBS_ASAN_BUILD_DIR:-build-asan}: clang, AddressSanitizer + UndefinedBehaviorSanitizer on
# the product's code (the test harness only links the runtimes, CMakeLists.txt), -O1 with
# assertions on, portable x86-64, no benchmark, the libFuzzer targets included (they link the
# instrumented model library, which then also carries libFuzzer's coverage).
#
# Clang, not GCC: this build's compile time is most of CI's. Measured on model_file.cpp at
# -O1 -g1, GCC 12 takes 8.3 s plain, 14.7 s with ASan, 21.1 s with UBSan and 35.9 s with both;
# clang 14 takes 17.5 s with both. (The release stage is GCC, so both compilers build and test
# the whole suite.) -O1 without debug information: with GCC, detectability.cpp compiled in 232 s
# at -O2 -g and in 91 s at -O1 -g1, and clang's -g1 still costs 6–14 % of an instrumented
# library source (gain_recovery.cpp 24.7 s without, 26.2 s with; print.cpp 22.1 s, 25.3 s; means of
# two). Debug information changes no code, so the
# checks are the same: UBSan's reports carry file and line without it (compiled into each check),
# ASan's stack frames name the function and offset; for file and line, rebuild with
# -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1". No NDEBUG: Eigen's dimension
# checks and nlohmann's JSON_ASSERT run. Portable (TSOBS_NATIVE_ARCH=OFF): the release stage
# tests the -march=native code paths of Eigen, this build the generic x86-64 ones, so both
# builds a user can make run the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TSOBS_ASAN_BUILD_DIR:-build-asan}
[ -f "$BUILD_DIR/CMakeCache.txt" ] && exit 0
GEN=()
if command -v ninja >/dev/null 2>&1; then GEN=(-G Ninja); fi
cmake -S . -B "$BUILD_DIR" "${GEN[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1" \
  -DCMAKE_CXX_COMPILER=clang++ -DTSOBS_SANITIZE=ON -DTSOBS_NATIVE_ARCH=OFF \
  -DTSOBS_BUILD_BENCHMARKS=OFF -DTSOBS_BUILD_FUZZERS=ON >/dev/null
