#!/usr/bin/env bash
# A sharded r2r-sim sweep as a Slurm job array: task k of n runs
#   r2r-sim SUBCOMMAND --config CONFIG --out OUT/shard-k --shard k/n --resume [FLAGS...]
# (SUBCOMMAND: montecarlo, or any subcommand that shards and resumes the same way), and `r2r-sim merge` then writes
# the single run's results, byte for byte (docs/cluster.md):
#
#   job=$(sbatch --parsable --array=0-31 scripts/r2r-sim-array.sbatch montecarlo configs/paper.yaml /shared/mc/paper)
#   sbatch --dependency=afterok:$job --wrap \
#     "build/bin/r2r-sim merge --out /shared/mc/paper/results /shared/mc/paper/shard-*"
#
# A task stopped by SIGTERM (the time limit: --signal below; scancel --signal=TERM --full or --batch; preemption)
# keeps its complete chunks; when that run completed at least one new chunk the task requeues itself, and the
# requeued run continues with --resume. So an interrupted task neither fails (an afterok merge would never start)
# nor reports a success it did not have: it stays in the queue until its shard is complete.
#
# Environment:
#   R2R_SIM           the r2r-sim to run (default build/bin/r2r-sim, relative to the submit directory)
#   R2R_SHARDS        n (default: the array's task count). Set it when the array is not 0..n-1, e.g. one task
#                     resubmitted alone: sbatch --array=5 --export=ALL,R2R_SHARDS=32 ...
#   R2R_MAX_REQUEUES  requeues before an interrupted task is left failed instead (default 20)
#SBATCH --job-name=r2r-sim
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=500M
#SBATCH --time=01:00:00
#SBATCH --output=%x-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:TERM@60
set -euo pipefail

usage="usage: sbatch --array=0-(n-1) r2r-sim-array.sbatch SUBCOMMAND CONFIG OUT_DIR [R2R-SIM FLAGS...]"
command="${1:?$usage}"
config="${2:?$usage}"
out="${3:?$usage}"
shift 3
r2r_sim="${R2R_SIM:-build/bin/r2r-sim}"
k="${SLURM_ARRAY_TASK_ID:?not a job array task; $usage}"
n="${R2R_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?not a job array task}}"
# This task alone: in an array, SLURM_JOB_ID of one task is the id of the whole array.
task="${SLURM_ARRAY_JOB_ID}_$k"
restarts="${SLURM_RESTART_COUNT:-0}"
dir="$out/shard-$k"
mkdir -p "$dir"
say() { echo "r2r-sim-array: task $task (shard $k/$n, run $((restarts + 1))): $*" >&2; }
record_files() { find "$dir" -name '*.rec' -type f | wc -l; }
shard_complete() { grep -qs '"complete": true' "$dir/manifest.json"; }

before=$(record_files)
say "$command into $dir, $before record files there"
# In the background, with the signals forwarded: bash runs a trap only between commands, so a foreground child
# would finish before a B:TERM reached it. r2r-sim takes a repeated SIGTERM as one (scancel --full signals both).
# The traps stay to the end: a late signal must not end this script before it has decided.
"$r2r_sim" "$command" --config "$config" --out "$dir" --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-0}" \
  --resume "$@" &
child=$!
trap 'kill -TERM "$child" 2>/dev/null || true' TERM
trap 'kill -INT "$child" 2>/dev/null || true' INT
while kill -0 "$child" 2>/dev/null; do wait "$child" || true; done
rc=0
wait "$child" || rc=$?
after=$(record_files)

# 0..128 is r2r-sim's own exit status. Above (or below) it, r2r-sim died of a signal or a trapped signal cut a
# `wait` short, so the status was lost: the shard's manifest tells whether it completed.
case "$rc" in
  0) say "complete, $after record files"; exit 0 ;;
  5) ;;  # incomplete: interrupted, every complete chunk on disk (r2r-sim SUBCOMMAND --help)
  [1-9] | [1-9][0-9] | 1[01][0-9] | 12[0-8]) say "r2r-sim exited $rc: failed, not requeued"; exit "$rc" ;;
  *)
    if shard_complete; then
      say "complete, $after record files (exit status lost to a signal: $rc)"
      exit 0
    fi
    rc=5
    ;;
esac
if [ "$after" -le "$before" ]; then
  say "interrupted before completing a chunk in this run ($after record files): not requeued, since a requeue would" \
    "stop at the same point (is the time limit shorter than one chunk? raise --time or lower the chunk size)"
  exit "$rc"
fi
if [ "$restarts" -ge "${R2R_MAX_REQUEUES:-20}" ]; then
  say "interrupted after $restarts requeues ($after record files): not requeued again (R2R_MAX_REQUEUES)"
  exit "$rc"
fi
say "interrupted (exit $rc) with $after record files: requeued; the next run continues with --resume"
if ! scontrol requeue "$task"; then
  say "scontrol requeue $task failed (already requeued by Slurm, e.g. on preemption, or requeue not allowed" \
    "here): if it does not run again, resubmit it: sbatch --array=$k --export=ALL,R2R_SHARDS=$n ..."
fi
# slurmctld now ends this run (the job is requeued, not failed); the exit status is not used.
exit "$rc"
