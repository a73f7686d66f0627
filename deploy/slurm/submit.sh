#!/usr/bin/env bash
# Submit an apsis Monte Carlo study as a Slurm job array of N shards and a merge job
# that runs when every shard has succeeded. Prints the two job ids.
#
#   deploy/slurm/submit.sh PROBLEM N OUT [sbatch options...]
#   e.g. deploy/slurm/submit.sh problems/fermi-2022-appendix-a-mc.toml 4 /shared/mc --partition=short
#
# Environment: APSIS (the apsis binary; default `apsis` on PATH), TRIALS (overrides
# the file's [montecarlo] trials, as --trials). PROBLEM, OUT and APSIS must be paths
# every node sees (a shared file system).
set -euo pipefail
if [[ $# -lt 3 ]]; then
  sed -n '2,10p' "$0"; exit 2
fi
HERE="$(cd "$(dirname "$0")" && pwd)"
PROBLEM="$(realpath "$1")"; N="$2"; OUT="$(realpath -m "$3")"; shift 3
APSIS="${APSIS:-$(command -v apsis || echo apsis)}"
mkdir -p "$OUT"
export PROBLEM OUT APSIS SHARDS="$N" TRIALS="${TRIALS:-}"
array=$(sbatch --parsable --array="1-$N" --chdir="$OUT" --export=ALL "$@" "$HERE/montecarlo.sbatch")
array="${array%%;*}"
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
  --chdir="$OUT" --export=ALL "$@" "$HERE/merge.sbatch")
merge="${merge%%;*}"
echo "array_job=$array merge_job=$merge"
