#!/bin/bash
# One task of a Slurm job array: one shard of one view of `xrheo deconvolve`.
# Submit with docs/slurm/submit.sh (it chains the join after the array), or by hand:
#   sbatch --array=0-$((3 * 4 - 1)) docs/slurm/deconvolve.sbatch
# Task t deconvolves view VIEWS[t / SHARDS], shard t % SHARDS + 1 of SHARDS; each task reads
# its view's whole stack once (temporal mean, shift range) and solves its windows only.
#SBATCH --job-name=xrheo-deconvolve
#SBATCH --array=0-11
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=xrheo-%x-%A_%a.log
set -euo pipefail

EXPERIMENT=${EXPERIMENT:-stacks/experiment.toml}
read -r -a VIEWS <<< "${VIEWS:-x y z}"
SHARDS=${SHARDS:-4}
OUT=${OUT:-shards}

task=${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-N docs/slurm/deconvolve.sbatch}
if (( task >= ${#VIEWS[@]} * SHARDS )); then
    echo "task $task: only ${#VIEWS[@]} views x $SHARDS shards" >&2
    exit 2
fi
view=${VIEWS[task / SHARDS]}
shard=$(( task % SHARDS + 1 ))

mkdir -p "$OUT"
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-2}
xrheo --quiet deconvolve --experiment "$EXPERIMENT" --views "$view" --shard "$shard/$SHARDS" \
    --out "$OUT/$view-$shard-of-$SHARDS.h5"
