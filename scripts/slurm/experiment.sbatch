#!/usr/bin/env bash
# One shard of a wbhold experiment, as one task of a Slurm job array.
#
#   sbatch --array=0-7 scripts/slurm/experiment.sbatch EXPERIMENT OUT [EXPERIMENT OPTIONS...]
#
# Task K of N (N = the array's size, K counted from its first index) runs
# `wbhold experiment EXPERIMENT --shard K/N --out OUT/shard-K-of-N ...` on the CPUs Slurm gave it.
# The array must be one contiguous range (0-7, 1-8; a %limit is fine, a :step is not), and every
# task must see the same OUT (a shared file system). When all have finished, join the shards:
#   wbhold report merge OUT/shard-*-of-N --out OUT/merged
# (scripts/slurm/submit.sh submits both: the array and a merge job that waits for it).
# WBHOLD: the wbhold binary (default: `wbhold` on PATH); WBHOLD_ASSETS / WBHOLD_POLICIES as for
# any run.
#SBATCH --job-name=wbhold-experiment
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: sbatch --array=0-(N-1) $0 EXPERIMENT OUT [OPTIONS...]" >&2
    exit 2
fi
experiment=$1
out=$2
shift 2
: "${SLURM_ARRAY_TASK_ID:?not a task of a Slurm job array: submit with sbatch --array=...}"
: "${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT is unset (Slurm before 17.11?)}"
k=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0} + 1))
n=$SLURM_ARRAY_TASK_COUNT
if [ "$k" -lt 1 ] || [ "$k" -gt "$n" ]; then
    echo "array task $SLURM_ARRAY_TASK_ID is not in a contiguous range of $n tasks" >&2
    exit 2
fi
exec "${WBHOLD:-wbhold}" experiment "$experiment" --shard "$k/$n" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$out/shard-$k-of-$n" "$@"
