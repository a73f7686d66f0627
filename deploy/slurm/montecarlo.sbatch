#!/usr/bin/env bash
# One shard of an apsis Monte Carlo study per array task: task K of an array
# 1-N runs `apsis montecarlo PROBLEM --shard K/N` into OUT/shard-K/. The trials of a
# shard are a fixed block of the study, drawn from per-trial random streams, so the
# shards merged by merge.sbatch are byte for byte the one-machine run.
#
# Submit with submit.sh (which adds the dependent merge job), or by hand:
#   sbatch --array=1-N --export=ALL,APSIS=...,PROBLEM=...,OUT=... montecarlo.sbatch
#SBATCH --job-name=apsis-mc
#SBATCH --cpus-per-task=2
#SBATCH --output=apsis-mc-%A_%a.out
set -euo pipefail
: "${PROBLEM:?set PROBLEM to the problem file of the study}"
: "${OUT:?set OUT to a folder every node can write}"
APSIS="${APSIS:-apsis}"
K="${SLURM_ARRAY_TASK_ID:?run as an array job (--array=1-N)}"
N="${SLURM_ARRAY_TASK_COUNT:?run as an array job (--array=1-N)}"
# The study's trials use the task's cores (rayon); the results do not depend on how many.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
EXTRA=()
if [[ -n "${TRIALS:-}" ]]; then EXTRA+=(--trials "$TRIALS"); fi
echo "apsis montecarlo shard $K/$N of $PROBLEM on $(hostname) (job ${SLURM_ARRAY_JOB_ID:-?}_$K)"
"$APSIS" montecarlo "$PROBLEM" --shard "$K/$N" -o "$OUT/shard-$K" --quiet "${EXTRA[@]}"
