#!/usr/bin/env bash
# Exit code 3, "internal error", for a failure that is not the input's: a design whose Newton
# matrix does not fit in the memory the process may use. Valid input that the machine cannot
# serve must never be reported as "bad input" (exit 2), and must not crash.
#
# How: the address space is limited (ulimit -v) to what the program needs to load and solve a
# small model plus a margin, found by a ladder of limits; then a 1024-rule model from the
# benchmark's family must run out of memory in the solve. Skipped under AddressSanitizer, whose
# shadow memory needs terabytes of address space (and whose allocator aborts instead of throwing).
source "$(dirname "$0")/lib.bash" "$@"
BENCH=$(dirname "$TSOBS")/benchmarks/tsobs_bench
# (GCC links the ASan runtime as libasan.so, clang into the binary: look for its entry point.)
if grep -qa __asan_init "$TSOBS"; then
  echo "skipped: AddressSanitizer build"
  exit 0
fi
if [ ! -x "$BENCH" ]; then
  echo "skipped: no tsobs_bench next to $TSOBS (TSOBS_BUILD_BENCHMARKS=OFF) to write the large model"
  exit 0
fi
"$BENCH" --write-models "$TMP" --min-rules 1024 --max-rules 1024 --no-fjrm >/dev/null 2>&1
BIG=$TMP/synthetic-r1024.json
check "the benchmark wrote the 1024-rule model" [ -f "$BIG" ]

# The smallest limit (in steps of 16 MB) at which a small design runs to its verdict.
limit=""
for kb in $(seq 32768 16384 1048576); do
  if (ulimit -v "$kb"; "$TSOBS" design "$SRC/examples/two-rule.json" -c nominal >/dev/null 2>&1); then
    limit=$kb
    break
  fi
done
check "a small design runs within 1 GB of address space" [ -n "$limit" ]
if [ -n "$limit" ]; then
  # 16 MB above what the small design needed: the 1024-rule Newton matrix, its factor and the
  # 1024 dual blocks need far more (about 100 MB resident, measured).
  kb=$((limit + 16384))
  out=$( (ulimit -v "$kb"; "$TSOBS" design "$BIG" -c nominal --time-limit 60) 2>&1)
  rc=$?
  check "out of memory is exit 3, got $rc: $(tail -1 <<<"$out")" [ "$rc" -eq 3 ]
  check "out of memory says internal error: $(tail -1 <<<"$out")" grep -q "internal error" <<<"$out"
  check "out of memory is not called bad input" bash -c "! grep -qi 'bad input' <<<\"\$1\"" _ "$out"
fi
finish
