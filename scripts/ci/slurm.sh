#!/usr/bin/env bash
# CI: the Slurm test of issue 13 on a one-node cluster started here.
# Installs slurm-wlm and munge (apt-get, as root), starts munged, slurmctld
# and slurmd (scripts/slurm/local-cluster.sh), runs the ignored test
# `slurm_array_then_merge_is_the_local_run` of tests/shard.rs, and stops the
# daemons it started, by their pids, whatever the outcome. Where Slurm cannot
# be installed or started, it fails saying so.
set -euo pipefail
cd "$(dirname "$0")/../.."
start=$(date +%s)
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    if [[ $(id -u) -ne 0 ]]; then
        echo "slurm.sh: slurm-wlm and munge are not installed and this is not root: cannot install them" >&2
        exit 1
    fi
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge
fi
export OOI_SLURM_DIR=${OOI_SLURM_DIR:-$(mktemp -d /tmp/ooi-slurm.XXXXXX)}
export SLURM_CONF=$OOI_SLURM_DIR/slurm.conf
trap 'scripts/slurm/local-cluster.sh stop' EXIT
scripts/slurm/local-cluster.sh start
cargo test --profile ci --locked --test shard -- --ignored --exact slurm_array_then_merge_is_the_local_run --nocapture
echo "slurm.sh: the Slurm test took $(( $(date +%s) - start )) s (install, cluster, test)"
