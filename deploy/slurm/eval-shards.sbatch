#!/bin/bash
# One shard of a `marc eval` campaign per array task: shard K of N runs the run's episodes k
# with k % N == K (docs/campaigns.md) and writes its shard file; merge.sh puts them together.
#
#   SHARDS=100 EPISODES=100000 sbatch --array=0-99 deploy/slurm/eval-shards.sbatch
#   sbatch --dependency=afterok:<jobid> --export=ALL,SHARDS=100 deploy/slurm/merge.sh
#
# Rerun failed shards with the same variables: SHARDS=100 ... sbatch --array=3,17 ...
# Every shard must run the same marc build (merge warns when the binaries differ) and the same
# variables below (merge refuses shards of another run).
#SBATCH --job-name=marc-eval
#SBATCH --array=0-99
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=marc-eval-%A_%a.out
set -euo pipefail

# The marc binary, built in a checkout on a shared file system (it finds the shipped bundles
# in that checkout's policy-export/bundles).
MARC=${MARC:-target/release/marc}
# Where the shard files go (shared by every node, read by merge.sh).
OUT=${OUT:-campaign}
SHARDS=${SHARDS:?set SHARDS to the shard count N of the run (the array is 0..N-1)}
EPISODES=${EPISODES:-100000}   # episodes per task of the whole run
SET=${SET:-test}               # validation or test
TASK=${TASK:-all}
MODE=${MODE:-dynamic}
EXTRA=${EXTRA:-}               # more marc eval flags for every shard, e.g. "--policy zero"

K=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N-1)}
if (( K >= SHARDS )); then
    echo "array index $K is not a shard of $SHARDS (0..$((SHARDS - 1)))" >&2
    exit 2
fi
mkdir -p "$OUT"
part="$OUT/.shard-$K-of-$SHARDS.json.part"
# shellcheck disable=SC2086 # EXTRA is a list of flags
"$MARC" eval --task "$TASK" --episodes "$EPISODES" --set "$SET" --mode "$MODE" $EXTRA \
    --shard "$K/$SHARDS" --json "$part"
# Renamed only once complete: a shard file that is there is a whole shard.
mv "$part" "$OUT/shard-$K-of-$SHARDS.json"
