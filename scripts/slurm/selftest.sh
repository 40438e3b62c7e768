#!/usr/bin/env bash
# Test the Slurm scripts for real: start a single-node Slurm on this machine (munge and
# slurmctld/slurmd on localhost, everything in a temporary folder, nothing in /etc touched),
# submit a small Table III sweep as a 2-task job array with submit.sh, wait for its merge job,
# and check the merged results are byte-identical to the same experiment run unsharded.
#
#   scripts/slurm/selftest.sh [--install] [WBHOLD]
#
# --install: install Debian's slurmctld, slurmd, slurm-client and munge with apt-get when
# missing (needs root). WBHOLD: the wbhold binary (default target/release/wbhold). Exit 0 only
# when the merged results match. The daemons run as the calling user (root in CI).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
install=0
if [ "${1:-}" = "--install" ]; then install=1; shift; fi
wbhold="$(realpath "${1:-$repo/target/release/wbhold}")"
[ -x "$wbhold" ] || { echo "selftest: no wbhold binary at $wbhold (cargo build --release)" >&2; exit 2; }

need=(slurmctld slurmd sbatch squeue sinfo scontrol munged)
missing=()
for c in "${need[@]}"; do
    command -v "$c" > /dev/null || [ -x "/usr/sbin/$c" ] || missing+=("$c")
done
if [ ${#missing[@]} -gt 0 ]; then
    if [ $install = 1 ]; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge > /dev/null
    else
        echo "selftest: missing ${missing[*]}: install Debian's slurmctld slurmd slurm-client munge (or pass --install as root)" >&2
        exit 2
    fi
fi
export PATH="$PATH:/usr/sbin"

d="$(mktemp -d /tmp/wbhold-slurm.XXXXXX)"
chmod 700 "$d"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
    wait 2> /dev/null || true
    if [ "${keep:-0}" = 1 ]; then echo "selftest: kept $d" >&2; else rm -rf "$d"; fi
}
trap cleanup EXIT
fail() {
    keep=1
    echo "selftest: $*" >&2
    for f in "$d"/*.log "$d"/run/slurm-*.out; do
        [ -f "$f" ] && { echo "--- $f" >&2; tail -20 "$f" >&2; }
    done
    exit 1
}

# munge: a fresh key and socket of our own.
head -c 1024 /dev/urandom > "$d/munge.key"
chmod 400 "$d/munge.key"
munged --force --key-file="$d/munge.key" --socket="$d/munge.sock" --pid-file="$d/munged.pid" \
    --log-file="$d/munged.log" --seed-file="$d/munged.seed" 2> "$d/munged.err" \
    || fail "munged did not start: $(cat "$d/munged.err")"
pids+=("$(cat "$d/munged.pid")")

node="$(hostname -s)"
user="$(id -un)"
mkdir -p "$d/state" "$d/spool"
cat > "$d/slurm.conf" << CONF
ClusterName=wbhold-selftest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$d/munge.sock
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=selftest Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$d/slurm.conf"
slurmctld -D -f "$SLURM_CONF" > "$d/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" > "$d/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 1 60); do
    state="$(sinfo -h -n "$node" -o %t 2> /dev/null || true)"
    [ "$state" = idle ] && break
    sleep 1
done
[ "$state" = idle ] || fail "the node did not come up idle (state '$state')"
echo "selftest: Slurm $(sinfo -V | cut -d' ' -f2) up on $node"

# The same small sweep, unsharded and as a 2-task array (one CPU each, so both run at once).
args=(--trials 2 --weights 250,500 --strategy force,position)
mkdir -p "$d/run"
cd "$repo"
"$wbhold" experiment grasp-place "${args[@]}" --threads 1 --out "$d/whole" > "$d/whole.log" 2>&1 \
    || fail "the unsharded run failed: $(tail -1 "$d/whole.log")"
merge="$(WBHOLD="$wbhold" CPUS_PER_TASK=1 "$repo/scripts/slurm/submit.sh" 2 grasp-place "$d/run" "${args[@]}")" \
    || fail "submit.sh failed"
echo "selftest: submitted; merge job $merge"
for _ in $(seq 1 600); do
    [ -z "$(squeue -h -j "$merge" 2> /dev/null)" ] && break
    sleep 1
done
[ -z "$(squeue -h -j "$merge" 2> /dev/null)" ] || fail "the merge job did not finish in 10 min"
ls "$d"/run/slurm-*_0.out "$d"/run/slurm-*_1.out > /dev/null 2>&1 || fail "no output of array tasks 0 and 1"
for k in 1 2; do
    [ -f "$d/run/shard-$k-of-2/results.json" ] || fail "shard $k of 2 wrote no results"
done
[ -f "$d/run/merged/results.json" ] || fail "the merge job wrote no results"
diff -r "$d/whole" "$d/run/merged" > "$d/diff.log" 2>&1 \
    || fail "the merged results differ from the unsharded run: $(head -5 "$d/diff.log")"
echo "selftest: ok — 2 array tasks merged, byte-identical to the unsharded run ($(ls "$d/whole" | wc -l) files)"
