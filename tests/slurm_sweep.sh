#!/usr/bin/env bash
# tracetwin sweep --slurm on a real, private, single-node Slurm (Debian's slurm-wlm and munge,
# tools/bootstrap): munged with its own key and socket, slurmctld and slurmd as root on
# loopback with private ports and every file in a temporary folder. The sweep's 4-task array
# job and its dependent merge job run; every (scenario, seed, parameter set) is one row.
# Usage: slurm_sweep.sh TRACETWIN SOURCE_DIR
set -euo pipefail
exe=$1
src=$2
spec=$src/tests/data/sweep_small.yaml
fail() { echo "FAIL: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || fail "this test starts slurmctld and slurmd, which needs root"
for b in munged slurmctld slurmd sbatch sinfo sqlite3; do
  command -v "$b" >/dev/null || fail "$b is missing: run tools/bootstrap"
done

tmp=$(mktemp -d /tmp/tracetwin-slurm.XXXXXX)
cleanup() {
  for p in slurmd slurmctld; do
    [ -f "$tmp/$p.pid" ] && kill "$(cat "$tmp/$p.pid")" 2>/dev/null || true
  done
  [ -f "$tmp/munge/munged.pid" ] && kill "$(cat "$tmp/munge/munged.pid")" 2>/dev/null || true
  sleep 1
  if [ "${KEEP_SLURM_TMP:-0}" != 1 ]; then rm -rf "$tmp"; fi
}
trap cleanup EXIT
show_logs() {
  for f in "$tmp"/munge/munged.log "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/out/slurm/*.log; do
    [ -f "$f" ] && { echo "--- $f"; tail -20 "$f"; }
  done
  return 0
}

mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool"
chmod 700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 600 "$tmp/munge/munge.key"
munged --force --origin=127.0.0.1 --key-file="$tmp/munge/munge.key" \
  --socket="$tmp/munge/munge.sock" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed" ||
  { show_logs; fail "munged did not start"; }

host=$(hostname -s)
port=$((20000 + RANDOM % 20000))
cpus=$(nproc)
cat >"$tmp/slurm.conf" <<EOF
ClusterName=tracetwin-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdParameters=config_overrides
NodeName=tt-node NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=tt Nodes=tt-node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -c -f "$SLURM_CONF" || { show_logs; fail "slurmctld did not start"; }
slurmd -N tt-node -f "$SLURM_CONF" || { show_logs; fail "slurmd did not start"; }
state=
for _ in $(seq 300); do
  state=$(sinfo -h -n tt-node -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { show_logs; fail "the node is '$state', not idle, after 60 s"; }

cd "$tmp"
timeout 500 "$exe" sweep "$spec" --slurm --array-size 4 --jobs 1 --wait \
  --db "$tmp/all.sqlite" --out "$tmp/out" >"$tmp/submit.log" 2>&1 ||
  { cat "$tmp/submit.log"; show_logs; fail "the Slurm sweep did not end well"; }
cat "$tmp/submit.log"
grep -q "submitted array job [0-9]* (4 tasks" "$tmp/submit.log" || fail "no array job"
grep -q "merge job [0-9]* ended with exit 0" "$tmp/submit.log" || fail "the merge job failed"
for k in 1 2 3 4; do
  n=$(sqlite3 "$tmp/out/slurm/shard_$k.sqlite" "SELECT count(*) FROM runs")
  [ "$n" -eq 2 ] || { show_logs; fail "shard $k holds $n rows, expected 2"; }
done
rows=$(sqlite3 "$tmp/all.sqlite" "SELECT count(*) FROM runs")
keys=$(sqlite3 "$tmp/all.sqlite" "SELECT count(DISTINCT key) FROM runs")
[ "$rows" -eq 8 ] && [ "$keys" -eq 8 ] || fail "$rows rows, $keys distinct runs; expected 8"
pass=$(sqlite3 "$tmp/all.sqlite" "SELECT count(*) FROM runs WHERE scenario LIKE '%two_segment%' AND status = 'pass'")
err=$(sqlite3 "$tmp/all.sqlite" "SELECT count(*) FROM runs WHERE scenario = 'unreachable_cell.yaml' AND status = 'error'")
[ "$pass" -eq 4 ] && [ "$err" -eq 4 ] ||
  fail "rows: $(sqlite3 "$tmp/all.sqlite" "SELECT scenario, seed, status, error FROM runs")"
echo "slurm sweep: 4-task array and its merge job, 8 rows: ok"
