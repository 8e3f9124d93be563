#!/usr/bin/env bash
# Fuzzes the model-file, gains-file and log readers with libFuzzer (clang, ASan + UBSan, assertions
# on) for a bounded time, the three at once, and fails on any crash, leak, timeout, out-of-memory
# or sanitizer report. The targets are built in the sanitizer stage's tree (${TSOBS_ASAN_BUILD_DIR:-build-asan},
# .ci/configure-asan.sh), against its instrumented model library: after .ci/sanitize.sh only the
# three fuzz targets are left to build.
#   TSOBS_FUZZ_SECONDS   wall time of the three (default 60)
# Findings are kept in $BUILD_DIR/fuzz-artifacts/<target>/: each one becomes a regression case
# (tests/badinput/ + cases.tsv, or tests/model/test_fuzz_regressions.cpp).
set -uo pipefail
cd "$(dirname "$0")/.."
SRC=$PWD
BUILD_DIR=${TSOBS_ASAN_BUILD_DIR:-build-asan}
SECONDS_PER_TARGET=${TSOBS_FUZZ_SECONDS:-60}
start=$(date +%s)

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# CLN's one static allocation that is never freed (tests/lsan.supp).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$SRC/tests/lsan.supp}
TSOBS_ASAN_BUILD_DIR=$BUILD_DIR bash .ci/configure-asan.sh || exit 1
cmake --build "$BUILD_DIR" --target fuzz_model_file fuzz_gains_file fuzz_log_csv -j"${TSOBS_JOBS:-2}" || exit 1

# The three targets run at once (the machine's cores shared among them: on 2 cores each gets about
# two thirds of one for the SECONDS_PER_TARGET of wall time), then each is judged on its own log.
declare -A pid_of=()
for t in model gains log; do
  name=fuzz_${t}_file
  [ "$t" = log ] && name=fuzz_log_csv
  exe=$BUILD_DIR/tests/fuzz/$name
  work=$BUILD_DIR/fuzz-corpus/$t          # grows across runs (the first directory is written to)
  art=$BUILD_DIR/fuzz-artifacts/$t/
  log=$BUILD_DIR/fuzz-$t.log
  rm -rf "$art"; mkdir -p "$work" "$art"  # artifacts are this run's findings
  # Seeds (read only): the committed seeds, the examples and the bad-input corpus.
  bad=$SRC/tests/badinput/models; [ "$t" = gains ] && bad=$SRC/tests/badinput/gains
  [ "$t" = log ] && bad=$SRC/tests/badinput/logs
  seeds=("$SRC/tests/fuzz/corpus/$t" "$bad")
  [ "$t" = log ] || seeds+=("$SRC/examples")
  # A 1 MB stack: recursion in proportion to the input (copying or printing nested JSON) then
  # overflows at the ~8000 levels that -max_len allows, as it would at 100000 levels with 8 MB.
  (ulimit -s 1024 && exec "$exe" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -timeout=10 -max_len=16384 \
    -dict="$SRC/tests/fuzz/$t.dict" -artifact_prefix="$art" -print_final_stats=1 \
    "$work" "${seeds[@]}") >"$log" 2>&1 &
  pid_of[$t]=$!
done

status=0
for t in model gains log; do
  name=fuzz_${t}_file
  [ "$t" = log ] && name=fuzz_log_csv
  art=$BUILD_DIR/fuzz-artifacts/$t/
  log=$BUILD_DIR/fuzz-$t.log
  wait "${pid_of[$t]}"
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
  echo "$name: exit $rc, ${execs:-?} executions in ${SECONDS_PER_TARGET} s, ${cov:-cov ?}"
  if [ "$rc" -ne 0 ] || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: (Address|Undefined|Leak)' "$log" \
     || [ -n "$(ls -A "$art")" ]; then
    echo "$name: FAILED (log: $log, artifacts: $art)"
    grep -E -A30 'ERROR:|runtime error:|fuzz_(model|gains)_file: |fuzz_log_csv: ' "$log" | head -60
    status=1
  fi
done
echo "fuzz.sh: $(( $(date +%s) - start )) s in all"
exit $status
