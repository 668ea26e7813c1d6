#!/usr/bin/env bash
# End to end over loopback: the pipeline on the three real drivers (natnet, freenect through
# fakenect, motoros) against the twin's emulators, compared with the pure simulation run of
# the same scenario. Usage: e2e_loopback.sh TRACETWIN SOURCE_DIR WORK_DIR FAKENECT_LIB_DIR
set -euo pipefail
exe=$1 src=$2 work=$3 fakenect=$4
rm -rf "$work" && mkdir -p "$work"
cd "$src"
# 1. The twin alone: its report, and every depth frame it captured as a fakenect recording.
# The twin's reference run uses the drawing's TCP as loopback.yaml must (no one jogs the
# emulated cell's tool into the cone), so that their initial executions compare.
"$exe" dump fakenect scenarios/default.yaml "$work/kinect" \
  --set 'calibration.tool.body_tcp_xyz_mm=[0,0,200]' > "$work/dump.log" 2>&1 ||
  { cat "$work/dump.log"; exit 1; }
# 2. The emulators on the same scenario (same seed: the same robot errors, the same operator),
#    on ports of their own, eight times faster than real time.
"$exe" serve cell scenarios/default.yaml --speed 8 --port 41510 --motion-port 40240 \
  --state-port 40241 --ready-file "$work/ready" > "$work/serve.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 100); do [ -f "$work/ready" ] && break; sleep 0.1; done
[ -f "$work/ready" ] || { echo "the emulators did not start"; cat "$work/serve.log"; exit 1; }
# 3. The probes a cell's bring-up starts with, on the real drivers.
for device in tracker robot; do
  seconds=(); [ "$device" = tracker ] && seconds=(--seconds 0.5)
  "$exe" probe $device scenarios/hardware/loopback.yaml --json "${seconds[@]}" \
    --set devices.tracker.command_port=41510 --set devices.robot.motion_port=40240 \
    --set devices.robot.state_port=40241 > "$work/probe_$device.json" ||
    { echo "probe $device failed"; cat "$work/serve.log"; exit 1; }
  cat "$work/probe_$device.json"
done
grep -q '"tool": {"valid_fraction": 1' "$work/probe_tracker.json" ||
  { echo "probe tracker: the tool is not tracked"; exit 1; }
grep -q '"servo_on": true' "$work/probe_robot.json" || { echo "probe robot: servos off"; exit 1; }
# 4. The pipeline on the real drivers.
rc=0
LD_LIBRARY_PATH="$fakenect" FAKENECT_PATH="$work/kinect" "$exe" run scenarios/hardware/loopback.yaml \
  --out "$work/real" --record "$work/recording" --set devices.tracker.command_port=41510 \
  --set devices.robot.motion_port=40240 --set devices.robot.state_port=40241 \
  > "$work/real.log" 2>&1 || rc=$?
cat "$work/real.log"
[ "$rc" -eq 0 ] || { echo "the run on the real drivers exited $rc"; cat "$work/serve.log"; exit 1; }
# 5. Its self-consistency figures match the twin's within the run-to-run noise.
python3 - "$work/kinect/twin/report.json" "$work/real/report.json" <<'PY'
import json, sys
twin, real = (json.load(open(f))["metrics"]["self_consistency"] for f in sys.argv[1:3])
ok = True
for run in ("initial", "corrected"):
    t, r = twin[run], real[run]
    print(f"{run}: twin max {t['max_mm']:.3f} mean {t['mean_mm']:.3f} mm ({t['points']} points); "
          f"real drivers max {r['max_mm']:.3f} mean {r['mean_mm']:.3f} mm ({r['points']} points)")
    # Different noise draws (the stream's timing differs): means within 0.15 mm, maxima
    # within 0.6 mm, and about as many tracker samples on the path.
    ok &= abs(t["mean_mm"] - r["mean_mm"]) < 0.15
    ok &= abs(t["max_mm"] - r["max_mm"]) < 0.6
    ok &= abs(t["points"] - r["points"]) < 0.2 * t["points"]
print("e2e loopback:", "match" if ok else "MISMATCH")
sys.exit(0 if ok else 1)
PY
# 6. The real drivers' streams were recorded: replayed offline (no emulator, no fakenect), the
#    pipeline gives the same figures, number for number.
kill $server 2>/dev/null || true
"$exe" run --replay "$work/recording" --out "$work/replayed" > "$work/replay.log" 2>&1 ||
  { cat "$work/replay.log"; exit 1; }
python3 - "$work/real/report.json" "$work/replayed/report.json" <<'PY'
import json, sys
a, b = (json.load(open(f))["metrics"] for f in sys.argv[1:3])
print("replay of the real drivers' recording:", "identical" if a == b else "DIFFERENT")
sys.exit(0 if a == b else 1)
PY
# The depth frames (the fakenect dump and the recording, some 500 MB) go once checked: CI's disk
# is shared by the whole suite.
rm -rf "$work/kinect" "$work/recording"
