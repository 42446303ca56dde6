#!/bin/bash
# Training seeds as independent jobs: array task S trains TASK with run seed S into its own
# folder. A `marc train --seed S --out DIR` run reads nothing but its config and writes nothing
# but DIR (checkpoint.json, log.csv, learning curves); the same seed gives the same bits on any
# node and thread count. Its environments' scene seeds are training seeds (>= 100,000,000),
# never validation or test seeds, whatever S is.
#
#   TASK=bolt-pick-place sbatch --array=1-8 deploy/slurm/train-seeds.sbatch
#
# Then export and evaluate each (validation set) to choose, and report the chosen one on the
# test set:
#   marc export --checkpoint runs/bolt-pick-place-seed3/checkpoint.json --out b3.bundle
#   marc eval --task bolt-pick-place --bundle b3.bundle --episodes 1000
#SBATCH --job-name=marc-train
#SBATCH --array=1-8
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=marc-train-%A_%a.out
set -euo pipefail

MARC=${MARC:-target/release/marc}
OUT=${OUT:-runs}
TASK=${TASK:?set TASK (bolt-pick-place, beam-plate, bolt-handover or box-transport)}
CONFIG=${CONFIG:-}   # default: sim-harness/assets/train/TASK.toml (its threads: give it that many CPUs)
STEPS=${STEPS:-}     # default: the config's total_steps

SEED=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=1-8)}
args=(train --task "$TASK" --seed "$SEED" --out "$OUT/$TASK-seed$SEED")
[[ -n "$CONFIG" ]] && args+=(--config "$CONFIG")
[[ -n "$STEPS" ]] && args+=(--steps "$STEPS")
# A preempted run continues from its last checkpoint (the same learning; its environments
# start fresh episodes, so not the exact bits of an uninterrupted run).
if [[ -f "$OUT/$TASK-seed$SEED/checkpoint.json" ]]; then
    args+=(--resume "$OUT/$TASK-seed$SEED/checkpoint.json")
fi
"$MARC" "${args[@]}"
