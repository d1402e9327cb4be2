#!/bin/bash
# After every task of docs/slurm/deconvolve.sbatch: join the shards into the PDFs file one
# run writes (it fails, naming the windows, if a shard is missing or held twice), then match.
#SBATCH --job-name=xrheo-merge
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=xrheo-%x-%j.log
set -euo pipefail

EXPERIMENT=${EXPERIMENT:-stacks/experiment.toml}
OUT=${OUT:-shards}
PDFS=${PDFS:-pdfs.h5}
VELOCITY=${VELOCITY:-velocity.vti}

export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-2}
xrheo --quiet merge "$OUT"/*.h5 --out "$PDFS"
xrheo --quiet match --experiment "$EXPERIMENT" --pdfs "$PDFS" --out "$VELOCITY"
