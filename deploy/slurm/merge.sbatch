#!/usr/bin/env bash
# The merge after the shards (submit.sh submits it with --dependency=afterok on the
# array): `apsis montecarlo-merge` checks the N shard files are one study, each shard
# once (a missing or repeated shard is refused, naming it), and writes the reports of
# the whole study into OUT/merged/ (trials.csv, summary, plots, montecarlo-report.html).
#SBATCH --job-name=apsis-mc-merge
#SBATCH --cpus-per-task=2
#SBATCH --output=apsis-mc-merge-%j.out
set -euo pipefail
: "${PROBLEM:?set PROBLEM to the problem file of the study}"
: "${OUT:?set OUT to the folder the shards wrote}"
: "${SHARDS:?set SHARDS to N, the number of shards}"
APSIS="${APSIS:-apsis}"
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
FILES=()
for K in $(seq 1 "$SHARDS"); do
  FILES+=("$OUT/shard-$K/trials-shard-$K-of-$SHARDS.csv")
done
"$APSIS" montecarlo-merge "${FILES[@]}" --problem "$PROBLEM" -o "$OUT/merged" --quiet
echo "merged $SHARDS shards into $OUT/merged"
sha256sum "$OUT/merged/trials.csv"
