#!/usr/bin/env bash
# Every Catch2 test case is a ctest test: catch_discover_tests writes one add_test per name into
# the test_<area>_tests-*.cmake file next to each binary, and some names break CMake's list
# syntax there. Measured: a name ending in "(0, 1]" silently dropped the 27 test cases
# discovered after it from ctest; a name with a ";" became two ctest tests whose filters matched
# nothing, so that test case had never run in CI. So the names each binary lists must be exactly
# the tests ctest was given for it (and tests/CMakeLists.txt passes --warn NoTests, so a filter
# that matches nothing fails).
source "$(dirname "$0")/lib.bash" "$@"
BUILD=$(dirname "$TSOBS")

# What ctest runs, as ctest itself reads the build tree: each test's name and command.
ctest --test-dir "$BUILD" --show-only=json-v1 > "$TMP/ctest.json"
found=0
for bin in "$BUILD"/tests/test_*; do
  [ -x "$bin" ] && [ -f "$bin" ] || continue
  found=$((found + 1))
  area=$(basename "$bin")
  "$bin" --list-test-names-only | grep . | sort > "$TMP/listed"
  jq -r --arg bin "$bin" '.tests[] | select(.command[0] == $bin) | .name' "$TMP/ctest.json" | sort > "$TMP/registered"
  diffs=$(diff "$TMP/listed" "$TMP/registered" | grep '^[<>]' | head -5 | tr '\n' ' ')
  check "$area: $(wc -l < "$TMP/listed") test cases, each one ctest test${diffs:+; differs: $diffs}" [ -z "$diffs" ]
done
check "the test binaries were found under $BUILD/tests" [ "$found" -ge 5 ]
finish
