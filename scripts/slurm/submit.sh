#!/usr/bin/env bash
# Submit a wbhold experiment to Slurm as N array tasks plus a merge job that runs after all of
# them succeeded, and print the merge job's id.
#
#   scripts/slurm/submit.sh N EXPERIMENT OUT [EXPERIMENT OPTIONS...]
#   e.g. scripts/slurm/submit.sh 8 grasp-place results/grasp-place     # Table III on 8 tasks
#
# The merged results (results.json, .md, .csv and the plots, byte-identical to one unsharded
# run) end in OUT/merged. sbatch's own SBATCH_* variables pass options to it:
#   SBATCH_PARTITION=batch scripts/slurm/submit.sh 8 hold-walk results/hold-walk
# WBHOLD: the wbhold binary (default: `wbhold` on PATH). CPUS_PER_TASK: each array task's CPUs,
# and so its --threads (default 2).
set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: $0 N EXPERIMENT OUT [OPTIONS...]" >&2
    exit 2
fi
n=$1
experiment=$2
out=$3
shift 3
case $n in '' | *[!0-9]* | 0) echo "N must be a whole number ≥ 1, not '$n'" >&2; exit 2 ;; esac
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
wbhold=${WBHOLD:-wbhold}
mkdir -p "$out"
array=$(sbatch --parsable --array="0-$((n - 1))" --cpus-per-task="${CPUS_PER_TASK:-2}" \
    --chdir="$PWD" --output="$out/slurm-%A_%a.out" "$here/experiment.sbatch" "$experiment" "$out" "$@")
array=${array%%;*}
shards=()
for k in $(seq 1 "$n"); do shards+=("$out/shard-$k-of-$n"); done
merge=$(sbatch --parsable --dependency="afterok:$array" --job-name=wbhold-merge \
    --cpus-per-task=1 --chdir="$PWD" --output="$out/slurm-%j-merge.out" \
    --wrap="$(printf '%q ' "$wbhold" report merge "${shards[@]}" --out "$out/merged")")
echo "${merge%%;*}"
