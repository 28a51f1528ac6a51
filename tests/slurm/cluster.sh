#!/bin/bash
# A single-node Slurm for tests: munge + slurmctld + slurmd with every
# state, spool, log, socket and pid path under the folder given.
#
#   cluster.sh start DIR   start the daemons; prints `export SLURM_CONF=...`
#   cluster.sh stop DIR    stop them by the PIDs they wrote
#
# Needs root (slurmd runs jobs as their users) and Debian's slurm-wlm and
# munge (`apt-get install -y --no-install-recommends slurm-wlm munge`).
set -euo pipefail
cmd=${1:?start or stop}
dir=$(cd "${2:?folder}" && pwd)
m=$dir/munge
conf=$dir/slurm.conf

stop_pidfile() {
    local f=$1
    [ -f "$f" ] || return 0
    local pid
    pid=$(cat "$f" 2>/dev/null || true)
    [ -n "$pid" ] || return 0
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
}

case $cmd in
start)
    for t in munged slurmctld slurmd sbatch scontrol; do
        command -v "$t" >/dev/null || { echo "missing $t: apt-get install -y --no-install-recommends slurm-wlm munge" >&2; exit 3; }
    done
    [ "$(id -u)" = 0 ] || { echo "needs root (slurmd)" >&2; exit 3; }
    mkdir -p "$m" "$dir/state" "$dir/spool" "$dir/log"
    chmod 755 "$dir"
    chown munge:munge "$m"; chmod 700 "$m"
    [ -f "$m/munge.key" ] || dd if=/dev/urandom of="$m/munge.key" bs=1024 count=1 status=none
    chown munge:munge "$m/munge.key"; chmod 400 "$m/munge.key"
    runuser -u munge -- munged --socket="$m/munge.socket" --key-file="$m/munge.key" \
        --log-file="$m/munged.log" --pid-file="$m/munged.pid" --seed-file="$m/munged.seed" --force
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
    cat > "$conf" <<CONF
ClusterName=etdetest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$m/munge.socket,cred_expire=10
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_interval=2
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
MailProg=/bin/true
MinJobAge=600
# Small, so that a 4-task sweep is split into two arrays (ids 0-2 and 0).
MaxArraySize=3
ReturnToService=2
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld -f "$conf"
    slurmd -f "$conf"
    export SLURM_CONF=$conf
    for _ in $(seq 100); do
        if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "export SLURM_CONF=$conf"
            exit 0
        fi
        sleep 0.2
    done
    echo "slurm did not come up; logs in $dir/log" >&2
    sinfo >&2 || true
    tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
    exit 1
    ;;
stop)
    stop_pidfile "$dir/slurmd.pid"
    stop_pidfile "$dir/slurmctld.pid"
    stop_pidfile "$m/munged.pid"
    ;;
*)
    echo "usage: cluster.sh start|stop DIR" >&2; exit 2 ;;
esac
