#!/usr/bin/env bash
# The installed package (issue 19 item 5, README "Using tsobs from CMake"): from the libraries
# the main build already made,
#  1. cmake --install into a temporary prefix gives the program and the ipopt plugin it loads,
#     the static libraries, the public headers (and no private one) and lib/cmake/tsobs/ with the
#     config, the version file, the exported targets and the Find modules;
#  2. the Eigen guard of tsobs/model/eigen_abi.hpp: a file that includes a tsobs header without
#     the Eigen ABI definitions does not compile (generic and -march=native), with them it does;
#  3. the consumer (tests/package/consumer, find_package(tsobs REQUIRED), links tsobs::pipeline)
#     configures, builds without -march=native and designs a proved observer for the FJRM twist
#     model; built with -march=native it does the same;
#  4. find_package(tsobs 0.2) refuses the 0.1 package (the version file).
# Usage: install_consumer.sh BUILD_DIR SRC GENERATOR CXX [LAUNCHER]
BUILD=$1
shift
source "$(dirname "$0")/lib.bash" "$@"
PREFIX=$TMP/prefix

# 1. The install.
step "install" "$TMP/install.log" cmake --install "$BUILD" --prefix "$PREFIX" || { finish; exit; }
PKG=$PREFIX/lib/cmake/tsobs
for f in tsobsConfig.cmake tsobsConfigVersion.cmake tsobsTargets.cmake FindIpopt.cmake FindSuiteSparse.cmake \
         FindGiNaC.cmake FindMPFI.cmake; do
  check "installed lib/cmake/tsobs/$f" [ -f "$PKG/$f" ]
done
for m in model synth verify codegen pipeline; do
  check "installed lib/libtsobs_$m.a" [ -f "$PREFIX/lib/libtsobs_$m.a" ]
  check "installed public headers of $m" [ -n "$(ls "$PREFIX/include/tsobs/$m/"*.hpp 2>/dev/null)" ]
  check "exported tsobs::$m" grep -q "add_library(tsobs::$m STATIC IMPORTED)" "$PKG/tsobsTargets.cmake"
  # every public header of the source tree is installed
  for h in "$SRC/$m/include/tsobs/$m/"*.hpp; do
    check "installed include/tsobs/$m/$(basename "$h")" cmp -s "$h" "$PREFIX/include/tsobs/$m/$(basename "$h")"
  done
done
check "exported tsobs::eigen_abi" grep -q "add_library(tsobs::eigen_abi INTERFACE IMPORTED)" "$PKG/tsobsTargets.cmake"
check "only public headers installed (no src/ header, e.g. plant_file.hpp)" \
  [ -z "$(find "$PREFIX/include" -name plant_file.hpp -o -name iterate.hpp -o -name reference_solvers.hpp)" ]
check "nothing of the build or source tree in the exported targets" lacks_file "$BUILD" "$PKG"/tsobsTargets*.cmake
check "... (source tree)" lacks_file "$SRC/" "$PKG"/tsobsTargets*.cmake
version=$("$PREFIX/bin/tsobs" --version 2>&1)
check "installed bin/tsobs runs ($version)" grep -q '^tsobs ' <<<"$version"
# The ipopt plugin (synth/src/plugin_abi.hpp): installed in lib/tsobs, where bin/tsobs looks for it
# next to itself; explicitly (TSOBS_PLUGIN_DIR) it is accepted as this build's.
check "installed lib/tsobs/libtsobs_ipopt.so" [ -f "$PREFIX/lib/tsobs/libtsobs_ipopt.so" ]
out=$("$PREFIX/bin/tsobs" design "$SRC/examples/two-rule.json" -c nominal --backend ipopt 2>&1)
check "installed bin/tsobs designs with --backend ipopt" grep -q "Verdict: verified" <<<"$out"
out=$(TSOBS_PLUGIN_DIR=$PREFIX/lib/tsobs "$PREFIX/bin/tsobs" design "$SRC/examples/two-rule.json" -c nominal --backend ipopt 2>&1)
check "... with TSOBS_PLUGIN_DIR=PREFIX/lib/tsobs (the installed plugin is this build's)" grep -q "Verdict: verified" <<<"$out"

# 2. The Eigen guard, on the installed headers.
EIGEN_CFLAGS=$(pkg-config --cflags eigen3)
guard() {  # guard FLAGS...: compiles a file that includes ts_model.hpp; its diagnostics on stdout
  echo '#include "tsobs/model/ts_model.hpp"' | "$CXX" -std=c++20 -fsyntax-only -x c++ -I"$PREFIX/include" $EIGEN_CFLAGS "$@" - 2>&1
}
refused() {  # refused FRAGMENT FLAGS...: the compile fails and says FRAGMENT
  local frag=$1 out; shift
  out=$(guard "$@") && return 1
  grep -q -- "$frag" <<<"$out"
}
compiles() { local out; out=$(guard "$@") && [ -z "$out" ]; }
check "guard: generic x86-64 without the definitions is refused" refused "Eigen's heap alignment differs"
check "guard: -march=native without the definitions is refused" refused "alignment differs" -march=native
check "guard: generic with the definitions compiles" compiles -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16
check "guard: -march=native with the definitions compiles" compiles -march=native -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16

# 3. The consumer against the install, generic and native.
for variant in generic native; do
  flags=""
  [ "$variant" = native ] && flags=-march=native
  dir=$TMP/consumer-$variant
  step "consumer ($variant): configure" "$TMP/$variant.configure.log" \
    cmake -S "$CONSUMER_SRC" -B "$dir" "${CMAKE_COMMON[@]}" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_PREFIX_PATH="$PREFIX" -DTSOBS_CONSUMER_ROUTE=package || continue
  cmd=$(compile_flags "$dir" 'main\.cpp$')
  check "consumer ($variant): main.cpp gets the Eigen ABI from tsobs::eigen_abi" \
    grep -q -- '-DEIGEN_MAX_ALIGN_BYTES=64 .*-DEIGEN_MAX_STATIC_ALIGN_BYTES=16' <<<"$cmd"
  check "consumer ($variant): main.cpp compiled as C++20 (from tsobs::model)" grep -q -- '-std=[a-z+]*20' <<<"$cmd"
  if [ "$variant" = generic ]; then
    check "consumer (generic): no -march in main.cpp's command" lacks -march "$cmd"
  fi
  step "consumer ($variant): build" "$TMP/$variant.build.log" cmake --build "$dir" -j "$JOBS" || continue
  run_consumer "consumer ($variant)" "$dir/consumer"
done

# 4. The version file.
"$(command -v cmake)" -S "$CONSUMER_SRC" -B "$TMP/consumer-version" "${CMAKE_COMMON[@]}" -DCMAKE_PREFIX_PATH="$PREFIX" \
  -DTSOBS_CONSUMER_ROUTE=package -DTSOBS_REQUIRED_VERSION=0.2 >"$TMP/version.log" 2>&1
rc=$?
check "find_package(tsobs 0.2) refuses 0.1 (exit $rc)" [ "$rc" -ne 0 ]
check "... naming the version" grep -q 'but it set tsobs_VERSION_UNSUITABLE\|version: 0.1.0\|not compatible' "$TMP/version.log"

finish
