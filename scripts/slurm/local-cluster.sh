#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the Slurm test (as root, as CI
# runs): `local-cluster.sh start` writes a munge key and a slurm.conf under
# $OOI_SLURM_DIR (default /tmp/ooi-slurm), starts munged, slurmctld and slurmd,
# and waits until the node is idle; `local-cluster.sh stop` stops the daemons
# it started, by the pids it recorded. Clients find the cluster with
#   export SLURM_CONF=$OOI_SLURM_DIR/slurm.conf
# Needs Debian's slurm-wlm and munge (apt-get install slurm-wlm munge).
set -euo pipefail
dir=${OOI_SLURM_DIR:-/tmp/ooi-slurm}
conf=$dir/slurm.conf
host=$(hostname -s)
cpus=$(nproc)

stop() {
    for name in slurmd slurmctld munged; do
        pidfile=$dir/$name.pid
        if [[ -f $pidfile ]]; then
            pid=$(cat "$pidfile")
            if kill "$pid" 2>/dev/null; then
                for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
                kill -9 "$pid" 2>/dev/null || true
                echo "stopped $name (pid $pid)"
            fi
            rm -f "$pidfile"
        fi
    done
}

start() {
    for cmd in munged slurmctld slurmd sbatch sinfo; do
        command -v "$cmd" >/dev/null || { echo "local-cluster: $cmd not found; apt-get install slurm-wlm munge" >&2; exit 1; }
    done
    mkdir -p "$dir"/{state,spool,log,munge} /run/munge
    key=$dir/munge/munge.key
    if [[ ! -f $key ]]; then
        dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
        chmod 400 "$key"
    fi
    chmod 700 "$dir/munge"
    cat > "$conf" <<CONF
ClusterName=ooi
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ooi Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    munged --force --key-file="$key" --socket="$dir/munge/munge.socket" \
        --pid-file="$dir/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed"
    export SLURM_CONF=$conf
    slurmctld -f "$conf"
    slurmd -f "$conf"
    for _ in $(seq 60); do
        if sinfo -h -o %t 2>/dev/null | grep -qx idle; then
            echo "local-cluster: node $host idle ($cpus CPUs); export SLURM_CONF=$conf"
            return 0
        fi
        sleep 0.5
    done
    echo "local-cluster: the node did not become idle in 30 s; logs in $dir/log" >&2
    sinfo >&2 || true
    tail -n 20 "$dir"/log/*.log >&2 || true
    exit 1
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
