#!/usr/bin/env bash
# One shard of an ooi experiment per task of a Slurm array.
#
#   sbatch --array=0-3 scripts/slurm/ooi-array.sbatch EXPERIMENT OUT [ooi run flags…]
#
# Task i trains shard i+1 of 4 (`ooi run --shard slurm` reads the task id and
# the array's size) into OUT/shard-<i>; `ooi-merge.sbatch`, submitted with
# --dependency=afterok on this array, joins the shards into OUT.
# `scripts/slurm/submit.sh` submits both. Set OOI to the binary's path if
# `ooi` is not on the nodes' PATH (sbatch passes the environment along).
#SBATCH --job-name=ooi-shard
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=ooi-shard-%A_%a.out
set -euo pipefail
experiment=${1:?usage: sbatch --array=0-N ooi-array.sbatch EXPERIMENT OUT [ooi run flags]}
out=${2:?usage: sbatch --array=0-N ooi-array.sbatch EXPERIMENT OUT [ooi run flags]}
shift 2
# --resume: a task requeued after a node failure goes on with its finished runs.
exec "${OOI:-ooi}" run "$experiment" --shard slurm --jobs "${SLURM_CPUS_PER_TASK:-0}" \
    --out "$out/shard-${SLURM_ARRAY_TASK_ID}" --resume -q "$@"
