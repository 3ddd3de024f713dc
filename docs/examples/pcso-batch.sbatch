#!/bin/bash
# Bake an asset library on a Slurm cluster: one array task per shard, over a shared file system.
#
#   sbatch docs/examples/pcso-batch.sbatch                  # the whole library, 32 shards
#   sbatch --array=3,17 docs/examples/pcso-batch.sbatch     # rerun two shards only
#
# Every task runs the same command; pcso reads its shard index from SLURM_ARRAY_TASK_ID. The
# count is given explicitly (--shard-count) so that a rerun of some tasks bakes exactly the
# shards it did the first time. Rerunning is always safe: up-to-date assets are skipped, and
# what a killed or preempted task left unfinished is baked.
#SBATCH --job-name=pcso-batch
#SBATCH --array=0-31                 # shards 0..N-1, N = SHARDS below
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G                    # about --jobs x (largest mesh + its bake), see docs/batch.md
#SBATCH --time=02:00:00
#SBATCH --output=logs/pcso-batch-%A_%a.log
set -euo pipefail

SHARDS=32                            # = the size of --array above
LIBRARY=/shared/assets               # input tree (read-only is fine)
OUT=/shared/baked                    # mirror tree of .pcso files, on the same shared file system
REPORTS=/shared/baked-reports

mkdir -p "$OUT" "$REPORTS" logs
# Exit status: 0 all assets good, 1 some assets failed (listed in the report), 2 usage error.
exec pcso batch "$LIBRARY" -o "$OUT" \
  --shard-count "$SHARDS" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --report "$REPORTS/shard-${SLURM_ARRAY_TASK_ID}.json" \
  --quiet
