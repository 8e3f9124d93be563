#!/usr/bin/env bash
# Builds tsobs with AddressSanitizer + UndefinedBehaviorSanitizer (clang, in
# ${TSOBS_ASAN_BUILD_DIR:-build-asan}, shared with .ci/fuzz.sh) and runs the whole ctest suite
# under them: unit tests, the problem set against every backend, the regressions and the
# bad-input corpus through the instrumented tsobs binary. Any sanitizer report fails the run: UBSan is built with
# -fno-sanitize-recover (the first report aborts), ASan aborts on its first error, and
# LeakSanitizer makes the process exit non-zero on a leak.
# The benchmark is not built (it is not part of the test suite).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TSOBS_ASAN_BUILD_DIR:-build-asan}
start=$(date +%s)
# Leak detection on, the first error aborts (already while building: Catch2's test discovery runs
# the instrumented test programs); an ASAN_OPTIONS / UBSAN_OPTIONS of the caller wins.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# CLN's one static allocation that is never freed (tests/lsan.supp), not listed at exit: the
# tests read tsobs's --json output with stderr merged (2>&1), where the list would break it.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0}
# The build: .ci/configure-asan.sh (clang, -O1, assertions on, portable; why there).
TSOBS_ASAN_BUILD_DIR=$BUILD_DIR bash .ci/configure-asan.sh
cmake --build "$BUILD_DIR" -j"$(nproc)"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" --timeout 1800
echo "sanitize.sh: $(( $(date +%s) - start )) s in all"
