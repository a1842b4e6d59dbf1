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
array_out="$work/array"
"$sweep" "$plan" --out "$local_out" --threads 2 >/dev/null 2>&1

"$sweep" slurm "$plan" --tasks 4 --out "$array_out" >/dev/null
array=$(sbatch --parsable "$array_out/slurm/array.sbatch")
merge=$(sbatch --parsable --dependency=afterany:"$array" "$array_out/slurm/merge.sbatch")
for _ in $(seq 600); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] || { echo "jobs did not finish"; squeue; exit 1; }

strip_wall() { python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
w = rows[0].index("wall_s")
for r in rows:
    del r[w]
    print(",".join(r))
PY
}
tasks=$(ls "$array_out"/manifest.shard-*-of-4.json 2>/dev/null | wc -l)
[ "$tasks" -eq 4 ] || { echo "expected 4 shard manifests, found $tasks"; cat "$array_out"/slurm/*.log; exit 1; }
if diff <(strip_wall "$local_out/summary.csv") <(strip_wall "$array_out/summary.csv"); then
  runs=$(($(wc -l < "$array_out/summary.csv") - 1))
  echo "4-task Slurm array of $runs runs merged; its summary equals the local run's"
  echo "slurm: 1 passed, 0 failed"
else
  echo "the merged summary of the Slurm array differs from the local run's"
  echo "slurm: 0 passed, 1 failed"
  exit 1
fi
