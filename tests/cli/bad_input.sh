#!/usr/bin/env bash
# The bad-input corpus (tests/badinput/cases.tsv) through the real binary: every malformed or
# inconsistent model file, gains file and command line must exit with its expected code (2: bad
# input) and say on stderr which field, flag or path is at fault. A crash (signal), a hang or a
# message on stdout only is a failure. The manifest itself is checked too: every committed file
# has a case and every case its file.
source "$(dirname "$0")/lib.bash" "$@"
BAD=$SRC/tests/badinput
EX=$SRC/examples
CASE_TIMEOUT=120  # s; the slowest cases solve a 2-rule design or simulate 20 s of a 2-state plant

# --- the fingerprint of examples/two-rule.json, as this tsobs computes it ----------------------
# The committed gains files carry the fingerprint of today's canonical model JSON; if that ever
# changes, the cases must still test what they were written for, not the fingerprint. verify
# names the model's fingerprint when it refuses another model's gains file.
COMMITTED_FP=$(jq -r .model_fingerprint "$BAD/two-rule.gains.json")
msg=$("$TSOBS" verify "$EX/two-rule.json" "$BAD/gains/gains_other_model.json" 2>&1 >/dev/null)
FP=$(grep -o 'this model is fnv1a64:[0-9a-f]\{16\}' <<<"$msg" | grep -o 'fnv1a64:[0-9a-f]*')
check "verify names the model's fingerprint ($msg)" [ -n "$FP" ]
[ -n "$FP" ] || FP=$COMMITTED_FP
[ "$FP" = "$COMMITTED_FP" ] || echo "note: two-rule.json's fingerprint is now $FP (committed files: $COMMITTED_FP); substituted"
mkdir -p "$TMP/gains" "$TMP/gen"
for f in "$BAD"/gains/*.json "$BAD/two-rule.gains.json"; do
  sed "s/$COMMITTED_FP/$FP/g" "$f" >"$TMP/gains/$(basename "$f")"
done
REF_GAINS=$TMP/gains/two-rule.gains.json
expect_exit 0 "" -- "$TSOBS" verify "$EX/two-rule.json" "$REF_GAINS" --json  # the base file is valid (and verified)

# --- inputs too big to commit: 100000 levels of nesting (a recursive reader overflows its stack)
DEPTH=100000
open=$(printf '%*s' "$DEPTH" '' | tr ' ' '[')
close=$(printf '%*s' "$DEPTH" '' | tr ' ' ']')
printf '%s%s\n' "$open" "$close" >"$TMP/gen/model_deep_arrays.json"
cp "$TMP/gen/model_deep_arrays.json" "$TMP/gen/gains_deep_arrays.json"
{ printf '%*s' "$DEPTH" '' | sed 's/ /{"a": /g'; printf '1'; printf '%*s' "$DEPTH" '' | tr ' ' '}'; echo; } \
  >"$TMP/gen/model_deep_objects.json"
deepen() {  # deepen JQ_FILTER FILE OUT: the filter sets a value to "@DEEP@", replaced by the nesting
  local text
  text=$(jq -c "$1" "$2")
  printf '%s\n' "${text/\"@DEEP@\"/$open$close}" >"$3"
}
deepen '.description = "@DEEP@"' "$EX/two-rule.json" "$TMP/gen/model_deep_description.json"
deepen '.options = {"a": "@DEEP@"}' "$REF_GAINS" "$TMP/gen/gains_deep_options.json"
deepen '.schema_version = "@DEEP@"' "$REF_GAINS" "$TMP/gen/gains_deep_schema_version.json"
for f in "$TMP"/gen/*.json; do
  check "generated $(basename "$f") is $DEPTH levels deep" [ "$(tr -cd '[{' <"$f" | wc -c)" -ge "$DEPTH" ]
done

# --- the manifest ----------------------------------------------------------------------------
declare -A seen
ncases=0
while IFS= read -r line || [ -n "$line" ]; do
  case $line in '#'* | '') continue ;; esac
  # Split on tabs by hand: `read` with IFS=$'\t' would merge an empty column into the next.
  id=${line%%$'\t'*}; rest=${line#*$'\t'}
  cmd=${rest%%$'\t'*}; rest=${rest#*$'\t'}
  code=${rest%%$'\t'*}; frag=${rest#*$'\t'}
  ncases=$((ncases + 1))
  if [ -n "${seen[$id]:-}" ]; then check "case id $id is unique" false; fi
  seen[$id]=1

  model=""
  if [[ $cmd == *"{MODEL}"* ]]; then
    model=$(compgen -G "$BAD/models/$id.*" | head -1)
    check "$id: model file tests/badinput/models/$id.* exists" [ -n "$model" ]
  fi
  gains=$TMP/gains/$id.json
  if [[ $cmd == *"{GAINS}"* ]]; then check "$id: gains file tests/badinput/gains/$id.json exists" [ -f "$gains" ]; fi
  log=""
  if [[ $cmd == *"{LOG}"* ]]; then
    log=$(compgen -G "$BAD/logs/$id.*" | head -1)
    check "$id: log file tests/badinput/logs/$id.* exists" [ -n "$log" ]
  fi
  casetmp=$TMP/case/$id
  mkdir -p "$casetmp"
  expand() {
    local s=$1
    s=${s//\{MODEL\}/$model}; s=${s//\{GAINS\}/$gains}; s=${s//\{REF_GAINS\}/$REF_GAINS}; s=${s//\{LOG\}/$log}
    s=${s//\{EX\}/$EX}; s=${s//\{BAD\}/$BAD}; s=${s//\{GEN\}/$TMP/gen}; s=${s//\{TMP\}/$casetmp}
    printf '%s' "$s"
  }
  # {TMP} is the case's own fresh directory: it must still be empty afterwards (see below).
  cmd_x=$(expand "$cmd"); frag_x=$(expand "$frag")
  read -r -a args <<<"$cmd_x"

  timeout -s KILL "$CASE_TIMEOUT" "$TSOBS" "${args[@]}" </dev/null >"$TMP/out" 2>"$TMP/err"
  rc=$?
  if [ "$rc" -ne "$code" ]; then
    what="exit $rc"
    [ "$rc" -eq 137 ] && what="killed after ${CASE_TIMEOUT} s (hang?)"
    [ "$rc" -gt 128 ] && [ "$rc" -ne 137 ] && what="CRASHED with signal $((rc - 128))"
    echo "FAIL [$id]: expected exit $code, got $what: tsobs $cmd"
    head -c 600 "$TMP/err"; echo
    FAILS=$((FAILS + 1))
  elif ! grep -qiF -- "$frag_x" "$TMP/err"; then
    echo "FAIL [$id]: stderr lacks '$frag_x': tsobs $cmd"
    echo "  stderr: $(head -c 600 "$TMP/err")"
    grep -qiF -- "$frag_x" "$TMP/out" && echo "  (the message went to stdout)"
    FAILS=$((FAILS + 1))
  else
    PASSES=$((PASSES + 1))
  fi
  # A refused run leaves nothing behind in the directory it was pointed at.
  left=$(find "$casetmp" -mindepth 1 | head -3)
  if [ -n "$left" ]; then echo "FAIL [$id]: left files behind: $left"; FAILS=$((FAILS + 1)); fi
done <"$BAD/cases.tsv"

echo "$ncases cases in cases.tsv"
check "at least 45 cases" [ "$ncases" -ge 45 ]
for f in "$BAD"/models/* "$BAD"/gains/* "$BAD"/logs/*; do
  id=$(basename "$f"); id=${id%.*}
  check "$f has a case in cases.tsv" [ -n "${seen[$id]:-}" ]
done
finish
