#!/usr/bin/env bash
# Numerically hard cases through the real binary (README "What tsobs guarantees"): the verdict the CLI prints, its
# exit code (0 verified, 1 not), no crash or hang, and --time-limit honoured. Models in
# tests/hard/ (each file's "description" says what is known about it analytically).
#  1. nearly infeasible LMIs, both sides of an analytically known edge;
#  2. unbounded objectives without bounds;
#  3. badly scaled plants and --scale-states;
#  4. planted unobservable subspaces (seeded random models);
#  5. an optimum approached only as the gains blow up;
#  6. --time-limit: a run ends within the limit + SLACK seconds and is not a design.
source "$(dirname "$0")/lib.bash" "$@"
H=$SRC/tests/hard
EX=$SRC/examples
# Slack of --time-limit: process start, model load and the certification after the solve are
# not limited (milliseconds here); 1 s covers them with a wide margin on a loaded 2-core machine.
SLACK=1.0

# run_json OUT -- ARGS: tsobs design ... --json into $OUT, rc in $rc; a signal is a failure.
run_json() {
  local out=$1; shift 2
  timeout -s KILL 120 "$TSOBS" "$@" --json >"$out" 2>"$TMP/err" </dev/null
  rc=$?
  if [ "$rc" -gt 2 ]; then echo "FAIL: crashed or hung (exit $rc): tsobs $*"; head -5 "$TMP/err"; FAILS=$((FAILS + 1)); fi
}
jqv() { jq -r "$1" "$2"; }

# --- 1. nearly infeasible: x' = -0.5x with no usable output, lipschitz: feasible iff beta < 0.5 ---
expect_exit 0 "verified" -- "$TSOBS" design "$H/edge-scalar.json" -c lipschitz -o feasible --beta 0.4999999995
run_json "$TMP/e1.json" -- design "$H/edge-scalar.json" -c lipschitz -o feasible --beta 0.4999999995
# The best margin at beta = 0.5(1 - 1e-9) is of order 1e-9: the proof works at that level.
check "edge below: margin is of order 1e-9 ($(jqv .margin "$TMP/e1.json"))" \
  [ "$(jqv '.margin > 0 and .margin < 1e-7' "$TMP/e1.json")" = true ]
expect_exit 1 "inconclusive" -- "$TSOBS" design "$H/edge-scalar.json" -c lipschitz -o feasible --beta 0.5000000005
# Two-state: x1 unobservable with eigenvalue -0.7, so a decay rate alpha < 0.7 exactly.
expect_exit 0 "verified" -- "$TSOBS" design "$H/edge-alpha.json" -c nominal --alpha 0.699999999
expect_exit 1 "infeasible" -- "$TSOBS" design "$H/edge-alpha.json" -c nominal --alpha 0.700000001
run_json "$TMP/e2.json" -- design "$H/edge-alpha.json" -c nominal -o max-alpha
check "edge max-alpha: verified below the supremum 0.7 ($(jqv .alpha "$TMP/e2.json"))" \
  [ "$(jqv '.verdict == "verified" and .alpha < 0.7 and .alpha > 0.69' "$TMP/e2.json")" = true ]

# --- 2. unbounded objectives (C = I: any beta, any alpha with large enough gains) --------------
U="$H/unbounded-beta.json"
NOB=(--bound-p none --bound-w none)
# The barrier's iterates diverge (iteration limit): not a design, whatever its last point is.
expect_exit 1 "not a design" -- "$TSOBS" design "$U" -c lipschitz -o max-beta "${NOB[@]}" --backend barrier --formulation full
# The reduced formulation (auto's choice without the gain bound) reaches the cap gamma = epsilon,
# where the rule blocks have no margin beyond epsilon for gains of 1e9: no design, and why.
expect_exit 1 "no design recovered" -- "$TSOBS" design "$U" -c lipschitz -o max-beta "${NOB[@]}" --backend barrier
# NLopt stops at the formulation's cap beta* <= 1/sqrt(epsilon): if it ever comes back verified,
# the cap must be named, never passed off as the plant's optimum.
run_json "$TMP/u1.json" -- design "$U" -c lipschitz -o max-beta "${NOB[@]}" --backend nlopt
check "unbounded max-beta (nlopt): not verified, or verified with the cap named (rc $rc)" \
  [ "$rc" -eq 1 -o "$(jqv '.active_bounds | map(test("gamma >= epsilon")) | any' "$TMP/u1.json")" = true ]
run_json "$TMP/u2.json" -- design "$U" -c nominal -o max-alpha "${NOB[@]}" --backend nlopt
check "unbounded max-alpha (nlopt): verified only at alpha_max with the cap named (rc $rc)" \
  [ "$rc" -eq 1 -o "$(jqv '.alpha >= 999 and (.active_bounds | map(test("alpha_max")) | any)' "$TMP/u2.json")" = true ]
expect_exit 1 "not a design" -- "$TSOBS" design "$U" -c nominal -o max-alpha "${NOB[@]}" --backend ipopt --time-limit 1

# --- 3. badly scaled plants --------------------------------------------------------------------
S12=$H/badly-scaled-1e12.json
S16=$H/badly-scaled-1e16.json
expect_exit 1 "inconclusive" -- "$TSOBS" design "$S12" -c nominal
expect_exit 1 "inconclusive" -- "$TSOBS" design "$S12" -c nominal --bound-p 10
expect_exit 0 "verified" -- "$TSOBS" design "$S12" -c nominal --scale-states auto --bound-p 10 --output "$TMP/s12.json"
# The gains file is in the original coordinates and certifies there, by `tsobs verify` alone.
expect_exit 0 "verified" -- "$TSOBS" verify "$S12" "$TMP/s12.json"
check "scaled design records its scaling" [ "$(jq -c .options.state_scaling.exponents "$TMP/s12.json")" = "[-10,0,10]" ]
# lipschitz is not invariant under x = D x~: refused (bad usage), nothing written.
expect_exit 2 "lipschitz" -- "$TSOBS" design "$S12" -c lipschitz --scale-states auto --output "$TMP/s12-lip.json"
check "refused scaling wrote nothing" [ ! -e "$TMP/s12-lip.json" ]
# Entries spanning 1e-8 .. 1e8: proved in the scaled coordinates, but the unscaled blocks
# (cond ~ 1e16) are beyond a rounding-aware proof: inconclusive, not verified, nothing written.
run_json "$TMP/s16.json" -- design "$S16" -c nominal --scale-states auto --bound-p 10 --output "$TMP/s16-gains.json"
check "1e16 spread: inconclusive in original coordinates, verified scaled (rc $rc)" \
  [ "$rc" -eq 1 -a "$(jqv '.verdict == "inconclusive" and .scaled_verdict == "verified"' "$TMP/s16.json")" = true ]
check "1e16 spread: no gains file" [ ! -e "$TMP/s16-gains.json" ]

# --- 4. planted unobservable subspaces -------------------------------------------------------------
for m in planted-k1 planted-k2; do
  check "$m: analyze says infeasible with a re-checked certificate" \
    [ "$("$TSOBS" analyze "$H/$m.json" --json | jq -r '.verdict + " " + (.certificate_check.valid | tostring)')" = "infeasible true" ]
  expect_exit 0 "certificate re-checked" -- "$TSOBS" analyze "$H/$m.json"
  expect_exit 1 "certificate re-checked" -- "$TSOBS" design "$H/$m.json" -c nominal
  expect_exit 1 "in all 2 vertices" -- "$TSOBS" design "$H/$m.json" -c dmvt
  out=$("$TSOBS" design "$H/$m.json" -c dmvt 2>&1)
  check "$m dmvt: the report speaks of vertices, not rules" bash -c '! grep -qw "rules\|rule" <<<"$1"' _ "$(grep -E 'why|Z_' <<<"$out")"
done

# --- 5. optimum only approached as the gains blow up (sup alpha = 0.5, not attained) ------------
G=$H/gain-blowup.json
run_json "$TMP/g1.json" -- design "$G" -c dmvt -o max-alpha --output "$TMP/g1-gains.json"
check "bounded gains: verified at a finite alpha < 0.5 ($(jqv .alpha "$TMP/g1.json"))" \
  [ "$rc" -eq 0 -a "$(jqv '.verdict == "verified" and .alpha < 0.5 and .alpha > 0.49' "$TMP/g1.json")" = true ]
expect_exit 0 "verified" -- "$TSOBS" verify "$G" "$TMP/g1-gains.json"
expect_exit 1 "not a design" -- "$TSOBS" design "$G" -c dmvt -o max-alpha "${NOB[@]}" --backend ipopt --time-limit 1
run_json "$TMP/g2.json" -- design "$G" -c dmvt -o max-alpha "${NOB[@]}" --backend nlopt --output "$TMP/g2-gains.json"
if [ "$rc" -eq 0 ]; then
  # Verified only at the alpha it certified: the gains file says that alpha, below 0.5, and verifies.
  check "unbounded gains, verified: alpha < 0.5 and the file's alpha is the reported one" \
    [ "$(jq -n --slurpfile a "$TMP/g2.json" --slurpfile b "$TMP/g2-gains.json" '$a[0].alpha == $b[0].alpha and $a[0].alpha < 0.5')" = true ]
  expect_exit 0 "verified" -- "$TSOBS" verify "$G" "$TMP/g2-gains.json"
else
  check "unbounded gains, not verified: exit 1 (got $rc), no gains file" [ "$rc" -eq 1 -a ! -e "$TMP/g2-gains.json" ]
fi

# --- 6. --time-limit honoured, and a stopped run is not a design -----------------------------
# timed LIMIT ARGS: runs tsobs design with --time-limit LIMIT, checks exit 1 and the wall time.
timed() {
  local limit=$1; shift
  local t0 t1
  t0=$(date +%s.%N)
  timeout -s KILL 120 "$TSOBS" design "$@" --time-limit "$limit" >"$TMP/t.log" 2>&1 </dev/null
  rc=$?
  t1=$(date +%s.%N)
  local dt
  dt=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')
  echo "note: --time-limit $limit: $(printf %.2f "$dt") s, exit $rc: $*"
  check "time limit $limit honoured ($(printf %.2f "$dt") s <= $limit + $SLACK)" awk -v d="$dt" -v l="$limit" -v s="$SLACK" 'BEGIN { exit !(d <= l + s) }'
  check "stopped run: exit 1 (got $rc)" [ "$rc" -eq 1 ]
}
timed 1 "$EX/fjrm-encoder.json" -c lipschitz --backend nlopt --output "$TMP/tl.json"
check "stopped run wrote no gains file" [ ! -e "$TMP/tl.json" ]
timed 0.5 "$G" -c dmvt -o max-alpha "${NOB[@]}" --backend ipopt

# --- 7. --formulation -------------------------------------------------------------------------
expect_exit 2 "--formulation" -- "$TSOBS" design "$EX/two-rule.json" -c nominal --formulation sideways
# The reduced formulation cannot keep a gain bound: a clear usage error naming it, exit 2.
expect_exit 2 "reduced" -- "$TSOBS" design "$EX/two-rule.json" -c lipschitz --formulation reduced
finish
