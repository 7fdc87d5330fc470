#!/bin/bash
# One shard of `tempo reproduce` per task of a job array. Submit it as an array and the
# merge after it:
#   jid=$(sbatch --parsable --array=1-8 scripts/slurm/reproduce.sbatch)
#   sbatch --dependency=afterok:$jid scripts/slurm/merge.sbatch
# The task's shard comes from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT. Set TEMPO
# (default target/release/tempo) and TEMPO_ARGS (for example "--quick --out /scratch/r")
# in the submitting shell; sbatch passes the environment on. Every task must see the same
# results folder (a shared file system).
#SBATCH --job-name=tempo-shard
#SBATCH --output=slurm-%x-%A_%a.out
#SBATCH --cpus-per-task=2
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
threads=()
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then
  threads=(--threads "$SLURM_CPUS_PER_TASK")
fi
# shellcheck disable=SC2086 # TEMPO_ARGS is a list of arguments
exec "${TEMPO:-target/release/tempo}" reproduce --shard slurm "${threads[@]}" ${TEMPO_ARGS:-}
