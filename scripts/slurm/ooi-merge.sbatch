#!/usr/bin/env bash
# Joins the shards of `ooi-array.sbatch` into one results directory.
#
#   sbatch --dependency=afterok:<array job id> scripts/slurm/ooi-merge.sbatch OUT
#
# Reads OUT/shard-*/ and writes OUT/runs, curves.csv, summary.json and the
# plots; fails (exit 2) naming any run missing or conflicting.
#SBATCH --job-name=ooi-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=ooi-merge-%j.out
set -euo pipefail
out=${1:?usage: sbatch ooi-merge.sbatch OUT}
exec "${OOI:-ooi}" merge "$out"/shard-* --out "$out"
