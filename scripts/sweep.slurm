#!/bin/bash
# A flexarm sweep as a Slurm job array: array task K of N runs shard K/N (the cases k with
# k mod N = K) into OUT/<name>.shard-K-of-N/. After the array, merge the shards:
#
#   export FLEXARM=$PWD/target/release/flexarm     # a job does not see your shell's PATH
#   jid=$(sbatch --parsable --array=0-15 scripts/sweep.slurm scenarios/sweeps/monte_carlo.toml results/shards)
#   sbatch --dependency=afterok:$jid --wrap "$FLEXARM sweep -o results merge results/shards/monte_carlo.shard-*-of-16"
#
# The array must be 0-based and contiguous (--array=0-(N-1)); N is taken from it, or from
# SHARDS when only some tasks run again (sbatch --array=3,5 --export=ALL,SHARDS=16 ...). Each task
# uses the CPUs Slurm gives it (--cpus-per-task, default below). FLEXARM names the binary
# (default: flexarm on PATH, e.g. after `cargo install --path .`). Every task runs with
# --resume: a task that is preempted and requeued (or rerun by hand) continues from the rows
# its shard had written instead of starting over.
#SBATCH --job-name=flexarm-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%A_%a.out
#SBATCH --requeue
set -euo pipefail
sweep=${1:?usage: sbatch --array=0-(N-1) scripts/sweep.slurm SWEEP_FILE [OUT]}
out=${2:-results/shards}
: "${SLURM_ARRAY_TASK_ID:?run this as a job array: sbatch --array=0-(N-1) ...}"
if [ -n "${SHARDS:-}" ]; then
    n=$SHARDS # some tasks of an N-task array again: sbatch --array=3,5 --export=ALL,SHARDS=N ...
elif [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]; then
    echo "scripts/sweep.slurm: the array must start at 0 (--array=0-(N-1)); to run some of its tasks again, give N: --export=ALL,SHARDS=N" >&2
    exit 2
else
    n=$((SLURM_ARRAY_TASK_MAX + 1))
fi
exec "${FLEXARM:-flexarm}" sweep -q -j "${SLURM_CPUS_PER_TASK:-1}" -o "$out" \
    --resume --shard "$SLURM_ARRAY_TASK_ID/$n" "$sweep"
