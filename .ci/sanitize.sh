#!/usr/bin/env bash
# Builds tsobs with AddressSanitizer + UndefinedBehaviorSanitizer (GCC, RelWithDebInfo, in
# ${TSOBS_ASAN_BUILD_DIR:-build-asan}) and runs the whole ctest suite under them: unit tests, the
# problem set against every backend, the regressions and the bad-input corpus through the
# instrumented tsobs binary. Any sanitizer report fails the run: UBSan is built with
# -fno-sanitize-recover (the first report aborts), ASan aborts on its first error, and
# LeakSanitizer makes the process exit non-zero on a leak.
# The benchmark is not built (it is not part of the test suite).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TSOBS_ASAN_BUILD_DIR:-build-asan}
start=$(date +%s)
# -O1 -g1: measured on detectability.cpp (the slowest unit), ASan at -O2 -g compiles in 232 s, at
# -O1 -g1 in 91 s; -g1 keeps the line tables that the reports need. Assertions stay on (no
# NDEBUG), so Eigen's dimension checks run too.
# Portable build (TSOBS_NATIVE_ARCH=OFF): the release stage tests the -march=native code paths of
# Eigen, this stage the generic x86-64 ones, so both builds a user can make run the whole suite.
# (It also keeps GCC 12's -Wuninitialized false positives in its AVX-512 headers, which -O1
# reports, out of the log: GCC bug 105593.)
TSOBS_BUILD_DIR=$BUILD_DIR bash .ci/build.sh -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTSOBS_SANITIZE=ON \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" -DTSOBS_BUILD_BENCHMARKS=OFF -DTSOBS_NATIVE_ARCH=OFF
# Leak detection on, the first error aborts; an ASAN_OPTIONS / UBSAN_OPTIONS of the caller wins.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# CLN's one static allocation that is never freed (tests/lsan.supp), not listed at exit: the
# tests read tsobs's --json output with stderr merged (2>&1), where the list would break it.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" --timeout 1800
echo "sanitize.sh: $(( $(date +%s) - start )) s in all"
