#!/usr/bin/env bash
# Builds tsobs_bench (Release) and runs it; every argument goes to tsobs_bench.
#   benchmarks/run.sh                 full run (r up to 4096, 3 repeats), results in benchmarks/results/
#   benchmarks/run.sh --quick         under a minute, results in benchmarks/results/quick/
#   benchmarks/run.sh --max-rules 1024 --backends barrier,ipopt --references sdpa,dsdp,csdp
#   benchmarks/run.sh max-alpha       the max-alpha rows (benchmarks/alpha.hpp), results in benchmarks/results/max-alpha.md
# Build directory: $TSOBS_BENCH_BUILD_DIR (default <repo>/build-bench). Parallel jobs: $JOBS (default 2).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
build="${TSOBS_BENCH_BUILD_DIR:-$repo/build-bench}"
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$repo" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DTSOBS_BUILD_BENCHMARKS=ON >/dev/null
fi
cmake --build "$build" --target tsobs_bench -j "${JOBS:-2}" >/dev/null
for s in sdpa csdp dsdp5 gnuplot; do
  command -v "$s" >/dev/null 2>&1 || echo "run.sh: warning: $s not on PATH (its rows / the plot will say so)" >&2
done
exec "$build/benchmarks/tsobs_bench" "$@"
