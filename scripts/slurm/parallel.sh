#!/usr/bin/env bash
# The same without Slurm: a handful of machines over ssh with GNU parallel.
#
#   scripts/slurm/parallel.sh HOSTS_FILE EXPERIMENT OUT [ooi run flags…]
#
# HOSTS_FILE lists one ssh login per line (GNU parallel's --sshloginfile),
# one shard per line. Every host needs `ooi` on its PATH
# (or OOI set to its path) and OUT on a filesystem they all see; the shards
# are then merged here.
set -euo pipefail
hosts=${1:?usage: parallel.sh HOSTS_FILE EXPERIMENT OUT [ooi run flags]}
experiment=${2:?experiment}
out=${3:?out}
shift 3
n=$(grep -cv '^\s*\(#\|$\)' "$hosts")
ooi=${OOI:-ooi}
seq 1 "$n" | parallel --sshloginfile "$hosts" --jobs 1 --halt now,fail=1 --line-buffer \
    "$ooi" run "$experiment" --shard "{}/$n" --out "$out/shard-{}" --resume -q "$@"
"$ooi" merge "$out"/shard-* --out "$out"
