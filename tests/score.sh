#!/usr/bin/env bash
# tracetwin score: a simulated operator's demonstration scored against the task's truth. A
# noisier hand (operator.lateral_rms_mm 0.3, 0.8, 1.5, 3.0: a careful hand to a careless one,
# REFERENCE.md §4's 0.5-1.5 mm RMS inside) scores strictly worse, its deviation grows, and the
# same seed gives the same score, number for number; report.json carries the same object.
# Usage: score.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
scenario=$src/scenarios/default.yaml
field() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(d$2)" "$1"; }
levels=(0.3 0.8 1.5 3.0)
for l in "${levels[@]}"; do
  "$exe" score "$scenario" --seed 3 --set operator.lateral_rms_mm=$l --json --out "$tmp/run_$l" \
    >"$tmp/score_$l.json" 2>"$tmp/log_$l" || fail "score at $l: $(cat "$tmp/log_$l")"
done
prev=101
prev_dev=-1
for l in "${levels[@]}"; do
  s=$(field "$tmp/score_$l.json" "['score']")
  dev=$(field "$tmp/score_$l.json" "['deviation_mean_mm']")
  echo "lateral_rms_mm $l: score $s, deviation mean $dev mm, hints: $(field "$tmp/score_$l.json" "['hints']")"
  python3 -c "import sys; sys.exit(0 if float('$s') < float('$prev') else 1)" ||
    fail "score $s at $l is not below $prev"
  python3 -c "import sys; sys.exit(0 if float('$dev') > float('$prev_dev') else 1)" ||
    fail "deviation $dev at $l is not above $prev_dev"
  prev=$s
  prev_dev=$dev
done
# The outcome is the run's own figures (report.json's metrics carry 6 significant digits).
python3 - "$tmp/score_0.3.json" "$tmp/run_0.3/report.json" <<'PY' || fail "the outcome is not the report's"
import json, sys
a = json.load(open(sys.argv[1]))["outcome"]; m = json.load(open(sys.argv[2]))["metrics"]
ok = abs(a["reconstructed_max_mm"] - m["reconstructed"]["max_mm"]) < 1e-5 and \
     abs(a["executed_corrected_max_mm"] - m["executed_corrected"]["max_mm"]) < 1e-5
sys.exit(0 if ok else 1)
PY
# report.json's training object is the printed one.
python3 - "$tmp/score_0.8.json" "$tmp/run_0.8/report.json" <<'PY' || fail "report.json training differs"
import json, sys
a = json.load(open(sys.argv[1])); b = json.load(open(sys.argv[2]))["training"]
sys.exit(0 if a == b else 1)
PY
# The careless hand's hint names a stretch off the task.
grep -q "you left the task by" "$tmp/score_3.0.json" || fail "no stretch named at 3.0 mm"
# A recorded take scores as it did when it was taken (score --replay of run --record).
"$exe" run "$scenario" --seed 3 --set operator.lateral_rms_mm=0.8 --record "$tmp/rec" \
  --out "$tmp/recorded" >"$tmp/rec.log" 2>&1 || fail "record: $(tail -3 "$tmp/rec.log")"
"$exe" score --replay "$tmp/rec" --json --out "$tmp/replayed" >"$tmp/replayed.json" \
  2>"$tmp/replayed.log" || fail "score --replay: $(cat "$tmp/replayed.log")"
cmp -s "$tmp/replayed.json" "$tmp/score_0.8.json" || fail "the recorded take scored differently"
rc=0
out=$("$exe" score --replay "$tmp/rec" "$scenario" 2>&1) || rc=$?
[ "$rc" -eq 2 ] && grep -q "takes the recording's scenario" <<<"$out" ||
  fail "score --replay with a scenario: exit $rc: $out"
# Same seed, same score.
"$exe" score "$scenario" --seed 3 --set operator.lateral_rms_mm=0.8 --json --out "$tmp/again" \
  >"$tmp/again.json" 2>"$tmp/again.log" || fail "second score: $(cat "$tmp/again.log")"
cmp -s "$tmp/again.json" "$tmp/score_0.8.json" || fail "the same seed scored differently"
# A given path has no demonstration: a clear error, exit 2.
rc=0
out=$("$exe" score "$src/scenarios/two_segment_test_path.yaml" 2>&1) || rc=$?
[ "$rc" -eq 2 ] || fail "a given path scored (exit $rc)"
grep -q "no demonstration to score" <<<"$out" || fail "unclear error: $out"
echo "ok"
