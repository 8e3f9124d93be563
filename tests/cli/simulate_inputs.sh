#!/usr/bin/env bash
# simulate with the user's input and measurement noise (docs/design.md §6.4) through the real
# binary: --input expressions, --input-csv profiles (a simulated log replays as the input bit for
# bit), seeded --noise (reproducible, 0 is the noiseless run, the noisy log replays in estimate),
# the estimate's own domain exit, --plot by extension, and the "what the user sees" fixes of
# design's report (nominal's premises, the verdict before the solver's status).
source "$(dirname "$0")/lib.bash" "$@"
not() { ! "$@"; }
EX=$SRC/examples
M=$EX/two-rule.json
G=$SRC/tests/badinput/two-rule.gains.json
# The committed gains file carries the fingerprint of the model as it was; refresh it as
# bad_input.sh does, from the message of a refused run.
fp=$("$TSOBS" verify "$M" "$SRC/tests/badinput/gains/gains_other_model.json" 2>&1 | grep -o 'this model is fnv1a64:[0-9a-f]*' | grep -o 'fnv1a64:[0-9a-f]*')
jq --arg fp "$fp" '.model_fingerprint = $fp' "$G" >"$TMP/g.json"
G=$TMP/g.json

# simulate --json without --sample-time (it failed with an internal error before: update(null)).
expect_exit 0 '"finite": true' -- "$TSOBS" simulate "$M" "$G" --t-end 1 --json

# --- the input ------------------------------------------------------------------------------
out=$("$TSOBS" simulate "$M" "$G" --t-end 5 --input "0.5*sin(2*t)")
check "text names the input" grep -q "input: u = 0.5\*sin(2\*t)" <<<"$out"
check "text names the plant" grep -q "plant: the T-S model itself" <<<"$out"
out=$("$TSOBS" simulate "$M" "$G" --t-end 5)
check "default input named" grep -q "input: u = sin(pi t) (the default)" <<<"$out"
j=$("$TSOBS" simulate "$M" "$G" --t-end 5 --input u=0.5 --json)
check "json: input" [ "$(jq -r .input <<<"$j")" = "u = 0.5" ]
check "json: no noise" [ "$(jq .noise <<<"$j")" = null ]
# An expression that starts with '-' is attached to the flag.
expect_exit 0 "input: u = -sin(t)" -- "$TSOBS" simulate "$M" "$G" --t-end 1 --input=-sin\(t\)
# The plant file's own dynamics are named as what is integrated.
"$TSOBS" design "$EX/pendulum.json" -c dmvt --alpha 2 --output "$TMP/p.gains.json" --quiet >/dev/null
expect_exit 0 "plant: the plant file's own x' = A(x)x + B(x)u" -- "$TSOBS" simulate "$EX/pendulum.json" "$TMP/p.gains.json" --t-end 2

# A sampled simulation's CSV is an input profile: replayed with zero-order hold, the second run
# is the first bit for bit (the held u_k at t_k, read back at round-trip precision).
"$TSOBS" simulate "$M" "$G" --t-end 4 --sample-time 0.01 --input "0.3 + sin(3*t)" --csv "$TMP/a.csv" >/dev/null
"$TSOBS" simulate "$M" "$G" --t-end 4 --sample-time 0.01 --input-csv "$TMP/a.csv" --csv "$TMP/b.csv" >"$TMP/b.txt"
check "a sampled log replays as its own input, bit for bit" cmp -s "$TMP/a.csv" "$TMP/b.csv"
check "the text says zero-order hold" grep -q "u_u from $TMP/a.csv (zero-order hold between its 401 rows" "$TMP/b.txt"
# Linear interpolation of the same profile gives another (continuous) run; it is said so.
expect_exit 0 "linear interpolation" -- "$TSOBS" simulate "$M" "$G" --t-end 4 --input-csv "$TMP/a.csv" --input-interp linear
# An uneven profile (a step at t = 1.234) is fine.
printf 't,u_u\n0,0\n1.234,1\n4,1\n' >"$TMP/step.csv"
j=$("$TSOBS" simulate "$M" "$G" --t-end 4 --input-csv "$TMP/step.csv" --json --csv "$TMP/step-out.csv")
check "step profile: finite" [ "$(jq .finite <<<"$j")" = true ]
check "step profile: u is 0 before 1.234 and 1 from 1.24" \
  [ "$(awk -F, 'NR==1{for(i=1;i<=NF;i++) if($i=="u_u") c=i} $1=="1.23"{a=$c} $1=="1.24"{b=$c} END{print a "," b}' "$TMP/step-out.csv")" = "0,1" ]

# --- noise ----------------------------------------------------------------------------------
"$TSOBS" simulate "$M" "$G" --t-end 5 --csv "$TMP/clean.csv" >/dev/null
"$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0 --csv "$TMP/zero.csv" >/dev/null
check "--noise 0 is the noiseless run, bit for bit" cmp -s "$TMP/clean.csv" "$TMP/zero.csv"
"$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0.01 --seed 5 --csv "$TMP/n5a.csv" >/dev/null
"$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0.01 --seed 5 --csv "$TMP/n5b.csv" >/dev/null
"$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0.01 --seed 6 --csv "$TMP/n6.csv" >/dev/null
check "the same seed, the same noisy run" cmp -s "$TMP/n5a.csv" "$TMP/n5b.csv"
check "another seed, another run" not cmp -s "$TMP/n5a.csv" "$TMP/n6.csv"
# The y column holds the measured y = x1 + v: its difference to x1 has the std asked for (501
# samples: the sample std has a standard error of 0.01/sqrt(1000) = 3 %; 5 of them).
sd=$(awk -F, 'NR==1{for(i=1;i<=NF;i++){if($i=="y_y")cy=i; if($i=="x1")cx=i}; next} {d=$cy-$cx; s+=d; q+=d*d; n++} END{printf "%.6g", sqrt((q-s*s/n)/(n-1))}' "$TMP/n5a.csv")
check "y - x1 has std 0.01 within 15 % (got $sd)" awk -v s="$sd" 'BEGIN{exit !(s > 0.0085 && s < 0.0115)}'
out=$("$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0.01)
check "text: the noise line" grep -q "noise: Gaussian on the measured output, sigma = 0.01" <<<"$out"
check "text: e -> 0 only without noise" grep -q "the guarantee is e -> 0 without noise" <<<"$out"
j=$("$TSOBS" simulate "$M" "$G" --t-end 5 --noise 0.01 --json)
check "json: noise sigma and interval" [ "$(jq -c '[.noise.sigma, .noise.interval, .noise.seed]' <<<"$j")" = "[[0.01],0.01,1]" ]
# The pendulum's dmvt design has a decay rate and premises on the estimate: the noise ball applies.
j=$("$TSOBS" simulate "$EX/pendulum.json" "$TMP/p.gains.json" --t-end 10 --noise 0.01 --json)
check "pendulum: a finite noise ball, the run inside its envelope" \
  [ "$(jq '.noise.ball > 0 and .noise.envelope_ratio <= 1' <<<"$j")" = true ]
# Commas or spaces, one sigma for all or one per output; Monte Carlo draws its own noise per run.
expect_exit 0 "sigma = 0.02" -- "$TSOBS" simulate "$M" "$G" --t-end 2 --noise 0.02
expect_exit 0 "each run its own noise" -- "$TSOBS" simulate "$M" "$G" --t-end 2 --noise 0.02 --monte-carlo 3
# The discrete observer: the noise is held per period, and the noisy log replays in estimate to
# the same estimate, bit for bit.
"$TSOBS" simulate "$M" "$G" --t-end 4 --sample-time 0.01 --noise 0.05 --seed 2 --csv "$TMP/dn.csv" >"$TMP/dn.txt"
check "sampled noise: the report" grep -q "one draw per sample period" "$TMP/dn.txt"
"$TSOBS" estimate "$M" "$G" --data "$TMP/dn.csv" --xhat0 -0.1,-0.1 --csv "$TMP/dn-est.csv" >/dev/null
# simulate prints x^ with 10 significant digits, estimate with 17: compared at 10.
check "the noisy sampled log replays in estimate" \
  cmp -s <(cut -d, -f4,5 "$TMP/dn.csv" | tail -n +2) \
  <(awk -F, 'NR==1{for(i=1;i<=NF;i++){if($i=="x1_hat")a=i; if($i=="x2_hat")b=i}; next} {printf "%.10g,%.10g\n", $a, $b}' "$TMP/dn-est.csv")

# --- the estimate leaving the domain ----------------------------------------------------------
out=$("$TSOBS" simulate "$M" "$G" --t-end 5 --error0 0 4.5)
check "WARNING for the estimate" grep -q "WARNING: the estimate LEFT the design domain at t = 0 s" <<<"$out"
j=$("$TSOBS" simulate "$M" "$G" --t-end 5 --error0 0,4.5 --json)
check "json: estimate_first_exit_time 0, the plant never" [ "$(jq -c '[.estimate_first_exit_time, .first_exit_time]' <<<"$j")" = "[0,-1]" ]

# --- --x0 with commas, plain messages for numbers -----------------------------------------------
check "--x0 1,0 is --x0 1 0" \
  [ "$("$TSOBS" simulate "$M" "$G" --t-end 1 --x0 1,0 --json | jq .final_error)" = "$("$TSOBS" simulate "$M" "$G" --t-end 1 --x0 1 0 --json | jq .final_error)" ]
msg=$("$TSOBS" analyze "$M" --alpha -1 2>&1)
check "analyze --alpha -1: no 300-digit limit ($msg)" [ "$(wc -c <<<"$msg" | tr -d ' ')" -lt 200 ]

# --- --plot by extension ----------------------------------------------------------------------
"$TSOBS" simulate "$M" "$G" --t-end 2 --plot "$TMP/p.pdf" >/dev/null
check "PDF written as PDF" [ "$(head -c 4 "$TMP/p.pdf")" = "%PDF" ]
"$TSOBS" simulate "$M" "$G" --t-end 2 --plot "$TMP/p.svg" >/dev/null
check "SVG written as SVG" grep -q "<svg" "$TMP/p.svg"
"$TSOBS" simulate "$M" "$G" --t-end 2 --plot "$TMP/p.PNG" >/dev/null
check "PNG written as PNG" [ "$(head -c 4 "$TMP/p.PNG" | tail -c 3)" = "PNG" ]
mkdir "$TMP/refused"
expect_exit 2 "unknown extension '.jpg'" -- "$TSOBS" simulate "$M" "$G" --plot "$TMP/refused/p.jpg" --csv "$TMP/refused/s.csv"
check "a refused --plot writes nothing (not even the CSV)" [ -z "$(ls -A "$TMP/refused")" ]

# --- design's report: nominal's premises, the verdict first -----------------------------------
out=$("$TSOBS" design "$EX/fjrm-encoder.json" -c nominal --alpha 0.1 --quiet --no-robustness)
check "fjrm-encoder nominal: premises NOT measured in the header" grep -q "^Design: .*premises NOT measured" <<<"$out"
check "fjrm-encoder nominal: no '(measured premises)'" not grep -q "(measured premises)" <<<"$out"
out=$("$TSOBS" design "$EX/pendulum.json" -c nominal --alpha 1 --quiet --no-robustness)
check "pendulum nominal: premises measured" grep -q "^Design: .*; premises measured)" <<<"$out"
out=$("$TSOBS" design "$EX/fjrm-encoder.json" -c structured --quiet --no-robustness)
vline=$(grep -n "^Verdict: INFEASIBLE" <<<"$out" | cut -d: -f1)
sline=$(grep -n "Solver:" <<<"$out" | cut -d: -f1)
order=$([ -n "$vline" ] && [ -n "$sline" ] && [ "$vline" -lt "$sline" ] && echo verdict-first)
check "structured infeasible: the verdict (line $vline) before the solver's status (line $sline)" [ "$order" = verdict-first ]
check "structured infeasible: no 'Design:' result line" not grep -q "^Design: alpha" <<<"$out"
finish
