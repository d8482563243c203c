#!/usr/bin/env bash
# Proves the farm recipe on a real scheduler: starts a single-node Slurm
# cluster on this machine (munge + slurmctld + slurmd, configured for
# localhost), runs analyse as a job array, plan as one job depending on it,
# render as a job array depending on the plan, and compares every output byte
# with `eyetone map`. Tears the cluster down afterwards. Exits non-zero on any
# difference or failed job. Needs root (apt-get, daemons).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null
fi
cargo build --release -q
bin=$root/target/release/eyetone

work=$(mktemp -d /tmp/eyetone-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
    set +e
    [ -n "${SLURM_CONF:-}" ] && scancel --user=root >/dev/null 2>&1
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
    pkill -f "slurmctld -f $work" 2>/dev/null
    pkill -f "slurmd -f $work" 2>/dev/null
    [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null
    pkill -f "munged --key-file=$work" 2>/dev/null
    sleep 1
    rm -rf "$work"
}
trap cleanup EXIT

# munge: a fresh key and socket of our own.
mkdir -p "$work/munge"
chown munge:munge "$work/munge"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 2>/dev/null
chown munge:munge "$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
runuser -u munge -- munged --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
    --pid-file="$work/munged.pid" --log-file="$work/munge/log" --seed-file="$work/munge/seed" --force

host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$work/state" "$work/spool" "$work/log"
cat > "$work/slurm.conf" <<CONF
ClusterName=eyetone
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SchedulerType=sched/builtin
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=eyetone Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -f "$work/slurm.conf"
slurmd -f "$work/slurm.conf"
for _ in $(seq 1 60); do
    if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then break; fi
    sleep 1
done
sinfo -h -o '%P %t %D' || { cat "$work/log/"*.log; exit 1; }

input=$root/sequences/sunrise/frame.%04d.exr
out=$work/out
mkdir -p "$out"
# Four uneven chunks of the 48 frames.
ranges=(1-7 8-20 21-33 34-48)
cat > "$work/job.sh" <<JOB
#!/bin/bash
set -e
ranges=(${ranges[*]})
r=\${ranges[\$SLURM_ARRAY_TASK_ID]}
case "\$1" in
  analyze) "$bin" analyze "$input" --frames "\$r" --stats "$out/s\$SLURM_ARRAY_TASK_ID.json" ;;
  render)  "$bin" render "$input" -o "$out/farm/f.%04d.png" --state "$out/state.json" --frames "\$r" -q ;;
esac
touch "$out/ok.\$1.\$SLURM_ARRAY_TASK_ID"
JOB
chmod +x "$work/job.sh"
a=$(sbatch --parsable --array=0-3 -o "$work/log/a-%a.out" "$work/job.sh" analyze)
p=$(sbatch --parsable --dependency=afterok:$a -o "$work/log/p.out" \
    --wrap "'$bin' plan $out/s0.json $out/s1.json $out/s2.json $out/s3.json --state $out/state.json && touch $out/ok.plan")
r=$(sbatch --parsable --dependency=afterok:$p --array=0-3 -o "$work/log/r-%a.out" "$work/job.sh" render)
echo "submitted analyse $a, plan $p, render $r"
for _ in $(seq 1 300); do
    if [ -z "$(squeue -h -o %i 2>/dev/null)" ]; then break; fi
    sleep 1
done
fail=0
for f in ok.analyze.0 ok.analyze.1 ok.analyze.2 ok.analyze.3 ok.plan ok.render.0 ok.render.1 ok.render.2 ok.render.3; do
    [ -f "$out/$f" ] || { echo "job step $f did not succeed"; fail=1; }
done
if [ $fail -ne 0 ]; then cat "$work/log/"*.out "$work/log/slurmctld.log" 2>/dev/null | tail -40; exit 1; fi
"$bin" map "$input" -o "$out/map/f.%04d.png" -q
# map keeps its resume checkpoint and journal beside the frames; the farm has none.
if diff -r -x '*.eyetone-checkpoint.json' -x '*.eyetone-frames.jsonl' "$out/farm" "$out/map" >/dev/null; then
    echo "slurm: $(ls "$out/farm" | wc -l) frames from 4+1+4 jobs are byte-identical to eyetone map"
else
    echo "slurm: outputs differ from eyetone map"; exit 1
fi
