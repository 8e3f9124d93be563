#!/usr/bin/env bash
# Prints the README's FJRM results table from real runs: every example x every condition, with
# the objective that condition optimises (nominal/dmvt: max-alpha; lipschitz/structured: max-beta).
# Usage: bash examples/fjrm-results.sh [TSOBS_BINARY] [BACKEND]
set -uo pipefail
cd "$(dirname "$0")/.."
TSOBS=${1:-build/tsobs}
BACKEND=${2:-auto}
echo "| example | condition | objective | verdict | observer proved | alpha | beta* | beta_req | beta*/beta_req | solve time [s] |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for ex in fjrm-paper fjrm-encoder fjrm-twist; do
  for cond in nominal lipschitz structured dmvt; do
    case $cond in nominal|dmvt) obj=max-alpha ;; *) obj=max-beta ;; esac
    out=$("$TSOBS" design "examples/$ex.json" --condition "$cond" --objective "$obj" --backend "$BACKEND" --json 2>&1)
    rc=$?
    if ! jq -e . >/dev/null 2>&1 <<<"$out"; then
      echo "| $ex | $cond | $obj | error (exit $rc): $(head -c 120 <<<"$out" | tr '\n|' '  ') | | | | | | |"
      continue
    fi
    jq -r --arg ex "$ex" --arg cond "$cond" --arg obj "$obj" '
      def f: if . == null then "–" else (. * 1e4 | round / 1e4 | tostring) end;
      def g: if . == null then "–" else tostring | .[0:8] end;
      "| \($ex) | \($cond) | \($obj) | \(.verdict) | \(if .observer_proved then "yes" else "no" end) | \(if .verdict == "infeasible" then "–" else (.alpha | f) end) | \(if .verdict == "infeasible" then "–" else (.beta | g) end) | \(.beta_required | g) | \(if (.verdict != "infeasible" and .beta != null and .beta_required != null) then (.beta / .beta_required | tostring | .[0:8]) else "–" end) | \(.solve_time_s // 0 | f) |"' <<<"$out"
  done
done
