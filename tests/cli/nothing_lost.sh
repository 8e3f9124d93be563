#!/usr/bin/env bash
# "Nothing is lost" (docs/design.md §7: gains files are written atomically; a failed design never
# overwrites an existing one):
#  a) an existing gains file is byte-identical, with the same mtime and inode, after a design
#     that fails (infeasible, not verified, stopped by SIGINT or SIGTERM mid-solve), and no
#     temporary or probe file is left beside it;
#  b) a run stopped by --time-limit is not a design: exit 1, no gains file, no partial or
#     temporary file (even when the point where it stopped would certify);
#  c) failing export-sdpa and analyze --write-quotient runs leave no file;
#  d) files beside the output are not touched either (a user's gains.json.probe).
# A successful design over the same file is the control: it must replace the file (new inode),
# so the checks above can see a change.
source "$(dirname "$0")/lib.bash" "$@"
EX=$SRC/examples
OUT=$TMP/out
mkdir -p "$OUT"

stamp() { stat -c '%i %s %y' "$1"; }  # inode, size, mtime (ns)
# snapshot DIR: every entry with its stamp and checksum, to compare before/after.
snapshot() { (cd "$1" && for f in $(ls -A | sort); do echo "$f $(stamp "$f") $(cksum <"$f")"; done); }

EXISTING=$OUT/gains.json
cp "$SRC/tests/badinput/two-rule.gains.json" "$TMP/original.json"
# fresh_existing: a new copy of the previous design (an mtime no write can reproduce by
# accident), and the snapshot the next expect_untouched compares with. Each check starts from
# it, so one failure does not cascade into the next.
fresh_existing() {
  rm -f "$EXISTING"
  cp "$TMP/original.json" "$EXISTING"
  touch -d '2020-01-01 00:00:00' "$EXISTING"
  before=$(snapshot "$OUT")
}
fresh_existing

# expect_untouched WHAT: the output directory is exactly as it was before the run.
expect_untouched() {
  local after
  after=$(snapshot "$OUT")
  if [ "$after" = "$before" ]; then
    PASSES=$((PASSES + 1))
  else
    echo "FAIL: $1: the output directory changed"
    diff <(echo "$before") <(echo "$after") | sed 's/^/    /'
    FAILS=$((FAILS + 1))
  fi
  cmp -s "$EXISTING" "$TMP/original.json" || { echo "FAIL: $1: $EXISTING is not byte-identical"; FAILS=$((FAILS + 1)); }
}

# --- a) failed designs --------------------------------------------------------------------------
# Infeasible: the paper's sensor set has an unobservable common angle offset (a re-checked dual
# certificate ends the run before any solve).
expect_exit 1 "infeasible" -- "$TSOBS" design "$EX/fjrm-paper.json" --condition dmvt --output "$EXISTING"
expect_untouched "infeasible dmvt design (fjrm-paper)"
fresh_existing
expect_exit 1 "infeasible" -- "$TSOBS" design "$EX/fjrm-paper.json" --condition lipschitz --output "$EXISTING"
expect_untouched "infeasible lipschitz design (fjrm-paper)"

# Interrupted mid-solve: the 16-rule lipschitz problem on the NLopt backend takes tens of seconds
# (about 40 s here), so a signal after 2 s lands inside the β search or the solve. timeout exits
# 124 when it had to send the signal: anything else means the run was not interrupted and the
# check below would prove nothing.
for sig in INT TERM; do
  fresh_existing
  timeout -s "$sig" 2 "$TSOBS" design "$EX/fjrm-encoder.json" --condition lipschitz --backend nlopt \
    --beta-evaluations 2000 --output "$EXISTING" >"$TMP/sig.log" 2>&1 </dev/null
  rc=$?
  check "SIG$sig reached the design mid-run (timeout exit $rc, 124 expected)" [ "$rc" -eq 124 ]
  expect_untouched "design interrupted by SIG$sig"
done

# Stopped by the time limit: not a finished design (cli/cmd_design.cpp), whatever the point where
# the backend stopped would certify: exit 1, the existing file as it was, no temporary file.
# --time-limit covers the whole run (beta search + solve); 10 ms is far below the 60 ms this
# design takes to finish on the barrier backend (README), so the run is always stopped.
time_limited() {
  local out=$1; shift
  "$TSOBS" design "$EX/fjrm-encoder.json" --condition lipschitz --time-limit 0.01 --beta-evaluations 100 \
    --output "$out" "$@" >"$TMP/tl.log" 2>&1 </dev/null
  rc=$?
}
fresh_existing
time_limited "$EXISTING"
check "time-limited design: exit 1 (stopped, not a design), got $rc" [ "$rc" -eq 1 ]
check "time-limited design: the report says the run was stopped" grep -q "the run was stopped\|time limit was used up" "$TMP/tl.log"
expect_untouched "design stopped by --time-limit 0.01 over an existing file"
left=$(cd "$OUT" && ls -A | grep -v -x gains.json)
check "time-limited design: no temporary file ($left)" [ -z "$left" ]
# The same with a backend that gets to iterate: the FJRM lipschitz design on NLopt takes ~40 s.
fresh_existing
"$TSOBS" design "$EX/fjrm-encoder.json" --condition lipschitz --backend nlopt --time-limit 1 --beta-evaluations 100 \
  --output "$EXISTING" >"$TMP/tl.log" 2>&1 </dev/null
rc=$?
check "time-limited nlopt design: exit 1, got $rc" [ "$rc" -eq 1 ]
expect_untouched "nlopt design stopped by --time-limit 1 over an existing file"

# Bad input after the model loaded (unknown backend): nothing written.
fresh_existing
expect_exit 2 "backend" -- "$TSOBS" design "$EX/two-rule.json" --condition nominal --backend foo --output "$EXISTING"
expect_untouched "design with an unknown backend"

# --- b) a time-limited run into a new file: no gains file, no partial file, no temp file -------
NEW=$TMP/new
mkdir -p "$NEW"
time_limited "$NEW/gains.json" --report "$NEW/report.txt"
check "--time-limit 0.01: exit 1 (stopped), got $rc" [ "$rc" -eq 1 ]
check "--time-limit 0.01: no gains file written" [ ! -e "$NEW/gains.json" ]
check "--time-limit 0.01: the report says the gains were not written" grep -q "not written" "$NEW/report.txt"
left=$(find "$NEW" -mindepth 1 ! -name report.txt)
check "--time-limit 0.01: no partial or temporary file left ($left)" [ -z "$left" ]

# --- c) export-sdpa and analyze --write-quotient failures leave no file ------------------------
C=$TMP/c
mkdir -p "$C"
expect_exit 2 "max-alpha" -- "$TSOBS" export-sdpa "$EX/two-rule.json" --condition nominal --objective max-alpha --output "$C/p.dat-s"
expect_exit 2 "mismatch" -- "$TSOBS" export-sdpa "$EX/two-rule.json" --condition structured --output "$C/p.dat-s"
expect_exit 2 "rules[0].A" -- "$TSOBS" export-sdpa "$SRC/tests/badinput/models/model_ragged_A.json" --condition nominal --output "$C/p.dat-s"
expect_exit 2 "no common unobservable" -- "$TSOBS" analyze "$EX/fjrm-encoder.json" --write-quotient "$C/q.json"
expect_exit 2 "rules[0].A" -- "$TSOBS" analyze "$SRC/tests/badinput/models/model_ragged_A.json" --write-quotient "$C/q.json"
left=$(find "$C" -mindepth 1)
check "failed export-sdpa / --write-quotient runs left no file ($left)" [ -z "$left" ]
# ... and over an existing file they leave it as it was.
fresh_existing
expect_exit 2 "max-alpha" -- "$TSOBS" export-sdpa "$EX/two-rule.json" --condition nominal --objective max-alpha --output "$EXISTING"
expect_exit 2 "no common unobservable" -- "$TSOBS" analyze "$EX/fjrm-encoder.json" --write-quotient "$EXISTING"
expect_untouched "failed export-sdpa / --write-quotient over an existing file"

# --- control: a successful design does replace the file, atomically, and leaves no temp file ----
fresh_existing
expect_exit 0 "verified" -- "$TSOBS" design "$EX/two-rule.json" --condition nominal --output "$EXISTING"
check "a verified design replaces the file (new inode)" [ "$(stat -c %i "$EXISTING")" != "$(echo "$before" | awk '$1 == "gains.json" {print $2}')" ]
check "the replaced file is a gains file for the model" [ "$(jq -r .verdict "$EXISTING")" = verified ]
left=$(cd "$OUT" && ls -A | grep -v -x -e gains.json)
check "no temporary file after a successful design ($left)" [ -z "$left" ]

# --- d) neighbours of the output file --------------------------------------------------------------
D=$TMP/d
mkdir -p "$D"
echo "a user's file, not tsobs's" >"$D/gains.json.probe"
touch -d '2020-01-01 00:00:00' "$D/gains.json.probe"
probe_before=$(stamp "$D/gains.json.probe")
expect_exit 0 "verified" -- "$TSOBS" design "$EX/two-rule.json" --condition nominal --output "$D/gains.json"
check "a user's gains.json.probe beside --output gains.json survives a design" [ -f "$D/gains.json.probe" ]
check "... unchanged" [ "$(stamp "$D/gains.json.probe" 2>/dev/null)" = "$probe_before" ]
finish
