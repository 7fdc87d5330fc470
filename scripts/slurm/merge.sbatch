#!/bin/bash
# Assembles the shards of scripts/slurm/reproduce.sbatch into results/ (rows, tables,
# figures, REPORT.md), as one `tempo reproduce` writes them. Submit it with a dependency on
# the array: sbatch --dependency=afterok:$jid scripts/slurm/merge.sbatch
# Use the same TEMPO and TEMPO_ARGS as the array.
#SBATCH --job-name=tempo-merge
#SBATCH --output=slurm-%x-%j.out
#SBATCH --cpus-per-task=1
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
# shellcheck disable=SC2086 # TEMPO_ARGS is a list of arguments
exec "${TEMPO:-target/release/tempo}" reproduce --merge ${TEMPO_ARGS:-}
