#!/bin/bash
# A hand-written Slurm array for `etde batch` (what `etde batch --slurm`
# writes for you, minus the split for large arrays). Submit from the folder
# that holds sweep.toml:
#
#   mkdir -p logs
#   jid=$(sbatch --parsable array.sbatch)
#   sbatch --dependency=afterany:$jid merge.sbatch
#
# Each task runs shard SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN of
# SLURM_ARRAY_TASK_COUNT (etde reads them) on SLURM_CPUS_PER_TASK threads.
# Pack many points per task: a task costs about a second to start.
#SBATCH --job-name=etde-sweep
#SBATCH --array=0-15%8
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:USR1@120
#SBATCH --output=logs/etde-%A_%a.out
set -u

# Two minutes before the time limit Slurm sends USR1 to this shell; pass it
# (and a preemption's TERM) to etde, which writes the points that are
# complete and exits 75. Then requeue: the rerun skips what is done.
etde batch sweep.toml -o results &
pid=$!
trap 'kill -USR1 "$pid" 2>/dev/null' USR1 TERM
rc=0
while :; do
    wait "$pid"; rc=$?
    kill -0 "$pid" 2>/dev/null || break
done
if [ "$rc" -gt 128 ]; then wait "$pid"; rc=$?; fi
if [ "$rc" -eq 75 ]; then
    scontrol requeue "$SLURM_JOB_ID"
fi
# 0: all points of the shard done; 3: some failed (their errors are stored).
exit "$rc"
