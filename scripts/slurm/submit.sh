#!/usr/bin/env bash
# Submits an experiment to Slurm as an array of N shards and a merge job
# that runs once every shard succeeded (--dependency=afterok).
#
#   scripts/slurm/submit.sh [--wait] N EXPERIMENT OUT [ooi run flags…]
#
# With --wait, returns when the merge job has ended, with its status.
# Extra sbatch options (partition, time limit, account) go in SBATCH_ARGS.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
wait=()
if [[ ${1:-} == --wait ]]; then wait=(--wait); shift; fi
n=${1:?usage: submit.sh [--wait] N EXPERIMENT OUT [ooi run flags]}
experiment=${2:?experiment}
out=${3:?out}
shift 3
mkdir -p "$out"
out=$(cd "$out" && pwd)
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array=0-$((n - 1)) --output="$out/slurm-%A_%a.out" \
    "$here/ooi-array.sbatch" "$experiment" "$out" "$@")
array=${array%%;*}
echo "array job $array: $n shards of $experiment into $out/shard-*"
# shellcheck disable=SC2086
sbatch ${wait[@]+"${wait[@]}"} --parsable ${SBATCH_ARGS:-} --dependency=afterok:"$array" --kill-on-invalid-dep=yes \
    --output="$out/slurm-merge-%j.out" "$here/ooi-merge.sbatch" "$out"
