#!/bin/bash
# Submits the sharded deconvolution as a job array and the join and match after it.
#   EXPERIMENT=stacks/experiment.toml VIEWS="x y z" SHARDS=4 docs/slurm/submit.sh
set -euo pipefail
here=$(dirname "$0")
read -r -a views <<< "${VIEWS:-x y z}"
shards=${SHARDS:-4}
export EXPERIMENT=${EXPERIMENT:-stacks/experiment.toml} VIEWS="${views[*]}" SHARDS=$shards
array=$(sbatch --parsable --array=0-$(( ${#views[@]} * shards - 1 )) "$here/deconvolve.sbatch")
sbatch --dependency=afterok:"$array" "$here/merge.sbatch"
