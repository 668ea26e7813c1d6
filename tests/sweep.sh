#!/usr/bin/env bash
# tracetwin sweep as a user runs it: a run that crashes is a row with its error and the sweep
# goes on; a sweep killed part-way leaves whole rows, stops its runs and, run again, completes
# with one row per (scenario, seed, parameter set); --shard 1/2 and 2/2 merged give exactly
# the rows of the whole.
# Usage: sweep.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
spec=$src/tests/data/sweep_small.yaml
sweep_pid=
cleanup() {
  if [ -n "$sweep_pid" ]; then kill -9 "$sweep_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
rows() { sqlite3 "$1" "SELECT count(*) FROM runs" 2>/dev/null || echo 0; }
wait_rows() {  # DB N: until the database holds N rows (at most 120 s)
  for _ in $(seq 1200); do
    [ "$(rows "$1")" -ge "$2" ] && return 0
    kill -0 "$sweep_pid" 2>/dev/null || fail "the sweep ended before $2 rows: $(cat "$tmp/log1")"
    sleep 0.1
  done
  fail "no $2 rows in $1 after 120 s"
}
planned=8  # 2 scenarios x 2 seeds x 2 fusion weights

# 1. One worker; the second run is crashed from outside (SIGSEGV), the sweep killed (SIGKILL)
#    once it has stored that row.
"$exe" sweep "$spec" --jobs 1 --db "$tmp/whole.sqlite" --out "$tmp/runs" >"$tmp/log1" 2>&1 &
sweep_pid=$!
wait_rows "$tmp/whole.sqlite" 1
child=
for _ in $(seq 200); do
  child=$(pgrep -P "$sweep_pid" || true)
  [ -n "$child" ] && break
  sleep 0.05
done
[ -n "$child" ] || fail "no run in flight after the first row"
kill -SEGV "$child"
wait_rows "$tmp/whole.sqlite" 2
kill -9 "$sweep_pid"
wait "$sweep_pid" 2>/dev/null || true
sweep_pid=
sleep 0.5
if pgrep -f -- "--out $tmp/runs" >/dev/null; then fail "a run outlived its killed sweep"; fi
crash=$(sqlite3 "$tmp/whole.sqlite" "SELECT status || ' ' || exit_code || ' ' || error FROM runs WHERE id = 2")
[[ $crash == "crash 139 killed by signal 11"* ]] || fail "the crashed run's row: '$crash'"
stored=$(rows "$tmp/whole.sqlite")
[ "$stored" -ge 2 ] && [ "$stored" -lt "$planned" ] || fail "$stored rows after the kill"

# 2. The same command goes on: only the runs without a row, each stored once.
"$exe" sweep "$spec" --jobs 2 --db "$tmp/whole.sqlite" --out "$tmp/runs" >"$tmp/log2" 2>&1 ||
  fail "the resumed sweep: $(cat "$tmp/log2")"
grep -q "$planned runs, $stored already in" "$tmp/log2" || fail "resume: $(head -1 "$tmp/log2")"
[ "$(rows "$tmp/whole.sqlite")" -eq "$planned" ] || fail "$(rows "$tmp/whole.sqlite") rows, expected $planned"
[ "$(sqlite3 "$tmp/whole.sqlite" "SELECT count(DISTINCT scenario || seed || parameters) FROM runs")" -eq "$planned" ] ||
  fail "a (scenario, seed, parameters) stored twice"
# Every run but the crashed one: the twin passes within its bounds (its report beside the row),
# the unreachable cell is an error naming the tracker's server.
[ "$(sqlite3 "$tmp/whole.sqlite" "SELECT count(*) FROM runs WHERE scenario LIKE '%two_segment%' AND status = 'pass' AND executed_corrected_max_mm < 1.0")" -eq 3 ] ||
  fail "twin rows: $(sqlite3 "$tmp/whole.sqlite" "SELECT status, executed_corrected_max_mm FROM runs")"
[ "$(sqlite3 "$tmp/whole.sqlite" "SELECT count(*) FROM runs WHERE scenario = 'unreachable_cell.yaml' AND status = 'error' AND exit_code = 2 AND error LIKE 'natnet: server 127.0.0.1:9%'")" -eq 4 ] ||
  fail "unreachable rows: $(sqlite3 "$tmp/whole.sqlite" "SELECT status, exit_code, error FROM runs")"
for d in $(sqlite3 "$tmp/whole.sqlite" "SELECT report_dir FROM runs WHERE status = 'pass'"); do
  [ -f "$d/report.json" ] || fail "no report in $d"
done
rerun=$("$exe" sweep "$spec" --jobs 2 --db "$tmp/whole.sqlite" --out "$tmp/runs" 2>&1)
grep -q "$planned runs, $planned already in" <<<"$rerun" || fail "a complete sweep ran again: $rerun"

# The sweep's page links every run's report; compare names what two runs differ in.
"$exe" sweep report "$tmp/whole.sqlite" --out "$tmp/page/sweep.html" >/dev/null || fail "sweep report"
python3 - "$tmp/page/sweep.html" <<'EOF' || fail "the sweep page"
import json, os, sys
page = open(sys.argv[1]).read()
data = json.loads(page.split("const DATA = ", 1)[1].split(";\nconst METRICS", 1)[0])
assert len(data) == 8, len(data)
linked = [r for r in data if r["status"] == "pass"]
assert len(linked) == 3 and all(os.path.isfile(os.path.join(os.path.dirname(sys.argv[1]), r["report"])) for r in linked), linked
assert "Plotly.newPlot" in page and "Pareto front" in page
EOF
a_dir=$(sqlite3 "$tmp/whole.sqlite" "SELECT report_dir FROM runs WHERE status = 'pass' AND parameters LIKE '%0.3%' ORDER BY seed LIMIT 1")
b_dir=$(sqlite3 "$tmp/whole.sqlite" "SELECT report_dir FROM runs WHERE status = 'pass' AND parameters LIKE '%0.7%' ORDER BY seed LIMIT 1")
grep -q "<summary>parameters (with --set)</summary><p>overrides:.*<code>pipeline.fusion.alpha=0.3</code>" \
  "$a_dir/report.html" || fail "report.html does not show the run's parameters"
# (outputs are read whole before grep: grep -q leaving early would fail the writer, pipefail)
compared=$("$exe" compare "$a_dir" "$b_dir")
grep -Eq "^parameters/pipeline/fusion/alpha +0.3 +0.7 +\+0.4" <<<"$compared" || fail "compare: $compared"

# 3. Two shards, merged: exactly the whole sweep's runs.
for k in 1 2; do
  "$exe" sweep "$spec" --jobs 2 --shard "$k/2" --db "$tmp/shard_$k.sqlite" --out "$tmp/shard_runs" \
    >"$tmp/log_shard_$k" 2>&1 || fail "shard $k/2: $(cat "$tmp/log_shard_$k")"
done
[ "$(rows "$tmp/shard_1.sqlite")" -eq 4 ] && [ "$(rows "$tmp/shard_2.sqlite")" -eq 4 ] ||
  fail "shards of $(rows "$tmp/shard_1.sqlite") and $(rows "$tmp/shard_2.sqlite") rows"
"$exe" sweep merge --db "$tmp/merged.sqlite" "$tmp/shard_1.sqlite" "$tmp/shard_2.sqlite"
again=$("$exe" sweep merge --db "$tmp/merged.sqlite" "$tmp/shard_1.sqlite")
grep -q "0 row(s) from" <<<"$again" || fail "merging a shard twice copied rows again: $again"
diff <(sqlite3 "$tmp/whole.sqlite" "SELECT key FROM runs ORDER BY key") \
  <(sqlite3 "$tmp/merged.sqlite" "SELECT key FROM runs ORDER BY key") ||
  fail "the merged shards differ from the whole sweep"
# Same run, same figures: the twin's rows agree number for number between the two sweeps.
same=$(sqlite3 "$tmp/whole.sqlite" "ATTACH '$tmp/merged.sqlite' AS m; SELECT count(*) FROM runs w JOIN m.runs r USING (key) WHERE w.status = 'pass' AND r.metrics = w.metrics")
[ "$same" -eq 3 ] || fail "$same of 3 twin runs have the same metrics in the whole sweep and its shards"

# 4. Replays in a sweep: a recording rerun with each parameter set, at its recorded seed. A new
#    bound changes no device call: the whole run replays, with the recorded run's figures; a
#    new program speed moves the robot otherwise: partial, no executed figure.
"$exe" run "$src/scenarios/two_segment_test_path.yaml" --seed 5 --record "$tmp/rec" \
  --out "$tmp/rec_run" >"$tmp/log_rec" 2>&1 || fail "recording: $(tail -3 "$tmp/log_rec")"
cat >"$tmp/replays.yaml" <<EOF
replays: [rec]
sets:
  - {expect.executed_corrected_max_mm: 5}
  - {pipeline.program.speed_mm_s: 40}
EOF
"$exe" sweep "$tmp/replays.yaml" --jobs 2 --db "$tmp/replays.sqlite" --out "$tmp/replay_runs" \
  >"$tmp/log_replays" 2>&1 || fail "replay sweep: $(cat "$tmp/log_replays")"
recorded=$(sqlite3 "$tmp/replays.sqlite" "SELECT json_extract(readfile('$tmp/rec_run/report.json'), '$.metrics.executed_corrected.max_mm')")
got=$(sqlite3 "$tmp/replays.sqlite" "SELECT seed, status, executed_corrected_max_mm FROM runs ORDER BY parameters" | tr '\n' ' ')
[ "$got" = "5|pass|$recorded 5|partial| " ] || fail "replay rows '$got' (the recorded run: $recorded mm)"
echo "sweep: crash row, kill and resume, shards and merge, replays: ok"
