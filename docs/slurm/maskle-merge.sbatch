#!/bin/bash
# Merges the shard summaries of a maskle job array into one (docs/batch.md):
#
#   sbatch --dependency=afterany:ARRAY_JOB_ID docs/slurm/maskle-merge.sbatch OUTDIR [--max-mean PCT]
#
# Reads OUTDIR/summary-*.json (written by maskle-array.sbatch), writes OUTDIR/summary.json, prints
# the table of every character and exits with the batch's status: 0 every character ok or skipped,
# 5 some character's facial mean against its gold exceeds --max-mean PCT, 6 a character failed or a
# shard never reported (its entries are `missing`). afterany, not afterok: a shard with a failed
# character exits 6 and the merge must still report it. The binary is $MASKLE, default `maskle`.
#SBATCH --job-name=maskle-merge
set -euo pipefail

if [ $# -lt 1 ]; then
  echo "usage: sbatch --dependency=afterany:ARRAY_JOB_ID maskle-merge.sbatch OUTDIR [--max-mean PCT]" >&2
  exit 1
fi
outdir=$1
shift
shopt -s nullglob
summaries=("$outdir"/summary-*.json)
if [ ${#summaries[@]} = 0 ]; then
  echo "maskle-merge: $outdir: no summary-*.json: no shard has reported" >&2
  exit 2
fi
exec "${MASKLE:-maskle}" batch --merge-summaries "${summaries[@]}" --summary "$outdir/summary.json" "$@"
