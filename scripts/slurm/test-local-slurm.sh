#!/usr/bin/env bash
# A quick `tempo reproduce` through a real SLURM: starts a one-node cluster on this machine
# (munged, slurmctld and slurmd on localhost, a minimal slurm.conf written here), submits
# the quick reproduce as a job array of 3 shards and the merge as a job that depends on it,
# waits for both (bounded), and checks that the merged results equal a single-process quick
# run, column for column except timings and provenance.
#
#   scripts/slurm/test-local-slurm.sh [SINGLE]
#
# SINGLE: results of `tempo reproduce --quick` to compare with (run here when not given).
# With TEMPO_SLURM=local, or where SLURM is not installed, it says so loudly and runs the
# local equivalent instead: the 3 shards as processes on this machine, then the merge.
# Environment: TEMPO (the binary, default target/release/tempo), TIMEOUT (seconds, 900).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
tempo=$(realpath "${TEMPO:-target/release/tempo}")
timeout=${TIMEOUT:-900}
shards=3
work=$(mktemp -d /tmp/tempo-slurm.XXXXXX)
started=$(date +%s)
echo "work folder: $work"

single=${1:-}
if [ -z "$single" ]; then
  single=$work/single
  "$tempo" reproduce --quick --out "$single" > "$work/single.log"
fi
single=$(realpath "$single")
sharded=$work/sharded
export TEMPO=$tempo
export TEMPO_ARGS="--quick --experiments $root/experiments --out $sharded"

mode=${TEMPO_SLURM:-slurm}
if [ "$mode" != local ]; then
  for cmd in munged slurmctld slurmd sbatch squeue scontrol sinfo; do
    if ! command -v "$cmd" > /dev/null; then
      mode=local
      missing=$cmd
      break
    fi
  done
fi

cleanup() {
  if [ -f "$work/slurmd.pid" ]; then kill "$(cat "$work/slurmd.pid")" 2> /dev/null || true; fi
  if [ -f "$work/slurmctld.pid" ]; then kill "$(cat "$work/slurmctld.pid")" 2> /dev/null || true; fi
}
trap cleanup EXIT

if [ "$mode" = local ]; then
  echo "################################################################################"
  echo "# NO SLURM: ${missing:+$missing is not installed; }running the local equivalent"
  echo "# ($shards shard processes, then the merge), not a real SLURM."
  echo "################################################################################"
  for i in $(seq 1 $shards); do
    # shellcheck disable=SC2086
    "$tempo" reproduce --shard "$i/$shards" $TEMPO_ARGS > "$work/shard-$i.log"
  done
  # shellcheck disable=SC2086
  "$tempo" reproduce --merge $TEMPO_ARGS > "$work/merge.log"
else
  host=$(hostname -s)
  # munge: a key if there is none, the daemon if it is not running.
  if ! pgrep -x munged > /dev/null; then
    if [ ! -s /etc/munge/munge.key ]; then
      dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    runuser -u munge -- /usr/sbin/munged
  fi
  munge -n | unmunge > /dev/null
  cpus=$(nproc)
  memory=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024))
  mkdir -p "$work/state" "$work/spool"
  cat > "$work/slurm.conf" << CONF
ClusterName=tempo-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=3600
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$work/slurm.conf
  slurmctld -f "$SLURM_CONF"
  slurmd -f "$SLURM_CONF"
  for _ in $(seq 1 60); do
    state=$(sinfo -h -o %T 2> /dev/null || true)
    [ "$state" = idle ] && break
    sleep 1
  done
  sinfo
  [ "$state" = idle ] || { echo "the node did not come up: $state"; tail "$work"/*.log; exit 1; }

  cd "$work"
  # One CPU per task: two shards run at once on a two-core machine.
  array=$(sbatch --parsable --array=1-$shards --cpus-per-task=1 "$root/scripts/slurm/reproduce.sbatch")
  merge=$(sbatch --parsable --dependency=afterok:"$array" "$root/scripts/slurm/merge.sbatch")
  echo "submitted array $array (shards 1-$shards) and merge $merge"
  deadline=$(($(date +%s) + timeout))
  while [ -n "$(squeue -h -j "$array,$merge" 2> /dev/null)" ]; do
    if [ "$(date +%s)" -gt "$deadline" ]; then
      echo "timed out after $timeout s"
      squeue
      tail -n 20 "$work"/slurm-*.out
      exit 1
    fi
    sleep 2
  done
  cd "$root"
  job_state() {
    local line
    line=$(scontrol -o show job "$1" 2> /dev/null || true)
    echo "$(sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' <<< "$line")" \
      "exit code $(sed -n 's/.* ExitCode=\([0-9:]*\).*/\1/p' <<< "$line")"
  }
  failed=0
  for i in $(seq 1 $shards); do
    state=$(job_state "${array}_$i")
    echo "shard $i of $shards: job ${array}_$i $state"
    [[ $state == COMPLETED* ]] || failed=1
  done
  state=$(job_state "$merge")
  echo "merge: job $merge $state"
  [[ $state == COMPLETED* ]] || failed=1
  if [ "$failed" = 1 ]; then
    tail -n 20 "$work"/slurm-*.out
    exit 1
  fi
  # What each shard ran: rows and experiments (every shard records every experiment).
  grep -h "^shard" "$work"/slurm-tempo-shard-*.out \
    | awk '{ rows[$2] += $3; experiments[$2]++ }
           END { for (s in rows) print "shard " s " " rows[s] " rows of " experiments[s] " experiments" }' \
    | sort
fi

# The merged results against the single run: every experiment, every rows.csv column but
# the timings, the witnesses, and the report's figures.
python3 - "$single" "$sharded" << 'PY'
import csv, json, os, sys
single, merged = sys.argv[1], sys.argv[2]
timings = {"build_s", "synth_s", "gb_build_s", "audit_s", "sim_s", "check_s", "certificate_s"}
experiments = sorted(e for e in os.listdir(single) if os.path.isdir(os.path.join(single, e)))
assert experiments, "no experiment in " + single
rows = 0
for e in experiments:
    a = list(csv.DictReader(open(os.path.join(single, e, "rows.csv"))))
    b = list(csv.DictReader(open(os.path.join(merged, e, "rows.csv"))))
    assert len(a) == len(b), f"{e}: {len(a)} rows single, {len(b)} merged"
    for x, y in zip(a, b):
        for k in x:
            if k not in timings:
                assert x[k] == y[k], f"{e}, row {x['row']}, {k}: {x[k]!r} single, {y[k]!r} merged"
    rows += len(a)
    w = os.path.join(single, e, "witnesses.csv")
    if os.path.exists(w):
        assert open(w).read() == open(os.path.join(merged, e, "witnesses.csv")).read(), e
    figures = lambda d: sorted(f for f in os.listdir(os.path.join(d, e)) if f.endswith(".svg"))
    assert figures(single) == figures(merged), f"{e}: figures differ"
    shards = json.load(open(os.path.join(merged, e, "run.json")))["shards"]
    assert len(shards) == 3, f"{e}: {len(shards)} shard records"
assert os.path.getsize(os.path.join(merged, "REPORT.md")) > 0
print(f"merged shards equal the single run: {len(experiments)} experiments, {rows} rows")
PY
echo "sharded quick reproduce ($mode) passed in $(($(date +%s) - started)) s"
