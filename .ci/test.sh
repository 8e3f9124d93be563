#!/usr/bin/env bash
# The README's test command: installs what is missing, then runs the whole test suite in three
# stages, and exits non-zero when any of them fails:
#   1. Release build (build/) and ctest: unit tests, the problem set against every backend and
#      the reference SDP solvers, the hard numerical cases, the regressions on the committed gains
#      files, the bad-input corpus through the real binary;
#   2. the same suite built by clang with AddressSanitizer + UndefinedBehaviorSanitizer
#      (.ci/sanitize.sh, build-asan/);
#   3. libFuzzer on the model-file, gains-file and log readers, a minute, the three at once (.ci/fuzz.sh,
#      in build-asan/ too; TSOBS_FUZZ_SECONDS changes the time).
# Every stage runs even when an earlier one failed, so one CI run reports all failures.
# After a change, `ctest --test-dir build` re-runs stage 1 alone in seconds.
set -uo pipefail
cd "$(dirname "$0")/.."
bash .ci/install-deps.sh || exit 1
start=$(date +%s)
declare -a failed=()
stage() {
  local name=$1
  shift
  local t0
  t0=$(date +%s)
  echo "=== test.sh: stage '$name' ==="
  if "$@"; then
    echo "=== test.sh: stage '$name' passed in $(( $(date +%s) - t0 )) s ==="
  else
    echo "=== test.sh: stage '$name' FAILED after $(( $(date +%s) - t0 )) s ==="
    failed+=("$name")
  fi
}
release() {
  bash .ci/build.sh || return 1
  ctest --test-dir "${TSOBS_BUILD_DIR:-build}" --output-on-failure -j"$(nproc)" --timeout 900
}
stage release release
stage sanitizers bash .ci/sanitize.sh
stage fuzz bash .ci/fuzz.sh
echo "test.sh: $(( $(date +%s) - start )) s in all"
if [ ${#failed[@]} -gt 0 ]; then
  echo "test.sh: FAILED stages: ${failed[*]}"
  exit 1
fi
echo "test.sh: all stages passed"
