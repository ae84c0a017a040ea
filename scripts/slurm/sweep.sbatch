#!/bin/bash
# A `tremor sweep` campaign as a Slurm job array (docs/sweep.md, "Slurm"): array task i of n
# runs shard i/n, and every task shares one campaign directory. Set --array to 0-(n-1):
#
#   sbatch --array=0-7 scripts/slurm/sweep.sbatch CAMPAIGN.toml CAMPAIGN_DIR
#
# Slurm sends SIGTERM to this script 120 s before the time limit (--signal=B:TERM@120);
# the script hands it to tremor sweep, whose points write their checkpoints and stop. To go
# on, submit the same command again: done points are skipped, interrupted ones resume from
# their checkpoints (bit for bit, same thread count), and `tremor sweep CAMPAIGN.toml --out
# CAMPAIGN_DIR --status` shows the merged index, the remaining cost and an ETA per shard.
#
# Environment: TREMOR (the tremor executable; default `tremor` on PATH), TREMOR_SHARDS (the
# shard count, default the array's task count: set it when resubmitting only some tasks,
# e.g. TREMOR_SHARDS=8 sbatch --array=3,5 ...), TREMOR_THREADS (threads per point, default 1).
# Each task runs --cpus-per-task / TREMOR_THREADS points at a time.
#SBATCH --job-name=tremor-sweep
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=tremor-sweep-%A_%a.out
#SBATCH --open-mode=append
set -uo pipefail

campaign=${1:?usage: sbatch --array=0-(n-1) sweep.sbatch CAMPAIGN.toml CAMPAIGN_DIR}
out=${2:?usage: sbatch --array=0-(n-1) sweep.sbatch CAMPAIGN.toml CAMPAIGN_DIR}
tremor=${TREMOR:-tremor}
task=${SLURM_ARRAY_TASK_ID:?not a job array task: submit with sbatch --array=0-(n-1)}
shards=${TREMOR_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?}}
threads=${TREMOR_THREADS:-1}
jobs=$(( ${SLURM_CPUS_PER_TASK:-1} / threads ))
[ "$jobs" -ge 1 ] || jobs=1

echo "tremor-sweep: task $task of $shards (job ${SLURM_JOB_ID:-?}) on $(hostname): $jobs point(s) at a time"
# bash runs a trap only between commands, so tremor runs in the background while the shell
# waits; the trap passes the signal on and the loop waits until tremor has stopped.
"$tremor" sweep "$campaign" --out "$out" --shard "$task/$shards" --jobs "$jobs" --threads "$threads" &
pid=$!
trap 'echo "tremor-sweep: SIGTERM: stopping (the points write checkpoints)"; kill -TERM "$pid" 2>/dev/null' TERM
trap 'kill -INT "$pid" 2>/dev/null' INT
status=0
wait "$pid" || status=$?
while kill -0 "$pid" 2>/dev/null; do  # wait returned for a trap: tremor is still stopping
  status=0
  wait "$pid" || status=$?
done
echo "tremor-sweep: task $task: tremor sweep exited with status $status"
exit "$status"
