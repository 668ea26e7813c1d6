#!/usr/bin/env bash
# Operator training with the real pen (scenarios/hardware/real_pen.yaml: the pen and the work
# from NatNet, the robot, scanner and Kinect the twin's), against the NatNet emulator standing in
# for Motive and a person. The emulator's work lies 30 mm and 30 mm off the cell's and turned 8°:
# the twin's must be placed where the tracker sees it, or the task is not where the pen traced
# (a score needs the tip within 10 mm of the task). A recorded attempt scores the same replayed;
# a tracker that stops streaming stops the attempt (exit 2), never a score of what was not seen.
# Usage: real_pen.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
port=42610
scenario=$src/scenarios/hardware/real_pen.yaml
field() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(d$2)" "$1"; }
serve() {
  rm -f "$tmp/ready"
  "$exe" serve natnet "$src/scenarios/default.yaml" --speed 4 --port $port \
    --ready-file "$tmp/ready" --set 'cell.work_pose.xyz_mm=[680,30,300]' \
    --set 'cell.work_pose.rpy_deg=[0,0,8]' >"$tmp/serve.log" 2>&1 &
  server=$!
  for _ in $(seq 100); do [ -f "$tmp/ready" ] && return; sleep 0.1; done
  fail "the NatNet emulator did not start: $(cat "$tmp/serve.log")"
}
trap 'kill ${server:-} 2>/dev/null || true; rm -rf "$tmp"' EXIT
at_port=(--set devices.tracker.real.command_port=$port)

# 1. An attempt, recorded: it completes, and the score is of the tip on the moved work's task.
serve
"$exe" run "$scenario" "${at_port[@]}" --record "$tmp/rec" --out "$tmp/run" >"$tmp/run.log" 2>&1 ||
  [ $? -eq 1 ] || fail "the attempt: $(tail -3 "$tmp/run.log")"
kill $server
python3 - "$tmp/run/report.json" <<'PY' || fail "the attempt's report"
import json, sys
r = json.load(open(sys.argv[1]))
t = r["training"]
print(f"real pen: score {t['score']}, deviation mean {t['deviation_mean_mm']} max "
      f"{t['deviation_max_mm']} mm, coverage {t['coverage']}, reconstructed max "
      f"{r['metrics']['reconstructed']['max_mm']} mm")
ok = r["failed_stage"] is None and t["coverage"] > 0.9
# The emulator's hand: lateral RMS 0.8 mm (REFERENCE.md §4); its mean deviation is below 2x that.
ok &= 0.0 < t["deviation_mean_mm"] < 1.6
# The pen's tip comes from the person's pivot, and the twin does not know the real pen's truth.
ok &= r["metrics"]["calibration"]["pen_tip_error_mm"] is None
ok &= len(r["metrics"]["calibration"]["pen_tip_mm"]) == 3
sys.exit(0 if ok else 1)
PY
# 2. Replayed offline (no tracker), the attempt scores number for number as it did.
"$exe" score --replay "$tmp/rec" --json --out "$tmp/replayed" >"$tmp/replayed.json" \
  2>"$tmp/replayed.log" || fail "score --replay: $(cat "$tmp/replayed.log")"
python3 - "$tmp/replayed.json" "$tmp/run/report.json" <<'PY' || fail "the replay scored otherwise"
import json, sys
sys.exit(0 if json.load(open(sys.argv[1])) == json.load(open(sys.argv[2]))["training"] else 1)
PY
# 3. The tracker stops streaming during the attempt: exit 2, the report names the real tracker.
serve
(sleep 3 && kill $server) &
rc=0
"$exe" score "$scenario" "${at_port[@]}" --json --out "$tmp/stopped" >"$tmp/stopped.json" \
  2>"$tmp/stopped.log" || rc=$?
[ "$rc" -eq 2 ] || fail "a tracker that stopped: exit $rc: $(cat "$tmp/stopped.log")"
[ "$(field "$tmp/stopped/report.json" "['pass']")" = False ] || fail "a stopped tracker passed"
grep -q "natnet" "$tmp/stopped/report.json" || fail "the error does not name the tracker"
# 4. What cannot be mixed is refused before anything runs, naming the key.
rc=0
out=$("$exe" check "$scenario" --set devices.tracker.real.driver=sim 2>&1) || rc=$?
[ "$rc" -eq 2 ] && grep -q "devices.tracker.real.driver" <<<"$out" ||
  fail "a twin tracker as the real one: exit $rc: $out"
echo "real pen training: ok"
