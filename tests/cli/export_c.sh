#!/usr/bin/env bash
# The generated C observer used as a user would (issue 19 item 4, docs/design.md §12): for the FJRM
# twist and encoder designs, a general model and two plant files,
#  1. tsobs export-c writes NAME.h / NAME.c, which compile with gcc -std=c99 -Wall -Wextra -Werror
#     -pedantic and as C++ (g++ -x c++, same warnings), linked with a small driver
#     (tests/codegen/driver.c);
#  2. tsobs simulate --sample-time writes a log (continuous plant, the discrete observer);
#  3. the driver's estimate on that log equals `tsobs estimate` on the same log, bit for bit.
#     Tolerance 0, derived: both run the same IEEE-754 operations (+, −, ×, /, fabs: correctly
#     rounded or exact) in the same order on the same doubles (the log's u and y are written at
#     round-trip precision, the model's numbers are round-trip literals, strtod and
#     std::from_chars both round correctly), and neither build contracts a·b + c into an FMA
#     (gcc's ISO C modes set -ffp-contract=off; the C++ build gets it explicitly, tsobs is built
#     with it). Any difference is a different map, not rounding;
#  4. the error decays as certified: on the log's true states, ‖e_k‖_P stays below the
#     certificate's bound ρ^k‖e_0‖_P + Σ ρ^(k−1−j)(‖d_j‖_P + rounding) (envelope_ratio <= 1), and
#     the final error is below the initial one;
#  5. a float build (--float) compiles as strictly and converges;
#  6. nothing is lost: a refused export leaves an existing NAME.h/NAME.c untouched.
source "$(dirname "$0")/lib.bash" "$@"
EX=$SRC/examples
DRIVER=$SRC/tests/codegen/driver.c
CFLAGS=(-std=c99 -Wall -Wextra -Werror -pedantic -O2)
CXXFLAGS=(-x c++ -std=c++17 -Wall -Wextra -Werror -pedantic -O2 -ffp-contract=off)

num() { jq -r "$1" <<<"$2"; }
le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a + 0 <= b + 0) }'; }

# run_case ID MODEL GAINS T METHOD U_COLUMNS Y_COLUMNS N_STATES T_END
run_case() {
  local id=$1 model=$2 gains=$3 T=$4 method=$5 ucols=$6 ycols=$7 n=$8 t_end=$9
  local dir=$TMP/$id name
  mkdir -p "$dir"
  name=$(echo "$id" | tr '-' '_')
  expect_exit 0 "Sample-time verdict: verified" -- "$TSOBS" export-c "$model" "$gains" --output-dir "$dir" \
    --name "$name" --sample-time "$T" --method "$method"
  check "$id: $name.h written" [ -f "$dir/$name.h" ]
  check "$id: $name.c written" [ -f "$dir/$name.c" ]
  check "$id: the header states the sample-period verdict" grep -q "Sample-period certificate: verified" "$dir/$name.h"
  check "$id: the header states the fingerprint" grep -q "fingerprint fnv1a64:" "$dir/$name.h"
  check "$id: no heap, no includes beyond math.h" [ -z "$(grep -E 'malloc|calloc|free\(|#include <' "$dir/$name.c" | grep -v '<math.h>')" ]
  check "$id: no mutable global state" [ -z "$(grep -E '^static [a-z]+ ' "$dir/$name.c" | grep -v -E '^static (const|void)')" ]
  local defs=(-DOBS="$name" "-DOBS_HEADER=\"$name.h\"" -I"$dir")
  check "$id: gcc -std=c99 -pedantic -Werror builds driver + observer" \
    gcc "${CFLAGS[@]}" "${defs[@]}" "$DRIVER" "$dir/$name.c" -lm -o "$dir/drv_c"
  check "$id: g++ -x c++ -pedantic -Werror builds driver + observer" \
    g++ "${CXXFLAGS[@]}" "${defs[@]}" "$DRIVER" "$dir/$name.c" -lm -o "$dir/drv_cxx"

  # The log: plant in continuous time, the discrete observer at T; x^(0) = x(0) - e(0) = -0.1.
  local xhat0 sim est
  xhat0=$(printf -- '-0.1 %.0s' $(seq "$n"))
  sim=$("$TSOBS" simulate "$model" "$gains" --t-end "$t_end" --sample-time "$T" --method "$method" \
    --csv "$dir/log.csv" --json 2>&1)
  check "$id: simulate --sample-time ran ($(head -c 300 <<<"$sim"))" [ "$(num .finite "$sim")" = true ]
  check "$id: the simulated run obeys the certificate (envelope ratio $(num .envelope_ratio "$sim"))" \
    le "$(num .envelope_ratio "$sim")" 1
  # shellcheck disable=SC2086
  est=$("$TSOBS" estimate "$model" "$gains" --data "$dir/log.csv" --method "$method" --xhat0 $xhat0 \
    --csv "$dir/est.csv" --json 2>&1)
  check "$id: estimate ran ($(head -c 300 <<<"$est"))" [ "$(num .finite "$est")" = true ]
  check "$id: estimate read the log's period" le "$(num "(.sample_time - $T) | fabs" "$est")" "$(awk -v t="$T" 'BEGIN{print 1e-12*t}')"
  check "$id: the replayed run obeys the certificate (envelope ratio $(num .envelope_ratio "$est"))" \
    le "$(num .envelope_ratio "$est")" 1
  local e_final
  e_final=$(num '[.states[].final_error] | max' "$est")
  check "$id: the error decays (final max |e| $e_final < |e(0)| = 0.1)" le "$e_final" 0.1
  # The estimate columns t, NAME_hat of estimate's CSV against the driver's, bit for bit.
  cut -d, -f1-$((n + 1)) "$dir/est.csv" | tail -n +2 >"$dir/est_xhat.csv"
  local which
  for which in c cxx; do
    # shellcheck disable=SC2086
    "$dir/drv_$which" "$dir/log.csv" "$ucols" "$ycols" $xhat0 >"$dir/out_$which.csv"
    check "$id: the $which build's $(wc -l <"$dir/out_$which.csv") rows equal tsobs estimate's bit for bit" \
      cmp -s "$dir/out_$which.csv" "$dir/est_xhat.csv"
    if ! cmp -s "$dir/out_$which.csv" "$dir/est_xhat.csv"; then
      diff <(head -5 "$dir/out_$which.csv") <(head -5 "$dir/est_xhat.csv") | head -8
    fi
  done
  # The simulation's own estimate is the same map as well; its CSV prints 10 significant digits,
  # a relative rounding of at most 5e-10 (exact zeros compare exactly); awk's own subtraction adds
  # ~1e-16, hence the 1e-4 relative slack on the bound.
  local worst
  worst=$(paste -d, <(cut -d, -f$((n + 2))-$((2 * n + 1)) "$dir/log.csv" | tail -n +2) <(cut -d, -f2-$((n + 1)) "$dir/est_xhat.csv") |
    awk -F, -v n="$n" '{ for (i = 1; i <= n; ++i) { d = $i - $(i + n); if (d < 0) d = -d; s = $(i + n) < 0 ? -$(i + n) : $(i + n);
                          r = s > 0 ? d / s : (d > 0 ? 1 : 0); if (r > w) w = r } } END { print w + 0 }')
  check "$id: simulate's x^ equals estimate's to its 10 printed digits (worst relative $worst)" le "$worst" 5.0005e-10

  # float: the same interface in float; it must compile as strictly and converge.
  mkdir -p "$dir/float"
  expect_exit 0 "" -- "$TSOBS" export-c "$model" "$gains" --output-dir "$dir/float" --name "${name}_f" \
    --sample-time "$T" --method "$method" --float
  check "$id: the float build compiles (C99, -pedantic -Werror)" \
    gcc "${CFLAGS[@]}" -DOBS="${name}_f" "-DOBS_HEADER=\"${name}_f.h\"" -DOBS_REAL=float -I"$dir/float" "$DRIVER" "$dir/float/${name}_f.c" \
    -lm -o "$dir/drv_f"
  # shellcheck disable=SC2086
  "$dir/drv_f" "$dir/log.csv" "$ucols" "$ycols" $xhat0 >"$dir/out_f.csv"
  local fe
  fe=$(paste -d, <(tail -1 "$dir/out_f.csv") <(tail -1 "$dir/est_xhat.csv") |
    awk -F, -v n="$n" '{ for (i = 2; i <= n + 1; ++i) { d = $i - $(i + n + 1); if (d < 0) d = -d; if (d > w) w = d } } END { print w + 0 }')
  check "$id: the float observer ends within 1e-2 of the double one (max |x^_float - x^_double| = $fe)" le "$fe" 1e-2
}

# FJRM twist (y = x4), the committed dmvt design: Euler (max_sample_time 0.23 ms) at 0.1 ms, RK4
# (max 26 ms) at 2 ms.
run_case twist-euler "$EX/fjrm-twist.json" "$EX/fjrm-twist.gains.json" 1e-4 euler u_u y_x4 5 2
run_case twist-rk4 "$EX/fjrm-twist.json" "$EX/fjrm-twist.gains.json" 2e-3 rk4 u_u y_x4 5 4
# FJRM encoder (y = x1, x4), the committed dmvt design: RK4 (max 3.6 ms) at 1 ms.
run_case encoder-rk4 "$EX/fjrm-encoder.json" "$EX/fjrm-encoder.gains.json" 1e-3 rk4 u_u y_x1,y_x4 6 4
# A general model (examples/two-rule.json: premise z = x1, measured) with a nominal design whose
# gains are kept moderate (||W_i|| <= 3: max_sample_time 0.43 s with Euler).
expect_exit 0 "verified" -- "$TSOBS" design "$EX/two-rule.json" --condition nominal --alpha 0.5 --bound-w 3 \
  --output "$TMP/two-rule.gains.json"
run_case two-rule-euler "$EX/two-rule.json" "$TMP/two-rule.gains.json" 0.01 euler u_u y_y 2 10

# Plant files (expression premises, the sector model): the plant's premises and f are written from
# its expression tapes (Tape::c_statements). "zoo" uses every function of the grammar (sin(3 x1)/x1
# becomes sinc; (x1 + 2)^q a pow with a parameter exponent), with nominal (the observer evaluates
# the premises) and dmvt (it copies f); the Van der Pol oscillator's x1^2 (an integer pow, whose
# operands pass through volatile locals) with dmvt and RK4.
cat >"$TMP/zoo.json" <<'JSON'
{ "name": "zoo", "states": ["x1", "x2"], "inputs": ["u"], "outputs": ["y"],
  "parameters": { "k": 0.1, "q": 1.5 },
  "A": [["-1", "k*tanh(x1)"],
        ["k*cos(x1)*exp(x1/4) + 0.05*sin(3*x1)/x1",
         "-2 - k*sqrt(x1^2 + 1)*log(3 + x1) + 0.05*tan(x1/3) + 0.05*abs(x1) + 0.01*(x1 + 2)^q"]],
  "B": [[0], [1]], "C": [[1, 0]],
  "domain": { "x1": [-1, 1], "x2": [-2, 2] }, "input_range": [-1, 1] }
JSON
expect_exit 0 "verified" -- "$TSOBS" design "$TMP/zoo.json" --condition nominal --alpha 0.5 --bound-w 10 --no-robustness \
  --output "$TMP/zoo-nominal.gains.json"
run_case zoo-nominal-euler "$TMP/zoo.json" "$TMP/zoo-nominal.gains.json" 1e-2 euler u_u y_y 2 5
expect_exit 0 "verified" -- "$TSOBS" design "$TMP/zoo.json" --condition dmvt --alpha 0.5 --no-robustness \
  --output "$TMP/zoo-dmvt.gains.json"
run_case zoo-dmvt-euler "$TMP/zoo.json" "$TMP/zoo-dmvt.gains.json" 1e-2 euler u_u y_y 2 5
expect_exit 0 "verified" -- "$TSOBS" design "$EX/vanderpol.json" --condition dmvt --alpha 5 --no-robustness \
  --output "$TMP/vanderpol.gains.json"
run_case vanderpol-rk4 "$EX/vanderpol.json" "$TMP/vanderpol.gains.json" 5e-3 rk4 u_u y_y 2 5

# Nothing lost: a refused export (a design that is not verified) leaves the existing files alone.
KEEP=$TMP/keep
mkdir -p "$KEEP"
echo "old header" >"$KEEP/obs.h"
echo "old source" >"$KEEP/obs.c"
jq '.G = [[[-10],[0]],[[-10],[0]]]' "$TMP/two-rule.gains.json" >"$TMP/unverified.json"
expect_exit 2 "not verified" -- "$TSOBS" export-c "$EX/two-rule.json" "$TMP/unverified.json" --output-dir "$KEEP" \
  --name obs --sample-time 0.01
check "a refused export-c leaves obs.h and obs.c untouched" [ "$(cat "$KEEP/obs.h" "$KEEP/obs.c")" = "$(printf 'old header\nold source')" ]
check "a refused export-c leaves nothing else" [ "$(ls -A "$KEEP" | wc -l)" -eq 2 ]
expect_exit 0 "" -- "$TSOBS" export-c "$EX/two-rule.json" "$TMP/two-rule.gains.json" --output-dir "$KEEP" --name obs \
  --sample-time 0.01
check "a successful export-c leaves no temporary" [ "$(ls -A "$KEEP" | tr '\n' ' ')" = "obs.c obs.h " ]
check "a successful export-c replaces obs.h" grep -q "obs_step" "$KEEP/obs.h"
check "a successful export-c replaces obs.c" grep -q "obs_rhs" "$KEEP/obs.c"
finish
