#!/usr/bin/env bash
# tsobs added to another project with add_subdirectory (issue 19 item 5, README "Using tsobs from
# CMake"): the consumer (tests/package/consumer, TSOBS_CONSUMER_ROUTE=subdirectory) is compiled
# without -march=native, tsobs's libraries with it (TSOBS_NATIVE_ARCH, the default). Before the
# Eigen ABI of docs/design.md §9 this program aborted with "double free or corruption".
#  1. The flags: the consumer's main.cpp gets neither -march=native nor -ffp-contract=off (the
#     directory-scoped options of tsobs stay in tsobs), does get the Eigen ABI definitions and
#     C++20; tsobs's own sources get -march=native (where the compiler takes it).
#  2. Only what the consumer links is built: no tsobs program, no test or benchmark target.
#  3. The consumer checks the committed FJRM twist gains file against its model with the model
#     library alone (one library to compile; the install route designs with the pipeline and
#     has verify prove it).
# Usage: subdirectory_consumer.sh SRC GENERATOR CXX [LAUNCHER]
source "$(dirname "$0")/lib.bash" "$@"
dir=$TMP/consumer-subdirectory

# A Debug consumer (-O0, assertions on), the usual "own flags" of a project under development:
# tsobs's library is compiled in it too, and at -O0 that costs CI about half of what a Release
# build of it does (this test compiles the model library from scratch; the install test reuses
# the suite's own build).
step "configure" "$TMP/configure.log" cmake -S "$CONSUMER_SRC" -B "$dir" "${CMAKE_COMMON[@]}" -DCMAKE_CXX_FLAGS= \
  -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O0 \
  -DTSOBS_CONSUMER_ROUTE=subdirectory -DTSOBS_SOURCE_DIR="$SRC" || { finish; exit; }

# 1. The flags.
main=$(compile_flags "$dir" 'consumer/model_main\.cpp$')
lib=$(compile_flags "$dir" 'model/src/gains_file\.cpp$')
check "model_main.cpp is in the compile database" [ -n "$main" ]
check "a model source is in the compile database" [ -n "$lib" ]
check "model_main.cpp: no -march" lacks -march "$main"
check "model_main.cpp: no -ffp-contract" lacks -ffp-contract "$main"
check "model_main.cpp: the Eigen ABI" grep -q -- '-DEIGEN_MAX_ALIGN_BYTES=64 .*-DEIGEN_MAX_STATIC_ALIGN_BYTES=16' <<<"$main"
check "model_main.cpp: C++20" grep -q -- '-std=[a-z+]*20' <<<"$main"
check "model source: -ffp-contract=off" grep -q -- '-ffp-contract=off' <<<"$lib"
check "model source: the Eigen ABI" grep -q -- '-DEIGEN_MAX_ALIGN_BYTES=64 .*-DEIGEN_MAX_STATIC_ALIGN_BYTES=16' <<<"$lib"
if echo 'int main(){}' | "$CXX" -march=native -x c++ -fsyntax-only - 2>/dev/null; then
  check "model source: -march=native (the mixed build this test is about)" grep -q -- '-march=native' <<<"$lib"
fi

# 2. and 3. Build and run.
step "build" "$TMP/build.log" cmake --build "$dir" -j "$JOBS" || { finish; exit; }
check "no tsobs program built" [ ! -e "$dir/tsobs/tsobs" ]
if [ -f "$dir/build.ninja" ]; then targets=$(ninja -C "$dir" -t targets all 2>/dev/null); else targets=$(cmake --build "$dir" --target help 2>/dev/null); fi
check "no test, benchmark or program target configured" lacks 'test_model\|tsobs_bench\|tsobs_catch_main\|^tsobs:' "$targets"
built=$(cd "$dir" && find . -name 'libtsobs_*.a' -printf '%f\n' | sort | tr '\n' ' ')
check "built: the library the consumer links, no other ($built)" [ "$built" = "libtsobs_model.a " ]
CONSUMER_OK="consumer: the gains file checks against the model" run_consumer "consumer (subdirectory)" "$dir/consumer" "$GAINS"

finish
