#!/usr/bin/env bash
# The README's main job: install what is missing, build, and run the FJRM story of the paper
# (Electronics 2022, 11, 1569): analyze, design, verify, simulate. Leaves in out/fjrm/:
#   report.md                the whole report (what every step printed)
#   <example>.gains.json     the gains files of the certified designs
#   <example>.png / .csv     simulation plots (the paper's Figs 5–9) and trajectories
#   c/                       the twist observer as C99 code, its driver, a log and both replays
set -uo pipefail
cd "$(dirname "$0")/.."
bash .ci/install-deps.sh || exit 2
bash .ci/build.sh || exit 2
BUILD_DIR=${TSOBS_BUILD_DIR:-build}
TSOBS="$BUILD_DIR/tsobs"
OUT=out/fjrm
mkdir -p "$OUT"
REPORT="$OUT/report.md"
: > "$REPORT"

step() {  # step TITLE CMD... : runs a command, appends its output to the report, keeps going
  local title=$1; shift
  { echo; echo "## $title"; echo; echo '```'; echo "\$ $*"; } >> "$REPORT"
  "$@" >> "$REPORT" 2>&1
  local rc=$?
  { echo "(exit code $rc)"; echo '```'; } >> "$REPORT"
  echo "[$rc] $title"
}

echo "# tsobs FJRM report ($(date -u +%Y-%m-%dT%H:%MZ))" >> "$REPORT"

# 1. The paper's set-up: 16 rules, y = x4 (motor velocity). Expected: not detectable.
step "Paper set-up: analysis" "$TSOBS" analyze examples/fjrm-paper.json
step "Paper set-up: dmvt design (the sensor cannot see the common angle offset)" \
  "$TSOBS" design examples/fjrm-paper.json --condition dmvt
step "Paper set-up: lipschitz design, the paper's Eq 34" \
  "$TSOBS" design examples/fjrm-paper.json --condition lipschitz --objective max-beta

# 2. What does work with the same sensor: the twist (observable quotient) model.
step "Twist model (y = x4): analysis" "$TSOBS" analyze examples/fjrm-twist.json
step "Twist model: dmvt design, max decay rate" \
  "$TSOBS" design examples/fjrm-twist.json --condition dmvt --objective max-alpha --output "$OUT/fjrm-twist.gains.json"
step "Twist model: verify" "$TSOBS" verify examples/fjrm-twist.json "$OUT/fjrm-twist.gains.json"
step "Twist model: simulate u = sin(pi t) over 20 s" \
  "$TSOBS" simulate examples/fjrm-twist.json "$OUT/fjrm-twist.gains.json" --csv "$OUT/fjrm-twist.csv" \
  --plot "$OUT/fjrm-twist.png" --monte-carlo 20

# 2b. The twist observer on a controller (docs/design.md §12): the certified sample period, the
#     generated C99 code compiled and run on a log, against tsobs' own replay of the same log.
T=0.002
C_DIR="$OUT/c"
mkdir -p "$C_DIR"
step "Twist model: the discrete observer's sample period (RK4, T = $T s)" \
  "$TSOBS" verify examples/fjrm-twist.json "$OUT/fjrm-twist.gains.json" --sample-time "$T" --method rk4
step "Twist model: export-c (C99, RK4, T = $T s)" \
  "$TSOBS" export-c examples/fjrm-twist.json "$OUT/fjrm-twist.gains.json" --output-dir "$C_DIR" --name fjrm_twist \
  --sample-time "$T" --method rk4
step "Twist model: compile the generated observer with a driver (gcc -std=c99 -pedantic -Werror)" \
  gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2 -DOBS=fjrm_twist '-DOBS_HEADER="fjrm_twist.h"' -I"$C_DIR" \
  tests/codegen/driver.c "$C_DIR/fjrm_twist.c" -lm -o "$C_DIR/driver"
step "Twist model: simulate the plant with the discrete observer (the log)" \
  "$TSOBS" simulate examples/fjrm-twist.json "$OUT/fjrm-twist.gains.json" --sample-time "$T" --method rk4 \
  --csv "$C_DIR/log.csv" --plot "$C_DIR/sampled.png"
step "Twist model: run the generated observer on the log" \
  bash -c "'$C_DIR/driver' '$C_DIR/log.csv' u_u y_x4 -0.1 -0.1 -0.1 -0.1 -0.1 > '$C_DIR/c_estimate.csv' && tail -1 '$C_DIR/c_estimate.csv'"
step "Twist model: tsobs estimate on the same log (must equal the C observer's, bit for bit)" \
  bash -c "'$TSOBS' estimate examples/fjrm-twist.json '$OUT/fjrm-twist.gains.json' --data '$C_DIR/log.csv' --method rk4 \
    --xhat0 -0.1 -0.1 -0.1 -0.1 -0.1 --csv '$C_DIR/estimate.csv' && cut -d, -f1-6 '$C_DIR/estimate.csv' | tail -n +2 \
    | cmp - '$C_DIR/c_estimate.csv' && echo 'the C observer and tsobs estimate agree bit for bit'"

# 3. The same plant with a motor encoder (y = x1, x4).
step "Encoder set-up: analysis" "$TSOBS" analyze examples/fjrm-encoder.json
step "Encoder set-up: lipschitz design, max beta (Eq 34 against the domain's beta)" \
  "$TSOBS" design examples/fjrm-encoder.json --condition lipschitz --objective max-beta
step "Encoder set-up: dmvt design, max decay rate" \
  "$TSOBS" design examples/fjrm-encoder.json --condition dmvt --objective max-alpha --output "$OUT/fjrm-encoder.gains.json"
step "Encoder set-up: verify" "$TSOBS" verify examples/fjrm-encoder.json "$OUT/fjrm-encoder.gains.json"
step "Encoder set-up: simulate u = sin(pi t) over 20 s" \
  "$TSOBS" simulate examples/fjrm-encoder.json "$OUT/fjrm-encoder.gains.json" --csv "$OUT/fjrm-encoder.csv" \
  --plot "$OUT/fjrm-encoder.png" --monte-carlo 20

echo
echo "Report: $REPORT"
ls -1 "$OUT"
