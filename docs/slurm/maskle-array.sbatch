#!/bin/bash
# One shard of a maskle batch, as a task of a Slurm job array (docs/batch.md):
#
#   sbatch --array=1-N [--cpus-per-task=C] docs/slurm/maskle-array.sbatch MANIFEST OUTDIR [N]
#
# Task i runs `maskle batch MANIFEST --shard i/N -j C --skip-existing` and writes its summary to
# OUTDIR/summary-i.json. N is the array's size unless given: give it when resubmitting some indices
# of the array (`sbatch --array=3 ... MANIFEST OUTDIR 5`). C is the CPUs Slurm gave the task
# (--cpus-per-task), else every CPU the task sees. The binary is $MASKLE, default `maskle` on PATH.
# Relative MANIFEST and OUTDIR are relative to the directory sbatch was run in (Slurm starts the
# job there); the outputs are where the manifest says, relative to the manifest's folder.
#
# --skip-existing makes a resubmission do only what is not done: characters whose output is newer
# than all their inputs are skipped (and still scored). On scancel or the time limit Slurm sends
# SIGTERM: maskle finishes the running characters, records the rest as not run and writes the
# summary; a SIGKILL (KillWait later, or a lost node) leaves every finished output complete and the
# unfinished ones absent.
#SBATCH --job-name=maskle-shard
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: sbatch --array=1-N [--cpus-per-task=C] maskle-array.sbatch MANIFEST OUTDIR [N]" >&2
  exit 1
fi
manifest=$1
outdir=$2
index=${SLURM_ARRAY_TASK_ID:-}
count=${3:-${SLURM_ARRAY_TASK_COUNT:-}}
if [ -z "$index" ] || [ -z "$count" ]; then
  echo "maskle-array: not a task of a job array: submit with sbatch --array=1-N" >&2
  exit 1
fi
jobs=${SLURM_CPUS_PER_TASK:-$(nproc)}
mkdir -p "$outdir"
echo "maskle-array: job ${SLURM_ARRAY_JOB_ID:-?}_$index on $(hostname -s): shard $index/$count, $jobs jobs" >&2
exec "${MASKLE:-maskle}" batch "$manifest" --shard "$index/$count" -j "$jobs" --skip-existing \
  --summary "$outdir/summary-$index.json"
