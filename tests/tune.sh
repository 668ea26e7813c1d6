#!/usr/bin/env bash
# tracetwin tune as a user runs it: an NLopt search over two parameters of the thesis's test
# path, every evaluation a row, the best set written as an overlay that `check` accepts with
# the printed values, checked on a seed it did not see; run again, it reuses every row and
# comes to the same best set.
# Usage: tune.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
scenario=$src/scenarios/two_segment_test_path.yaml
cat >"$tmp/tune.yaml" <<SPEC
name: tune_test
scenarios: [$scenario]
seeds: [1]
tune:
  parameters:
    calibration.correction_window_mm: [5, 100]
    pipeline.program.speed_mm_s: [20, 100]
  metric: executed_corrected_max_mm
  max_evaluations: 4
  check_seeds: [2]
SPEC
"$exe" tune "$tmp/tune.yaml" --db "$tmp/tune.sqlite" --out "$tmp/out" >"$tmp/log1" 2>&1 ||
  fail "tune: $(cat "$tmp/log1")"
cat "$tmp/log1"
grep -q "defaults: objective" "$tmp/log1" || fail "no defaults evaluation"
[ "$(grep -c "evaluation [0-9]*: objective" "$tmp/log1")" -eq 4 ] || fail "not 4 evaluations"
grep -q "on runs it did not see: objective" "$tmp/log1" || fail "no check on seed 2"
rows=$(sqlite3 "$tmp/tune.sqlite" "SELECT count(*) FROM runs")
keys=$(sqlite3 "$tmp/tune.sqlite" "SELECT count(DISTINCT key) FROM runs")
[ "$rows" -eq "$keys" ] && [ "$rows" -ge 3 ] && [ "$rows" -le 7 ] || fail "$rows rows, $keys runs"
[ "$(sqlite3 "$tmp/tune.sqlite" "SELECT count(*) FROM runs WHERE seed = 2")" -ge 1 ] ||
  fail "no run at seed 2"
# The overlay holds the printed best set, and a scenario takes it.
best=$(grep "best of 4 evaluations" "$tmp/log1")
if ! grep -q "with the defaults$" <<<"$best"; then
  for key in correction_window_mm speed_mm_s; do
    v=$(sed -n "s/^ *$key: \(.*\)/\1/p" "$tmp/out/best.yaml")
    grep -q "$key=$v" <<<"$best" || fail "best.yaml $key: '$v' is not the printed best: $best"
  done
fi
checked=$("$exe" check "$scenario" --overlay "$tmp/out/best.yaml")
grep -q "^ok" <<<"$checked" || fail "check --overlay best.yaml: $checked $(cat "$tmp/out/best.yaml")"
# Again: every evaluation found in the database, the same result.
"$exe" tune "$tmp/tune.yaml" --db "$tmp/tune.sqlite" --out "$tmp/out" >"$tmp/log2" 2>&1 ||
  fail "tune again: $(cat "$tmp/log2")"
[ "$(sqlite3 "$tmp/tune.sqlite" "SELECT count(*) FROM runs")" -eq "$rows" ] ||
  fail "a second tune ran again"
diff <(grep "best of" "$tmp/log1") <(grep "best of" "$tmp/log2") || fail "a second tune chose otherwise"
echo "tune: 4 evaluations, overlay, check seed, reuse: ok"
