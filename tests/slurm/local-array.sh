#!/usr/bin/env bash
# Runs a small plan as a 4-task Slurm job array on a real single-node Slurm
# started here (Debian's slurm-wlm and munge, as root), merges the shards, and
# checks that the merged summary equals that of a local run of the same plan.
# Everything lives in a scratch folder; the daemons are stopped by their pid
# files on exit. Usage: tests/slurm/local-array.sh [path/to/sweep]
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
sweep=${1:-$root/target/release/sweep}
[ -x "$sweep" ] || { echo "no sweep binary at $sweep (cargo build --release)"; exit 2; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge slurm-client >/dev/null
fi

work=$(mktemp -d /tmp/epimorph-slurm.XXXXXX)
chmod 755 "$work"
stop() {
  for f in "$work"/slurmd.pid "$work"/slurmctld.pid "$work"/munged.pid; do
    if [ -s "$f" ]; then
      pid=$(cat "$f")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    fi
  done
  rm -rf "$work"
}
trap stop EXIT

# munge, with its own key, socket and pid file in the scratch folder.
mkdir -p "$work/munge"
chown munge:munge "$work/munge"
chmod 755 "$work/munge"
/usr/sbin/mungekey --create --force --keyfile="$work/munge/munge.key" >/dev/null 2>&1 \
  || dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 2>/dev/null
chown munge:munge "$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
runuser -u munge -- /usr/sbin/munged --key-file="$work/munge/munge.key" \
  --socket="$work/munge/munge.socket" --pid-file="$work/munge/munged.pid" \
  --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed"
for _ in $(seq 50); do [ -s "$work/munge/munged.pid" ] && break; sleep 0.1; done
cp "$work/munge/munged.pid" "$work/munged.pid"
export MUNGE_SOCKET="$work/munge/munge.socket"

host=$(hostname -s)
node=$(slurmd -C | head -n 1)   # NodeName=… CPUs=… Boards=… …
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<CONF
ClusterName=epimorph
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=3600
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
$(echo "$node" | sed "s/RealMemory=[0-9]*//") NodeAddr=127.0.0.1 RealMemory=$mem
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
/usr/sbin/slurmctld
/usr/sbin/slurmd
for _ in $(seq 100); do
  state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1 || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { echo "slurm did not come up (node state: ${state:-none})"; tail -n 20 "$work"/slurm*.log; exit 1; }

plan="$root/tests/slurm/array-plan.toml"
local_out="$work/local"
# The array's folder under a path with a space, a `#` and a `%`: the
# scripts quote every path, logs included, and Slurm writes the `%` as it is.
array_out="$work/with space #1 100%/array"
"$sweep" "$plan" --out "$local_out" --threads 2 >/dev/null 2>&1

# Waits for the given jobs to leave the queue; fails if they do not.
wait_jobs() {
  for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
    sleep 0.5
  done
  echo "jobs $1 did not finish"; squeue; exit 1
}
# Every task of the array jobs given ended with exit code 0.
all_exit_0() {
  codes=$(scontrol -o show jobs | grep " ArrayJobId=$1 " | grep -o ' ExitCode=[0-9]*:[0-9]*' | sort -u)
  [ "$codes" = " ExitCode=0:0" ] || { echo "array $1 tasks ended with: $codes"; tail -n 3 "$2"/slurm/*.log; exit 1; }
}
strip_wall() { python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
w = rows[0].index("wall_s")
for r in rows:
    del r[w]
    print(",".join(r))
PY
}
same_as_local() {
  diff <(strip_wall "$local_out/summary.csv") <(strip_wall "$1/summary.csv") \
    || { echo "$2: the merged summary differs from the local run's"; echo "slurm: 0 passed, 1 failed"; exit 1; }
}
runs=$(($(wc -l < "$local_out/summary.csv") - 1))

# The array: 4 tasks, then the merge.
"$sweep" slurm "$plan" --tasks 4 --out "$array_out" --mem 500M --sbatch=--comment=epimorph >/dev/null
grep -q '^#SBATCH --mem=500M$' "$array_out/slurm/array.sbatch"
grep -q '^#SBATCH --comment=epimorph$' "$array_out/slurm/merge.sbatch"
array=$(sbatch --parsable "$array_out/slurm/array.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$array" "$array_out/slurm/merge.sbatch")
wait_jobs "$array,$merge"
all_exit_0 "$array" "$array_out"
tasks=$(ls "$array_out"/slurm/task-"$array"_*.log 2>/dev/null | wc -l)
[ "$tasks" -eq 4 ] || { echo "expected 4 task logs, found $tasks"; ls "$array_out"/slurm; exit 1; }
same_as_local "$array_out" "4-task array"
echo "4-task Slurm array of $runs runs merged; its summary equals the local run's"

# A task resubmitted alone runs the shard it had: shard 2's runs are removed
# and task 2 alone runs them again (its log beside the first try's).
for id in $(tail -n +2 "$array_out/summary.shard-2-of-4.csv" | cut -d, -f1); do
  rm -rf "$array_out/runs/$id"
done
again=$(sbatch --parsable --array=2 "$array_out/slurm/array.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$again" "$array_out/slurm/merge.sbatch")
wait_jobs "$again,$merge"
all_exit_0 "$again" "$array_out"
[ -s "$array_out/slurm/task-${array}_2.log" ] && [ -s "$array_out/slurm/task-${again}_2.log" ] \
  || { echo "the resubmitted task's log replaced the first one's"; ls "$array_out/slurm"; exit 1; }
same_as_local "$array_out" "resubmitted task"
echo "task 2 resubmitted alone ran shard 2/4 again; the merged summary equals the local run's"

# More tasks than runs: the empty shards say so and exit 0.
wide_out="$work/wide"
"$sweep" slurm "$plan" --tasks $((runs + 4)) --out "$wide_out" >/dev/null
wide=$(sbatch --parsable "$wide_out/slurm/array.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$wide" "$wide_out/slurm/merge.sbatch")
wait_jobs "$wide,$merge"
all_exit_0 "$wide" "$wide_out"
grep -l "nothing to do" "$wide_out"/slurm/task-*.log >/dev/null \
  || { echo "no empty shard said so"; exit 1; }
same_as_local "$wide_out" "$((runs + 4))-task array"
echo "$((runs + 4))-task array of $runs runs: its empty shards exited 0; the merged summary equals the local run's"
echo "slurm: 3 passed, 0 failed"
