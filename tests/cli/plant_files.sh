#!/usr/bin/env bash
# Plant files through the real binary (docs/design.md §11): analyze prints the certified
# premises, designs of the pendulum and Van der Pol and the wording of their guarantees, a given
# beta_required as an assumption, verify --against another model, the robustness report.
source "$(dirname "$0")/lib.bash" "$@"
EX=$SRC/examples

json=$("$TSOBS" analyze "$EX/pendulum.json" --json)
check "pendulum: 2 rules" [ "$(jq .rules <<<"$json")" = 2 ]
check "pendulum: premise -9.81*sin(x1)/x1" [ "$(jq -r '.premises[0].expression' <<<"$json")" = "-9.81*sin(x1)/x1" ]
check "pendulum: sampled range inside the certified one" \
  [ "$(jq '.premises[0] | .certified[0] <= .sampled[0] and .sampled[1] <= .certified[1]' <<<"$json")" = true ]
check "pendulum: the premise depends on the measured x1" \
  [ "$(jq '.premises[0].depends_on == [{"state": "x1", "measured": true}]' <<<"$json")" = true ]
txt=$("$TSOBS" analyze "$EX/vanderpol.json")
check "vanderpol text: x2 not measured" grep -q "x2 (not measured)" <<<"$txt"
check "vanderpol text: 4 rules" grep -q "4 rules = 2^2" <<<"$txt"
check "fjrm-plant: 16 rules" [ "$("$TSOBS" analyze "$EX/fjrm-plant.json" --json | jq .rules)" = 16 ]
# The FJRM plant file with the paper's sensor y = x4: the common angle offset is certified
# unobservable, as for the built-in model.
expect_exit 1 "Verdict: INFEASIBLE" -- "$TSOBS" design "$EX/fjrm-plant.json" -c dmvt

# dmvt on the certified Jacobian box proves the pendulum's observer; the gains verify alone.
expect_exit 0 "Observer guarantee: PROVED" -- "$TSOBS" design "$EX/pendulum.json" -c dmvt --alpha 2 --output "$TMP/p.gains.json"
expect_exit 0 "Observer guarantee: PROVED" -- "$TSOBS" verify "$EX/pendulum.json" "$TMP/p.gains.json"
# nominal proves the pendulum's observer (measured premise), not Van der Pol's (z1 uses x2).
expect_exit 0 "Observer guarantee: PROVED" -- "$TSOBS" design "$EX/pendulum.json" -c nominal --alpha 1
expect_exit 0 "Observer guarantee: NOT proved" -- "$TSOBS" design "$EX/vanderpol.json" -c nominal --alpha 1
# lipschitz: the sector bound is the certified beta_req, and beta* ~ 1 does not cover it.
out=$("$TSOBS" design "$EX/pendulum.json" -c lipschitz --json --no-robustness)
check "pendulum lipschitz: certified beta_req above the attained one" \
  [ "$(jq '.beta_required >= .beta_required_lower and .beta_required_lower > 6' <<<"$out")" = true ]
check "pendulum lipschitz: not proved" [ "$(jq .observer_proved <<<"$out")" = false ]

# A beta_required the search cannot check (no domain) is an assumption, never a plain PROVED.
cat > "$TMP/nodomain.json" <<'JSON'
{ "name": "nodomain", "states": ["x1", "x2"], "inputs": ["u"], "C": [[1, 0]],
  "rules": [ { "A": [[0, 1], [-9.81, -0.5]], "B": [[0], [1]] }, { "A": [[0, 1], [-6.2452, -0.5]], "B": [[0], [1]] } ],
  "beta_required": 0.5 }
JSON
expect_exit 0 "proved, assuming beta_req <= 0.5 as given" -- "$TSOBS" design "$TMP/nodomain.json" -c lipschitz --output "$TMP/nd.gains.json"
out=$("$TSOBS" verify "$TMP/nodomain.json" "$TMP/nd.gains.json" --json)
check "no domain: observer_proved false, one assumption" [ "$(jq '.observer_proved == false and (.assumptions | length) == 1' <<<"$out")" = true ]
# The sampled guarantee rests on the same given number (docs/design.md §12.5).
out=$("$TSOBS" verify "$TMP/nodomain.json" "$TMP/nd.gains.json" --sample-time 0.001 --json)
check "no domain, sampled: verified, observer_proved false, the same assumption" \
  [ "$(jq '.sample_time_verdict == "verified" and .sample_period.observer_proved == false and .sample_period.assumptions == .assumptions' <<<"$out")" = true ]

# verify --against: the same gains on Van der Pol with mu = 1.2 (another fingerprint).
expect_exit 0 "" -- "$TSOBS" design "$EX/vanderpol.json" -c dmvt --alpha 5 --output "$TMP/v.gains.json"
sed 's/"mu": 1.0/"mu": 1.2/' "$EX/vanderpol.json" > "$TMP/v12.json"
expect_exit 0 "differs from the gains file's" -- "$TSOBS" verify "$EX/vanderpol.json" "$TMP/v.gains.json" --against "$TMP/v12.json"
expect_exit 2 "model_fingerprint" -- "$TSOBS" verify "$TMP/v12.json" "$TMP/v.gains.json"
# --against with --sample-time: the period is certified on the other model's rules too.
out=$("$TSOBS" verify "$EX/vanderpol.json" "$TMP/v.gains.json" --against "$TMP/v12.json" --sample-time 0.001 --json)
check "--against --sample-time: the period certified on mu = 1.2" [ "$(jq -r .sample_time_verdict <<<"$out")" = verified ]
sed 's/"mu": 1.0/"mu": 3.0/' "$EX/vanderpol.json" > "$TMP/v3.json"
expect_exit 1 "" -- "$TSOBS" verify "$EX/vanderpol.json" "$TMP/v.gains.json" --against "$TMP/v3.json"
# The robustness report names the parameter.
expect_exit 0 "mu = 1: proved from" -- "$TSOBS" design "$EX/vanderpol.json" -c dmvt --alpha 5
finish
