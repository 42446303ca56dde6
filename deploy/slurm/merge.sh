#!/bin/bash
# Merges a campaign's shard files (eval-shards.sbatch) into its table and JSON, as a single
# `marc eval` run prints and writes them. Runs as a dependent Slurm job or by hand:
#
#   sbatch --dependency=afterok:<jobid> --export=ALL,SHARDS=100 deploy/slurm/merge.sh
#   SHARDS=100 bash deploy/slurm/merge.sh
#
# marc eval merge refuses a missing, repeated or foreign shard and names it.
#SBATCH --job-name=marc-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=8G
#SBATCH --time=00:30:00
#SBATCH --output=marc-merge-%j.out
set -euo pipefail

MARC=${MARC:-target/release/marc}
OUT=${OUT:-campaign}
SHARDS=${SHARDS:?set SHARDS to the shard count N of the run}

files=()
for ((k = 0; k < SHARDS; k++)); do
    files+=("$OUT/shard-$k-of-$SHARDS.json")
done
"$MARC" eval merge "${files[@]}" --json "$OUT/table.json" | tee "$OUT/table.md"
