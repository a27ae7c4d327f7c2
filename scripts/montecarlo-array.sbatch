#!/usr/bin/env bash
# The case study's Monte Carlo as a Slurm job array: task k of n runs the devices i = k (mod n) of every strategy
# and writes its records into $OUT/shard-k; `r2r-sim merge` then writes the single run's results (docs/cluster.md).
#
#   sbatch --array=0-31 scripts/montecarlo-array.sbatch configs/paper.yaml /shared/mc/paper
#   # when every task has finished (or: sbatch --dependency=afterok:<jobid> ...):
#   build/bin/r2r-sim merge --out /shared/mc/paper/results /shared/mc/paper/shard-*
#
# A task that is preempted or times out is resubmitted with the same index and continues from its complete chunks
# (--resume); the results do not depend on where or when a device ran.
#SBATCH --job-name=r2r-montecarlo
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=500M
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.out
#SBATCH --requeue
#SBATCH --signal=B:TERM@60
set -euo pipefail

config="${1:?usage: sbatch --array=0-(n-1) montecarlo-array.sbatch CONFIG OUT_DIR}"
out="${2:?usage: sbatch --array=0-(n-1) montecarlo-array.sbatch CONFIG OUT_DIR}"
r2r_sim="${R2R_SIM:-build/bin/r2r-sim}"
k="${SLURM_ARRAY_TASK_ID:?not a job array task}"
n="${SLURM_ARRAY_TASK_COUNT:?not a job array task}"
dir="$out/shard-$k"
mkdir -p "$dir"

# --resume on a fresh directory just runs everything; on a requeued task it skips the complete chunks.
# SIGTERM (the --signal above, or scancel) makes r2r-sim finish the devices in flight, keep its complete chunks
# and exit 5; `exec` so that it, not this shell, receives the signal.
exec "$r2r_sim" montecarlo --config "$config" --out "$dir" --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-0}" \
  --resume
